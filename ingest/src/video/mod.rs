//! Video containers (MP4, MOV, 3GP): per-frame presentation times from the sample tables, and
//! the container's own metadata, read without decoding pixels; and frame extraction.
//!
//! [`read_video`] walks the ISO-BMFF boxes with its own bounded walker ([`boxes`]): the top
//! level with seeks, so the `mdat` (the whole picture data) is skipped wherever it sits, and the
//! small `moov` in memory. It picks the first video track (`hdlr` `vide`) and computes every
//! frame's presentation time the way FFmpeg's mov demuxer does ([`timeline`] documents the edit
//! list rule), because SPEC §5 pins the times to `ffprobe -show_frames`. It never decodes and
//! never panics, hangs or allocates without bound on damaged input: every count is checked
//! against the bytes of its box before anything is allocated.
//!
//! [`extract_frames`] is the only part that decodes, and it does so through the `ffmpeg` command
//! line tool (see [`extract`]); nothing here links to a codec library.

mod boxes;
mod extract;
mod metadata;
mod timeline;

#[cfg(test)]
mod tests;

use std::io::{Read, Seek};
use std::path::{Path, PathBuf};

use serde::Serialize;

use boxes::{Bytes, boxes, child, descend, fourcc};

pub use extract::extract_frames;

/// What a video container says about itself and its video track.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct VideoInfo {
    /// Codec four-character code of the video track (`avc1`, `hvc1`, `mp4v`, ...).
    pub codec: Option<String>,
    /// The video track's timescale (ticks per second).
    pub timescale: u32,
    /// Frames shown, as ffprobe counts them: the samples the edit list keeps. Equal to
    /// `frames_pts_s.len()`.
    pub frame_count: usize,
    /// Samples in the video track, including any the edit list leaves out.
    pub sample_count: usize,
    /// Presentation duration of the video track, seconds, as ffprobe reports the stream's
    /// duration (the smaller of mdhd and the stts total, cut to the edit list).
    pub duration_s: f64,
    /// `mvhd` creation time as Unix seconds (whole seconds, UTC); `None` when the file has 0.
    pub creation_time_unix_s: Option<i64>,
    /// Display rotation, degrees clockwise, from the track header matrix: 0, 90, 180 or 270
    /// (ffprobe's display-matrix `rotation` negated: an upright iPhone video is 90).
    pub rotation_deg: Option<u16>,
    /// Coded size of the video track (from the sample entry; the track header's display size
    /// when the sample entry has none).
    pub width: Option<u32>,
    pub height: Option<u32>,
    pub make: Option<String>,
    pub model: Option<String>,
    pub software: Option<String>,
    /// A local creation date as written by the phone (QuickTime `creationdate`, with offset).
    pub local_creation: Option<String>,
    /// ISO 6709 location (`©xyz` or QuickTime `location.ISO6709`): latitude, longitude, altitude.
    pub location: Option<(f64, f64, Option<f64>)>,
    /// Every frame's presentation time in seconds, in presentation order, as `ffprobe
    /// -show_frames` reports `pts_time`.
    pub frames_pts_s: Vec<f64>,
    /// The same times in ticks of `timescale`, exact.
    pub frames_pts_ticks: Vec<i64>,
    /// The video track's edit list as stored, `(media_time, duration in movie ticks)`;
    /// `media_time` -1 is an empty edit.
    pub edit_list: Vec<(i64, u64)>,
    pub warnings: Vec<String>,
}

/// A frame written by [`extract_frames`].
#[derive(Debug, Clone, PartialEq)]
pub struct ExtractedFrame {
    /// 0-based index in presentation order.
    pub index: usize,
    pub pts_s: f64,
    pub path: PathBuf,
}

#[derive(Debug, thiserror::Error)]
pub enum VideoError {
    #[error("{0}")]
    Malformed(String),
    #[error("reading the video: {0}")]
    Io(#[from] std::io::Error),
    #[error("{0}")]
    Decoder(String),
}

/// Seconds between 1904-01-01 (the QuickTime epoch) and 1970-01-01, both UTC.
const QUICKTIME_EPOCH_OFFSET_S: i64 = 2_082_844_800;

/// Reads the container structure of the video behind `reader` (`len` bytes).
///
/// Reads box headers and the `moov` box only. Survivable oddities become `warnings`; a file
/// without a readable video track is an error.
pub fn read_video<R: Read + Seek>(reader: &mut R, len: u64) -> Result<VideoInfo, VideoError> {
    let top = boxes::read_top_level(reader, len)?;
    let moov = top.moov.as_slice();
    let mut info = VideoInfo::default();

    let mvhd = child(moov, b"mvhd")?.ok_or_else(|| {
        VideoError::Malformed("moov has no mvhd box: expected the movie header, found none".into())
    })?;
    let (movie_timescale, creation) = read_mvhd(mvhd)?;
    info.creation_time_unix_s = (creation != 0)
        .then(|| i64::try_from(creation).unwrap_or(i64::MAX) - QUICKTIME_EPOCH_OFFSET_S);

    let mut handlers = Vec::new();
    let mut video = None;
    for b in boxes(moov) {
        let b = b?;
        if &b.kind != b"trak" {
            continue;
        }
        let handler = match descend(b.body, &[b"mdia", b"hdlr"])? {
            Some(hdlr) => {
                let mut r = Bytes::new(hdlr, "hdlr");
                r.skip(8)?;
                r.fourcc()?
            }
            None => *b"????",
        };
        if &handler == b"vide" {
            video = Some(b.body);
            break;
        }
        handlers.push(fourcc(handler));
    }
    let Some(trak) = video else {
        return Err(VideoError::Malformed(format!(
            "no video track: expected a trak whose hdlr is `vide`, found {} other tracks ({})",
            handlers.len(),
            handlers.join(", ")
        )));
    };

    let tkhd = child(trak, b"tkhd")?.ok_or_else(|| {
        VideoError::Malformed(
            "the video track has no tkhd box: expected the track header, found none".into(),
        )
    })?;
    let header = read_tkhd(tkhd)?;
    info.rotation_deg = rotation(&header.matrix, &mut info.warnings);

    let mdhd = descend(trak, &[b"mdia", b"mdhd"])?.ok_or_else(|| {
        VideoError::Malformed(
            "the video track has no mdhd box: expected the media header, found none".into(),
        )
    })?;
    let (timescale, media_duration) = read_mdhd(mdhd)?;
    if timescale == 0 {
        return Err(VideoError::Malformed(
            "the video track's mdhd timescale is 0: expected ticks per second".into(),
        ));
    }
    info.timescale = timescale;

    let stbl = descend(trak, &[b"mdia", b"minf", b"stbl"])?.ok_or_else(|| {
        VideoError::Malformed(
            "the video track has no stbl box: expected the sample tables, found none".into(),
        )
    })?;
    let mut tables = timeline::Tables::default();
    for b in boxes(stbl) {
        let b = b?;
        let slot = match &b.kind {
            b"stsd" => {
                read_stsd(b.body, &mut info)?;
                continue;
            }
            b"stts" => &mut tables.stts,
            b"ctts" => &mut tables.ctts,
            b"stss" => &mut tables.stss,
            b"stsz" => &mut tables.stsz,
            b"stz2" => &mut tables.stz2,
            b"stsc" => &mut tables.stsc,
            b"stco" => &mut tables.stco,
            b"co64" => &mut tables.co64,
            _ => continue,
        };
        // FFmpeg reads the first of each table; duplicates are ignored.
        if slot.is_none() {
            *slot = Some(b.body);
        }
    }
    if info.width.is_none() && header.width > 0 && header.height > 0 {
        info.width = Some(header.width);
        info.height = Some(header.height);
    }

    let samples = timeline::read_samples(&tables, len, &mut info.warnings)?;
    info.sample_count = samples.len();
    if samples.len() == 0 {
        let fragmented = top.fragmented || child(moov, b"mvex")?.is_some();
        return Err(VideoError::Malformed(if fragmented {
            "fragmented MP4 (moof boxes): expected the samples in the moov's tables, found none; \
             fragmented files are not supported"
                .to_owned()
        } else {
            "the video track has no samples".to_owned()
        }));
    }

    let edits = match descend(trak, &[b"edts", b"elst"])? {
        Some(elst) => timeline::read_edits(elst)?,
        None => Vec::new(),
    };
    info.edit_list = edits.iter().map(|e| (e.media_time, e.duration)).collect();
    let edits = if !edits.is_empty() && movie_timescale == 0 {
        info.warnings.push(
            "the mvhd timescale is 0, so the edit list cannot be read; it is ignored".to_owned(),
        );
        Vec::new()
    } else {
        edits
    };
    let (ticks, edited_duration) = timeline::presentation_ticks(
        &samples,
        &edits,
        movie_timescale,
        timescale,
        &mut info.warnings,
    );
    if ticks.is_empty() {
        info.warnings
            .push("the edit list leaves none of the video track's frames shown".to_owned());
    }
    // FFmpeg's stream duration, which ffprobe reports: the smaller of the mdhd duration and the
    // sum of the stts deltas (phones round the mdhd one differently), then no more than the
    // edit list's total.
    let media_duration = i64::try_from(media_duration).unwrap_or(i64::MAX);
    let mut duration_ticks = match (media_duration, samples.end_dts) {
        (0, stts) => stts,
        (mdhd, 0) => mdhd,
        (mdhd, stts) => mdhd.min(stts),
    };
    if let Some(edited) = edited_duration {
        duration_ticks = duration_ticks.min(edited);
    }
    info.duration_s = duration_ticks as f64 / f64::from(timescale);
    info.frames_pts_s = ticks
        .iter()
        .map(|&t| t as f64 / f64::from(timescale))
        .collect();
    info.frame_count = ticks.len();
    info.frames_pts_ticks = ticks;

    metadata::read_movie_metadata(moov, &mut info);
    Ok(info)
}

/// [`read_video`] on a file.
pub fn read_video_path(path: &Path) -> Result<VideoInfo, VideoError> {
    let mut file = crate::inspect::open_regular(path)?;
    let len = file.metadata()?.len();
    read_video(&mut file, len)
}

/// The movie timescale and the creation time (seconds since 1904, 0 when unset).
fn read_mvhd(body: &[u8]) -> Result<(u32, u64), VideoError> {
    let mut b = Bytes::new(body, "mvhd");
    let version = b.u8()?;
    b.skip(3)?;
    if version == 1 {
        let creation = b.u64()?;
        b.skip(8)?;
        Ok((b.u32()?, creation))
    } else {
        let creation = u64::from(b.u32()?);
        b.skip(4)?;
        Ok((b.u32()?, creation))
    }
}

/// The track's timescale and duration in its ticks.
fn read_mdhd(body: &[u8]) -> Result<(u32, u64), VideoError> {
    let mut b = Bytes::new(body, "mdhd");
    let version = b.u8()?;
    b.skip(3)?;
    if version == 1 {
        b.skip(16)?;
        let timescale = b.u32()?;
        Ok((timescale, b.u64()?))
    } else {
        b.skip(8)?;
        let timescale = b.u32()?;
        Ok((timescale, u64::from(b.u32()?)))
    }
}

#[derive(Debug)]
struct TrackHeader {
    /// The first two rows' a, b, c, d (16.16 fixed point), which carry the rotation.
    matrix: [i32; 4],
    width: u32,
    height: u32,
}

fn read_tkhd(body: &[u8]) -> Result<TrackHeader, VideoError> {
    let mut b = Bytes::new(body, "tkhd");
    let version = b.u8()?;
    b.skip(3)?;
    // Times, track id, reserved, duration; then reserved, layer, group, volume, reserved.
    b.skip(if version == 1 { 32 } else { 20 })?;
    b.skip(16)?;
    let mut m = [0i32; 9];
    for v in &mut m {
        *v = b.i32()?;
    }
    let width = b.u32()? >> 16;
    let height = b.u32()? >> 16;
    Ok(TrackHeader {
        matrix: [m[0], m[1], m[3], m[4]],
        width,
        height,
    })
}

/// The clockwise display rotation of a track header matrix `[a b; c d]`: the angle FFmpeg
/// reports as `rotation` (counter-clockwise), negated. `[0 1; -1 0]` (an iPhone held upright)
/// is 90. Anything not within a degree of a quarter turn is not a rotation we can record.
fn rotation(matrix: &[i32; 4], warnings: &mut Vec<String>) -> Option<u16> {
    let [a, b, c, d] = matrix.map(f64::from);
    if a == 0.0 && b == 0.0 && c == 0.0 && d == 0.0 {
        warnings.push("the track header's matrix is all zeros; rotation unknown".to_owned());
        return None;
    }
    let degrees = b.atan2(a).to_degrees().rem_euclid(360.0);
    let quarter = (degrees / 90.0).round();
    // A rotation's second row is the first turned a quarter: c = -b, d = a, so its angle is
    // the negative of the first's. A mirror or shear fails this.
    let second = (c.atan2(d).to_degrees() + degrees).rem_euclid(360.0);
    if (degrees - quarter * 90.0).abs() > 1.0 || second.min(360.0 - second) > 1.0 {
        warnings.push(format!(
            "the track header's matrix [{} {}; {} {}] is not a rotation by a quarter turn",
            matrix[0], matrix[1], matrix[2], matrix[3]
        ));
        return None;
    }
    Some(((quarter as u16) % 4) * 90)
}

/// The first sample entry's four-character code and, for a visual sample entry, its coded size.
fn read_stsd(body: &[u8], info: &mut VideoInfo) -> Result<(), VideoError> {
    let mut b = Bytes::new(body, "stsd");
    b.skip(8)?; // version, flags, entry count
    let Some(entry) = boxes(b.rest()).next() else {
        return Ok(());
    };
    let entry = entry?;
    info.codec = Some(fourcc(entry.kind));
    // Visual sample entry: 6 reserved, data reference index, 16 bytes of pre-defined and
    // reserved fields, then width and height.
    let mut e = Bytes::new(entry.body, "visual sample entry");
    if e.skip(24).is_ok()
        && let (Ok(w), Ok(h)) = (e.u16(), e.u16())
        && w > 0
        && h > 0
    {
        info.width = Some(u32::from(w));
        info.height = Some(u32::from(h));
    }
    Ok(())
}
