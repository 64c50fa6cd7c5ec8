//! Evaluation and reference baselines end to end: generated RSM passes of one corridor (one
//! wall, as real passes share theirs) and a generated SHORT-like set, released, exported, run
//! through `curator baseline` and `curator evaluate`; baselines attached to exports.

use std::fs;
use std::path::{Path, PathBuf};

use curator_testdata::journey::{JourneySpec, corridor_wall_seed, write_journey_folder};
use image::{Rgb, RgbImage};
use serde_json::Value;

use crate::support::*;

const CORRIDOR_M: f64 = 10.0;

fn accept_everything(store: &Path) {
    let pending = json_lines(&stdout(&run_expecting(
        curator(store).args(["review", "list", "--state", "pending", "--json"]),
        0,
    )));
    let ids: Vec<String> = pending.iter().map(|c| c["id"].to_string()).collect();
    run_expecting(curator(store).args(["review", "accept"]).args(&ids), 0);
}

/// A store with three passes of one 10 m corridor, aligned, accepted and released as rsm-1.0.0.
fn rsm_release(dir: &Path) -> PathBuf {
    let store = dir.join("store");
    run_expecting(curator(&store).arg("init"), 0);
    let mut folders = Vec::new();
    for pass in 1..=3u32 {
        let spec = JourneySpec {
            seed: 70 + u64::from(pass),
            corridor: "C4".into(),
            pass,
            device: if pass == 2 { "glass" } else { "nexus4" }.into(),
            corridor_length_m: CORRIDOR_M,
            wall_seed: Some(corridor_wall_seed("C4")),
            ..JourneySpec::default()
        };
        let folder = dir.join(format!("C4-P{pass:02}"));
        write_journey_folder(&folder, &spec).unwrap();
        folders.push(folder);
    }
    run_expecting(
        curator(&store).args(["ingest", "journey"]).args(&folders),
        0,
    );
    let corridors = dir.join("corridors.csv");
    fs::write(&corridors, format!("corridor,length_m\nC4,{CORRIDOR_M}\n")).unwrap();
    run_expecting(
        curator(&store)
            .args(["ingest", "corridors"])
            .arg(&corridors),
        0,
    );
    run_expecting(curator(&store).args(["align", "all", "--json"]), 0);
    accept_everything(&store);
    run_expecting(
        curator(&store).args([
            "release",
            "create",
            "--dataset",
            "rsm",
            "--version",
            "1.0.0",
            "--notes",
            "t",
        ]),
        0,
    );
    store
}

fn pooled(scores: &Value) -> &Value {
    &scores["scores"]["pooled"]
}

#[test]
fn rsm_appearance_baseline_localises_and_random_does_not() {
    let dir = tempfile::tempdir().unwrap();
    let store = rsm_release(dir.path());
    let predictions = dir.path().join("appearance.csv");
    let appearance = json_of(&run_expecting(
        curator(&store)
            .args([
                "baseline",
                "rsm-1.0.0",
                "--benchmark",
                "rsm-loo",
                "--method",
                "appearance",
                "--json",
                "--predictions-out",
            ])
            .arg(&predictions),
        0,
    ));
    let random = json_of(&run_expecting(
        curator(&store).args([
            "baseline",
            "rsm-1.0.0",
            "--benchmark",
            "rsm-loo",
            "--method",
            "random",
            "--json",
        ]),
        0,
    ));
    let median = pooled(&appearance)["median_abs_error_m"].as_f64().unwrap();
    let random_mean = pooled(&random)["mean_abs_error_m"].as_f64().unwrap();
    eprintln!("appearance median {median:.3} m; random mean {random_mean:.3} m");
    assert!(median < 2.0, "appearance median |ε| {median} m");
    assert!(
        random_mean > CORRIDOR_M / 4.0,
        "random mean |ε| {random_mean} m"
    );
    assert!(
        pooled(&appearance)["auc"].as_f64().unwrap() > pooled(&random)["auc"].as_f64().unwrap()
    );
    assert_eq!(appearance["method"], "appearance");
    assert!(appearance["parameters"].is_object());
    assert_eq!(appearance["release"], "rsm-1.0.0");
    let folds = appearance["scores"]["folds"].as_object().unwrap();
    assert_eq!(folds.len(), 3, "{folds:?}");

    // The baseline's predictions scored by `curator evaluate` on a researcher's export give
    // the same figures.
    let out = dir.path().join("export");
    run_expecting(
        curator(&store)
            .args(["export", "rsm-1.0.0", "--benchmark", "rsm-loo", "--out"])
            .arg(&out),
        0,
    );
    let evaluated = json_of(&run_expecting(
        curator(&store)
            .arg("evaluate")
            .arg(&out)
            .arg("--predictions")
            .arg(&predictions)
            .args(["--json", "--picture"])
            .arg(dir.path().join("pictures")),
        0,
    ));
    assert_eq!(evaluated["pooled"], *pooled(&appearance));
    assert!(dir.path().join("pictures/cdf.svg").is_file());
    // Per query device: passes 1 and 3 were filmed on a nexus4, pass 2 on glass.
    let by_device = evaluated["by_device"].as_object().unwrap();
    assert_eq!(by_device.keys().collect::<Vec<_>>(), ["glass", "nexus4"]);
    let per_device: u64 = by_device
        .values()
        .map(|s| s["queries"].as_u64().unwrap())
        .sum();
    assert_eq!(per_device, evaluated["pooled"]["queries"].as_u64().unwrap());
    // Beside the per-query std, the std of the mean over bootstrap runs (far smaller) and the
    // runs' average of every CDF point.
    let bootstrap = &evaluated["pooled"]["bootstrap"];
    let std_of_mean = bootstrap["mean_abs_error_std_m"].as_f64().unwrap();
    let per_query = evaluated["pooled"]["std_abs_error_m"].as_f64().unwrap();
    assert!(
        std_of_mean > 0.0 && std_of_mean < per_query / 10.0,
        "{std_of_mean} vs {per_query}"
    );
    let averages = bootstrap["cdf_average"].as_array().unwrap();
    assert_eq!(averages.len(), 10);
    for (k, average) in averages.iter().enumerate() {
        let [min, max] = [1, 2].map(|i| bootstrap["cdf"][k][i].as_f64().unwrap());
        let average = average[1].as_f64().unwrap();
        assert!(min <= average && average <= max, "{min} {average} {max}");
    }
    assert_eq!(evaluated["selective"], false);
    assert!(evaluated["pooled"]["risk_coverage"].is_null());

    selective_rsm_predictions(&store, &out, &predictions, dir.path());
    // The export lists both stored baselines under `computed`, beside the published ones.
    let baselines: Value = read_json(&out.join("baselines.json"));
    let methods: Vec<&str> = baselines["computed"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["method"].as_str().unwrap())
        .collect();
    assert_eq!(methods, ["appearance", "random"]);
    assert!(!baselines["published"].as_array().unwrap().is_empty());

    // A query left out is a failure, counted and never dropped.
    let text = fs::read_to_string(&predictions).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let fewer = dir.path().join("fewer.csv");
    fs::write(&fewer, format!("{}\n", lines[..lines.len() - 5].join("\n"))).unwrap();
    let scored = json_of(&run_expecting(
        curator(&store)
            .arg("evaluate")
            .arg(&out)
            .arg("--predictions")
            .arg(&fewer)
            .arg("--json"),
        0,
    ));
    assert_eq!(scored["pooled"]["failures"], 5);
    assert_eq!(scored["pooled"]["queries"], pooled(&appearance)["queries"]);
    // A prediction for a record that is not a query of the benchmark is an error.
    let stray = dir.path().join("stray.csv");
    fs::write(&stray, "record_id,position_m\nC9-P01/000001,3.0\n").unwrap();
    let refused = run_expecting(
        curator(&store)
            .arg("evaluate")
            .arg(&out)
            .arg("--predictions")
            .arg(&stray),
        1,
    );
    assert!(
        stderr(&refused).contains("line 2") && stderr(&refused).contains("C9-P01/000001"),
        "{}",
        stderr(&refused)
    );
}

/// The appearance predictions again with abstentions and confidences, in a CRLF file with a
/// blank line: scored with risk–coverage, abstentions counted as failures; a bad confidence
/// refused with its file and line.
fn selective_rsm_predictions(store: &Path, export: &Path, predictions: &Path, dir: &Path) {
    let text = fs::read_to_string(predictions).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    assert_eq!(header, "fold,record_id,matched_record_id");
    let mut out = vec![format!("{header},confidence,abstain"), String::new()];
    let mut abstained = 0;
    for (i, line) in lines.enumerate() {
        if i % 7 == 0 {
            let (fold_and_record, _) = line.rsplit_once(',').unwrap();
            out.push(format!("{fold_and_record},,,1"));
            abstained += 1;
        } else {
            out.push(format!("{line},{},0", (i % 5) as f64 / 4.0));
        }
    }
    let selective = dir.join("selective.csv");
    fs::write(&selective, out.join("\r\n") + "\r\n").unwrap();
    let evaluate = |predictions: &Path, json: bool| {
        let mut command = curator(store);
        command
            .arg("evaluate")
            .arg(export)
            .arg("--predictions")
            .arg(predictions)
            .args(["--bootstrap", "50,500"]);
        if json {
            command.arg("--json");
        }
        command
    };
    let scored = json_of(&run_expecting(&mut evaluate(&selective, true), 0));
    assert_eq!(scored["selective"], true);
    assert_eq!(scored["abstentions"], abstained);
    let pooled = &scored["pooled"];
    assert_eq!(pooled["failures"], abstained);
    let queries = pooled["queries"].as_u64().unwrap();
    let rc = &pooled["risk_coverage"];
    assert_eq!(rc["abstained"], abstained);
    assert_eq!(rc["without_prediction"], 0);
    let max_coverage = rc["max_coverage"].as_f64().unwrap();
    assert!((max_coverage - (queries - abstained) as f64 / queries as f64).abs() < 1e-12);
    // Five distinct confidences: five steps, the last at the largest coverage.
    let points = rc["points"].as_array().unwrap();
    assert_eq!(points.len(), 5, "{points:?}");
    assert_eq!(points[4]["coverage"], rc["max_coverage"]);
    assert!(rc["aurc"].as_f64().unwrap() > 0.0);
    assert!(rc["at_80"]["coverage"].as_f64().unwrap() >= 0.8);
    // 1 in 7 abstained: 90 % coverage is out of reach.
    assert!(rc["at_90"].is_null());
    for result in scored["by_device"].as_object().unwrap().values() {
        assert!(result["risk_coverage"].is_object());
    }

    let human = stdout(&run_expecting(&mut evaluate(&selective, false), 0));
    for expected in [
        "risk–coverage (risk: mean |ε| of the accepted queries, metres)",
        "AURC",
        "at 90 % coverage: not reached",
        "at 80 % coverage: risk",
        "std of the mean |ε| over the bootstrap runs",
        "P average",
        "device glass",
        "abstentions: counted as failures",
    ] {
        assert!(human.contains(expected), "{expected:?} not in:\n{human}");
    }

    let bad = dir.join("bad.csv");
    let mut lines: Vec<&str> = out.iter().map(String::as_str).collect();
    let broken = lines[3].replace(",0.25,0", ",high,0");
    lines[3] = &broken;
    fs::write(&bad, lines.join("\r\n")).unwrap();
    let refused = run_expecting(&mut evaluate(&bad, true), 1);
    let message = stderr(&refused);
    assert!(
        message.contains("bad.csv:4")
            && message.contains("confidence")
            && message.contains("\"high\""),
        "{message}"
    );
}

/// A phone-like photo of product `n`: one of its views' objects cut out by its mask, scaled,
/// on a table of its own colour, in a larger frame: the same product, another picture.
fn query_photo(n: u32, k: u32) -> Vec<u8> {
    use curator_testdata::{View, model_view_jpeg, model_view_mask_png};
    let view = View {
        product: n,
        elevation: 1 + k % 3,
        rotation: (5 * k + 1) % 12,
    };
    let picture = image::load_from_memory(&model_view_jpeg(view, 396, 260))
        .unwrap()
        .to_rgb8();
    let mask = image::load_from_memory(&model_view_mask_png(view, 396, 260))
        .unwrap()
        .to_luma8();
    let (w, h) = (640u32, 480u32);
    let table = [
        150 + (k * 23 % 60) as u8,
        140 + (k * 11 % 50) as u8,
        120 + (k * 7 % 40) as u8,
    ];
    let mut photo = RgbImage::from_pixel(w, h, Rgb(table));
    let (ox, oy) = (60 + (k * 37 % 120), 70 + (k * 29 % 100));
    for (x, y, p) in picture.enumerate_pixels() {
        if mask.get_pixel(x, y)[0] > 127 && ox + x < w && oy + y < h {
            photo.put_pixel(ox + x, oy + y, *p);
        }
    }
    let mut bytes = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 88)
        .encode_image(&photo)
        .unwrap();
    bytes
}

#[test]
fn short_appearance_baseline_beats_random() {
    let dir = tempfile::tempdir().unwrap();
    let products: Vec<u32> = (1..=6).collect();
    let store = store_with_products(dir.path(), &products);
    let models = dir.path().join("models");
    curator_testdata::write_model_tree(&models, &products, 99, 65).unwrap();
    run_expecting(curator(&store).args(["ingest", "models"]).arg(&models), 0);
    let queries = dir.path().join("queries");
    for (v, volunteer) in ["v01", "v02"].iter().enumerate() {
        for &n in &products {
            let folder = queries
                .join(volunteer)
                .join("sighted")
                .join(format!("prd{n:03}"));
            fs::create_dir_all(&folder).unwrap();
            for k in 0..5u32 {
                let k = k + 5 * v as u32;
                fs::write(folder.join(format!("IMG_{n}{k:02}.jpg")), query_photo(n, k)).unwrap();
            }
        }
        fs::write(
            queries.join(volunteer).join("volunteer.toml"),
            format!("consent = \"c1\"\nphone_make = \"Acme\"\nphone_model = \"Phone {v}\"\n"),
        )
        .unwrap();
    }
    run_expecting(curator(&store).args(["ingest", "queries"]).arg(&queries), 0);
    accept_everything(&store);
    run_expecting(
        curator(&store).args([
            "release",
            "create",
            "--dataset",
            "short",
            "--version",
            "1.0.0",
            "--notes",
            "t",
            "--view-size",
            "99x65",
        ]),
        0,
    );
    let map = |method: &str| -> f64 {
        let result = json_of(&run_expecting(
            curator(&store).args([
                "baseline",
                "short-1.0.0",
                "--benchmark",
                "short30-st-sg",
                "--method",
                method,
                "--json",
            ]),
            0,
        ));
        pooled(&result)["map"].as_f64().unwrap()
    };
    let (appearance, random) = (map("appearance"), map("random"));
    // Both AP rules, top-1 recall and the per-device results are in every SHORT result.
    let result = json_of(&run_expecting(
        curator(&store).args([
            "baseline",
            "short-1.0.0",
            "--benchmark",
            "short30-st-sg",
            "--method",
            "appearance",
            "--json",
        ]),
        0,
    ));
    let scores = pooled(&result);
    assert_eq!(scores["voc2010"]["rule"], "voc2010");
    assert_eq!(scores["voc2010"]["map"], scores["map"]);
    assert_eq!(scores["voc07"]["rule"], "voc07");
    assert!(scores["voc07"]["map"].as_f64().unwrap() > 0.0);
    assert_eq!(
        scores["top1_recall"].as_object().unwrap().len(),
        products.len()
    );
    assert!(scores["top1_recall_mean"].as_f64().is_some());
    let by_device = result["scores"]["by_device"].as_object().unwrap();
    assert_eq!(
        by_device.keys().collect::<Vec<_>>(),
        ["acme-phone-0", "acme-phone-1"]
    );
    for device in by_device.values() {
        assert_eq!(device["queries"], 30);
        assert!(device["voc07"]["map"].is_number());
    }
    let human = stdout(&run_expecting(
        curator(&store).args([
            "baseline",
            "short-1.0.0",
            "--benchmark",
            "short30-st-sg",
            "--method",
            "appearance",
        ]),
        0,
    ));
    for expected in [
        "mAP 10+",
        "mAP 07",
        "mAP 07: VOC 2007, 11 points",
        "recall: top-1 recall",
        "device acme-phone-1",
        "per product, pooled (%)",
    ] {
        assert!(human.contains(expected), "{expected:?} not in:\n{human}");
    }
    assert!(!human.contains("risk–coverage"), "{human}");
    eprintln!("mAP appearance {appearance:.3}, random {random:.3}");
    assert!(
        appearance > random + 0.3,
        "appearance {appearance} vs random {random}"
    );

    // --with-baselines on a fresh export reuses the stored scores.
    let out = dir.path().join("export");
    run_expecting(
        curator(&store)
            .args([
                "export",
                "short-1.0.0",
                "--benchmark",
                "short30-st-sg",
                "--with-baselines",
                "--out",
            ])
            .arg(&out),
        0,
    );
    let baselines: Value = read_json(&out.join("baselines.json"));
    let computed = baselines["computed"].as_array().unwrap();
    assert_eq!(computed.len(), 2);
    assert!(
        computed
            .iter()
            .all(|c| c["release_date"].is_string() && c["tool_version"].is_string())
    );
    let again = dir.path().join("export-again");
    run_expecting(
        curator(&store)
            .args([
                "export",
                "short-1.0.0",
                "--benchmark",
                "short30-st-sg",
                "--out",
            ])
            .arg(&again),
        0,
    );
    assert_eq!(
        fs::read(out.join("baselines.json")).unwrap(),
        fs::read(again.join("baselines.json")).unwrap()
    );
}
