//! Alignment against generated journeys with known truth (`curator-testdata`'s journey
//! generator): accuracy of given, synced and estimated offsets, coverage, gaps and findings.

use std::path::Path;
use std::time::Instant;

use curator_testdata::journey::{GeneratedJourney, JourneySpec, WheelLogForm, generate_journey};

use super::*;
use crate::wheel::{WheelLog, parse_wheel_log};

struct Case {
    journey: GeneratedJourney,
    wheel: WheelLog,
    energy: Option<Vec<f64>>,
}

fn case(spec: JourneySpec, with_energy: bool) -> Case {
    let journey = generate_journey(&spec);
    let wheel = parse_wheel_log(Path::new("wheel.csv"), journey.wheel_csv.as_bytes())
        .unwrap_or_else(|error| panic!("the generated log does not parse: {error}"));
    let energy = with_energy.then(|| {
        let frames = journey.frames();
        motion_energy(&frames, spec.width as usize, spec.height as usize)
    });
    Case {
        journey,
        wheel,
        energy,
    }
}

fn input<'a>(case: &'a Case, pts: &'a [f64], sync: &'a [SyncEvent]) -> AlignInput<'a> {
    AlignInput {
        video_start_unix_s: case.journey.video_start_unix_s,
        video_start_uncertainty_s: 0.5,
        frames_pts_s: pts,
        motion_energy: case.energy.as_deref(),
        wheel: &case.wheel,
        sync,
        clock_offset_s: None,
        corridor_length_m: Some(case.journey.spec.corridor_length_m),
        device_fps: Some(30.0),
    }
}

fn exact(case: &Case) -> AlignOptions {
    AlignOptions {
        offset_override_s: Some(case.journey.truth_offset_s),
        ..AlignOptions::default()
    }
}

/// Absolute position errors of the positioned frames, sorted.
fn errors(case: &Case, alignment: &Alignment) -> Vec<f64> {
    let mut errors: Vec<f64> = alignment
        .frames
        .iter()
        .filter_map(|frame| {
            frame
                .position_m
                .map(|p| (p - case.journey.true_position_m[frame.index]).abs())
        })
        .collect();
    errors.sort_by(f64::total_cmp);
    errors
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn codes(alignment: &Alignment) -> Vec<&'static str> {
    alignment.findings.iter().map(|f| f.code).collect()
}

#[test]
fn exact_offset_gives_the_wheels_reading_at_each_frame() {
    for seed in 1..=4 {
        let case = case(
            JourneySpec {
                seed,
                ..JourneySpec::default()
            },
            false,
        );
        let pts = &case.journey.frames_pts_s;
        let alignment = align(&input(&case, pts, &[]), &exact(&case)).unwrap();
        assert_eq!(alignment.offset_source, OffsetSource::Given);
        assert_eq!(alignment.offset_s, case.journey.truth_offset_s);
        assert_eq!(alignment.confidence, 1.0);
        assert!(alignment.frames.iter().all(|f| f.status == FrameStatus::Ok));
        let errors = errors(&case, &alignment);
        let (median, p95) = (quantile(&errors, 0.5), quantile(&errors, 0.95));
        println!(
            "seed {seed}: given offset, {} frames, median {median:.4} m, p95 {p95:.4} m, max {:.4} m",
            errors.len(),
            errors[errors.len() - 1]
        );
        assert!(median <= 0.06, "seed {seed}: median {median}");
        // The wheel reads in whole ticks: sampled at 50 Hz it is never more than a tick off.
        assert!(errors[errors.len() - 1] <= 0.1 + 1e-9);
        for frame in &alignment.frames {
            let uncertainty = frame.uncertainty_m.unwrap();
            assert!((0.1..0.2).contains(&uncertainty), "{frame:?}");
            let truth_ns = case.journey.true_wheel_unix_ns(frame.index);
            assert!((frame.t_wheel_unix_s - truth_ns as f64 * 1e-9).abs() < 1e-5);
        }
        assert!(codes(&alignment).is_empty(), "{:?}", alignment.findings);
    }
}

#[test]
fn offset_estimated_from_motion_of_rendered_frames() {
    let forms = [
        WheelLogForm::TicksPerSample {
            rate_hz: 50.0,
            metres_per_tick: 0.1,
        },
        WheelLogForm::TicksPerSample {
            rate_hz: 50.0,
            metres_per_tick: 0.1,
        },
        WheelLogForm::DistancePerSample { rate_hz: 50.0 },
        WheelLogForm::TicksPerTick {
            metres_per_tick: 0.1,
        },
        WheelLogForm::TicksPerSample {
            rate_hz: 20.0,
            metres_per_tick: 0.1,
        },
    ];
    for (seed, log) in (11..).zip(forms) {
        let case = case(
            JourneySpec {
                seed,
                log,
                phone_clock_offset_s: 0.5 + (seed % 5) as f64 * 0.9,
                corridor_length_m: 30.0 + (seed % 5) as f64 * 7.0,
                ..JourneySpec::default()
            },
            true,
        );
        let pts = &case.journey.frames_pts_s;
        let alignment = align(&input(&case, pts, &[]), &AlignOptions::default())
            .unwrap_or_else(|error| panic!("seed {seed}: {error}"));
        assert_eq!(alignment.offset_source, OffsetSource::Estimated);
        let offset_error = alignment.offset_s - case.journey.truth_offset_s;
        let errors = errors(&case, &alignment);
        let (median, p95) = (quantile(&errors, 0.5), quantile(&errors, 0.95));
        println!(
            "seed {seed} ({log:?}): truth {:.4} s, estimated {:.4} s, error {:+.4} s, σ {:.3} s, \
             confidence {:.2}; {} frames, median {median:.3} m, p95 {p95:.3} m",
            case.journey.truth_offset_s,
            alignment.offset_s,
            offset_error,
            alignment.offset_uncertainty_s,
            alignment.confidence,
            errors.len()
        );
        assert!(
            offset_error.abs() <= 0.15,
            "seed {seed}: offset off by {offset_error}"
        );
        assert!(median <= 0.12, "seed {seed}: median {median}");
        assert!(p95 <= 0.3, "seed {seed}: p95 {p95}");
        assert!(
            alignment.confidence > 0.3,
            "seed {seed}: {}",
            alignment.confidence
        );
        assert!(!codes(&alignment).contains(&"offset-low-confidence"));
    }
}

#[test]
fn sync_events_give_offset_and_drift() {
    let case = case(JourneySpec::default(), false);
    let journey = &case.journey;
    let truth_wheel_s = |index: usize| journey.true_wheel_unix_ns(index) as f64 * 1e-9;

    // One event: the offset, exactly, without drift.
    let pts = &journey.frames_pts_s;
    let one = [SyncEvent {
        pts_s: pts[300],
        wheel_unix_s: truth_wheel_s(300),
    }];
    let alignment = align(&input(&case, pts, &one), &AlignOptions::default()).unwrap();
    assert_eq!(alignment.offset_source, OffsetSource::Sync);
    assert!((alignment.offset_s - journey.truth_offset_s).abs() < 1e-6);
    assert_eq!(alignment.drift_ppm, 0.0);
    println!(
        "one sync event: offset error {:+.2e} s",
        alignment.offset_s - journey.truth_offset_s
    );

    // A phone clock 300 ppm slow: its presentation times are short of the true elapsed time.
    let drift = 300e-6;
    let slow_pts: Vec<f64> = pts.iter().map(|p| p / (1.0 + drift)).collect();
    let events: Vec<SyncEvent> = [100, 700, 1200]
        .iter()
        .map(|&i| SyncEvent {
            pts_s: slow_pts[i],
            wheel_unix_s: truth_wheel_s(i),
        })
        .collect();
    let alignment = align(&input(&case, &slow_pts, &events), &AlignOptions::default()).unwrap();
    println!(
        "three sync events, 300 ppm: offset error {:+.2e} s, drift {:.3} ppm, residuals {:?}",
        alignment.offset_s - journey.truth_offset_s,
        alignment.drift_ppm,
        alignment.residuals_s
    );
    assert!((alignment.offset_s - journey.truth_offset_s).abs() < 1e-5);
    assert!((alignment.drift_ppm - 300.0).abs() < 0.5);
    assert!(alignment.residuals_s.iter().all(|r| r.abs() < 1e-5));
    let errors = errors(&case, &alignment);
    assert!(quantile(&errors, 0.5) <= 0.06);
    // Without the drift, the end of the video would be 300 ppm × 40 s = 12 ms off: too small
    // to see in position, so check the clock itself.
    let last = alignment.frames.len() - 1;
    let t_last = alignment.frames[last].t_wheel_unix_s;
    assert!((t_last - truth_wheel_s(last)).abs() < 1e-4);

    // Clapping is not exact: 30 ms of scatter shows in the residuals, the confidence and a
    // finding once one event is 0.2 s off.
    let mut noisy = events.clone();
    noisy[0].wheel_unix_s += 0.03;
    noisy[1].wheel_unix_s -= 0.03;
    let mut more = noisy.clone();
    more.push(SyncEvent {
        pts_s: slow_pts[1000],
        wheel_unix_s: truth_wheel_s(1000) + 0.4,
    });
    let alignment = align(&input(&case, &slow_pts, &noisy), &AlignOptions::default()).unwrap();
    assert!(alignment.residuals_s.iter().any(|r| r.abs() > 0.01));
    assert!(alignment.confidence < 1.0 && alignment.confidence > 0.5);
    assert!(!codes(&alignment).contains(&"sync-residuals-large"));
    let alignment = align(&input(&case, &slow_pts, &more), &AlignOptions::default()).unwrap();
    assert!(
        codes(&alignment).contains(&"sync-residuals-large"),
        "{:?}",
        alignment.findings
    );

    // Events at one frame time cannot fit a drift.
    let same = [one[0], one[0]];
    let error = align(&input(&case, pts, &same), &AlignOptions::default()).unwrap_err();
    assert!(matches!(error, AlignError::Input(_)), "{error}");

    // --offset wins over sync events.
    let alignment = align(&input(&case, pts, &events), &exact(&case)).unwrap();
    assert_eq!(alignment.offset_source, OffsetSource::Given);
}

#[test]
fn clock_offset_from_journey_toml_is_given_with_the_start_uncertainty() {
    let case = case(JourneySpec::default(), false);
    let pts = &case.journey.frames_pts_s;
    let mut given = input(&case, pts, &[]);
    given.clock_offset_s = Some(case.journey.truth_offset_s);
    let alignment = align(&given, &AlignOptions::default()).unwrap();
    assert_eq!(alignment.offset_source, OffsetSource::Given);
    assert_eq!(alignment.offset_uncertainty_s, 0.5);
    // Walking at 1.4 m/s, half a second of doubt is about 0.7 m.
    let widest = alignment
        .frames
        .iter()
        .filter_map(|f| f.uncertainty_m)
        .fold(0f64, f64::max);
    assert!((0.6..0.9).contains(&widest), "{widest}");
}

#[test]
fn frames_outside_the_log_get_no_position() {
    // The log starts 2 s after the video and stops 3 s before it.
    let case = case(
        JourneySpec {
            log_lead_s: -2.0,
            log_tail_s: -3.0,
            ..JourneySpec::default()
        },
        false,
    );
    let pts = &case.journey.frames_pts_s;
    let alignment = align(&input(&case, pts, &[]), &exact(&case)).unwrap();
    let (first_ns, last_ns) = case.journey.log_range_unix_ns;
    let mut counts = [0usize; 4];
    for frame in &alignment.frames {
        let t_ns = case.journey.true_wheel_unix_ns(frame.index);
        match frame.status {
            FrameStatus::BeforeLog => {
                counts[0] += 1;
                assert!(t_ns < first_ns + 1000);
            }
            FrameStatus::AfterLog => {
                counts[1] += 1;
                assert!(t_ns > last_ns - 1000);
            }
            FrameStatus::Ok => {
                counts[2] += 1;
                assert!(t_ns >= first_ns - 1000 && t_ns <= last_ns + 1000);
            }
            FrameStatus::InGap => counts[3] += 1,
        }
        let positioned = frame.position_m.is_some();
        assert_eq!(positioned, frame.status == FrameStatus::Ok);
        assert_eq!(frame.uncertainty_m.is_some(), positioned);
    }
    println!(
        "log inside the video: before {}, after {}, ok {}",
        counts[0], counts[1], counts[2]
    );
    assert!(
        counts[0] > 40 && counts[1] > 60 && counts[3] == 0,
        "{counts:?}"
    );
    let finding = alignment
        .findings
        .iter()
        .find(|f| f.code == "frames-without-position")
        .unwrap();
    assert!(
        finding
            .message
            .contains(&format!("{} before the log", counts[0]))
    );
    assert_eq!(finding.first_frame, Some(0));
    assert_eq!(finding.last_frame, Some(pts.len() - 1));

    // An offset that puts the video an hour away positions nothing, and says so.
    let options = AlignOptions {
        offset_override_s: Some(3600.0),
        ..AlignOptions::default()
    };
    let alignment = align(&input(&case, pts, &[]), &options).unwrap();
    assert!(
        alignment
            .frames
            .iter()
            .all(|f| f.status == FrameStatus::BeforeLog)
    );
    let finding = &alignment.findings[0];
    assert_eq!(
        (finding.code, finding.severity),
        ("no-positions", Severity::Error)
    );
}

#[test]
fn a_gap_in_the_log_leaves_frames_without_position() {
    for log in [
        WheelLogForm::TicksPerSample {
            rate_hz: 50.0,
            metres_per_tick: 0.1,
        },
        WheelLogForm::TicksPerTick {
            metres_per_tick: 0.1,
        },
    ] {
        let case = case(
            JourneySpec {
                log,
                log_gap: Some((12.0, 2.5)),
                ..JourneySpec::default()
            },
            false,
        );
        let pts = &case.journey.frames_pts_s;
        let alignment = align(&input(&case, pts, &[]), &exact(&case)).unwrap();
        let in_gap: Vec<&AlignedFrame> = alignment
            .frames
            .iter()
            .filter(|f| f.status == FrameStatus::InGap)
            .collect();
        assert!(!in_gap.is_empty(), "{log:?}");
        for frame in &in_gap {
            assert!(frame.pts_s > 11.9 && frame.pts_s < 14.6, "{frame:?}");
            assert_eq!(frame.position_m, None);
        }
        // Frames well inside the gap are all in it.
        let inside = pts.iter().filter(|p| **p > 12.1 && **p < 14.4).count();
        assert!(in_gap.len() >= inside, "{} < {inside}", in_gap.len());
        let gap = alignment
            .findings
            .iter()
            .find(|f| f.code == "log-gap")
            .unwrap();
        println!(
            "{log:?}: {} frames in the gap; {}",
            in_gap.len(),
            gap.message
        );
        assert_eq!(gap.first_frame, Some(in_gap[0].index));
        assert!(codes(&alignment).contains(&"frames-without-position"));
    }
}

/// A per-tick log (declared) of a walk that stops twice and rests before it starts.
fn per_tick_with_stops() -> Case {
    case(
        JourneySpec {
            log: WheelLogForm::TicksPerTick {
                metres_per_tick: 0.1,
            },
            stops: 2,
            rest_before_s: 3.0,
            ..JourneySpec::default()
        },
        false,
    )
}

#[test]
fn a_per_tick_log_standing_still_is_not_a_gap() {
    let case = per_tick_with_stops();
    // The stops leave intervals of seconds between ticks.
    let longest = case
        .wheel
        .samples
        .windows(2)
        .map(|pair| pair[1].t_unix_ns - pair[0].t_unix_ns)
        .max()
        .unwrap();
    assert!(longest > 2_000_000_000, "{longest}");
    let pts = &case.journey.frames_pts_s;
    let alignment = align(&input(&case, pts, &[]), &exact(&case)).unwrap();
    assert!(alignment.frames.iter().all(|f| f.status == FrameStatus::Ok));
    assert!(!codes(&alignment).contains(&"log-gap"));
    let errors = errors(&case, &alignment);
    // Between ticks the interpolation spreads one tick over the interval: at most a tick off.
    assert!(quantile(&errors, 0.5) <= 0.06 && errors[errors.len() - 1] <= 0.1 + 1e-9);

    // The same log read as per-sample has gaps at every stop.
    let mut per_sample = case.wheel.clone();
    per_sample.mode = crate::wheel::WheelMode::PerSample;
    let mut plain = input(&case, pts, &[]);
    plain.wheel = &per_sample;
    let alignment = align(&plain, &exact(&case)).unwrap();
    assert!(codes(&alignment).contains(&"log-gap"));
}

#[test]
fn implausible_journeys_are_flagged() {
    // Too fast: a 3 m/s burst.
    let sprint = case(
        JourneySpec {
            sprint: true,
            ..JourneySpec::default()
        },
        false,
    );
    let pts = &sprint.journey.frames_pts_s;
    let alignment = align(&input(&sprint, pts, &[]), &exact(&sprint)).unwrap();
    let fast: Vec<&JourneyFinding> = alignment
        .findings
        .iter()
        .filter(|f| f.code == "too-fast")
        .collect();
    assert_eq!(fast.len(), 1, "{:?}", alignment.findings);
    let (first, last) = (fast[0].first_frame.unwrap(), fast[0].last_frame.unwrap());
    let truth = &sprint.journey.camera_position_m;
    let speed = (truth[last] - truth[first]) / (pts[last] - pts[first]);
    println!("{} (true mean speed {speed:.2} m/s)", fast[0].message);
    assert!(speed > 2.4 && pts[last] - pts[first] > 2.0);
    assert_eq!(fast[0].severity, Severity::Warning);

    // Backwards: pulled back 0.8 m.
    let pulled = case(
        JourneySpec {
            pull_back_m: Some(0.8),
            ..JourneySpec::default()
        },
        false,
    );
    let pts = &pulled.journey.frames_pts_s;
    let alignment = align(&input(&pulled, pts, &[]), &exact(&pulled)).unwrap();
    let back: Vec<&JourneyFinding> = alignment
        .findings
        .iter()
        .filter(|f| f.code == "wheel-backwards")
        .collect();
    assert_eq!(back.len(), 1, "{:?}", alignment.findings);
    println!("{}", back[0].message);
    assert!(back[0].message.contains("goes back 0.") || back[0].message.contains("goes back 1."));
    let first = back[0].first_frame.unwrap();
    let last = back[0].last_frame.unwrap();
    assert!(pulled.journey.camera_position_m[last] < pulled.journey.camera_position_m[first] - 0.5);
    // A small wobble (one or two ticks back) is not flagged.
    assert!(!codes(&alignment).contains(&"too-fast"));

    // Length: the wheel reads 8 % long.
    let long = case(
        JourneySpec {
            wheel_scale: 1.08,
            ..JourneySpec::default()
        },
        false,
    );
    let pts = &long.journey.frames_pts_s;
    let alignment = align(&input(&long, pts, &[]), &exact(&long)).unwrap();
    let finding = alignment
        .findings
        .iter()
        .find(|f| f.code == "length-mismatch")
        .unwrap();
    println!("{}", finding.message);
    assert!(finding.message.contains("+8."), "{}", finding.message);
    assert_eq!(alignment.scale, 1.0);

    // Scaled to the corridor: positions become the distance walked again.
    let options = AlignOptions {
        scale_to_length: true,
        ..exact(&long)
    };
    let alignment = align(&input(&long, pts, &[]), &options).unwrap();
    assert!(
        (alignment.scale - 1.0 / 1.08).abs() < 0.005,
        "{}",
        alignment.scale
    );
    let mut off: Vec<f64> = alignment
        .frames
        .iter()
        .map(|f| (f.position_m.unwrap() - long.journey.camera_position_m[f.index]).abs())
        .collect();
    off.sort_by(f64::total_cmp);
    assert!(quantile(&off, 0.5) < 0.1, "{}", quantile(&off, 0.5));
    assert!(codes(&alignment).contains(&"length-mismatch"));

    // A frame rate far from the device's.
    let mut fast_device = input(&long, pts, &[]);
    fast_device.device_fps = Some(60.0);
    let alignment = align(&fast_device, &exact(&long)).unwrap();
    assert!(codes(&alignment).contains(&"frame-rate-mismatch"));
}

#[test]
fn estimation_refuses_rather_than_guesses() {
    // A journey at constant speed has no signature.
    let flat = case(
        JourneySpec {
            constant_speed: true,
            corridor_length_m: 40.0,
            ..JourneySpec::default()
        },
        true,
    );
    let pts = &flat.journey.frames_pts_s;
    let error = align(&input(&flat, pts, &[]), &AlignOptions::default()).unwrap_err();
    println!("constant speed: {error}");
    assert!(matches!(error, AlignError::Estimation(_)), "{error}");
    assert!(error.to_string().contains("signature"), "{error}");

    // No energy and no offset.
    let mut no_energy = input(&flat, pts, &[]);
    no_energy.motion_energy = None;
    let error = align(&no_energy, &AlignOptions::default()).unwrap_err();
    assert!(error.to_string().contains("no motion energy"), "{error}");

    // Frames that never change.
    let still = vec![0.0; pts.len()];
    let mut frozen = input(&flat, pts, &[]);
    frozen.motion_energy = Some(&still);
    let error = align(&frozen, &AlignOptions::default()).unwrap_err();
    assert!(error.to_string().contains("does not change"), "{error}");
}

#[test]
fn bad_input_is_an_input_error() {
    let case = case(JourneySpec::default(), false);
    let options = exact(&case);
    let backwards = [0.0, 0.04, 0.03];
    let error = align(&input(&case, &backwards, &[]), &options).unwrap_err();
    assert_eq!(
        error.to_string(),
        "frame times must increase: frame 1 is at 0.04 s, frame 2 at 0.03 s"
    );
    let error = align(&input(&case, &[], &[]), &options).unwrap_err();
    assert!(matches!(error, AlignError::Input(_)));
    let short_energy = [0.0; 2];
    let mut mismatched = input(&case, &backwards[..1], &[]);
    mismatched.motion_energy = Some(&short_energy);
    assert!(align(&mismatched, &options).is_err());
    let mut unscalable = input(&case, &case.journey.frames_pts_s, &[]);
    unscalable.corridor_length_m = None;
    let scale = AlignOptions {
        scale_to_length: true,
        ..options
    };
    assert!(align(&unscalable, &scale).is_err());
}

#[test]
fn motion_energy_is_the_mean_absolute_difference() {
    let frames = vec![
        vec![10u8, 20, 30, 40],
        vec![12, 18, 30, 44],
        vec![12, 18, 30, 44],
    ];
    assert_eq!(motion_energy(&frames, 2, 2), vec![0.0, 2.0, 0.0]);
    assert!(motion_energy(&[], 2, 2).is_empty());
}

#[test]
fn finding_codes_are_kebab_case_and_unique() {
    let mut seen = std::collections::HashSet::new();
    for (code, meaning) in FINDING_CODES {
        assert!(
            code.chars().all(|c| c.is_ascii_lowercase() || c == '-'),
            "{code}"
        );
        assert!(seen.insert(code), "{code} twice");
        assert!(!meaning.is_empty() && !meaning.ends_with('.'));
    }
}

/// 60 journeys of about 1,500 frames each, offsets estimated: prints the time alignment takes.
/// Run with `cargo test --release -p curator-ingest align_timing -- --ignored --nocapture`.
#[test]
#[ignore = "a timing, for release builds"]
fn align_timing_60_journeys() {
    let started = Instant::now();
    let cases: Vec<Case> = (0..60)
        .map(|seed| {
            case(
                JourneySpec {
                    seed: 1000 + seed,
                    corridor_length_m: 62.0,
                    ..JourneySpec::default()
                },
                true,
            )
        })
        .collect();
    let frames: usize = cases.iter().map(|c| c.journey.frames_pts_s.len()).sum();
    println!(
        "generated and rendered 60 journeys, {frames} frames ({:.0} a journey), in {:.2} s",
        frames as f64 / 60.0,
        started.elapsed().as_secs_f64()
    );
    let started = Instant::now();
    let mut offset_errors = Vec::new();
    for case in &cases {
        let pts = &case.journey.frames_pts_s;
        let alignment = align(&input(case, pts, &[]), &AlignOptions::default()).unwrap();
        offset_errors.push((alignment.offset_s - case.journey.truth_offset_s).abs());
    }
    let estimated = started.elapsed().as_secs_f64();
    let mut sorted = offset_errors.clone();
    sorted.sort_by(f64::total_cmp);
    let worst = sorted[sorted.len() - 1];
    println!(
        "offset errors over 60 seeds: median {:.3} s, p95 {:.3} s, max {worst:.3} s; {} above 0.1 s, \
         {} above 0.15 s",
        quantile(&sorted, 0.5),
        quantile(&sorted, 0.95),
        sorted.iter().filter(|e| **e > 0.1).count(),
        sorted.iter().filter(|e| **e > 0.15).count()
    );
    let started = Instant::now();
    for case in &cases {
        let pts = &case.journey.frames_pts_s;
        align(&input(case, pts, &[]), &exact(case)).unwrap();
    }
    let given = started.elapsed().as_secs_f64();
    println!(
        "aligned 60 journeys: {estimated:.3} s with estimation (worst offset error {worst:.3} s), \
         {given:.3} s with the offset given"
    );
    assert!(estimated < 5.0);
}

/// The generated log with a row added before its first or after its last row, at the same
/// reading: standing still for that long.
fn with_extra_row(wheel_csv: &str, at: impl Fn(i64, i64) -> i64, before: bool) -> String {
    let lines: Vec<&str> = wheel_csv.lines().collect();
    let header = lines
        .iter()
        .position(|l| l.starts_with("t_unix_ns"))
        .unwrap();
    let (first, last) = (lines[header + 1], lines[lines.len() - 1]);
    let (t_first, _) = first.split_once(',').unwrap();
    let (t_last, ticks_last) = last.split_once(',').unwrap();
    let (t_first, t_last): (i64, i64) = (t_first.parse().unwrap(), t_last.parse().unwrap());
    let mut out: Vec<String> = lines.iter().map(|l| (*l).to_owned()).collect();
    let ticks = if before {
        first.split_once(',').unwrap().1
    } else {
        ticks_last
    };
    let row = format!("{},{ticks}", at(t_first, t_last));
    if before {
        out.insert(header + 1, row);
    } else {
        out.push(row);
    }
    out.join("\n") + "\n"
}

#[test]
fn estimation_looks_only_at_the_stretch_of_log_the_video_can_overlap() {
    const DAY_NS: i64 = 86_400 * 1_000_000_000;
    let base = case(
        JourneySpec {
            seed: 11,
            phone_clock_offset_s: 1.4,
            ..JourneySpec::default()
        },
        true,
    );
    let reference = align(
        &input(&base, &base.journey.frames_pts_s, &[]),
        &AlignOptions::default(),
    )
    .expect("the plain journey aligns");
    type Extra = (&'static str, Box<dyn Fn(i64, i64) -> i64>, bool);
    let extras: [Extra; 4] = [
        (
            "a row 30 days after",
            Box::new(|_, last| last + 30 * DAY_NS),
            false,
        ),
        (
            "a row a year after",
            Box::new(|_, last| last + 365 * DAY_NS),
            false,
        ),
        ("a row at the end of time", Box::new(|_, _| i64::MAX), false),
        // Standing still for ten hours before the walk once flattened the speed to nothing.
        (
            "ten hours standing still before",
            Box::new(|first, _| first - DAY_NS / 24 * 10),
            true,
        ),
    ];
    for (what, at, before) in extras {
        let csv = with_extra_row(&base.journey.wheel_csv, at, before);
        let wheel = parse_wheel_log(Path::new("wheel.csv"), csv.as_bytes())
            .unwrap_or_else(|e| panic!("{what}: {e}"));
        let case = Case {
            journey: base.journey.clone(),
            wheel,
            energy: base.energy.clone(),
        };
        let alignment = align(
            &input(&case, &case.journey.frames_pts_s, &[]),
            &AlignOptions::default(),
        )
        .unwrap_or_else(|e| panic!("{what}: {e}"));
        assert_eq!(alignment.offset_source, OffsetSource::Estimated, "{what}");
        assert!(
            (alignment.offset_s - reference.offset_s).abs() < 1e-6,
            "{what}: {} against {}",
            alignment.offset_s,
            reference.offset_s
        );
    }
}

#[test]
fn a_per_tick_log_without_its_mode_line_is_read_as_per_tick_and_says_so() {
    let declared = per_tick_with_stops();
    let csv = declared.journey.wheel_csv.replace("# mode: per-tick\n", "");
    assert_ne!(csv, declared.journey.wheel_csv);
    let wheel = parse_wheel_log(Path::new("wheel.csv"), csv.as_bytes()).unwrap();
    assert_eq!(wheel.mode, crate::wheel::WheelMode::PerTick);
    assert!(wheel.mode_inferred);
    let inferred = Case {
        journey: declared.journey.clone(),
        wheel,
        energy: None,
    };
    let pts = &inferred.journey.frames_pts_s;
    let alignment = align(&input(&inferred, pts, &[]), &exact(&inferred)).unwrap();
    assert!(alignment.frames.iter().all(|f| f.status == FrameStatus::Ok));
    assert_eq!(codes(&alignment), ["wheel-mode-inferred"]);
    assert_eq!(alignment.findings[0].severity, Severity::Info);

    // A log sampled at a fixed rate repeats its count while the wheel stands still: it stays
    // per-sample, and nothing is said about it.
    let periodic = case(JourneySpec::default(), false);
    assert_eq!(periodic.wheel.mode, crate::wheel::WheelMode::PerSample);
    assert!(periodic.wheel.mode_inferred);
    let pts = &periodic.journey.frames_pts_s;
    let alignment = align(&input(&periodic, pts, &[]), &exact(&periodic)).unwrap();
    assert!(codes(&alignment).is_empty(), "{:?}", alignment.findings);
}
