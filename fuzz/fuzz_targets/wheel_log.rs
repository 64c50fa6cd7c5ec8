//! The wheel-log parser (`wheel.csv`, SPEC §4) on arbitrary bytes, and, for every log it
//! accepts, the alignment that consumes it: a three-second video placed just after the log's
//! first sample is aligned with a given offset, with two sync events, and by estimation from
//! motion, each once more scaled to a corridor's length. Nothing may panic, and whatever an
//! alignment returns must be finite, since it is stored in columns that refuse NaN.

#![no_main]

use std::path::Path;

use curator_ingest::align::{self, AlignInput, AlignOptions, Alignment, SyncEvent, prepared};
use curator_ingest::wheel::parse_wheel_log;
use libfuzzer_sys::fuzz_target;

const FPS: f64 = 30.0;
const FRAMES: usize = 90;

fuzz_target!(|data: &[u8]| {
    let Ok(log) = parse_wheel_log(Path::new("wheel.csv"), data) else {
        return;
    };
    assert!(!log.samples.is_empty(), "a parsed log has rows");
    assert!(
        log.samples
            .windows(2)
            .all(|w| w[0].t_unix_ns <= w[1].t_unix_ns),
        "rows are in time order"
    );
    assert!(log.samples.iter().all(|s| s.distance_m.is_finite()));
    let plot = prepared::plot_wheel(&log);
    assert_eq!(plot.len(), log.samples.len());

    let start_s = log.samples[0].t_unix_ns as f64 / 1e9 + 0.5;
    let frames: Vec<f64> = (0..FRAMES).map(|i| i as f64 / FPS).collect();
    // Bursts of motion every second, so that estimation has something to match.
    let motion: Vec<f64> = (0..FRAMES)
        .map(|i| if i % 30 < 10 { 1.0 } else { 0.1 })
        .collect();
    let sync = [
        SyncEvent {
            pts_s: 0.0,
            wheel_unix_s: start_s,
        },
        SyncEvent {
            pts_s: 2.0,
            wheel_unix_s: start_s + 2.0,
        },
    ];
    let base = AlignInput {
        video_start_unix_s: start_s,
        video_start_uncertainty_s: 0.5,
        frames_pts_s: &frames,
        motion_energy: Some(&motion),
        wheel: &log,
        sync: &[],
        clock_offset_s: None,
        corridor_length_m: Some(50.0),
        device_fps: Some(FPS),
    };
    let inputs = [
        AlignInput {
            clock_offset_s: Some(0.0),
            ..base.clone()
        },
        AlignInput {
            sync: &sync,
            ..base.clone()
        },
        base,
    ];
    for input in &inputs {
        for scale_to_length in [false, true] {
            let options = AlignOptions {
                scale_to_length,
                ..AlignOptions::default()
            };
            if let Ok(alignment) = align::align(input, &options) {
                check_finite(&alignment);
                let _ = prepared::to_stored(&alignment);
            }
        }
    }
});

fn check_finite(alignment: &Alignment) {
    for (name, value) in [
        ("offset_s", alignment.offset_s),
        ("drift_ppm", alignment.drift_ppm),
        ("confidence", alignment.confidence),
        ("scale", alignment.scale),
        ("offset_uncertainty_s", alignment.offset_uncertainty_s),
        ("measured_length_m", alignment.measured_length_m),
    ] {
        assert!(value.is_finite(), "{name} is {value}");
    }
    assert_eq!(alignment.frames.len(), FRAMES);
    for frame in &alignment.frames {
        assert!(frame.t_wheel_unix_s.is_finite(), "{frame:?}");
        assert!(frame.position_m.is_none_or(f64::is_finite), "{frame:?}");
        assert!(frame.uncertainty_m.is_none_or(f64::is_finite), "{frame:?}");
    }
}
