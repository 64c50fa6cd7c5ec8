//! `curator demo`, the README's first command, on the sample shipped in the repository.

use crate::support::*;

#[test]
fn demo_builds_the_sample_store_and_a_second_run_adds_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("demo-store");
    let output = run_expecting(curator(&store).arg("demo").env("RUST_LOG", "info"), 0);
    let text = stdout(&output);
    assert!(text.contains("created the store"), "{text}");
    // Log lines piped to a file carry no colour codes.
    let log = String::from_utf8_lossy(&output.stderr);
    assert!(log.contains("computing a baseline"), "{log}");
    assert!(!log.contains('\u{1b}'), "{log}");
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

    served_coverage_matches_the_demo(&store, &text);
    served_releases_match_the_cli(&store);

    let again = stdout(&run_expecting(curator(&store).arg("demo"), 0));
    assert!(
        again.contains("models: 0 added, 214 already stored"),
        "{again}"
    );
    assert!(again.contains("release rsm-1.0.0: already made"), "{again}");
    assert_eq!(stored_records(&store), records);
}

/// `serve` on the demo's store checks the SHORT sample with the settings the demo kept in it
/// (the sample's 99×65 views), so its dashboard counts what the demo printed.
fn served_coverage_matches_the_demo(store: &std::path::Path, demo: &str) {
    use crate::server::{Server, client, token};
    let shown = stdout(&run_expecting(curator(store).args(["settings", "show"]), 0));
    assert!(shown.contains("the store's own"), "{shown}");
    assert!(shown.contains("view sizes        99x65\n"), "{shown}");
    let validation = demo
        .lines()
        .find(|l| l.contains("validation: "))
        .unwrap_or_else(|| panic!("no validation line in {demo}"));
    // "   validation: 3 products, 2 covered (all 36 views sound), …"
    let figures = validation
        .split("validation: ")
        .nth(1)
        .and_then(|rest| rest.split(" (").next())
        .unwrap()
        .to_string();
    let maintainer = token(store, "maintainer", "demo-check");
    let server = Server::start(store, &[]);
    let page = client()
        .get(format!("{}/", server.url))
        .bearer_auth(&maintainer)
        .send()
        .unwrap()
        .text()
        .unwrap();
    assert!(
        page.contains(&format!("{figures}. ")),
        "the dashboard says other than the demo's {figures:?}: {page}"
    );
    assert!(!page.contains("view-wrong-size"), "{page}");
}

/// The service publishes the demo's releases without a token, and its export download holds
/// exactly the files `curator export` wrote.
fn served_releases_match_the_cli(store: &std::path::Path) {
    use crate::server::{Server, client};
    let server = Server::start(store, &[]);
    let http = client();
    let releases: serde_json::Value = http
        .get(format!("{}/api/v1/releases", server.url))
        .send()
        .unwrap()
        .json()
        .unwrap();
    let names: Vec<&str> = releases["releases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["rsm-1.0.0", "short-1.0.0"], "{releases}");
    let shown: serde_json::Value = http
        .get(format!("{}/api/v1/releases/rsm-1.0.0", server.url))
        .send()
        .unwrap()
        .json()
        .unwrap();
    assert!(
        shown["benchmarks"]
            .as_array()
            .unwrap()
            .iter()
            .any(|b| b == "rsm-loo"),
        "{shown}"
    );
    let diff = http
        .get(format!(
            "{}/api/v1/releases/rsm-1.0.0/diff/rsm-1.0.0",
            server.url
        ))
        .send()
        .unwrap();
    assert_eq!(diff.status(), 200);
    let response = http
        .get(format!(
            "{}/api/v1/releases/rsm-1.0.0/exports/rsm-loo",
            server.url
        ))
        .send()
        .unwrap();
    assert_eq!(response.status(), 200);
    assert_eq!(
        response.headers()["content-type"].to_str().unwrap(),
        "application/x-tar"
    );
    // Another rendition: the sample's journeys are frames folders, so only 208x117 exists;
    // a malformed size is a bad request.
    let refused = |query: &str| {
        let answer = http
            .get(format!(
                "{}/api/v1/releases/rsm-1.0.0/exports/rsm-loo?rendition={query}",
                server.url
            ))
            .send()
            .unwrap();
        let status = answer.status().as_u16();
        let body: serde_json::Value = answer.json().unwrap();
        (status, body)
    };
    let (status, body) = refused("1024x576");
    assert_eq!(status, 422, "{body}");
    assert_eq!(body["error"]["code"], "rendition-not-available");
    let message = body["error"]["message"].as_str().unwrap();
    assert!(
        message.contains("C7-P01: ingested from a frames/ folder"),
        "{message}"
    );
    let (status, body) = refused("1024");
    assert_eq!(status, 400, "{body}");
    assert_eq!(body["error"]["code"], "bad-rendition");
    let dir = tempfile::tempdir().unwrap();
    let tar = dir.path().join("rsm-loo.tar");
    std::fs::write(&tar, response.bytes().unwrap()).unwrap();
    let untar = std::process::Command::new("tar")
        .arg("-xf")
        .arg(&tar)
        .arg("-C")
        .arg(dir.path())
        .status()
        .unwrap();
    assert!(untar.success());
    let downloaded = dir.path().join("rsm-1.0.0-rsm-loo");
    run_expecting(curator(store).arg("verify").arg(&downloaded), 0);
    let cli = store.join("exports/rsm-1.0.0-rsm-loo");
    let mut a: Vec<_> = files_under(&cli)
        .into_iter()
        .map(|p| p.strip_prefix(&cli).unwrap().to_path_buf())
        .collect();
    let mut b: Vec<_> = files_under(&downloaded)
        .into_iter()
        .map(|p| p.strip_prefix(&downloaded).unwrap().to_path_buf())
        .collect();
    a.sort();
    b.sort();
    assert_eq!(a, b, "the download holds other files than the CLI's export");
    let differing: Vec<_> = a
        .iter()
        .filter(|path| {
            std::fs::read(cli.join(path)).unwrap() != std::fs::read(downloaded.join(path)).unwrap()
        })
        .collect();
    assert!(differing.is_empty(), "files differ: {differing:?}");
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
        // A name outside the list is a usage error, found while the arguments are parsed.
        2,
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
