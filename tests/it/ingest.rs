//! `curator ingest`: SHORT trees in, every bad file named, nothing half-stored, re-runs and
//! killed runs converge on the same store.

use std::fs;
use std::path::Path;
use std::time::{Duration, Instant};

use serde_json::Value;

use crate::support::*;

fn ingest_json(store: &Path, kind: &str, dir: &Path, code: i32) -> Value {
    let output = run_expecting(
        curator(store).args(["ingest", kind, "--json"]).arg(dir),
        code,
    );
    serde_json::from_str(stdout(&output).trim()).expect("one JSON summary")
}

fn rejected_reason<'a>(summary: &'a Value, path_suffix: &str) -> &'a str {
    summary["rejected"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["path"].as_str().unwrap().ends_with(path_suffix))
        .unwrap_or_else(|| panic!("{path_suffix} is not among the rejected: {summary}"))["reason"]
        .as_str()
        .unwrap()
}

#[test]
fn model_views_are_stored_once_and_a_second_run_adds_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let store = store_with_products(dir.path(), &[1, 2, 3]);
    let models = dir.path().join("models");
    let written = curator_testdata::write_model_tree(&models, &[1, 2, 3], 64, 48).unwrap();
    assert_eq!(written, 3 * 72);

    let first = ingest_json(&store, "models", &models, 0);
    assert_eq!(first["added"], 216, "{first}");
    assert_eq!(first["duplicates"], 0);
    assert_eq!(first["rejected"], Value::Array(vec![]));

    let records = json_lines(&stdout(&run_expecting(
        curator(&store).args(["list", "assets", "--json"]),
        0,
    )));
    assert_eq!(records.len(), 216);
    let view = records
        .iter()
        .find(|r| r["path"] == "prd002/prd002_e3_r07.jpg")
        .expect("the view is listed");
    assert_eq!(view["role"], "model_view");
    assert_eq!(view["product_id"], "prd002");
    assert_eq!(view["elevation_cm"], 68);
    assert_eq!(view["rotation_deg"], 210);
    assert_eq!(view["media_type"], "image/jpeg");
    assert_eq!(
        (view["width"].as_u64(), view["height"].as_u64()),
        (Some(64), Some(48))
    );
    assert_eq!(view["camera_model"], "NIKON D7000");
    let bytes = fs::read(models.join("prd002/prd002_e3_r07.jpg")).unwrap();
    assert_eq!(view["bytes"], bytes.len());
    let blob = store.join(view["blob_path"].as_str().unwrap());
    assert_eq!(
        fs::read(blob).unwrap(),
        bytes,
        "the blob holds the file's exact bytes"
    );
    let masks = records.iter().filter(|r| r["role"] == "model_mask").count();
    assert_eq!(masks, 108);

    let before = stored_records(&store);
    let blobs_before = verified_blobs(&store);
    let second = ingest_json(&store, "models", &models, 0);
    assert_eq!(second["added"], 0, "{second}");
    assert_eq!(second["duplicates"], 216);
    assert_eq!(second["blobs_written"], 0);
    assert_eq!(stored_records(&store), before);
    assert_eq!(verified_blobs(&store), blobs_before);
    assert_eq!(staging_files(&store), 0);
}

#[test]
fn bad_files_are_named_and_skipped_and_the_rest_is_stored() {
    let dir = tempfile::tempdir().unwrap();
    let store = store_with_products(dir.path(), &[1, 2]);
    let queries = dir.path().join("queries");
    let put = |relative: &str, fixture: &str| {
        let target = queries.join(relative);
        fs::create_dir_all(target.parent().unwrap()).unwrap();
        fs::copy(fixtures().join(fixture), target).unwrap();
    };
    put(
        "v01/sighted/prd001/tower.jpg",
        "image-rs-jpeg-decoder/benches/tower.jpg",
    );
    put(
        "v01/sighted/prd001/nokia.jpg",
        "ianare-exif-samples/jpg/mobile/HMD_Nokia_8.3_5G.jpg",
    );
    put(
        "v01/sighted/prd001/cut.jpg",
        "python-pillow-Pillow/Tests/images/truncated_jpeg.jpg",
    );
    put(
        "v01/sighted/prd001/empty.jpg",
        "image-rs-jpeg-decoder/tests/crashtest/images/empty.jpg",
    );
    put(
        "v01/sighted/prd001/huge.jpg",
        "image-rs-jpeg-decoder/tests/crashtest/images/max_size.jpg",
    );
    put(
        "v01/blindfolded/prd002/iphone.jpg",
        "ianare-exif-py/tests/resources/heic/heic_hdlr_box.jpg",
    );
    put(
        "v01/blindfolded/prd099/tower.jpg",
        "image-rs-jpeg-decoder/benches/tower.jpg",
    );
    put(
        "v01/napping/prd002/tower.jpg",
        "image-rs-jpeg-decoder/benches/tower.jpg",
    );
    put(
        "v01/sighted/prd002/clip.mp4",
        "drewnoakes-metadata-extractor-images/mp4/with-gps.mp4",
    );
    // Found by the privacy_strip fuzz target: a scan far too short for its picture, ended by
    // its end-of-image marker, with more bytes and another such marker after it.
    fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("export/tests/fixtures/short-scan-then-trailer.jpg"),
        queries.join("v01/sighted/prd001/short-scan.jpg"),
    )
    .unwrap();
    fs::write(
        queries.join("v01/sighted/prd001/notes.jpg"),
        "not a photo at all\n",
    )
    .unwrap();
    fs::write(queries.join("v01/sighted/prd001/.DS_Store"), [0u8; 16]).unwrap();

    let summary = ingest_json(&store, "queries", &queries, 3);
    assert_eq!(summary["added"], 3, "{summary}");
    for (file, needle) in [
        ("cut.jpg", "truncated"),
        ("empty.jpg", "empty"),
        ("huge.jpg", "truncated"),
        (
            "short-scan.jpg",
            "truncated JPEG: a 480x640 image needs at least 900 bytes of scan data, found 27",
        ),
        ("iphone.jpg", "content is image/heic"),
        ("prd099/tower.jpg", "prd099 is not in the catalogue"),
        (
            "napping/prd002/tower.jpg",
            "neither \"sighted\" nor \"blindfolded\"",
        ),
        ("notes.jpg", "not an image"),
    ] {
        let reason = rejected_reason(&summary, file);
        assert!(reason.contains(needle), "{file}: {reason}");
    }
    assert_eq!(summary["rejected"].as_array().unwrap().len(), 8);
    assert_eq!(summary["ignored"].as_array().unwrap().len(), 1);

    // The text form names each rejected file on stderr, and exits 3 as well.
    let text = run_expecting(curator(&store).args(["ingest", "queries"]).arg(&queries), 3);
    for line in [
        "cut.jpg: truncated",
        "short-scan.jpg: truncated JPEG: a 480x640 image needs at least 900 bytes of scan data",
    ] {
        assert!(stderr(&text).contains(line), "{line}: {}", stderr(&text));
    }

    // Nothing of a rejected file reached the store: no blob, no row, no staged leftover.
    // The video's three frames become VF queries when ffmpeg is there to decode them; without
    // it the video stays pending, with the reason in the summary.
    let decoder = std::process::Command::new("ffmpeg")
        .arg("-version")
        .output()
        .is_ok();
    let blobs = verified_blobs(&store);
    assert_eq!(
        blobs.len(),
        if decoder { 6 } else { 3 },
        "tower, nokia, the video (and its frames)"
    );
    assert_eq!(staging_files(&store), 0);
    let records = json_lines(&stdout(&run_expecting(
        curator(&store).args(["list", "assets", "--json"]),
        0,
    )));
    let video = records.iter().find(|r| r["role"] == "query_video").unwrap();
    if decoder {
        assert_eq!(video["frames_state"], "extracted");
        assert_eq!(video["frames"], 3);
        assert_eq!(summary["video_frames"], 3, "{summary}");
    } else {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must have ffmpeg installed"
        );
        assert_eq!(video["frames_state"], "pending");
        assert!(
            summary["videos_pending"][0]["reason"]
                .as_str()
                .unwrap()
                .contains("ffmpeg")
        );
    }
    assert_eq!(video["group"], "VF-SG");
    assert_eq!(video["media_type"], "video/mp4");
    let nokia = records
        .iter()
        .find(|r| r["path"] == "v01/sighted/prd001/nokia.jpg")
        .unwrap();
    assert_eq!(nokia["group"], "ST-SG");
    assert_eq!(nokia["volunteer"], "v01");
    assert_eq!(nokia["device_source"], "metadata");
    assert_eq!(nokia["device_make"], "HMD Global");
    assert_eq!(nokia["captured_at_offset"], "+03:00");
}

#[test]
fn identical_bytes_are_one_blob_and_declared_phones_fill_in_missing_exif() {
    let dir = tempfile::tempdir().unwrap();
    let store = store_with_products(dir.path(), &[1, 2]);
    let queries = dir.path().join("queries");
    // The orientation test images carry EXIF but no Make or Model.
    let plain = fixtures().join("ianare-exif-samples/jpg/orientation/landscape_1.jpg");
    for relative in ["v07/sighted/prd001/a.jpg", "v07/blindfolded/prd002/b.jpg"] {
        let target = queries.join(relative);
        fs::create_dir_all(target.parent().unwrap()).unwrap();
        fs::copy(&plain, target).unwrap();
    }
    fs::write(
        queries.join("v07/volunteer.toml"),
        "consent = \"2014-v2\"\nphone_make = \"LGE\"\nphone_model = \"Nexus 4\"\n",
    )
    .unwrap();
    let summary = ingest_json(&store, "queries", &queries, 0);
    assert_eq!(summary["added"], 2, "{summary}");
    assert_eq!(summary["blobs_written"], 1);
    assert_eq!(verified_blobs(&store).len(), 1);
    let records = json_lines(&stdout(&run_expecting(
        curator(&store).args(["list", "assets", "--json"]),
        0,
    )));
    assert_eq!(records.len(), 2);
    for record in &records {
        assert_eq!(record["device_source"], "declared", "{record}");
        assert_eq!(record["device_model"], "Nexus 4");
        assert_eq!(
            record["camera_model"],
            Value::Null,
            "the file itself says nothing"
        );
    }

    // A volunteer file with a key it does not know is rejected by name, and the photos still go in.
    fs::write(queries.join("v07/volunteer.toml"), "phone = \"Nexus 4\"\n").unwrap();
    let summary = ingest_json(&store, "queries", &queries, 3);
    let reason = rejected_reason(&summary, "v07/volunteer.toml");
    assert!(reason.contains("phone"), "{reason}");
    assert_eq!(summary["duplicates"], 2);
}

#[test]
fn fatal_problems_exit_1_with_a_clear_message() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nowhere");
    let output = run_expecting(
        curator(&missing).args(["ingest", "models"]).arg(dir.path()),
        1,
    );
    assert!(
        stderr(&output).contains("run `curator init`"),
        "{}",
        stderr(&output)
    );
    assert!(!missing.exists(), "a failed open creates nothing");

    let store = dir.path().join("store");
    run_expecting(curator(&store).arg("init"), 0);
    let output = run_expecting(
        curator(&store).args(["ingest", "queries"]).arg(dir.path()),
        1,
    );
    assert!(
        stderr(&output).contains("catalogue is empty"),
        "{}",
        stderr(&output)
    );

    let output = run_expecting(
        curator(&store)
            .args(["ingest", "models"])
            .arg(dir.path().join("absent")),
        1,
    );
    assert!(
        stderr(&output).contains("not a folder"),
        "{}",
        stderr(&output)
    );
}

#[test]
fn catalogue_rows_are_rejected_by_line() {
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("store");
    run_expecting(curator(&store).arg("init"), 0);
    let csv = dir.path().join("products.csv");
    fs::write(
        &csv,
        "product_id,name,first_release\nprd001,Beans,SHORT-30\nprd002,Rice,SHORT-3O\nprd003,Tea,SHORT-100\n",
    )
    .unwrap();
    let output = run_expecting(
        curator(&store)
            .args(["ingest", "products", "--json"])
            .arg(&csv),
        3,
    );
    let summary: Value = serde_json::from_str(stdout(&output).trim()).unwrap();
    assert_eq!(summary["added"], 2);
    assert_eq!(summary["rejected"][0]["line"], 3);
    assert!(
        summary["rejected"][0]["reason"]
            .as_str()
            .unwrap()
            .contains("SHORT-3O")
    );

    fs::write(&csv, "id;name\n").unwrap();
    let output = run_expecting(curator(&store).args(["ingest", "products"]).arg(&csv), 1);
    assert!(
        stderr(&output).contains("line 1: expected the header"),
        "{}",
        stderr(&output)
    );
}

/// Kills ingest with SIGKILL at several points of a run, runs it again, and requires the
/// same records and blobs as an uninterrupted run, every blob hashing to its name.
#[test]
fn a_killed_ingest_run_again_ends_with_the_same_store() {
    let dir = tempfile::tempdir().unwrap();
    let products: Vec<u32> = (1..=12).collect();
    let models = dir.path().join("models");
    curator_testdata::write_model_tree(&models, &products, 320, 212).unwrap();

    let reference_dir = dir.path().join("reference");
    fs::create_dir_all(&reference_dir).unwrap();
    let reference = store_with_products(&reference_dir, &products);
    let started = Instant::now();
    ingest_json(&reference, "models", &models, 0);
    let full_run = started.elapsed();
    let expected = stored_records(&reference);
    let expected_blobs = verified_blobs(&reference);
    assert_eq!(expected.len(), 12 * 72);

    let mut interrupted = 0;
    for (trial, fraction) in [0.05, 0.2, 0.4, 0.6, 0.8, 0.95].into_iter().enumerate() {
        let trial_dir = dir.path().join(format!("trial-{trial}"));
        fs::create_dir_all(&trial_dir).unwrap();
        let store = store_with_products(&trial_dir, &products);
        let mut child = curator(&store)
            .args(["ingest", "models", "--json"])
            .arg(&models)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(full_run.mul_f64(fraction).max(Duration::from_millis(5)));
        // `Child::kill` is SIGKILL on Unix: no destructor, no cleanup runs.
        child.kill().unwrap();
        let status = child.wait().unwrap();
        if status.code().is_none() {
            interrupted += 1;
        }
        let summary = ingest_json(&store, "models", &models, 0);
        let added = summary["added"].as_u64().unwrap();
        let duplicates = summary["duplicates"].as_u64().unwrap();
        assert_eq!(added + duplicates, 12 * 72, "trial {trial}: {summary}");
        assert_eq!(
            stored_records(&store),
            expected,
            "trial {trial} ({fraction} of a run)"
        );
        assert_eq!(verified_blobs(&store), expected_blobs, "trial {trial}");
        assert_eq!(staging_files(&store), 0, "trial {trial}");
    }
    assert!(
        interrupted > 0,
        "no trial was killed before it finished ({full_run:?} per run)"
    );
}

#[test]
fn a_named_pipe_or_a_name_with_a_line_break_is_named_and_skipped() {
    let dir = tempfile::tempdir().unwrap();
    let store = store_with_products(dir.path(), &[1]);
    let queries = dir.path().join("queries");
    let folder = queries.join("v01/sighted/prd001");
    fs::create_dir_all(&folder).unwrap();
    fs::copy(
        fixtures().join("image-rs-jpeg-decoder/benches/tower.jpg"),
        folder.join("tower.jpg"),
    )
    .unwrap();
    // Opening a FIFO for reading waits for a writer that never comes: the ingest must not.
    let status = std::process::Command::new("mkfifo")
        .arg(folder.join("pipe.jpg"))
        .status()
        .expect("mkfifo runs");
    assert!(status.success());
    let summary = ingest_json(&store, "queries", &queries, 3);
    assert_eq!(summary["added"], 1, "{summary}");
    let reason = rejected_reason(&summary, "pipe.jpg");
    assert!(
        reason.contains("a named pipe (FIFO), not a regular file"),
        "{reason}"
    );

    // A name with a line break is refused too: it would break SHA256SUMS downstream.
    fs::copy(
        fixtures().join("image-rs-jpeg-decoder/benches/tower.jpg"),
        folder.join("two\nlines.jpg"),
    )
    .unwrap();
    let summary = ingest_json(&store, "queries", &queries, 3);
    let reason = rejected_reason(&summary, "lines.jpg");
    assert!(reason.contains("control character (U+000A)"), "{reason}");

    // `inspect` of the pipe itself says the same instead of hanging.
    let output = run_expecting(
        curator(&store).arg("inspect").arg(folder.join("pipe.jpg")),
        3,
    );
    let text = format!("{}{}", stdout(&output), stderr(&output));
    assert!(text.contains("not a regular file"), "{text}");
}

/// Whether this machine lets a test mount a small tmpfs in a mount namespace of its own (root,
/// or unprivileged user namespaces); where it does not, the full-disk test has nothing to run on.
fn private_tmpfs_available(dir: &Path) -> bool {
    let point = dir.join("probe");
    fs::create_dir_all(&point).unwrap();
    std::process::Command::new("unshare")
        .args(["--mount", "--map-root-user", "sh", "-c"])
        .arg(format!(
            "mount -t tmpfs -o size=64k tmpfs '{}'",
            point.display()
        ))
        .output()
        .is_ok_and(|o| o.status.success())
}

#[test]
fn a_full_disk_stops_the_ingest_with_exit_1_and_leaves_no_blob_unnamed() {
    let dir = tempfile::tempdir().unwrap();
    if !private_tmpfs_available(dir.path()) {
        eprintln!("skipped: this machine does not let a test mount a private tmpfs");
        return;
    }
    let store = store_with_products(dir.path(), &[1, 2, 3, 4]);
    let models = dir.path().join("models");
    curator_testdata::write_model_tree(&models, &[1, 2, 3, 4], 640, 480).unwrap();
    let tree_bytes: u64 = files_under(&models)
        .iter()
        .map(|p| fs::metadata(p).unwrap().len())
        .sum();
    // Room for the database and about a third of the pictures.
    let size_kib =
        (fs::metadata(store.join("curator.db")).unwrap().len() + tree_bytes / 3) / 1024 + 512;
    let small = dir.path().join("small");
    let out = dir.path().join("out");
    fs::create_dir_all(&small).unwrap();
    fs::create_dir_all(&out).unwrap();
    let bin = env!("CARGO_BIN_EXE_curator");
    let script = format!(
        "set -u
         mount -t tmpfs -o size={size_kib}k tmpfs '{small}'
         cp -a '{store}' '{small}/store'
         RUST_LOG=warn '{bin}' --store '{small}/store' ingest models --json '{models}' \
             >'{out}/ingest.json' 2>'{out}/ingest.err'
         echo $? >'{out}/ingest.code'
         '{bin}' --store '{small}/store' check --json >'{out}/check.json' 2>'{out}/check.err'
         echo $? >'{out}/check.code'
         '{bin}' --store '{small}/store' list assets --json | wc -l >'{out}/rows'",
        small = small.display(),
        store = store.display(),
        models = models.display(),
        out = out.display(),
    );
    let status = std::process::Command::new("unshare")
        .args(["--mount", "--map-root-user", "sh", "-c"])
        .arg(&script)
        .env_remove("CURATOR_STORE")
        .status()
        .unwrap();
    assert!(status.success());
    let read = |name: &str| fs::read_to_string(out.join(name)).unwrap();
    let stderr = read("ingest.err");
    assert_eq!(
        read("ingest.code").trim(),
        "1",
        "a full disk is not a bad file: {stderr}"
    );
    assert!(stderr.contains("is full"), "{stderr}");
    assert!(stderr.contains("free some space"), "{stderr}");
    // What did commit is whole, and nothing is stored that no row names.
    assert_eq!(read("check.code").trim(), "0", "{}", read("check.json"));
    let check: Value = serde_json::from_str(&read("check.json")).unwrap();
    assert_eq!(check["orphans"], Value::Array(vec![]), "{check}");
    assert_eq!(check["staging"], Value::Array(vec![]), "{check}");
    let rows: usize = read("rows").trim().parse().unwrap();
    assert!(rows < 4 * 72, "only part of the tree fitted: {rows} rows");
}
