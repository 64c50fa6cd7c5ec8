//! The journey's plausibility checks (SPEC §5): findings with stable kebab-case codes.

use super::interpolate::Track;
use super::offset::ClockModel;
use super::{
    AlignInput, AlignOptions, AlignedFrame, FrameStatus, JourneyFinding, OffsetSource, Severity,
};
use crate::wheel::WheelMode;

/// Every finding code, with what it means. Codes are stable: reports and the review queue key
/// on them.
pub const FINDING_CODES: &[(&str, &str)] = &[
    (
        "too-fast",
        "the wheel moves faster than 2.5 m/s (mean over ±0.25 s) during a span of frames: \
         not walking pace",
    ),
    (
        "wheel-backwards",
        "the wheel's distance falls by more than 0.3 m (or 3 ticks, if more) below its \
         running maximum: pulled back",
    ),
    (
        "log-gap",
        "the wheel log has an interval without data longer than the allowed maximum; frames \
         inside it have no position",
    ),
    (
        "frames-without-position",
        "some frames fall before the log, after it, or in a gap, and have no position \
         (counts by status)",
    ),
    (
        "no-positions",
        "no frame has a position: the video and the wheel log do not overlap (error)",
    ),
    (
        "length-mismatch",
        "the wheel's measured length (last minus first distance) differs from the corridor's \
         surveyed length by more than 5 %",
    ),
    (
        "frame-rate-mismatch",
        "the video's mean frame rate differs from the device's nominal rate by more than 20 %",
    ),
    (
        "offset-low-confidence",
        "the offset was estimated from motion with confidence below 0.3",
    ),
    (
        "offset-at-search-edge",
        "the estimated offset lies at the edge of the searched window, so the true one may lie \
         outside it",
    ),
    (
        "wheel-mode-inferred",
        "the wheel log has no `# mode:` line and its rows read as one per tick (the count moves \
         by one tick every row, at irregular intervals), so long intervals are standing still, \
         not gaps (info)",
    ),
    (
        "sync-residuals-large",
        "a sync event misses the fitted clock model by more than 0.1 s",
    ),
];

const MAX_WALKING_SPEED: f64 = 2.5;
const SPEED_HALF_WINDOW_S: f64 = 0.25;
const BACKWARDS_MIN_M: f64 = 0.3;
const BACKWARDS_MIN_TICKS: f64 = 3.0;
const LENGTH_TOLERANCE: f64 = 0.05;
const FRAME_RATE_TOLERANCE: f64 = 0.20;
const LOW_CONFIDENCE: f64 = 0.3;
const SYNC_RESIDUAL_S: f64 = 0.1;
/// Runs of too-fast frames closer than this are one finding.
const MERGE_S: f64 = 0.5;

pub(crate) struct Context<'a> {
    pub(crate) input: &'a AlignInput<'a>,
    pub(crate) options: &'a AlignOptions,
    pub(crate) track: &'a Track,
    pub(crate) clock: &'a ClockModel,
    pub(crate) frames: &'a [AlignedFrame],
    /// Frame times on the wheel clock, seconds from the log's origin.
    pub(crate) frame_times_s: &'a [f64],
    pub(crate) scale: f64,
    pub(crate) measured_length_m: f64,
}

fn finding(
    code: &'static str,
    severity: Severity,
    message: String,
    span: Option<(usize, usize)>,
) -> JourneyFinding {
    debug_assert!(FINDING_CODES.iter().any(|(known, _)| *known == code));
    JourneyFinding {
        code,
        severity,
        message,
        first_frame: span.map(|(first, _)| first),
        last_frame: span.map(|(_, last)| last),
    }
}

pub(crate) fn run(context: &Context<'_>) -> Vec<JourneyFinding> {
    let mut findings = Vec::new();
    too_fast(context, &mut findings);
    backwards(context, &mut findings);
    gaps(context, &mut findings);
    without_position(context, &mut findings);
    length(context, &mut findings);
    frame_rate(context, &mut findings);
    offset(context, &mut findings);
    wheel_mode(context, &mut findings);
    findings
}

/// A log that declares no form and reads as per-tick changes how its long intervals are
/// read (standing still, not gaps), so the report says so. A log without the line that reads
/// as per-sample is read as logs always were, and needs no word.
fn wheel_mode(context: &Context<'_>, findings: &mut Vec<JourneyFinding>) {
    let wheel = context.input.wheel;
    if !wheel.mode_inferred || wheel.mode != WheelMode::PerTick {
        return;
    }
    findings.push(finding(
        "wheel-mode-inferred",
        Severity::Info,
        "the wheel log has no `# mode:` line; it was read as one row per tick (its count moves \
         by one tick every row, at irregular intervals), so a long interval is the wheel \
         standing still, not a gap"
            .to_owned(),
        None,
    ));
}

/// Frames whose wheel-clock time lies in `[start, end]`, as a span, if any.
fn frames_between(context: &Context<'_>, start: f64, end: f64) -> Option<(usize, usize)> {
    let times = context.frame_times_s;
    let first = times.partition_point(|&t| t < start);
    let after = times.partition_point(|&t| t <= end);
    (after > first).then(|| (first, after - 1))
}

fn too_fast(context: &Context<'_>, findings: &mut Vec<JourneyFinding>) {
    // (first, last, peak speed) of each run.
    let mut runs: Vec<(usize, usize, f64)> = Vec::new();
    for frame in context.frames {
        if frame.status != FrameStatus::Ok {
            continue;
        }
        let t = context.frame_times_s[frame.index];
        let speed = context.track.speed_around(t, SPEED_HALF_WINDOW_S).abs() * context.scale;
        if speed <= MAX_WALKING_SPEED {
            continue;
        }
        match runs.last_mut() {
            Some(run)
                if context.frame_times_s[frame.index] - context.frame_times_s[run.1] <= MERGE_S =>
            {
                run.1 = frame.index;
                run.2 = run.2.max(speed);
            }
            _ => runs.push((frame.index, frame.index, speed)),
        }
    }
    for (first, last, peak) in runs {
        let duration = context.frames[last].pts_s - context.frames[first].pts_s;
        findings.push(finding(
            "too-fast",
            Severity::Warning,
            format!(
                "the wheel moves at up to {peak:.2} m/s (above {MAX_WALKING_SPEED} m/s) for \
                 {duration:.2} s, frames {first} to {last}"
            ),
            Some((first, last)),
        ));
    }
}

fn backwards(context: &Context<'_>, findings: &mut Vec<JourneyFinding>) {
    let track = context.track;
    let threshold_m = track.tick_m.map_or(BACKWARDS_MIN_M, |tick| {
        (BACKWARDS_MIN_TICKS * tick).max(BACKWARDS_MIN_M)
    });
    let report = |peak: usize, low: usize, findings: &mut Vec<JourneyFinding>| {
        let amount = track.distance_m[peak] - track.distance_m[low];
        let (start, end) = (track.t_s[peak], track.t_s[low]);
        let span = frames_between(context, start, end);
        let frames = match span {
            Some((first, last)) => format!("frames {first} to {last}"),
            None => "no frame sees it".into(),
        };
        findings.push(finding(
            "wheel-backwards",
            Severity::Warning,
            format!(
                "the wheel goes back {amount:.2} m over {:.2} s (log lines {} to {}; {frames})",
                end - start,
                context.input.wheel.samples[peak].line,
                context.input.wheel.samples[low].line,
            ),
            span,
        ));
    };
    let mut peak = 0usize;
    // The lowest sample since the peak, while the drop exceeds the threshold.
    let mut low: Option<usize> = None;
    for k in 1..track.distance_m.len() {
        let distance = track.distance_m[k];
        if distance >= track.distance_m[peak] {
            if let Some(low) = low.take() {
                report(peak, low, findings);
            }
            peak = k;
            continue;
        }
        if track.distance_m[peak] - distance > threshold_m
            && low.is_none_or(|low| distance < track.distance_m[low])
        {
            low = Some(k);
        }
    }
    if let Some(low) = low {
        report(peak, low, findings);
    }
}

fn gaps(context: &Context<'_>, findings: &mut Vec<JourneyFinding>) {
    let track = context.track;
    for (k, _) in track.gap.iter().enumerate().filter(|(_, gap)| **gap) {
        let (start, end) = (track.t_s[k], track.t_s[k + 1]);
        let samples = &context.input.wheel.samples;
        let span = frames_between(context, start, end);
        let frames = match span {
            Some((first, last)) => format!("frames {first} to {last} fall in it"),
            None => "no frame falls in it".into(),
        };
        findings.push(finding(
            "log-gap",
            Severity::Warning,
            format!(
                "the wheel log has no data for {:.2} s between lines {} and {} (more than {} s); \
                 {frames}",
                end - start,
                samples[k].line,
                samples[k + 1].line,
                context.options.max_gap_s
            ),
            span,
        ));
    }
}

fn without_position(context: &Context<'_>, findings: &mut Vec<JourneyFinding>) {
    let frames = context.frames;
    let count = |status: FrameStatus| frames.iter().filter(|f| f.status == status).count();
    let (before, after, in_gap) = (
        count(FrameStatus::BeforeLog),
        count(FrameStatus::AfterLog),
        count(FrameStatus::InGap),
    );
    let missing = before + after + in_gap;
    if missing == 0 {
        return;
    }
    let first = frames.iter().position(|f| f.status != FrameStatus::Ok);
    let last = frames.iter().rposition(|f| f.status != FrameStatus::Ok);
    let span = first.zip(last);
    if missing == frames.len() {
        findings.push(finding(
            "no-positions",
            Severity::Error,
            format!(
                "none of the {} frames has a position ({before} before the log, {after} after \
                 it, {in_gap} in gaps): the video and the wheel log do not overlap at offset \
                 {:.3} s",
                frames.len(),
                context.clock.offset_s
            ),
            span,
        ));
        return;
    }
    findings.push(finding(
        "frames-without-position",
        Severity::Warning,
        format!(
            "{missing} of {} frames have no position: {before} before the log, {after} after \
             it, {in_gap} in gaps",
            frames.len()
        ),
        span,
    ));
}

fn length(context: &Context<'_>, findings: &mut Vec<JourneyFinding>) {
    let Some(surveyed_m) = context.input.corridor_length_m else {
        return;
    };
    let measured_m = context.measured_length_m;
    let off = (measured_m - surveyed_m) / surveyed_m;
    if off.abs() <= LENGTH_TOLERANCE {
        return;
    }
    let scaled = if context.options.scale_to_length {
        format!("; positions are scaled by {:.4}", context.scale)
    } else {
        String::new()
    };
    findings.push(finding(
        "length-mismatch",
        Severity::Warning,
        format!(
            "the wheel measures {measured_m:.2} m but the corridor is surveyed at {surveyed_m:.2} m \
             ({:+.1} %, more than {:.0} %){scaled}",
            off * 100.0,
            LENGTH_TOLERANCE * 100.0
        ),
        None,
    ));
}

fn frame_rate(context: &Context<'_>, findings: &mut Vec<JourneyFinding>) {
    let (Some(nominal), [first, .., last]) = (context.input.device_fps, context.input.frames_pts_s)
    else {
        return;
    };
    let frames = context.input.frames_pts_s.len();
    let mean = (frames - 1) as f64 / (last - first);
    let off = (mean - nominal) / nominal;
    if off.abs() <= FRAME_RATE_TOLERANCE {
        return;
    }
    findings.push(finding(
        "frame-rate-mismatch",
        Severity::Warning,
        format!(
            "{frames} frames over {:.2} s is {mean:.2} fps, but the device records at \
             {nominal} fps ({:+.0} %)",
            last - first,
            off * 100.0
        ),
        None,
    ));
}

fn offset(context: &Context<'_>, findings: &mut Vec<JourneyFinding>) {
    let clock = context.clock;
    match clock.source {
        OffsetSource::Estimated => {
            if clock.confidence < LOW_CONFIDENCE {
                findings.push(finding(
                    "offset-low-confidence",
                    Severity::Warning,
                    format!(
                        "the offset {:.3} s was estimated from motion with confidence {:.2} \
                         (below {LOW_CONFIDENCE})",
                        clock.offset_s, clock.confidence
                    ),
                    None,
                ));
            }
            let window = context.options.search_window_s + context.input.video_start_uncertainty_s;
            if clock.offset_s.abs() >= window - 0.05 {
                findings.push(finding(
                    "offset-at-search-edge",
                    Severity::Warning,
                    format!(
                        "the estimated offset {:.3} s is at the edge of the searched ±{window:.2} s; \
                         the true offset may lie outside it",
                        clock.offset_s
                    ),
                    None,
                ));
            }
        }
        OffsetSource::Sync => {
            for (number, residual) in clock.residuals_s.iter().enumerate() {
                if residual.abs() > SYNC_RESIDUAL_S {
                    findings.push(finding(
                        "sync-residuals-large",
                        Severity::Warning,
                        format!(
                            "sync event {} is {residual:+.3} s off the fitted clock model \
                             (more than {SYNC_RESIDUAL_S} s)",
                            number + 1
                        ),
                        None,
                    ));
                }
            }
        }
        OffsetSource::Given => {}
    }
}
