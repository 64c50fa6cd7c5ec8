//! The wheel log as a function of time: linear interpolation, gaps and local speed.
//!
//! Times are seconds relative to the log's first sample, held as `f64`: Unix seconds as `f64`
//! keep only about 0.2 µs, while relative seconds keep nanoseconds for hours, and the
//! subtraction is done once in integers.
//!
//! **Gaps.** For a per-sample log (the default) an interval between consecutive samples longer
//! than `max_gap_s` is a gap: the logger was meant to write a row every few milliseconds and did
//! not. For a per-tick log (`# mode: per-tick`) a long interval is what standing still looks
//! like, and interpolating across it is right to within the one tick it spans; it is a gap only
//! when the distance across it changes by more than one tick (1.5 ticks, to allow for rounding),
//! which means rows were lost.

use crate::wheel::{WheelLog, WheelMode};

#[derive(Debug, Clone)]
pub(crate) struct Track {
    /// Unix nanoseconds of the first sample: the origin of [`Track::t_s`].
    pub(crate) origin_ns: i64,
    /// Sample times, seconds from the origin, non-decreasing.
    pub(crate) t_s: Vec<f64>,
    /// Sample distances, metres, as logged (unscaled).
    pub(crate) distance_m: Vec<f64>,
    /// `gap[k]`: the interval from sample `k` to `k + 1` is a gap.
    pub(crate) gap: Vec<bool>,
    /// One encoder tick in metres, when known (from `metres_per_tick`, or the commonest
    /// step of a per-tick log).
    pub(crate) tick_m: Option<f64>,
}

/// Where a moment falls in the log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Located {
    Before,
    After,
    InGap,
    At(f64),
}

impl Track {
    pub(crate) fn new(wheel: &WheelLog, max_gap_s: f64) -> Track {
        let origin_ns = wheel.samples[0].t_unix_ns;
        let t_s: Vec<f64> = wheel
            .samples
            .iter()
            .map(|sample| (i128::from(sample.t_unix_ns) - i128::from(origin_ns)) as f64 * 1e-9)
            .collect();
        let distance_m: Vec<f64> = wheel.samples.iter().map(|s| s.distance_m).collect();
        let tick_m = wheel
            .metres_per_tick
            .or_else(|| smallest_common_step(&distance_m));
        let gap = (1..t_s.len())
            .map(|k| {
                let long = t_s[k] - t_s[k - 1] > max_gap_s;
                match wheel.mode {
                    WheelMode::PerSample => long,
                    WheelMode::PerTick => {
                        let step = (distance_m[k] - distance_m[k - 1]).abs();
                        long && tick_m.is_none_or(|tick| step > 1.5 * tick)
                    }
                }
            })
            .collect();
        Track {
            origin_ns,
            t_s,
            distance_m,
            gap,
            tick_m,
        }
    }

    pub(crate) fn first_s(&self) -> f64 {
        self.t_s[0]
    }

    pub(crate) fn last_s(&self) -> f64 {
        self.t_s[self.t_s.len() - 1]
    }

    /// The index `k` of the interval `[t_k, t_{k+1}]` holding `t`, for `t` inside the log.
    fn interval(&self, t: f64) -> usize {
        // The first sample later than t, minus one; equal times resolve to the last of them.
        let after = self.t_s.partition_point(|&sample| sample <= t);
        after
            .saturating_sub(1)
            .min(self.t_s.len().saturating_sub(2))
    }

    /// Linear interpolation at `t`, or why there is none. Never extrapolates.
    pub(crate) fn locate(&self, t: f64) -> Located {
        if t.is_nan() || t < self.first_s() {
            return Located::Before;
        }
        if t > self.last_s() {
            return Located::After;
        }
        if self.t_s.len() == 1 {
            return Located::At(self.distance_m[0]);
        }
        let k = self.interval(t);
        if self.gap[k] {
            return Located::InGap;
        }
        Located::At(self.lerp(k, t))
    }

    fn lerp(&self, k: usize, t: f64) -> f64 {
        let (t0, t1) = (self.t_s[k], self.t_s[k + 1]);
        let (d0, d1) = (self.distance_m[k], self.distance_m[k + 1]);
        if t1 <= t0 {
            return d1;
        }
        d0 + (d1 - d0) * ((t - t0) / (t1 - t0))
    }

    /// Interpolated distance with `t` clamped to the log's range: for speed estimates only,
    /// never for a frame's position.
    pub(crate) fn distance_clamped(&self, t: f64) -> f64 {
        let t = t.clamp(self.first_s(), self.last_s());
        if self.t_s.len() == 1 {
            return self.distance_m[0];
        }
        self.lerp(self.interval(t), t)
    }

    /// Mean speed over `[t − half_window, t + half_window]` (cut to the log), m/s. The window
    /// hides the staircase of a tick log: at 0.1 m a tick, speeds from single intervals are
    /// either 0 or several m/s.
    pub(crate) fn speed_around(&self, t: f64, half_window_s: f64) -> f64 {
        let start = (t - half_window_s).max(self.first_s());
        let end = (t + half_window_s).min(self.last_s());
        if end - start <= 1e-9 {
            return 0.0;
        }
        (self.distance_clamped(end) - self.distance_clamped(start)) / (end - start)
    }
}

/// The commonest non-zero absolute step between consecutive distances, rounded to 0.1 mm: the
/// tick size of a per-tick `distance_m` log.
fn smallest_common_step(distance_m: &[f64]) -> Option<f64> {
    let mut steps: Vec<i64> = distance_m
        .windows(2)
        .map(|pair| ((pair[1] - pair[0]).abs() * 1e4).round() as i64)
        .filter(|step| *step > 0)
        .collect();
    if steps.is_empty() {
        return None;
    }
    steps.sort_unstable();
    let mut best = (steps[0], 0usize);
    let mut run = (steps[0], 0usize);
    for step in steps {
        if step == run.0 {
            run.1 += 1;
        } else {
            run = (step, 1);
        }
        if run.1 > best.1 {
            best = run;
        }
    }
    Some(best.0 as f64 * 1e-4)
}
