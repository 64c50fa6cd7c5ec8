//! Video containers (MP4, MOV, 3GP): per-frame presentation times from the sample tables, and
//! the container's own metadata, read without decoding pixels; and frame extraction.

use std::io::{Read, Seek};
use std::path::{Path, PathBuf};

use serde::Serialize;

/// What a video container says about itself and its video track.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct VideoInfo {
    /// Codec four-character code of the video track (`avc1`, `hvc1`, `mp4v`, ...).
    pub codec: Option<String>,
    /// The video track's timescale (ticks per second).
    pub timescale: u32,
    pub frame_count: usize,
    /// Presentation duration of the video track, seconds.
    pub duration_s: f64,
    /// `mvhd` creation time as Unix seconds (whole seconds, UTC); `None` when the file has 0.
    pub creation_time_unix_s: Option<i64>,
    /// Display rotation from the track header matrix: 0, 90, 180 or 270.
    pub rotation_deg: Option<u16>,
    /// Coded size of the video track.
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

/// Reads the container structure of the video behind `reader` (`len` bytes).
pub fn read_video<R: Read + Seek>(_reader: &mut R, _len: u64) -> Result<VideoInfo, VideoError> {
    Err(VideoError::Malformed("video reading is not built yet".into()))
}

/// Decodes every frame of `video` to a `width`×`height` JPEG in `out_dir`.
pub fn extract_frames(
    _video: &Path,
    _out_dir: &Path,
    _width: u32,
    _height: u32,
) -> Result<Vec<ExtractedFrame>, VideoError> {
    Err(VideoError::Decoder("frame extraction is not built yet".into()))
}
