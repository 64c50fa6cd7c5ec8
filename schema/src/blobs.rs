//! The content-addressed blob folder: `blobs/sha256/<first 2 hex>/<other 62 hex>`.
//!
//! Bytes are first written under `tmp/` in the store, then made durable, then renamed to their
//! name, then the renames are made durable. A blob therefore appears under its name only
//! complete, even across a power cut, and a caller that commits database rows after
//! [`BlobStore::publish`] returns never points a row at bytes that are not on disk.

use std::fs::{self, File};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use tempfile::{NamedTempFile, TempPath};

use crate::sha256::{Hasher, Sha256};

/// The blob folder and the staging folder of one store.
#[derive(Debug, Clone)]
pub struct BlobStore {
    blobs: PathBuf,
    tmp: PathBuf,
}

/// Bytes being written into the staging folder, hashed as they arrive.
#[derive(Debug)]
pub struct StagingFile {
    file: NamedTempFile,
    hasher: Hasher,
}

/// A complete staged file, not yet under its name.
#[derive(Debug)]
pub struct Staged {
    pub sha256: Sha256,
    pub bytes: u64,
    temp: TempPath,
}

impl BlobStore {
    /// The blob store inside the store folder `root`.
    pub fn new(root: &Path) -> Self {
        Self {
            blobs: root.join("blobs").join("sha256"),
            tmp: root.join("tmp"),
        }
    }

    /// Creates the folders if needed.
    pub fn create_dirs(&self) -> io::Result<()> {
        fs::create_dir_all(&self.blobs)?;
        fs::create_dir_all(&self.tmp)
    }

    pub fn blobs_dir(&self) -> &Path {
        &self.blobs
    }

    pub fn tmp_dir(&self) -> &Path {
        &self.tmp
    }

    /// Where the blob with this hash lives (whether or not it exists).
    pub fn path_for(&self, sha256: &Sha256) -> PathBuf {
        let hex = sha256.to_hex();
        self.blobs.join(&hex[..2]).join(&hex[2..])
    }

    /// The blob's path relative to the store folder, with `/` separators.
    pub fn relative_path_for(sha256: &Sha256) -> String {
        let hex = sha256.to_hex();
        format!("blobs/sha256/{}/{}", &hex[..2], &hex[2..])
    }

    /// Whether any blob is stored (one shard folder with one file is enough to say yes).
    pub fn holds_any_blob(&self) -> bool {
        let Ok(shards) = fs::read_dir(&self.blobs) else {
            return false;
        };
        shards.flatten().any(|shard| {
            fs::read_dir(shard.path())
                .is_ok_and(|mut files| files.any(|f| f.is_ok_and(|f| f.path().is_file())))
        })
    }

    /// Every file under the blob folder, with the hash its place names (`None` for a file
    /// whose place is not `<2 hex>/<62 hex>`), in path order.
    pub fn stored_files(&self) -> io::Result<Vec<(PathBuf, Option<Sha256>)>> {
        let mut files = Vec::new();
        let shards = match fs::read_dir(&self.blobs) {
            Ok(shards) => shards,
            Err(error) if error.kind() == io::ErrorKind::NotFound => return Ok(files),
            Err(error) => return Err(error),
        };
        for shard in shards {
            let shard = shard?;
            let shard_name = shard.file_name().to_string_lossy().into_owned();
            if !shard.file_type()?.is_dir() {
                files.push((shard.path(), None));
                continue;
            }
            for file in fs::read_dir(shard.path())? {
                let file = file?;
                let name = file.file_name().to_string_lossy().into_owned();
                let sha = format!("{shard_name}{name}")
                    .parse::<Sha256>()
                    .ok()
                    .filter(|sha| {
                        shard_name.len() == 2 && sha.to_hex() == format!("{shard_name}{name}")
                    });
                files.push((file.path(), sha));
            }
        }
        files.sort();
        Ok(files)
    }

    /// What the staging folder holds: left by unfinished runs when no writer is running.
    pub fn staging_entries(&self) -> io::Result<Vec<PathBuf>> {
        match fs::read_dir(&self.tmp) {
            Ok(entries) => {
                let mut paths: Vec<PathBuf> = entries
                    .map(|e| e.map(|e| e.path()))
                    .collect::<io::Result<_>>()?;
                paths.sort();
                Ok(paths)
            }
            Err(error) if error.kind() == io::ErrorKind::NotFound => Ok(Vec::new()),
            Err(error) => Err(error),
        }
    }

    /// Puts a staged copy in place of a stored blob that is damaged or missing: the staged
    /// bytes are synced, renamed over the old file, and the name synced.
    pub fn replace(&self, staged: Staged) -> io::Result<()> {
        crate::durable::sync_filesystem(&self.tmp, std::iter::once(staged.temp.as_ref()))?;
        let destination = self.path_for(&staged.sha256);
        let parent = destination.parent().expect("blob paths have a parent");
        fs::create_dir_all(parent)?;
        staged
            .temp
            .persist(&destination)
            .map_err(|error| error.error)?;
        crate::durable::sync_filesystem(&self.blobs, std::iter::once(parent))
    }

    /// Removes blobs that were published for rows which then failed to commit (the database
    /// full, say), so that no blob is left that nothing names. Only call this while holding
    /// the store's writer lock, for blobs this writer published itself.
    pub fn withdraw(&self, published: &[Sha256]) -> io::Result<()> {
        for sha256 in published {
            match fs::remove_file(self.path_for(sha256)) {
                Ok(()) => {}
                Err(error) if error.kind() == io::ErrorKind::NotFound => {}
                Err(error) => return Err(error),
            }
        }
        Ok(())
    }

    /// Whether a blob with this hash is stored.
    pub fn contains(&self, sha256: &Sha256) -> bool {
        self.path_for(sha256).is_file()
    }

    /// Starts a new staged file.
    pub fn stage(&self) -> io::Result<StagingFile> {
        Ok(StagingFile {
            file: NamedTempFile::with_prefix_in("stage-", &self.tmp)?,
            hasher: Hasher::new(),
        })
    }

    /// Stages bytes already in memory.
    pub fn stage_bytes(&self, bytes: &[u8]) -> io::Result<Staged> {
        let mut staging = self.stage()?;
        staging.write_all(bytes)?;
        staging.finish()
    }

    /// Makes every staged file durable and puts it under its name, then makes the names durable.
    ///
    /// Returns, in order, whether each blob was new (`false`: the store already had those bytes,
    /// and the staged copy is discarded). Costs two filesystem syncs for the whole batch, not one
    /// per file.
    pub fn publish(&self, staged: Vec<Staged>) -> io::Result<Vec<bool>> {
        if staged.is_empty() {
            return Ok(Vec::new());
        }
        crate::durable::sync_filesystem(&self.tmp, staged.iter().map(|s| s.temp.as_ref()))?;
        let mut fresh = Vec::with_capacity(staged.len());
        let mut parents = Vec::new();
        for item in staged {
            let destination = self.path_for(&item.sha256);
            if destination.is_file() {
                fresh.push(false);
                continue;
            }
            let parent = destination.parent().expect("blob paths have a parent");
            if !parent.is_dir() {
                fs::create_dir_all(parent)?;
            }
            parents.push(parent.to_path_buf());
            item.temp
                .persist(&destination)
                .map_err(|error| error.error)?;
            fresh.push(true);
        }
        parents.sort();
        parents.dedup();
        crate::durable::sync_filesystem(&self.blobs, parents.iter().map(PathBuf::as_path))?;
        Ok(fresh)
    }

    /// Removes everything left in the staging folder by runs that did not finish.
    ///
    /// Only call this while holding the store's writer lock, or a running writer loses its files.
    pub fn clean_staging(&self) -> io::Result<usize> {
        let mut removed = 0;
        let entries = match fs::read_dir(&self.tmp) {
            Ok(entries) => entries,
            Err(error) if error.kind() == io::ErrorKind::NotFound => return Ok(0),
            Err(error) => return Err(error),
        };
        for entry in entries {
            let entry = entry?;
            let path = entry.path();
            if entry.file_type()?.is_dir() {
                fs::remove_dir_all(&path)?;
            } else {
                fs::remove_file(&path)?;
            }
            removed += 1;
        }
        Ok(removed)
    }

    /// Hashes a stored blob again and reports whether it still matches its name.
    pub fn verify(&self, sha256: &Sha256) -> io::Result<bool> {
        let (actual, _) = Sha256::of_reader(File::open(self.path_for(sha256))?)?;
        Ok(actual == *sha256)
    }
}

impl StagingFile {
    /// The digest and size of the bytes written so far, after flushing them to the OS.
    pub fn finish(mut self) -> io::Result<Staged> {
        self.file.flush()?;
        start_writeback(self.file.as_file());
        let (sha256, bytes) = self.hasher.finish();
        Ok(Staged {
            sha256,
            bytes,
            temp: self.file.into_temp_path(),
        })
    }

    /// The staged file's path, for readers that want to look at the bytes before publishing.
    pub fn path(&self) -> &Path {
        self.file.path()
    }
}

impl Staged {
    /// The staged file's path, for readers that want to look at the bytes before publishing.
    pub fn path(&self) -> &Path {
        &self.temp
    }
}

impl Write for StagingFile {
    fn write(&mut self, bytes: &[u8]) -> io::Result<usize> {
        let n = self.file.write(bytes)?;
        self.hasher.update(&bytes[..n]);
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.file.flush()
    }
}

/// Asks the kernel to start writing a staged file to disk now, without waiting for it, so that
/// the batch's sync later finds little left to do and the disk works while files are read.
/// On Linux `POSIX_FADV_DONTNEED` starts writeback of dirty pages (and drops the clean ones
/// from the page cache, which a copy nobody reads soon does not need). Only an optimisation:
/// durability still comes from [`crate::durable::sync_filesystem`].
fn start_writeback(file: &File) {
    #[cfg(target_os = "linux")]
    {
        let _ = rustix::fs::fadvise(file, 0, None, rustix::fs::Advice::DontNeed);
    }
    #[cfg(not(target_os = "linux"))]
    let _ = file;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn publish_names_blobs_by_hash_and_stores_identical_bytes_once() {
        let root = tempfile::tempdir().unwrap();
        let blobs = BlobStore::new(root.path());
        blobs.create_dirs().unwrap();
        let first = blobs.stage_bytes(b"one photo").unwrap();
        let again = blobs.stage_bytes(b"one photo").unwrap();
        let other = blobs.stage_bytes(b"another photo").unwrap();
        let sha = first.sha256;
        assert_eq!(again.sha256, sha);
        assert_eq!(blobs.publish(vec![first]).unwrap(), [true]);
        assert_eq!(blobs.publish(vec![again, other]).unwrap(), [false, true]);
        let path = blobs.path_for(&sha);
        assert_eq!(fs::read(&path).unwrap(), b"one photo");
        assert!(path.ends_with(format!("{}/{}", &sha.to_hex()[..2], &sha.to_hex()[2..])));
        assert!(blobs.verify(&sha).unwrap());
        // Nothing is left behind in staging once everything is published.
        assert_eq!(fs::read_dir(blobs.tmp_dir()).unwrap().count(), 0);
    }

    #[test]
    fn unpublished_staging_is_cleaned() {
        let root = tempfile::tempdir().unwrap();
        let blobs = BlobStore::new(root.path());
        blobs.create_dirs().unwrap();
        let staged = blobs.stage_bytes(b"half").unwrap();
        // A killed process leaves its temporary file behind; the next run removes it.
        std::mem::forget(staged);
        assert_eq!(blobs.clean_staging().unwrap(), 1);
        assert_eq!(fs::read_dir(blobs.tmp_dir()).unwrap().count(), 0);
    }
}
