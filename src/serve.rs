//! `curator serve`: the curation service over the store.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Args;
use curator_service::{AppState, ServiceConfig};
use tracing_subscriber::EnvFilter;

/// Options of `curator serve`; each overrides the configuration file and the environment.
#[derive(Debug, Args)]
pub struct ServeArgs {
    /// Address to listen on (port 0 picks a free port; the address is printed).
    #[arg(long)]
    addr: Option<SocketAddr>,
    /// A TOML file of settings (addr, max_upload_bytes, max_concurrent_uploads,
    /// request_timeout_s, max_json_bytes, header_read_timeout_s, max_connections,
    /// upload_expiry_hours, max_pending_uploads, max_pending_bytes, blob_check_interval_s,
    /// session_idle_hours, session_max_days, max_submissions_per_hour, log_json, view_sizes);
    /// the CURATOR_* environment variables override it.
    #[arg(long, env = "CURATOR_CONFIG")]
    config: Option<PathBuf>,
    /// Largest upload accepted, bytes.
    #[arg(long)]
    max_upload_bytes: Option<u64>,
    /// Uploads one token may have in progress at once.
    #[arg(long)]
    max_concurrent_uploads: Option<usize>,
    /// Longest a request may take, seconds.
    #[arg(long)]
    request_timeout_s: Option<u64>,
    /// Longest a connection may take to send a request's headers or stay idle, seconds.
    #[arg(long)]
    header_read_timeout_s: Option<u64>,
    /// Connections served at once; further ones are closed and logged.
    #[arg(long)]
    max_connections: Option<usize>,
    /// A sign-in session of the pages ends after this many idle hours.
    #[arg(long)]
    session_idle_hours: Option<u64>,
    /// A sign-in session ends this many days after it opened.
    #[arg(long)]
    session_max_days: Option<u64>,
    /// Contributions one token may submit in an hour (0: no limit).
    #[arg(long)]
    max_submissions_per_hour: Option<usize>,
    /// Log lines as JSON objects.
    #[arg(long)]
    log_json: bool,
}

impl ServeArgs {
    fn config(&self) -> Result<ServiceConfig> {
        let mut config =
            ServiceConfig::load(self.config.as_deref(), |name| std::env::var(name).ok())?;
        if let Some(addr) = self.addr {
            config.addr = addr;
        }
        if let Some(n) = self.max_upload_bytes {
            config.max_upload_bytes = n;
        }
        if let Some(n) = self.max_concurrent_uploads {
            config.max_concurrent_uploads = n;
        }
        if let Some(n) = self.request_timeout_s {
            config.request_timeout_s = n;
        }
        if let Some(n) = self.header_read_timeout_s {
            config.header_read_timeout_s = n;
        }
        if let Some(n) = self.max_connections {
            config.max_connections = n;
        }
        if let Some(n) = self.session_idle_hours {
            config.session_idle_hours = n;
        }
        if let Some(n) = self.session_max_days {
            config.session_max_days = n;
        }
        if let Some(n) = self.max_submissions_per_hour {
            config.max_submissions_per_hour = n;
        }
        config.log_json |= self.log_json;
        Ok(config)
    }
}

fn init_logging(json: bool) {
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| {
        EnvFilter::new(
            "curator=info,curator_service=info,curator_ingest=info,curator_schema=info,tower_http=info,warn",
        )
    });
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(crate::output::stderr_in_colour())
        .with_target(false);
    if json {
        builder.json().init();
    } else {
        builder.init();
    }
}

/// Parses the settings and sets up logging; the server itself runs in [`run`].
pub fn prepare(args: &ServeArgs) -> Result<ServiceConfig> {
    let config = args.config()?;
    init_logging(config.log_json);
    Ok(config)
}

/// Runs the service until Ctrl-C or SIGTERM.
pub async fn run(store_path: &Path, config: ServiceConfig) -> Result<ExitCode> {
    let state = AppState::open(store_path, config.clone())
        .await
        .with_context(|| {
            format!(
                "opening the store at {} for the service",
                store_path.display()
            )
        })?;
    let listener = tokio::net::TcpListener::bind(config.addr)
        .await
        .with_context(|| format!("listening on {}", config.addr))?;
    let addr = listener.local_addr().context("reading the bound address")?;
    // The first line of stdout, for scripts and tests that started the server on port 0.
    println!("listening on http://{addr}");
    {
        use std::io::Write;
        std::io::stdout().flush().ok();
    }
    tracing::info!(
        %addr,
        store = %store_path.display(),
        max_upload_bytes = config.max_upload_bytes,
        max_concurrent_uploads = config.max_concurrent_uploads,
        request_timeout_s = config.request_timeout_s,
        header_read_timeout_s = config.header_read_timeout_s,
        max_connections = config.max_connections,
        upload_expiry_hours = config.upload_expiry_hours,
        "serving"
    );
    curator_service::serve(listener, state, shutdown_signal())
        .await
        .context("serving")?;
    tracing::info!("stopped");
    Ok(ExitCode::SUCCESS)
}

async fn shutdown_signal() {
    let ctrl_c = async {
        tokio::signal::ctrl_c().await.ok();
    };
    #[cfg(unix)]
    let terminate = async {
        if let Ok(mut signal) =
            tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
        {
            signal.recv().await;
        }
    };
    #[cfg(not(unix))]
    let terminate = std::future::pending::<()>();
    tokio::select! {
        () = ctrl_c => {},
        () = terminate => {},
    }
    tracing::info!("shutting down: finishing the requests in flight");
}
