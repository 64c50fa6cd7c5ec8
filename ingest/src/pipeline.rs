//! Ingest of SHORT trees: walk, read and hash in parallel, write from one writer in batches.
//!
//! Workers read each file once (hash, metadata and, for new content, a staged copy), and send
//! the result to the single writer. The writer publishes a batch of blobs (durable, then
//! renamed, then the names durable: two filesystem syncs per batch), and only then commits the
//! batch's rows in one transaction. A run killed at any point leaves either staged files (removed
//! by the next run), published blobs without rows (found by hash and reused by the next run), or
//! committed rows whose blobs are on disk; running again converges on the same store.

use std::collections::HashMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use curator_schema::media::{HEIF_NOT_BUILT, HEIF_STILL_TYPES};
use curator_schema::{
    BlobStore, DeviceSource, MediaMetadata, NewAsset, Placement, Product, ProductId, Sha256,
    Staged, Store, StoreError, Volunteer,
};
use serde::Serialize;

use crate::inspect::{IN_MEMORY_LIMIT, read_and_describe};
use crate::layout::{self, VOLUNTEER_FILE};

/// Which SPEC §4 tree is being ingested.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TreeKind {
    /// `<root>/prdNNN/prdNNN_eE_rRR.jpg` and masks.
    Models,
    /// `<root>/<volunteer>/<sighted|blindfolded>/prdNNN/<file>`.
    Queries,
}

/// A file that was not stored, and why.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Rejection {
    pub path: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub line: Option<u64>,
    pub reason: String,
}

/// The outcome of one ingest run.
#[derive(Debug, Clone, Default, Serialize)]
pub struct IngestSummary {
    /// Records added by this run.
    pub added: usize,
    /// Files whose record (same place, same bytes) was already stored.
    pub duplicates: usize,
    pub rejected: Vec<Rejection>,
    /// Files that are not contributions (`.DS_Store`, `Thumbs.db`, hidden files).
    pub ignored: Vec<String>,
    /// Blobs written by this run (content the store did not have).
    pub blobs_written: usize,
    /// Bytes of the blobs written.
    pub bytes_written: u64,
    /// Frames extracted from query videos (the VF queries) by this run.
    pub video_frames: usize,
    /// Query videos whose frames could not be extracted yet, and why (they stay pending and
    /// the next run tries again).
    pub videos_pending: Vec<Rejection>,
}

/// Progress reports for a terminal bar; every method has a do-nothing default.
pub trait Progress: Send + Sync {
    fn start(&self, _total_files: u64) {}
    fn advance(&self, _files: u64, _bytes: u64) {}
    fn finish(&self) {}
}

/// Progress that goes nowhere.
#[derive(Debug, Default)]
pub struct NoProgress;
impl Progress for NoProgress {}

/// Settings of one ingest run.
#[derive(Debug, Clone)]
pub struct IngestOptions {
    /// Reader threads.
    pub jobs: usize,
    /// Records per transaction (and blobs per durability sync).
    pub batch_files: usize,
    /// Staged bytes per batch, so that a batch of large files is synced sooner.
    pub batch_bytes: u64,
}

impl Default for IngestOptions {
    fn default() -> Self {
        Self {
            jobs: std::thread::available_parallelism().map_or(2, |n| n.get()),
            batch_files: 1000,
            batch_bytes: 256 * 1024 * 1024,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum IngestError {
    #[error("{path}: not a folder")]
    NotAFolder { path: PathBuf },
    #[error("{path}: {source}")]
    Catalogue {
        path: PathBuf,
        source: layout::LayoutError,
    },
    #[error("the product catalogue is empty: run `curator ingest products products.csv` first")]
    NoCatalogue,
    #[error("writing to the blob folder of {store}: {source}")]
    Blobs {
        store: PathBuf,
        source: std::io::Error,
    },
    #[error(
        "the disk holding the store {store} is full (while copying {path}): the files of the \
         unfinished batch were not kept; free some space and run the ingest again (files \
         already stored are not copied twice)"
    )]
    OutOfSpace { store: PathBuf, path: String },
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// Whether an error writing into the store means its disk (or the user's quota) is full: that
/// is a failure of the store, not of the file being copied, and stops the batch.
pub fn out_of_space(error: &std::io::Error) -> bool {
    matches!(
        error.kind(),
        std::io::ErrorKind::StorageFull | std::io::ErrorKind::QuotaExceeded
    )
}

/// What `ingest products` changed.
#[derive(Debug, Clone, Default, Serialize)]
pub struct CatalogueSummary {
    pub added: usize,
    pub updated: usize,
    pub unchanged: usize,
    pub rejected: Vec<Rejection>,
}

/// Reads `products.csv` and writes its valid rows to the catalogue.
pub async fn ingest_products(store: &Store, path: &Path) -> Result<CatalogueSummary, IngestError> {
    let (products, errors) =
        layout::read_products_csv(path).map_err(|source| IngestError::Catalogue {
            path: path.to_path_buf(),
            source,
        })?;
    let change = store.upsert_products(&products).await?;
    Ok(CatalogueSummary {
        added: change.added,
        updated: change.updated,
        unchanged: change.unchanged,
        rejected: errors
            .into_iter()
            .map(|e| Rejection {
                path: path.display().to_string(),
                line: Some(e.line),
                reason: e.reason,
            })
            .collect(),
    })
}

/// A worker's verdict on one file.
enum Outcome {
    Ready {
        asset: Box<NewAsset>,
        staged: Option<Staged>,
    },
    Rejected(Rejection),
    Ignored(String),
    /// The store's disk is full: the batch stops.
    OutOfSpace(String),
}

/// Ingests the tree at `root`.
pub async fn ingest_tree(
    store: &Store,
    kind: TreeKind,
    root: &Path,
    options: &IngestOptions,
    progress: &dyn Progress,
) -> Result<IngestSummary, IngestError> {
    if !root.is_dir() {
        return Err(IngestError::NotAFolder {
            path: root.to_path_buf(),
        });
    }
    let products = store.products().await?;
    if products.is_empty() {
        return Err(IngestError::NoCatalogue);
    }
    let mut summary = IngestSummary::default();

    // Volunteers' declarations come first: a photo without EXIF takes its phone from them.
    let mut volunteers = HashMap::new();
    if kind == TreeKind::Queries {
        for (volunteer, path) in volunteer_files(root) {
            match layout::read_volunteer_file(&volunteer, &path) {
                Ok(declared) => {
                    store.upsert_volunteer(&declared).await?;
                    volunteers.insert(volunteer, declared);
                }
                Err(error) => summary.rejected.push(Rejection {
                    path: path.display().to_string(),
                    line: None,
                    reason: error.to_string(),
                }),
            }
        }
    }

    // Counting first costs one cheap walk and gives the progress bar its length.
    let total = walk(root)
        .filter(|entry| entry.as_ref().map_or(true, |e| !e.file_type().is_dir()))
        .count();
    progress.start(total as u64);

    // Walker thread → bounded channel → reader threads → bounded channel → this task, the only
    // writer. The bounds keep memory flat whatever the size of the tree.
    let jobs = options.jobs.max(1);
    let (path_sender, path_receiver) =
        crossbeam_channel::bounded::<walkdir::Result<walkdir::DirEntry>>(jobs * 64);
    let (outcome_sender, mut outcome_receiver) = tokio::sync::mpsc::channel::<Outcome>(jobs * 64);
    let context = Arc::new(WorkerContext {
        blobs: store.blobs().clone(),
        kind,
        root: root.to_path_buf(),
        products,
        volunteers,
    });
    let mut threads = Vec::with_capacity(jobs + 1);
    let walk_root = root.to_path_buf();
    threads.push(std::thread::spawn(move || {
        for entry in walk(&walk_root) {
            if path_sender.send(entry).is_err() {
                break;
            }
        }
    }));
    for _ in 0..jobs {
        let receiver = path_receiver.clone();
        let sender = outcome_sender.clone();
        let context = Arc::clone(&context);
        threads.push(std::thread::spawn(move || {
            for entry in receiver {
                let Some(outcome) = context.examine(entry) else {
                    continue;
                };
                if sender.blocking_send(outcome).is_err() {
                    break;
                }
            }
        }));
    }
    drop(outcome_sender);
    drop(path_receiver);

    let result = write_outcomes(
        store,
        &mut outcome_receiver,
        options,
        progress,
        &mut summary,
    )
    .await;
    // On failure, closing the channel stops the readers at their next file; their staged files
    // are temporary files and vanish with them.
    drop(outcome_receiver);
    for thread in threads {
        if thread.join().is_err() {
            tracing::error!("a reader thread panicked");
        }
    }
    progress.finish();
    result?;
    if kind == TreeKind::Queries {
        extract_query_video_frames(store, &mut summary).await?;
    }
    summary.rejected.sort_by(|a, b| a.path.cmp(&b.path));
    summary.ignored.sort();
    Ok(summary)
}

fn walk(root: &Path) -> impl Iterator<Item = walkdir::Result<walkdir::DirEntry>> {
    walkdir::WalkDir::new(root)
        .follow_links(false)
        .sort_by_file_name()
        .into_iter()
}

/// `(volunteer, path)` of every `<root>/<volunteer>/volunteer.toml`.
fn volunteer_files(root: &Path) -> Vec<(String, PathBuf)> {
    let Ok(entries) = fs::read_dir(root) else {
        return Vec::new();
    };
    let mut found: Vec<(String, PathBuf)> = entries
        .filter_map(Result::ok)
        .filter_map(|entry| {
            let path = entry.path().join(VOLUNTEER_FILE);
            let name = entry.file_name().to_str()?.to_string();
            path.is_file().then_some((name, path))
        })
        .collect();
    found.sort();
    found
}

struct WorkerContext {
    blobs: BlobStore,
    kind: TreeKind,
    root: PathBuf,
    products: HashMap<ProductId, Product>,
    volunteers: HashMap<String, Volunteer>,
}

impl WorkerContext {
    /// Reads one walked entry and decides what becomes of it. Folders yield nothing.
    fn examine(&self, entry: walkdir::Result<walkdir::DirEntry>) -> Option<Outcome> {
        let entry = match entry {
            Ok(entry) => entry,
            Err(error) => {
                let path = error
                    .path()
                    .map_or_else(|| self.root.to_path_buf(), Path::to_path_buf);
                return Some(Outcome::Rejected(Rejection {
                    path: path.display().to_string(),
                    line: None,
                    reason: format!(
                        "cannot read: {}",
                        error
                            .io_error()
                            .map_or_else(|| error.to_string(), ToString::to_string)
                    ),
                }));
            }
        };
        let path = entry.path();
        let reject = |reason: String| {
            Some(Outcome::Rejected(Rejection {
                path: path.display().to_string(),
                line: None,
                reason,
            }))
        };
        if entry.file_type().is_dir() {
            return None;
        }
        if entry.file_type().is_symlink() {
            return reject("is a symbolic link: copy the file itself into the tree".into());
        }
        if !entry.file_type().is_file() {
            return reject(format!(
                "is {}, not a regular file: only regular files are read",
                crate::inspect::not_regular_kind(entry.file_type())
            ));
        }
        let file_name = entry.file_name().to_string_lossy();
        if layout::is_clutter(&file_name) {
            return Some(Outcome::Ignored(path.display().to_string()));
        }
        let Some(relative) = relative_path(&self.root, path) else {
            return reject("the path is not valid UTF-8".into());
        };
        if let Some(c) = relative.chars().find(|c| c.is_control()) {
            return reject(format!(
                "the path holds a control character (U+{:04X}): names with line breaks or \
                 other control characters break the lists and checksums a release is \
                 published with; rename the file",
                u32::from(c)
            ));
        }
        if self.kind == TreeKind::Queries
            && relative.ends_with(VOLUNTEER_FILE)
            && relative.matches('/').count() == 1
        {
            // Already read before the walk.
            return None;
        }
        let place = match self.place(&relative) {
            Ok(place) => place,
            Err(error) => return reject(error.to_string()),
        };
        let read = match read_and_describe(path) {
            Ok(read) => read,
            Err(error) => return reject(format!("cannot read: {error}")),
        };
        if let Some(error) = &read.metadata.error {
            return reject(error.clone());
        }
        let (role, product_id) = match &place {
            Placement::Model {
                role, product_id, ..
            }
            | Placement::Query {
                role, product_id, ..
            } => (*role, *product_id),
        };
        if !self.products.contains_key(&product_id) {
            return reject(format!("product {product_id} is not in the catalogue"));
        }
        if let Err(error) =
            layout::check_content(&relative, role, read.metadata.media_type.as_deref())
        {
            return reject(error.to_string());
        }
        // Without libheif nothing could check a HEIC still's pixels or make its renditions.
        if !cfg!(feature = "heif")
            && read
                .metadata
                .media_type
                .as_deref()
                .is_some_and(|t| HEIF_STILL_TYPES.contains(&t))
        {
            return reject(HEIF_NOT_BUILT.to_owned());
        }
        let placement = self.with_device(place, &read.metadata);
        // Content the store already has is not copied again: that is what makes a re-run cheap.
        // Its stored copy is hashed once more, though: a copy damaged on disk is replaced from
        // this file instead of being trusted for ever.
        let staged = if self.blobs.contains(&read.sha256) {
            if !self.blobs.verify(&read.sha256).unwrap_or(false) {
                match self.stage(path, read.content.as_deref()) {
                    Ok(staged) if staged.sha256 == read.sha256 => {
                        if let Err(error) = self.blobs.replace(staged) {
                            return reject(format!(
                                "the store's copy of this file is damaged and cannot be \
                                 replaced: {error}"
                            ));
                        }
                        tracing::warn!(
                            blob = %read.sha256,
                            path = %relative,
                            "the stored copy was damaged; replaced from this file"
                        );
                    }
                    Ok(_) => return reject("the file changed while it was being read".into()),
                    Err(error) if out_of_space(&error) => {
                        return Some(Outcome::OutOfSpace(relative));
                    }
                    Err(error) => return reject(format!("cannot copy into the store: {error}")),
                }
            }
            None
        } else {
            match self.stage(path, read.content.as_deref()) {
                Ok(staged) if staged.sha256 == read.sha256 => Some(staged),
                Ok(_) => return reject("the file changed while it was being read".into()),
                Err(error) if out_of_space(&error) => return Some(Outcome::OutOfSpace(relative)),
                Err(error) => return reject(format!("cannot copy into the store: {error}")),
            }
        };
        Some(Outcome::Ready {
            asset: Box::new(NewAsset {
                sha256: read.sha256,
                bytes: read.bytes,
                metadata: read.metadata,
                source_path: relative,
                placement,
            }),
            staged,
        })
    }

    fn place(&self, relative: &str) -> Result<Placement, layout::LayoutError> {
        match self.kind {
            TreeKind::Models => {
                let place = layout::parse_model_path(relative)?;
                Ok(Placement::Model {
                    role: place.role,
                    product_id: place.product_id,
                    elevation: place.elevation,
                    rotation: place.rotation,
                })
            }
            TreeKind::Queries => {
                let place = layout::parse_query_path(relative)?;
                Ok(Placement::Query {
                    role: place.role,
                    product_id: place.product_id,
                    volunteer: place.volunteer,
                    condition: place.condition,
                    device_make: None,
                    device_model: None,
                    device_source: None,
                })
            }
        }
    }

    /// Fills a query's phone from its metadata, or from the volunteer's declaration.
    fn with_device(&self, placement: Placement, metadata: &MediaMetadata) -> Placement {
        let Placement::Query {
            role,
            product_id,
            volunteer,
            condition,
            ..
        } = placement
        else {
            return placement;
        };
        let (device_make, device_model, device_source) =
            if metadata.camera_make.is_some() || metadata.camera_model.is_some() {
                (
                    metadata.camera_make.clone(),
                    metadata.camera_model.clone(),
                    Some(DeviceSource::Metadata),
                )
            } else if let Some(declared) = self
                .volunteers
                .get(&volunteer)
                .filter(|v| v.phone_make.is_some() || v.phone_model.is_some())
            {
                (
                    declared.phone_make.clone(),
                    declared.phone_model.clone(),
                    Some(DeviceSource::Declared),
                )
            } else {
                (None, None, None)
            };
        Placement::Query {
            role,
            product_id,
            volunteer,
            condition,
            device_make,
            device_model,
            device_source,
        }
    }

    /// Copies the file into staging: from memory when it was read whole, else streamed again.
    fn stage(&self, path: &Path, content: Option<&[u8]>) -> std::io::Result<Staged> {
        let blobs = &self.blobs;
        match content {
            Some(bytes) => blobs.stage_bytes(bytes),
            None => {
                // Only files above IN_MEMORY_LIMIT get here; the staged copy is hashed again as
                // it is written, and a mismatch means the file changed under us.
                debug_assert!(fs::metadata(path).map_or(true, |m| m.len() > IN_MEMORY_LIMIT));
                let mut staging = blobs.stage()?;
                std::io::copy(&mut crate::inspect::open_regular(path)?, &mut staging)?;
                staging.finish()
            }
        }
    }
}

/// `root`-relative path with `/` separators, or `None` when it is not UTF-8.
fn relative_path(root: &Path, path: &Path) -> Option<String> {
    let relative = path.strip_prefix(root).ok()?;
    let mut parts = Vec::new();
    for component in relative.components() {
        parts.push(component.as_os_str().to_str()?);
    }
    Some(parts.join("/"))
}

/// The single writer: batches outcomes, publishes their blobs, then commits their rows.
async fn write_outcomes(
    store: &Store,
    receiver: &mut tokio::sync::mpsc::Receiver<Outcome>,
    options: &IngestOptions,
    progress: &dyn Progress,
    summary: &mut IngestSummary,
) -> Result<(), IngestError> {
    let mut batch = Batch::default();
    loop {
        let outcome = match tokio::time::timeout(QUIET_SPELL, receiver.recv()).await {
            Ok(Some(outcome)) => outcome,
            Ok(None) => break,
            // A quiet spell (slow disk, a huge file): commit what is ready so that a kill loses
            // little work.
            Err(_elapsed) => {
                batch.flush(store, summary).await?;
                continue;
            }
        };
        match outcome {
            Outcome::Ready { asset, staged } => {
                progress.advance(1, asset.bytes);
                if let Some(staged) = &staged {
                    batch.staged_bytes += staged.bytes;
                }
                batch.items.push((*asset, staged));
                if batch.items.len() >= options.batch_files
                    || batch.staged_bytes >= options.batch_bytes
                {
                    batch.flush(store, summary).await?;
                }
            }
            Outcome::Rejected(rejection) => {
                progress.advance(1, 0);
                summary.rejected.push(rejection);
            }
            Outcome::Ignored(path) => {
                progress.advance(1, 0);
                summary.ignored.push(path);
            }
            Outcome::OutOfSpace(path) => {
                return Err(IngestError::OutOfSpace {
                    store: store.root().to_path_buf(),
                    path,
                });
            }
        }
    }
    batch.flush(store, summary).await
}

/// How long the writer waits for more files before committing a partial batch.
const QUIET_SPELL: Duration = Duration::from_millis(250);

#[derive(Default)]
struct Batch {
    items: Vec<(NewAsset, Option<Staged>)>,
    staged_bytes: u64,
}

impl Batch {
    async fn flush(
        &mut self,
        store: &Store,
        summary: &mut IngestSummary,
    ) -> Result<(), IngestError> {
        if self.items.is_empty() {
            return Ok(());
        }
        let items = std::mem::take(&mut self.items);
        self.staged_bytes = 0;
        let mut assets = Vec::with_capacity(items.len());
        let mut staged = Vec::new();
        for (asset, stage) in items {
            if let Some(stage) = stage {
                staged.push(stage);
            }
            assets.push(asset);
        }
        let sizes: Vec<(Sha256, u64)> = staged.iter().map(|s| (s.sha256, s.bytes)).collect();
        let blobs = store.blobs().clone();
        let blob_error = |source: std::io::Error| {
            if out_of_space(&source) {
                IngestError::OutOfSpace {
                    store: store.root().to_path_buf(),
                    path: format!("a batch of {} files", sizes.len()),
                }
            } else {
                IngestError::Blobs {
                    store: store.root().to_path_buf(),
                    source,
                }
            }
        };
        // Publishing syncs the filesystem: keep it off the async workers.
        let fresh = tokio::task::spawn_blocking(move || blobs.publish(staged))
            .await
            .map_err(|error| blob_error(std::io::Error::other(error)))?
            .map_err(blob_error)?;
        let mut published = Vec::new();
        for (is_new, (sha256, bytes)) in fresh.iter().zip(&sizes) {
            if *is_new {
                summary.blobs_written += 1;
                summary.bytes_written += bytes;
                published.push(*sha256);
            }
        }
        // Rows commit only now that every blob they name is durable under its name.
        let added = match store.insert_assets(&assets).await {
            Ok(added) => added,
            Err(error) => {
                // The rows did not commit (a full disk fills the database too): the blobs
                // published for them alone would be orphans, so they go again.
                if let Err(removal) = store.blobs().withdraw(&published) {
                    tracing::warn!(
                        blobs = published.len(),
                        "removing the blobs of a batch that did not commit: {removal}; \
                         `curator check --repair` removes what is left"
                    );
                }
                return Err(error.into());
            }
        };
        summary.added += added;
        summary.duplicates += assets.len() - added;
        Ok(())
    }
}

/// Extracts the frames of every query video still pending (from this run or an earlier one):
/// each frame becomes a blob at the video's coded size, linked to its video and index. A video
/// that cannot be decoded (no ffmpeg, a damaged stream) stays pending with the reason.
async fn extract_query_video_frames(
    store: &Store,
    summary: &mut IngestSummary,
) -> Result<(), IngestError> {
    let pending = store.videos_pending_frames().await?;
    if pending.is_empty() {
        return Ok(());
    }
    let paths: HashMap<i64, String> = store
        .asset_paths(&pending.iter().map(|(id, _)| *id).collect::<Vec<_>>())
        .await?;
    let blob_error = |source| IngestError::Blobs {
        store: store.root().to_path_buf(),
        source,
    };
    for (asset_id, sha256) in pending {
        let label = paths
            .get(&asset_id)
            .cloned()
            .unwrap_or_else(|| format!("asset {asset_id}"));
        let video_path = store.blobs().path_for(&sha256);
        let blobs = store.blobs().clone();
        let extracted =
            tokio::task::spawn_blocking(move || extract_video_blobs(&blobs, &video_path))
                .await
                .map_err(|e| blob_error(std::io::Error::other(e)))?;
        match extracted {
            Ok((frames, staged)) => {
                let publish_blobs = store.blobs().clone();
                tokio::task::spawn_blocking(move || publish_blobs.publish(staged))
                    .await
                    .map_err(|e| blob_error(std::io::Error::other(e)))?
                    .map_err(blob_error)?;
                store.insert_video_frames(asset_id, &frames).await?;
                summary.video_frames += frames.len();
            }
            Err(error) => summary.videos_pending.push(Rejection {
                path: label,
                line: None,
                reason: error.to_string(),
            }),
        }
    }
    Ok(())
}

/// Why the frames of a stored query video could not be had; the video stays pending.
#[derive(Debug, thiserror::Error)]
enum VideoFramesError {
    #[error(transparent)]
    Video(#[from] crate::video::VideoError),
    #[error("the video track does not give its pixel size")]
    NoPixelSize,
    #[error("cannot create a scratch folder: {source}")]
    Scratch { source: std::io::Error },
    #[error("cannot read a decoded frame: {source}")]
    ReadFrame { source: std::io::Error },
    #[error("cannot stage a frame: {source}")]
    Stage { source: std::io::Error },
}

/// Decodes one stored video into staged frame blobs. Runs on a blocking thread.
fn extract_video_blobs(
    blobs: &BlobStore,
    video_path: &Path,
) -> Result<(Vec<curator_schema::NewFrame>, Vec<Staged>), VideoFramesError> {
    let info = crate::video::read_video_path(video_path)?;
    let (Some(width), Some(height)) = (info.width, info.height) else {
        return Err(VideoFramesError::NoPixelSize);
    };
    let scratch = tempfile::Builder::new()
        .prefix("frames-")
        .tempdir_in(blobs.tmp_dir())
        .map_err(|source| VideoFramesError::Scratch { source })?;
    let extracted = crate::video::extract_frames(video_path, scratch.path(), width, height)?;
    let mut frames = Vec::with_capacity(extracted.len());
    let mut staged = Vec::new();
    for frame in extracted {
        let bytes =
            fs::read(&frame.path).map_err(|source| VideoFramesError::ReadFrame { source })?;
        let sha256 = curator_schema::Sha256::of_bytes(&bytes);
        let metadata =
            crate::metadata::describe(&mut std::io::Cursor::new(&bytes[..]), bytes.len() as u64);
        if !blobs.contains(&sha256) {
            staged.push(
                blobs
                    .stage_bytes(&bytes)
                    .map_err(|source| VideoFramesError::Stage { source })?,
            );
        }
        frames.push(curator_schema::NewFrame {
            index: frame.index,
            pts_s: frame.pts_s,
            blob: curator_schema::BlobRef {
                sha256,
                bytes: bytes.len() as u64,
                metadata,
            },
            motion_energy: None,
        });
    }
    Ok((frames, staged))
}
