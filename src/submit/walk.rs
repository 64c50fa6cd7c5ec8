//! The local side of a submission: the files under the folder, walked in path order, and
//! their SHA-256, each file read once.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{Context, Result, bail};
use curator_ingest::layout::is_clutter;
use curator_schema::Sha256;

/// One file to send: where it is, its path as sent, and its content.
#[derive(Debug)]
pub(super) struct LocalFile {
    pub(super) path: PathBuf,
    pub(super) relative: String,
    pub(super) sha256: Sha256,
    pub(super) bytes: u64,
}

/// Every file under `root` that is a contribution, sorted by relative path (`/` separators).
/// Hidden files and folders and operating-system clutter are skipped; a symbolic link or
/// anything else that is not a plain file or folder is refused.
pub(super) fn walk(root: &Path) -> Result<Vec<(PathBuf, String)>> {
    let metadata =
        std::fs::metadata(root).with_context(|| format!("reading {}", root.display()))?;
    if !metadata.is_dir() {
        bail!("{} is not a folder", root.display());
    }
    let mut found = Vec::new();
    let mut folders = vec![(root.to_path_buf(), String::new())];
    while let Some((folder, prefix)) = folders.pop() {
        let entries = std::fs::read_dir(&folder)
            .with_context(|| format!("reading folder {}", folder.display()))?;
        for entry in entries {
            let entry = entry.with_context(|| format!("reading folder {}", folder.display()))?;
            let path = entry.path();
            let name = entry.file_name();
            let Some(name) = name.to_str() else {
                bail!(
                    "{}: the name is not UTF-8, and paths are sent as UTF-8 text",
                    path.display()
                );
            };
            if is_clutter(name) {
                continue;
            }
            let file_type = entry
                .file_type()
                .with_context(|| format!("reading {}", path.display()))?;
            let relative = format!("{prefix}{name}");
            if file_type.is_symlink() {
                bail!(
                    "{} is a symbolic link: submit sends only plain files, so put the file \
                     itself there",
                    path.display()
                );
            } else if file_type.is_dir() {
                folders.push((path, format!("{relative}/")));
            } else if file_type.is_file() {
                found.push((path, relative));
            } else {
                bail!("{} is neither a plain file nor a folder", path.display());
            }
        }
    }
    found.sort_by(|a, b| a.1.cmp(&b.1));
    Ok(found)
}

/// Hashes the files on up to `jobs` threads, each file read once; the order is kept.
pub(super) fn hash_files(files: Vec<(PathBuf, String)>, jobs: usize) -> Result<Vec<LocalFile>> {
    let next = AtomicUsize::new(0);
    let mut hashed: Vec<(usize, Result<(Sha256, u64)>)> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..jobs.clamp(1, files.len().max(1)))
            .map(|_| {
                scope.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        let index = next.fetch_add(1, Ordering::Relaxed);
                        let Some((path, _)) = files.get(index) else {
                            break done;
                        };
                        let result = File::open(path)
                            .and_then(Sha256::of_reader)
                            .with_context(|| format!("reading {}", path.display()));
                        done.push((index, result));
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|worker| worker.join().expect("a hashing thread panicked"))
            .collect()
    });
    hashed.sort_by_key(|(index, _)| *index);
    files
        .into_iter()
        .zip(hashed)
        .map(|((path, relative), (_, result))| {
            let (sha256, bytes) = result?;
            Ok(LocalFile {
                path,
                relative,
                sha256,
                bytes,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn walk_skips_clutter_sorts_and_refuses_links() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        std::fs::create_dir_all(root.join("v01/sighted/prd001")).unwrap();
        std::fs::create_dir_all(root.join(".git")).unwrap();
        std::fs::write(root.join("v01/sighted/prd001/b.jpg"), b"b").unwrap();
        std::fs::write(root.join("v01/sighted/prd001/a.jpg"), b"a").unwrap();
        std::fs::write(root.join("v01/volunteer.toml"), b"").unwrap();
        std::fs::write(root.join("v01/.DS_Store"), b"x").unwrap();
        std::fs::write(root.join("Thumbs.db"), b"x").unwrap();
        std::fs::write(root.join(".git/config"), b"x").unwrap();
        let found: Vec<String> = walk(root).unwrap().into_iter().map(|(_, r)| r).collect();
        assert_eq!(
            found,
            [
                "v01/sighted/prd001/a.jpg",
                "v01/sighted/prd001/b.jpg",
                "v01/volunteer.toml"
            ]
        );
        let hashed = hash_files(walk(root).unwrap(), 3).unwrap();
        assert_eq!(hashed[0].sha256, Sha256::of_bytes(b"a"));
        assert_eq!(hashed[1].bytes, 1);

        #[cfg(unix)]
        {
            std::os::unix::fs::symlink(
                root.join("v01/sighted/prd001/a.jpg"),
                root.join("v01/sighted/prd001/c.jpg"),
            )
            .unwrap();
            let error = walk(root).unwrap_err().to_string();
            assert!(error.contains("c.jpg is a symbolic link"), "{error}");
        }
    }
}
