//! Tests of the metadata reader: against exiftool on the third-party fixtures, against explicit
//! expectations per tricky fixture (so they mean something without exiftool), against files
//! built here for the formats no fixture covers (PNG, WebP, GIF, TIFF, a HEIF with EXIF) and for
//! EXIF edge cases, and a deterministic mutation loop that must never panic.

use std::io::Cursor;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use curator_schema::MediaMetadata;
use serde_json::{Value as Json, json};

use super::{describe, describe_path};

const FIXTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/fixtures/third-party");

fn fixture(relative: &str) -> PathBuf {
    Path::new(FIXTURES).join(relative)
}

/// Every image and video fixture, sorted (SOURCES.md and SHA256SUMS are not fixtures).
fn all_fixtures() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = walkdir::WalkDir::new(FIXTURES)
        .into_iter()
        .filter_map(Result::ok)
        .filter(|e| e.file_type().is_file())
        .map(|e| e.into_path())
        .filter(|p| {
            matches!(
                p.extension().and_then(|e| e.to_str()),
                Some("jpg" | "mp4" | "mov" | "3gp" | "heic")
            )
        })
        .collect();
    files.sort();
    assert!(
        files.len() >= 62,
        "expected the 62 copied fixtures under {FIXTURES}, found {}",
        files.len()
    );
    files
}

fn describe_bytes(bytes: &[u8]) -> MediaMetadata {
    describe(&mut Cursor::new(bytes), bytes.len() as u64)
}

fn name_of(path: &Path) -> String {
    path.strip_prefix(FIXTURES)
        .unwrap_or(path)
        .display()
        .to_string()
}

// ---------------------------------------------------------------------------------------------
// 1. Agreement with exiftool
// ---------------------------------------------------------------------------------------------

/// A field where we knowingly differ from exiftool on a fixture, and the warning of ours that
/// must be there to say why.
struct Justified {
    file: &'static str,
    field: &'static str,
    warning: &'static str,
    reason: &'static str,
}

/// Our null where exiftool has a value.
const WE_DROP: &[Justified] = &[
    Justified {
        file: "drewnoakes-metadata-extractor-images/jpg/Samsung_GT-I9000_Galaxy_S.jpg",
        field: "gps",
        warning: "null island",
        reason: "GPS is 0,0 with altitude 0: a phone without a fix, not a place",
    },
    Justified {
        file: "drewnoakes-metadata-extractor-images/jpg/Issue_308.jpg",
        field: "gps",
        warning: "null island",
        reason: "GPS is 0,0 with altitude 0 beside a fake Make/Model: no real fix",
    },
];

/// Our value where exiftool has none.
const WE_ADD: &[Justified] = &[Justified {
    file: "python-pillow-Pillow/Tests/images/hopper_bad_exif.jpg",
    field: "orientation",
    warning: "exif block is damaged (truncated IFD)",
    reason: "IFD0 declares 32 entries but the block holds 11; exiftool drops the whole IFD, \
             kamadak-exif keeps the 11 intact entries, of which Orientation=1 is one",
}];

fn justified(list: &'static [Justified], file: &str, field: &str) -> Option<&'static Justified> {
    let field = if field.starts_with("gps_") {
        "gps"
    } else {
        field
    };
    list.iter().find(|j| j.file == file && j.field == field)
}

fn exiftool_text(value: &Json) -> Option<String> {
    match value {
        Json::String(s) => Some(s.clone()),
        Json::Number(n) => Some(n.to_string()),
        _ => None,
    }
}

/// exiftool's DateTimeOriginal (+ SubSecTimeOriginal) in our `captured_at` form.
fn exiftool_captured_at(record: &Json) -> Option<String> {
    let raw = exiftool_text(&record["EXIF:DateTimeOriginal"])?;
    if raw.len() < 19 || !raw.is_ascii() {
        return Some(format!("unparseable {raw}"));
    }
    let (main, rest) = raw.split_at(19);
    let mut text = format!(
        "{}-{}-{}T{}",
        &main[0..4],
        &main[5..7],
        &main[8..10],
        &main[11..19]
    );
    text.push_str(rest);
    if rest.is_empty()
        && let Some(subsec) = exiftool_text(&record["EXIF:SubSecTimeOriginal"])
    {
        text.push('.');
        text.push_str(&subsec);
    }
    Some(text)
}

#[test]
fn agrees_with_exiftool() {
    let mut files = all_fixtures();
    // The built files too, so that the PNG, WebP, TIFF and HEIF readers (no fixture has those
    // formats with EXIF) are checked against an independent reader as well.
    let built = tempfile::tempdir().expect("temporary folder");
    let tiff = build::sample_tiff();
    for (name, bytes) in [
        ("built.jpg", build::jpeg(&tiff)),
        ("built.png", build::png(&tiff)),
        ("built.webp", build::webp_lossless(&tiff)),
        ("built-lossy.webp", build::webp_lossy()),
        ("built.tif", tiff.clone()),
        ("built.heic", build::heif(&tiff)),
    ] {
        let path = built.path().join(name);
        std::fs::write(&path, bytes).expect("built file writes");
        files.push(path);
    }
    let tags = [
        "-File:MIMEType",
        "-File:ImageWidth",
        "-File:ImageHeight",
        "-PNG:ImageWidth",
        "-PNG:ImageHeight",
        "-RIFF:ImageWidth",
        "-RIFF:ImageHeight",
        "-EXIF:ImageWidth",
        "-EXIF:ImageHeight",
        "-EXIF:Make",
        "-EXIF:Model",
        "-EXIF:Orientation",
        "-EXIF:DateTimeOriginal",
        "-EXIF:SubSecTimeOriginal",
        "-EXIF:OffsetTimeOriginal",
        "-EXIF:GPSAltitude",
        "-Composite:GPSLatitude",
        "-Composite:GPSLongitude",
        "-Composite:GPSAltitude",
    ];
    let output = match Command::new("exiftool")
        .args(["-n", "-json", "-G"])
        .args(tags)
        .args(&files)
        .output()
    {
        Ok(output) => output,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            if std::env::var_os("CI").is_some() {
                panic!(
                    "exiftool is not on PATH; CI must install it (Debian libimage-exiftool-perl)"
                );
            }
            eprintln!("skipping agrees_with_exiftool: exiftool is not on PATH");
            return;
        }
        Err(e) => panic!("cannot run exiftool: {e}"),
    };
    // exiftool exits 1 when a file has an error (empty.jpg), but still prints every record.
    let records: Vec<Json> = serde_json::from_slice(&output.stdout).unwrap_or_else(|e| {
        panic!(
            "exiftool printed no JSON ({e}); stderr: {}",
            String::from_utf8_lossy(&output.stderr)
        )
    });
    assert_eq!(
        records.len(),
        files.len(),
        "exiftool should print one record per file"
    );
    let built_prefix = built.path().to_path_buf();

    let mut failures = Vec::new();
    let mut compared = 0usize;
    let mut used_justifications = Vec::new();
    for record in &records {
        let path = PathBuf::from(record["SourceFile"].as_str().expect("SourceFile"));
        let file = match path.strip_prefix(&built_prefix) {
            Ok(name) => format!("built/{}", name.display()),
            Err(_) => name_of(&path),
        };
        let ours = describe_path(&path);
        let ours_json = serde_json::to_value(&ours).expect("metadata serialises");
        let mut check = |field: &str, theirs: Option<Json>, tolerance: Option<f64>| {
            let mine = ours_json[field].clone();
            match (theirs, mine.is_null()) {
                (None, true) => {}
                (None, false) => match justified(WE_ADD, &file, field) {
                    Some(j) if ours.warnings.iter().any(|w| w.contains(j.warning)) => {
                        used_justifications.push(format!("{file} {field}: {}", j.reason));
                    }
                    _ => {
                        failures.push(format!("{file}: {field} is {mine} here, exiftool has none"))
                    }
                },
                (Some(theirs), true) => match justified(WE_DROP, &file, field) {
                    Some(j) if ours.warnings.iter().any(|w| w.contains(j.warning)) => {
                        used_justifications.push(format!("{file} {field}: {}", j.reason));
                    }
                    _ => failures.push(format!(
                        "{file}: {field} is null here, exiftool has {theirs}"
                    )),
                },
                (Some(theirs), false) => {
                    compared += 1;
                    let same = match tolerance {
                        Some(tolerance) => match (theirs.as_f64(), mine.as_f64()) {
                            (Some(a), Some(b)) => (a - b).abs() <= tolerance,
                            _ => false,
                        },
                        None => theirs == mine,
                    };
                    if !same {
                        failures.push(format!(
                            "{file}: {field} is {mine} here, exiftool has {theirs}"
                        ));
                    }
                }
            }
        };
        let text = |tag: &str| exiftool_text(&record[tag]).map(Json::String);
        let number = |tag: &str| record[tag].as_f64().map(Json::from);

        // exiftool names a type for every file it recognises, broken or not.
        if record.get("File:MIMEType").is_some() || ours.media_type.is_some() {
            check("media_type", text("File:MIMEType"), None);
        }
        // Videos: only the media type is read here; their metadata is a later issue.
        // Files we reject: exiftool reports what the headers claim, which is what we refuse.
        if ours.is_video() || ours.error.is_some() {
            continue;
        }
        // exiftool files the header's size under the format's group; for TIFF it is IFD0's.
        // (IFD0's size in a JPEG is often the camera's original, not this file's.)
        let size = |dimension: &str| {
            let mut groups = vec!["File", "PNG", "RIFF"];
            if ours.media_type.as_deref() == Some("image/tiff") {
                groups.push("EXIF");
            }
            groups
                .iter()
                .find_map(|g| record[format!("{g}:{dimension}").as_str()].as_u64())
                .map(Json::from)
        };
        check("width", size("ImageWidth"), None);
        check("height", size("ImageHeight"), None);
        check("camera_make", text("EXIF:Make"), None);
        check("camera_model", text("EXIF:Model"), None);
        check(
            "orientation",
            record["EXIF:Orientation"].as_u64().map(Json::from),
            None,
        );
        check(
            "captured_at",
            exiftool_captured_at(record).map(Json::String),
            None,
        );
        check("captured_at_offset", text("EXIF:OffsetTimeOriginal"), None);
        check("gps_latitude", number("Composite:GPSLatitude"), Some(1e-6));
        check(
            "gps_longitude",
            number("Composite:GPSLongitude"),
            Some(1e-6),
        );
        // exiftool makes Composite:GPSAltitude only with a GPSAltitudeRef; without one EXIF
        // says the default is 0 (above sea level), so the plain EXIF value is the comparison.
        let altitude = number("Composite:GPSAltitude").or_else(|| number("EXIF:GPSAltitude"));
        check("gps_altitude_m", altitude, Some(1e-6));
    }
    for line in &used_justifications {
        eprintln!("justified difference: {line}");
    }
    eprintln!(
        "compared {compared} values with exiftool over {} files",
        records.len()
    );
    assert!(
        failures.is_empty(),
        "disagreements with exiftool:\n{}",
        failures.join("\n")
    );
    assert!(
        compared > 200,
        "only {compared} values were compared; is exiftool reading the files?"
    );
    // Every listed justification must still be needed, or the list hides nothing and lies.
    for j in WE_DROP.iter().chain(WE_ADD) {
        assert!(
            used_justifications
                .iter()
                .any(|u| u.starts_with(&format!("{} {}", j.file, j.field))),
            "justification no longer used: {} {}",
            j.file,
            j.field
        );
    }
}

// ---------------------------------------------------------------------------------------------
// 2. Explicit expectations per fixture
// ---------------------------------------------------------------------------------------------

/// Compares the keys of `expected` with `meta`; floats to 1e-6. Extra keys:
/// `error` (a substring of the error), `warning` (a substring of some warning),
/// `no_warnings` (true: none at all).
fn check_expectations(name: &str, meta: &MediaMetadata, expected: &Json) -> Vec<String> {
    let actual = serde_json::to_value(meta).expect("metadata serialises");
    let mut failures = Vec::new();
    for (key, want) in expected.as_object().expect("expectations are objects") {
        match key.as_str() {
            "error" => {
                let ok = match (want, &meta.error) {
                    (Json::Null, None) => true,
                    (Json::String(part), Some(error)) => error.contains(part.as_str()),
                    _ => false,
                };
                if !ok {
                    failures.push(format!(
                        "{name}: error should be {want}, is {:?}",
                        meta.error
                    ));
                }
            }
            "warning" => {
                let part = want.as_str().expect("warning is a string");
                if !meta.warnings.iter().any(|w| w.contains(part)) {
                    failures.push(format!(
                        "{name}: no warning contains {part:?}; warnings: {:?}",
                        meta.warnings
                    ));
                }
            }
            "no_warnings" => {
                if !meta.warnings.is_empty() {
                    failures.push(format!(
                        "{name}: expected no warnings, got {:?}",
                        meta.warnings
                    ));
                }
            }
            field => {
                let have = &actual[field];
                let same = match (want.as_f64(), have.as_f64()) {
                    (Some(a), Some(b)) if want.is_f64() => (a - b).abs() <= 1e-6,
                    _ => want == have,
                };
                if !same {
                    failures.push(format!("{name}: {field} should be {want}, is {have}"));
                }
            }
        }
    }
    failures
}

#[test]
fn fixtures_match_explicit_expectations() {
    let cases: Vec<(&str, Json)> = vec![
        (
            "image-rs-jpeg-decoder/benches/tower.jpg",
            json!({
            "media_type": "image/jpeg", "width": 512, "height": 512, "orientation": null,
            "camera_make": "OnePlus", "camera_model": "ONEPLUS A5010",
            "captured_at": "2019-11-09T10:59:36.602695", "captured_at_offset": null, "captured_at_utc": null,
            "gps_latitude": 48.8545535833333, "gps_longitude": 2.30029002777778, "gps_altitude_m": 76.711,
            "error": null, "no_warnings": true }),
        ),
        (
            "ianare-exif-samples/jpg/mobile/HMD_Nokia_8.3_5G.jpg",
            json!({
            "width": 4608, "height": 1976, "camera_make": "HMD Global", "camera_model": "Nokia 8.3 5G",
            "captured_at": "2022-08-14T14:12:31", "captured_at_offset": "+03:00",
            "captured_at_utc": "2022-08-14T11:12:31Z",
            "gps_latitude": 60.1467055555556, "gps_longitude": 24.9067722222222, "gps_altitude_m": null,
            "error": null, "no_warnings": true }),
        ),
        (
            "drewnoakes-metadata-extractor-images/jpg/HTC_Desire.jpg",
            json!({
            "width": 776, "height": 909, "orientation": 1, "camera_model": "HTC Desire",
            "captured_at": "2011-05-06T09:59:48",
            "gps_latitude": 45.5006666666667, "gps_longitude": 9.11033333333333, "gps_altitude_m": 217.0,
            "error": null, "no_warnings": true }),
        ),
        (
            "drewnoakes-metadata-extractor-images/jpg/Samsung_GT-I9000_Galaxy_S.jpg",
            json!({
            "width": 640, "height": 480, "orientation": 6, "camera_make": "SAMSUNG",
            "gps_latitude": null, "gps_longitude": null, "gps_altitude_m": null,
            "warning": "GPS position is 0,0 (null island), treated as unknown", "error": null }),
        ),
        (
            "drewnoakes-metadata-extractor-images/jpg/Issue_308.jpg",
            json!({
            "width": 2048, "height": 1536, "camera_make": "456", "camera_model": "123",
            "gps_latitude": null, "warning": "skipped 2 stray bytes", "error": null }),
        ),
        (
            "drewnoakes-metadata-extractor-images/jpg/Samsung_SM-J327T1.jpg",
            json!({
            "width": 2576, "height": 1932, "orientation": 6,
            "captured_at": "2019-09-26T16:38:00.0532", "error": null }),
        ),
        (
            "drewnoakes-metadata-extractor-images/jpg/Nokia_3110c.jpg",
            json!({
            "camera_make": "Nokia", "camera_model": "3110c", "captured_at": null, "error": null }),
        ),
        (
            "ianare-exif-samples/jpg/tests/87_OSError.jpg",
            json!({
            "gps_latitude": 43.7855944333333, "gps_longitude": 11.2346194333333, "gps_altitude_m": 42.123,
            "captured_at": "2005-12-14T14:39:47", "error": null }),
        ),
        (
            "ianare-exif-samples/jpg/gps/DSCN0010.jpg",
            json!({
            "gps_latitude": 43.4674483333333, "gps_longitude": 11.8851266666639, "gps_altitude_m": null,
            "error": null }),
        ),
        (
            "ianare-exif-samples/jpg/Canon_40D.jpg",
            json!({
            "width": 100, "height": 68, "captured_at": "2008-05-30T15:56:01.00", "error": null }),
        ),
        (
            "ianare-exif-samples/jpg/tests/45-gps_ifd.jpg",
            json!({
            "camera_make": "Polyphony Digital Inc.", "gps_latitude": null,
            "warning": "exif block is damaged (invalid pointer)", "error": null }),
        ),
        (
            "ianare-exif-samples/jpg/tests/67-0_length_string.jpg",
            json!({
            "camera_model": "SM-G930F", "gps_latitude": 51.025, "gps_altitude_m": 340.0, "error": null }),
        ),
        (
            "mapillary-mapillary_tools/tests/unit/data/test_exif.jpg",
            json!({
            "orientation": 2, "camera_model": "Legend", "captured_at": "2018-06-26T17:46:33.847",
            "gps_latitude": 35.9125166666667, "gps_longitude": 14.4988055555556, "gps_altitude_m": 69.0,
            "error": null, "no_warnings": true }),
        ),
        (
            "mapillary-mapillary_tools/tests/unit/data/corrupt_exif.jpg",
            json!({
            "captured_at": "2016-07-07T21:42:20.683670",
            "gps_latitude": 48.0810453000028, "gps_longitude": -1.6678410999975, "error": null }),
        ),
        (
            "python-pillow-Pillow/Tests/images/empty_gps_ifd.jpg",
            json!({
            "orientation": 6, "camera_model": "Redmi Note 9S", "gps_latitude": null,
            "gps_altitude_m": null, "error": null, "no_warnings": true }),
        ),
        (
            "python-pillow-Pillow/Tests/images/exif_gps_typeerror.jpg",
            json!({
            "width": 800, "height": 531, "gps_latitude": null,
            "warning": "exif block is damaged (invalid pointer)", "error": null }),
        ),
        (
            "python-pillow-Pillow/Tests/images/multiple_exif.jpg",
            json!({
            "width": 1, "height": 1, "warning": "exif block is split over 2 APP1 segments", "error": null }),
        ),
        (
            "python-pillow-Pillow/Tests/images/hopper_bad_exif.jpg",
            json!({
            "width": 500, "warning": "exif block is damaged (truncated IFD)", "error": null }),
        ),
        (
            "python-pillow-Pillow/Tests/images/invalid-exif.jpg",
            json!({
            "width": 200, "warning": "exif block cannot be read: invalid TIFF byte order", "error": null }),
        ),
        (
            "python-pillow-Pillow/Tests/images/truncated_exif_dpi.jpg",
            json!({
            "width": 480, "height": 640, "warning": "exif block cannot be read", "error": null }),
        ),
        (
            "python-pillow-Pillow/Tests/images/junk_jpeg_header.jpg",
            json!({
            "width": 1024, "height": 768, "warning": "skipped 5 stray bytes", "error": null }),
        ),
        (
            "image-rs-jpeg-decoder/tests/crashtest/images/extraneous-bytes-after-sos.jpg",
            json!({
            "width": 1744, "height": 2464, "camera_make": "E75046D8U111299",
            "camera_model": "100_ 7472F23DAD61", "error": null }),
        ),
        (
            "image-rs-jpeg-decoder/tests/crashtest/images/empty.jpg",
            json!({
            "media_type": null, "error": "empty file" }),
        ),
        (
            "image-rs-jpeg-decoder/tests/crashtest/images/missing-sof.jpg",
            json!({
            "media_type": "image/jpeg", "width": null, "error": "truncated JPEG: APP14 segment at byte 2" }),
        ),
        (
            "image-rs-jpeg-decoder/tests/crashtest/images/missing-sos.jpg",
            json!({
            "error": "truncated JPEG: end-of-image marker at byte 102 before any scan" }),
        ),
        (
            "python-pillow-Pillow/Tests/images/truncated_jpeg.jpg",
            json!({
            "error": "truncated JPEG: no end-of-image marker" }),
        ),
        (
            "image-rs-jpeg-decoder/tests/crashtest/images/max_size.jpg",
            json!({
            "error": "truncated JPEG: a 65535x65535 image needs at least 8388608 bytes of scan data, found 27" }),
        ),
        (
            "image-rs-jpeg-decoder/tests/crashtest/images/imagetestsuite/imagetestsuite_754664a1_huge_dims.jpg",
            json!({
            "width": null, "error": "truncated JPEG: SOF10 segment at byte 2 declares 452 bytes" }),
        ),
        // The upstream name says "null height", but the frame header says height 800, width 0.
        (
            "image-rs-jpeg-decoder/tests/crashtest/images/null_height.jpg",
            json!({
            "width": null, "height": null, "error": "declares 0x800" }),
        ),
        (
            "image-rs-jpeg-decoder/tests/crashtest/images/invalid-dimensions.jpg",
            json!({
            "width": null, "height": null, "error": "declares 3360x0", "warning": "skipped 84 stray bytes" }),
        ),
        (
            "ianare-exif-py/tests/resources/heic/heic_hdlr_box.jpg",
            json!({
            "media_type": "image/heic", "width": 1440, "height": 1440, "error": null, "no_warnings": true }),
        ),
        (
            "drewnoakes-metadata-extractor-images/mp4/with-gps.mp4",
            json!({
            "media_type": "video/mp4", "width": null, "error": null, "no_warnings": true }),
        ),
        (
            "drewnoakes-metadata-extractor-images/mp4/ftyp3gp5.mp4",
            json!({
            "media_type": "video/3gpp", "error": null, "no_warnings": true }),
        ),
        (
            "drewnoakes-metadata-extractor-images/mov/with-gps.mov",
            json!({
            "media_type": "video/quicktime", "error": null, "no_warnings": true }),
        ),
        (
            "drewnoakes-metadata-extractor-images/3gp/sample.3gp",
            json!({
            "media_type": "video/3gpp", "error": null, "no_warnings": true }),
        ),
        (
            "python-pillow-Pillow/Tests/images/orientation_rectangle.jpg",
            json!({
            "width": 2, "height": 1, "orientation": 8, "error": null }),
        ),
    ];
    let mut cases = cases;
    let orientations = [
        ("landscape", 1, (600, 450)),
        ("landscape", 2, (600, 450)),
        ("landscape", 3, (600, 450)),
        ("landscape", 4, (600, 450)),
        ("landscape", 5, (450, 600)),
        ("landscape", 6, (450, 600)),
        ("landscape", 7, (450, 600)),
        ("landscape", 8, (450, 600)),
        ("portrait", 1, (450, 600)),
        ("portrait", 3, (450, 600)),
        ("portrait", 6, (600, 450)),
        ("portrait", 8, (600, 450)),
    ];
    let orientation_names: Vec<String> = orientations
        .iter()
        .map(|(kind, n, _)| format!("ianare-exif-samples/jpg/orientation/{kind}_{n}.jpg"))
        .collect();
    for (name, (_, n, (w, h))) in orientation_names.iter().zip(orientations) {
        cases.push((name.as_str(), json!({
            "orientation": n, "width": w, "height": h, "camera_make": null, "error": null, "no_warnings": true })));
    }
    let mut failures = Vec::new();
    for (name, expected) in &cases {
        let path = fixture(name);
        assert!(path.is_file(), "missing fixture {name}");
        failures.extend(check_expectations(name, &describe_path(&path), expected));
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

// ---------------------------------------------------------------------------------------------
// 3. Malformed fixtures finish; mutations never panic
// ---------------------------------------------------------------------------------------------

/// The malformed fixtures (kind "c" in SOURCES.md) and whether describe can see the defect.
/// Defects in tags we do not read (resolution, Software) or in the compressed image data (seen
/// only by a decoder) rightly give a clean result.
const MALFORMED: &[(&str, bool)] = &[
    ("ianare-exif-samples/jpg/tests/33-type_error.jpg", false), // unexpected type in a maker tag
    (
        "ianare-exif-samples/jpg/tests/67-0_length_string.jpg",
        false,
    ), // zero-length string, not one we read
    ("ianare-exif-samples/jpg/tests/87_OSError.jpg", false),    // decimal minutes: valid
    ("ianare-exif-samples/jpg/tests/45-gps_ifd.jpg", true),
    ("ianare-exif-samples/jpg/invalid/image00971.jpg", false), // broke exif-py's APP walk only
    ("ianare-exif-samples/jpg/invalid/image01088.jpg", false),
    ("ianare-exif-samples/jpg/invalid/image01137.jpg", false),
    ("ianare-exif-samples/jpg/invalid/image01551.jpg", false),
    ("python-pillow-Pillow/Tests/images/truncated_jpeg.jpg", true),
    (
        "bigcat88-pillow_heif/tests/images/heif_truncated/truncated.heic",
        true,
    ),
    (
        "bigcat88-pillow_heif/tests/images/heif_corrupted/corrupted.heic",
        true,
    ),
    (
        "python-pillow-Pillow/Tests/images/junk_jpeg_header.jpg",
        true,
    ),
    (
        "python-pillow-Pillow/Tests/images/hopper_bad_exif.jpg",
        true,
    ),
    ("python-pillow-Pillow/Tests/images/invalid-exif.jpg", true),
    (
        "python-pillow-Pillow/Tests/images/truncated_exif_dpi.jpg",
        true,
    ),
    (
        "python-pillow-Pillow/Tests/images/broken_exif_dpi.jpg",
        false,
    ), // XResolution is not read
    (
        "python-pillow-Pillow/Tests/images/exif-dpi-zerodivision.jpg",
        false,
    ), // nor YResolution
    (
        "python-pillow-Pillow/Tests/images/exif_gps_typeerror.jpg",
        true,
    ),
    ("python-pillow-Pillow/Tests/images/multiple_exif.jpg", true),
    ("python-pillow-Pillow/Tests/images/empty_gps_ifd.jpg", false), // an empty GPS IFD is no GPS
    (
        "image-rs-jpeg-decoder/tests/crashtest/images/max_size.jpg",
        true,
    ),
    (
        "image-rs-jpeg-decoder/tests/crashtest/images/imagetestsuite/imagetestsuite_754664a1_huge_dims.jpg",
        true,
    ),
    (
        "image-rs-jpeg-decoder/tests/crashtest/images/null_height.jpg",
        true,
    ),
    (
        "image-rs-jpeg-decoder/tests/crashtest/images/invalid-dimensions.jpg",
        true,
    ),
    (
        "image-rs-jpeg-decoder/tests/crashtest/images/missing-sof.jpg",
        true,
    ),
    (
        "image-rs-jpeg-decoder/tests/crashtest/images/missing-sos.jpg",
        true,
    ),
    (
        "image-rs-jpeg-decoder/tests/crashtest/images/empty.jpg",
        true,
    ),
    // Its fault (a DC predictor overflow) is inside the scan; the file has its EOI.
    (
        "image-rs-jpeg-decoder/tests/crashtest/images/dc-predictor-overflow.jpg",
        false,
    ),
    // Its fault is after the scan header; its Make and Model are garbage but printable.
    (
        "image-rs-jpeg-decoder/tests/crashtest/images/extraneous-bytes-after-sos.jpg",
        false,
    ),
    (
        "drewnoakes-metadata-extractor-images/jpg/Issue_308.jpg",
        true,
    ),
    (
        "mapillary-mapillary_tools/tests/unit/data/corrupt_exif.jpg",
        false,
    ), // breaks writers, not readers
    (
        "mapillary-mapillary_tools/tests/unit/data/fixed_exif.jpg",
        false,
    ),
    (
        "mapillary-mapillary_tools/tests/unit/data/corrupt_exif_wrong_type.jpg",
        false,
    ), // Software as SHORT
    (
        "ianare-exif-py/tests/resources/heic/heic_hdlr_box.jpg",
        false,
    ), // HEIC named .jpg: fine by content
];

#[test]
fn malformed_fixtures_finish_with_an_error_or_warning() {
    let mut failures = Vec::new();
    for &(name, visible) in MALFORMED {
        let path = fixture(name);
        assert!(path.is_file(), "missing fixture {name}");
        let started = Instant::now();
        let outcome = catch_unwind(AssertUnwindSafe(|| describe_path(&path)));
        let elapsed = started.elapsed();
        match outcome {
            Err(_) => failures.push(format!("{name}: describe panicked")),
            Ok(meta) => {
                eprintln!(
                    "{name}: {elapsed:?}, error {:?}, {} warning(s)",
                    meta.error,
                    meta.warnings.len()
                );
                let flagged = meta.error.is_some() || !meta.warnings.is_empty();
                if flagged != visible {
                    failures.push(format!(
                        "{name}: expected {}, got error {:?} and warnings {:?}",
                        if visible {
                            "an error or a warning"
                        } else {
                            "a clean result"
                        },
                        meta.error,
                        meta.warnings
                    ));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// SOURCES.md must name every fixture, and its malformed ones ("c") must be exactly those
/// listed in [`MALFORMED`], so that a new fixture cannot slip past the tests or the attribution.
#[test]
fn sources_lists_every_fixture() {
    let sources = std::fs::read_to_string(fixture("SOURCES.md")).expect("SOURCES.md reads");
    let rows: Vec<(String, String)> = sources
        .lines()
        .filter(|line| line.starts_with("| `"))
        .map(|line| {
            let cells: Vec<&str> = line.split('|').map(str::trim).collect();
            (cells[1].trim_matches('`').to_owned(), cells[4].to_owned())
        })
        .collect();
    // Timestamped logs ("d") belong to the wheel-log tests, not to the image and video fixtures.
    let mut listed: Vec<&str> = rows
        .iter()
        .filter(|(_, kind)| kind != "d")
        .map(|(path, _)| path.as_str())
        .collect();
    listed.sort_unstable();
    let present: Vec<String> = all_fixtures().iter().map(|p| name_of(p)).collect();
    assert_eq!(listed, present, "SOURCES.md rows and fixture files differ");
    let mut malformed: Vec<&str> = rows
        .iter()
        .filter(|(_, kind)| kind == "c")
        .map(|(path, _)| path.as_str())
        .collect();
    malformed.sort_unstable();
    let mut tested: Vec<&str> = MALFORMED.iter().map(|(name, _)| *name).collect();
    tested.sort_unstable();
    assert_eq!(
        malformed, tested,
        "kind c rows of SOURCES.md and MALFORMED differ"
    );
}

/// A small xorshift generator: deterministic, no dependency.
struct XorShift(u64);

impl XorShift {
    fn next(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        self.0 = x;
        x
    }

    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
}

fn mutate(rng: &mut XorShift, original: &[u8]) -> Vec<u8> {
    let mut data = original.to_vec();
    for _ in 0..1 + rng.below(4) {
        if data.is_empty() {
            break;
        }
        let at = rng.below(data.len());
        match rng.below(8) {
            0 => data[at] ^= 1 << rng.below(8),
            1 => data[at] = 0xFF,
            2 => data[at] = 0x00,
            3 => data.truncate(at),
            // Lengths and counts are where parsers go wrong: write extreme 32-bit values.
            4 => {
                let value: u32 = [0, 1, 0xFFFF_FFFF, 0x7FFF_FFFF, 0x0001_0000, 8][rng.below(6)];
                for (i, b) in value.to_be_bytes().iter().enumerate() {
                    if let Some(slot) = data.get_mut(at + i) {
                        *slot = *b;
                    }
                }
            }
            5 => {
                let end = (at + 1 + rng.below(64)).min(data.len());
                data.drain(at..end);
            }
            6 => {
                let end = (at + 1 + rng.below(64)).min(data.len());
                let copy = data[at..end].to_vec();
                let to = rng.below(data.len());
                data.splice(to..to, copy);
            }
            _ => data[at] = rng.next() as u8,
        }
    }
    data
}

#[test]
fn mutated_files_never_panic() {
    let mut seeds: Vec<(String, Vec<u8>)> = [
        "image-rs-jpeg-decoder/benches/tower.jpg",
        "ianare-exif-samples/jpg/Canon_40D.jpg",
        "ianare-exif-samples/jpg/tests/87_OSError.jpg",
        "mapillary-mapillary_tools/tests/unit/data/test_exif.jpg",
        "python-pillow-Pillow/Tests/images/multiple_exif.jpg",
        "ianare-exif-py/tests/resources/heic/heic_hdlr_box.jpg",
        "drewnoakes-metadata-extractor-images/3gp/sample.3gp",
    ]
    .iter()
    .map(|name| {
        (
            name.to_string(),
            std::fs::read(fixture(name)).expect("fixture reads"),
        )
    })
    .collect();
    seeds.push(("built PNG".to_owned(), build::png(&build::sample_tiff())));
    seeds.push((
        "built WebP".to_owned(),
        build::webp_lossless(&build::sample_tiff()),
    ));
    seeds.push(("built HEIF".to_owned(), build::heif(&build::sample_tiff())));
    seeds.push(("built TIFF".to_owned(), build::sample_tiff()));

    // CURATOR_FUZZ_ITERATIONS=100000 and CURATOR_FUZZ_SEED=n (in a release build) make a
    // deeper or different run by hand.
    let iterations: usize = std::env::var("CURATOR_FUZZ_ITERATIONS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(400);
    let seed: u64 = std::env::var("CURATOR_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0x9E37_79B9_7F4A_7C15);
    let mut rng = XorShift(seed.max(1));
    let mut runs = 0;
    let started = Instant::now();
    for (name, original) in &seeds {
        for iteration in 0..iterations {
            let data = mutate(&mut rng, original);
            // Sometimes the stated length is wrong too, as when a file shrinks while read.
            let len = match rng.below(10) {
                0 => data.len() as u64 + 1 + rng.below(1 << 20) as u64,
                1 => (data.len() as u64).saturating_sub(1 + rng.below(100) as u64),
                _ => data.len() as u64,
            };
            let outcome = catch_unwind(AssertUnwindSafe(|| {
                describe(&mut Cursor::new(&data[..]), len)
            }));
            assert!(
                outcome.is_ok(),
                "describe panicked on mutation {iteration} of {name}"
            );
            runs += 1;
        }
    }
    eprintln!("{runs} mutated files described in {:?}", started.elapsed());
}

// ---------------------------------------------------------------------------------------------
// Built files: formats and EXIF cases no fixture covers
// ---------------------------------------------------------------------------------------------

/// Builders of small, valid files. They are the generator of these "fixtures", kept beside the
/// tests that use them.
mod build {
    /// One TIFF/EXIF entry: tag, type, count and the value's bytes (little-endian).
    pub struct Entry {
        tag: u16,
        kind: u16,
        count: u32,
        data: Vec<u8>,
    }

    pub fn ascii(tag: u16, text: &[u8]) -> Entry {
        let mut data = text.to_vec();
        data.push(0);
        Entry {
            tag,
            kind: 2,
            count: data.len() as u32,
            data,
        }
    }

    pub fn short(tag: u16, value: u16) -> Entry {
        Entry {
            tag,
            kind: 3,
            count: 1,
            data: value.to_le_bytes().to_vec(),
        }
    }

    pub fn long(tag: u16, value: u32) -> Entry {
        Entry {
            tag,
            kind: 4,
            count: 1,
            data: value.to_le_bytes().to_vec(),
        }
    }

    pub fn byte(tag: u16, value: u8) -> Entry {
        Entry {
            tag,
            kind: 1,
            count: 1,
            data: vec![value],
        }
    }

    pub fn rational(tag: u16, values: &[(u32, u32)]) -> Entry {
        let data = values
            .iter()
            .flat_map(|(n, d)| [n.to_le_bytes(), d.to_le_bytes()].concat())
            .collect();
        Entry {
            tag,
            kind: 5,
            count: values.len() as u32,
            data,
        }
    }

    pub fn srational(tag: u16, values: &[(i32, i32)]) -> Entry {
        let data = values
            .iter()
            .flat_map(|(n, d)| [n.to_le_bytes(), d.to_le_bytes()].concat())
            .collect();
        Entry {
            tag,
            kind: 10,
            count: values.len() as u32,
            data,
        }
    }

    /// A little-endian TIFF block with IFD0, and an Exif IFD and a GPS IFD when non-empty.
    pub fn tiff(mut ifd0: Vec<Entry>, exif: Vec<Entry>, gps: Vec<Entry>) -> Vec<u8> {
        let has_exif = !exif.is_empty();
        let has_gps = !gps.is_empty();
        if has_exif {
            ifd0.push(long(0x8769, 0));
        }
        if has_gps {
            ifd0.push(long(0x8825, 0));
        }
        let mut ifds = vec![ifd0];
        if has_exif {
            ifds.push(exif);
        }
        if has_gps {
            ifds.push(gps);
        }
        let mut offsets = vec![8u32];
        for ifd in &ifds {
            let last = *offsets.last().expect("one offset");
            offsets.push(last + 2 + 12 * ifd.len() as u32 + 4);
        }
        let mut next_child = 1;
        for (flag, tag) in [(has_exif, 0x8769u16), (has_gps, 0x8825)] {
            if flag {
                let target = offsets[next_child];
                next_child += 1;
                if let Some(entry) = ifds[0].iter_mut().find(|e| e.tag == tag) {
                    entry.data = target.to_le_bytes().to_vec();
                }
            }
        }
        let mut out = b"II*\0".to_vec();
        out.extend_from_slice(&8u32.to_le_bytes());
        let mut extra: Vec<u8> = Vec::new();
        let extra_start = *offsets.last().expect("one offset");
        for ifd in &ifds {
            out.extend_from_slice(&(ifd.len() as u16).to_le_bytes());
            for entry in ifd {
                out.extend_from_slice(&entry.tag.to_le_bytes());
                out.extend_from_slice(&entry.kind.to_le_bytes());
                out.extend_from_slice(&entry.count.to_le_bytes());
                if entry.data.len() <= 4 {
                    let mut inline = entry.data.clone();
                    inline.resize(4, 0);
                    out.extend_from_slice(&inline);
                } else {
                    out.extend_from_slice(&(extra_start + extra.len() as u32).to_le_bytes());
                    extra.extend_from_slice(&entry.data);
                    if extra.len() % 2 == 1 {
                        extra.push(0);
                    }
                }
            }
            out.extend_from_slice(&0u32.to_le_bytes());
        }
        out.extend_from_slice(&extra);
        out
    }

    /// A TIFF block with every field curator reads, plus a 16x12 size for TIFF files.
    pub fn sample_tiff() -> Vec<u8> {
        tiff(
            vec![
                short(0x0100, 16),
                short(0x0101, 12),
                ascii(0x010F, b"Fairphone"),
                ascii(0x0110, b"FP4  "),
                short(0x0112, 3),
            ],
            vec![
                ascii(0x9003, b"2023:12:31 23:30:00"),
                ascii(0x9291, b"25"),
                ascii(0x9011, b"-02:00"),
            ],
            vec![
                ascii(0x0001, b"S"),
                rational(0x0002, &[(33, 1), (5130, 100), (0, 1)]),
                ascii(0x0003, b"W"),
                rational(0x0004, &[(70, 1), (40, 1), (3000, 100)]),
                byte(0x0005, 1),
                rational(0x0006, &[(125, 10)]),
            ],
        )
    }

    pub fn segment(marker: u8, content: &[u8]) -> Vec<u8> {
        let mut out = vec![0xFF, marker];
        out.extend_from_slice(&(content.len() as u16 + 2).to_be_bytes());
        out.extend_from_slice(content);
        out
    }

    /// A baseline JPEG header with EXIF and a (meaningless but long enough) 16x16 scan.
    pub fn jpeg(tiff: &[u8]) -> Vec<u8> {
        let mut out = vec![0xFF, 0xD8];
        out.extend(segment(0xE1, &[b"Exif\0\0".as_slice(), tiff].concat()));
        out.extend(segment(0xC0, &[8, 0, 16, 0, 16, 1, 1, 0x11, 0]));
        out.extend(segment(0xDA, &[1, 1, 0, 0, 63, 0]));
        out.extend([0x55; 16]);
        out.extend([0xFF, 0xD9]);
        out
    }

    /// Where the first scan's data starts in [`progressive_jpeg`].
    pub const PROGRESSIVE_DATA_START: usize = 25;

    /// A progressive 16x16 JPEG in three scans, with a table, a comment and restart markers
    /// between them, and stuffed bytes in their (meaningless) data.
    pub fn progressive_jpeg() -> Vec<u8> {
        let mut out = vec![0xFF, 0xD8];
        out.extend(segment(0xC2, &[8, 0, 16, 0, 16, 1, 1, 0x11, 0]));
        out.extend(segment(0xDA, &[1, 1, 0, 0, 0, 0]));
        assert_eq!(out.len(), PROGRESSIVE_DATA_START);
        out.extend([0x55, 0xFF, 0x00, 0x55, 0xFF, 0xD0, 0x55]);
        out.extend(segment(0xC4, &[0x10; 17]));
        out.extend(segment(0xFE, b"between scans: \xFF\xD9"));
        out.extend(segment(0xDA, &[1, 1, 0, 1, 63, 0]));
        out.extend([0xAA, 0xFF, 0x00, 0xFF, 0xD1, 0xAA]);
        out.extend(segment(0xDA, &[1, 1, 0, 1, 63, 0x10]));
        out.extend([0x12, 0x34, 0xFF, 0xFF]);
        out.extend([0xFF, 0xD9]);
        out
    }

    fn crc32(bytes: &[u8]) -> u32 {
        let mut crc = 0xFFFF_FFFFu32;
        for &b in bytes {
            crc ^= u32::from(b);
            for _ in 0..8 {
                crc = if crc & 1 == 1 {
                    (crc >> 1) ^ 0xEDB8_8320
                } else {
                    crc >> 1
                };
            }
        }
        !crc
    }

    fn png_chunk(kind: &[u8; 4], data: &[u8]) -> Vec<u8> {
        let mut out = (data.len() as u32).to_be_bytes().to_vec();
        let body = [kind.as_slice(), data].concat();
        out.extend_from_slice(&body);
        out.extend_from_slice(&crc32(&body).to_be_bytes());
        out
    }

    /// A 20x10 PNG with an eXIf chunk (valid CRCs; the IDAT is not real deflate data).
    pub fn png(tiff: &[u8]) -> Vec<u8> {
        let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
        let mut ihdr = 20u32.to_be_bytes().to_vec();
        ihdr.extend_from_slice(&10u32.to_be_bytes());
        ihdr.extend_from_slice(&[8, 2, 0, 0, 0]);
        out.extend(png_chunk(b"IHDR", &ihdr));
        out.extend(png_chunk(b"eXIf", tiff));
        out.extend(png_chunk(b"IDAT", &[0x78, 0x9C, 0x03, 0x00]));
        out.extend(png_chunk(b"IEND", &[]));
        out
    }

    fn riff_chunk(kind: &[u8; 4], data: &[u8]) -> Vec<u8> {
        let mut out = kind.to_vec();
        out.extend_from_slice(&(data.len() as u32).to_le_bytes());
        out.extend_from_slice(data);
        if data.len() % 2 == 1 {
            out.push(0);
        }
        out
    }

    fn riff(chunks: Vec<u8>) -> Vec<u8> {
        let mut out = b"RIFF".to_vec();
        out.extend_from_slice(&(chunks.len() as u32 + 4).to_le_bytes());
        out.extend_from_slice(b"WEBP");
        out.extend(chunks);
        out
    }

    /// An extended WebP: VP8X canvas 300x200, a lossless bitstream of the same size, EXIF.
    pub fn webp_lossless(tiff: &[u8]) -> Vec<u8> {
        let mut vp8x = vec![0x08, 0, 0, 0];
        vp8x.extend_from_slice(&(300u32 - 1).to_le_bytes()[..3]);
        vp8x.extend_from_slice(&(200u32 - 1).to_le_bytes()[..3]);
        let bits: u32 = (300 - 1) | ((200 - 1) << 14);
        let mut vp8l = vec![0x2F];
        vp8l.extend_from_slice(&bits.to_le_bytes());
        vp8l.extend_from_slice(&[0; 7]);
        let mut chunks = riff_chunk(b"VP8X", &vp8x);
        chunks.extend(riff_chunk(b"VP8L", &vp8l));
        chunks.extend(riff_chunk(b"EXIF", tiff));
        riff(chunks)
    }

    /// A simple lossy WebP: a VP8 key frame header declaring 640x480.
    pub fn webp_lossy() -> Vec<u8> {
        let mut vp8 = vec![0x10, 0x02, 0x00, 0x9D, 0x01, 0x2A];
        vp8.extend_from_slice(&640u16.to_le_bytes());
        vp8.extend_from_slice(&480u16.to_le_bytes());
        vp8.extend_from_slice(&[0; 10]);
        riff(riff_chunk(b"VP8 ", &vp8))
    }

    fn iso_box(kind: &[u8; 4], content: &[u8]) -> Vec<u8> {
        let mut out = (content.len() as u32 + 8).to_be_bytes().to_vec();
        out.extend_from_slice(kind);
        out.extend_from_slice(content);
        out
    }

    fn full_box(kind: &[u8; 4], version: u8, content: &[u8]) -> Vec<u8> {
        iso_box(kind, &[&[version, 0, 0, 0][..], content].concat())
    }

    /// A HEIC with a 4032x3024 primary item (id 1, hvc1) and an EXIF item (id 2) describing it.
    pub fn heif(tiff: &[u8]) -> Vec<u8> {
        let ftyp = iso_box(b"ftyp", b"heic\0\0\0\0mif1heic");
        let picture = vec![0u8; 32];
        let mut exif_item = 0u32.to_be_bytes().to_vec();
        exif_item.extend_from_slice(tiff);
        let meta_for = |picture_at: u32, exif_at: u32| {
            let mut infe1 = 1u16.to_be_bytes().to_vec();
            infe1.extend_from_slice(&[0, 0]);
            infe1.extend_from_slice(b"hvc1\0");
            let mut infe2 = 2u16.to_be_bytes().to_vec();
            infe2.extend_from_slice(&[0, 0]);
            infe2.extend_from_slice(b"Exif\0");
            let mut iinf = 2u16.to_be_bytes().to_vec();
            iinf.extend(full_box(b"infe", 2, &infe1));
            iinf.extend(full_box(b"infe", 2, &infe2));
            // iloc version 1: 4-byte offsets and lengths, no base offset, no index.
            let mut iloc = vec![0x44, 0x00];
            iloc.extend_from_slice(&2u16.to_be_bytes());
            for (id, at, length) in [
                (1u16, picture_at, picture.len()),
                (2, exif_at, exif_item.len()),
            ] {
                iloc.extend_from_slice(&id.to_be_bytes());
                iloc.extend_from_slice(&0u16.to_be_bytes()); // construction method 0
                iloc.extend_from_slice(&0u16.to_be_bytes()); // this file
                iloc.extend_from_slice(&1u16.to_be_bytes()); // one extent
                iloc.extend_from_slice(&at.to_be_bytes());
                iloc.extend_from_slice(&(length as u32).to_be_bytes());
            }
            let mut ispe = 4032u32.to_be_bytes().to_vec();
            ispe.extend_from_slice(&3024u32.to_be_bytes());
            let ipco = iso_box(b"ipco", &full_box(b"ispe", 0, &ispe));
            let mut ipma = 1u32.to_be_bytes().to_vec();
            ipma.extend_from_slice(&1u16.to_be_bytes());
            ipma.extend_from_slice(&[1, 0x81]);
            let iprp = iso_box(b"iprp", &[ipco, full_box(b"ipma", 0, &ipma)].concat());
            let mut cdsc = 2u16.to_be_bytes().to_vec();
            cdsc.extend_from_slice(&1u16.to_be_bytes());
            cdsc.extend_from_slice(&1u16.to_be_bytes());
            let iref = full_box(b"iref", 0, &iso_box(b"cdsc", &cdsc));
            let mut hdlr = vec![0u8; 4];
            hdlr.extend_from_slice(b"pict");
            hdlr.extend_from_slice(&[0; 13]);
            let mut pitm = 1u16.to_be_bytes().to_vec();
            pitm.truncate(2);
            let content = [
                full_box(b"hdlr", 0, &hdlr),
                full_box(b"pitm", 0, &pitm),
                full_box(b"iinf", 0, &iinf),
                full_box(b"iloc", 1, &iloc),
                iprp,
                iref,
            ]
            .concat();
            full_box(b"meta", 0, &content)
        };
        let meta_len = meta_for(0, 0).len();
        let mdat_data_at = (ftyp.len() + meta_len + 8) as u32;
        let meta = meta_for(mdat_data_at, mdat_data_at + picture.len() as u32);
        let mdat = iso_box(b"mdat", &[picture.as_slice(), &exif_item].concat());
        [ftyp, meta, mdat].concat()
    }
}

/// What [`build::sample_tiff`] holds, in any container.
fn sample_expectations() -> Json {
    json!({
        "camera_make": "Fairphone", "camera_model": "FP4", "orientation": 3,
        "captured_at": "2023-12-31T23:30:00.25", "captured_at_offset": "-02:00",
        "captured_at_utc": "2024-01-01T01:30:00.25Z",
        "gps_latitude": -33.855, "gps_longitude": -70.675, "gps_altitude_m": -12.5,
        "error": null, "no_warnings": true,
    })
}

fn with(mut base: Json, extra: Json) -> Json {
    let object = base.as_object_mut().expect("object");
    for (k, v) in extra.as_object().expect("object") {
        object.insert(k.clone(), v.clone());
    }
    base
}

#[test]
fn built_containers_give_size_and_exif() {
    let tiff = build::sample_tiff();
    let cases = [
        (
            "jpeg",
            build::jpeg(&tiff),
            json!({"media_type": "image/jpeg", "width": 16, "height": 16}),
        ),
        (
            "png",
            build::png(&tiff),
            json!({"media_type": "image/png", "width": 20, "height": 10}),
        ),
        (
            "webp",
            build::webp_lossless(&tiff),
            json!({"media_type": "image/webp", "width": 300, "height": 200}),
        ),
        (
            "tiff",
            tiff.clone(),
            json!({"media_type": "image/tiff", "width": 16, "height": 12}),
        ),
        (
            "heif",
            build::heif(&tiff),
            json!({"media_type": "image/heic", "width": 4032, "height": 3024}),
        ),
    ];
    let mut failures = Vec::new();
    for (name, bytes, extra) in cases {
        failures.extend(check_expectations(
            name,
            &describe_bytes(&bytes),
            &with(sample_expectations(), extra),
        ));
    }
    let lossy = describe_bytes(&build::webp_lossy());
    failures.extend(check_expectations("lossy webp", &lossy, &json!({
        "media_type": "image/webp", "width": 640, "height": 480, "camera_make": null, "error": null })));
    let gif = describe_bytes(b"GIF89a\x40\x01\xf0\x00\x00\x00\x00;");
    failures.extend(check_expectations(
        "gif",
        &gif,
        &json!({
        "media_type": "image/gif", "width": 320, "height": 240, "error": null }),
    ));
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn built_containers_cut_short_are_errors() {
    // The error comes with what could be read before the cut: the size always, and the EXIF
    // fields where the EXIF block comes before the missing bytes.
    let tiff = build::sample_tiff();
    let cases = [
        (
            "jpeg",
            build::jpeg(&tiff),
            "truncated JPEG",
            16,
            Some("Fairphone"),
        ),
        (
            "png",
            build::png(&tiff),
            "truncated PNG",
            20,
            Some("Fairphone"),
        ),
        (
            "webp",
            build::webp_lossless(&tiff),
            "truncated WebP",
            300,
            None,
        ),
        ("heif", build::heif(&tiff), "truncated HEIF", 4032, None),
    ];
    for (name, bytes, error, width, make) in cases {
        let cut = &bytes[..bytes.len() - 3];
        let meta = describe_bytes(cut);
        assert!(
            meta.error.as_deref().is_some_and(|e| e.starts_with(error)),
            "{name} cut by 3 bytes: expected an error starting {error:?}, got {:?}",
            meta.error
        );
        assert_eq!(
            meta.width,
            Some(width),
            "{name} cut by 3 bytes: width read before the cut"
        );
        assert_eq!(
            meta.camera_make.as_deref(),
            make,
            "{name} cut by 3 bytes: EXIF before the cut"
        );
    }
}

#[test]
fn sniffing_uses_content_not_names() {
    let quicktime = describe_bytes(b"\0\0\0\x08wide\0\0\0\x10mdat\0\0\0\0\0\0\0\0");
    assert_eq!(quicktime.media_type.as_deref(), Some("video/quicktime"));
    assert_eq!((quicktime.error, quicktime.warnings.len()), (None, 0));

    let unknown = describe_bytes(b"%PDF-1.7\n%\xe2\xe3\xcf\xd3\n");
    assert_eq!(unknown.media_type, None);
    assert_eq!(
        unknown.error.as_deref(),
        Some(
            "not an image: unrecognised content (first bytes 25 50 44 46 2d 31 2e 37 0a 25 e2 e3 cf d3 0a)"
        )
    );

    let audio = describe_bytes(b"\0\0\0\x14ftypM4A \0\0\0\0isom");
    assert_eq!(audio.media_type.as_deref(), Some("audio/mp4"));
    assert!(audio.error.is_some(), "audio is not an image or a video");

    let missing = describe_path(Path::new("/nonexistent/curator/photo.jpg"));
    assert!(
        missing
            .error
            .as_deref()
            .is_some_and(|e| e.starts_with("cannot read the file"))
    );

    // A stated length longer than the data (a file that shrank) is an error, not a panic.
    let tower = std::fs::read(fixture("image-rs-jpeg-decoder/benches/tower.jpg")).expect("fixture");
    let meta = describe(&mut Cursor::new(&tower[..]), tower.len() as u64 + 10);
    assert!(
        meta.error.is_some(),
        "a length past the data must be an error"
    );
}

/// EXIF values that must be dropped with a warning rather than passed on.
#[test]
fn bad_exif_values_are_dropped_with_a_warning() {
    use build::{ascii, byte, rational, short, srational, tiff};
    let gps_ok = |lat: build::Entry| {
        vec![
            ascii(1, b"N"),
            lat,
            ascii(3, b"E"),
            rational(4, &[(10, 1), (0, 1), (0, 1)]),
        ]
    };
    let cases: Vec<(&str, Vec<u8>, Json)> = vec![
        (
            "zero denominator",
            tiff(
                vec![],
                vec![],
                gps_ok(rational(2, &[(45, 1), (30, 0), (0, 1)])),
            ),
            json!({"gps_latitude": null, "gps_longitude": null, "warning": "GPSLatitude has a zero denominator (45/1 30/0 0/1)"}),
        ),
        (
            "wrong type",
            tiff(vec![], vec![], gps_ok(ascii(2, b"45.5"))),
            json!({"gps_latitude": null, "gps_longitude": null, "warning": "GPSLatitude has type ASCII, expected RATIONAL"}),
        ),
        (
            "negative signed rational",
            tiff(
                vec![],
                vec![],
                gps_ok(srational(2, &[(-45, 1), (0, 1), (0, 1)])),
            ),
            json!({"gps_latitude": null, "warning": "GPSLatitude has a negative part"}),
        ),
        (
            "signed but positive",
            tiff(
                vec![],
                vec![],
                gps_ok(srational(2, &[(45, 1), (30, 1), (0, 1)])),
            ),
            json!({"gps_latitude": 45.5, "gps_longitude": 10.0, "no_warnings": true}),
        ),
        (
            "minutes of 75",
            tiff(
                vec![],
                vec![],
                gps_ok(rational(2, &[(45, 1), (75, 1), (0, 1)])),
            ),
            json!({"gps_latitude": null, "warning": "expected minutes and seconds below 60"}),
        ),
        (
            "no reference",
            tiff(
                vec![],
                vec![],
                vec![
                    rational(2, &[(1, 1)]),
                    ascii(3, b"E"),
                    rational(4, &[(1, 1)]),
                ],
            ),
            json!({"gps_latitude": null, "gps_longitude": null, "warning": "GPSLatitude has no GPSLatitudeRef"}),
        ),
        (
            "bad reference",
            tiff(
                vec![],
                vec![],
                vec![
                    ascii(1, b"X"),
                    rational(2, &[(1, 1)]),
                    ascii(3, b"E"),
                    rational(4, &[(1, 1)]),
                ],
            ),
            json!({"gps_latitude": null, "warning": "GPSLatitudeRef is \"X\", expected \"N\" or \"S\""}),
        ),
        (
            "latitude over 90",
            tiff(vec![], vec![], gps_ok(rational(2, &[(91, 1)]))),
            json!({"gps_latitude": null, "warning": "expected at most 90°"}),
        ),
        (
            "half a position",
            tiff(vec![], vec![], vec![ascii(1, b"N"), rational(2, &[(1, 1)])]),
            json!({"gps_latitude": null, "warning": "GPS has a latitude but no longitude"}),
        ),
        (
            "null island",
            tiff(
                vec![],
                vec![],
                vec![
                    ascii(1, b"N"),
                    rational(2, &[(0, 1), (0, 1), (0, 1)]),
                    ascii(3, b"E"),
                    rational(4, &[(0, 1), (0, 1), (0, 1)]),
                    rational(6, &[(0, 1)]),
                ],
            ),
            json!({"gps_latitude": null, "gps_longitude": null, "gps_altitude_m": null,
                   "warning": "GPS position is 0,0 (null island), treated as unknown"}),
        ),
        (
            "altitude zero denominator",
            tiff(vec![], vec![], vec![rational(6, &[(5, 0)])]),
            json!({"gps_altitude_m": null, "warning": "GPSAltitude has a zero denominator"}),
        ),
        (
            "altitude reference 7",
            tiff(vec![], vec![], vec![byte(5, 7), rational(6, &[(5, 1)])]),
            json!({"gps_altitude_m": null, "warning": "GPSAltitudeRef is 7"}),
        ),
        (
            "altitude without reference",
            tiff(vec![], vec![], vec![rational(6, &[(421_230, 10_000)])]),
            json!({"gps_altitude_m": 42.123, "no_warnings": true}),
        ),
        (
            "orientation 9",
            tiff(vec![short(0x0112, 9)], vec![], vec![]),
            json!({"orientation": null, "warning": "Orientation is 9, expected 1 to 8"}),
        ),
        (
            "orientation as text",
            tiff(vec![ascii(0x0112, b"6")], vec![], vec![]),
            json!({"orientation": null, "warning": "Orientation has type ASCII"}),
        ),
        (
            "make with control bytes",
            tiff(vec![ascii(0x010F, b"Can\x01on")], vec![], vec![]),
            json!({"camera_make": null, "warning": "Make is not text"}),
        ),
        (
            "make not valid utf-8",
            tiff(vec![ascii(0x010F, b"\xff\xfe\xfd")], vec![], vec![]),
            json!({"camera_make": null, "warning": "Make is not text (bytes ff fe fd)"}),
        ),
        (
            "blank make",
            tiff(
                vec![ascii(0x010F, b"    "), ascii(0x0110, b"X1\0\0\0")],
                vec![],
                vec![],
            ),
            json!({"camera_make": null, "camera_model": "X1", "no_warnings": true}),
        ),
        (
            "make as a number",
            tiff(vec![short(0x010F, 456)], vec![], vec![]),
            json!({"camera_make": null, "warning": "Make has type SHORT, expected ASCII"}),
        ),
        (
            "blank date",
            tiff(vec![], vec![ascii(0x9003, b"    :  :     :  :  ")], vec![]),
            json!({"captured_at": null, "warning": "DateTimeOriginal is blank"}),
        ),
        (
            "zero date",
            tiff(vec![], vec![ascii(0x9003, b"0000:00:00 00:00:00")], vec![]),
            json!({"captured_at": null, "warning": "an unset clock"}),
        ),
        (
            "30 February",
            tiff(vec![], vec![ascii(0x9003, b"2021:02:30 10:00:00")], vec![]),
            json!({"captured_at": null, "warning": "not a valid date and time"}),
        ),
        (
            "sub-seconds twice",
            tiff(
                vec![],
                vec![ascii(0x9003, b"2021:02:03 10:00:00.5"), ascii(0x9291, b"7")],
                vec![],
            ),
            json!({"captured_at": "2021-02-03T10:00:00.5", "warning": "SubSecTimeOriginal is 7; kept .5"}),
        ),
        (
            "sub-seconds not digits",
            tiff(
                vec![],
                vec![ascii(0x9003, b"2021:02:03 10:00:00"), ascii(0x9291, b"5x")],
                vec![],
            ),
            json!({"captured_at": "2021-02-03T10:00:00", "warning": "SubSecTimeOriginal is \"5x\""}),
        ),
        (
            "offset without time",
            tiff(vec![], vec![ascii(0x9011, b"+01:00")], vec![]),
            json!({"captured_at": null, "captured_at_offset": null, "captured_at_utc": null, "no_warnings": true}),
        ),
        (
            "bad offset",
            tiff(
                vec![],
                vec![
                    ascii(0x9003, b"2021:02:03 10:00:00"),
                    ascii(0x9011, b"+1:00"),
                ],
                vec![],
            ),
            json!({"captured_at": "2021-02-03T10:00:00", "captured_at_offset": null, "captured_at_utc": null,
                   "warning": "OffsetTimeOriginal is \"+1:00\", expected +HH:MM or -HH:MM"}),
        ),
        (
            "positive offset",
            tiff(
                vec![],
                vec![
                    ascii(0x9003, b"2021:03:01 01:00:00"),
                    ascii(0x9011, b"+05:30"),
                ],
                vec![],
            ),
            json!({"captured_at_offset": "+05:30", "captured_at_utc": "2021-02-28T19:30:00Z", "no_warnings": true}),
        ),
    ];
    let mut failures = Vec::new();
    for (name, tiff, expected) in cases {
        let meta = describe_bytes(&build::jpeg(&tiff));
        failures.extend(check_expectations(
            name,
            &meta,
            &with(expected, json!({"error": null})),
        ));
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Found by the `image_metadata` fuzz target: a RIFF header declaring 3 bytes, fewer than its
/// own 12, made the chunk walk subtract past zero (a panic in a debug build, a runaway walk in
/// a release one).
#[test]
fn a_webp_whose_riff_size_is_smaller_than_its_header_is_an_error() {
    let bytes = b"RIFF\x03\x00\x00\x00WEBP\x5e\x83\x00\x00\x00\x00\x00\x00\x002345\x0c\x00\xff";
    let meta = describe_bytes(bytes);
    assert_eq!(meta.media_type.as_deref(), Some("image/webp"));
    let error = meta.error.expect("an error, not a panic");
    assert!(error.contains("not a valid WebP"), "{error}");
}

// ---------------------------------------------------------------------------------------------
// Where the primary picture ends
// ---------------------------------------------------------------------------------------------

/// Found by export's `privacy_strip` fuzz target (a mutation of a real 480x640 JPEG; see
/// `export/tests/fixtures/SOURCES.md`): 27 bytes of scan data, the end-of-image marker, then
/// 4,976 bytes that end with another one. Measured up to that last marker, the scan looked long
/// enough and the file was accepted; the privacy stripper drops what follows the first one, so
/// the released file read as truncated. The picture ends at its own marker, and is truncated.
#[test]
fn a_short_scan_is_truncated_whatever_follows_its_end_of_image_marker() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../export/tests/fixtures/short-scan-then-trailer.jpg"
    );
    let meta = describe_path(Path::new(path));
    assert_eq!(
        meta.error.as_deref(),
        Some(
            "truncated JPEG: a 480x640 image needs at least 900 bytes of scan data, found 27 between byte 2673 and the end-of-image marker at byte 2700, followed by 4976 bytes that are not part of the picture"
        )
    );
    assert_eq!((meta.width, meta.height), (Some(480), Some(640)));
}

/// Phones append second pictures (an MPF preview, a depth map) after the primary's end-of-image
/// marker: the file reads as the primary alone does. A primary cut short inside its scan, with a
/// second picture after it, is truncated however whole the second picture is.
#[test]
fn a_second_picture_after_the_primary_neither_hides_nor_spoils_it() {
    let read = |relative: &str| std::fs::read(fixture(relative)).expect("fixture reads");
    let phone = read("ianare-exif-samples/jpg/tests/67-0_length_string.jpg");
    let preview = read("ianare-exif-samples/jpg/Canon_40D.jpg");
    let alone = describe_bytes(&phone);
    assert_eq!(alone.error, None);
    assert_eq!(alone.camera_make.as_deref(), Some("samsung"));
    let mut both = phone.clone();
    both.extend_from_slice(&preview);
    assert_eq!(describe_bytes(&both), alone);

    let cut = phone.len() / 2;
    let mut cut_short = phone[..cut].to_vec();
    cut_short.extend_from_slice(&preview);
    let meta = describe_bytes(&cut_short);
    let error = meta.error.as_deref().unwrap_or_default();
    assert!(
        error.starts_with("truncated JPEG: the scan data that starts at byte ")
            && error.ends_with(&format!(
                " is cut short by a start-of-image marker (SOI) at byte {cut}, where another picture begins"
            )),
        "{error}"
    );
    assert_eq!((meta.width, meta.height), (alone.width, alone.height));
}

/// The scans of a progressive file, and the tables and comments between them, are walked to
/// the primary's end-of-image marker; a frame header where the next scan should be cuts it
/// short.
#[test]
fn every_scan_of_a_progressive_picture_is_walked() {
    let progressive = build::progressive_jpeg();
    let alone = describe_bytes(&progressive);
    assert_eq!(alone.error, None);
    assert_eq!((alone.width, alone.height), (Some(16), Some(16)));
    let mut trailer = progressive.clone();
    trailer.extend_from_slice(b"\xff\xd8\xff\xe1\x00\x04ab\xff\xd9");
    assert_eq!(describe_bytes(&trailer), alone);

    let eoi = progressive.len() - 2;
    let mut frame_again = progressive[..eoi].to_vec();
    frame_again.extend_from_slice(&build::segment(0xc2, &[8, 0, 16, 0, 16, 1, 1, 0x11, 0]));
    frame_again.extend_from_slice(&progressive[eoi..]);
    assert_eq!(
        describe_bytes(&frame_again).error.as_deref(),
        Some(
            format!(
                "truncated JPEG: the scan data that starts at byte {} is cut short by SOF2 at byte {eoi}, a marker that cannot follow scan data",
                build::PROGRESSIVE_DATA_START
            )
            .as_str()
        )
    );
}

/// Found by export's `privacy_strip` fuzz target as well (see `export/tests/fixtures/SOURCES.md`):
/// a second frame header where the first scan's segments should go on. The last end-of-image
/// marker in the file made it look whole.
#[test]
fn a_frame_header_after_the_scan_cuts_the_picture_short() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../export/tests/fixtures/frame-header-after-scan.jpg"
    );
    assert_eq!(
        describe_path(Path::new(path)).error.as_deref(),
        Some(
            "truncated JPEG: the scan data that starts at byte 1228 is cut short by SOF0 at byte 3010, a marker that cannot follow scan data"
        )
    );
}
