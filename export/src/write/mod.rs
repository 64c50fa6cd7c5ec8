//! Writes an export folder: split tables, published renditions stripped of private metadata,
//! the documents, and `SHA256SUMS`. The folder is built beside its destination and renamed
//! into place only when complete, so a failed export leaves nothing behind. Nothing written
//! depends on the time or the order of the run: the same release and benchmark give the same
//! bytes.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

use curator_schema::{
    BenchmarkId, BlobStore, FrameRendition, Rendition, Sha256, StillRendition, ViewRendition,
};
use serde::Serialize;

use crate::benchmarks::{Benchmark, Fold};
use crate::description::{Dataset, ExportRendition};
use crate::manifest::Manifest;

mod documents;
mod make;
mod place;
mod plan;
mod tables;

pub use plan::{rsm_columns, short_columns};

use make::make_files;
use place::{PARTIAL_MARK, move_into_place, remove_stale_partials};
use plan::plan_files;
use tables::{Tables, write_tables};

/// The published rendition of SHORT model views (SPEC §2).
pub const VIEW_RENDITION: (u32, u32) = (986, 653);

/// Gives the `computed` entries of `baselines.json`, given the folder being built (its files,
/// split tables and `benchmark.json` are written when it is called).
pub type ComputedBaselines<'a> =
    dyn Fn(&Path) -> Result<Vec<serde_json::Value>, BaselineFailure> + Sync + 'a;

/// Why the callback could not give the computed baselines: its own error, whatever crate it
/// comes from (scoring knows nothing of exports), kept whole as the export error's source.
pub type BaselineFailure = Box<dyn std::error::Error + Send + Sync>;

/// Options of an export.
#[derive(Debug, Clone)]
pub struct ExportOptions {
    pub out: PathBuf,
    pub jobs: usize,
    /// Hard-link files that need no change instead of copying them (same filesystem only).
    pub link: bool,
    /// The seed of seeded splits (recorded in `benchmark.json`).
    pub seed: u64,
    /// TS3's elevation, cm (recorded in `benchmark.json` for the TS3 benchmarks).
    pub ts3_elevation_cm: u16,
    /// The size of the pictures (SPEC §7, "Renditions").
    pub pictures: Pictures,
}

/// The pictures an export holds (SPEC §7, "Renditions"): RSM frames at the stored 208×117 or
/// made from each journey's video at another size, SHORT model views at 986×653 or as the
/// stored originals.
#[derive(Debug, Clone, Default)]
pub struct Pictures {
    /// RSM: what `--rendition` asked for.
    pub frame_rendition: FrameRendition,
    /// RSM: the frames made at that rendition, by journey record id (`C3-P04`); empty for the
    /// stored 208×117 frames. Every journey of the folds must be here when it is not.
    pub frames: BTreeMap<String, RenderedJourney>,
    /// SHORT: what `--views` asked for.
    pub views: ViewRendition,
    /// SHORT: what `--stills` asked for.
    pub stills: StillRendition,
}

/// A journey's frames at a rendition other than the stored one.
#[derive(Debug, Clone)]
pub struct RenderedJourney {
    pub size: Rendition,
    /// Each frame's file (outside the blob folder) and SHA-256, by frame index.
    pub frames: BTreeMap<usize, (PathBuf, Sha256)>,
}

impl Pictures {
    /// The rendition of an export of `dataset` with these pictures, as the documents name it.
    pub fn rendition(&self, dataset: Dataset) -> ExportRendition {
        match dataset {
            Dataset::Short => ExportRendition::of_views(self.views),
            Dataset::Rsm => match self.frame_rendition {
                FrameRendition::Size(size) => ExportRendition::of_size(size),
                FrameRendition::Native => {
                    let mut sizes: Vec<Rendition> = self.frames.values().map(|j| j.size).collect();
                    sizes.sort();
                    sizes.dedup();
                    ExportRendition {
                        asked: self.frame_rendition.to_string(),
                        sizes,
                    }
                }
            },
        }
    }

    /// Whether RSM frames come from [`Pictures::frames`] rather than the stored blobs.
    pub(crate) fn rendered_frames(&self) -> bool {
        self.frame_rendition != FrameRendition::STORED
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct ExportSummary {
    pub out: PathBuf,
    pub benchmark: BenchmarkId,
    pub release: String,
    pub folds: usize,
    /// Rows per role, over all folds.
    pub rows: BTreeMap<String, usize>,
    pub files: usize,
    pub bytes: u64,
    /// Files that had something removed (see `privacy.json`).
    pub stripped: usize,
    pub linked: usize,
    /// The size of its pictures: as asked (`1024x576`, `native`, `original`), and the sizes.
    pub rendition: String,
    pub rendition_sizes: Vec<Rendition>,
    /// SHORT: the query stills, `as-captured` or `jpeg` (`--stills`); absent for RSM.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stills: Option<StillRendition>,
    /// RSM at another rendition than the stored one: journey videos decoded for this export,
    /// and those whose frames the store's renditions cache already had.
    pub videos_decoded: usize,
    pub videos_cached: usize,
}

#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("{0} already exists: exports never overwrite; remove it or choose another --out")]
    Exists(PathBuf),
    #[error("{path}: {message}")]
    Io { path: PathBuf, message: String },
    #[error("stored blob {sha256} ({record}) is damaged: expected that SHA-256, found {found}")]
    Damaged {
        sha256: Sha256,
        found: Sha256,
        record: String,
    },
    #[error("{record}: {message}")]
    File { record: String, message: String },
    #[error(
        "{record}: making the {}×{} rendition: {source}",
        VIEW_RENDITION.0,
        VIEW_RENDITION.1
    )]
    Rendition {
        record: String,
        source: image::ImageError,
    },
    #[error(
        "--views {views}: {} model view(s) are not stored at {}, so no export was written \
         (the store holds each view at one size; export them with --views 986x653):\n  {}",
        .records.len(),
        .views.size(),
        .records.join("\n  ")
    )]
    ViewsMissing {
        views: ViewRendition,
        /// `prd001_e1_r00 (986×653)`, one per view that lacks the size.
        records: Vec<String>,
    },
    #[error("{path}: computing the baselines: {source}")]
    Baselines {
        path: PathBuf,
        source: BaselineFailure,
    },
    #[error("{} file(s) could not be exported, so no export was written:\n  {}", .0.len(), .0.join("\n  "))]
    Failed(Vec<String>),
}

fn io_error(path: &Path, e: impl std::fmt::Display) -> ExportError {
    ExportError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Writes the export of `folds` of `benchmark` from `manifest` to `options.out`.
pub fn write_export(
    blobs: &BlobStore,
    manifest: &Manifest,
    manifest_sha256: Sha256,
    benchmark: &Benchmark,
    folds: &[Fold],
    options: &ExportOptions,
    computed: &ComputedBaselines<'_>,
) -> Result<ExportSummary, ExportError> {
    let out = &options.out;
    if out.exists() {
        return Err(ExportError::Exists(out.clone()));
    }
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    fs::create_dir_all(&parent).map_err(|e| io_error(&parent, e))?;
    let name = out
        .file_name()
        .map_or_else(|| "export".into(), |n| n.to_string_lossy().into_owned());
    remove_stale_partials(&parent);
    let building = tempfile::Builder::new()
        .prefix(&format!(".{name}{PARTIAL_MARK}{}-", std::process::id()))
        .tempdir_in(&parent)
        .map_err(|e| io_error(&parent, e))?;
    let root = building.path().to_path_buf();

    let files = plan_files(manifest, folds, &options.pictures)?;
    let columns = match manifest.dataset {
        Dataset::Rsm => rsm_columns(),
        Dataset::Short => short_columns(),
    };

    // `made` is in path order: the plan is, and the workers' results come back in its order.
    let made = make_files(blobs, &root, &files, options)?;
    let Tables {
        tables,
        rows_per_role,
        fold_entries,
    } = write_tables(manifest, folds, &columns, &options.pictures, &root)?;

    documents::write_documents(
        &root,
        manifest,
        manifest_sha256,
        benchmark,
        options,
        computed,
        documents::Built {
            columns: &columns,
            tables: &tables,
            fold_entries,
            made: &made,
        },
    )?;

    move_into_place(building, out, &parent)?;
    let rendition = options.pictures.rendition(manifest.dataset);
    Ok(ExportSummary {
        out: out.clone(),
        benchmark: benchmark.id,
        release: manifest.name.clone(),
        folds: folds.len(),
        rows: rows_per_role,
        files: made.len(),
        bytes: made.iter().map(|m| m.file.bytes).sum(),
        stripped: made.iter().filter(|m| !m.removed.is_empty()).count(),
        linked: made.iter().filter(|m| m.linked).count(),
        rendition: rendition.asked,
        rendition_sizes: rendition.sizes,
        stills: (manifest.dataset == Dataset::Short).then_some(options.pictures.stills),
        videos_decoded: 0,
        videos_cached: 0,
    })
}
