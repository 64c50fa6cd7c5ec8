//! RSM journeys with known truth: a walk along a corridor, the phone's frames of the wall, and
//! the surveyor wheel's log, on two clocks that disagree.
//!
//! What is simulated, and why each part is there:
//! - **The walk**, at 1 ms steps: from rest, cruising at 1.2–1.5 m/s with slow-downs and stops,
//!   speeding up and slowing down at 0.8 m/s², stopping at the corridor's end. The changes of
//!   speed are the signature that lets alignment estimate the clock offset from motion; options
//!   add a sprint (too fast), a pull back (wheel backwards) or a constant speed (no signature).
//! - **Two clocks**: the phone's clock is `phone_clock_offset_s` ahead of the wheel's, and the
//!   video's start is recorded as phones do, truncated to a whole second of the phone clock. So
//!   the offset alignment needs, `truth_offset_s`, is the clock offset minus the truncated
//!   fraction: `t_wheel = video_start_unix_s + pts − truth_offset_s`.
//! - **Variable frame rate**: 24–30 fps changing every few seconds, ±12 % jitter per frame,
//!   times on a 90 kHz track timescale, written to microseconds.
//! - **Frames**: a side view of a procedurally textured wall (plaster, doors, posters,
//!   skirting) through a `width`×`height` window whose horizontal position follows the camera's
//!   position at the frame's true time, with sub-pixel interpolation and sensor noise, so frame
//!   differences grow with speed and are not zero at rest.
//! - **The wheel log** (SPEC §4) on the wheel clock: per sample at a fixed rate with ~1 ms
//!   timing jitter (ticks and `metres_per_tick`, or `distance_m`), or per tick. The wheel reads
//!   `wheel_scale` × the true distance (the ±5 % of a surveyor's wheel), counting whole ticks.
//!
//! `true_position_m` is what the wheel recorded at each frame's true time (the tick count then,
//! times `metres_per_tick`): what a perfect alignment would return. `camera_position_m` is the
//! distance actually walked.

use std::fmt::Write as _;
use std::fs;
use std::path::Path;

use anyhow::{Context as _, Result, bail};
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ExtendedColorType, ImageEncoder};

use crate::images::Rng;

/// How the wheel log is written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WheelLogForm {
    /// `t_unix_ns,ticks` every `1 / rate_hz` s.
    TicksPerSample { rate_hz: f64, metres_per_tick: f64 },
    /// `t_unix_s,distance_m` every `1 / rate_hz` s, distance to the millimetre.
    DistancePerSample { rate_hz: f64 },
    /// `t_unix_ns,ticks`, one row per tick (`# mode: per-tick`), plus one row when the logger
    /// starts and one when it stops, so that the log's time range is the logging time.
    TicksPerTick { metres_per_tick: f64 },
}

/// What to generate. Same spec, same journey, byte for byte.
#[derive(Debug, Clone, PartialEq)]
pub struct JourneySpec {
    pub seed: u64,
    pub corridor: String,
    pub pass: u32,
    pub device: String,
    pub volunteer: String,
    pub consent: String,
    /// The walked (and surveyed) length, metres.
    pub corridor_length_m: f64,
    /// The wheel reads this times the true distance.
    pub wheel_scale: f64,
    /// Phone clock minus wheel clock, seconds.
    pub phone_clock_offset_s: f64,
    /// The wheel clock when the logger starts, Unix ns; `None` picks one from the seed (with a
    /// seeded fraction of a second, so truncation differs between seeds).
    pub log_start_unix_ns: Option<i64>,
    /// The log starts this long before the video (negative: after it).
    pub log_lead_s: f64,
    /// The log ends this long after the video (negative: before it).
    pub log_tail_s: f64,
    /// Standing still after the video starts, and before it stops, seconds.
    pub rest_before_s: f64,
    pub rest_after_s: f64,
    /// Full stops along the way.
    pub stops: usize,
    /// A 4 s burst at 3 m/s at about 60 % of the way.
    pub sprint: bool,
    /// Pull the wheel back by about this much at about 45 % of the way.
    pub pull_back_m: Option<f64>,
    /// Walk at a constant 1.3 m/s throughout the log (no signature to estimate from).
    pub constant_speed: bool,
    /// Drop the log's rows from `start` s after the video's start for `duration` s.
    pub log_gap: Option<(f64, f64)>,
    pub log: WheelLogForm,
    pub width: u32,
    pub height: u32,
    /// Paint the wall from this seed over the whole corridor, so that every pass of a
    /// corridor generated with the same value walks past the same wall (as the passes of a
    /// real corridor do). `None`: a wall of the journey's own, from its seed.
    pub wall_seed: Option<u64>,
    /// A steady frame rate (with the same ±12 % jitter) instead of 24–30 fps, for journeys of
    /// few frames; `None`: 24–30 fps.
    pub frame_rate_hz: Option<f64>,
    /// Write the truth offset as `clock_offset_s` in `journey.toml`, so that alignment needs
    /// no estimate (SPEC §4: phone clock minus wheel clock, if known).
    pub declare_clock_offset: bool,
}

/// A wall seed shared by every pass of `corridor`.
pub fn corridor_wall_seed(corridor: &str) -> u64 {
    corridor.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

impl Default for JourneySpec {
    fn default() -> Self {
        Self {
            seed: 1,
            corridor: "C3".into(),
            pass: 4,
            device: "nexus4".into(),
            volunteer: "v07".into(),
            consent: "rsm-consent-v2".into(),
            corridor_length_m: 52.7,
            wheel_scale: 1.0,
            phone_clock_offset_s: 2.37,
            log_start_unix_ns: None,
            log_lead_s: 3.0,
            log_tail_s: 2.0,
            rest_before_s: 1.5,
            rest_after_s: 1.5,
            stops: 2,
            sprint: false,
            pull_back_m: None,
            constant_speed: false,
            log_gap: None,
            log: WheelLogForm::TicksPerSample {
                rate_hz: 50.0,
                metres_per_tick: 0.1,
            },
            width: 208,
            height: 117,
            wall_seed: None,
            frame_rate_hz: None,
            declare_clock_offset: false,
        }
    }
}

/// The wall, as one long grey strip.
#[derive(Debug, Clone, PartialEq)]
pub struct Wall {
    pub width: usize,
    pub height: usize,
    /// Row-major grey levels.
    pub pixels: Vec<u8>,
    pub pixels_per_m: f64,
    /// Corridor position of the strip's column 0, metres.
    pub origin_m: f64,
    /// Width of the camera's window, pixels.
    pub view_width: usize,
}

/// A generated journey and its truth.
#[derive(Debug, Clone, PartialEq)]
pub struct GeneratedJourney {
    pub spec: JourneySpec,
    /// The offset alignment should find: `t_wheel = video_start_unix_s + pts − truth_offset_s`.
    pub truth_offset_s: f64,
    /// The video's start as recorded: the phone clock, truncated to whole seconds.
    pub video_start_unix_s: f64,
    /// The video's true start on the wheel clock, Unix ns.
    pub true_start_wheel_unix_ns: i64,
    pub frames_pts_s: Vec<f64>,
    /// Distance walked at each frame's true time, metres.
    pub camera_position_m: Vec<f64>,
    /// What the wheel recorded at each frame's true time, metres.
    pub true_position_m: Vec<f64>,
    /// First and last row time of the log, Unix ns.
    pub log_range_unix_ns: (i64, i64),
    pub wheel_csv: String,
    pub frames_csv: String,
    pub journey_toml: String,
    pub wall: Wall,
    /// Seed of each frame's sensor noise.
    pub noise_seed: u64,
}

const STEP_S: f64 = 0.001;
const ACCELERATION: f64 = 0.8;
const VIEW_M: f64 = 2.5;
const TIMESCALE: f64 = 90_000.0;

/// The walk: distance at 1 ms steps from `start_s` (seconds from the video's true start).
struct Walk {
    start_s: f64,
    distance_m: Vec<f64>,
    /// When the walker comes to rest at the end, seconds from the video's start.
    end_s: f64,
}

impl Walk {
    fn at(&self, t_s: f64) -> f64 {
        let x = ((t_s - self.start_s) / STEP_S).max(0.0);
        let k = x.floor() as usize;
        if k + 1 >= self.distance_m.len() {
            return self.distance_m[self.distance_m.len() - 1];
        }
        let fraction = x - k as f64;
        self.distance_m[k] + (self.distance_m[k + 1] - self.distance_m[k]) * fraction
    }
}

#[derive(Debug, Clone, Copy)]
enum Event {
    Stop,
    Slow,
    PullBack,
    Sprint,
}

fn simulate_walk(spec: &JourneySpec, rng: &mut Rng) -> Walk {
    let start_s = -spec.log_lead_s.max(0.0) - 1.0;
    let length = spec.corridor_length_m;
    if spec.constant_speed {
        // Already walking when the log starts; the video ends where the corridor does.
        let speed = 1.3;
        let log_start_s = -spec.log_lead_s;
        let end_s = log_start_s + length / speed - spec.log_tail_s.max(0.0);
        let last_s = end_s + spec.log_tail_s.max(0.0) + 2.0;
        let steps = ((last_s - start_s) / STEP_S).ceil() as usize + 1;
        let distance_m = (0..steps)
            .map(|k| speed * (start_s + k as f64 * STEP_S - log_start_s))
            .collect();
        return Walk {
            start_s,
            distance_m,
            end_s,
        };
    }

    // Events by the distance at which they begin.
    let mut events: Vec<(f64, Event, f64)> = Vec::new();
    for stop in 0..spec.stops {
        let at = length * (stop + 1) as f64 / (spec.stops + 1) as f64 + rng.unit() * 2.0 - 1.0;
        events.push((at, Event::Stop, 1.0 + rng.unit()));
    }
    let mut at = 6.0 + rng.unit() * 4.0;
    while at < length - 6.0 {
        events.push((at, Event::Slow, 1.5 + rng.unit() * 1.5));
        at += 8.0 + rng.unit() * 6.0;
    }
    if spec.pull_back_m.is_some() {
        events.push((0.45 * length, Event::PullBack, 0.0));
    }
    if spec.sprint {
        events.push((0.6 * length, Event::Sprint, 4.0));
    }
    events.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut events = events.into_iter().peekable();

    let mut distance = 0.0f64;
    let mut speed = 0.0f64;
    let mut t = start_s;
    let mut distance_m = Vec::new();
    let mut cruise = 1.2 + rng.unit() * 0.3;
    let mut cruise_left_s = 3.0 + rng.unit() * 4.0;
    // The current event: its target speed, the time it has left and its acceleration.
    let mut current: Option<(f64, f64, f64)> = None;
    let mut stopping = false;
    let mut end_s = None;
    let tail_s = spec.rest_after_s + spec.log_tail_s.max(0.0) + 2.0;
    loop {
        distance_m.push(distance);
        if let Some(end) = end_s
            && t > end + tail_s
        {
            break;
        }
        let walking = t >= spec.rest_before_s;
        let mut acceleration = ACCELERATION;
        let target = if !walking || end_s.is_some() {
            0.0
        } else if stopping || length - distance <= speed * speed / (2.0 * ACCELERATION) + 0.01 {
            stopping = true;
            0.0
        } else {
            if current.is_none()
                && let Some((at, event, duration)) = events.peek().copied()
                && distance >= at
            {
                events.next();
                current = Some(match event {
                    Event::Stop => (0.0, duration, ACCELERATION),
                    Event::Slow => (0.55 + rng.unit() * 0.25, duration, ACCELERATION),
                    Event::PullBack => {
                        // Back at 0.5 m/s for long enough to cover the distance asked for.
                        let back = spec.pull_back_m.unwrap_or(0.5);
                        (-0.5, back / 0.5 + speed / ACCELERATION, 1.5)
                    }
                    Event::Sprint => (3.0, duration, 1.5),
                });
            }
            match &mut current {
                Some((target, left, event_acceleration)) => {
                    acceleration = *event_acceleration;
                    let target = *target;
                    // A stop's time counts from standing still.
                    if target != 0.0 || speed.abs() < 1e-3 {
                        *left -= STEP_S;
                    }
                    if *left <= 0.0 {
                        current = None;
                    }
                    target
                }
                None => {
                    cruise_left_s -= STEP_S;
                    if cruise_left_s <= 0.0 {
                        cruise = 1.2 + rng.unit() * 0.3;
                        cruise_left_s = 3.0 + rng.unit() * 4.0;
                    }
                    cruise
                }
            }
        };
        let change = (target - speed).clamp(-acceleration * STEP_S, acceleration * STEP_S);
        speed += change;
        distance += speed * STEP_S;
        t += STEP_S;
        if stopping && end_s.is_none() && speed.abs() < 1e-9 {
            end_s = Some(t);
        }
    }
    Walk {
        start_s,
        distance_m,
        end_s: end_s.unwrap_or(t) + spec.rest_after_s,
    }
}

/// Frame times: 24–30 fps in blocks of 3–6 s, ±12 % jitter, on a 90 kHz timescale, written to
/// the microsecond (and kept as written, so that `frames.csv` reads back the same numbers).
fn frame_times(rng: &mut Rng, duration_s: f64, steady_hz: Option<f64>) -> Vec<f64> {
    // The draws are made either way, so that a steady rate changes nothing else.
    let draw_rate = |rng: &mut Rng| {
        let drawn = 24.0 + rng.unit() * 6.0;
        steady_hz.unwrap_or(drawn)
    };
    let mut times = Vec::new();
    let mut t = 0.0f64;
    let mut rate = draw_rate(rng);
    let mut block_left = 3.0 + rng.unit() * 3.0;
    while t <= duration_s {
        let ticks = (t * TIMESCALE).round();
        let written: f64 = format!("{:.6}", ticks / TIMESCALE)
            .parse()
            .expect("a formatted number parses");
        times.push(written);
        let interval = (1.0 + (rng.unit() * 2.0 - 1.0) * 0.12) / rate;
        t += interval;
        block_left -= interval;
        if block_left <= 0.0 {
            rate = draw_rate(rng);
            block_left = 3.0 + rng.unit() * 3.0;
        }
    }
    times
}

fn floor_div(value: f64, step: f64) -> i64 {
    // A hair of tolerance so that an exact multiple is not a tick short.
    (value / step + 1e-9).floor() as i64
}

/// Generates a journey in memory (frames are rendered on demand by [`render_frame`]).
pub fn generate_journey(spec: &JourneySpec) -> GeneratedJourney {
    let mut rng = Rng::new(spec.seed ^ 0x6A6F_7572_6E65_7921);
    let walk = simulate_walk(spec, &mut rng);
    let log_start_ns = spec.log_start_unix_ns.unwrap_or_else(|| {
        1_426_000_589_000_000_000
            + (spec.seed % 1000) as i64 * 3_600_000_000_000
            + rng.below(1_000_000_000) as i64
    });
    let true_start_ns = log_start_ns + (spec.log_lead_s * 1e9).round() as i64;
    let phone_start_ns = true_start_ns + (spec.phone_clock_offset_s * 1e9).round() as i64;
    let video_start_s = phone_start_ns.div_euclid(1_000_000_000);
    let truth_offset_ns = video_start_s * 1_000_000_000 - true_start_ns;

    let frames_pts_s = frame_times(&mut rng, walk.end_s, spec.frame_rate_hz);
    let video_end_s = frames_pts_s[frames_pts_s.len() - 1];
    let camera_position_m: Vec<f64> = frames_pts_s.iter().map(|&t| walk.at(t)).collect();
    let true_position_m: Vec<f64> = frames_pts_s
        .iter()
        .map(|&t| wheel_reading(spec, &walk, t))
        .collect();

    let (wheel_csv, log_range_unix_ns) =
        wheel_log(spec, &walk, &mut rng, true_start_ns, video_end_s);

    let mut frames_csv = String::from("index,pts_s\n");
    for (index, pts) in frames_pts_s.iter().enumerate() {
        let _ = writeln!(frames_csv, "{index},{pts:.6}");
    }
    let journey_toml = journey_manifest(spec, video_start_s, truth_offset_ns);
    let wall = journey_wall(spec, &walk, &mut rng);
    GeneratedJourney {
        spec: spec.clone(),
        truth_offset_s: truth_offset_ns as f64 * 1e-9,
        video_start_unix_s: video_start_s as f64,
        true_start_wheel_unix_ns: true_start_ns,
        frames_pts_s,
        camera_position_m,
        true_position_m,
        log_range_unix_ns,
        wheel_csv,
        frames_csv,
        journey_toml,
        wall,
        noise_seed: rng.next_u64(),
    }
}

/// The wheel's reading at a time (seconds from the video's true start).
fn wheel_reading(spec: &JourneySpec, walk: &Walk, t_s: f64) -> f64 {
    let distance = spec.wheel_scale * walk.at(t_s);
    match spec.log {
        WheelLogForm::TicksPerSample {
            metres_per_tick, ..
        }
        | WheelLogForm::TicksPerTick { metres_per_tick } => {
            floor_div(distance, metres_per_tick) as f64 * metres_per_tick
        }
        WheelLogForm::DistancePerSample { .. } => (distance * 1000.0).round() / 1000.0,
    }
}

/// The text of `wheel.csv` in the spec's form, and the first and last row's times. Draws from
/// `rng` only for the sampled forms, one draw a row, in row order.
fn wheel_log(
    spec: &JourneySpec,
    walk: &Walk,
    rng: &mut Rng,
    true_start_ns: i64,
    video_end_s: f64,
) -> (String, (i64, i64)) {
    let log_first_s = -spec.log_lead_s;
    let log_last_s = video_end_s + spec.log_tail_s;
    let dropped = |t_s: f64| {
        spec.log_gap
            .is_some_and(|(start, duration)| t_s >= start && t_s < start + duration)
    };
    let ns_at = |t_s: f64| true_start_ns + (t_s * 1e9).round() as i64;
    let mut wheel_csv = String::from("# source: surveyor wheel on Raspberry Pi, clock NTP\n");
    let _ = writeln!(
        wheel_csv,
        "# generator: curator-testdata journey seed {}",
        spec.seed
    );
    let mut rows: Vec<(i64, String)> = Vec::new();
    match spec.log {
        WheelLogForm::TicksPerSample {
            rate_hz,
            metres_per_tick,
        } => {
            let _ = writeln!(
                wheel_csv,
                "# metres_per_tick: {metres_per_tick}\nt_unix_ns,ticks"
            );
            let mut k = 0u64;
            loop {
                // The Pi's sampling is regular to about a millisecond.
                let t = log_first_s + k as f64 / rate_hz + (rng.unit() - 0.5) * 0.002;
                if t > log_last_s {
                    break;
                }
                let ticks = floor_div(spec.wheel_scale * walk.at(t), metres_per_tick);
                rows.push((ns_at(t), ticks.to_string()));
                k += 1;
            }
        }
        WheelLogForm::DistancePerSample { rate_hz } => {
            wheel_csv.push_str("t_unix_s,distance_m\n");
            let mut k = 0u64;
            loop {
                let t = log_first_s + k as f64 / rate_hz + (rng.unit() - 0.5) * 0.002;
                if t > log_last_s {
                    break;
                }
                rows.push((ns_at(t), format!("{:.3}", wheel_reading(spec, walk, t))));
                k += 1;
            }
        }
        WheelLogForm::TicksPerTick { metres_per_tick } => {
            let _ = writeln!(
                wheel_csv,
                "# metres_per_tick: {metres_per_tick}\n# mode: per-tick\nt_unix_ns,ticks"
            );
            let count = |t: f64| floor_div(spec.wheel_scale * walk.at(t), metres_per_tick);
            let mut previous = count(log_first_s);
            rows.push((ns_at(log_first_s), previous.to_string()));
            let steps = ((log_last_s - log_first_s) / STEP_S).floor() as u64;
            for k in 1..=steps {
                let t = log_first_s + k as f64 * STEP_S;
                let now = count(t);
                if now != previous {
                    rows.push((ns_at(t), now.to_string()));
                    previous = now;
                }
            }
            rows.push((ns_at(log_last_s), count(log_last_s).to_string()));
        }
    }
    rows.retain(|(ns, _)| !dropped((ns - true_start_ns) as f64 * 1e-9));
    let log_range_unix_ns = (
        rows.first().map_or(0, |row| row.0),
        rows.last().map_or(0, |row| row.0),
    );
    for (ns, value) in &rows {
        match spec.log {
            WheelLogForm::DistancePerSample { .. } => {
                let _ = writeln!(
                    wheel_csv,
                    "{}.{:09},{value}",
                    ns.div_euclid(1_000_000_000),
                    ns.rem_euclid(1_000_000_000)
                );
            }
            _ => {
                let _ = writeln!(wheel_csv, "{ns},{value}");
            }
        }
    }
    (wheel_csv, log_range_unix_ns)
}

/// The text of `journey.toml`.
fn journey_manifest(spec: &JourneySpec, video_start_s: i64, truth_offset_ns: i64) -> String {
    let mut text = journey_manifest_fields(spec, video_start_s, truth_offset_ns);
    if spec.declare_clock_offset {
        let _ = writeln!(
            text,
            "clock_offset_s = {:.9}",
            truth_offset_ns as f64 * 1e-9
        );
    }
    text
}

fn journey_manifest_fields(spec: &JourneySpec, video_start_s: i64, truth_offset_ns: i64) -> String {
    format!(
        "corridor = \"{}\"\npass = {}\ndevice = \"{}\"\nvolunteer = \"{}\"\nconsent = \"{}\"\n\
         start_unix_s = {video_start_s}.0\nnotes = \"generated by curator-testdata (seed {}); \
         truth offset {:.9} s\"\n",
        spec.corridor,
        spec.pass,
        spec.device,
        spec.volunteer,
        spec.consent,
        spec.seed,
        truth_offset_ns as f64 * 1e-9
    )
}

/// The wall the camera films, over the stretch the walk covers (or, with a shared wall seed,
/// over the whole corridor). Draws from `rng` once, whichever wall is made.
fn journey_wall(spec: &JourneySpec, walk: &Walk, rng: &mut Rng) -> Wall {
    let low = walk
        .distance_m
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    let high = walk
        .distance_m
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    // The draw is made either way, so that everything after it stays the same.
    let own_seed = rng.next_u64();
    match spec.wall_seed {
        None => make_wall(
            own_seed,
            low - VIEW_M,
            high + VIEW_M,
            spec.width as usize,
            spec.height as usize,
        ),
        // One extent for every pass: from before the start to well past the surveyed end.
        Some(seed) => make_wall(
            seed,
            (-2.0 * VIEW_M - 1.0).min(low - VIEW_M),
            (spec.corridor_length_m * 1.25 + 2.0 * VIEW_M + 1.0).max(high + VIEW_M),
            spec.width as usize,
            spec.height as usize,
        ),
    }
}

impl GeneratedJourney {
    /// Frame `index`, rendered (grey, `width`×`height`, row-major).
    pub fn frame(&self, index: usize) -> Vec<u8> {
        render_frame(
            &self.wall,
            self.camera_position_m[index],
            self.noise_seed.wrapping_add(index as u64),
        )
    }

    /// Every frame, rendered.
    pub fn frames(&self) -> Vec<Vec<u8>> {
        (0..self.frames_pts_s.len())
            .map(|i| self.frame(i))
            .collect()
    }

    /// The true wheel-clock time of frame `index`, Unix ns.
    pub fn true_wheel_unix_ns(&self, index: usize) -> i64 {
        self.true_start_wheel_unix_ns + (self.frames_pts_s[index] * 1e9).round() as i64
    }
}

/// A hash of integer coordinates to `[0, 1)`, for lattice noise.
fn hash_unit(seed: u64, x: i64, y: i64) -> f64 {
    let z = curator_schema::random::mix64(
        seed ^ (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F),
    );
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// Smooth value noise with lattice spacing `cell` pixels, in `[0, 1)`.
fn value_noise(seed: u64, x: f64, y: f64, cell: f64) -> f64 {
    let (gx, gy) = (x / cell, y / cell);
    let (x0, y0) = (gx.floor(), gy.floor());
    let (fx, fy) = (gx - x0, gy - y0);
    let smooth = |f: f64| f * f * (3.0 - 2.0 * f);
    let (sx, sy) = (smooth(fx), smooth(fy));
    let (x0, y0) = (x0 as i64, y0 as i64);
    let top = hash_unit(seed, x0, y0) * (1.0 - sx) + hash_unit(seed, x0 + 1, y0) * sx;
    let bottom = hash_unit(seed, x0, y0 + 1) * (1.0 - sx) + hash_unit(seed, x0 + 1, y0 + 1) * sx;
    top * (1.0 - sy) + bottom * sy
}

/// Paints the wall from `from_m` to `to_m`: plaster, a skirting board, doors and posters.
fn make_wall(seed: u64, from_m: f64, to_m: f64, view_width: usize, height: usize) -> Wall {
    let pixels_per_m = view_width as f64 / VIEW_M;
    // A view's width of margin either side, so that no window ever reads past the strip.
    let origin_m = from_m - VIEW_M;
    let width = ((to_m - origin_m + VIEW_M) * pixels_per_m).ceil() as usize + 2;
    let mut shade = vec![0f64; width * height];
    let h = height as f64;
    for y in 0..height {
        for x in 0..width {
            let (xf, yf) = (x as f64, y as f64);
            let plaster = 150.0
                + 40.0 * (value_noise(seed, xf, yf, 23.0) - 0.5)
                + 24.0 * (value_noise(seed ^ 1, xf, yf, 7.0) - 0.5)
                + 10.0 * (value_noise(seed ^ 2, xf, yf, 2.5) - 0.5);
            shade[y * width + x] = if yf > 0.86 * h {
                // Skirting board, with a highlight on its top edge.
                if yf < 0.88 * h {
                    200.0
                } else {
                    70.0 + 20.0 * (value_noise(seed ^ 3, xf, yf, 5.0) - 0.5)
                }
            } else {
                plaster
            };
        }
    }
    let mut rng = Rng::new(seed);
    let mut paint =
        |left_m: f64, width_m: f64, top: f64, bottom: f64, f: &dyn Fn(f64, f64) -> f64| {
            let x0 = ((left_m - origin_m) * pixels_per_m).max(0.0) as usize;
            let x1 = (((left_m + width_m - origin_m) * pixels_per_m) as usize).min(width);
            let (y0, y1) = ((top * h) as usize, ((bottom * h) as usize).min(height));
            for y in y0..y1 {
                for x in x0..x1 {
                    let u = (x - x0) as f64 / (x1 - x0).max(1) as f64;
                    let v = (y - y0) as f64 / (y1 - y0).max(1) as f64;
                    shade[y * width + x] = f(u, v);
                }
            }
        };
    let mut at = from_m + rng.unit() * 2.0;
    while at < to_m {
        // A door: a light frame, dark wood with vertical grain, a bright handle.
        let grain = rng.next_u64();
        paint(at - 0.06, 1.02, 0.1, 0.86, &|_, _| 210.0);
        paint(at, 0.9, 0.13, 0.86, &|u, v| {
            let wood = 75.0 + 30.0 * (value_noise(grain, u * 400.0, v * 20.0, 3.0) - 0.5);
            if (0.8..0.88).contains(&u) && (0.5..0.56).contains(&v) {
                235.0
            } else {
                wood
            }
        });
        let mut x = at + 1.3;
        let next = at + 4.0 + rng.unit() * 4.0;
        while x + 0.8 < next - 0.3 {
            if rng.unit() < 0.6 {
                // A poster: bands and blocks of high contrast.
                let (bands, base, pattern) = (
                    3.0 + (rng.below(6) as f64),
                    60.0 + rng.unit() * 140.0,
                    rng.next_u64(),
                );
                let poster_width = 0.5 + rng.unit() * 0.4;
                paint(
                    x,
                    poster_width,
                    0.22 + rng.unit() * 0.1,
                    0.62 + rng.unit() * 0.1,
                    &|u, v| {
                        let band = (v * bands).floor();
                        let block = (u * 5.0).floor();
                        let level = hash_unit(pattern, block as i64, band as i64);
                        (base + (level - 0.5) * 180.0).clamp(10.0, 245.0)
                    },
                );
                x += poster_width + 0.3 + rng.unit() * 0.8;
            } else {
                // A light switch or a sign.
                let level = if rng.unit() < 0.5 { 235.0 } else { 40.0 };
                paint(x, 0.1 + rng.unit() * 0.2, 0.45, 0.55, &|_, _| level);
                x += 0.6 + rng.unit();
            }
        }
        at = next;
    }
    let pixels = shade
        .iter()
        .map(|s| s.round().clamp(0.0, 255.0) as u8)
        .collect();
    Wall {
        width,
        height,
        pixels,
        pixels_per_m,
        origin_m,
        view_width,
    }
}

/// The camera's view of `wall` with its centre at `camera_m`, grey, `view_width`×`height`,
/// interpolated between columns (so motion of a fraction of a pixel changes the frame) and
/// with about ±2 grey levels of seeded sensor noise.
pub fn render_frame(wall: &Wall, camera_m: f64, noise_seed: u64) -> Vec<u8> {
    let width = wall.view_width;
    let left = (camera_m - wall.origin_m) * wall.pixels_per_m - 0.5 * width as f64;
    let left = left.clamp(0.0, (wall.width - width - 2) as f64);
    let start = left.floor() as usize;
    let fraction = left - start as f64;
    let mut rng = Rng::new(noise_seed);
    let mut frame = Vec::with_capacity(width * wall.height);
    for y in 0..wall.height {
        let row = &wall.pixels[y * wall.width..(y + 1) * wall.width];
        for x in 0..width {
            let a = f64::from(row[start + x]);
            let b = f64::from(row[start + x + 1]);
            let noise = (rng.below(5) as f64) - 2.0;
            frame.push((a + (b - a) * fraction + noise).round().clamp(0.0, 255.0) as u8);
        }
    }
    frame
}

/// Encodes a grey frame as PNG.
pub fn frame_png(frame: &[u8], width: u32, height: u32) -> Vec<u8> {
    let mut png = Vec::new();
    PngEncoder::new_with_quality(&mut png, CompressionType::Fast, FilterType::Sub)
        .write_image(frame, width, height, ExtendedColorType::L8)
        .expect("encoding a png into memory cannot fail");
    png
}

/// Writes a SPEC §4 journey folder: `journey.toml` (with `start_unix_s`), `frames/NNNNNN.png`,
/// `frames.csv` (`index,pts_s`) and `wheel.csv`. The folder must not exist or be empty.
pub fn write_journey_folder(dir: &Path, spec: &JourneySpec) -> Result<GeneratedJourney> {
    if dir.exists()
        && fs::read_dir(dir)
            .with_context(|| format!("reading folder {}", dir.display()))?
            .next()
            .is_some()
    {
        bail!("journey folder {} is not empty", dir.display());
    }
    let journey = generate_journey(spec);
    let frames_dir = dir.join("frames");
    fs::create_dir_all(&frames_dir)
        .with_context(|| format!("creating folder {}", frames_dir.display()))?;
    for index in 0..journey.frames_pts_s.len() {
        let path = frames_dir.join(format!("{index:06}.png"));
        let png = frame_png(&journey.frame(index), spec.width, spec.height);
        fs::write(&path, png).with_context(|| format!("writing {}", path.display()))?;
    }
    for (name, text) in [
        ("frames.csv", &journey.frames_csv),
        ("wheel.csv", &journey.wheel_csv),
        ("journey.toml", &journey.journey_toml),
    ] {
        let path = dir.join(name);
        fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(journey)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_spec_same_journey_and_seeds_differ() {
        let spec = JourneySpec::default();
        let a = generate_journey(&spec);
        let b = generate_journey(&spec);
        assert_eq!(a, b);
        assert_eq!(a.frame(100), b.frame(100));
        let c = generate_journey(&JourneySpec {
            seed: 2,
            ..spec.clone()
        });
        assert_ne!(a.wheel_csv, c.wheel_csv);
        assert_ne!(a.truth_offset_s, c.truth_offset_s);
    }

    #[test]
    fn clocks_truncation_and_offset_agree() {
        for seed in 1..6 {
            let journey = generate_journey(&JourneySpec {
                seed,
                ..JourneySpec::default()
            });
            // The recorded start is whole seconds, and the offset absorbs the truncation.
            assert_eq!(journey.video_start_unix_s.fract(), 0.0);
            assert!(
                journey.truth_offset_s > 2.37 - 1.0 && journey.truth_offset_s <= 2.37,
                "{}",
                journey.truth_offset_s
            );
            let start_ns = journey.video_start_unix_s as i64 * 1_000_000_000;
            let offset_ns = (journey.truth_offset_s * 1e9).round() as i64;
            assert_eq!(start_ns - offset_ns, journey.true_start_wheel_unix_ns);
        }
    }

    #[test]
    fn walk_has_a_signature_and_ends_at_the_corridor_end() {
        let journey = generate_journey(&JourneySpec::default());
        let positions = &journey.camera_position_m;
        let last = positions[positions.len() - 1];
        assert!((last - 52.7).abs() < 0.2, "ends at {last}");
        // Starts from rest and stops on the way: some frames a second apart barely move.
        let pts = &journey.frames_pts_s;
        let speeds: Vec<f64> = (0..pts.len())
            .filter_map(|i| {
                let j = (i..pts.len()).find(|&j| pts[j] >= pts[i] + 1.0)?;
                Some((positions[j] - positions[i]) / (pts[j] - pts[i]))
            })
            .collect();
        let stopped = speeds.iter().filter(|s| **s < 0.05).count();
        let cruising = speeds.iter().filter(|s| (1.1..1.6).contains(*s)).count();
        assert!(
            stopped > 30 && cruising > speeds.len() / 2,
            "{stopped} {cruising}"
        );
        assert!(speeds.iter().all(|s| *s < 1.6));
        let frames = pts.len();
        let rate = (frames - 1) as f64 / pts[frames - 1];
        assert!((24.0..30.0).contains(&rate), "{rate} fps");
        let intervals: Vec<f64> = pts.windows(2).map(|p| p[1] - p[0]).collect();
        let (low, high) = intervals
            .iter()
            .fold((f64::MAX, 0f64), |(l, h), &i| (l.min(i), h.max(i)));
        assert!(low < 0.033 && high > 0.042, "intervals {low}..{high}");
    }

    #[test]
    fn frames_move_with_the_camera() {
        let journey = generate_journey(&JourneySpec::default());
        let difference = |a: &[u8], b: &[u8]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| f64::from(x.abs_diff(*y)))
                .sum::<f64>()
                / a.len() as f64
        };
        // At rest (the first frames) frames differ by noise only; walking, by much more.
        let still = difference(&journey.frame(0), &journey.frame(1));
        let moving_index = journey
            .camera_position_m
            .iter()
            .position(|p| *p > 10.0)
            .unwrap();
        let moving = difference(
            &journey.frame(moving_index),
            &journey.frame(moving_index + 1),
        );
        assert!(
            still < 2.5 && moving > 3.0 * still,
            "still {still}, moving {moving}"
        );
        assert_eq!(journey.frame(0).len(), 208 * 117);
    }

    #[test]
    fn wheel_log_rows_follow_the_spec_layout() {
        let journey = generate_journey(&JourneySpec::default());
        let mut lines = journey.wheel_csv.lines();
        assert!(lines.next().unwrap().starts_with("# source: "));
        assert!(lines.next().unwrap().starts_with("# generator: "));
        assert_eq!(lines.next(), Some("# metres_per_tick: 0.1"));
        assert_eq!(lines.next(), Some("t_unix_ns,ticks"));
        let rows: Vec<(i64, i64)> = lines
            .map(|line| {
                let (t, ticks) = line.split_once(',').unwrap();
                (t.parse().unwrap(), ticks.parse().unwrap())
            })
            .collect();
        assert!(rows.windows(2).all(|pair| pair[1].0 > pair[0].0));
        assert_eq!(rows[0].1, 0);
        assert!(
            (520..=528).contains(&rows[rows.len() - 1].1),
            "{:?}",
            rows.last()
        );
        // The log covers the video with its lead and tail.
        assert_eq!(journey.log_range_unix_ns.0, rows[0].0);
        let first_frame = journey.true_wheel_unix_ns(0);
        assert!(first_frame - rows[0].0 > 2_900_000_000);

        let per_tick = generate_journey(&JourneySpec {
            log: WheelLogForm::TicksPerTick {
                metres_per_tick: 0.1,
            },
            ..JourneySpec::default()
        });
        assert!(
            per_tick
                .wheel_csv
                .contains("# mode: per-tick\nt_unix_ns,ticks\n")
        );
        let distance = generate_journey(&JourneySpec {
            log: WheelLogForm::DistancePerSample { rate_hz: 50.0 },
            ..JourneySpec::default()
        });
        let row = distance.wheel_csv.lines().nth(3).unwrap();
        let (seconds, metres) = row.split_once(',').unwrap();
        assert_eq!(seconds.split_once('.').unwrap().1.len(), 9, "{row}");
        assert_eq!(metres, "0.000");
    }

    #[test]
    fn options_shape_the_walk() {
        let sprint = generate_journey(&JourneySpec {
            sprint: true,
            ..JourneySpec::default()
        });
        let pts = &sprint.frames_pts_s;
        let p = &sprint.camera_position_m;
        let fastest = (1..pts.len())
            .map(|i| (p[i] - p[i - 1]) / (pts[i] - pts[i - 1]))
            .fold(0f64, f64::max);
        assert!(fastest > 2.8, "{fastest}");

        let pulled = generate_journey(&JourneySpec {
            pull_back_m: Some(0.8),
            ..JourneySpec::default()
        });
        let mut peak = 0f64;
        let mut deepest = 0f64;
        for &position in &pulled.camera_position_m {
            peak = peak.max(position);
            deepest = deepest.max(peak - position);
        }
        assert!((0.6..1.2).contains(&deepest), "pulled back {deepest} m");
    }

    #[test]
    fn journey_folder_has_every_file() {
        let dir = tempfile::tempdir().unwrap();
        let spec = JourneySpec {
            corridor_length_m: 6.0,
            stops: 0,
            ..JourneySpec::default()
        };
        let journey = write_journey_folder(&dir.path().join("j"), &spec).unwrap();
        let root = dir.path().join("j");
        let frames = fs::read_dir(root.join("frames")).unwrap().count();
        assert_eq!(frames, journey.frames_pts_s.len());
        let first = image::open(root.join("frames/000000.png"))
            .unwrap()
            .to_luma8();
        assert_eq!(first.as_raw(), &journey.frame(0));
        let toml = fs::read_to_string(root.join("journey.toml")).unwrap();
        assert!(toml.contains(&format!("start_unix_s = {}.0", journey.video_start_unix_s)));
        assert!(toml.contains("corridor = \"C3\"\npass = 4\n"));
        let csv = fs::read_to_string(root.join("frames.csv")).unwrap();
        let parsed: Vec<f64> = csv
            .lines()
            .skip(1)
            .map(|line| line.split_once(',').unwrap().1.parse().unwrap())
            .collect();
        assert_eq!(parsed, journey.frames_pts_s);
        assert_eq!(
            fs::read_to_string(root.join("wheel.csv")).unwrap(),
            journey.wheel_csv
        );
        assert!(write_journey_folder(&root, &spec).is_err());
    }
}
