//! Writes an export folder: split tables, published renditions stripped of private metadata,
//! the documents, and `SHA256SUMS`. The folder is built beside its destination and renamed
//! into place only when complete, so a failed export leaves nothing behind. Nothing written
//! depends on the time or the order of the run: the same release and benchmark give the same
//! bytes.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Component, Path, PathBuf};

use curator_schema::{BenchmarkId, BlobStore, FirstRelease, Sha256};
use serde::Serialize;

use crate::benchmarks::{Benchmark, Fold, Row};
use crate::description::{Column, ColumnType, Dataset, ExportDescription, ExportFile, SplitTable};
use crate::manifest::{Manifest, RemovedField};
use crate::privacy;
use crate::release::removed_fields;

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

/// How a file of `files/` is made from its blob.
#[derive(Debug, Clone, PartialEq)]
enum Make {
    /// As stored (curator's own renditions: RSM frames, frames of query videos).
    Copy,
    /// The original with GPS, serial numbers and owner names removed.
    Strip,
    /// A model view larger than the rendition, resized to it.
    ResizeView,
    /// Its mask, resized with the view (nearest neighbour: masks stay binary).
    ResizeMask,
}

#[derive(Debug, Clone)]
struct Planned {
    sha256: Sha256,
    media_type: String,
    make: Make,
    record: String,
}

fn extension(media_type: &str) -> &'static str {
    match media_type {
        "image/jpeg" => "jpg",
        "image/png" => "png",
        "video/mp4" => "mp4",
        "video/quicktime" => "mov",
        "video/3gpp" => "3gp",
        _ => "bin",
    }
}

/// A path inside `files/` from a record's own relative path, refusing anything that could
/// leave the folder.
fn safe_relative(record: &str) -> Result<String, ExportError> {
    let path = Path::new(record);
    let ok = !record.is_empty()
        && !record.contains('\\')
        && path.components().all(|c| matches!(c, Component::Normal(_)));
    if ok {
        Ok(record.to_string())
    } else {
        Err(ExportError::File {
            record: record.into(),
            message: "the record's path is not a plain relative path, so it cannot name a file \
                      in the export"
                .into(),
        })
    }
}

/// The columns of an RSM export's tables.
pub fn rsm_columns() -> Vec<Column> {
    let c = |name, data_type, description| Column {
        name,
        data_type,
        description,
    };
    vec![
        c(
            "record_id",
            ColumnType::Text,
            "the frame's id: journey/frame index, like C3-P04/000123",
        ),
        c(
            "file",
            ColumnType::Text,
            "the 208×117 JPEG frame, relative to the export folder",
        ),
        c("corridor", ColumnType::Text, "corridor, C1 to C6"),
        c(
            "pass",
            ColumnType::Integer,
            "pass number of the journey along the corridor",
        ),
        c(
            "device",
            ColumnType::Text,
            "camera: nexus4, glass or as declared",
        ),
        c("volunteer", ColumnType::Text, "pseudonym of who walked"),
        c(
            "journey",
            ColumnType::Text,
            "the journey's id: corridor and pass, like C3-P04",
        ),
        c(
            "frame_index",
            ColumnType::Integer,
            "the frame's index in its journey, from 0",
        ),
        c(
            "pts_s",
            ColumnType::Float,
            "the frame's presentation time, seconds from the first frame",
        ),
        c(
            "position_m",
            ColumnType::Float,
            "ground truth: metres from the corridor's start along the walked path",
        ),
        c(
            "uncertainty_m",
            ColumnType::Float,
            "uncertainty of position_m, metres",
        ),
    ]
}

/// The columns of a SHORT export's tables.
pub fn short_columns() -> Vec<Column> {
    let c = |name, data_type, description| Column {
        name,
        data_type,
        description,
    };
    vec![
        c(
            "record_id",
            ColumnType::Text,
            "a view (prd001_e1_r00), a still (its path under queries), or a video frame (the video's id, #, frame index)",
        ),
        c(
            "file",
            ColumnType::Text,
            "the picture, relative to the export folder",
        ),
        c(
            "kind",
            ColumnType::Text,
            "model_view, query_still or video_frame",
        ),
        c(
            "product_id",
            ColumnType::Text,
            "the product shown: prd001 to prd100 (the label)",
        ),
        c(
            "group",
            ColumnType::Text,
            "query group: ST-SG, VF-SG, ST-BF or VF-BF (empty for views)",
        ),
        c(
            "volunteer",
            ColumnType::Text,
            "pseudonym of the volunteer (queries)",
        ),
        c(
            "device",
            ColumnType::Text,
            "the phone, make and model (queries)",
        ),
        c(
            "elevation_cm",
            ColumnType::Integer,
            "camera elevation of a view: 17, 47 or 68",
        ),
        c(
            "rotation_deg",
            ColumnType::Integer,
            "turntable rotation of a view: 0 to 330 by 30",
        ),
        c(
            "ts1",
            ColumnType::Boolean,
            "the view is in training subset TS1 (all 36 views)",
        ),
        c(
            "ts2",
            ColumnType::Boolean,
            "the view is in TS2 (every 60° at all three elevations)",
        ),
        c(
            "ts3",
            ColumnType::Boolean,
            "the view is in TS3 (the 12 rotations at 47 cm)",
        ),
        c(
            "mask_file",
            ColumnType::Text,
            "the view's object mask (0 background, 255 object)",
        ),
        c(
            "video",
            ColumnType::Text,
            "for a video frame: the video's record id",
        ),
        c(
            "frame_index",
            ColumnType::Integer,
            "for a video frame: its index in the video",
        ),
        c(
            "pts_s",
            ColumnType::Float,
            "for a video frame: its presentation time, seconds",
        ),
        c(
            "video_file",
            ColumnType::Text,
            "for a video frame: the video as captured",
        ),
    ]
}

fn fmt_f64(v: f64) -> String {
    // Shortest text that reads back as the same number: stable and exact.
    let text = format!("{v}");
    if text.contains(['.', 'e', 'E', 'i', 'N']) {
        text
    } else {
        format!("{text}.0")
    }
}

/// Every file the folds name, by its path in the export. Rows are made again, one table at a
/// time, when the tables are written, so that memory holds one table, not all of them.
fn plan_files(
    manifest: &Manifest,
    folds: &[Fold],
) -> Result<BTreeMap<String, Planned>, ExportError> {
    let mut files: BTreeMap<String, Planned> = BTreeMap::new();
    let mut add = |path: String, planned: Planned| {
        files.entry(path).or_insert(planned);
    };
    for fold in folds {
        for side in &fold.sides {
            for &row in &side.rows {
                plan_row(manifest, row, &mut add)?;
            }
        }
    }
    Ok(files)
}

fn plan_row(
    manifest: &Manifest,
    row: Row,
    add: &mut impl FnMut(String, Planned),
) -> Result<Vec<String>, ExportError> {
    let opt = |v: Option<f64>| v.map(fmt_f64).unwrap_or_default();
    Ok(match row {
        Row::Frame(j, f) => {
            let journey = &manifest.rsm.as_ref().expect("RSM release").journeys[j];
            let frame = &journey.frames[f];
            let file = format!("files/frames/{}/{:06}.jpg", journey.record_id, frame.index);
            add(
                file.clone(),
                Planned {
                    sha256: frame.sha256,
                    media_type: "image/jpeg".into(),
                    make: Make::Copy,
                    record: journey.frame_record_id(frame),
                },
            );
            vec![
                journey.frame_record_id(frame),
                file,
                journey.corridor.clone(),
                journey.pass.to_string(),
                journey.device.clone(),
                journey.volunteer.clone(),
                journey.record_id.clone(),
                frame.index.to_string(),
                fmt_f64(frame.pts_s),
                opt(frame.position_m),
                opt(frame.uncertainty_m),
            ]
        }
        Row::View(v) => {
            let view = &manifest.short.as_ref().expect("SHORT release").views[v];
            let resize = view.width.is_some_and(|w| w > VIEW_RENDITION.0);
            let file = format!(
                "files/views/{}/{}.{}",
                view.product_id,
                view.record_id,
                if resize {
                    "jpg"
                } else {
                    extension(&view.media_type)
                }
            );
            add(
                file.clone(),
                Planned {
                    sha256: view.sha256,
                    media_type: if resize {
                        "image/jpeg".into()
                    } else {
                        view.media_type.clone()
                    },
                    make: if resize {
                        Make::ResizeView
                    } else {
                        Make::Strip
                    },
                    record: view.record_id.clone(),
                },
            );
            let mask_file = match view.mask_sha256 {
                Some(mask) => {
                    let path = format!(
                        "files/views/{}/{}_mask.png",
                        view.product_id, view.record_id
                    );
                    add(
                        path.clone(),
                        Planned {
                            sha256: mask,
                            media_type: "image/png".into(),
                            make: if resize {
                                Make::ResizeMask
                            } else {
                                Make::Strip
                            },
                            record: format!("{} mask", view.record_id),
                        },
                    );
                    path
                }
                None => String::new(),
            };
            let rotation = view.rotation_deg / 30;
            vec![
                view.record_id.clone(),
                file,
                "model_view".into(),
                view.product_id.clone(),
                String::new(),
                String::new(),
                String::new(),
                view.elevation_cm.to_string(),
                view.rotation_deg.to_string(),
                "true".into(),
                rotation.is_multiple_of(2).to_string(),
                (view.elevation_cm == 47).to_string(),
                mask_file,
                String::new(),
                String::new(),
                String::new(),
                String::new(),
            ]
        }
        Row::Still(q) | Row::VideoFrame(q, _) => {
            let query = &manifest.short.as_ref().expect("SHORT release").queries[q];
            let relative = safe_relative(&query.record_id)?;
            let original = format!("files/queries/{relative}");
            add(
                original.clone(),
                Planned {
                    sha256: query.sha256,
                    media_type: query.media_type.clone(),
                    make: Make::Strip,
                    record: query.record_id.clone(),
                },
            );
            let device = match (&query.device_make, &query.device_model) {
                (Some(make), Some(model)) => format!("{make} {model}"),
                (None, Some(model)) => model.clone(),
                (Some(make), None) => make.clone(),
                (None, None) => String::new(),
            };
            let mut fields = vec![
                String::new(),
                String::new(),
                String::new(),
                query.product_id.clone(),
                query.group.to_string(),
                query.volunteer.clone(),
                device,
                String::new(),
                String::new(),
                String::new(),
                String::new(),
                String::new(),
                String::new(),
                String::new(),
                String::new(),
                String::new(),
                String::new(),
            ];
            if let Row::VideoFrame(_, f) = row {
                let frame = &query.frames[f];
                let file = format!("files/queries/{relative}-frames/{:06}.jpg", frame.index);
                add(
                    file.clone(),
                    Planned {
                        sha256: frame.sha256,
                        media_type: "image/jpeg".into(),
                        make: Make::Copy,
                        record: query.frame_record_id(frame),
                    },
                );
                fields[0] = query.frame_record_id(frame);
                fields[1] = file;
                fields[2] = "video_frame".into();
                fields[13] = query.record_id.clone();
                fields[14] = frame.index.to_string();
                fields[15] = fmt_f64(frame.pts_s);
                fields[16] = original;
            } else {
                fields[0] = query.record_id.clone();
                fields[1] = original;
                fields[2] = "query_still".into();
            }
            fields
        }
    })
}

/// What making one file gave.
struct Made {
    path: String,
    file: ExportFile,
    removed: Vec<RemovedField>,
    linked: bool,
    record: String,
    source: Sha256,
}

fn make_file(
    blobs: &BlobStore,
    root: &Path,
    path: &str,
    planned: &Planned,
    link: bool,
) -> Result<Made, ExportError> {
    let source = blobs.path_for(&planned.sha256);
    let bytes = fs::read(&source).map_err(|e| {
        io_error(
            &source,
            format!("reading the stored blob of {}: {e}", planned.record),
        )
    })?;
    let found = Sha256::of_bytes(&bytes);
    if found != planned.sha256 {
        return Err(ExportError::Damaged {
            sha256: planned.sha256,
            found,
            record: planned.record.clone(),
        });
    }
    let destination = root.join(path);
    if let Some(parent) = destination.parent() {
        fs::create_dir_all(parent).map_err(|e| io_error(parent, e))?;
    }
    let file_error = |message: String| ExportError::File {
        record: planned.record.clone(),
        message,
    };
    let (output, removed): (Option<Vec<u8>>, Vec<RemovedField>) = match planned.make {
        Make::Copy => (None, Vec::new()),
        Make::Strip => {
            let (cleaned, report) = privacy::strip(&planned.media_type, &bytes)
                .map_err(|e| file_error(format!("removing private metadata: {e}")))?;
            (cleaned, removed_fields(&report))
        }
        Make::ResizeView | Make::ResizeMask => {
            let resized = resize(&bytes, planned.make == Make::ResizeMask).map_err(|source| {
                ExportError::Rendition {
                    record: planned.record.clone(),
                    source,
                }
            })?;
            (
                Some(resized),
                vec![RemovedField {
                    field: "all metadata".into(),
                    category: "other".into(),
                    location: format!(
                        "re-encoded as the {}×{} rendition",
                        VIEW_RENDITION.0, VIEW_RENDITION.1
                    ),
                }],
            )
        }
    };
    let mut linked = false;
    let (sha256, size) = match output {
        Some(data) => {
            fs::write(&destination, &data).map_err(|e| io_error(&destination, e))?;
            (Sha256::of_bytes(&data), data.len() as u64)
        }
        None => {
            if link && fs::hard_link(&source, &destination).is_ok() {
                linked = true;
            } else {
                fs::write(&destination, &bytes).map_err(|e| io_error(&destination, e))?;
            }
            (planned.sha256, bytes.len() as u64)
        }
    };
    Ok(Made {
        path: path.to_string(),
        file: ExportFile {
            path: path.to_string(),
            sha256,
            bytes: size,
            media_type: planned.media_type.clone(),
        },
        removed,
        linked,
        record: planned.record.clone(),
        source: planned.sha256,
    })
}

/// The rendition of a model view (JPEG) or of its mask (PNG, nearest neighbour).
fn resize(bytes: &[u8], mask: bool) -> Result<Vec<u8>, image::ImageError> {
    let image = image::load_from_memory(bytes)?;
    let (w, h) = (image.width(), image.height());
    let height = ((u64::from(VIEW_RENDITION.0) * u64::from(h) + u64::from(w) / 2)
        / u64::from(w.max(1))) as u32;
    let mut out = Vec::new();
    if mask {
        let grey = image.to_luma8();
        let small = image::imageops::resize(
            &grey,
            VIEW_RENDITION.0,
            height.max(1),
            image::imageops::FilterType::Nearest,
        );
        small.write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)?;
    } else {
        let rgb = image.to_rgb8();
        let small = image::imageops::resize(
            &rgb,
            VIEW_RENDITION.0,
            height.max(1),
            image::imageops::FilterType::Triangle,
        );
        let mut encoder = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 92);
        encoder.encode_image(&small)?;
    }
    Ok(out)
}

fn csv_bytes(columns: &[Column], rows: &[Vec<String>]) -> Result<Vec<u8>, csv::Error> {
    let mut writer = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    writer.write_record(columns.iter().map(|c| c.name))?;
    for row in rows {
        writer.write_record(row)?;
    }
    writer
        .into_inner()
        .map_err(|e| csv::Error::from(e.into_error()))
}

fn write_document(root: &Path, name: &str, bytes: &[u8]) -> Result<ExportFile, ExportError> {
    let path = root.join(name);
    if let Some(parent) = path.parent() {
        fs::create_dir_all(parent).map_err(|e| io_error(parent, e))?;
    }
    fs::write(&path, bytes).map_err(|e| io_error(&path, e))?;
    Ok(ExportFile {
        path: name.into(),
        sha256: Sha256::of_bytes(bytes),
        bytes: bytes.len() as u64,
        media_type: match name.rsplit('.').next() {
            Some("csv") => "text/csv",
            Some("json") => "application/json",
            Some("md") => "text/markdown",
            _ => "text/plain",
        }
        .into(),
    })
}

#[derive(Serialize)]
struct BenchmarkFile<'a> {
    format: &'static str,
    benchmark: BenchmarkId,
    dataset: Dataset,
    release: &'a str,
    manifest_sha256: Sha256,
    protocol: &'a str,
    seed: Option<u64>,
    folds: Vec<BenchmarkFold>,
    /// RSM: the length L of each corridor that the AUC divides by.
    corridors: BTreeMap<String, CorridorLength>,
    /// SHORT: the product catalogue of the release.
    products: Vec<(String, FirstRelease)>,
}

#[derive(Serialize)]
struct BenchmarkFold {
    name: String,
    splits: BTreeMap<&'static str, String>,
    rows: BTreeMap<&'static str, usize>,
}

#[derive(Serialize)]
struct CorridorLength {
    length_m: f64,
    /// `surveyed` (the corridors catalogue) or `largest-position` (no surveyed length: the
    /// largest ground-truth position among the corridor's frames in the release).
    source: &'static str,
}

#[derive(Serialize)]
struct PrivacyFile<'a> {
    release: &'a str,
    rule: &'static str,
    files: Vec<PrivacyFileEntry<'a>>,
}

#[derive(Serialize)]
struct PrivacyFileEntry<'a> {
    file: &'a str,
    record_id: &'a str,
    original_sha256: Sha256,
    removed: &'a [RemovedField],
}

fn corridor_lengths(manifest: &Manifest) -> BTreeMap<String, CorridorLength> {
    let mut out = BTreeMap::new();
    let Some(rsm) = &manifest.rsm else {
        return out;
    };
    for journey in &rsm.journeys {
        let surveyed = rsm
            .corridors
            .iter()
            .find(|c| c.corridor == journey.corridor);
        let entry = out
            .entry(journey.corridor.clone())
            .or_insert(CorridorLength {
                length_m: surveyed.map_or(0.0, |c| c.length_m),
                source: if surveyed.is_some() {
                    "surveyed"
                } else {
                    "largest-position"
                },
            });
        if entry.source == "largest-position" {
            for frame in &journey.frames {
                if let Some(p) = frame.position_m {
                    entry.length_m = entry.length_m.max(p);
                }
            }
        }
    }
    out
}

/// Writes the export of `folds` of `benchmark` from `manifest` to `options.out`.
/// What marks an export being built: `.<name>.partial-<pid>-<random>` beside its destination.
const PARTIAL_MARK: &str = ".partial-";

/// Removes the half-built exports in `parent` whose builder is gone. A killed export cannot
/// remove its own folder, so the next export into the same place does; one whose process
/// still runs (or whose name does not carry a process id) is left alone.
fn remove_stale_partials(parent: &Path) {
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

    let files = plan_files(manifest, folds)?;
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
    } = write_tables(manifest, folds, &columns, &root)?;

    let mut documents = Vec::new();
    let benchmark_file = BenchmarkFile {
        format: "curator-export/1",
        benchmark: benchmark.id,
        dataset: manifest.dataset,
        release: &manifest.name,
        manifest_sha256,
        protocol: &benchmark.protocol,
        seed: benchmark.id.is_seeded().then_some(options.seed),
        folds: fold_entries.into_values().collect(),
        corridors: corridor_lengths(manifest),
        products: manifest
            .short
            .as_ref()
            .map(|s| {
                s.products
                    .iter()
                    .map(|p| (p.product_id.clone(), p.first_release))
                    .collect()
            })
            .unwrap_or_default(),
    };
    documents.push(write_document(
        &root,
        "benchmark.json",
        pretty(&benchmark_file).as_bytes(),
    )?);
    let privacy_file = PrivacyFile {
        release: &manifest.name,
        rule: "released files carry no GPS position, no device serial number and no owner name \
               from EXIF or container metadata (SPEC §8); originals stay in the store",
        files: made
            .iter()
            .filter(|m| !m.removed.is_empty())
            .map(|m| PrivacyFileEntry {
                file: &m.path,
                record_id: &m.record,
                original_sha256: m.source,
                removed: &m.removed,
            })
            .collect(),
    };
    documents.push(write_document(
        &root,
        "privacy.json",
        pretty(&privacy_file).as_bytes(),
    )?);
    // Scores computed by curator itself, on this very folder (its tables and files are
    // complete by now), beside the published ones.
    let computed = computed(&root).map_err(|source| ExportError::Baselines {
        path: root.clone(),
        source,
    })?;
    documents.push(write_document(
        &root,
        "baselines.json",
        crate::published::baselines_json(benchmark.id, &computed).as_bytes(),
    )?);

    let description = describe(
        manifest,
        manifest_sha256,
        benchmark,
        &columns,
        &tables,
        &made,
    );
    documents.push(write_document(
        &root,
        "metadata.json",
        crate::croissant::metadata_json(&description).as_bytes(),
    )?);
    documents.push(write_document(
        &root,
        "README.md",
        crate::card::dataset_card(&description).as_bytes(),
    )?);

    // SHA256SUMS over everything else, in path order, as `sha256sum -c` reads it.
    let mut sums: Vec<(&str, Sha256)> = made
        .iter()
        .map(|m| (m.path.as_str(), m.file.sha256))
        .chain(tables.iter().map(|t| (t.file.path.as_str(), t.file.sha256)))
        .chain(documents.iter().map(|d| (d.path.as_str(), d.sha256)))
        .collect();
    sums.sort();
    let mut text = String::new();
    for (path, sha) in &sums {
        text.push_str(&crate::sums::sums_line(sha, path));
    }
    write_document(&root, "SHA256SUMS", text.as_bytes())?;

    move_into_place(building, out, &parent)?;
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
    })
}

/// Makes every planned file on `options.jobs` threads, in path order. Every file is tried, so
/// that one run names every file that cannot be exported.
fn make_files(
    blobs: &BlobStore,
    root: &Path,
    files: &BTreeMap<String, Planned>,
    options: &ExportOptions,
) -> Result<Vec<Made>, ExportError> {
    let planned: Vec<(&String, &Planned)> = files.iter().collect();
    let results = crate::parallel::map_in_order(&planned, options.jobs, |(path, item)| {
        make_file(blobs, root, path, item, options.link)
    });
    let mut made = Vec::with_capacity(results.len());
    let mut failures = Vec::new();
    for result in results {
        match result {
            Ok(file) => made.push(file),
            Err(e) => failures.push(e.to_string()),
        }
    }
    if !failures.is_empty() {
        failures.sort();
        return Err(ExportError::Failed(failures));
    }
    Ok(made)
}

/// The split tables written, and what `benchmark.json` and the summary say of them.
struct Tables {
    tables: Vec<SplitTable>,
    rows_per_role: BTreeMap<String, usize>,
    fold_entries: BTreeMap<String, BenchmarkFold>,
}

/// Writes `splits/<fold>/<role>.csv` for every side of every fold, rows sorted.
fn write_tables(
    manifest: &Manifest,
    folds: &[Fold],
    columns: &[Column],
    root: &Path,
) -> Result<Tables, ExportError> {
    let mut tables = Vec::new();
    let mut rows_per_role: BTreeMap<String, usize> = BTreeMap::new();
    let mut fold_entries: BTreeMap<String, BenchmarkFold> = BTreeMap::new();
    for (fold, side) in folds
        .iter()
        .flat_map(|f| f.sides.iter().map(move |s| (&f.name, s)))
    {
        let role = &side.role;
        let mut rows = side
            .rows
            .iter()
            .map(|&row| plan_row(manifest, row, &mut |_, _| {}))
            .collect::<Result<Vec<_>, _>>()?;
        rows.sort();
        let name = format!("splits/{fold}/{role}.csv");
        let bytes = csv_bytes(columns, &rows).map_err(|e| io_error(&root.join(&name), e))?;
        let file = write_document(root, &name, &bytes)?;
        *rows_per_role.entry((*role).to_string()).or_default() += rows.len();
        let entry = fold_entries
            .entry(fold.clone())
            .or_insert_with(|| BenchmarkFold {
                name: fold.clone(),
                splits: BTreeMap::new(),
                rows: BTreeMap::new(),
            });
        entry.splits.insert(role, name.clone());
        entry.rows.insert(role, rows.len());
        tables.push(SplitTable {
            fold: fold.clone(),
            role: (*role).to_string(),
            file,
            rows: rows.len(),
        });
    }
    tables.sort_by(|a, b| a.file.path.cmp(&b.file.path));
    Ok(Tables {
        tables,
        rows_per_role,
        fold_entries,
    })
}

/// Syncs the finished folder, then renames it to `out`; a failure removes it.
fn move_into_place(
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

fn describe(
    manifest: &Manifest,
    manifest_sha256: Sha256,
    benchmark: &Benchmark,
    columns: &[Column],
    tables: &[SplitTable],
    made: &[Made],
) -> ExportDescription {
    let mut counts: BTreeMap<String, u64> = BTreeMap::new();
    let mut consent_forms: Vec<String> = manifest
        .contributions
        .iter()
        .filter_map(|c| c.consent.clone())
        .collect();
    consent_forms.sort();
    consent_forms.dedup();
    if let Some(rsm) = &manifest.rsm {
        counts.insert("journeys".into(), rsm.journeys.len() as u64);
        for j in &rsm.journeys {
            *counts
                .entry(format!("frames in {}", j.corridor))
                .or_default() += j.frames.len() as u64;
            *counts
                .entry(format!("journeys on {}", j.device))
                .or_default() += 1;
        }
        let volunteers: std::collections::BTreeSet<&str> =
            rsm.journeys.iter().map(|j| j.volunteer.as_str()).collect();
        counts.insert("volunteers".into(), volunteers.len() as u64);
    }
    if let Some(short) = &manifest.short {
        counts.insert("products".into(), short.products.len() as u64);
        counts.insert("model views".into(), short.views.len() as u64);
        for q in &short.queries {
            let n = if q.is_video() {
                q.frames.len() as u64
            } else {
                1
            };
            *counts.entry(format!("queries {}", q.group)).or_default() += n;
        }
        let volunteers: std::collections::BTreeSet<&str> =
            short.queries.iter().map(|q| q.volunteer.as_str()).collect();
        counts.insert("volunteers".into(), volunteers.len() as u64);
    }
    ExportDescription {
        dataset: manifest.dataset,
        release: manifest.name.clone(),
        version: manifest.version.clone(),
        parent: manifest.parent.as_ref().map(|p| p.name.clone()),
        release_date: manifest.created.clone(),
        manifest_sha256,
        tool_version: manifest.tool_version.clone(),
        notes: manifest.notes.clone(),
        license: manifest.license.clone(),
        citation: manifest.citation.clone(),
        benchmark: benchmark.id,
        protocol: benchmark.protocol.clone(),
        columns: columns.to_vec(),
        tables: tables.to_vec(),
        files: made.iter().map(|m| m.file.clone()).collect(),
        counts,
        consent_forms,
    }
}

/// Pretty JSON with a trailing newline.
fn pretty(value: &impl Serialize) -> String {
    let mut text = serde_json::to_string_pretty(value).expect("documents serialise");
    text.push('\n');
    text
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
