//! The curation service: volunteers upload files (tus 1.0) and submit contributions, maintainers
//! review them and cut releases, researchers download exports; JSON under `/api/v1/` and
//! server-rendered pages for browsers.
//!
//! The service is the store's writer while it runs (it holds `curator.lock`); it reads through
//! a second, read-only pool so that pages and listings never wait behind an ingest.

pub mod api;
pub mod auth;
pub mod config;
pub mod error;
pub mod openapi;
pub mod pages;
pub mod uploads;

use std::future::Future;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use axum::Router;
use axum::extract::{DefaultBodyLimit, State};
use axum::http::{HeaderName, Request, StatusCode};
use axum::response::IntoResponse;
use axum::routing::get;
use curator_schema::{Access, Store, StoreError};
use tower_http::request_id::{
    MakeRequestId, PropagateRequestIdLayer, RequestId, SetRequestIdLayer,
};
use tower_http::timeout::TimeoutLayer;
use tower_http::trace::TraceLayer;

pub use config::ServiceConfig;
use error::ApiError;

/// The header carrying each request's id, set by the service (or kept from a proxy in front).
pub const REQUEST_ID_HEADER: &str = "x-request-id";

/// What every handler shares.
#[derive(Debug, Clone)]
pub struct AppState {
    inner: Arc<Inner>,
}

#[derive(Debug)]
struct Inner {
    store: Store,
    reader: Store,
    config: ServiceConfig,
    uploads: uploads::Uploads,
    /// Contributions are ingested one at a time: the store has one writer.
    ingest: tokio::sync::Mutex<()>,
    /// Exports for download are built one at a time (each only once).
    exports: tokio::sync::Mutex<()>,
    /// Bumped whenever records are added. The service is the store's only writer while it
    /// runs, so an unchanged generation means unchanged records.
    generation: AtomicU64,
    /// The last SHORT checks, with the generation they saw.
    short: tokio::sync::Mutex<Option<(u64, Arc<ShortSnapshot>)>>,
}

/// The SHORT checks over the whole store, with the records they looked at.
#[derive(Debug)]
pub struct ShortSnapshot {
    pub report: curator_validate::short::ShortReport,
    pub inventory: curator_validate::short::ShortInventory,
}

impl AppState {
    /// Opens the store at `root` for writing (holding its lock) and for reading.
    pub async fn open(root: &Path, config: ServiceConfig) -> Result<Self, StoreError> {
        let store = Store::open(root, Access::Write).await?;
        let reader = Store::open(root, Access::Read).await?;
        let uploads = uploads::Uploads::open(root, &config).map_err(|source| StoreError::Io {
            action: "opening the uploads folder of",
            path: root.to_path_buf(),
            source,
        })?;
        Ok(Self {
            inner: Arc::new(Inner {
                store,
                reader,
                config,
                uploads,
                ingest: tokio::sync::Mutex::new(()),
                exports: tokio::sync::Mutex::new(()),
                generation: AtomicU64::new(0),
                short: tokio::sync::Mutex::new(None),
            }),
        })
    }

    /// The writing store.
    pub fn store(&self) -> &Store {
        &self.inner.store
    }

    /// The read-only pool over the same store.
    pub fn reader(&self) -> &Store {
        &self.inner.reader
    }

    pub fn config(&self) -> &ServiceConfig {
        &self.inner.config
    }

    pub fn uploads(&self) -> &uploads::Uploads {
        &self.inner.uploads
    }

    /// Held while a contribution is ingested.
    pub async fn ingest_guard(&self) -> tokio::sync::MutexGuard<'_, ()> {
        self.inner.ingest.lock().await
    }

    /// Held while an export is built for download.
    pub async fn export_guard(&self) -> tokio::sync::MutexGuard<'_, ()> {
        self.inner.exports.lock().await
    }

    /// Records were added: the next SHORT snapshot is computed anew.
    pub fn records_changed(&self) {
        self.inner.generation.fetch_add(1, Ordering::SeqCst);
    }

    /// The SHORT checks over the whole store (what `validate short` reports), computed again
    /// only when records were added since the last time: the analysis of new blobs runs through
    /// the writing store under the ingest lock, the checks on a blocking thread.
    pub async fn short_snapshot(&self) -> Result<Arc<ShortSnapshot>, StoreError> {
        use curator_validate::short;
        let mut cached = self.inner.short.lock().await;
        let generation = self.inner.generation.load(Ordering::SeqCst);
        if let Some((seen, snapshot)) = cached.as_ref()
            && *seen == generation
        {
            return Ok(Arc::clone(snapshot));
        }
        let jobs = std::thread::available_parallelism().map_or(2, std::num::NonZero::get);
        {
            let _guard = self.ingest_guard().await;
            short::analyse_new(self.store(), jobs).await?;
        }
        let inventory = short::inventory(self.reader()).await?;
        let analyses = self.reader().analyses().await?;
        let config = self.config().short_config();
        let snapshot = tokio::task::spawn_blocking(move || ShortSnapshot {
            report: short::checks::check_short(&inventory, &analyses, &config),
            inventory,
        })
        .await
        .map_err(|error| StoreError::Io {
            action: "checking the SHORT records of",
            path: self.store().root().to_path_buf(),
            source: std::io::Error::other(error),
        })?;
        let snapshot = Arc::new(snapshot);
        *cached = Some((generation, Arc::clone(&snapshot)));
        Ok(snapshot)
    }
}

/// Request ids: a per-process prefix and a counter, short enough to read in a log.
#[derive(Debug, Clone)]
struct Counter {
    prefix: String,
    next: Arc<AtomicU64>,
}

impl MakeRequestId for Counter {
    fn make_request_id<B>(&mut self, _request: &Request<B>) -> Option<RequestId> {
        let n = self.next.fetch_add(1, Ordering::Relaxed);
        format!("{}-{n:06}", self.prefix)
            .parse()
            .ok()
            .map(RequestId::new)
    }
}

/// The whole service as one router.
pub fn app(state: AppState) -> Router {
    let header = HeaderName::from_static(REQUEST_ID_HEADER);
    let started = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    let counter = Counter {
        prefix: format!("{:x}", started.as_secs() & 0xffff_ffff),
        next: Arc::new(AtomicU64::new(1)),
    };
    let timeout = Duration::from_secs(state.config().request_timeout_s.max(1));
    let json_limit = state.config().max_json_bytes;
    Router::new()
        .route("/healthz", get(healthz))
        .route("/readyz", get(readyz))
        .merge(api::router().layer(DefaultBodyLimit::max(json_limit)))
        .merge(uploads::router().layer(DefaultBodyLimit::disable()))
        .merge(pages::router().layer(DefaultBodyLimit::max(json_limit)))
        .fallback(not_found)
        .with_state(state)
        .layer(TimeoutLayer::with_status_code(
            StatusCode::REQUEST_TIMEOUT,
            timeout,
        ))
        .layer(axum::middleware::map_response(timeout_as_json))
        .layer(
            TraceLayer::new_for_http().make_span_with(|request: &Request<_>| {
                let id = request
                    .headers()
                    .get(REQUEST_ID_HEADER)
                    .and_then(|v| v.to_str().ok())
                    .unwrap_or("-");
                tracing::info_span!(
                    "request",
                    id = %id,
                    method = %request.method(),
                    path = %request.uri().path()
                )
            }),
        )
        .layer(PropagateRequestIdLayer::new(header.clone()))
        .layer(SetRequestIdLayer::new(header, counter))
}

/// The timeout layer answers a bare 408; give it the API's error body.
async fn timeout_as_json(response: axum::response::Response) -> axum::response::Response {
    if response.status() == StatusCode::REQUEST_TIMEOUT
        && !response
            .headers()
            .contains_key(axum::http::header::CONTENT_TYPE)
    {
        return ApiError::new(
            StatusCode::REQUEST_TIMEOUT,
            "request-timeout",
            "the request took longer than the server allows (request_timeout_s); an upload resumes from its offset",
        )
        .into_response();
    }
    response
}

/// Unknown addresses: an HTML page for a browser, the JSON error for everyone else.
async fn not_found(headers: axum::http::HeaderMap) -> axum::response::Response {
    let wants_html = headers
        .get(axum::http::header::ACCEPT)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|accept| accept.contains("text/html"));
    if wants_html {
        pages::not_found_page()
    } else {
        ApiError::not_found("not-found", "no such page or endpoint").into_response()
    }
}

/// Liveness: the process answers.
async fn healthz() -> &'static str {
    "ok\n"
}

/// Readiness: the database answers and the uploads folder is writable.
async fn readyz(State(state): State<AppState>) -> axum::response::Response {
    let database = state.reader().schema_version().await.is_ok();
    let uploads = state.uploads().writable();
    let status = if database && uploads {
        StatusCode::OK
    } else {
        StatusCode::SERVICE_UNAVAILABLE
    };
    (
        status,
        axum::Json(serde_json::json!({"database": database, "uploads": uploads})),
    )
        .into_response()
}

/// Serves `app(state)` on `listener` until `shutdown` completes, then finishes the requests in
/// flight.
pub async fn serve(
    listener: tokio::net::TcpListener,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let expiry = state.clone();
    tokio::spawn(async move {
        loop {
            expiry.uploads().remove_expired();
            tokio::time::sleep(Duration::from_secs(3600)).await;
        }
    });
    axum::serve(listener, app(state))
        .with_graceful_shutdown(shutdown)
        .await
}
