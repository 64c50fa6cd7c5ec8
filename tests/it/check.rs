//! `curator check`: a flipped byte, a deleted blob, an orphan and a staging leftover are
//! found, and `--repair --from` puts the store right.

use std::fs;

use serde_json::Value;

use crate::support::*;

#[test]
fn check_finds_damage_and_repair_from_the_originals_fixes_it() {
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
    let clean = run_expecting(curator(&store).args(["check", "--blobs"]), 0);
    assert!(
        stdout(&clean).contains("0 missing, 0 damaged, 0 orphans"),
        "{}",
        stdout(&clean)
    );

    let listing = run_expecting(curator(&store).args(["list", "assets", "--json"]), 0);
    let records = json_lines(&stdout(&listing));
    let blob_of = |suffix: &str| -> (String, std::path::PathBuf) {
        let record = records
            .iter()
            .find(|r| r["path"].as_str().unwrap().ends_with(suffix))
            .unwrap();
        (
            record["sha256"].as_str().unwrap().to_string(),
            store.join(record["blob_path"].as_str().unwrap()),
        )
    };
    let (flipped, flipped_path) = blob_of("tower.jpg");
    let (deleted, deleted_path) = blob_of("nokia.jpg");
    let mut bytes = fs::read(&flipped_path).unwrap();
    bytes[200] ^= 0x01;
    fs::write(&flipped_path, bytes).unwrap();
    fs::remove_file(&deleted_path).unwrap();
    let orphan = store.join("blobs/sha256/ab").join("c".repeat(62));
    fs::create_dir_all(orphan.parent().unwrap()).unwrap();
    fs::write(&orphan, b"no record names me").unwrap();

    // A release would freeze the damaged blob: it is refused, naming it.
    run_expecting(
        curator(&store).args([
            "review", "accept", "1", "--reason", "checked", "--by", "mia",
        ]),
        0,
    );
    let refused = run_expecting(
        curator(&store).args([
            "release",
            "create",
            "--dataset",
            "short",
            "--version",
            "1.0.0",
            "--notes",
            "x",
        ]),
        3,
    );
    let message = stderr(&refused);
    assert!(
        message.contains(&format!("the stored blob {flipped} is damaged")),
        "{message}"
    );

    // Writers clear tmp/ when they open the store, so the leftover comes after the release.
    fs::write(store.join("tmp/left-by-a-killed-run"), b"half").unwrap();
    let found = run_expecting(curator(&store).args(["check", "--blobs", "--json"]), 3);
    let report: Value = serde_json::from_str(stdout(&found).trim()).unwrap();
    assert_eq!(report["damaged"], serde_json::json!([flipped]), "{report}");
    assert_eq!(report["missing"], serde_json::json!([deleted]), "{report}");
    assert_eq!(report["orphans"].as_array().unwrap().len(), 1, "{report}");
    assert_eq!(report["staging"].as_array().unwrap().len(), 1, "{report}");
    // Without --blobs the flipped byte cannot be seen, the deleted blob still can.
    let quick = run_expecting(curator(&store).args(["check", "--json"]), 3);
    let quick: Value = serde_json::from_str(stdout(&quick).trim()).unwrap();
    assert_eq!(quick["damaged"], serde_json::json!([]));
    assert_eq!(quick["missing"], serde_json::json!([deleted]));

    let repaired = run_expecting(
        curator(&store)
            .args(["check", "--blobs", "--repair", "--json", "--from"])
            .arg(&queries),
        0,
    );
    let report: Value = serde_json::from_str(stdout(&repaired).trim()).unwrap();
    let mut put_back: Vec<String> = report["repaired"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect();
    put_back.sort();
    let mut expected = vec![flipped.clone(), deleted.clone()];
    expected.sort();
    assert_eq!(put_back, expected, "{report}");
    assert_eq!(report["removed"], 2, "{report}");
    assert!(!orphan.exists());
    run_expecting(curator(&store).args(["check", "--blobs"]), 0);
    assert!(verified_blobs(&store).contains(&flipped));

    // Ingesting the original again replaces a damaged stored copy instead of calling the file
    // a duplicate of it.
    let mut bytes = fs::read(&flipped_path).unwrap();
    bytes[300] ^= 0x01;
    fs::write(&flipped_path, bytes).unwrap();
    run_expecting(curator(&store).args(["ingest", "queries"]).arg(&queries), 0);
    run_expecting(curator(&store).args(["check", "--blobs"]), 0);
}

#[test]
fn the_service_checks_its_blobs_on_a_schedule_and_says_so_in_readyz() {
    let dir = tempfile::tempdir().unwrap();
    let store = store_with_products(dir.path(), &[1]);
    let folder = dir.path().join("queries/v01/sighted/prd001");
    fs::create_dir_all(&folder).unwrap();
    fs::copy(
        fixtures().join("image-rs-jpeg-decoder/benches/tower.jpg"),
        folder.join("tower.jpg"),
    )
    .unwrap();
    run_expecting(
        curator(&store)
            .args(["ingest", "queries"])
            .arg(dir.path().join("queries")),
        0,
    );
    let listing = run_expecting(curator(&store).args(["list", "assets", "--json"]), 0);
    let record = &json_lines(&stdout(&listing))[0];
    let blob = store.join(record["blob_path"].as_str().unwrap());
    let mut bytes = fs::read(&blob).unwrap();
    bytes[500] ^= 0x01;
    fs::write(&blob, bytes).unwrap();

    let settings = dir.path().join("serve.toml");
    fs::write(&settings, "blob_check_interval_s = 1\n").unwrap();
    let server = crate::server::Server::start(&store, &["--config", settings.to_str().unwrap()]);
    let http = crate::server::client();
    // The bound only keeps a broken check from hanging the test.
    let mut seen = None;
    for _ in 0..600 {
        let response = http.get(format!("{}/readyz", server.url)).send().unwrap();
        let status = response.status().as_u16();
        let body: Value = response.json().unwrap();
        if !body["blobs"].is_null() {
            seen = Some((status, body));
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    let (status, body) = seen.expect("the scheduled check ran");
    assert_eq!(status, 503, "{body}");
    assert_eq!(body["blobs"]["damaged"], 1, "{body}");
    assert_eq!(body["blobs"]["hashed"], 1, "{body}");
}
