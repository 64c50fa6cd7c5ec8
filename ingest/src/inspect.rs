//! `curator inspect`: hash and describe files in parallel, reported in the order given.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{self, Cursor, Read};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use curator_schema::{Hasher, MediaMetadata, Sha256};
use serde::Serialize;

use crate::metadata;

/// Files up to this size are read into memory once, then hashed and described from memory;
/// larger ones are streamed through the hasher and described with seeks.
pub const IN_MEMORY_LIMIT: u64 = 16 * 1024 * 1024;

/// What `curator inspect` reports for one file.
#[derive(Debug, Clone, Serialize)]
pub struct InspectReport {
    pub path: PathBuf,
    pub sha256: Option<Sha256>,
    pub bytes: Option<u64>,
    #[serde(flatten)]
    pub metadata: MediaMetadata,
}

/// A file's bytes, hash and metadata, read with a single pass over its content.
#[derive(Debug)]
pub struct ReadFile {
    pub sha256: Sha256,
    pub bytes: u64,
    pub metadata: MediaMetadata,
    /// The content, when it was small enough to hold in memory.
    pub content: Option<Vec<u8>>,
}

/// Reads, hashes and describes one file.
pub fn read_and_describe(path: &Path) -> io::Result<ReadFile> {
    let mut file = File::open(path)?;
    let len = file.metadata()?.len();
    if len <= IN_MEMORY_LIMIT {
        let mut content = Vec::with_capacity(usize::try_from(len).unwrap_or(0));
        file.read_to_end(&mut content)?;
        let sha256 = Sha256::of_bytes(&content);
        let bytes = content.len() as u64;
        let metadata = metadata::describe(&mut Cursor::new(&content[..]), bytes);
        return Ok(ReadFile {
            sha256,
            bytes,
            metadata,
            content: Some(content),
        });
    }
    let mut hasher = Hasher::new();
    let mut buffer = vec![0u8; 1024 * 1024];
    loop {
        let n = match file.read(&mut buffer) {
            Ok(0) => break,
            Ok(n) => n,
            Err(error) if error.kind() == io::ErrorKind::Interrupted => continue,
            Err(error) => return Err(error),
        };
        hasher.update(&buffer[..n]);
    }
    let (sha256, bytes) = hasher.finish();
    let metadata = metadata::describe(&mut file, bytes);
    Ok(ReadFile {
        sha256,
        bytes,
        metadata,
        content: None,
    })
}

/// Inspects one file; an unreadable file yields a report with `error` set.
pub fn inspect_file(path: &Path) -> InspectReport {
    if path.is_dir() {
        return InspectReport {
            path: path.to_path_buf(),
            sha256: None,
            bytes: None,
            metadata: MediaMetadata {
                error: Some(
                    "is a folder, not a file (inspect --recursive descends into folders)".into(),
                ),
                ..MediaMetadata::default()
            },
        };
    }
    match read_and_describe(path) {
        Ok(read) => InspectReport {
            path: path.to_path_buf(),
            sha256: Some(read.sha256),
            bytes: Some(read.bytes),
            metadata: read.metadata,
        },
        Err(error) => InspectReport {
            path: path.to_path_buf(),
            sha256: None,
            bytes: None,
            metadata: MediaMetadata {
                error: Some(format!("cannot read the file: {error}")),
                ..MediaMetadata::default()
            },
        },
    }
}

/// Inspects `paths` on `jobs` threads and hands each report to `emit` in the order of `paths`.
pub fn inspect_files(paths: &[PathBuf], jobs: usize, mut emit: impl FnMut(InspectReport)) {
    let jobs = jobs.clamp(1, paths.len().max(1));
    let next = AtomicUsize::new(0);
    // A bounded channel keeps memory flat however many files are named: workers wait when the
    // printer falls behind.
    let (sender, receiver) = crossbeam_channel::bounded::<(usize, InspectReport)>(jobs * 16);
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            let sender = sender.clone();
            let next = &next;
            scope.spawn(move || {
                loop {
                    let index = next.fetch_add(1, Ordering::Relaxed);
                    let Some(path) = paths.get(index) else { break };
                    if sender.send((index, inspect_file(path))).is_err() {
                        break;
                    }
                }
            });
        }
        drop(sender);
        let mut waiting = BTreeMap::new();
        let mut expected = 0;
        for (index, report) in receiver {
            waiting.insert(index, report);
            while let Some(report) = waiting.remove(&expected) {
                emit(report);
                expected += 1;
            }
        }
    });
}
