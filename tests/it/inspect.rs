//! `curator inspect`: the exiftool-like view of files, with no store.

use std::path::PathBuf;

use serde_json::Value;
use sha2::Digest;

use crate::support::*;

const FIELDS: [&str; 18] = [
    "path",
    "sha256",
    "bytes",
    "media_type",
    "width",
    "height",
    "orientation",
    "camera_make",
    "camera_model",
    "captured_at",
    "captured_at_offset",
    "captured_at_utc",
    "gps_latitude",
    "gps_longitude",
    "gps_altitude_m",
    "warnings",
    "error",
    // Not a field: stands for "no other keys".
    "",
];

fn image_fixtures() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = files_under(&fixtures())
        .into_iter()
        .filter(|p| p.extension().is_some_and(|e| e == "jpg"))
        .collect();
    files.sort();
    files
}

#[test]
fn json_has_every_field_for_every_file_in_order() {
    let files = image_fixtures();
    assert!(
        files.len() >= 50,
        "the fixtures are in the repository ({} found)",
        files.len()
    );
    let output = run(curator(std::path::Path::new("unused"))
        .args(["inspect", "--json"])
        .args(&files));
    // Some fixtures are not readable images: the run reports them and exits 3.
    assert_eq!(output.status.code(), Some(3), "{}", stderr(&output));
    let reports = json_lines(&stdout(&output));
    assert_eq!(reports.len(), files.len());
    let expected_keys: Vec<&str> = FIELDS.iter().copied().filter(|k| !k.is_empty()).collect();
    for (report, file) in reports.iter().zip(&files) {
        let object = report.as_object().unwrap();
        let mut keys: Vec<&str> = object.keys().map(String::as_str).collect();
        keys.sort_unstable();
        let mut wanted = expected_keys.clone();
        wanted.sort_unstable();
        assert_eq!(keys, wanted, "{}", file.display());
        assert_eq!(report["path"], file.to_str().unwrap());
        let bytes = std::fs::read(file).unwrap();
        assert_eq!(report["bytes"], bytes.len());
        let digest: String = sha2::Sha256::digest(&bytes)
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        assert_eq!(report["sha256"], digest);
        // A malformed file gets a reason; an odd one, warnings; never silence and a wrong value.
        if report["media_type"].is_null() {
            assert!(report["error"].is_string(), "{report}");
        }
    }
}

#[test]
fn phone_photo_fields_and_the_text_form() {
    let nokia = fixtures().join("ianare-exif-samples/jpg/mobile/HMD_Nokia_8.3_5G.jpg");
    let output = run_expecting(
        curator(std::path::Path::new("unused"))
            .args(["inspect", "--json"])
            .arg(&nokia),
        0,
    );
    let report: Value = serde_json::from_str(stdout(&output).trim()).unwrap();
    assert_eq!(report["media_type"], "image/jpeg");
    assert_eq!(report["camera_make"], "HMD Global");
    assert_eq!(report["camera_model"], "Nokia 8.3 5G");
    assert_eq!(report["captured_at_offset"], "+03:00");
    let local = report["captured_at"].as_str().unwrap();
    let utc = report["captured_at_utc"].as_str().unwrap();
    assert!(utc.ends_with('Z'), "{utc}");
    assert_ne!(&local[..13], &utc[..13], "three hours apart");

    let output = run_expecting(
        curator(std::path::Path::new("unused"))
            .arg("inspect")
            .arg(&nokia),
        0,
    );
    let text = stdout(&output);
    assert!(text.contains("HMD Global / Nokia 8.3 5G"), "{text}");
    assert!(text.contains("+03:00"), "{text}");

    let empty = fixtures().join("image-rs-jpeg-decoder/tests/crashtest/images/empty.jpg");
    let output = run_expecting(
        curator(std::path::Path::new("unused"))
            .arg("inspect")
            .arg(&empty),
        3,
    );
    assert!(stdout(&output).contains("error:"), "{}", stdout(&output));
}

#[test]
fn folders_need_recursive_and_then_list_their_files_in_order() {
    let folder = fixtures().join("ianare-exif-samples/jpg/orientation");
    let output = run_expecting(
        curator(std::path::Path::new("unused"))
            .args(["inspect", "--json"])
            .arg(&folder),
        3,
    );
    let report = &json_lines(&stdout(&output))[0];
    assert!(
        report["error"].as_str().unwrap().contains("--recursive"),
        "{report}"
    );

    let output = run_expecting(
        curator(std::path::Path::new("unused"))
            .args(["inspect", "--json", "--recursive"])
            .arg(&folder),
        0,
    );
    let paths: Vec<String> = json_lines(&stdout(&output))
        .iter()
        .map(|r| r["path"].as_str().unwrap().to_string())
        .collect();
    let mut sorted = paths.clone();
    sorted.sort();
    assert_eq!(paths, sorted);
    assert_eq!(
        paths.len(),
        12,
        "landscape 1-8 and portrait 1, 3, 6, 8: {paths:?}"
    );
    let orientations: Vec<u64> = json_lines(&stdout(&output))
        .iter()
        .filter_map(|r| r["orientation"].as_u64())
        .collect();
    assert_eq!(&orientations[..8], &[1, 2, 3, 4, 5, 6, 7, 8]);
}
