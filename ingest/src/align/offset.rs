//! Choosing the clock model: offset, drift, where they came from and how sure they are.
//!
//! Preference, first that applies: `--offset` (given, exactly, confidence 1), sync events (one
//! gives the offset; two or more a least-squares offset and drift), `clock_offset_s` from
//! journey.toml (given), and last an estimate from motion ([`super::estimate`]).

use super::estimate::estimate_offset;
use super::interpolate::Track;
use super::{AlignError, AlignInput, AlignOptions, OffsetSource, SyncEvent};

/// `t_wheel = start + pts − offset_s + drift × pts`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ClockModel {
    pub(crate) offset_s: f64,
    /// Drift as a ratio (ppm × 1e-6).
    pub(crate) drift: f64,
    pub(crate) source: OffsetSource,
    pub(crate) confidence: f64,
    pub(crate) residuals_s: Vec<f64>,
    /// Standard uncertainty of the frame times that comes from the offset itself, seconds.
    pub(crate) sigma_s: f64,
    /// Where the offset was given, for the report: `--offset` or `clock_offset_s`.
    pub(crate) given_by: Option<&'static str>,
}

pub(crate) fn choose(
    input: &AlignInput<'_>,
    options: &AlignOptions,
    track: &Track,
) -> Result<ClockModel, AlignError> {
    if let Some(offset_s) = options.offset_override_s {
        if !offset_s.is_finite() {
            return Err(AlignError::Input(format!(
                "--offset {offset_s} is not a finite number of seconds"
            )));
        }
        // Taken as exact: whoever passes --offset has measured it against this start.
        return Ok(given(offset_s, 0.0, "--offset"));
    }
    if !input.sync.is_empty() {
        return fit_sync(input.sync, input.video_start_unix_s);
    }
    if let Some(offset_s) = input.clock_offset_s {
        if !offset_s.is_finite() {
            return Err(AlignError::Input(format!(
                "clock_offset_s {offset_s} is not a finite number of seconds"
            )));
        }
        // A clock difference says nothing about how well the video's start is known.
        return Ok(given(
            offset_s,
            input.video_start_uncertainty_s,
            "clock_offset_s",
        ));
    }
    let Some(energy) = input.motion_energy else {
        return Err(AlignError::Estimation(
            "no offset is given (no --offset, sync events or clock_offset_s) and there is no \
             motion energy of the frames to estimate it from"
                .into(),
        ));
    };
    let window_s = options.search_window_s + input.video_start_uncertainty_s;
    let estimate = estimate_offset(
        track,
        input.frames_pts_s,
        energy,
        input.video_start_unix_s,
        window_s,
    )?;
    Ok(ClockModel {
        offset_s: estimate.offset_s,
        drift: 0.0,
        source: OffsetSource::Estimated,
        confidence: estimate.confidence,
        residuals_s: Vec::new(),
        sigma_s: estimate.sigma_s,
        given_by: None,
    })
}

fn given(offset_s: f64, sigma_s: f64, given_by: &'static str) -> ClockModel {
    ClockModel {
        offset_s,
        drift: 0.0,
        source: OffsetSource::Given,
        confidence: 1.0,
        residuals_s: Vec::new(),
        sigma_s,
        given_by: Some(given_by),
    }
}

/// Sync events: `wheel_k = start + pts_k − offset + drift × pts_k`, so
/// `y_k = start + pts_k − wheel_k = offset − drift × pts_k`, a straight line in `pts_k`.
///
/// One event fixes the offset with no drift. Two or more are fitted by least squares; the
/// residuals are reported, and their RMS (corrected for the two fitted parameters) is the
/// timing uncertainty and sets the confidence, `1 / (1 + (rms / 0.1 s)²)`: a tenth of a second
/// of scatter between claps halves it. Two events fit exactly, so they carry no evidence of
/// their own precision and get confidence 1 like one event.
pub(crate) fn fit_sync(events: &[SyncEvent], start_unix_s: f64) -> Result<ClockModel, AlignError> {
    for (number, event) in events.iter().enumerate() {
        if !event.pts_s.is_finite() || !event.wheel_unix_s.is_finite() {
            return Err(AlignError::Input(format!(
                "sync event {} has a time that is not a finite number",
                number + 1
            )));
        }
    }
    // Subtract the two Unix times first: each is about 1.4e9, their difference a few seconds.
    let y: Vec<f64> = events
        .iter()
        .map(|event| (start_unix_s - event.wheel_unix_s) + event.pts_s)
        .collect();
    let x: Vec<f64> = events.iter().map(|event| event.pts_s).collect();
    if events.len() == 1 {
        return Ok(ClockModel {
            offset_s: y[0],
            drift: 0.0,
            source: OffsetSource::Sync,
            confidence: 1.0,
            residuals_s: vec![0.0],
            sigma_s: 0.0,
            given_by: None,
        });
    }
    let n = x.len() as f64;
    let mean_x = x.iter().sum::<f64>() / n;
    let mean_y = y.iter().sum::<f64>() / n;
    let sxx: f64 = x.iter().map(|xk| (xk - mean_x).powi(2)).sum();
    if sxx < 1e-6 {
        return Err(AlignError::Input(
            "sync events all at the same frame time cannot fit a drift; give one event or \
             events at different times"
                .into(),
        ));
    }
    let sxy: f64 = x
        .iter()
        .zip(&y)
        .map(|(xk, yk)| (xk - mean_x) * (yk - mean_y))
        .sum();
    let slope = sxy / sxx;
    let offset_s = mean_y - slope * mean_x;
    let drift = -slope;
    let residuals_s: Vec<f64> = x
        .iter()
        .zip(&y)
        .map(|(xk, yk)| yk - (offset_s + slope * xk))
        .collect();
    let (sigma_s, confidence) = if events.len() > 2 {
        let squares: f64 = residuals_s.iter().map(|r| r * r).sum();
        let rms = (squares / (n - 2.0)).sqrt();
        (rms, 1.0 / (1.0 + (rms / 0.1).powi(2)))
    } else {
        (0.0, 1.0)
    };
    Ok(ClockModel {
        offset_s,
        drift,
        source: OffsetSource::Sync,
        confidence,
        residuals_s,
        sigma_s,
        given_by: None,
    })
}
