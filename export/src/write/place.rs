//! Moving a finished export into place, and clearing away the half-built exports of
//! processes that are gone.

use std::fs;
use std::path::Path;

use super::{ExportError, io_error};

/// What marks an export being built: `.<name>.partial-<pid>-<random>` beside its destination.
pub(super) const PARTIAL_MARK: &str = ".partial-";

/// Removes the half-built exports in `parent` whose builder is gone. A killed export cannot
/// remove its own folder, so the next export into the same place does; one whose process
/// still runs (or whose name does not carry a process id) is left alone.
pub(super) fn remove_stale_partials(parent: &Path) {
    let Ok(entries) = fs::read_dir(parent) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(name) = name.to_str().filter(|n| n.starts_with('.')) else {
            continue;
        };
        let Some((_, rest)) = name.rsplit_once(PARTIAL_MARK) else {
            continue;
        };
        let Some(pid) = rest.split('-').next().and_then(|p| p.parse::<u32>().ok()) else {
            continue;
        };
        if Path::new(&format!("/proc/{pid}")).exists() || !entry.path().is_dir() {
            continue;
        }
        match fs::remove_dir_all(entry.path()) {
            Ok(()) => tracing::info!(
                folder = %entry.path().display(),
                "removed an export left half-built by a process that is gone"
            ),
            Err(error) => tracing::warn!(
                folder = %entry.path().display(),
                %error,
                "cannot remove a half-built export"
            ),
        }
    }
}

/// Syncs the finished folder, then renames it to `out`; a failure removes it.
pub(super) fn move_into_place(
    building: tempfile::TempDir,
    out: &Path,
    parent: &Path,
) -> Result<(), ExportError> {
    sync_tree(building.path())?;
    let kept = building.keep();
    if out.exists() {
        let _ = fs::remove_dir_all(&kept);
        return Err(ExportError::Exists(out.to_path_buf()));
    }
    fs::rename(&kept, out).map_err(|e| {
        let _ = fs::remove_dir_all(&kept);
        io_error(out, format!("moving the finished export into place: {e}"))
    })?;
    // The export is in place and whole; a failed sync of its folder only leaves the new name
    // less durable, which is no reason to report the export as failed.
    let _ = curator_schema::durable::sync_folder(parent);
    Ok(())
}

/// Makes the finished tree durable before it is renamed into place: one sync of the
/// filesystem is far cheaper than one fsync per exported file.
fn sync_tree(root: &Path) -> Result<(), ExportError> {
    let dir = fs::File::open(root).map_err(|e| io_error(root, e))?;
    rustix::fs::syncfs(&dir).map_err(|e| io_error(root, std::io::Error::from(e)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_built_exports_of_dead_processes_are_removed_and_live_ones_kept() {
        let dir = tempfile::tempdir().unwrap();
        // No process has an id this high (Linux caps them at 2^22).
        let dead = dir
            .path()
            .join(".rsm-1.0.0-rsm-loo.partial-999999999-a1b2c3");
        let live = dir.path().join(format!(
            ".short-export.partial-{}-d4e5f6",
            std::process::id()
        ));
        let unmarked = dir.path().join(".old.partial-x7y8z9");
        let finished = dir.path().join("rsm-1.0.0-rsm-loo");
        for folder in [&dead, &live, &unmarked, &finished] {
            fs::create_dir_all(folder.join("splits")).unwrap();
            fs::write(folder.join("splits/a.csv"), b"x").unwrap();
        }
        remove_stale_partials(dir.path());
        assert!(!dead.exists());
        assert!(live.exists() && unmarked.exists() && finished.exists());
    }
}
