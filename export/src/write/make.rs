//! Making the files of `files/` from their blobs: copied, stripped of private metadata or
//! resized to the published rendition, on several threads.

use std::collections::BTreeMap;
use std::fs;
use std::path::Path;

use curator_schema::{BlobStore, Sha256};

use super::plan::{Make, Planned};
use super::{ExportError, ExportOptions, VIEW_RENDITION, io_error};
use crate::description::ExportFile;
use crate::manifest::RemovedField;
use crate::privacy;
use crate::release::removed_fields;

/// What making one file gave.
pub(super) struct Made {
    pub(super) path: String,
    pub(super) file: ExportFile,
    pub(super) removed: Vec<RemovedField>,
    pub(super) linked: bool,
    pub(super) record: String,
    pub(super) source: Sha256,
}

/// Makes the file at `path` from its blob, checking the blob against its SHA-256 first.
fn make_file(
    blobs: &BlobStore,
    root: &Path,
    path: &str,
    planned: &Planned,
    link: bool,
) -> Result<Made, ExportError> {
    let source = planned
        .path
        .clone()
        .unwrap_or_else(|| blobs.path_for(&planned.sha256));
    let bytes = fs::read(&source).map_err(|e| {
        io_error(
            &source,
            format!("reading the stored blob of {}: {e}", planned.record),
        )
    })?;
    let found = Sha256::of_bytes(&bytes);
    if found != planned.sha256
        && let Some(path) = &planned.path
    {
        return Err(ExportError::File {
            record: planned.record.clone(),
            message: format!(
                "its frame in the store's renditions ({}) is damaged: expected SHA-256 {}, \
                 found {found}; `curator check --blobs --repair` removes it, and the next \
                 export makes it again",
                path.display(),
                planned.sha256
            ),
        });
    }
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
        Make::JpegStill => {
            let jpeg = jpeg_still(&bytes).map_err(|e| {
                file_error(format!("making its JPEG rendition (--stills jpeg): {e}"))
            })?;
            (
                Some(jpeg),
                vec![RemovedField {
                    field: "all metadata".into(),
                    category: "other".into(),
                    location: format!(
                        "re-encoded as a JPEG rendition of the {} still",
                        planned_source_type(&bytes)
                    ),
                }],
            )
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

/// Quality of a still's JPEG rendition: the model views' rendition's.
const STILL_QUALITY: u8 = 92;

/// A still's JPEG rendition (`--stills jpeg`): decoded as the pages and the checks decode it
/// (HEIF through libheif), turned upright (HEIF's transforms, or the EXIF orientation of a
/// PNG), encoded at quality 92. It carries no metadata: the capture's phone and time are in
/// the tables and the manifest, and a picture already upright needs no orientation tag.
fn jpeg_still(bytes: &[u8]) -> Result<Vec<u8>, curator_validate::still::StillError> {
    let upright = curator_validate::still::decode(bytes)?
        .upright()
        .into_rgb8();
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, STILL_QUALITY)
        .encode_image(&upright)?;
    Ok(out)
}

/// The format of a still, as its JPEG rendition's note names it.
fn planned_source_type(bytes: &[u8]) -> &'static str {
    if curator_validate::still::is_heif(bytes) {
        "HEIF"
    } else if bytes.starts_with(b"\x89PNG") {
        "PNG"
    } else {
        "original"
    }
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

/// Makes every planned file on `options.jobs` threads, in path order. Every file is tried, so
/// that one run names every file that cannot be exported.
pub(super) fn make_files(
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
