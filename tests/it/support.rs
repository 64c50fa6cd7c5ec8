//! Shared helpers: running the binary, building trees, reading a store back.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;
use sha2::Digest;

/// The third-party fixtures copied into the repository (see their SOURCES.md).
pub fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/third-party")
}

/// A `curator` command with the store given and no inherited store setting.
pub fn curator(store: &Path) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_curator"));
    command
        .arg("--store")
        .arg(store)
        .env_remove("CURATOR_STORE")
        .env("RUST_LOG", "warn");
    command
}

/// Runs a command, returning its output; panics with stderr if it could not start.
pub fn run(command: &mut Command) -> Output {
    command.output().expect("the curator binary runs")
}

pub fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

pub fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// Runs and requires exit status `code`.
#[track_caller]
pub fn run_expecting(command: &mut Command, code: i32) -> Output {
    let output = run(command);
    assert_eq!(
        output.status.code(),
        Some(code),
        "expected exit {code}\nstdout:\n{}\nstderr:\n{}",
        stdout(&output),
        stderr(&output)
    );
    output
}

/// The one JSON document a command printed on stdout.
pub fn json_of(output: &Output) -> Value {
    serde_json::from_str(stdout(output).trim()).expect("one JSON document")
}

/// A JSON file, read.
pub fn read_json(path: &Path) -> Value {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_slice(&bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// One JSON value per non-empty line.
pub fn json_lines(text: &str) -> Vec<Value> {
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("not JSON ({e}): {l}")))
        .collect()
}

/// A fresh store with the catalogue of `products` (numbers, 1 → prd001).
pub fn store_with_products(dir: &Path, products: &[u32]) -> PathBuf {
    let store = dir.join("store");
    run_expecting(curator(&store).arg("init"), 0);
    let catalogue = dir.join("products.csv");
    curator_testdata::write_products_csv_for(&catalogue, products).unwrap();
    run_expecting(
        curator(&store).args(["ingest", "products"]).arg(&catalogue),
        0,
    );
    store
}

/// Everything `list assets --json` says, minus the run-specific ids, sorted: two stores
/// holding the same records give equal values.
pub fn stored_records(store: &Path) -> Vec<String> {
    let output = run_expecting(curator(store).args(["list", "assets", "--json"]), 0);
    let mut records: Vec<String> = json_lines(&stdout(&output))
        .into_iter()
        .map(|mut record| {
            record.as_object_mut().unwrap().remove("asset_id");
            record.to_string()
        })
        .collect();
    records.sort();
    records
}

/// The hashes of every blob file in the store, after checking that each hashes to its name.
#[track_caller]
pub fn verified_blobs(store: &Path) -> BTreeSet<String> {
    let mut names = BTreeSet::new();
    let root = store.join("blobs/sha256");
    for prefix in std::fs::read_dir(&root).unwrap() {
        let prefix = prefix.unwrap();
        for blob in std::fs::read_dir(prefix.path()).unwrap() {
            let blob = blob.unwrap();
            let name = format!(
                "{}{}",
                prefix.file_name().to_string_lossy(),
                blob.file_name().to_string_lossy()
            );
            let digest = sha2::Sha256::digest(std::fs::read(blob.path()).unwrap());
            let actual: String = digest.iter().map(|b| format!("{b:02x}")).collect();
            assert_eq!(
                actual,
                name,
                "blob {} does not hash to its name",
                blob.path().display()
            );
            names.insert(name);
        }
    }
    names
}

/// Files left in the store's staging folder.
pub fn staging_files(store: &Path) -> usize {
    std::fs::read_dir(store.join("tmp")).map_or(0, |d| d.count())
}

/// Every file under `root`, at any depth.
pub fn files_under(root: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(root).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            out.extend(files_under(&path));
        } else {
            out.push(path);
        }
    }
    out
}

/// Loads an export's `metadata.json` with the reference Croissant loader, `mlcroissant`, and
/// returns the records it reads per record set, or `None` when python3 cannot import it here
/// (CI installs it, and there its absence fails the test).
pub fn mlcroissant_records(metadata: &Path) -> Option<std::collections::BTreeMap<String, u64>> {
    const LOAD: &str = "import json, sys\nimport mlcroissant as mlc\n\
        ds = mlc.Dataset(sys.argv[1])\n\
        counts = {rs.uuid: sum(1 for _ in ds.records(rs.uuid)) for rs in ds.metadata.record_sets}\n\
        issues = ds.metadata.ctx.issues\n\
        print(json.dumps({'counts': counts, 'errors': sorted(issues.errors)}))\n";
    let available = Command::new("python3")
        .args(["-c", "import mlcroissant"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !available {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must have mlcroissant installed (.ci/run installs it)"
        );
        eprintln!("skipping the Croissant check: python3 cannot import mlcroissant");
        return None;
    }
    let output = Command::new("python3")
        .args(["-c", LOAD])
        .arg(metadata)
        .output()
        .expect("python3 runs");
    assert!(
        output.status.success(),
        "mlcroissant could not load {}: {}",
        metadata.display(),
        String::from_utf8_lossy(&output.stderr)
    );
    let report: Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(report["errors"], serde_json::json!([]), "{report}");
    Some(
        report["counts"]
            .as_object()
            .unwrap()
            .iter()
            .map(|(k, v)| (k.clone(), v.as_u64().unwrap()))
            .collect(),
    )
}

/// The rows of a CSV table, each a map from column to value.
pub fn read_table(path: &Path) -> Vec<BTreeMap<String, String>> {
    let mut reader = csv::Reader::from_path(path).unwrap();
    let headers = reader.headers().unwrap().clone();
    reader
        .records()
        .map(|r| {
            let r = r.unwrap();
            headers
                .iter()
                .zip(r.iter())
                .map(|(h, v)| (h.to_string(), v.to_string()))
                .collect()
        })
        .collect()
}

/// The tags exiftool finds in a file whose names contain one of `words` (lower case), e.g.
/// GPS, serial-number and owner tags.
pub fn exiftool_tags(path: &Path, words: &[&str]) -> Vec<String> {
    let output = Command::new("exiftool")
        .args(["-j", "-a", "-G1", "-s"])
        .arg(path)
        .output()
        .expect("exiftool is installed");
    let parsed: Value = serde_json::from_slice(&output.stdout).unwrap();
    parsed[0]
        .as_object()
        .unwrap()
        .keys()
        .filter(|k| {
            let k = k.to_lowercase();
            words.iter().any(|w| k.contains(w))
        })
        .cloned()
        .collect()
}
