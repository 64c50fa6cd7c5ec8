//! Planning: which files an export holds and how each is made, and the row each record
//! gives in the split tables.

use std::collections::BTreeMap;
use std::path::{Component, Path, PathBuf};

use curator_schema::{Sha256, StillRendition, ViewRendition};

use super::{ExportError, Pictures, VIEW_RENDITION};
use crate::benchmarks::{Fold, Row};
use crate::description::{Column, ColumnType};
use crate::manifest::Manifest;

/// How a file of `files/` is made from its blob.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Make {
    /// As stored (curator's own renditions: RSM frames, frames of query videos).
    Copy,
    /// The original with GPS, serial numbers and owner names removed.
    Strip,
    /// A model view larger than the rendition, resized to it.
    ResizeView,
    /// Its mask, resized with the view (nearest neighbour: masks stay binary).
    ResizeMask,
    /// A query still that is not a JPEG (HEIC, HEIF, AVIF, PNG) as a JPEG (`--stills jpeg`):
    /// decoded, turned upright, encoded again without metadata.
    JpegStill,
}

/// One file of `files/`: the blob it is made from, and how.
#[derive(Debug, Clone)]
pub(super) struct Planned {
    /// The SHA-256 of what it is made from.
    pub(super) sha256: Sha256,
    /// Where those bytes are when they are not a blob (RSM frames of another rendition, in
    /// the store's renditions cache).
    pub(super) path: Option<PathBuf>,
    pub(super) media_type: String,
    pub(super) make: Make,
    pub(super) record: String,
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
            "the JPEG frame at the export's rendition (benchmark.json: rendition), relative to \
             the export folder",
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
pub(super) fn plan_files(
    manifest: &Manifest,
    folds: &[Fold],
    pictures: &Pictures,
) -> Result<BTreeMap<String, Planned>, ExportError> {
    let mut files: BTreeMap<String, Planned> = BTreeMap::new();
    // Rows that name one file agree on what it is made from; two different files under one
    // name (a JPEG rendition `x.heic.jpg` beside a still of that very name) are refused.
    let mut clashes: Vec<String> = Vec::new();
    let mut add = |path: String, planned: Planned| match files.get(&path) {
        Some(other) if other.sha256 != planned.sha256 || other.make != planned.make => {
            clashes.push(format!("{path} ({} and {})", other.record, planned.record));
        }
        Some(_) => {}
        None => {
            files.insert(path, planned);
        }
    };
    let mut lacking = Vec::new();
    for fold in folds {
        for side in &fold.sides {
            for &row in &side.rows {
                if let Row::View(v) = row
                    && let Some(why) = view_lacks(manifest, v, pictures.views)
                {
                    lacking.push(why);
                    continue;
                }
                plan_row(manifest, row, pictures, &mut add)?;
            }
        }
    }
    if !clashes.is_empty() {
        clashes.sort();
        return Err(ExportError::File {
            record: clashes.join(", "),
            message: "two records would be exported under one file name".into(),
        });
    }
    if !lacking.is_empty() {
        lacking.sort();
        lacking.dedup();
        return Err(ExportError::ViewsMissing {
            views: pictures.views,
            records: lacking,
        });
    }
    Ok(files)
}

/// Why model view `v` cannot be exported as `views` asks, if it cannot: the originals are
/// exported as stored, so each must be at the camera's size.
fn view_lacks(manifest: &Manifest, v: usize, views: ViewRendition) -> Option<String> {
    let view = &manifest.short.as_ref().expect("SHORT release").views[v];
    let wanted = views.size();
    match views {
        ViewRendition::Published => None,
        ViewRendition::Original => match (view.width, view.height) {
            (Some(w), Some(h)) if (w, h) == (wanted.width_px, wanted.height_px) => None,
            (Some(w), Some(h)) => Some(format!("{} ({w}×{h})", view.record_id)),
            _ => Some(format!("{} (size unknown)", view.record_id)),
        },
    }
}

/// The row `row` gives in its split table; `add` is told of every file the row names.
pub(super) fn plan_row(
    manifest: &Manifest,
    row: Row,
    pictures: &Pictures,
    add: &mut impl FnMut(String, Planned),
) -> Result<Vec<String>, ExportError> {
    Ok(match row {
        Row::Frame(j, f) => frame_row(manifest, j, f, pictures, add)?,
        Row::View(v) => view_row(manifest, v, pictures.views, add),
        Row::Still(q) => query_row(manifest, q, None, pictures.stills, add)?,
        Row::VideoFrame(q, f) => query_row(manifest, q, Some(f), pictures.stills, add)?,
    })
}

/// The row of frame `f` of journey `j` of an RSM release.
fn frame_row(
    manifest: &Manifest,
    j: usize,
    f: usize,
    pictures: &Pictures,
    add: &mut impl FnMut(String, Planned),
) -> Result<Vec<String>, ExportError> {
    let opt = |v: Option<f64>| v.map(fmt_f64).unwrap_or_default();
    let journey = &manifest.rsm.as_ref().expect("RSM release").journeys[j];
    let frame = &journey.frames[f];
    let file = format!("files/frames/{}/{:06}.jpg", journey.record_id, frame.index);
    let (sha256, path) = if pictures.rendered_frames() {
        let rendered = pictures
            .frames
            .get(&journey.record_id)
            .and_then(|r| r.frames.get(&frame.index))
            .ok_or_else(|| ExportError::File {
                record: journey.frame_record_id(frame),
                message: format!(
                    "no frame at the {} rendition was made for it",
                    pictures.frame_rendition
                ),
            })?;
        (rendered.1, Some(rendered.0.clone()))
    } else {
        (frame.sha256, None)
    };
    add(
        file.clone(),
        Planned {
            sha256,
            path,
            media_type: "image/jpeg".into(),
            make: Make::Copy,
            record: journey.frame_record_id(frame),
        },
    );
    Ok(vec![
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
    ])
}

/// The row of model view `v` of a SHORT release, with its rendition and mask.
fn view_row(
    manifest: &Manifest,
    v: usize,
    views: ViewRendition,
    add: &mut impl FnMut(String, Planned),
) -> Vec<String> {
    let view = &manifest.short.as_ref().expect("SHORT release").views[v];
    let resize =
        views == ViewRendition::Published && view.width.is_some_and(|w| w > VIEW_RENDITION.0);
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
            path: None,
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
                    path: None,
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

/// The row of query `q` of a SHORT release: the still itself (as captured, or with `--stills
/// jpeg` a JPEG rendition of a still that is not a JPEG, named `<still>.jpg`), or frame
/// `video_frame` of a video.
fn query_row(
    manifest: &Manifest,
    q: usize,
    video_frame: Option<usize>,
    stills: StillRendition,
    add: &mut impl FnMut(String, Planned),
) -> Result<Vec<String>, ExportError> {
    let query = &manifest.short.as_ref().expect("SHORT release").queries[q];
    let relative = safe_relative(&query.record_id)?;
    let rendition =
        video_frame.is_none() && stills == StillRendition::Jpeg && query.media_type != "image/jpeg";
    let original = if rendition {
        format!("files/queries/{relative}.jpg")
    } else {
        format!("files/queries/{relative}")
    };
    add(
        original.clone(),
        Planned {
            sha256: query.sha256,
            path: None,
            media_type: if rendition {
                "image/jpeg".into()
            } else {
                query.media_type.clone()
            },
            make: if rendition {
                Make::JpegStill
            } else {
                Make::Strip
            },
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
    if let Some(f) = video_frame {
        let frame = &query.frames[f];
        let file = format!("files/queries/{relative}-frames/{:06}.jpg", frame.index);
        add(
            file.clone(),
            Planned {
                sha256: frame.sha256,
                path: None,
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
    Ok(fields)
}
