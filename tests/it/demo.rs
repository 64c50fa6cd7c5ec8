//! `curator demo`, the README's first command, on the sample shipped in the repository.

use crate::support::*;

#[test]
fn demo_builds_the_sample_store_and_a_second_run_adds_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("demo-store");
    let output = run_expecting(curator(&store).arg("demo"), 0);
    let text = stdout(&output);
    assert!(text.contains("created the store"), "{text}");
    assert!(text.contains("models: 214 added"), "{text}");
    assert!(
        text.contains("rejected"),
        "the sample holds a broken photo to show the report: {text}"
    );
    assert!(
        text.contains("journey C7-P01: stored as journey 1"),
        "{text}"
    );
    assert!(text.contains("(estimated, confidence"), "{text}");
    for report in ["C7-P01-alignment.csv", "C7-P01-alignment.svg"] {
        assert!(
            store.join("reports").join(report).is_file(),
            "{report} is written"
        );
    }
    let records = stored_records(&store);
    assert!(records.len() > 214, "{} records", records.len());
    verified_blobs(&store);

    // The demo ends with a release of each dataset and an export of one benchmark of each.
    assert!(text.contains("release short-1.0.0:"), "{text}");
    assert!(text.contains("release rsm-1.0.0:"), "{text}");
    for (export, roles) in [
        ("short-1.0.0-short30-st-sg", ["train", "test"]),
        ("rsm-1.0.0-rsm-loo", ["query", "database"]),
    ] {
        let dir = store.join("exports").join(export);
        assert!(text.contains(&dir.display().to_string()), "{text}");
        run_expecting(curator(&store).arg("verify").arg(&dir), 0);
        // The reference Croissant loader reads every row of every split table.
        if let Some(records) = mlcroissant_records(&dir.join("metadata.json")) {
            for role in roles {
                let rows: u64 = files_under(&dir.join("splits"))
                    .iter()
                    .filter(|p| p.file_name().unwrap() == format!("{role}.csv").as_str())
                    .map(|p| std::fs::read_to_string(p).unwrap().lines().count() as u64 - 1)
                    .sum();
                assert_eq!(
                    records.get(role),
                    Some(&rows),
                    "{export} {role}: {records:?}"
                );
            }
        }
    }
    assert!(
        store
            .join("exports/rsm-1.0.0-rsm-loo/splits/C7-P02/database.csv")
            .is_file()
    );

    let again = stdout(&run_expecting(curator(&store).arg("demo"), 0));
    assert!(
        again.contains("models: 0 added, 214 already stored"),
        "{again}"
    );
    assert!(again.contains("release rsm-1.0.0: already made"), "{again}");
    assert_eq!(stored_records(&store), records);
}

#[test]
fn an_export_that_fails_leaves_nothing_behind() {
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("store");
    run_expecting(curator(&store).arg("demo"), 0);
    // Damage the stored bytes of one released query.
    let listing = run_expecting(curator(&store).args(["list", "assets", "--json"]), 0);
    let still = json_lines(&stdout(&listing))
        .into_iter()
        .find(|r| r["path"] == "v01/sighted/prd001/IMG_0002.jpg")
        .expect("the sample's HTC photo");
    let blob = store.join(still["blob_path"].as_str().unwrap());
    let mut bytes = std::fs::read(&blob).unwrap();
    bytes[100] ^= 0xff;
    std::fs::write(&blob, bytes).unwrap();

    let exports = dir.path().join("exports");
    let out = exports.join("st-sg");
    let failed = run_expecting(
        curator(&store)
            .args([
                "export",
                "short-1.0.0",
                "--benchmark",
                "short30-st-sg",
                "--out",
            ])
            .arg(&out),
        1,
    );
    let message = stderr(&failed);
    assert!(
        message.contains("v01/sighted/prd001/IMG_0002.jpg") && message.contains("damaged"),
        "{message}"
    );
    let left: Vec<_> = std::fs::read_dir(&exports)
        .map(|d| d.filter_map(|e| e.ok()).map(|e| e.file_name()).collect())
        .unwrap_or_default();
    assert!(left.is_empty(), "the failed export left {left:?}");

    // Other refusals name what was wrong.
    let wrong = run_expecting(
        curator(&store)
            .args(["export", "short-1.0.0", "--benchmark", "rsm-loo", "--out"])
            .arg(&out),
        1,
    );
    assert!(
        stderr(&wrong).contains("rsm-loo is a benchmark of RSM"),
        "{}",
        stderr(&wrong)
    );
    let unknown = run_expecting(
        curator(&store)
            .args(["export", "short-1.0.0", "--benchmark", "short30", "--out"])
            .arg(&out),
        1,
    );
    assert!(
        stderr(&unknown).contains("short30-st-sg"),
        "{}",
        stderr(&unknown)
    );
    let existing = store.join("exports/rsm-1.0.0-rsm-loo");
    let exists = run_expecting(
        curator(&store)
            .args(["export", "rsm-1.0.0", "--benchmark", "rsm-loo", "--out"])
            .arg(&existing),
        1,
    );
    assert!(
        stderr(&exists).contains("already exists"),
        "{}",
        stderr(&exists)
    );
}
