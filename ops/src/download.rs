//! Export downloads: the export of a release as one benchmark, as an uncompressed tar of one
//! folder (`<release>-<benchmark>/`), built once into the store's `exports-cache/` and kept for
//! the next download: a release never changes, so neither does its export.
//!
//! The export itself is `curator_export`'s, with the baseline scores stored with the release.
//! An RSM export at another rendition than the stored 208×117 (`?rendition=`) is its own tar,
//! `<release>-<benchmark>-<WxH|native>/`.

use std::fs::File;
use std::io::{self, BufWriter};
use std::path::Path;

use curator_export::prepare::{PrepareError, find_release};
use curator_schema::{BenchmarkId, FrameRendition, layout};

use crate::curation::Curation;
use crate::export::{ExportError, ExportRequest, export};

/// Why an export could not be downloaded.
#[derive(Debug, thiserror::Error)]
pub enum DownloadError {
    /// No such release, or the benchmark does not apply to the release.
    #[error(transparent)]
    Prepare(#[from] PrepareError),
    /// The export cannot be had at the asked rendition (a SHORT benchmark, a journey without
    /// a video, a size above a video's own).
    #[error("{0}")]
    RenditionUnavailable(String),
    #[error("writing the export {folder}: {source}")]
    Export {
        folder: String,
        source: Box<ExportError>,
    },
    #[error("{action} the export tar {folder}: {source}")]
    Io {
        action: &'static str,
        folder: String,
        source: io::Error,
    },
}

/// An export tar ready to be sent.
#[derive(Debug)]
pub struct ExportTar {
    /// The folder inside the tar, and the tar's name without `.tar`.
    pub folder: String,
    pub file: File,
    pub length: u64,
}

/// The tar of release `name` exported as `benchmark`, built on the first download.
pub async fn export_tar(
    curation: &Curation,
    name: &str,
    benchmark: BenchmarkId,
    rendition: Option<FrameRendition>,
) -> Result<ExportTar, DownloadError> {
    let (row, manifest) = find_release(curation.reader(), name).await?;
    // The default rendition keeps the tar's name it always had.
    let rendition = rendition.filter(|r| *r != FrameRendition::STORED);
    let folder = match rendition {
        None => format!("{}-{}", row.name, benchmark),
        Some(rendition) => format!("{}-{}-{rendition}", row.name, benchmark),
    };
    // The export leaves out the records of volunteers who withdrew their consent since the
    // release, so a tar built before a withdrawal is not the one to send after it: the cached
    // tar's name carries the set of records left out.
    let withdrawn: std::collections::BTreeSet<String> = curation
        .reader()
        .withdrawals()
        .await
        .map_err(|e| DownloadError::Prepare(PrepareError::Store(e)))?
        .into_iter()
        .map(|w| w.volunteer)
        .collect();
    let left_out = manifest.records_of(&withdrawn);
    let cached = if left_out.is_empty() {
        folder.clone()
    } else {
        let digest = curator_schema::Sha256::of_bytes(left_out.join("\n").as_bytes()).to_hex();
        format!("{folder}.without-{}", &digest[..16])
    };
    let root = curation.store().root();
    let tar_path = layout::export_tar(root, &cached);
    if !tar_path.is_file() {
        // Exports read only the release's manifest and blobs, which never change: no need to
        // wait for ingests, only for another download building the same file.
        let _guard = curation.export_guard().await;
        if !tar_path.is_file() {
            build_export_tar(curation, name, benchmark, rendition, &folder, &cached).await?;
        }
    }
    let file = File::open(&tar_path).map_err(io_error("opening", &folder))?;
    let length = file
        .metadata()
        .map_err(io_error("measuring", &folder))?
        .len();
    Ok(ExportTar {
        folder,
        file,
        length,
    })
}

/// Makes the export (with the baseline scores stored with the release, computing none) in a
/// scratch folder of the cache, tars it, syncs the tar and renames it into place, so that a
/// tar under its name is always whole.
async fn build_export_tar(
    curation: &Curation,
    name: &str,
    benchmark: BenchmarkId,
    rendition: Option<FrameRendition>,
    folder: &str,
    cached: &str,
) -> Result<(), DownloadError> {
    let io_error = |action| io_error(action, folder);
    let root = curation.store().root().to_path_buf();
    let cache = layout::exports_cache_dir(&root);
    std::fs::create_dir_all(&cache).map_err(io_error("creating the folder of"))?;
    let scratch = tempfile::Builder::new()
        .prefix(".export-")
        .tempdir_in(&cache)
        .map_err(io_error("creating the scratch folder of"))?;
    let out = scratch.path().join(folder);
    let request = ExportRequest {
        release: name,
        benchmark,
        out: &out,
        seed: 0,
        link: true,
        with_baselines: false,
        include_withdrawn: false,
        jobs: 2,
        rendition,
        views: None,
        stills: None,
        ts3_elevation_cm: None,
    };
    export(curation.reader(), &request)
        .await
        .map_err(|source| match source {
            ExportError::Prepare(error) => DownloadError::Prepare(error),
            error @ (ExportError::FlagNotForBenchmark { .. }
            | ExportError::RenditionUnavailable { .. }) => {
                DownloadError::RenditionUnavailable(error.to_string())
            }
            source => DownloadError::Export {
                folder: folder.to_string(),
                source: Box::new(source),
            },
        })?;
    let folder = folder.to_string();
    let cached = cached.to_string();
    tokio::task::spawn_blocking(move || tar_into_place(&scratch, &out, &root, &folder, &cached))
        .await
        .map_err(|e| io_error("building")(io::Error::other(e)))?
}

/// What a failed file operation on the export tar of `folder` becomes.
fn io_error(action: &'static str, folder: &str) -> impl FnOnce(io::Error) -> DownloadError {
    let folder = folder.to_string();
    move |source| DownloadError::Io {
        action,
        folder,
        source,
    }
}

/// Tars the finished export folder `out` and renames the tar into the cache.
fn tar_into_place(
    scratch: &tempfile::TempDir,
    out: &Path,
    root: &Path,
    folder: &str,
    cached: &str,
) -> Result<(), DownloadError> {
    let io_error = |action| io_error(action, folder);
    let tar_temp = scratch.path().join("export.tar");
    let file = File::create(&tar_temp).map_err(io_error("creating"))?;
    let mut builder = tar::Builder::new(BufWriter::new(file));
    builder.follow_symlinks(false);
    builder.mode(tar::HeaderMode::Deterministic);
    builder
        .append_dir_all(folder, out)
        .map_err(io_error("writing"))?;
    let writer = builder.into_inner().map_err(io_error("writing"))?;
    let file = writer
        .into_inner()
        .map_err(|e| io_error("writing")(e.into_error()))?;
    file.sync_all().map_err(io_error("syncing"))?;
    curator_schema::durable::rename_into_place(&tar_temp, &layout::export_tar(root, cached))
        .map_err(io_error("renaming"))
}
