//! `curator check`: the store's fsck. SQLite's own checks of the database; every blob row's
//! file present (and with `blobs`, hashed again: a flipped byte is found here, not at export
//! time); files in the blob folder that no row names (orphans); and what unfinished runs left
//! in the staging folder. The RSM renditions cache (`renditions/`) is known too: each folder
//! must be the frames of a stored video at a size with its index (with `blobs`, every frame
//! hashed against it), and a half-built one whose process is gone is a leftover. With
//! `repair`, a missing or damaged blob is put back from a file of the same content found under
//! `from`; orphans, staging leftovers and bad rendition folders (a cache: the next export
//! makes them again) are removed.

use std::collections::{BTreeMap, BTreeSet};
use std::io;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use curator_ingest::inspect::open_regular;
use curator_ingest::renditions;
pub use curator_ingest::{NoProgress, Progress};
use curator_schema::{Access, BlobStore, Sha256, Store, StoreError, layout};
use serde::Serialize;

/// Why the check could not run.
#[derive(Debug, thiserror::Error)]
pub enum CheckError {
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error("{action} {path}: {source}")]
    Io {
        action: &'static str,
        path: PathBuf,
        source: io::Error,
    },
    #[error("--repair needs the store's writer lock, and a writer (curator serve?) holds it")]
    WriterRunning,
}

/// What to check, and whether to repair.
#[derive(Debug, Clone)]
pub struct CheckRequest<'a> {
    pub store: &'a Path,
    /// Hash every blob again.
    pub blobs: bool,
    /// Repair what can be: blobs from `from`, orphans and staging leftovers removed.
    pub repair: bool,
    /// A folder of original files to take missing or damaged blobs from, matched by content.
    pub from: Option<&'a Path>,
    pub jobs: usize,
}

/// What the check found, and what the repair did.
#[derive(Debug, Clone, Default, Serialize)]
pub struct CheckReport {
    /// SQLite's integrity and foreign-key findings.
    pub database: Vec<String>,
    /// Blob rows in the database.
    pub blob_rows: usize,
    /// Blobs hashed again (0 without `blobs`).
    pub hashed: usize,
    /// Rows whose blob file is missing.
    pub missing: Vec<Sha256>,
    /// Blob files that do not hash to their name.
    pub damaged: Vec<Sha256>,
    /// Files in the blob folder that no row names, relative to the store.
    pub orphans: Vec<String>,
    /// What unfinished runs left in `tmp/`, relative to the store; not listed while a writer
    /// runs, since its staging is then its work in progress.
    pub staging: Vec<String>,
    /// Complete rendition folders (`renditions/<video>/<WxH>/`) found.
    pub renditions: usize,
    /// Rendition folders that are wrong, each with what is wrong (relative to the store).
    pub renditions_damaged: Vec<String>,
    /// Half-built rendition folders of runs that are gone, relative to the store.
    pub renditions_partial: Vec<String>,
    /// Blobs put back from `from`.
    pub repaired: Vec<Sha256>,
    /// Missing or damaged blobs that `from` held no copy of.
    pub unrepaired: Vec<Sha256>,
    /// Orphans and staging leftovers removed.
    pub removed: usize,
    /// Whether a repair ran.
    pub repair: bool,
}

impl CheckReport {
    /// Whether the store is sound: after a repair, whether everything could be repaired.
    pub fn clean(&self) -> bool {
        if !self.database.is_empty() {
            return false;
        }
        if self.repair {
            return self.unrepaired.is_empty();
        }
        self.missing.is_empty()
            && self.damaged.is_empty()
            && self.orphans.is_empty()
            && self.staging.is_empty()
            && self.renditions_damaged.is_empty()
            && self.renditions_partial.is_empty()
    }
}

/// Runs the check (and the repair) on the store.
pub async fn check(
    request: &CheckRequest<'_>,
    progress: &dyn Progress,
) -> Result<CheckReport, CheckError> {
    let writer = Store::writer_running(request.store);
    if request.repair && writer {
        return Err(CheckError::WriterRunning);
    }
    let store = Store::open(request.store, Access::Read).await?;
    let mut report = CheckReport {
        database: store.database_problems().await?,
        ..CheckReport::default()
    };
    let rows = store.blob_rows().await?;
    store.close().await;
    report.blob_rows = rows.len();
    let blobs = BlobStore::new(request.store);
    let relative = |path: &Path| {
        path.strip_prefix(request.store)
            .unwrap_or(path)
            .display()
            .to_string()
    };
    let io_error = |action: &'static str, path: &Path| {
        let path = path.to_path_buf();
        move |source| CheckError::Io {
            action,
            path,
            source,
        }
    };
    let named: BTreeSet<Sha256> = rows.iter().map(|(sha, _)| *sha).collect();
    let files = blobs
        .stored_files()
        .map_err(io_error("listing", blobs.blobs_dir()))?;
    let on_disk: BTreeSet<Sha256> = files.iter().filter_map(|(_, sha)| *sha).collect();
    report.missing = named.difference(&on_disk).copied().collect();
    report.orphans = files
        .iter()
        .filter(|(_, sha)| sha.is_none_or(|sha| !named.contains(&sha)))
        .map(|(path, _)| relative(path))
        .collect();
    if !writer {
        report.staging = blobs
            .staging_entries()
            .map_err(io_error("listing", blobs.tmp_dir()))?
            .iter()
            .map(|path| relative(path))
            .collect();
    }
    if request.blobs {
        let present: Vec<Sha256> = named.intersection(&on_disk).copied().collect();
        report.hashed = present.len();
        // Hashing is blocking work on threads of its own; the runtime's thread steps aside.
        report.damaged =
            tokio::task::block_in_place(|| damaged_blobs(&blobs, &present, request.jobs, progress));
    }
    let bad_renditions =
        tokio::task::block_in_place(|| check_renditions(request, &named, &mut report, &relative))
            .map_err(io_error("listing", &layout::renditions_dir(request.store)))?;
    if request.repair {
        repair(request, &mut report, &files).await?;
        for path in bad_renditions {
            std::fs::remove_dir_all(&path).map_err(io_error("removing", &path))?;
            report.removed += 1;
        }
    }
    Ok(report)
}

/// Checks the renditions cache: every folder the frames of a stored video at a size, with an
/// index that reads (and with `blobs`, frames that hash to it); half-built folders of runs
/// that are gone are leftovers. Returns the folders a repair removes.
fn check_renditions(
    request: &CheckRequest<'_>,
    named: &BTreeSet<Sha256>,
    report: &mut CheckReport,
    relative: &dyn Fn(&Path) -> String,
) -> io::Result<Vec<PathBuf>> {
    let mut remove = Vec::new();
    for entry in renditions::stored_renditions(request.store)? {
        let problem = match &entry {
            Err(path) => Some((
                path.clone(),
                "expected renditions/<video sha256>/<WxH>/".to_owned(),
            )),
            Ok(stored) if !named.contains(&stored.video) => Some((
                stored.dir.clone(),
                format!("frames of {}, which is not a stored blob", stored.video),
            )),
            Ok(stored) => {
                report.renditions += 1;
                renditions::check_rendition(&stored.dir, &stored.video, stored.size, request.blobs)
                    .map(|why| (stored.dir.clone(), why))
            }
        };
        if let Some((path, why)) = problem {
            report
                .renditions_damaged
                .push(format!("{}: {why}", relative(&path)));
            remove.push(path);
        }
    }
    for path in renditions::stale_partials(&layout::renditions_dir(request.store)) {
        report.renditions_partial.push(relative(&path));
        remove.push(path);
    }
    Ok(remove)
}

/// The blobs of `present` that no longer hash to their name, hashed on `jobs` threads.
fn damaged_blobs(
    blobs: &BlobStore,
    present: &[Sha256],
    jobs: usize,
    progress: &dyn Progress,
) -> Vec<Sha256> {
    progress.start(present.len() as u64);
    let next = AtomicUsize::new(0);
    let damaged = Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..jobs.max(1) {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(sha) = present.get(i) else { break };
                    // A blob that cannot be read is as damaged as one with other bytes.
                    if !blobs.verify(sha).unwrap_or(false) {
                        damaged.lock().unwrap_or_else(|e| e.into_inner()).push(*sha);
                    }
                    progress.advance(1, 0);
                }
            });
        }
    });
    progress.finish();
    let mut damaged = damaged.into_inner().unwrap_or_else(|e| e.into_inner());
    damaged.sort();
    damaged
}

/// Puts missing and damaged blobs back from `from`, and removes orphans and staging leftovers
/// (opening the store as its writer clears the staging folder).
async fn repair(
    request: &CheckRequest<'_>,
    report: &mut CheckReport,
    files: &[(PathBuf, Option<Sha256>)],
) -> Result<(), CheckError> {
    let store = Store::open(request.store, Access::Write).await?;
    let blobs = store.blobs().clone();
    report.repair = true;
    report.removed += report.staging.len();
    let wanted: BTreeSet<Sha256> = report
        .missing
        .iter()
        .chain(&report.damaged)
        .copied()
        .collect();
    let sources = match request.from {
        Some(from) if !wanted.is_empty() => sources_of(from, &wanted)?,
        _ => BTreeMap::new(),
    };
    for sha in &wanted {
        let Some(source) = sources.get(sha) else {
            report.unrepaired.push(*sha);
            continue;
        };
        let copied = (|| -> io::Result<()> {
            let mut staging = blobs.stage()?;
            io::copy(&mut open_regular(source)?, &mut staging)?;
            let staged = staging.finish()?;
            if staged.sha256 != *sha {
                return Err(io::Error::other("the file changed while it was copied"));
            }
            blobs.replace(staged)
        })();
        match copied {
            Ok(()) => {
                tracing::info!(blob = %sha, from = %source.display(), "blob put back");
                report.repaired.push(*sha);
            }
            Err(error) => {
                tracing::warn!(blob = %sha, from = %source.display(), %error, "blob not put back");
                report.unrepaired.push(*sha);
            }
        }
    }
    let orphan_paths: Vec<&PathBuf> = files
        .iter()
        .filter(|(path, _)| {
            let shown = path
                .strip_prefix(request.store)
                .unwrap_or(path)
                .display()
                .to_string();
            report.orphans.contains(&shown)
        })
        .map(|(path, _)| path)
        .collect();
    for path in orphan_paths {
        std::fs::remove_file(path).map_err(|source| CheckError::Io {
            action: "removing the orphan",
            path: path.clone(),
            source,
        })?;
        report.removed += 1;
    }
    store.close().await;
    Ok(())
}

/// The files under `from` whose content is one of `wanted`, by hash.
fn sources_of(
    from: &Path,
    wanted: &BTreeSet<Sha256>,
) -> Result<BTreeMap<Sha256, PathBuf>, CheckError> {
    let mut found = BTreeMap::new();
    for entry in walkdir::WalkDir::new(from).follow_links(false) {
        let entry = entry.map_err(|error| CheckError::Io {
            action: "reading",
            path: from.to_path_buf(),
            source: error.into(),
        })?;
        if !entry.file_type().is_file() {
            continue;
        }
        let Ok(file) = open_regular(entry.path()) else {
            continue;
        };
        let Ok((sha, _)) = Sha256::of_reader(file) else {
            continue;
        };
        if wanted.contains(&sha) {
            found
                .entry(sha)
                .or_insert_with(|| entry.path().to_path_buf());
        }
    }
    Ok(found)
}
