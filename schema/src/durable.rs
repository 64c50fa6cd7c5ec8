//! Writing a file so that it is there whole or not at all, even across a crash: the bytes go to
//! a temporary file in the destination's folder, are synced, the file is renamed over the
//! destination, and the folder is synced so that the new name is durable too. A rename within
//! one folder is atomic, so a reader sees the old file or the new one, never half of one.
//!
//! Blobs are published in batches with one filesystem sync for thousands of files
//! ([`crate::BlobStore::publish`]); this is for the single files around them: plots, predictions,
//! upload records, cached export archives, and whole folders renamed into place.

use std::fs::File;
use std::io::{self, Write as _};
use std::path::Path;

/// The folder a path lies in, `.` for a bare file name.
fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent,
        _ => Path::new("."),
    }
}

/// Makes the names in `folder` durable: a rename or a new file is only safe from a crash once
/// its folder is synced.
pub fn sync_folder(folder: &Path) -> io::Result<()> {
    File::open(folder)?.sync_all()
}

/// Writes `bytes` to `path` whole or not at all: a temporary file beside it (named
/// `.<file name>.<random>.tmp`, so that listings skip it), synced, renamed over `path`, then the
/// folder synced. On an error the temporary file is removed and `path` is as it was.
pub fn write_file(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let folder = folder_of(path);
    let name = path
        .file_name()
        .map_or_else(|| "file".into(), |name| name.to_string_lossy().into_owned());
    let mut temp = tempfile::Builder::new()
        .prefix(&format!(".{name}."))
        .suffix(".tmp")
        .tempfile_in(folder)?;
    temp.write_all(bytes)?;
    temp.as_file().sync_all()?;
    temp.persist(path).map_err(|error| error.error)?;
    sync_folder(folder)
}

/// Renames a finished file or folder `from` to `to` and syncs `to`'s folder, so that the move
/// survives a crash. `from` must already be durable (synced) and lie on the same filesystem.
pub fn rename_into_place(from: &Path, to: &Path) -> io::Result<()> {
    std::fs::rename(from, to)?;
    sync_folder(folder_of(to))
}

/// Makes all written data and metadata of the filesystem holding `folder` durable.
///
/// On Linux one `syncfs` covers every file at once, which is what lets a batch of thousands of
/// blobs become durable for the price of one sync. Elsewhere each listed path is synced.
#[cfg(target_os = "linux")]
pub fn sync_filesystem<'a>(
    folder: &Path,
    _paths: impl Iterator<Item = &'a Path>,
) -> io::Result<()> {
    let handle = File::open(folder)?;
    rustix::fs::syncfs(&handle).map_err(io::Error::from)
}

#[cfg(not(target_os = "linux"))]
pub fn sync_filesystem<'a>(folder: &Path, paths: impl Iterator<Item = &'a Path>) -> io::Result<()> {
    for path in paths {
        File::open(path)?.sync_all()?;
    }
    File::open(folder)?.sync_all()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(folder: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(folder)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn writes_and_replaces_whole_files() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("plot.svg");
        write_file(&path, b"first").unwrap();
        write_file(&path, b"second").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        assert_eq!(names(dir.path()), ["plot.svg"]);
    }

    #[test]
    fn a_failed_write_leaves_no_temporary_file_and_the_old_file() {
        let dir = tempfile::tempdir().unwrap();
        // A folder where the file should go: the rename fails after the bytes were written.
        let path = dir.path().join("taken");
        std::fs::create_dir(&path).unwrap();
        std::fs::write(path.join("inside"), b"x").unwrap();
        assert!(write_file(&path, b"bytes").is_err());
        assert_eq!(names(dir.path()), ["taken"]);
        assert_eq!(names(&path), ["inside"]);
    }

    #[test]
    fn a_missing_folder_is_an_error_and_creates_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let error = write_file(&dir.path().join("absent/plot.svg"), b"x").unwrap_err();
        assert_eq!(error.kind(), io::ErrorKind::NotFound);
        assert!(names(dir.path()).is_empty());
    }

    #[test]
    fn renames_folders_into_place() {
        let dir = tempfile::tempdir().unwrap();
        let building = dir.path().join(".building");
        std::fs::create_dir(&building).unwrap();
        std::fs::write(building.join("a"), b"a").unwrap();
        let done = dir.path().join("export");
        rename_into_place(&building, &done).unwrap();
        assert_eq!(names(dir.path()), ["export"]);
        assert_eq!(std::fs::read(done.join("a")).unwrap(), b"a");
        assert!(rename_into_place(&building, &done).is_err());
    }
}
