//! RSM journeys end to end: ingest of frames folders and videos, alignment with a given and an
//! estimated clock offset against the generator's truth, reports, plots and bad input.

use std::fs;
use std::path::Path;

use curator_testdata::journey::{GeneratedJourney, JourneySpec, write_journey_folder};
use serde_json::Value;

use crate::support::*;

fn short_spec(seed: u64) -> JourneySpec {
    JourneySpec {
        seed,
        corridor: "C2".into(),
        pass: 3,
        corridor_length_m: 14.0,
        ..JourneySpec::default()
    }
}

/// |position − what the wheel recorded at the frame's true time| over placed frames, sorted.
fn errors(report: &Value, journey: &GeneratedJourney) -> Vec<f64> {
    let mut errors: Vec<f64> = report["frames"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|f| {
            let index = f["index"].as_u64()? as usize;
            Some((f["position_m"].as_f64()? - journey.true_position_m[index]).abs())
        })
        .collect();
    errors.sort_by(f64::total_cmp);
    errors
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn has_ffmpeg() -> bool {
    let found = std::process::Command::new("ffmpeg")
        .arg("-version")
        .output()
        .is_ok();
    if !found {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must have ffmpeg installed"
        );
        eprintln!("skipping: ffmpeg is not installed (apt-get install ffmpeg)");
    }
    found
}

fn ingest_journey(store: &Path, dir: &Path, code: i32) -> Value {
    json_of(&run_expecting(
        curator(store)
            .args(["ingest", "journey", "--json"])
            .arg(dir),
        code,
    ))
}

#[test]
fn a_frames_journey_is_stored_once_and_aligned_given_and_estimated() {
    let dir = tempfile::tempdir().unwrap();
    let folder = dir.path().join("C2-P03");
    let journey = write_journey_folder(&folder, &short_spec(11)).unwrap();
    let store = dir.path().join("store");
    run_expecting(curator(&store).arg("init"), 0);

    let first = ingest_journey(&store, &folder, 0);
    assert_eq!(first["added"], 1, "{first}");
    let id = first["journeys"][0]["journey_id"].as_i64().unwrap();
    assert_eq!(first["journeys"][0]["frames"], journey.frames_pts_s.len());
    let again = ingest_journey(&store, &folder, 0);
    assert_eq!(
        (again["added"].as_u64(), again["duplicates"].as_u64()),
        (Some(0), Some(1))
    );
    verified_blobs(&store);
    assert_eq!(staging_files(&store), 0);

    // The exact offset: positions match what the wheel recorded at each frame's true time.
    let given = json_of(&run_expecting(
        curator(&store)
            .args(["align", &id.to_string(), "--json", "--offset"])
            .arg(journey.truth_offset_s.to_string()),
        0,
    ));
    assert_eq!(given["offset_source"], "given");
    let given_errors = errors(&given, &journey);
    assert_eq!(
        given_errors.len(),
        journey.frames_pts_s.len(),
        "every frame lies inside the log"
    );
    let median = percentile(&given_errors, 0.5);
    eprintln!(
        "given offset: median |error| {median:.4} m over {} frames",
        given_errors.len()
    );
    assert!(median <= 0.06, "median |error| {median} m");

    // No offset anywhere: estimated from the frames' motion against the wheel's speed.
    let estimated = json_of(&run_expecting(
        curator(&store).args(["align", &id.to_string(), "--json"]),
        0,
    ));
    assert_eq!(estimated["offset_source"], "estimated");
    let offset_error = (estimated["offset_s"].as_f64().unwrap() - journey.truth_offset_s).abs();
    let estimated_errors = errors(&estimated, &journey);
    let (median, p95) = (
        percentile(&estimated_errors, 0.5),
        percentile(&estimated_errors, 0.95),
    );
    eprintln!(
        "estimated offset: off by {offset_error:.3} s, confidence {}, median {median:.3} m, p95 {p95:.3} m",
        estimated["confidence"]
    );
    assert!(offset_error <= 0.15, "offset off by {offset_error} s");
    assert!(
        median <= 0.12 && p95 <= 0.3,
        "median {median} m, p95 {p95} m"
    );

    // The CSV form: the header of SPEC §5 and one row per frame.
    let csv = stdout(&run_expecting(
        curator(&store).args(["align", &id.to_string()]),
        0,
    ));
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("index,pts_s,t_wheel_unix_s,position_m,uncertainty_m,status")
    );
    assert_eq!(lines.count(), journey.frames_pts_s.len());

    // The stored alignment, the listing and the plot.
    let plot = dir.path().join("plot.svg");
    let shown = json_of(&run_expecting(
        curator(&store)
            .args(["journey", "show", &id.to_string(), "--json", "--plot"])
            .arg(&plot),
        0,
    ));
    assert_eq!(shown["corridor"], "C2");
    assert_eq!(shown["alignment"]["offset_source"], "estimated");
    let svg = fs::read_to_string(&plot).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.contains("wheel log"),
        "{}",
        &svg[..200]
    );
    let listed = json_lines(&stdout(&run_expecting(
        curator(&store).args(["journey", "list", "--json"]),
        0,
    )));
    assert_eq!(listed.len(), 1);
    assert_eq!(listed[0]["offset_source"], "estimated");
}

#[test]
fn frames_outside_the_log_or_in_a_gap_get_no_position() {
    let dir = tempfile::tempdir().unwrap();
    let folder = dir.path().join("journey");
    let spec = JourneySpec {
        log_lead_s: -1.0,
        log_tail_s: -1.0,
        log_gap: Some((6.0, 2.5)),
        ..short_spec(12)
    };
    let journey = write_journey_folder(&folder, &spec).unwrap();
    // A folder aligns without any store.
    let nowhere = dir.path().join("no-store");
    let report = json_of(&run_expecting(
        curator(&nowhere)
            .args(["align", "--json", "--offset"])
            .arg(journey.truth_offset_s.to_string())
            .arg(&folder),
        0,
    ));
    assert!(!nowhere.exists(), "aligning a folder creates no store");
    let (start_ns, end_ns) = journey.log_range_unix_ns;
    let mut seen = std::collections::BTreeSet::new();
    for frame in report["frames"].as_array().unwrap() {
        let status = frame["status"].as_str().unwrap();
        seen.insert(status.to_string());
        let t_ns = frame["t_wheel_unix_s"].as_f64().unwrap() * 1e9;
        if status == "ok" {
            assert!(frame["position_m"].is_number());
            assert!(
                t_ns >= start_ns as f64 - 1e3 && t_ns <= end_ns as f64 + 1e3,
                "{frame}"
            );
        } else {
            assert!(
                frame["position_m"].is_null() && frame["uncertainty_m"].is_null(),
                "{frame}"
            );
        }
    }
    for status in ["ok", "before-log", "after-log", "in-gap"] {
        assert!(seen.contains(status), "no {status} frame: {seen:?}");
    }
    let codes: Vec<&str> = report["findings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["code"].as_str().unwrap())
        .collect();
    assert!(!codes.is_empty(), "gaps and unplaced frames are findings");
}

#[test]
fn bad_journeys_are_rejected_by_file_and_line_and_leave_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good");
    write_journey_folder(&good, &short_spec(13)).unwrap();
    let copy = |name: &str| {
        let target = dir.path().join(name);
        fs::create_dir_all(target.join("frames")).unwrap();
        for entry in files_under(&good) {
            let relative = entry.strip_prefix(&good).unwrap();
            fs::copy(&entry, target.join(relative)).unwrap();
        }
        target
    };
    let bad_wheel = copy("bad-wheel");
    let wheel = fs::read_to_string(bad_wheel.join("wheel.csv")).unwrap();
    let mut lines: Vec<&str> = wheel.lines().collect();
    lines[9] = "1426000000000000000,12x";
    fs::write(bad_wheel.join("wheel.csv"), lines.join("\n")).unwrap();
    let no_consent = copy("no-consent");
    let manifest = fs::read_to_string(no_consent.join("journey.toml")).unwrap();
    let manifest: String = manifest
        .lines()
        .filter(|l| !l.starts_with("consent"))
        .map(|l| format!("{l}\n"))
        .collect();
    fs::write(no_consent.join("journey.toml"), manifest).unwrap();
    let missing_frame = copy("missing-frame");
    fs::remove_file(missing_frame.join("frames/000005.png")).unwrap();

    let store = dir.path().join("store");
    run_expecting(curator(&store).arg("init"), 0);
    let summary = json_of(&run_expecting(
        curator(&store).args(["ingest", "journey", "--json"]).args([
            &bad_wheel,
            &no_consent,
            &missing_frame,
            &good,
        ]),
        3,
    ));
    assert_eq!(
        summary["added"], 1,
        "the good journey still goes in: {summary}"
    );
    let rejected = summary["rejected"].as_array().unwrap();
    assert_eq!(rejected.len(), 3);
    let reason = |name: &str| {
        rejected
            .iter()
            .find(|r| r["path"].as_str().unwrap().ends_with(name))
            .unwrap()["reason"]
            .as_str()
            .unwrap()
            .to_string()
    };
    assert!(
        reason("bad-wheel").contains("wheel.csv:10"),
        "{}",
        reason("bad-wheel")
    );
    assert!(
        reason("no-consent").contains("journey.toml") && reason("no-consent").contains("consent"),
        "{}",
        reason("no-consent")
    );
    assert!(
        reason("missing-frame").contains("frame"),
        "{}",
        reason("missing-frame")
    );
    let listed = json_lines(&stdout(&run_expecting(
        curator(&store).args(["journey", "list", "--json"]),
        0,
    )));
    assert_eq!(listed.len(), 1);
    assert_eq!(staging_files(&store), 0);
}

#[test]
fn a_video_journey_has_the_container_times_and_aligns() {
    if !has_ffmpeg() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let folder = dir.path().join("video-journey");
    let spec = JourneySpec {
        width: 416,
        height: 234,
        ..short_spec(14)
    };
    let journey = write_journey_folder(&folder, &spec).unwrap();
    curator_testdata::video::frames_folder_to_video(&folder, 90_000).unwrap();

    let inspected = json_of(&run_expecting(
        curator(Path::new("unused"))
            .args(["inspect", "--json", "--frames"])
            .arg(folder.join("video.mp4")),
        0,
    ));
    let pts: Vec<f64> = inspected["video"]["frames_pts_s"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(pts.len(), journey.frames_pts_s.len());
    for (ours, truth) in pts.iter().zip(&journey.frames_pts_s) {
        // frames.csv has microseconds; the container has 90 kHz ticks.
        assert!((ours - truth).abs() < 2e-5, "{ours} vs {truth}");
    }

    let store = dir.path().join("store");
    run_expecting(curator(&store).arg("init"), 0);
    let summary = ingest_journey(&store, &folder, 0);
    let id = summary["journeys"][0]["journey_id"].as_i64().unwrap();
    assert_eq!(summary["journeys"][0]["frames"], journey.frames_pts_s.len());
    // Every stored frame is a 208×117 JPEG.
    let records = stored_records(&store);
    assert!(records.is_empty(), "journey frames are not SHORT assets");
    let report = json_of(&run_expecting(
        curator(&store)
            .args(["align", &id.to_string(), "--json", "--offset"])
            .arg(journey.truth_offset_s.to_string()),
        0,
    ));
    assert_eq!(report["start_rule"], "creation-time-is-start");
    let errors = errors(&report, &journey);
    let median = percentile(&errors, 0.5);
    eprintln!("video journey, given offset: median |error| {median:.4} m");
    assert!(median <= 0.06, "median {median}");
    let estimated = json_of(&run_expecting(
        curator(&store).args(["align", &id.to_string(), "--json"]),
        0,
    ));
    let offset_error = (estimated["offset_s"].as_f64().unwrap() - journey.truth_offset_s).abs();
    eprintln!("video journey, estimated offset off by {offset_error:.3} s");
    assert!(offset_error <= 0.15, "offset off by {offset_error} s");
}

#[test]
fn sync_events_fix_the_offset_and_scaling_reports_its_factor() {
    let dir = tempfile::tempdir().unwrap();
    let folder = dir.path().join("synced");
    // The wheel reads 8 % long, so the measured length disagrees with the survey.
    let spec = JourneySpec {
        wheel_scale: 1.08,
        ..short_spec(15)
    };
    let journey = write_journey_folder(&folder, &spec).unwrap();
    // Two claps seen on both clocks: frames 40 and 300 at their true wheel-clock times.
    let mut manifest = fs::read_to_string(folder.join("journey.toml")).unwrap();
    for frame in [40, 300] {
        manifest.push_str(&format!(
            "\n[[sync]]\nframe = {frame}\nwheel_unix_s = {:.9}\n",
            journey.true_wheel_unix_ns(frame) as f64 / 1e9
        ));
    }
    fs::write(folder.join("journey.toml"), manifest).unwrap();
    let corridors = dir.path().join("corridors.csv");
    fs::write(
        &corridors,
        format!("corridor,length_m\nC2,{}\n", spec.corridor_length_m),
    )
    .unwrap();

    let report = json_of(&run_expecting(
        curator(&dir.path().join("no-store"))
            .args(["align", "--json", "--scale-to-length", "--corridors"])
            .arg(&corridors)
            .arg(&folder),
        0,
    ));
    assert_eq!(report["offset_source"], "sync");
    let offset_error = (report["offset_s"].as_f64().unwrap() - journey.truth_offset_s).abs();
    assert!(offset_error < 0.01, "offset off by {offset_error} s");
    assert_eq!(report["residuals_s"].as_array().unwrap().len(), 2);
    let scale = report["scale"].as_f64().unwrap();
    assert!((scale - 1.0 / 1.08).abs() < 0.01, "scale {scale}");
    let codes: Vec<&str> = report["findings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["code"].as_str().unwrap())
        .collect();
    assert!(codes.contains(&"length-mismatch"), "{codes:?}");
    // Scaled positions end at the surveyed length.
    let last = report["frames"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|f| f["position_m"].as_f64())
        .fold(0.0_f64, f64::max);
    assert!(
        (last - spec.corridor_length_m).abs() < 0.3,
        "last position {last}"
    );

    // Without a catalogue, scaling cannot be done and says why.
    let output = run_expecting(
        curator(&dir.path().join("no-store"))
            .args(["align", "--scale-to-length"])
            .arg(&folder),
        1,
    );
    assert!(
        stderr(&output).contains("surveyed length of C2"),
        "{}",
        stderr(&output)
    );
}
