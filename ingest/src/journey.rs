//! RSM journey folders (SPEC §4): `journey.toml`, the video (or `frames/` with `frames.csv`) and
//! `wheel.csv`; reading them into frames at the published 208×117 size with their presentation
//! times and motion energy, and storing them.
//!
//! A journey is stored whole or not at all: its blobs are published first, then its rows commit
//! in one transaction. The same folder ingested again is recognised by the digest of its
//! manifest, video (or frames) and wheel log before any frame is decoded.

use std::collections::BTreeMap;
use std::fs;
use std::io::Cursor;
use std::path::{Path, PathBuf};

use curator_schema::{
    BlobRef, Hasher, JourneyFields, MediaMetadata, NewFrame, NewJourney, Sha256, Store, StoreError,
    StoredWheelSample,
};
use serde::{Deserialize, Serialize};

use crate::align::SyncEvent;
use crate::inspect::{open_regular, read_and_describe, read_regular};
use crate::layout::valid_pseudonym;
use crate::metadata;
use crate::video::{self, VideoInfo};
use crate::wheel::{self, WheelLog};
use curator_schema::csv_lines::{self, Lines};

/// The published frame size of RSM experiments.
pub const FRAME_WIDTH: u32 = 208;
pub const FRAME_HEIGHT: u32 = 117;
/// JPEG quality of stored frames.
const FRAME_QUALITY: u8 = 90;

/// `journey.toml`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct JourneyManifest {
    pub corridor: String,
    pub pass: u32,
    pub device: String,
    pub volunteer: String,
    pub consent: String,
    pub notes: Option<String>,
    /// Phone clock minus wheel clock, seconds, when known.
    pub clock_offset_s: Option<f64>,
    /// The first frame's time on the phone clock, Unix seconds: required for a frames folder,
    /// and for a video it overrides the container's `creation_time`.
    pub start_unix_s: Option<f64>,
    /// Whether the video's `creation_time` marks the `start` or the `end` of the recording
    /// (phones differ). When absent, `start` is assumed and the report says so.
    pub creation_time_marks: Option<CreationTimeMarks>,
    #[serde(default)]
    pub sync: Vec<SyncEntry>,
}

/// What a video's `creation_time` marks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CreationTimeMarks {
    Start,
    End,
}

/// One `[[sync]]` event: a frame (by index or presentation time) seen at a wheel-clock instant.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SyncEntry {
    pub frame: Option<usize>,
    pub pts_s: Option<f64>,
    pub wheel_unix_s: f64,
}

/// A journey folder that cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum JourneyError {
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
    #[error(transparent)]
    WheelLog(#[from] wheel::WheelLogError),
    #[error("{path}: {source}")]
    Video {
        path: PathBuf,
        source: video::VideoError,
    },
    #[error("writing to the store: {0}")]
    Io(#[from] std::io::Error),
    #[error(transparent)]
    Store(#[from] StoreError),
}

fn invalid(path: &Path, message: impl Into<String>) -> JourneyError {
    JourneyError::Invalid {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// A frame at the published size, ready to store.
#[derive(Debug, Clone)]
pub struct JourneyFrame {
    pub index: usize,
    pub pts_s: f64,
    /// The 208×117 JPEG.
    pub jpeg: Vec<u8>,
    pub motion_energy: f64,
}

/// Where the frames of a journey come from.
#[derive(Debug, Clone)]
pub enum FrameSource {
    Video { path: PathBuf, info: Box<VideoInfo> },
    Folder { csv: PathBuf },
}

/// A journey folder, read and checked but not yet decoded.
#[derive(Debug, Clone)]
pub struct JourneyFolder {
    pub dir: PathBuf,
    pub manifest: JourneyManifest,
    pub manifest_path: PathBuf,
    pub wheel_path: PathBuf,
    pub wheel: WheelLog,
    pub source: FrameSource,
    /// Presentation times of every frame, seconds.
    pub frames_pts_s: Vec<f64>,
    /// The first frame on the phone clock, and how it was obtained.
    pub video_start_unix_s: f64,
    pub start_rule: String,
    pub start_uncertainty_s: f64,
    /// Notes for the report about how the start was chosen.
    pub start_notes: Vec<String>,
    pub sync: Vec<SyncEvent>,
    /// Digest of manifest, video (or frames.csv and frame files) and wheel log.
    pub content_key: Sha256,
}

/// Reads and checks `dir/journey.toml`, `dir/wheel.csv` and the video's container (or
/// `frames.csv`). Decodes no frame.
pub fn read_journey_folder(dir: &Path) -> Result<JourneyFolder, JourneyError> {
    if !dir.is_dir() {
        return Err(invalid(dir, "not a folder"));
    }
    let manifest_path = dir.join("journey.toml");
    let (manifest_text, manifest) = read_manifest(&manifest_path)?;

    let wheel_path = dir.join("wheel.csv");
    let wheel_bytes =
        read_regular(&wheel_path).map_err(|e| invalid(&wheel_path, format!("cannot read: {e}")))?;
    let wheel = wheel::parse_wheel_log(&wheel_path, &wheel_bytes)?;

    let videos: Vec<PathBuf> = ["video.mp4", "video.mov"]
        .iter()
        .map(|name| dir.join(name))
        .filter(|p| p.is_file())
        .collect();
    let frames_dir = dir.join("frames");
    let mut key = Hasher::new();
    key.update(Sha256::of_bytes(manifest_text.as_bytes()).as_bytes());
    key.update(Sha256::of_bytes(&wheel_bytes).as_bytes());

    let mut start_notes = Vec::new();
    let started = match (&videos[..], frames_dir.is_dir()) {
        ([video], false) => video_source(video, &manifest, &mut key, &mut start_notes)?,
        ([], true) => folder_source(dir, &manifest_path, &manifest, &mut key)?,
        ([], false) => {
            return Err(invalid(
                dir,
                "no video.mp4, video.mov or frames/ with frames.csv",
            ));
        }
        _ => {
            return Err(invalid(
                dir,
                "holds more than one of video.mp4, video.mov and frames/: which one is the journey?",
            ));
        }
    };
    let sync = sync_events(&manifest_path, &manifest, &started.frames_pts_s)?;

    Ok(JourneyFolder {
        dir: dir.to_path_buf(),
        manifest,
        manifest_path,
        wheel_path,
        wheel,
        source: started.source,
        frames_pts_s: started.frames_pts_s,
        video_start_unix_s: started.start_unix_s,
        start_rule: started.start_rule,
        start_uncertainty_s: started.start_uncertainty_s,
        start_notes,
        sync,
        content_key: key.finish().0,
    })
}

/// Reads, parses and checks `journey.toml`; returns its text (for the content key) and its
/// contents.
fn read_manifest(manifest_path: &Path) -> Result<(String, JourneyManifest), JourneyError> {
    let manifest_text = read_regular(manifest_path)
        .and_then(|bytes| {
            String::from_utf8(bytes)
                .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e))
        })
        .map_err(|e| invalid(manifest_path, format!("cannot read: {e}")))?;
    let manifest = parse_journey_manifest(manifest_path, &manifest_text)?;
    Ok((manifest_text, manifest))
}

/// Parses and checks the text of `journey.toml`; `path` is only used in error messages.
pub fn parse_journey_manifest(path: &Path, text: &str) -> Result<JourneyManifest, JourneyError> {
    let manifest: JourneyManifest =
        toml::from_str(text).map_err(|e| invalid(path, crate::layout::toml_error(text, &e)))?;
    check_manifest(path, &manifest)?;
    Ok(manifest)
}

/// A journey's frames and the moment its first frame was taken on the phone clock.
struct StartedSource {
    source: FrameSource,
    frames_pts_s: Vec<f64>,
    start_unix_s: f64,
    start_rule: String,
    start_uncertainty_s: f64,
}

/// The frames of a journey recorded as one video file, with its start taken from journey.toml
/// or the container's creation time. Adds the video's digest to `key`.
fn video_source(
    video: &Path,
    manifest: &JourneyManifest,
    key: &mut Hasher,
    start_notes: &mut Vec<String>,
) -> Result<StartedSource, JourneyError> {
    let info = video::read_video_path(video).map_err(|source| JourneyError::Video {
        path: video.to_path_buf(),
        source,
    })?;
    if info.frames_pts_s.is_empty() {
        return Err(invalid(video, "the video track has no frames"));
    }
    let (sha, _) = Sha256::of_reader(open_regular(video)?)?;
    key.update(sha.as_bytes());
    let (start, rule, uncertainty) = match (
        manifest.start_unix_s,
        info.creation_time_unix_s,
        manifest.creation_time_marks,
    ) {
        (Some(start), _, _) => (start, "start_unix_s".to_string(), 0.0),
        (None, Some(created), marks) => {
            let marks = marks.unwrap_or_else(|| {
                start_notes.push(
                    "journey.toml does not say whether creation_time marks the start or the end of the recording: start assumed"
                        .to_string(),
                );
                CreationTimeMarks::Start
            });
            // creation_time has whole seconds: the true moment lies up to a second after it.
            match marks {
                CreationTimeMarks::Start => {
                    (created as f64, "creation-time-is-start".to_string(), 1.0)
                }
                CreationTimeMarks::End => (
                    created as f64 - info.duration_s,
                    "creation-time-is-end".to_string(),
                    1.0,
                ),
            }
        }
        (None, None, _) => {
            return Err(invalid(
                video,
                "the video has no creation_time and journey.toml has no start_unix_s: the video's start on the phone clock is unknown",
            ));
        }
    };
    let pts = info.frames_pts_s.clone();
    Ok(StartedSource {
        source: FrameSource::Video {
            path: video.to_path_buf(),
            info: Box::new(info),
        },
        frames_pts_s: pts,
        start_unix_s: start,
        start_rule: rule,
        start_uncertainty_s: uncertainty,
    })
}

/// The frames of a journey given as `frames/` with `frames.csv`, which needs `start_unix_s`
/// in journey.toml. Adds the digests of frames.csv and every frame file to `key`.
fn folder_source(
    dir: &Path,
    manifest_path: &Path,
    manifest: &JourneyManifest,
    key: &mut Hasher,
) -> Result<StartedSource, JourneyError> {
    let frames_dir = dir.join("frames");
    let frames_csv = dir.join("frames.csv");
    let start = manifest.start_unix_s.ok_or_else(|| {
        invalid(
            manifest_path,
            "start_unix_s is required when the journey has frames/ instead of a video",
        )
    })?;
    let csv_bytes =
        read_regular(&frames_csv).map_err(|e| invalid(&frames_csv, format!("cannot read: {e}")))?;
    let pts = parse_frames_csv(&frames_csv, &csv_bytes)?;
    key.update(Sha256::of_bytes(&csv_bytes).as_bytes());
    for (_, path) in frame_files(&frames_dir, pts.len())? {
        let (sha, _) = Sha256::of_reader(open_regular(&path)?)?;
        key.update(sha.as_bytes());
    }
    Ok(StartedSource {
        source: FrameSource::Folder { csv: frames_csv },
        frames_pts_s: pts,
        start_unix_s: start,
        start_rule: "start_unix_s".to_string(),
        start_uncertainty_s: 0.0,
    })
}

/// The manifest's sync events, each with its frame resolved to a presentation time.
fn sync_events(
    manifest_path: &Path,
    manifest: &JourneyManifest,
    frames_pts_s: &[f64],
) -> Result<Vec<SyncEvent>, JourneyError> {
    let mut sync = Vec::with_capacity(manifest.sync.len());
    for (i, entry) in manifest.sync.iter().enumerate() {
        let pts_s = match (entry.frame, entry.pts_s) {
            (Some(frame), None) => *frames_pts_s.get(frame).ok_or_else(|| {
                invalid(
                    manifest_path,
                    format!(
                        "sync event {}: frame {frame} does not exist (the journey has {} frames)",
                        i + 1,
                        frames_pts_s.len()
                    ),
                )
            })?,
            (None, Some(pts)) => pts,
            _ => {
                return Err(invalid(
                    manifest_path,
                    format!(
                        "sync event {}: give exactly one of frame and pts_s, with wheel_unix_s",
                        i + 1
                    ),
                ));
            }
        };
        sync.push(SyncEvent {
            pts_s,
            wheel_unix_s: entry.wheel_unix_s,
        });
    }
    Ok(sync)
}

fn check_manifest(path: &Path, manifest: &JourneyManifest) -> Result<(), JourneyError> {
    let corridor_ok = manifest
        .corridor
        .strip_prefix('C')
        .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()));
    if !corridor_ok {
        return Err(invalid(
            path,
            format!(
                "corridor: expected C followed by a number (C1..C6), found {:?}",
                manifest.corridor
            ),
        ));
    }
    if manifest.pass == 0 {
        return Err(invalid(path, "pass: expected 1 or more, found 0"));
    }
    if manifest.device.trim().is_empty() {
        return Err(invalid(path, "device is empty"));
    }
    if !valid_pseudonym(&manifest.volunteer) {
        return Err(invalid(
            path,
            format!(
                "volunteer {:?} is not a pseudonym (1 to 64 letters, digits, '-' or '_')",
                manifest.volunteer
            ),
        ));
    }
    if manifest.consent.trim().is_empty() {
        return Err(invalid(
            path,
            "consent is empty: a journey needs the consent form version",
        ));
    }
    if let Some(start) = manifest.start_unix_s
        && !(start.is_finite() && start > 0.0)
    {
        return Err(invalid(
            path,
            format!("start_unix_s: expected Unix seconds, found {start}"),
        ));
    }
    Ok(())
}

/// Parses `frames.csv`: header `index,pts_s`, indexes 0, 1, 2, … in order, times increasing.
/// Fields may be quoted, lines may end in CRLF, and a byte-order mark before the header is
/// ignored.
pub fn parse_frames_csv(path: &Path, bytes: &[u8]) -> Result<Vec<f64>, JourneyError> {
    let text = std::str::from_utf8(bytes).map_err(|e| invalid(path, format!("not UTF-8: {e}")))?;
    let (mut reader, mut lines) = csv_lines::reader(text);
    let not_csv = |lines: &mut Lines, error: csv::Error| {
        let line = lines.of(error.position());
        invalid(path, format!("line {line}: not valid CSV: {error}"))
    };
    let mut records = reader.records();
    match records
        .next()
        .transpose()
        .map_err(|e| not_csv(&mut lines, e))?
    {
        Some(header) if header.iter().eq(["index", "pts_s"]) => {}
        found => {
            let found = found.map_or_else(String::new, |r| r.iter().collect::<Vec<_>>().join(","));
            return Err(invalid(
                path,
                format!("line 1: expected the header \"index,pts_s\", found {found:?}"),
            ));
        }
    }
    let mut pts = Vec::new();
    for record in records {
        let record = record.map_err(|e| not_csv(&mut lines, e))?;
        let line_no = lines.of(record.position());
        if record.iter().all(str::is_empty) {
            continue;
        }
        let (Some(index), Some(time), 2) = (record.get(0), record.get(1), record.len()) else {
            return Err(invalid(
                path,
                format!(
                    "line {line_no}: expected 2 fields (index,pts_s), found {}",
                    record.len()
                ),
            ));
        };
        let index: usize = index.parse().map_err(|_| {
            invalid(
                path,
                format!("line {line_no}: index {index:?} is not a whole number"),
            )
        })?;
        if index != pts.len() {
            return Err(invalid(
                path,
                format!(
                    "line {line_no}: expected index {}, found {index}",
                    pts.len()
                ),
            ));
        }
        let time: f64 = time
            .parse()
            .ok()
            .filter(|t: &f64| t.is_finite())
            .ok_or_else(|| {
                invalid(
                    path,
                    format!("line {line_no}: pts_s {time:?} is not a number of seconds"),
                )
            })?;
        if let Some(&previous) = pts.last()
            && time <= previous
        {
            return Err(invalid(
                path,
                format!(
                    "line {line_no}: pts_s goes from {previous} to {time}; times must increase"
                ),
            ));
        }
        pts.push(time);
    }
    if pts.is_empty() {
        return Err(invalid(path, "no frames listed"));
    }
    Ok(pts)
}

/// The frame files of `frames/`, named by index (`000123.jpg`, `17.png`), one per index.
fn frame_files(dir: &Path, count: usize) -> Result<Vec<(usize, PathBuf)>, JourneyError> {
    let mut by_index: BTreeMap<usize, PathBuf> = BTreeMap::new();
    for entry in fs::read_dir(dir).map_err(|e| invalid(dir, format!("cannot read: {e}")))? {
        let path = entry?.path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if name.starts_with('.') {
            continue;
        }
        let Some((stem, extension)) = name.rsplit_once('.') else {
            return Err(invalid(
                &path,
                "expected a frame named by its index, like 000123.jpg",
            ));
        };
        let extension = extension.to_ascii_lowercase();
        let index = stem.parse::<usize>().ok().filter(|_| {
            matches!(extension.as_str(), "jpg" | "jpeg" | "png")
                && stem.bytes().all(|b| b.is_ascii_digit())
        });
        let Some(index) = index else {
            return Err(invalid(
                &path,
                "expected a frame named by its index, like 000123.jpg or 17.png",
            ));
        };
        if let Some(other) = by_index.insert(index, path.clone()) {
            return Err(invalid(
                &path,
                format!("frame {index} is also {}", other.display()),
            ));
        }
    }
    if by_index.len() != count || by_index.keys().next_back().is_some_and(|&i| i + 1 != count) {
        return Err(invalid(
            dir,
            format!(
                "frames.csv lists {count} frames (0 to {}) but the folder holds {} frame files",
                count.saturating_sub(1),
                by_index.len()
            ),
        ));
    }
    Ok(by_index.into_iter().collect())
}

/// Decodes a journey's frames into 208×117 JPEGs with their motion energy. `scratch` is an
/// empty folder for the decoder's output; it is emptied again before returning.
pub fn decode_frames(
    journey: &JourneyFolder,
    scratch: &Path,
) -> Result<Vec<JourneyFrame>, JourneyError> {
    let files: Vec<(usize, PathBuf)> = match &journey.source {
        FrameSource::Video { path, .. } => {
            video::extract_frames(path, scratch, FRAME_WIDTH, FRAME_HEIGHT)
                .map_err(|source| JourneyError::Video {
                    path: path.clone(),
                    source,
                })?
                .into_iter()
                .map(|f| (f.index, f.path))
                .collect()
        }
        FrameSource::Folder { .. } => {
            frame_files(&journey.dir.join("frames"), journey.frames_pts_s.len())?
        }
    };
    if files.len() != journey.frames_pts_s.len() {
        return Err(invalid(
            &journey.dir,
            format!(
                "the decoder gave {} frames but the container lists {}",
                files.len(),
                journey.frames_pts_s.len()
            ),
        ));
    }
    let mut frames = Vec::with_capacity(files.len());
    let mut greys = Vec::with_capacity(files.len());
    for ((index, path), &pts_s) in files.iter().zip(&journey.frames_pts_s) {
        let bytes = read_regular(path)?;
        let (jpeg, grey) = published_rendition(path, &bytes)?;
        greys.push(grey);
        frames.push(JourneyFrame {
            index: *index,
            pts_s,
            jpeg,
            motion_energy: 0.0,
        });
    }
    let energy = crate::align::motion_energy(&greys, FRAME_WIDTH as usize, FRAME_HEIGHT as usize);
    for (frame, energy) in frames.iter_mut().zip(energy) {
        frame.motion_energy = energy;
    }
    if let FrameSource::Video { .. } = journey.source {
        for (_, path) in &files {
            let _ = fs::remove_file(path);
        }
    }
    Ok(frames)
}

/// The 208×117 JPEG of a frame image and its grey pixels. A frame already at that size in
/// JPEG is kept byte for byte.
fn published_rendition(path: &Path, bytes: &[u8]) -> Result<(Vec<u8>, Vec<u8>), JourneyError> {
    let image = image::load_from_memory(bytes)
        .map_err(|e| invalid(path, format!("cannot decode the frame: {e}")))?;
    let is_jpeg = bytes.starts_with(&[0xFF, 0xD8]);
    let published_size = image.width() == FRAME_WIDTH && image.height() == FRAME_HEIGHT;
    let sized = if published_size {
        image
    } else {
        image.resize_exact(
            FRAME_WIDTH,
            FRAME_HEIGHT,
            image::imageops::FilterType::Triangle,
        )
    };
    let grey = sized.to_luma8().into_raw();
    let jpeg = if is_jpeg && published_size {
        bytes.to_vec()
    } else {
        let mut out = Vec::new();
        let rgb = sized.to_rgb8();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, FRAME_QUALITY)
            .encode_image(&rgb)
            .map_err(|e| invalid(path, format!("cannot encode the frame: {e}")))?;
        out
    };
    Ok((jpeg, grey))
}

/// Sync events as stored: `[{"pts_s": …, "wheel_unix_s": …}, …]`.
pub fn sync_events_to_json(events: &[SyncEvent]) -> String {
    serde_json::to_string(events).unwrap_or_else(|_| "[]".into())
}

/// Reads sync events stored by [`sync_events_to_json`].
pub fn sync_events_from_json(text: &str) -> Result<Vec<SyncEvent>, serde_json::Error> {
    #[derive(Deserialize)]
    struct Stored {
        pts_s: f64,
        wheel_unix_s: f64,
    }
    let stored: Vec<Stored> = serde_json::from_str(text)?;
    Ok(stored
        .into_iter()
        .map(|s| SyncEvent {
            pts_s: s.pts_s,
            wheel_unix_s: s.wheel_unix_s,
        })
        .collect())
}

/// What `ingest journey` did with one folder.
#[derive(Debug, Clone, Serialize)]
pub struct JourneyOutcome {
    pub path: String,
    pub journey_id: i64,
    pub added: bool,
    pub frames: usize,
    pub notes: Vec<String>,
}

fn blob_ref_of_bytes(bytes: &[u8]) -> BlobRef {
    BlobRef {
        sha256: Sha256::of_bytes(bytes),
        bytes: bytes.len() as u64,
        metadata: metadata::describe(&mut Cursor::new(bytes), bytes.len() as u64),
    }
}

/// Stores the journey in `dir`: its manifest, video, wheel log and every frame as blobs, and
/// its rows in one transaction.
pub async fn ingest_journey(store: &Store, dir: &Path) -> Result<JourneyOutcome, JourneyError> {
    let journey = read_journey_folder(dir)?;
    if let Some(journey_id) = store
        .journey_id_by_content_key(&journey.content_key)
        .await?
    {
        return Ok(JourneyOutcome {
            path: dir.display().to_string(),
            journey_id,
            added: false,
            frames: journey.frames_pts_s.len(),
            notes: journey.start_notes,
        });
    }
    let blobs = store.blobs().clone();
    let scratch = tempfile::Builder::new()
        .prefix("frames-")
        .tempdir_in(blobs.tmp_dir())?;
    let frames = decode_frames(&journey, scratch.path())?;

    let manifest_bytes = read_regular(&journey.manifest_path)?;
    let wheel_bytes = read_regular(&journey.wheel_path)?;
    let mut staged = vec![
        blobs.stage_bytes(&manifest_bytes)?,
        blobs.stage_bytes(&wheel_bytes)?,
    ];
    let video = match &journey.source {
        FrameSource::Video { path, .. } => {
            let read = read_and_describe(path)?;
            let mut staging = blobs.stage()?;
            std::io::copy(&mut open_regular(path)?, &mut staging)?;
            let stage = staging.finish()?;
            if stage.sha256 != read.sha256 {
                return Err(invalid(path, "the video changed while it was being read"));
            }
            staged.push(stage);
            Some(BlobRef {
                sha256: read.sha256,
                bytes: read.bytes,
                metadata: read.metadata,
            })
        }
        FrameSource::Folder { .. } => None,
    };
    let mut new_frames = Vec::with_capacity(frames.len());
    for frame in &frames {
        let blob = blob_ref_of_bytes(&frame.jpeg);
        if !blobs.contains(&blob.sha256) {
            staged.push(blobs.stage_bytes(&frame.jpeg)?);
        }
        new_frames.push(NewFrame {
            index: frame.index,
            pts_s: frame.pts_s,
            blob,
            motion_energy: Some(frame.motion_energy),
        });
    }
    let publish_blobs = blobs.clone();
    tokio::task::spawn_blocking(move || publish_blobs.publish(staged))
        .await
        .map_err(std::io::Error::other)??;

    let manifest = &journey.manifest;
    let new = NewJourney {
        content_key: journey.content_key,
        fields: JourneyFields {
            corridor: manifest.corridor.clone(),
            pass: manifest.pass,
            device: manifest.device.clone(),
            volunteer: manifest.volunteer.clone(),
            consent: Some(manifest.consent.clone()),
            notes: manifest.notes.clone(),
            source_path: dir.display().to_string(),
            video_start_unix_ns: (journey.video_start_unix_s * 1e9).round() as i64,
            start_rule: journey.start_rule.clone(),
            start_uncertainty_s: journey.start_uncertainty_s,
            clock_offset_s: manifest.clock_offset_s,
            sync_events: sync_events_to_json(&journey.sync),
        },
        manifest: BlobRef {
            sha256: Sha256::of_bytes(&manifest_bytes),
            bytes: manifest_bytes.len() as u64,
            metadata: MediaMetadata {
                media_type: Some("application/toml".into()),
                ..MediaMetadata::default()
            },
        },
        video,
        wheel: BlobRef {
            sha256: Sha256::of_bytes(&wheel_bytes),
            bytes: wheel_bytes.len() as u64,
            metadata: MediaMetadata {
                media_type: Some("text/csv".into()),
                ..MediaMetadata::default()
            },
        },
        wheel_metadata: journey.wheel.metadata.clone(),
        wheel_samples: journey
            .wheel
            .samples
            .iter()
            .map(|s| StoredWheelSample {
                line: s.line,
                t_unix_ns: s.t_unix_ns,
                ticks: s.ticks,
                distance_m: s.distance_m,
            })
            .collect(),
        frames: new_frames,
    };
    let (journey_id, added) = store.insert_journey(&new).await?;
    Ok(JourneyOutcome {
        path: dir.display().to_string(),
        journey_id,
        added,
        frames: frames.len(),
        notes: journey.start_notes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames(text: &[u8]) -> Result<Vec<f64>, String> {
        parse_frames_csv(Path::new("frames.csv"), text).map_err(|e| e.to_string())
    }

    #[test]
    fn frames_csv_reads_quoted_fields_crlf_and_a_byte_order_mark() {
        let text = b"\xEF\xBB\xBFindex,pts_s\r\n0,0.0\r\n\"1\",\"0.033367\"\r\n\r\n2, 0.066733\r\n";
        assert_eq!(frames(text).unwrap(), vec![0.0, 0.033367, 0.066733]);
    }

    #[test]
    fn frames_csv_errors_name_the_line() {
        assert_eq!(
            frames(b"index,pts_s\n0,0.0\n2,0.1\n").unwrap_err(),
            "frames.csv: line 3: expected index 1, found 2"
        );
        assert_eq!(
            frames(b"index,pts_s\r\n0,0.0\r\n1,\"0,1\",x\r\n").unwrap_err(),
            "frames.csv: line 3: expected 2 fields (index,pts_s), found 3"
        );
        assert_eq!(
            frames(b"index,pts_s\n0,0.5\n1,0.5\n").unwrap_err(),
            "frames.csv: line 3: pts_s goes from 0.5 to 0.5; times must increase"
        );
        assert_eq!(
            frames(b"frame,time\n0,0.0\n").unwrap_err(),
            "frames.csv: line 1: expected the header \"index,pts_s\", found \"frame,time\""
        );
    }
}
