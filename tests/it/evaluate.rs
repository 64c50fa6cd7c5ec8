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
