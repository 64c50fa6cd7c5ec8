//! Time alignment of video frames to the wheel log (SPEC §5), and the journey checks.
//!
//! frame time on the wheel clock = video start (phone clock) + pts − offset (+ drift × pts).

use serde::Serialize;

use crate::wheel::WheelLog;

/// A moment seen on both clocks: the frame with this presentation time was taken at this
/// wheel-clock instant (a clap, a light, a marked tick), from `[[sync]]` in `journey.toml`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SyncEvent {
    pub pts_s: f64,
    pub wheel_unix_s: f64,
}

/// Where the clock offset came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum OffsetSource {
    /// Fitted from sync events.
    Sync,
    /// `clock_offset_s` in journey.toml, or `--offset`.
    Given,
    /// Estimated by matching the wheel's speed against the video's visual motion.
    Estimated,
}

/// Why a frame has no position, or that it has one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FrameStatus {
    Ok,
    BeforeLog,
    AfterLog,
    InGap,
}

/// One frame's alignment: a row of `curator align`'s CSV.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AlignedFrame {
    pub index: usize,
    pub pts_s: f64,
    pub t_wheel_unix_s: f64,
    pub position_m: Option<f64>,
    pub uncertainty_m: Option<f64>,
    pub status: FrameStatus,
}

/// How much a finding matters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    /// Blocks a release.
    Error,
    /// Listed for review.
    Warning,
    Info,
}

/// Something a maintainer should look at, with a stable kebab-case code.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JourneyFinding {
    pub code: &'static str,
    pub severity: Severity,
    pub message: String,
    /// The span of frames concerned, when the finding is about a part of the journey.
    pub first_frame: Option<usize>,
    pub last_frame: Option<usize>,
}

/// Everything alignment needs about one journey.
#[derive(Debug, Clone)]
pub struct AlignInput<'a> {
    /// The video's start on the phone clock, Unix seconds (from `creation_time` by the recorded
    /// rule, or `start_unix_s` for a frames folder).
    pub video_start_unix_s: f64,
    /// How far `video_start_unix_s` may be from the truth, seconds (0.5 for a whole-second
    /// `creation_time`): used to size the estimation search and the uncertainty.
    pub video_start_uncertainty_s: f64,
    /// Presentation times, seconds, in presentation order.
    pub frames_pts_s: &'a [f64],
    /// Frame-difference energy per frame (see [`motion_energy`]), for estimation.
    pub motion_energy: Option<&'a [f64]>,
    pub wheel: &'a WheelLog,
    pub sync: &'a [SyncEvent],
    /// `clock_offset_s` from journey.toml: phone clock minus wheel clock.
    pub clock_offset_s: Option<f64>,
    /// The corridor's surveyed length, for `--scale-to-length` and the length check.
    pub corridor_length_m: Option<f64>,
    /// Nominal frame rate of the device, for the frame-rate check, when known.
    pub device_fps: Option<f64>,
}

/// Settings of one alignment.
#[derive(Debug, Clone)]
pub struct AlignOptions {
    /// `--offset S`: use exactly this offset.
    pub offset_override_s: Option<f64>,
    /// Half-width of the window searched when estimating the offset, seconds.
    pub search_window_s: f64,
    /// Longest gap between wheel samples that is still interpolated across, seconds.
    pub max_gap_s: f64,
    /// Rescale distances so that the journey's length is the corridor's surveyed length.
    pub scale_to_length: bool,
}

impl Default for AlignOptions {
    fn default() -> Self {
        Self {
            offset_override_s: None,
            search_window_s: 5.0,
            max_gap_s: 1.0,
            scale_to_length: false,
        }
    }
}

/// The result of aligning one journey.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Alignment {
    pub offset_s: f64,
    pub offset_source: OffsetSource,
    pub drift_ppm: f64,
    /// 0 to 1: how sure the offset is (1 for a given offset).
    pub confidence: f64,
    /// Factor applied to wheel distances (1 unless scaled to the corridor's length).
    pub scale: f64,
    /// Residuals of the sync-event fit, seconds (empty for other sources).
    pub residuals_s: Vec<f64>,
    pub frames: Vec<AlignedFrame>,
    pub findings: Vec<JourneyFinding>,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AlignError {
    #[error("{0}")]
    Input(String),
    #[error("cannot estimate the clock offset: {0}")]
    Estimation(String),
}

/// Aligns every frame to the wheel log.
pub fn align(_input: &AlignInput<'_>, _options: &AlignOptions) -> Result<Alignment, AlignError> {
    Err(AlignError::Input("alignment is not built yet".into()))
}

/// Frame-difference energy of a sequence of grey frames of equal size (`width`×`height`,
/// row-major): for each frame, the mean absolute difference to the previous one (0 for the
/// first).
pub fn motion_energy(_frames: &[Vec<u8>], _width: usize, _height: usize) -> Vec<f64> {
    Vec::new()
}
