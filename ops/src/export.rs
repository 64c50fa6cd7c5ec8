//! Exporting one benchmark of a release to a folder, with or without computing the reference
//! baselines on it. Scores the store already has for the release and benchmark are always
//! listed in `baselines.json`; freshly computed ones are stored so that the next export reuses
//! them. Used by `curator export`, `curator baseline` (on a scratch export) and the demo.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::sync::Mutex;

use curator_evaluate::export_dir::load_export;
use curator_evaluate::run::Method;
use curator_export::manifest::Manifest;
use curator_export::prepare::{PrepareError, PreparedExport, prepare_export};
use curator_export::write::BaselineFailure;
use curator_export::write::{
    ExportOptions, ExportSummary, Pictures, RenderedJourney, write_export,
};
use curator_export::{
    Dataset,
    benchmarks::{Fold, FoldParameters},
};
use curator_ingest::renditions::{self, RenditionError};
use curator_schema::{
    Access, BenchmarkId, FrameRendition, Rendition, StillRendition, Store, StoreError,
    ViewRendition,
};

use crate::scores::{self, EntryKey};

/// Why an export was not made.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error(transparent)]
    Prepare(#[from] PrepareError),
    #[error(transparent)]
    Write(#[from] curator_export::write::ExportError),
    #[error(transparent)]
    Store(#[from] StoreError),
    /// `--rendition` for a SHORT benchmark, or `--views` for an RSM one.
    #[error("{flag} applies to {dataset} benchmarks only; {benchmark} is not one ({other})")]
    FlagNotForBenchmark {
        flag: &'static str,
        dataset: &'static str,
        benchmark: BenchmarkId,
        other: &'static str,
    },
    /// Baseline scores are computed and kept for the default renditions only.
    #[error(
        "--with-baselines computes the scores kept with the release, which are measured on \
         the default {default} pictures: export without --rendition/--views/--stills to compute them"
    )]
    BaselinesAtRendition { default: Rendition },
    /// Journeys that cannot give frames at the asked rendition.
    #[error(
        "--rendition {rendition}: {} journey(s) cannot give frames at this rendition, so no \
         export was written:\n  {}",
        .journeys.len(),
        .journeys.join("\n  ")
    )]
    RenditionUnavailable {
        rendition: FrameRendition,
        /// `C3-P04: ingested from a frames/ folder, …`, one per journey.
        journeys: Vec<String>,
    },
    #[error("journey {journey}: making its frames at {rendition}: {source}")]
    Rendition {
        journey: String,
        /// The size, or `native`.
        rendition: String,
        source: RenditionError,
    },
    #[error(
        "journey {journey}: frame {index} is at {release_pts_s} s in the release but the \
         video's frame {index} decodes at {video_pts_s} s; the frames cannot be matched"
    )]
    FrameMismatch {
        journey: String,
        index: usize,
        release_pts_s: f64,
        video_pts_s: f64,
    },
}

/// What to export, and how.
#[derive(Debug, Clone)]
pub struct ExportRequest<'a> {
    /// The release's name, like `short-1.0.0`.
    pub release: &'a str,
    pub benchmark: BenchmarkId,
    /// The folder to create; it must not exist.
    pub out: &'a Path,
    /// Seed of seeded splits.
    pub seed: u64,
    /// Hard-link the files that need no change instead of copying them.
    pub link: bool,
    /// Compute the reference baselines that the store has no scores of for this release and
    /// benchmark (stored ones are always included).
    pub with_baselines: bool,
    /// Keep the records of volunteers who withdrew their consent (maintainers' audits).
    pub include_withdrawn: bool,
    pub jobs: usize,
    /// RSM: the frames' rendition (`--rendition`); `None` for the stored 208×117.
    pub rendition: Option<FrameRendition>,
    /// SHORT: the model views' rendition (`--views`); `None` for 986×653.
    pub views: Option<ViewRendition>,
    /// SHORT: the query stills (`--stills`); `None` for as captured.
    pub stills: Option<StillRendition>,
    /// SHORT: TS3's elevation in cm (`--ts3-elevation`); `None` for the default 47 cm.
    pub ts3_elevation_cm: Option<u16>,
}

impl ExportRequest<'_> {
    /// How the store must be opened: computing baselines stores their scores, so it needs
    /// the writer's lock; a plain export only reads.
    pub fn access(&self) -> Access {
        if self.with_baselines {
            Access::Write
        } else {
            Access::Read
        }
    }
}

/// A finished export.
#[derive(Debug, Clone)]
pub struct ExportOutcome {
    pub summary: ExportSummary,
    /// The `computed` entries of its `baselines.json`, sorted by method.
    pub computed: Vec<serde_json::Value>,
    /// How many published figures its `baselines.json` lists beside them.
    pub published: usize,
    /// The release's row id and creation date (from its manifest).
    pub release_id: i64,
    pub release_date: String,
    /// The seed the splits depend on (0 unless the benchmark's splits are seeded).
    pub split_seed: u64,
    /// Records of the release whose volunteers withdrew their consent since: left out of the
    /// export unless `withdrawn_included`.
    pub withdrawn: Vec<String>,
    pub withdrawn_included: bool,
}

/// The reference methods a full set of computed baselines holds.
const REFERENCE_METHODS: [Method; 2] = [Method::Random, Method::Appearance];

/// Makes one export. With `with_baselines`, the reference methods the store has no scores of
/// are run on the export being built, and their scores are stored after it is in place.
pub async fn export(
    store: &Store,
    request: &ExportRequest<'_>,
) -> Result<ExportOutcome, ExportError> {
    let dataset = request.benchmark.dataset();
    let (flag, other) = match (dataset, request.rendition, request.views, request.stills) {
        (Dataset::Short, Some(_), _, _) => (
            Some(("--rendition", "rsm")),
            "SHORT takes --views and --stills",
        ),
        (Dataset::Rsm, _, Some(_), _) => (Some(("--views", "short")), "RSM takes --rendition"),
        (Dataset::Rsm, _, _, Some(_)) => (Some(("--stills", "short")), "RSM takes --rendition"),
        _ => (None, ""),
    };
    if let Some((flag, dataset)) = flag {
        return Err(ExportError::FlagNotForBenchmark {
            flag,
            dataset,
            benchmark: request.benchmark,
            other,
        });
    }
    let frame_rendition = request.rendition.unwrap_or_default();
    let views = request.views.unwrap_or_default();
    let stills = request.stills.unwrap_or_default();
    let default_pictures = frame_rendition == FrameRendition::STORED
        && views == ViewRendition::Published
        && stills == StillRendition::AsCaptured;
    if request.with_baselines && !default_pictures {
        return Err(ExportError::BaselinesAtRendition {
            default: match dataset {
                Dataset::Rsm => Rendition::new(208, 117),
                Dataset::Short => ViewRendition::Published.size(),
            },
        });
    }
    let parameters = FoldParameters {
        seed: request.seed,
        ts3_elevation_cm: request
            .ts3_elevation_cm
            .unwrap_or(curator_schema::DEFAULT_TS3_ELEVATION_CM),
    };
    let prepared = prepare_export(
        store,
        request.release,
        request.benchmark,
        parameters,
        request.include_withdrawn,
    )
    .await?;
    let PreparedExport {
        row,
        manifest,
        split_seed,
        stored,
        ..
    } = &prepared;
    // The scores kept with the release were measured on the default pictures: an export at
    // another rendition lists none of them.
    let stored = if default_pictures {
        stored.clone()
    } else {
        Vec::new()
    };
    let mut pictures = Pictures {
        frame_rendition,
        frames: BTreeMap::new(),
        views,
        stills,
    };
    let (mut videos_decoded, mut videos_cached) = (0, 0);
    if dataset == Dataset::Rsm && frame_rendition != FrameRendition::STORED {
        let rendered = tokio::task::block_in_place(|| {
            render_journeys(store, manifest, &prepared.folds, frame_rendition)
        })?;
        for (journey, (frames, decoded)) in rendered {
            if decoded {
                videos_decoded += 1;
            } else {
                videos_cached += 1;
            }
            pictures.frames.insert(journey, frames);
        }
    }
    let missing: Vec<Method> = if request.with_baselines {
        REFERENCE_METHODS
            .into_iter()
            .filter(|m| !stored.iter().any(|(method, _)| method == m.as_str()))
            .collect()
    } else {
        Vec::new()
    };
    let options = ExportOptions {
        out: request.out.to_path_buf(),
        jobs: request.jobs,
        link: request.link,
        seed: request.seed,
        ts3_elevation_cm: parameters.ts3_elevation_cm,
        pictures,
    };
    let release_date = manifest.created.clone();
    let prepared_rendition = options.pictures.rendition(dataset);
    let jobs = request.jobs;
    let fresh = Mutex::new(Vec::<(String, serde_json::Value)>::new());
    let all = Mutex::new(Vec::<serde_json::Value>::new());
    let computed = |root: &Path| -> Result<Vec<serde_json::Value>, BaselineFailure> {
        let mut entries = stored.clone();
        if !missing.is_empty() {
            let set = load_export(root)?;
            for &method in &missing {
                tracing::info!(method = method.as_str(), "computing a baseline");
                let entry = scores::baseline_entry(&set, method, &release_date, jobs)?;
                fresh
                    .lock()
                    .expect("no panic while holding it")
                    .push((method.as_str().to_string(), entry.clone()));
                entries.push((method.as_str().to_string(), entry));
            }
        }
        entries.sort_by(|a, b| a.0.cmp(&b.0));
        let entries: Vec<serde_json::Value> = entries.into_iter().map(|(_, e)| e).collect();
        *all.lock().expect("no panic while holding it") = entries.clone();
        Ok(entries)
    };
    let mut summary = tokio::task::block_in_place(|| {
        write_export(
            store.blobs(),
            manifest,
            row.manifest_sha256,
            &prepared.benchmark,
            &prepared.folds,
            &options,
            &computed,
        )
    })?;
    summary.videos_decoded = videos_decoded;
    summary.videos_cached = videos_cached;
    let key = EntryKey {
        release_id: row.release_id,
        benchmark: request.benchmark,
        split_seed: *split_seed,
    };
    for (method, entry) in fresh.into_inner().expect("no panic while holding it") {
        scores::save_entry(store, key, &method, &entry).await?;
    }
    Ok(ExportOutcome {
        summary,
        computed: all.into_inner().expect("no panic while holding it"),
        published: curator_export::published::published_figure_count(
            request.benchmark,
            &prepared_rendition,
        ),
        release_id: row.release_id,
        release_date,
        split_seed: *split_seed,
        withdrawn: prepared.withdrawn.clone(),
        withdrawn_included: prepared.withdrawn_included,
    })
}

/// The frames of every journey the folds list, at `rendition`, made from each journey's stored
/// video (or found in the store's renditions cache): by journey record id, with whether its
/// video was decoded now. Every journey that cannot give them is named before any is decoded.
fn render_journeys(
    store: &Store,
    manifest: &Manifest,
    folds: &[Fold],
    rendition: FrameRendition,
) -> Result<BTreeMap<String, (RenderedJourney, bool)>, ExportError> {
    let rsm = manifest.rsm.as_ref().expect("an RSM release");
    let listed: BTreeSet<usize> = folds
        .iter()
        .flat_map(|f| f.sides.iter())
        .flat_map(|s| s.rows.iter())
        .filter_map(|row| match row {
            curator_export::benchmarks::Row::Frame(j, _) => Some(*j),
            _ => None,
        })
        .collect();
    let blobs = store.blobs();
    // First the sizes, from the containers alone, so that a journey that cannot be exported
    // at this rendition stops the export before any video is decoded.
    let mut sizes = Vec::new();
    let mut unavailable = Vec::new();
    for &j in &listed {
        let journey = &rsm.journeys[j];
        let Some(video) = journey.video_sha256 else {
            unavailable.push(format!(
                "{}: ingested from a frames/ folder, without a video, so it has only its \
                 208x117 frames (no upscaling is done)",
                journey.record_id
            ));
            continue;
        };
        let native =
            renditions::video_size(blobs, &video).map_err(|source| ExportError::Rendition {
                journey: journey.record_id.clone(),
                rendition: rendition.to_string(),
                source,
            })?;
        let size = match rendition {
            FrameRendition::Native => native,
            FrameRendition::Size(size) => size,
        };
        if size.width_px > native.width_px || size.height_px > native.height_px {
            unavailable.push(format!(
                "{}: its video is {native}, smaller than {size} (no upscaling is done)",
                journey.record_id
            ));
            continue;
        }
        sizes.push((j, video, size));
    }
    if !unavailable.is_empty() {
        return Err(ExportError::RenditionUnavailable {
            rendition,
            journeys: unavailable,
        });
    }
    let mut out = BTreeMap::new();
    for (j, video, size) in sizes {
        let journey = &rsm.journeys[j];
        let made = renditions::render(store.root(), blobs, &video, size).map_err(|source| {
            ExportError::Rendition {
                journey: journey.record_id.clone(),
                rendition: size.to_string(),
                source,
            }
        })?;
        let mut frames = BTreeMap::new();
        for frame in &journey.frames {
            // The same frames and indices as the stored 208×117 ones, each matched by its
            // presentation time from the container's sample tables.
            let matched = made
                .frames
                .get(frame.index)
                .filter(|f| f.index == frame.index && (f.pts_s - frame.pts_s).abs() <= 1e-6);
            let Some(matched) = matched else {
                return Err(ExportError::FrameMismatch {
                    journey: journey.record_id.clone(),
                    index: frame.index,
                    release_pts_s: frame.pts_s,
                    video_pts_s: made.frames.get(frame.index).map_or(f64::NAN, |f| f.pts_s),
                });
            };
            frames.insert(frame.index, (made.frame_path(frame.index), matched.sha256));
        }
        out.insert(
            journey.record_id.clone(),
            (RenderedJourney { size, frames }, made.decoded),
        );
    }
    Ok(out)
}
