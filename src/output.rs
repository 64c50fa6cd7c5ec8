//! What every command shares: opening the store, exit codes, and writing output files whole.

use std::io::{self, IsTerminal, Write};
use std::path::Path;
use std::process::ExitCode;

use anyhow::{Context, Result};
use curator_schema::{Access, Store};

/// Exit status when a run finished but rejected some input.
pub const EXIT_REJECTED: u8 = 3;

/// Writes a file whole or not at all: a temporary file beside it, synced, then renamed.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let folder = match path.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent,
        _ => Path::new("."),
    };
    let mut file = tempfile::NamedTempFile::new_in(folder)
        .with_context(|| format!("creating a temporary file in {}", folder.display()))?;
    file.write_all(bytes)
        .and_then(|()| file.as_file().sync_all())
        .with_context(|| format!("writing {}", path.display()))?;
    file.persist(path)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

pub async fn open(path: &Path, access: Access) -> Result<Store> {
    Store::open(path, access)
        .await
        .with_context(|| format!("opening the store at {}", path.display()))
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
