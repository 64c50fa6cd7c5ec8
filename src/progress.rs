//! Logs and the progress bar, both on stderr so that stdout stays machine-readable.

use std::time::Duration;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use tracing_subscriber::EnvFilter;

/// Logs at `info` by default (`RUST_LOG` overrides), to stderr, coloured only on a terminal.
pub fn init_logging() {
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| {
        EnvFilter::new("curator=info,curator_ingest=info,curator_schema=info,warn")
    });
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(crate::output::stderr_in_colour())
        .with_target(false)
        .without_time()
        .init();
}

/// A progress bar on a terminal; nothing at all when stderr is a pipe or a file.
pub struct Bar {
    bar: ProgressBar,
}

impl Bar {
    pub fn new(what: &str) -> Self {
        let bar = if crate::output::stderr_is_terminal() {
            ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr())
        } else {
            ProgressBar::hidden()
        };
        let style = ProgressStyle::with_template(&format!(
            "{what} {{bar:40}} {{pos}}/{{len}} files ({{per_sec}}, eta {{eta}})"
        ))
        .unwrap_or_else(|_| ProgressStyle::default_bar());
        bar.set_style(style);
        bar.enable_steady_tick(Duration::from_millis(200));
        Self { bar }
    }
}

impl curator_ingest::Progress for Bar {
    fn start(&self, total_files: u64) {
        self.bar.set_length(total_files);
    }

    fn advance(&self, files: u64, _bytes: u64) {
        self.bar.inc(files);
    }

    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
