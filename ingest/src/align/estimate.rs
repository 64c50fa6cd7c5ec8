//! Estimating the clock offset by matching the wheel's speed to the video's visual motion.
//!
//! When the walker speeds up, slows down or stops, the wall slides past the camera faster or
//! slower, and the frame-difference energy follows. So the offset is the shift at which the
//! energy, frame by frame, looks most like the wheel's speed at the frames' wheel-clock times.
//!
//! 1. Energy rate: each frame's energy ([`super::motion_energy`]) divided by the interval to the
//!    previous frame, so that a long interval of a variable-rate video does not look like a
//!    burst of speed; it belongs to the middle of that interval, not to the frame.
//! 2. Both signals are smoothed by the same ±0.2 s box: the energy over frames, the wheel as
//!    `(d(t + 0.2) − d(t − 0.2)) / 0.4` on a 100 Hz grid, which also hides the tick staircase.
//!    The grid covers only the stretch of log the video can overlap within the search window,
//!    so its cost follows the video, not the log.
//! 3. For every candidate offset on a 20 ms grid over ±window, the normalised cross-correlation
//!    (Pearson's r) of the two over the frames whose times fall inside the log; then a 2 ms grid
//!    around the best, and a parabola through the best three points.
//!    Cost: frames × candidates, about 1,500 × 600 multiply-adds a journey.
//! 4. Confidence is the peak's prominence, `(best − second) / (1 − second)`, where `second` is
//!    the highest correlation outside the main lobe (the run of offsets around the peak whose
//!    correlation stays within 0.1 of it): 1 for an unrivalled perfect match, 0 when another
//!    offset, reached only after the curve dips, matches as well.
//! 5. Uncertainty (σ) is half the width of the main lobe 0.002 below its top: a sharp peak means
//!    the signals only match at that offset. It is floored at 10 ms.
//!
//! It refuses rather than guesses: no energy, a wheel whose speed hardly changes (a journey at
//! constant speed has no signature), frames that do not change, too little overlap, a weak best
//! match (r < 0.3) or a rival peak within 0.05 of the best are each an [`AlignError::Estimation`].

use super::AlignError;
use super::interpolate::Track;

/// The grid the wheel's speed is resampled on, Hz.
const GRID_HZ: f64 = 100.0;
/// Half-width of the smoothing box, seconds.
const SMOOTH_HALF_S: f64 = 0.2;
const COARSE_STEP_S: f64 = 0.02;
const FINE_STEP_S: f64 = 0.002;
/// A speed standard deviation below this (m/s) means there is no signature to match.
const MIN_SPEED_STD: f64 = 0.05;
const MIN_BEST_R: f64 = 0.3;
const MIN_PROMINENCE: f64 = 0.05;
const LOBE_DROP: f64 = 0.002;
/// How far below the peak the main lobe extends, in correlation.
const LOBE_DEPTH: f64 = 0.1;
const MIN_SIGMA_S: f64 = 0.01;

#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Estimate {
    pub(crate) offset_s: f64,
    pub(crate) confidence: f64,
    pub(crate) sigma_s: f64,
    pub(crate) best_r: f64,
}

/// The longest stretch of wheel log that estimation resamples: the video's time span plus
/// the search window on both sides, at most this long. Journeys last minutes; a video that
/// claims hours of frames is refused rather than resampled at 100 Hz.
const MAX_GRID_SPAN_S: f64 = 6.0 * 3600.0;

/// The wheel's smoothed speed on a regular grid over the part of the log that the video can
/// overlap at some candidate offset. Only that part matters: a log that goes on for hours
/// before or after the journey (or a single row far in the future) costs nothing, and its
/// standing still does not flatten the speed the video is matched against.
struct SpeedGrid {
    /// Time of index 0, seconds after the log's first sample.
    start_s: f64,
    speed: Vec<f64>,
    /// Grid indices at least one smoothing half-width from either end.
    valid: std::ops::Range<usize>,
}

impl SpeedGrid {
    /// The grid over `[from_s, to_s]` (seconds after the log's first sample), clipped to the
    /// log.
    fn new(track: &Track, from_s: f64, to_s: f64) -> Result<SpeedGrid, AlignError> {
        let span_s = track.last_s() - track.first_s();
        // The grid's points sit on whole hundredths of a second of the wheel clock, so the
        // estimate does not depend on where the log happens to begin.
        let tick_ns = (1e9 / GRID_HZ) as i128;
        let from_ns =
            i128::from(track.origin_ns) + ((track.first_s() + from_s.max(0.0)) * 1e9) as i128;
        let start_ns = from_ns.div_euclid(tick_ns) * tick_ns;
        let start_s = (start_ns - i128::from(track.origin_ns)) as f64 * 1e-9 - track.first_s();
        let end_s = to_s.min(span_s);
        // NaN bounds (a clock of nonsense) give no grid, as does a window outside the log.
        if end_s.is_nan() || start_s.is_nan() || end_s < start_s {
            return Ok(SpeedGrid {
                start_s,
                speed: Vec::new(),
                valid: 0..0,
            });
        }
        if end_s - start_s > MAX_GRID_SPAN_S {
            return Err(AlignError::Estimation(format!(
                "the video and the search window span {:.1} h of the wheel log; estimation \
                 matches at most {:.0} h: give clock_offset_s or sync events",
                (end_s - start_s) / 3600.0,
                MAX_GRID_SPAN_S / 3600.0
            )));
        }
        let count = ((end_s - start_s) * GRID_HZ).floor() as usize + 1;
        let distance: Vec<f64> = (0..count)
            .map(|j| track.distance_clamped(track.first_s() + start_s + j as f64 / GRID_HZ))
            .collect();
        let half = (SMOOTH_HALF_S * GRID_HZ).round() as usize;
        let speed = (0..count)
            .map(|j| {
                if j < half || j + half >= count {
                    0.0
                } else {
                    (distance[j + half] - distance[j - half]).abs() / (2.0 * SMOOTH_HALF_S)
                }
            })
            .collect();
        let valid = if count > 2 * half {
            half..count - half
        } else {
            0..0
        };
        Ok(SpeedGrid {
            start_s,
            speed,
            valid,
        })
    }

    /// Speed at grid position `x` (fractional index), when inside the valid range.
    fn at(&self, x: f64) -> Option<f64> {
        if !(x >= self.valid.start as f64 && x <= (self.valid.end - 1) as f64) {
            return None;
        }
        let j = x.floor() as usize;
        let fraction = x - j as f64;
        let next = (j + 1).min(self.valid.end - 1);
        Some(self.speed[j] + (self.speed[next] - self.speed[j]) * fraction)
    }

    fn std(&self) -> f64 {
        let values = &self.speed[self.valid.clone()];
        if values.is_empty() {
            return 0.0;
        }
        let mean = values.iter().sum::<f64>() / values.len() as f64;
        (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / values.len() as f64).sqrt()
    }
}

pub(crate) fn estimate_offset(
    track: &Track,
    pts_s: &[f64],
    energy: &[f64],
    start_unix_s: f64,
    window_s: f64,
) -> Result<Estimate, AlignError> {
    let (mid_s, smoothed) = energy_rate(pts_s, energy)?;

    // Frame time on the log for offset τ: (start − origin + mid − τ) − first, so the frames can
    // fall anywhere in [base + first mid − window, base + last mid + window].
    let origin_s = track.origin_ns as f64 * 1e-9;
    let base_s = (start_unix_s - origin_s) - track.first_s();
    let reach_s = window_s + SMOOTH_HALF_S + 1.0 / GRID_HZ;
    let grid = SpeedGrid::new(
        track,
        base_s + mid_s[0] - reach_s,
        base_s + mid_s[mid_s.len() - 1] + reach_s,
    )?;
    if grid.valid.is_empty() {
        return Err(no_overlap(window_s));
    }
    let speed_std = grid.std();
    if speed_std < MIN_SPEED_STD {
        return Err(AlignError::Estimation(format!(
            "the wheel's speed barely changes (standard deviation {speed_std:.3} m/s): a journey \
             at constant speed has no signature to match the video's motion against; give \
             clock_offset_s or sync events"
        )));
    }

    let matcher = Matcher {
        min_valid: (smoothed.len() / 2).max(50),
        mid_s,
        smoothed,
        grid,
        base_s,
    };
    let peak = coarse_search(&matcher, window_s)?;
    let (offset_s, peak_r) = fine_peak(&matcher, peak.coarse[peak.best].0, peak.best_r);

    let sigma_s = lobe_half_width(&peak.coarse, peak.best, peak_r - LOBE_DROP).max(MIN_SIGMA_S);
    let confidence = ((peak_r - peak.second_r) / (1.0 - peak.second_r)).clamp(0.0, 1.0);
    Ok(Estimate {
        offset_s,
        confidence,
        sigma_s,
        best_r: peak_r,
    })
}

/// Step 1 and the energy half of step 2: the smoothed energy rate at the middle of each frame
/// interval, with those middles; refused when too few intervals have energy or it never changes.
fn energy_rate(pts_s: &[f64], energy: &[f64]) -> Result<(Vec<f64>, Vec<f64>), AlignError> {
    let mut mid_s = Vec::with_capacity(pts_s.len());
    let mut rate = Vec::with_capacity(pts_s.len());
    for i in 1..pts_s.len() {
        let interval = pts_s[i] - pts_s[i - 1];
        if interval > 0.0 && energy[i].is_finite() {
            mid_s.push(0.5 * (pts_s[i] + pts_s[i - 1]));
            rate.push(energy[i] / interval);
        }
    }
    if rate.len() < 50 {
        return Err(AlignError::Estimation(format!(
            "only {} frame intervals have motion energy; at least 50 are needed",
            rate.len()
        )));
    }
    let smoothed = box_smooth(&mid_s, &rate, SMOOTH_HALF_S);
    let energy_mean = smoothed.iter().sum::<f64>() / smoothed.len() as f64;
    let energy_std = (smoothed
        .iter()
        .map(|e| (e - energy_mean).powi(2))
        .sum::<f64>()
        / smoothed.len() as f64)
        .sqrt();
    if energy_std.is_nan() || energy_std <= 1e-9 * energy_mean.abs().max(1.0) {
        return Err(AlignError::Estimation(
            "the frames' motion energy does not change over the video, so it has nothing to \
             match the wheel's speed against"
                .into(),
        ));
    }
    Ok((mid_s, smoothed))
}

/// The two smoothed signals, ready to be correlated at any candidate offset.
struct Matcher {
    /// Middle of each frame interval, seconds on the video's clock.
    mid_s: Vec<f64>,
    /// The smoothed energy rate at each of `mid_s`.
    smoothed: Vec<f64>,
    grid: SpeedGrid,
    /// Log time of video time 0 at offset 0, seconds after the log's first sample.
    base_s: f64,
    /// Frames that must fall inside the log for a correlation to count.
    min_valid: usize,
}

impl Matcher {
    /// Pearson's r of energy and speed at `offset_s`, or `None` when too few frames overlap the
    /// log or either signal is flat over the overlap.
    fn correlation(&self, offset_s: f64) -> Option<f64> {
        let grid = &self.grid;
        let (mut n, mut se, mut ss, mut see, mut sss, mut ses) = (0usize, 0.0, 0.0, 0.0, 0.0, 0.0);
        for (mid, e) in self.mid_s.iter().zip(&self.smoothed) {
            let Some(s) = grid.at((self.base_s + mid - offset_s - grid.start_s) * GRID_HZ) else {
                continue;
            };
            n += 1;
            se += e;
            ss += s;
            see += e * e;
            sss += s * s;
            ses += e * s;
        }
        if n < self.min_valid {
            return None;
        }
        let n = n as f64;
        let cov = ses - se * ss / n;
        let var_e = see - se * se / n;
        let var_s = sss - ss * ss / n;
        if var_e <= 0.0 || var_s <= 0.0 {
            return None;
        }
        Some(cov / (var_e * var_s).sqrt())
    }
}

/// The coarse curve's peak and its strongest rival.
struct CoarsePeak {
    /// Each coarse offset with its correlation, if any.
    coarse: Vec<(f64, Option<f64>)>,
    /// Index of the peak in `coarse`.
    best: usize,
    best_r: f64,
    /// The highest correlation outside the main lobe.
    second_r: f64,
}

/// Step 3's coarse grid and step 4's rival: the best coarse offset, refused when its match is
/// weak or a rival outside its lobe matches nearly as well.
fn coarse_search(matcher: &Matcher, window_s: f64) -> Result<CoarsePeak, AlignError> {
    let steps = (window_s / COARSE_STEP_S).ceil() as i64;
    let coarse: Vec<(f64, Option<f64>)> = (-steps..=steps)
        .map(|k| {
            let offset_s = k as f64 * COARSE_STEP_S;
            (offset_s, matcher.correlation(offset_s))
        })
        .collect();
    let Some(best) = (0..coarse.len())
        .filter(|&k| coarse[k].1.is_some())
        .max_by(|&a, &b| {
            coarse[a]
                .1
                .unwrap_or(f64::NEG_INFINITY)
                .total_cmp(&coarse[b].1.unwrap_or(f64::NEG_INFINITY))
        })
    else {
        return Err(no_overlap(window_s));
    };
    let best_r = coarse[best].1.unwrap_or(f64::NAN);
    let value = |k: usize| coarse[k].1.unwrap_or(f64::NEG_INFINITY);

    // The main lobe: the run of offsets around the peak within LOBE_DEPTH of it. A rival is
    // the best offset outside it, which the curve reaches only after dipping below the lobe.
    let lobe_floor = best_r - LOBE_DEPTH;
    let mut left = best;
    while left > 0 && value(left - 1) >= lobe_floor {
        left -= 1;
    }
    let mut right = best;
    while right + 1 < coarse.len() && value(right + 1) >= lobe_floor {
        right += 1;
    }
    let rival = (0..coarse.len())
        .filter(|k| *k < left || *k > right)
        .filter_map(|k| coarse[k].1.map(|r| (coarse[k].0, r)))
        .max_by(|a, b| a.1.total_cmp(&b.1));
    // Without a rival (one lobe fills the window), the lobe's lower end stands in for it.
    let (rival_offset_s, second_r) =
        rival.unwrap_or_else(|| (coarse[left].0, value(left).min(value(right))));

    if best_r < MIN_BEST_R {
        return Err(AlignError::Estimation(format!(
            "no offset within ±{window_s:.1} s matches the wheel's speed to the video's motion \
             (best correlation {best_r:.2} at {:.2} s, at least {MIN_BEST_R} is needed); a journey \
             whose speed hardly changes leaves no signature to match",
            coarse[best].0
        )));
    }
    if best_r - second_r < MIN_PROMINENCE {
        return Err(AlignError::Estimation(format!(
            "the correlation is flat: {best_r:.3} at {:.2} s but {second_r:.3} at {rival_offset_s:.2} s; \
             the journey's motion has no distinct signature",
            coarse[best].0
        )));
    }
    Ok(CoarsePeak {
        coarse,
        best,
        best_r,
        second_r,
    })
}

/// The rest of step 3: a fine grid around the coarse peak at `centre`, then a parabola through
/// the best three points. Returns the offset and the correlation at it.
fn fine_peak(matcher: &Matcher, centre: f64, best_r: f64) -> (f64, f64) {
    let fine_steps = (COARSE_STEP_S / FINE_STEP_S).ceil() as i64;
    let fine: Vec<(f64, f64)> = (-fine_steps..=fine_steps)
        .filter_map(|k| {
            let offset_s = centre + k as f64 * FINE_STEP_S;
            matcher.correlation(offset_s).map(|r| (offset_s, r))
        })
        .collect();
    let fine_best = (0..fine.len())
        .max_by(|&a, &b| fine[a].1.total_cmp(&fine[b].1))
        .unwrap_or(0);
    let mut offset_s = fine.get(fine_best).map_or(centre, |point| point.0);
    let mut peak_r = fine
        .get(fine_best)
        .map_or(best_r, |point| point.1)
        .max(best_r);
    if fine_best > 0 && fine_best + 1 < fine.len() {
        let (a, b, c) = (
            fine[fine_best - 1].1,
            fine[fine_best].1,
            fine[fine_best + 1].1,
        );
        let denominator = a - 2.0 * b + c;
        if denominator < 0.0 {
            let shift = 0.5 * (a - c) / denominator;
            if shift.abs() <= 1.0 {
                offset_s += shift * FINE_STEP_S;
                peak_r = b - 0.25 * (a - c) * shift;
            }
        }
    }
    (offset_s, peak_r)
}

fn no_overlap(window_s: f64) -> AlignError {
    AlignError::Estimation(format!(
        "for no offset within ±{window_s:.1} s do the frames overlap the wheel log by half the \
         video; check the video's start time and the log's clock"
    ))
}

/// Half the width of the interval around `best` where the coarse curve stays above `level`,
/// with linear interpolation between grid points.
fn lobe_half_width(coarse: &[(f64, Option<f64>)], best: usize, level: f64) -> f64 {
    let value = |k: usize| coarse[k].1.unwrap_or(f64::NEG_INFINITY);
    let crossing = |inside: usize, outside: usize| -> f64 {
        let (vi, vo) = (value(inside), value(outside));
        let (ti, to) = (coarse[inside].0, coarse[outside].0);
        if !vo.is_finite() || vi <= vo {
            return to;
        }
        ti + (to - ti) * ((vi - level) / (vi - vo)).clamp(0.0, 1.0)
    };
    let mut left = best;
    while left > 0 && value(left - 1) >= level {
        left -= 1;
    }
    let low = if left > 0 {
        crossing(left, left - 1)
    } else {
        coarse[0].0
    };
    let mut right = best;
    while right + 1 < coarse.len() && value(right + 1) >= level {
        right += 1;
    }
    let high = if right + 1 < coarse.len() {
        crossing(right, right + 1)
    } else {
        coarse[coarse.len() - 1].0
    };
    0.5 * (high - low)
}

/// Mean of `values` over `times` within ±`half_s` of each time (times sorted), by prefix sums.
pub(crate) fn box_smooth(times: &[f64], values: &[f64], half_s: f64) -> Vec<f64> {
    let mut prefix = Vec::with_capacity(values.len() + 1);
    prefix.push(0.0);
    for value in values {
        prefix.push(prefix[prefix.len() - 1] + value);
    }
    let (mut low, mut high) = (0usize, 0usize);
    times
        .iter()
        .map(|&t| {
            while times[low] < t - half_s {
                low += 1;
            }
            while high < times.len() && times[high] <= t + half_s {
                high += 1;
            }
            (prefix[high] - prefix[low]) / (high - low) as f64
        })
        .collect()
}
