//! The source's RSM protocols end to end on a generated release of its shape: 6 corridors ×
//! 10 passes on two devices (5 each), short walks at a few frames per second so that the whole
//! release is about a thousand frames. Every protocol benchmark is exported with its computed
//! baselines, verified and scored; `stats rsm` summarises the same store.

use std::fs;
use std::path::{Path, PathBuf};

use curator_testdata::journey::{JourneySpec, corridor_wall_seed, write_journey_folder};
use serde_json::Value;

use crate::support::*;

const CORRIDORS: [&str; 6] = ["C1", "C2", "C3", "C4", "C5", "C6"];
const PASSES: u32 = 10;

fn corridor_length_m(k: usize) -> f64 {
    3.5 + 0.25 * k as f64
}

fn device(pass: u32) -> &'static str {
    if pass % 2 == 1 { "nexus4" } else { "glass" }
}

/// The store with the release `rsm-1.0.0` of 60 journeys.
fn release(dir: &Path) -> PathBuf {
    let store = dir.join("store");
    run_expecting(curator(&store).arg("init"), 0);
    let mut folders = Vec::new();
    for (k, corridor) in CORRIDORS.iter().enumerate() {
        for pass in 1..=PASSES {
            let spec = JourneySpec {
                seed: 500 + 20 * k as u64 + u64::from(pass),
                corridor: (*corridor).into(),
                pass,
                device: device(pass).into(),
                volunteer: format!("w{:02}", pass % 4 + 1),
                corridor_length_m: corridor_length_m(k),
                wall_seed: Some(corridor_wall_seed(corridor)),
                stops: 0,
                rest_before_s: 0.3,
                rest_after_s: 0.3,
                log_lead_s: 1.0,
                log_tail_s: 1.0,
                frame_rate_hz: Some(4.0),
                declare_clock_offset: true,
                ..JourneySpec::default()
            };
            let folder = dir.join("journeys").join(format!("{corridor}-P{pass:02}"));
            write_journey_folder(&folder, &spec).unwrap();
            folders.push(folder);
        }
    }
    run_expecting(
        curator(&store).args(["ingest", "journey"]).args(&folders),
        0,
    );
    let mut csv = String::from("corridor,length_m\n");
    for (k, corridor) in CORRIDORS.iter().enumerate() {
        csv.push_str(&format!("{corridor},{}\n", corridor_length_m(k)));
    }
    let corridors = dir.join("corridors.csv");
    fs::write(&corridors, csv).unwrap();
    run_expecting(
        curator(&store)
            .args(["ingest", "corridors"])
            .arg(&corridors),
        0,
    );
    run_expecting(curator(&store).args(["align", "all", "--json"]), 0);
    let pending = json_lines(&stdout(&run_expecting(
        curator(&store).args(["review", "list", "--state", "pending", "--json"]),
        0,
    )));
    let ids: Vec<String> = pending.iter().map(|c| c["id"].to_string()).collect();
    assert_eq!(ids.len(), 60);
    run_expecting(curator(&store).args(["review", "accept"]).args(&ids), 0);
    run_expecting(
        curator(&store).args([
            "release",
            "create",
            "--dataset",
            "rsm",
            "--version",
            "1.0.0",
            "--notes",
            "the source's shape",
        ]),
        0,
    );
    store
}

/// Exports `benchmark` with its baselines, checks it, and gives `benchmark.json` and the
/// computed entries by method.
fn export(store: &Path, dir: &Path, benchmark: &str) -> (PathBuf, Value, Value, Value) {
    let started = std::time::Instant::now();
    let out = dir.join("exports").join(benchmark);
    run_expecting(
        curator(store)
            .args(["export", "rsm-1.0.0", "--benchmark", benchmark])
            .args(["--seed", "3", "--with-baselines", "--json", "--out"])
            .arg(&out),
        0,
    );
    let verified = json_of(&run_expecting(
        curator(store).arg("verify").arg(&out).arg("--json"),
        0,
    ));
    assert!(
        verified["changed"].as_array().unwrap().is_empty(),
        "{verified}"
    );
    assert!(
        verified["missing"].as_array().unwrap().is_empty(),
        "{verified}"
    );
    let description = read_json(&out.join("benchmark.json"));
    let baselines = read_json(&out.join("baselines.json"));
    let computed = baselines["computed"].as_array().unwrap();
    let of = |method: &str| {
        computed
            .iter()
            .find(|c| c["method"] == method)
            .unwrap_or_else(|| panic!("{benchmark}: no {method} baseline in {baselines}"))["scores"]
            .clone()
    };
    let (random, appearance) = (of("random"), of("appearance"));
    assert_eq!(computed.len(), 2, "{benchmark}");
    eprintln!(
        "{benchmark} exported with baselines in {:.1} s",
        started.elapsed().as_secs_f64()
    );
    (out, description, random, appearance)
}

fn fold_names(description: &Value) -> Vec<String> {
    description["folds"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["name"].as_str().unwrap().to_owned())
        .collect()
}

#[test]
fn the_sources_rsm_protocols_export_verify_and_score_with_their_baselines() {
    let dir = tempfile::tempdir().unwrap();
    let started = std::time::Instant::now();
    let store = release(dir.path());
    eprintln!("released in {:.1} s", started.elapsed().as_secs_f64());

    // Every new benchmark is listed with its protocol.
    let listed = stdout(&run_expecting(curator(&store).arg("benchmarks"), 0));
    for (name, words) in [
        ("rsm-path-id", "correct-corridor rate"),
        ("rsm-cross-device", "single device type"),
        (
            "rsm-cross-device-folds",
            "no query comes from the database's device",
        ),
        ("rsm-db-size", "drawn with the seed"),
        ("short30-vf-vote", "majority vote"),
        ("short30-st-sg-ts3", "47 cm is curator's choice"),
        ("short30-vf-bf-ts2", "every 60°"),
    ] {
        let lines: Vec<&str> = listed.lines().collect();
        let at = lines
            .iter()
            .position(|line| line.starts_with(&format!("{name} (")))
            .unwrap_or_else(|| panic!("{name} not listed:\n{listed}"));
        let protocol = lines[at + 1];
        assert!(protocol.contains(words), "{name}: {protocol}");
    }

    // Path identification: the random baseline finds the corridor about one time in six, the
    // appearance baseline far more often.
    let (out, description, random, appearance) = export(&store, dir.path(), "rsm-path-id");
    assert_eq!(fold_names(&description).len(), PASSES as usize);
    let rate = |scores: &Value| {
        scores["path_identification"]["correct_corridor_rate"]
            .as_f64()
            .unwrap()
    };
    let (random_rate, appearance_rate) = (rate(&random), rate(&appearance));
    eprintln!("correct corridor: random {random_rate:.3}, appearance {appearance_rate:.3}");
    assert!(
        (random_rate - 1.0 / 6.0).abs() < 0.05,
        "random correct-corridor rate {random_rate}"
    );
    assert!(appearance_rate > 0.5, "appearance {appearance_rate}");
    let path = &appearance["path_identification"];
    assert_eq!(path["by_corridor"].as_object().unwrap().len(), 6);
    assert_eq!(
        path["by_device"]
            .as_object()
            .unwrap()
            .keys()
            .collect::<Vec<_>>(),
        ["glass", "nexus4"]
    );
    assert_eq!(
        path["position_when_right"]["queries"].as_u64().unwrap(),
        path["right"].as_u64().unwrap()
    );
    // A wrong corridor is a failure in the usual figures.
    let failures = appearance["pooled"]["failures"].as_u64().unwrap();
    let wrong = path["queries"].as_u64().unwrap() - path["right"].as_u64().unwrap();
    assert_eq!(failures, wrong);
    // `curator evaluate` scores a researcher's predictions the same way; a position alone
    // names no corridor and is refused.
    let predictions = dir.path().join("path-id.csv");
    run_expecting(
        curator(&store)
            .args(["baseline", "rsm-1.0.0", "--benchmark", "rsm-path-id"])
            .args(["--method", "appearance", "--json", "--predictions-out"])
            .arg(&predictions),
        0,
    );
    let evaluated = json_of(&run_expecting(
        curator(&store)
            .arg("evaluate")
            .arg(&out)
            .arg("--predictions")
            .arg(&predictions)
            .arg("--json"),
        0,
    ));
    assert_eq!(
        evaluated["path_identification"],
        appearance["path_identification"]
    );
    let text = stdout(&run_expecting(
        curator(&store)
            .arg("evaluate")
            .arg(&out)
            .arg("--predictions")
            .arg(&predictions),
        0,
    ));
    assert!(
        text.contains("path identification: correct corridor"),
        "{text}"
    );
    let positions = dir.path().join("positions.csv");
    fs::write(&positions, "record_id,position_m\nC1-P01/000003,1.0\n").unwrap();
    let refused = run_expecting(
        curator(&store)
            .arg("evaluate")
            .arg(&out)
            .arg("--predictions")
            .arg(&positions),
        1,
    );
    assert!(
        stderr(&refused).contains("matched_record_id"),
        "{}",
        stderr(&refused)
    );

    // Cross-device as the source ran it: one fold per corridor and pass, the database the
    // pass's device's other passes, results per query device and per database device.
    let (_, description, random, appearance) = export(&store, dir.path(), "rsm-cross-device");
    let folds = fold_names(&description);
    assert_eq!(folds.len(), 60);
    assert!(folds.contains(&"C3-P04-db-glass".to_owned()), "{folds:?}");
    let fold = description["folds"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["name"] == "C3-P04-db-glass")
        .unwrap();
    let query_rows = fold["rows"]["query"].as_u64().unwrap();
    let database_rows = fold["rows"]["database"].as_u64().unwrap();
    assert!(
        query_rows > database_rows,
        "6 passes queried, 4 in the database"
    );
    for scores in [&random, &appearance] {
        assert_eq!(
            scores["by_device"]
                .as_object()
                .unwrap()
                .keys()
                .collect::<Vec<_>>(),
            ["glass", "nexus4"]
        );
        assert_eq!(
            scores["by_database_device"]
                .as_object()
                .unwrap()
                .keys()
                .collect::<Vec<_>>(),
            ["glass", "nexus4"]
        );
    }
    let published = read_json(&dir.path().join("exports/rsm-cross-device/baselines.json"));
    assert_eq!(published["published"][0]["source"], "Table 11");
    assert!(
        appearance["pooled"]["mean_abs_error_m"].as_f64().unwrap()
            < random["pooled"]["mean_abs_error_m"].as_f64().unwrap()
    );

    // The device pairs it had before, under their own name, without published figures.
    let (_, description, _, _) = export(&store, dir.path(), "rsm-cross-device-folds");
    assert_eq!(fold_names(&description).len(), 12);
    let published = read_json(
        &dir.path()
            .join("exports/rsm-cross-device-folds/baselines.json"),
    );
    assert!(published["published"].as_array().unwrap().is_empty());
    assert!(published["note"].as_str().unwrap().contains("Table 11"));

    // Database size: per corridor, 1 to 9 passes drawn with the seed; figures per n.
    let (_, description, random, appearance) = export(&store, dir.path(), "rsm-db-size");
    assert_eq!(description["seed"], 3);
    assert_eq!(fold_names(&description).len(), 6 * 9);
    for scores in [&random, &appearance] {
        let by = scores["by_database_passes"].as_object().unwrap();
        assert_eq!(
            by.keys().collect::<Vec<_>>(),
            ["1", "2", "3", "4", "5", "6", "7", "8", "9"]
        );
    }
    let by = appearance["by_database_passes"].as_object().unwrap();
    assert!(by["1"]["queries"].as_u64().unwrap() > by["9"]["queries"].as_u64().unwrap());

    // The corridor summary of the same store, and the published table beside it.
    let text = stdout(&run_expecting(curator(&store).args(["stats", "rsm"]), 0));
    assert!(
        text.contains("all: 60 journeys (glass 30, nexus4 30)"),
        "{text}"
    );
    let json = json_of(&run_expecting(
        curator(&store).args(["stats", "rsm", "--json"]),
        0,
    ));
    let corridors = json["corridors"].as_array().unwrap();
    assert_eq!(corridors.len(), 6);
    for (k, c) in corridors.iter().enumerate() {
        assert_eq!(c["passes"], 10);
        assert_eq!(c["devices"]["glass"], 5);
        assert_eq!(c["surveyed_length_m"].as_f64(), Some(corridor_length_m(k)));
        let length = c["length_m"]["mean"].as_f64().unwrap();
        assert!((length - corridor_length_m(k)).abs() < 0.3, "{c}");
        assert!(c["frames"]["min"].as_f64().unwrap() > 5.0, "{c}");
        assert!(c["duration_s"]["mean"].as_f64().unwrap() > 2.0, "{c}");
    }
    assert!(json.get("published").is_none());
    let compared = stdout(&run_expecting(
        curator(&store).args(["stats", "rsm", "--compare-published"]),
        0,
    ));
    for expected in [
        "published: SPEC §3's corridor table",
        "C1           10      57.9   57.7   58.7      2157   1860   2338",
        "not available in SPEC: devices per corridor, duration",
    ] {
        assert!(
            compared.contains(expected),
            "{expected:?} not in:\n{compared}"
        );
    }
    let json = json_of(&run_expecting(
        curator(&store).args(["stats", "rsm", "--json", "--compare-published"]),
        0,
    ));
    assert_eq!(json["published"]["corridors"][1]["length_m"][0], 31.0);
}
