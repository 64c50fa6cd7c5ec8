//! What every command shares: opening the store, exit codes, and writing output files whole.

use std::io::{self, IsTerminal};
use std::path::Path;
use std::process::ExitCode;

use anyhow::{Context, Result};
use curator_schema::{Access, Store};

/// Exit status when a run finished but rejected some input.
pub const EXIT_REJECTED: u8 = 3;

/// Writes a file whole or not at all (the store's one write-sync-rename).
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    curator_schema::durable::write_file(path, bytes)
        .with_context(|| format!("writing {}", path.display()))
}

/// An error and its causes as one line, `outer: cause: …`, leaving out a cause whose text the
/// line already holds (library errors often name their source in their own message as well
/// as returning it).
pub fn error_line(error: &anyhow::Error) -> String {
    let mut line = error.to_string();
    for cause in error.chain().skip(1) {
        let text = cause.to_string();
        if !line.contains(&text) {
            line.push_str(": ");
            line.push_str(&text);
        }
    }
    line
}

/// Opens the store; its errors name the store's folder themselves.
pub async fn open(path: &Path, access: Access) -> Result<Store> {
    Ok(Store::open(path, access).await?)
}

pub fn exit_for(clean: bool) -> ExitCode {
    if clean {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(EXIT_REJECTED)
    }
}

/// Whether stderr is a terminal (progress bars only go there).
pub fn stderr_is_terminal() -> bool {
    io::stderr().is_terminal()
}

/// Whether log lines on stderr are coloured: on a terminal, unless `NO_COLOR` is set to
/// anything but the empty string (no-color.org).
pub fn stderr_in_colour() -> bool {
    let no_color = std::env::var_os("NO_COLOR").is_some_and(|v| !v.is_empty());
    stderr_is_terminal() && !no_color
}
