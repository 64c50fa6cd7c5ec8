//! Review, releases, benchmark exports, privacy stripping and release diffs, on one generated
//! store holding both datasets: generated model views and journeys, and real phone photos and
//! videos from the third-party fixtures as queries. One volunteer's queries and one journey are
//! rejected; another volunteer and another journey have no recorded consent.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use curator_testdata::journey::{JourneySpec, write_journey_folder};
use serde_json::Value;

use crate::support::*;

struct World {
    _dir: tempfile::TempDir,
    root: PathBuf,
    store: PathBuf,
    queries: PathBuf,
    /// Record ids of queries that must never be released (rejected or unconsented).
    excluded_queries: BTreeSet<String>,
    /// Journey record ids that must never be released.
    excluded_journeys: BTreeSet<String>,
    /// The stored journey id of each journey record id.
    journey_ids: BTreeMap<String, i64>,
}

/// Query files: (volunteer, session, product, fixture path under third-party/).
const QUERIES: &[(&str, &str, &str, &str)] = &[
    (
        "v01",
        "sighted",
        "prd001",
        "ianare-exif-samples/jpg/gps/DSCN0010.jpg",
    ),
    (
        "v01",
        "sighted",
        "prd001",
        "image-rs-jpeg-decoder/benches/tower.jpg",
    ),
    (
        "v01",
        "blindfolded",
        "prd002",
        "drewnoakes-metadata-extractor-images/mp4/with-gps.mp4",
    ),
    (
        "v02",
        "sighted",
        "prd002",
        "ianare-exif-samples/jpg/mobile/HMD_Nokia_8.3_5G.jpg",
    ),
    (
        "v02",
        "blindfolded",
        "prd003",
        "ianare-exif-samples/jpg/tests/67-0_length_string.jpg",
    ),
    (
        "v02",
        "sighted",
        "prd003",
        "drewnoakes-metadata-extractor-images/mov/with-gps.mov",
    ),
    (
        "v05",
        "sighted",
        "prd001",
        "drewnoakes-metadata-extractor-images/jpg/HTC_Desire.jpg",
    ),
    (
        "v05",
        "blindfolded",
        "prd001",
        "drewnoakes-metadata-extractor-images/jpg/Nokia_3110c.jpg",
    ),
    // No consent recorded for v03; v04's queries are rejected.
    (
        "v03",
        "sighted",
        "prd001",
        "ianare-exif-samples/jpg/tests/87_OSError.jpg",
    ),
    (
        "v04",
        "sighted",
        "prd002",
        "ianare-exif-samples/jpg/Canon_40D.jpg",
    ),
];

/// Journeys: (corridor, pass, device). C2 pass 3 is rejected. (A journey cannot lack consent:
/// its manifest must name the consent form, or ingest refuses it.)
const JOURNEYS: &[(&str, u32, &str)] = &[
    ("C1", 1, "nexus4"),
    ("C1", 2, "glass"),
    ("C1", 3, "nexus4"),
    ("C2", 1, "glass"),
    ("C2", 2, "nexus4"),
    ("C2", 3, "glass"),
];

fn file_name(fixture: &str) -> &str {
    fixture.rsplit('/').next().unwrap()
}

/// Tests that write to the shared store take this, as the store admits one writer at a time.
static WRITER: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn writing() -> std::sync::MutexGuard<'static, ()> {
    WRITER
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

fn world() -> &'static World {
    static WORLD: OnceLock<World> = OnceLock::new();
    WORLD.get_or_init(build_world)
}

fn build_world() -> World {
    assert!(
        has_tool("ffmpeg"),
        "release tests need ffmpeg for the VF queries"
    );
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().to_path_buf();
    let store = store_with_products(&root, &[1, 2, 3, 31, 32]);

    let models = root.join("models");
    curator_testdata::write_model_tree(&models, &[1, 2, 3, 31, 32], 99, 65).unwrap();
    run_expecting(curator(&store).args(["ingest", "models"]).arg(&models), 0);

    let queries = root.join("queries");
    for &(volunteer, session, product, fixture) in QUERIES {
        let folder = queries.join(volunteer).join(session).join(product);
        fs::create_dir_all(&folder).unwrap();
        fs::copy(fixtures().join(fixture), folder.join(file_name(fixture))).unwrap();
    }
    for volunteer in ["v01", "v02", "v04", "v05"] {
        fs::write(
            queries.join(volunteer).join("volunteer.toml"),
            "consent = \"short-consent-2014-v1\"\n",
        )
        .unwrap();
    }
    run_expecting(curator(&store).args(["ingest", "queries"]).arg(&queries), 0);

    let journeys = root.join("journeys");
    let mut dirs = Vec::new();
    for (k, &(corridor, pass, device)) in JOURNEYS.iter().enumerate() {
        let spec = JourneySpec {
            seed: 40 + k as u64,
            corridor: corridor.into(),
            pass,
            device: device.into(),
            volunteer: format!("w{:02}", k % 3 + 1),
            corridor_length_m: 6.0,
            ..JourneySpec::default()
        };
        let folder = journeys.join(format!("{corridor}-P{pass:02}"));
        write_journey_folder(&folder, &spec).unwrap();
        dirs.push(folder);
    }
    run_expecting(curator(&store).args(["ingest", "journey"]).args(&dirs), 0);
    let corridors = root.join("corridors.csv");
    fs::write(&corridors, "corridor,length_m\nC1,6.0\n").unwrap();
    run_expecting(
        curator(&store)
            .args(["ingest", "corridors"])
            .arg(&corridors),
        0,
    );
    run_expecting(curator(&store).args(["align", "all", "--json"]), 0);

    // Review: everything accepted but v04's queries and the journey C2 pass 3.
    let list = run_expecting(curator(&store).args(["review", "list", "--json"]), 0);
    let contributions = json_lines(&stdout(&list));
    let mut journey_ids = BTreeMap::new();
    for journey in json_lines(&stdout(&run_expecting(
        curator(&store).args(["journey", "list", "--json"]),
        0,
    ))) {
        let id = format!(
            "{}-P{:02}",
            journey["corridor"].as_str().unwrap(),
            journey["pass"].as_u64().unwrap()
        );
        journey_ids.insert(id, journey["journey_id"].as_i64().unwrap());
    }
    for c in &contributions {
        let id = c["id"].as_i64().unwrap().to_string();
        let reject = match c["kind"].as_str().unwrap() {
            "queries" => c["volunteer"] == "v04",
            "journey" => c["summary"]
                .as_str()
                .unwrap()
                .starts_with("journey C2 pass 3 "),
            _ => false,
        };
        if reject {
            run_expecting(
                curator(&store).args([
                    "review", "reject", &id, "--reason", "blurred", "--by", "mia",
                ]),
                0,
            );
        } else {
            run_expecting(
                curator(&store).args(["review", "accept", &id, "--by", "mia"]),
                0,
            );
        }
    }
    let excluded_queries = QUERIES
        .iter()
        .filter(|q| q.0 == "v03" || q.0 == "v04")
        .map(|q| format!("{}/{}/{}/{}", q.0, q.1, q.2, file_name(q.3)))
        .collect();
    let excluded_journeys = ["C2-P03".to_string()].into();
    World {
        _dir: dir,
        root,
        store,
        queries,
        excluded_queries,
        excluded_journeys,
        journey_ids,
    }
}

fn has_tool(name: &str) -> bool {
    std::process::Command::new(name)
        .arg("-version")
        .output()
        .is_ok()
}

/// Releases short-1.0.0 and rsm-1.0.0 once; returns the world and the placed frames of each
/// released journey as they were when rsm-1.0.0 was made (a later test re-aligns one).
fn released() -> (
    &'static World,
    &'static BTreeMap<String, BTreeMap<String, f64>>,
) {
    static DONE: OnceLock<BTreeMap<String, BTreeMap<String, f64>>> = OnceLock::new();
    let w = world();
    let frames = DONE.get_or_init(|| {
        run_expecting(
            curator(&w.store).args([
                "release",
                "create",
                "--dataset",
                "short",
                "--version",
                "1.0.0",
                "--notes",
                "first",
                "--view-size",
                "99x65",
                "--by",
                "mia",
            ]),
            0,
        );
        run_expecting(
            curator(&w.store).args([
                "release",
                "create",
                "--dataset",
                "rsm",
                "--version",
                "1.0.0",
                "--notes",
                "first",
            ]),
            0,
        );
        expected_frames(w)
    });
    (w, frames)
}

/// Every file under `dir` with its bytes, by relative path.
fn tree_bytes(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    files_under(dir)
        .into_iter()
        .map(|p| {
            let relative = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
            (relative, fs::read(&p).unwrap())
        })
        .collect()
}

/// `splits/<fold>/<role>.csv` as rows of field maps.
fn ids(rows: &[BTreeMap<String, String>]) -> BTreeSet<String> {
    rows.iter().map(|r| r["record_id"].clone()).collect()
}

fn export(w: &World, release: &str, benchmark: &str, out: &Path) -> Value {
    let output = run_expecting(
        curator(&w.store)
            .args([
                "export",
                release,
                "--benchmark",
                benchmark,
                "--json",
                "--out",
            ])
            .arg(out),
        0,
    );
    json_of(&output)
}

/// Each journey's placed frames (record id → position) from `journey show`, by journey record
/// id, for the released (accepted, consented) journeys.
fn expected_frames(w: &World) -> BTreeMap<String, BTreeMap<String, f64>> {
    let mut out = BTreeMap::new();
    for (record, id) in &w.journey_ids {
        if w.excluded_journeys.contains(record) {
            continue;
        }
        let show = run_expecting(
            curator(&w.store).args(["journey", "show", &id.to_string(), "--json"]),
            0,
        );
        let report: Value = json_of(&show);
        // Each aligned frame is [position, status].
        let frames = report["alignment"]["frames"]
            .as_array()
            .expect("journey show lists aligned frames");
        let placed = frames
            .iter()
            .filter_map(|f| {
                let f = &f[0];
                let position = f["position_m"].as_f64()?;
                Some((format!("{record}/{:06}", f["index"].as_u64()?), position))
            })
            .collect();
        out.insert(record.clone(), placed);
    }
    out
}

#[test]
fn rsm_benchmarks_hold_exactly_the_protocols_frames() {
    let (w, expected) = released();
    assert_eq!(
        expected.keys().cloned().collect::<Vec<_>>(),
        ["C1-P01", "C1-P02", "C1-P03", "C2-P01", "C2-P02"]
    );
    let out = w.root.join("exports/rsm-loo");
    let summary = export(w, "rsm-1.0.0", "rsm-loo", &out);
    assert_eq!(summary["folds"], 5);
    for (journey, frames) in expected {
        let fold = out.join("splits").join(journey);
        let query = read_table(&fold.join("query.csv"));
        assert_eq!(
            ids(&query),
            frames.keys().cloned().collect(),
            "{journey} query"
        );
        for row in &query {
            let position: f64 = row["position_m"].parse().unwrap();
            assert_eq!(position, frames[&row["record_id"]], "{}", row["record_id"]);
            assert!(out.join(&row["file"]).is_file());
        }
        let corridor = &journey[..2];
        let database: BTreeSet<String> = expected
            .iter()
            .filter(|(other, _)| *other != journey && other.starts_with(corridor))
            .flat_map(|(_, f)| f.keys().cloned())
            .collect();
        assert_eq!(
            ids(&read_table(&fold.join("database.csv"))),
            database,
            "{journey} database"
        );
    }
    let everything = tree_bytes(&out);
    for excluded in &w.excluded_journeys {
        assert!(
            !everything.keys().any(|p| p.contains(excluded.as_str())),
            "{excluded} must not be exported"
        );
        let sums = String::from_utf8(everything["SHA256SUMS"].clone()).unwrap();
        assert!(!sums.contains(excluded.as_str()));
    }
    let benchmark: Value = serde_json::from_slice(&everything["benchmark.json"]).unwrap();
    assert_eq!(benchmark["corridors"]["C1"]["source"], "surveyed");
    assert_eq!(benchmark["corridors"]["C2"]["source"], "largest-position");

    // Device pairs: per corridor, database of one device and queries of the other.
    let pairs = w.root.join("exports/rsm-cross-device-folds");
    export(w, "rsm-1.0.0", "rsm-cross-device-folds", &pairs);
    let device_of = |journey: &str| {
        JOURNEYS
            .iter()
            .find(|j| format!("{}-P{:02}", j.0, j.1) == journey)
            .unwrap()
            .2
    };
    // Cross-device as the source ran it: per journey, the database its device's other passes
    // of the corridor, the queries that journey and every pass of the other device.
    let out = w.root.join("exports/rsm-cross-device");
    export(w, "rsm-1.0.0", "rsm-cross-device", &out);
    for journey in expected.keys() {
        let corridor = &journey[..2];
        let device = device_of(journey);
        let fold = out.join(format!("splits/{journey}-db-{device}"));
        let frames = |database: bool| -> BTreeSet<String> {
            expected
                .iter()
                .filter(|(j, _)| j.starts_with(corridor))
                .filter(|(j, _)| (device_of(j) == device && *j != journey) == database)
                .flat_map(|(_, f)| f.keys().cloned())
                .collect()
        };
        assert_eq!(ids(&read_table(&fold.join("database.csv"))), frames(true));
        assert_eq!(ids(&read_table(&fold.join("query.csv"))), frames(false));
    }
    let out_pairs = pairs;
    for corridor in ["C1", "C2"] {
        for (db, query) in [("nexus4", "glass"), ("glass", "nexus4")] {
            let fold = out_pairs.join(format!("splits/{corridor}-db-{db}-query-{query}"));
            let side = |device: &str| -> BTreeSet<String> {
                expected
                    .iter()
                    .filter(|(j, _)| j.starts_with(corridor) && device_of(j) == device)
                    .flat_map(|(_, f)| f.keys().cloned())
                    .collect()
            };
            assert_eq!(ids(&read_table(&fold.join("database.csv"))), side(db));
            assert_eq!(ids(&read_table(&fold.join("query.csv"))), side(query));
        }
    }

    // Published figures: leave-one-journey-out has Tables 8 and 9 and LSD-SLAM's own entry
    // (§4.7 text, 1024×576 frames); the place cells (Table 11) are cross-device. A 208×117
    // export lists those measured on 208×117 (or on no stated size) and names the others.
    let listed = |baselines: &Value, key: &str| -> Vec<String> {
        baselines[key]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| format!("{} {}", e["source"].as_str().unwrap(), e["rendition"]))
            .collect()
    };
    let loo: Value = serde_json::from_slice(&everything["baselines.json"]).unwrap();
    assert_eq!(
        listed(&loo, "published"),
        ["Table 8 \"208x117\"", "Table 9 \"208x117\"", "Fig. 26 null"]
    );
    assert_eq!(
        listed(&loo, "other_renditions"),
        ["§4.7 text \"1024x576\"", "Table 9 \"1024x576\""]
    );
    let cross: Value = read_json(&out.join("baselines.json"));
    assert_eq!(listed(&cross, "published"), ["Table 11 \"208x117\""]);
    assert_eq!(
        listed(&cross, "other_renditions"),
        ["Table 11 \"1024x576\""]
    );

    // The same release and benchmark export the same bytes.
    let again = w.root.join("exports/rsm-loo-again");
    export(w, "rsm-1.0.0", "rsm-loo", &again);
    assert!(
        tree_bytes(&again) == everything,
        "two exports of rsm-loo differ"
    );

    // Hard-linked from the store, the same bytes.
    let linked = w.root.join("exports/rsm-loo-linked");
    let summary = serde_json::from_str::<Value>(
        stdout(&run_expecting(
            curator(&w.store)
                .args([
                    "export",
                    "rsm-1.0.0",
                    "--benchmark",
                    "rsm-loo",
                    "--link",
                    "--json",
                ])
                .arg("--out")
                .arg(&linked),
            0,
        ))
        .trim(),
    )
    .unwrap();
    assert_eq!(summary["linked"], summary["files"], "{summary}");
    assert!(tree_bytes(&linked) == everything, "a linked export differs");
    let frame = everything.keys().find(|p| p.starts_with("files/")).unwrap();
    use std::os::unix::fs::MetadataExt;
    assert!(fs::metadata(linked.join(frame)).unwrap().nlink() > 1);

    // verify: clean, then a changed and a missing file are named.
    run_expecting(curator(&w.store).arg("verify").arg(&again), 0);
    let victim = "splits/C1-P01/query.csv";
    fs::write(again.join(victim), "record_id\n").unwrap();
    let gone = everything
        .keys()
        .find(|p| p.starts_with("files/"))
        .unwrap()
        .clone();
    fs::remove_file(again.join(&gone)).unwrap();
    let output = run_expecting(curator(&w.store).arg("verify").arg(&again), 3);
    let text = stdout(&output);
    assert!(text.contains(&format!("changed  {victim}")), "{text}");
    assert!(text.contains(&format!("missing  {gone}")), "{text}");
}

/// The released queries from `list assets --json`: record id → (product, group, frames).
fn released_queries(w: &World) -> BTreeMap<String, (String, String, u64)> {
    let output = run_expecting(curator(&w.store).args(["list", "assets", "--json"]), 0);
    json_lines(&stdout(&output))
        .into_iter()
        .filter(|r| r["role"].as_str().unwrap().starts_with("query"))
        .map(|r| {
            (
                r["path"].as_str().unwrap().to_string(),
                (
                    r["product_id"].as_str().unwrap().to_string(),
                    r["group"].as_str().unwrap().to_string(),
                    r["frames"].as_u64().unwrap_or(0),
                ),
            )
        })
        .filter(|(id, _)| !w.excluded_queries.contains(id))
        .collect()
}

#[test]
fn short_benchmarks_hold_exactly_the_protocols_records() {
    let (w, _) = released();
    let queries = released_queries(w);
    assert_eq!(queries.len(), 8);
    let views = |products: &[&str]| -> BTreeSet<String> {
        products
            .iter()
            .flat_map(|p| {
                (1..=3).flat_map(move |e| (0..12).map(move |r| format!("{p}_e{e}_r{r:02}")))
            })
            .collect()
    };
    let short30 = ["prd001", "prd002", "prd003"];
    let all = ["prd001", "prd002", "prd003", "prd031", "prd032"];
    for (scope, products) in [("short30", &short30[..]), ("short100", &all[..])] {
        for (group, lower) in [
            ("ST-SG", "st-sg"),
            ("VF-SG", "vf-sg"),
            ("ST-BF", "st-bf"),
            ("VF-BF", "vf-bf"),
        ] {
            let benchmark = format!("{scope}-{lower}");
            let out = w.root.join("exports").join(&benchmark);
            export(w, "short-1.0.0", &benchmark, &out);
            let fold = out.join("splits").join(group);
            let train = read_table(&fold.join("train.csv"));
            assert_eq!(ids(&train), views(products), "{benchmark} train");
            for row in &train {
                let rotation: u32 = row["rotation_deg"].parse().unwrap();
                assert_eq!(row["ts2"] == "true", rotation.is_multiple_of(60));
                assert_eq!(row["ts3"] == "true", row["elevation_cm"] == "47");
                assert!(out.join(&row["mask_file"]).is_file());
            }
            let expected: BTreeSet<String> = queries
                .iter()
                .filter(|(_, (_, g, _))| g == group)
                .flat_map(|(id, (_, g, frames))| {
                    if g.starts_with("VF") {
                        (0..*frames)
                            .map(|i| format!("{id}#{i:06}"))
                            .collect::<Vec<_>>()
                    } else {
                        vec![id.clone()]
                    }
                })
                .collect();
            assert!(
                !expected.is_empty(),
                "{benchmark}: the world has {group} queries"
            );
            let test = read_table(&fold.join("test.csv"));
            assert_eq!(ids(&test), expected, "{benchmark} test");
            for row in &test {
                assert_eq!(
                    row["product_id"],
                    queries[row["record_id"].split('#').next().unwrap()].0
                );
                assert!(out.join(&row["file"]).is_file(), "{}", row["file"]);
            }
            let tree = tree_bytes(&out);
            for excluded in &w.excluded_queries {
                assert!(!tree.keys().any(|p| p.contains(excluded.as_str())));
            }
            assert!(tree.contains_key("metadata.json") && tree.contains_key("README.md"));
            // The source evaluated only the 30 SHORT-30 products' model views: its figures
            // attach to short30-* (Table 2 on every group, Table 3 on the sighted ones), and
            // short100-* has none and says why.
            let baselines: Value = serde_json::from_slice(&tree["baselines.json"]).unwrap();
            let sources: Vec<&str> = baselines["published"]
                .as_array()
                .unwrap()
                .iter()
                .map(|e| e["source"].as_str().unwrap())
                .collect();
            match (scope, group) {
                ("short100", _) => {
                    assert!(sources.is_empty(), "{benchmark}: {sources:?}");
                    let note = baselines["note"].as_str().unwrap();
                    assert!(note.contains("never evaluated SHORT-100"), "{note}");
                }
                (_, "ST-SG" | "VF-SG") => {
                    assert_eq!(sources, ["Table 2", "Table 3"], "{benchmark}")
                }
                _ => assert_eq!(sources, ["Table 2"], "{benchmark}"),
            }
            let card = String::from_utf8(tree["README.md"].clone()).unwrap();
            assert_eq!(
                card.contains("the source never evaluated SHORT-100"),
                scope == "short100",
                "{benchmark}"
            );
        }
    }

    // By volunteer: no volunteer and no phone on two sides, every released query once.
    let out = w.root.join("exports/short-by-volunteer");
    export(w, "short-1.0.0", "short-by-volunteer", &out);
    let mut seen: BTreeMap<String, &str> = BTreeMap::new();
    let mut phones: BTreeMap<String, &str> = BTreeMap::new();
    let mut all_ids = BTreeSet::new();
    for role in ["train", "validation", "test"] {
        let rows = read_table(&out.join(format!("splits/seed-0/{role}.csv")));
        assert!(!rows.is_empty(), "{role} is empty");
        for row in rows {
            assert_eq!(*seen.entry(row["volunteer"].clone()).or_insert(role), role);
            if !row["device"].is_empty() {
                assert_eq!(
                    *phones.entry(row["device"].to_lowercase()).or_insert(role),
                    role
                );
            }
            all_ids.insert(row["record_id"].split('#').next().unwrap().to_string());
        }
    }
    assert_eq!(all_ids, queries.keys().cloned().collect());
    let again = w.root.join("exports/short-by-volunteer-again");
    export(w, "short-1.0.0", "short-by-volunteer", &again);
    assert!(tree_bytes(&again) == tree_bytes(&out), "two exports differ");
}

/// Exports a SHORT protocol benchmark with its baselines (and `extra` flags), verifies it, and
/// gives the folder, `benchmark.json`, `baselines.json` and the computed scores by method.
fn protocol_export(w: &World, benchmark: &str, extra: &[&str]) -> (PathBuf, Value, Value) {
    let out = w
        .root
        .join("exports")
        .join(format!("{benchmark}{}", extra.join("")));
    let _writer = writing();
    run_expecting(
        curator(&w.store)
            .args(["export", "short-1.0.0", "--benchmark", benchmark])
            .args(extra)
            .args(["--with-baselines", "--out"])
            .arg(&out),
        0,
    );
    let verified = json_of(&run_expecting(
        curator(&w.store).arg("verify").arg(&out).arg("--json"),
        0,
    ));
    assert!(
        verified["changed"].as_array().unwrap().is_empty()
            && verified["missing"].as_array().unwrap().is_empty(),
        "{verified}"
    );
    let baselines = read_json(&out.join("baselines.json"));
    let methods: Vec<&str> = baselines["computed"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["method"].as_str().unwrap())
        .collect();
    assert_eq!(methods, ["appearance", "random"], "{benchmark}");
    (
        out.clone(),
        read_json(&out.join("benchmark.json")),
        baselines,
    )
}

#[test]
fn short_protocols_export_verify_and_score_with_their_baselines() {
    let (w, _) = released();
    let queries = released_queries(w);
    // Training subsets: the train side holds only the subset's views of the SHORT-30
    // products; TS1's figures are the source's (the 1,080 models), TS2's and TS3's none.
    for (subset, extra, keep) in [
        (
            "ts1",
            &[][..],
            (|_: u32, _: u32| true) as fn(u32, u32) -> bool,
        ),
        ("ts2", &[][..], |_, r| r % 60 == 0),
        ("ts3", &[][..], |e, _| e == 47),
        ("ts3", &["--ts3-elevation", "17"][..], |e, _| e == 17),
    ] {
        let benchmark = format!("short30-st-sg-{subset}");
        let (out, description, baselines) = protocol_export(w, &benchmark, extra);
        let fold = format!("ST-SG-{}", subset.to_uppercase());
        assert_eq!(description["folds"][0]["name"], fold.as_str());
        let train = read_table(&out.join(format!("splits/{fold}/train.csv")));
        let expected: BTreeSet<String> = ["prd001", "prd002", "prd003"]
            .iter()
            .flat_map(|p| (1..=3u32).flat_map(move |e| (0..12u32).map(move |r| (p, e, r))))
            .filter(|(_, e, r)| keep([17, 47, 68][*e as usize - 1], r * 30))
            .map(|(p, e, r)| format!("{p}_e{e}_r{r:02}"))
            .collect();
        assert_eq!(ids(&train), expected, "{benchmark} {extra:?}");
        let sources: Vec<&str> = baselines["published"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e["source"].as_str().unwrap())
            .collect();
        if subset == "ts1" {
            assert_eq!(sources, ["Table 2", "Table 3"]);
        } else {
            assert!(sources.is_empty(), "{benchmark}: {sources:?}");
            assert!(baselines["note"].as_str().unwrap().contains("TS2 or TS3"));
        }
        if subset == "ts3" {
            let elevation = if extra.is_empty() { 47 } else { 17 };
            assert_eq!(description["ts3_elevation_cm"], elevation);
            assert!(
                description["protocol"]
                    .as_str()
                    .unwrap()
                    .contains("47 cm is curator's choice")
            );
        }
        let appearance = &baselines["computed"][0]["scores"];
        assert!(appearance["pooled"]["map"].is_number(), "{benchmark}");
    }

    // Sequential-frame voting: every frame of every SHORT-30 video, both sessions.
    let (out, description, baselines) = protocol_export(w, "short30-vf-vote", &[]);
    assert_eq!(description["folds"][0]["name"], "vf-vote");
    let test = read_table(&out.join("splits/vf-vote/test.csv"));
    let expected: BTreeSet<String> = queries
        .iter()
        .filter(|(_, (p, g, _))| g.starts_with("VF") && p.as_str() < "prd031")
        .flat_map(|(id, (_, _, frames))| (0..*frames).map(move |i| format!("{id}#{i:06}")))
        .collect();
    assert!(expected.len() > 2);
    assert_eq!(ids(&test), expected);
    let sources: Vec<&str> = baselines["published"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["source"].as_str().unwrap())
        .collect();
    assert_eq!(sources, ["Table 5"]);
    for computed in baselines["computed"].as_array().unwrap() {
        let vote = &computed["scores"]["vote"];
        let frames: Vec<u64> = vote["by_frames"]
            .as_array()
            .unwrap()
            .iter()
            .map(|at| at["frames"].as_u64().unwrap())
            .collect();
        assert_eq!(frames, [10, 30, 50, 70, 90], "{computed}");
        let videos = vote["videos"].as_u64().unwrap();
        assert!(videos >= 2, "{vote}");
        for at in vote["by_frames"].as_array().unwrap() {
            let per_product: u64 = at["products"]
                .as_object()
                .unwrap()
                .values()
                .map(|p| p["videos"].as_u64().unwrap())
                .sum();
            assert_eq!(per_product, videos);
        }
        assert!(!vote["single_frame"].as_object().unwrap().is_empty());
    }
    // `curator evaluate` prints the voting table for a researcher's predictions.
    let predictions = w.root.join("vf-vote.csv");
    {
        let _writer = writing();
        run_expecting(
            curator(&w.store)
                .args(["baseline", "short-1.0.0", "--benchmark", "short30-vf-vote"])
                .args(["--method", "appearance", "--predictions-out"])
                .arg(&predictions),
            0,
        );
    }
    let text = stdout(&run_expecting(
        curator(&w.store)
            .arg("evaluate")
            .arg(&out)
            .arg("--predictions")
            .arg(&predictions),
        0,
    ));
    assert!(text.contains("sequential-frame voting"), "{text}");
    assert!(text.contains("N=90"), "{text}");
}

#[test]
fn short_views_at_a_size_the_store_lacks_are_refused_by_name() {
    let (w, _) = released();
    let out = w.root.join("exports/originals");
    // The world's views are 99×65: none is an original at 4928×3264.
    let output = run_expecting(
        curator(&w.store)
            .args(["export", "short-1.0.0", "--benchmark", "short30-st-sg"])
            .args(["--views", "original", "--out"])
            .arg(&out),
        1,
    );
    let message = stderr(&output);
    assert!(
        message.contains("--views original: 108 model view(s) are not stored at 4928x3264"),
        "{message}"
    );
    assert!(message.contains("prd001_e1_r00 (99×65)"), "{message}");
    assert!(!out.exists());
    // --rendition is RSM's; a bad --views is a usage error.
    let output = run_expecting(
        curator(&w.store)
            .args(["export", "short-1.0.0", "--benchmark", "short30-st-sg"])
            .args(["--rendition", "1024x576", "--out"])
            .arg(&out),
        1,
    );
    assert!(stderr(&output).contains("--rendition applies to rsm benchmarks only"));
    let output = run_expecting(
        curator(&w.store)
            .args(["export", "short-1.0.0", "--benchmark", "short30-st-sg"])
            .args(["--views", "640x480", "--out"])
            .arg(&out),
        2,
    );
    assert!(stderr(&output).contains("986x653 or original"));
    assert!(!out.exists());
    // The default is the published 986×653 rendition, said so in every document.
    let summary = export(w, "short-1.0.0", "short30-st-sg", &out);
    assert_eq!(summary["rendition"], "986x653");
    assert_eq!(
        read_json(&out.join("benchmark.json"))["rendition"],
        "986x653"
    );
}

#[test]
fn exported_photos_and_videos_lose_gps_but_keep_their_pixels() {
    let (w, _) = released();
    let out = w.root.join("exports/privacy");
    // ST-SG holds stills with GPS; VF-BF and VF-SG carry the MP4 and the MOV with GPS.
    export(w, "short-1.0.0", "short-by-volunteer", &out);
    let privacy: Value = read_json(&out.join("privacy.json"));
    let stripped: BTreeSet<&str> = privacy["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["file"].as_str().unwrap())
        .collect();
    for &(volunteer, session, product, fixture) in QUERIES {
        if volunteer == "v03" || volunteer == "v04" {
            continue;
        }
        let original = fixtures().join(fixture);
        let before = exiftool_gps(&original);
        let exported = out.join(format!(
            "files/queries/{volunteer}/{session}/{product}/{}",
            file_name(fixture)
        ));
        assert!(exported.is_file(), "{}", exported.display());
        let after = exiftool_gps(&exported);
        assert!(after.is_empty(), "{fixture} still carries {after:?}");
        if !before.is_empty() {
            let relative = exported
                .strip_prefix(&out)
                .unwrap()
                .to_string_lossy()
                .into_owned();
            assert!(
                stripped.contains(relative.as_str()),
                "{relative} missing from privacy.json"
            );
        }
        if fixture.ends_with(".jpg") {
            let a = image::open(&original).unwrap().to_rgb8();
            let b = image::open(&exported).unwrap().to_rgb8();
            assert!(a == b, "{fixture}: pixels changed");
        } else {
            assert_eq!(
                framemd5(&original),
                framemd5(&exported),
                "{fixture}: frames changed"
            );
        }
    }
    // The originals in the store keep their GPS.
    let listing = run_expecting(curator(&w.store).args(["list", "assets", "--json"]), 0);
    let with_gps = json_lines(&stdout(&listing))
        .into_iter()
        .filter(|r| r["gps_latitude"].is_f64())
        .count();
    assert!(with_gps >= 4, "{with_gps}");
}

/// GPS, serial-number and owner-name tags exiftool finds in a file.
fn exiftool_gps(path: &Path) -> Vec<String> {
    exiftool_tags(path, &["gps", "serialnumber", "ownername"])
}

fn framemd5(path: &Path) -> String {
    let output = std::process::Command::new("ffmpeg")
        .args(["-v", "error", "-i"])
        .arg(path)
        .args(["-map", "0:v:0", "-f", "framemd5", "-"])
        .output()
        .expect("ffmpeg is installed");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8(output.stdout)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| format!("{l}\n"))
        .collect()
}

#[test]
fn releases_are_validated_immutable_and_leave_out_the_unconsented() {
    let (w, _) = released();
    let _writer = writing();
    // Without the sample's view size every view is the wrong size: refused, nothing written.
    let refused = run_expecting(
        curator(&w.store).args([
            "release",
            "create",
            "--dataset",
            "short",
            "--version",
            "9.0.0",
            "--notes",
            "x",
        ]),
        3,
    );
    assert!(
        stderr(&refused).contains("view-wrong-size"),
        "{}",
        stderr(&refused)
    );
    let again = run_expecting(
        curator(&w.store).args([
            "release",
            "create",
            "--dataset",
            "short",
            "--version",
            "1.0.0",
            "--notes",
            "x",
            "--view-size",
            "99x65",
        ]),
        1,
    );
    assert!(
        stderr(&again).contains("already exists"),
        "{}",
        stderr(&again)
    );
    let list = run_expecting(curator(&w.store).args(["release", "list", "--json"]), 0);
    let names: Vec<String> = json_lines(&stdout(&list))
        .iter()
        .map(|r| r["name"].as_str().unwrap().to_string())
        .collect();
    assert!(!names.contains(&"short-9.0.0".to_string()), "{names:?}");

    let show = run_expecting(
        curator(&w.store).args(["release", "show", "short-1.0.0", "--json"]),
        0,
    );
    let show: Value = json_of(&show);
    let left_out: Vec<&str> = show["left_out"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l["subject"].as_str().unwrap())
        .collect();
    assert_eq!(left_out, ["v03"]);
    assert!(
        show["contributions"]
            .as_array()
            .unwrap()
            .iter()
            .all(|c| c["decided_by"] == "mia")
    );
    let show = run_expecting(
        curator(&w.store).args(["release", "show", "rsm-1.0.0", "--json"]),
        0,
    );
    let show: Value = json_of(&show);
    assert_eq!(show["journeys"], 5);
    assert!(show["left_out"].as_array().unwrap().is_empty());

    // The review record keeps who rejected what and why.
    let rejected = run_expecting(
        curator(&w.store).args(["review", "list", "--state", "rejected", "--json"]),
        0,
    );
    let rejected = json_lines(&stdout(&rejected));
    assert_eq!(rejected.len(), 2);
    assert!(
        rejected
            .iter()
            .all(|c| c["reason"] == "blurred" && c["decided_by"] == "mia")
    );
    let unknown = run_expecting(curator(&w.store).args(["review", "accept", "999"]), 1);
    assert!(stderr(&unknown).contains("no contribution 999"));
    let _ = &w.queries;
}

#[test]
fn release_diff_reports_moved_ground_truth_and_affected_benchmarks() {
    let (w, before) = released();
    let _writer = writing();
    let journey = w.journey_ids["C1-P02"];
    // Re-align C1 pass 2 half a second later than its estimated offset.
    let show = run_expecting(
        curator(&w.store).args(["journey", "show", &journey.to_string(), "--json"]),
        0,
    );
    let report: Value = json_of(&show);
    let offset = report["alignment"]["offset_s"].as_f64().expect("aligned");
    run_expecting(
        curator(&w.store).args([
            "align",
            &journey.to_string(),
            "--json",
            "--offset",
            &format!("{}", offset + 0.5),
        ]),
        0,
    );
    let after = expected_frames(w);
    let (mut largest, mut moved) = (0.0f64, 0usize);
    for (id, position) in &before["C1-P02"] {
        if let Some(now) = after["C1-P02"].get(id) {
            let change = (now - position).abs();
            if change > 1e-6 {
                moved += 1;
            }
            largest = largest.max(change);
        }
    }
    assert!(
        largest > 0.1,
        "the re-alignment moved frames by {largest} m"
    );
    run_expecting(
        curator(&w.store).args([
            "release",
            "create",
            "--dataset",
            "rsm",
            "--version",
            "1.1.0",
            "--notes",
            "re-aligned",
        ]),
        0,
    );
    let diff = run_expecting(
        curator(&w.store).args(["release", "diff", "rsm-1.0.0", "rsm-1.1.0", "--json"]),
        0,
    );
    let diff: Value = json_of(&diff);
    let text = diff.to_string();
    let moves = diff["ground_truth"]["journeys"]
        .as_array()
        .unwrap_or_else(|| panic!("ground_truth lists journeys: {text}"));
    assert_eq!(moves.len(), 1, "{text}");
    assert_eq!(moves[0]["journey"], "C1-P02");
    // The diff reports distances to the micrometre.
    assert!(
        (moves[0]["max_change_m"].as_f64().unwrap() - largest).abs() < 1e-6,
        "{text}"
    );
    assert_eq!(
        moves[0]["frames_moved"].as_u64().unwrap() as usize,
        moved,
        "{text}"
    );
    let affected: BTreeMap<String, Vec<String>> = diff["benchmarks"]["not_comparable"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| {
            (
                b["benchmark"].as_str().unwrap().to_string(),
                b["folds"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|f| f.as_str().unwrap().to_string())
                    .collect(),
            )
        })
        .collect();
    assert_eq!(
        affected["rsm-loo"],
        ["C1-P01", "C1-P02", "C1-P03"],
        "{text}"
    );
    assert!(
        affected["rsm-cross-device"]
            .iter()
            .all(|f| f.starts_with("C1-")),
        "{text}"
    );
    // The device pairs and database sizes are per corridor too; every path-identification
    // fold holds every corridor.
    for benchmark in ["rsm-cross-device-folds", "rsm-db-size"] {
        assert!(
            affected[benchmark].iter().all(|f| f.starts_with("C1-")),
            "{benchmark}: {text}"
        );
    }
    assert_eq!(affected["rsm-path-id"], ["P01", "P02", "P03"], "{text}");
    assert_eq!(affected.len(), 5, "{text}");
    let plain = run_expecting(
        curator(&w.store).args(["release", "diff", "rsm-1.0.0", "rsm-1.1.0"]),
        0,
    );
    assert!(stdout(&plain).contains("C1-P02"), "{}", stdout(&plain));
}

/// `review accept --leave-out`: a contribution accepted without one of its files is released
/// without it (the manifest names it), a path that is no file of the contribution changes
/// nothing, and a new decision on a released contribution says which releases keep it.
#[test]
fn a_contribution_accepted_without_a_file_is_released_without_it() {
    let dir = tempfile::tempdir().unwrap();
    let store = store_with_products(dir.path(), &[1]);
    let queries = dir.path().join("queries");
    let folder = queries.join("v01/sighted/prd001");
    fs::create_dir_all(&folder).unwrap();
    for (name, fixture) in [
        ("tower.jpg", "image-rs-jpeg-decoder/benches/tower.jpg"),
        (
            "nokia.jpg",
            "ianare-exif-samples/jpg/mobile/HMD_Nokia_8.3_5G.jpg",
        ),
    ] {
        fs::copy(fixtures().join(fixture), folder.join(name)).unwrap();
    }
    fs::write(
        queries.join("v01/volunteer.toml"),
        "consent = \"short-consent-2014-v1\"\n",
    )
    .unwrap();
    run_expecting(curator(&store).args(["ingest", "queries"]).arg(&queries), 0);
    let nokia = "v01/sighted/prd001/nokia.jpg";

    let wrong = run_expecting(
        curator(&store).args(["review", "accept", "1", "--leave-out", "v01/nope.jpg"]),
        1,
    );
    assert!(
        stderr(&wrong).contains("contribution 1 has no file v01/nope.jpg: nothing was decided"),
        "{}",
        stderr(&wrong)
    );
    let two = run_expecting(
        curator(&store).args(["review", "accept", "1", "2", "--leave-out", nokia]),
        1,
    );
    assert!(
        stderr(&two).contains("give one contribution id"),
        "{}",
        stderr(&two)
    );
    let pending = run_expecting(
        curator(&store).args(["review", "list", "--state", "pending", "--json"]),
        0,
    );
    assert_eq!(
        json_lines(&stdout(&pending)).len(),
        1,
        "nothing was decided"
    );

    let accepted = run_expecting(
        curator(&store).args(["review", "accept", "1", "--by", "mia", "--leave-out", nokia]),
        0,
    );
    assert!(
        stdout(&accepted).contains(&format!("without 1 file: {nokia}")),
        "{}",
        stdout(&accepted)
    );
    // The sample has no model views for prd001: the release allows what that finds.
    let created = run(curator(&store).args([
        "release",
        "create",
        "--dataset",
        "short",
        "--version",
        "1.0.0",
        "--notes",
        "first",
        "--allow-findings",
        "view-missing,query-too-few-stills",
    ]));
    assert!(created.status.success(), "{}", stderr(&created));
    let show = json_of(&run_expecting(
        curator(&store).args(["release", "show", "short-1.0.0", "--json"]),
        0,
    ));
    assert_eq!(show["queries"], 1, "{show}");
    assert_eq!(
        show["contributions"][0]["left_out_files"],
        serde_json::json!([nokia]),
        "{show}"
    );

    let rejected = run_expecting(
        curator(&store).args([
            "review", "reject", "1", "--reason", "blurred", "--by", "mia",
        ]),
        0,
    );
    assert!(
        stdout(&rejected).contains("short-1.0.0 keeps it as it was"),
        "{}",
        stdout(&rejected)
    );
}
