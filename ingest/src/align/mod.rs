//! Time alignment of video frames to the wheel log (SPEC §5), and the journey checks.
//!
//! frame time on the wheel clock `t_i = video_start_unix_s + pts_i − offset + drift × pts_i`
//! (`drift_ppm = drift × 1e6`). The offset is phone clock minus wheel clock, and it absorbs
//! any error of the video's start: an offset measured for a whole-second `creation_time` is
//! only right for that start.
//!
//! - Where the offset comes from, in order of preference: [`offset`].
//! - How it is estimated from motion when nothing gives it: [`estimate`].
//! - Interpolation, gaps and the treatment of per-tick logs: [`interpolate`].
//! - The plausibility checks and their codes: [`checks`] and [`FINDING_CODES`].
//!
//! **Position** is the wheel log's distance, linearly interpolated at `t_i`, as logged (not
//! re-zeroed). With `scale_to_length`, `factor = corridor_length_m / (last − first logged
//! distance)` and `position = first + (distance − first) × factor`, so the journey's measured
//! span becomes the corridor's length without moving its start.
//!
//! **Uncertainty** of a positioned frame, metres:
//! `sqrt(0.10² + (speed × σ_t)²)` with `σ_t = sqrt(σ_offset² + (interval / 2)²)`, where
//! `speed` is the wheel's mean speed over ±0.25 s around `t_i`, `interval` the mean of the
//! frame's intervals to its neighbours (the instant a frame stands for is known to about half
//! an interval), and `σ_offset` is 0 for `--offset`, `video_start_uncertainty_s` for
//! `clock_offset_s`, the fit's residual RMS for three or more sync events (0 for one or two),
//! and the estimate's σ for an estimated offset. The wheel's ±5 % scale error is not in it:
//! it is a bias of the whole journey, flagged by the length check, not a per-frame scatter.

mod checks;
mod estimate;
mod interpolate;
mod offset;
pub mod prepared;
#[cfg(test)]
mod tests;

use serde::Serialize;

use crate::wheel::WheelLog;

pub use checks::FINDING_CODES;
use interpolate::{Located, Track};

/// The wheel's precision, metres (SPEC §3): the floor of every frame's uncertainty.
pub const WHEEL_PRECISION_M: f64 = 0.10;
/// Half-width of the window the local speed is measured over, seconds.
const SPEED_HALF_WINDOW_S: f64 = 0.25;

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
    /// Standard uncertainty of the offset, seconds (see the module docs for each source).
    pub offset_uncertainty_s: f64,
    /// Last minus first logged distance, metres, before any scaling.
    pub measured_length_m: f64,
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
pub fn align(input: &AlignInput<'_>, options: &AlignOptions) -> Result<Alignment, AlignError> {
    check_input(input, options)?;
    let track = Track::new(input.wheel, options.max_gap_s);
    let clock = offset::choose(input, options, &track)?;

    let first_m = track.distance_m[0];
    let measured_length_m = track.distance_m[track.distance_m.len() - 1] - first_m;
    let scale = if options.scale_to_length {
        let Some(length_m) = input.corridor_length_m else {
            return Err(AlignError::Input(
                "scaling to the corridor's length needs its surveyed length".into(),
            ));
        };
        if measured_length_m <= 0.0 {
            return Err(AlignError::Input(format!(
                "cannot scale to the corridor's length: the wheel log measures {measured_length_m:.2} m \
                 from its first row to its last"
            )));
        }
        length_m / measured_length_m
    } else {
        1.0
    };

    let pts = input.frames_pts_s;
    let origin_s = track.origin_ns as f64 * 1e-9;
    let relative_start_s = input.video_start_unix_s - origin_s;
    let frames = pts
        .iter()
        .enumerate()
        .map(|(index, &pts_s)| {
            let shift_s = pts_s - clock.offset_s + clock.drift * pts_s;
            let t = relative_start_s + shift_s;
            let (status, position_m, uncertainty_m) = match track.locate(t) {
                Located::Before => (FrameStatus::BeforeLog, None, None),
                Located::After => (FrameStatus::AfterLog, None, None),
                Located::InGap => (FrameStatus::InGap, None, None),
                Located::At(distance_m) => {
                    let speed = track.speed_around(t, SPEED_HALF_WINDOW_S).abs() * scale;
                    let interval = frame_interval_s(pts, index);
                    let sigma_t = (clock.sigma_s.powi(2) + (0.5 * interval).powi(2)).sqrt();
                    let uncertainty =
                        (WHEEL_PRECISION_M.powi(2) + (speed * sigma_t).powi(2)).sqrt();
                    (
                        FrameStatus::Ok,
                        Some(first_m + (distance_m - first_m) * scale),
                        Some(uncertainty),
                    )
                }
            };
            AlignedFrame {
                index,
                pts_s,
                t_wheel_unix_s: input.video_start_unix_s + shift_s,
                position_m,
                uncertainty_m,
                status,
            }
        })
        .collect::<Vec<_>>();

    let frame_times_s: Vec<f64> = pts
        .iter()
        .map(|&pts_s| relative_start_s + pts_s - clock.offset_s + clock.drift * pts_s)
        .collect();
    let findings = checks::run(&checks::Context {
        input,
        options,
        track: &track,
        clock: &clock,
        frames: &frames,
        frame_times_s: &frame_times_s,
        scale,
        measured_length_m,
    });
    Ok(Alignment {
        offset_s: clock.offset_s,
        offset_source: clock.source,
        drift_ppm: clock.drift * 1e6,
        confidence: clock.confidence,
        scale,
        residuals_s: clock.residuals_s,
        offset_uncertainty_s: clock.sigma_s,
        measured_length_m,
        frames,
        findings,
    })
}

/// The mean of a frame's intervals to its neighbours (the one there is at either end).
fn frame_interval_s(pts: &[f64], index: usize) -> f64 {
    let before = index
        .checked_sub(1)
        .map(|previous| pts[index] - pts[previous]);
    let after = pts.get(index + 1).map(|next| next - pts[index]);
    match (before, after) {
        (Some(a), Some(b)) => 0.5 * (a + b),
        (Some(a), None) | (None, Some(a)) => a,
        (None, None) => 0.0,
    }
}

fn check_input(input: &AlignInput<'_>, options: &AlignOptions) -> Result<(), AlignError> {
    let input_error = |message: String| Err(AlignError::Input(message));
    let pts = input.frames_pts_s;
    if pts.is_empty() {
        return input_error("the journey has no frames".into());
    }
    if input.wheel.samples.is_empty() {
        return input_error("the wheel log has no samples".into());
    }
    if let Some(index) = pts.iter().position(|pts_s| !pts_s.is_finite()) {
        return input_error(format!(
            "frame {index} has a presentation time that is not finite"
        ));
    }
    if let Some(index) = pts.windows(2).position(|pair| pair[1] <= pair[0]) {
        return input_error(format!(
            "frame times must increase: frame {} is at {} s, frame {} at {} s",
            index,
            pts[index],
            index + 1,
            pts[index + 1]
        ));
    }
    if !input.video_start_unix_s.is_finite() {
        return input_error("the video's start time is not finite".into());
    }
    if input.video_start_uncertainty_s.is_nan() || input.video_start_uncertainty_s < 0.0 {
        return input_error("the video's start uncertainty must be zero or more seconds".into());
    }
    if let Some(energy) = input.motion_energy
        && energy.len() != pts.len()
    {
        return input_error(format!(
            "{} motion energies for {} frames",
            energy.len(),
            pts.len()
        ));
    }
    if let Some(length_m) = input.corridor_length_m
        && !(length_m > 0.0 && length_m.is_finite())
    {
        return input_error(format!("corridor length {length_m} m is not positive"));
    }
    if options.max_gap_s.is_nan() || options.max_gap_s <= 0.0 {
        return input_error(format!("max gap {} s must be positive", options.max_gap_s));
    }
    if !(options.search_window_s >= 0.0 && options.search_window_s <= 600.0) {
        return input_error(format!(
            "search window {} s must be between 0 and 600 s",
            options.search_window_s
        ));
    }
    Ok(())
}

/// Frame-difference energy of a sequence of grey frames of equal size (`width`×`height`,
/// row-major): for each frame, the mean absolute difference to the previous one (0 for the
/// first).
///
/// It is per frame, not per second: [`align`] divides by each frame's interval itself, because
/// it has the presentation times and a variable-rate video's long intervals would otherwise
/// look like bursts of speed.
///
/// # Panics
/// When a frame does not hold `width × height` bytes: that is a bug of the caller, not a fact
/// about the journey.
pub fn motion_energy(frames: &[Vec<u8>], width: usize, height: usize) -> Vec<f64> {
    let size = width * height;
    for (index, frame) in frames.iter().enumerate() {
        assert_eq!(
            frame.len(),
            size,
            "frame {index} holds {} bytes, not {width}×{height}",
            frame.len()
        );
    }
    let mut energy = Vec::with_capacity(frames.len());
    if frames.is_empty() {
        return energy;
    }
    energy.push(0.0);
    // Differences are taken between block means, not pixels: a wall's fine texture makes the
    // pixel difference saturate once the picture moves by a pixel or two per frame, so that a
    // slow walk and a fast one look alike; over 8×8 blocks the difference keeps growing with
    // the shift through walking speeds, and follows the wheel's speed much more closely.
    let blocks: Vec<Vec<f32>> = frames
        .iter()
        .map(|frame| block_means(frame, width, height, MOTION_BLOCK))
        .collect();
    for pair in blocks.windows(2) {
        let total: f64 = pair[0]
            .iter()
            .zip(&pair[1])
            .map(|(a, b)| f64::from((a - b).abs()))
            .sum();
        energy.push(total / pair[1].len().max(1) as f64);
    }
    energy
}

/// Side of the square blocks whose mean grey levels [`motion_energy`] compares.
const MOTION_BLOCK: usize = 8;

/// Mean of each `block`×`block` tile of a grey frame (partial tiles at the edges dropped).
fn block_means(frame: &[u8], width: usize, height: usize, block: usize) -> Vec<f32> {
    let (columns, rows) = (width / block, height / block);
    if columns == 0 || rows == 0 {
        return frame.iter().map(|&v| f32::from(v)).collect();
    }
    let mut means = Vec::with_capacity(columns * rows);
    for row in 0..rows {
        for column in 0..columns {
            let mut sum = 0u32;
            for y in row * block..(row + 1) * block {
                let start = y * width + column * block;
                sum += frame[start..start + block]
                    .iter()
                    .map(|&v| u32::from(v))
                    .sum::<u32>();
            }
            means.push(sum as f32 / (block * block) as f32);
        }
    }
    means
}

/// Mean absolute difference of two equal-sized grey frames.
pub fn frame_difference(previous: &[u8], frame: &[u8]) -> f64 {
    if frame.is_empty() {
        return 0.0;
    }
    let total: u64 = previous
        .iter()
        .zip(frame)
        .map(|(a, b)| u64::from(a.abs_diff(*b)))
        .sum();
    total as f64 / frame.len() as f64
}
