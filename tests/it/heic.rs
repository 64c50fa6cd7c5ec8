//! HEIC stills end to end, with real files: a Xiaomi phone's HEIC with GPS and a camera's HEIC
//! with EXIF, XMP and IPTC are ingested as query stills with their capture time and phone,
//! their pixels analysed for the SHORT checks (libheif), truncated and corrupted HEIC files
//! rejected by name, and exports hold them as captured (GPS, serials and owner removed in
//! place, the same pixels) or as JPEG renditions (`--stills jpeg`).
#![cfg_attr(not(feature = "heif"), allow(dead_code, unused_imports))]

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::support::*;

fn heif_fixture(name: &str) -> PathBuf {
    fixtures()
        .join("bigcat88-pillow_heif/tests/images")
        .join(name)
}

/// GPS, serial-number and owner tags exiftool finds in a file.
fn exiftool_private(path: &Path) -> Vec<String> {
    exiftool_tags(path, &["gps", "serialnumber", "owner"])
}

/// Every row of every split table of an export.
fn all_rows(export: &Path) -> Vec<BTreeMap<String, String>> {
    files_under(&export.join("splits"))
        .into_iter()
        .filter(|p| p.extension().is_some_and(|e| e == "csv"))
        .flat_map(|p| read_table(&p))
        .collect()
}

#[cfg(feature = "heif")]
#[test]
fn heic_stills_are_ingested_checked_and_exported_as_captured_or_as_jpeg() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let store = store_with_products(root, &[1, 2]);
    let phone_heic = fs::read(heif_fixture("heif_special/xiaomi.heic")).unwrap();
    let phone_pixels = curator_validate::still::decode_heif(&phone_heic).unwrap();

    // One model view is the phone's picture, made small: the HEIC query must be found to be
    // the same picture, which only its decoded pixels can tell.
    let models = root.join("models");
    curator_testdata::write_model_tree(&models, &[1, 2], 99, 65).unwrap();
    let view = phone_pixels.resize_exact(99, 65, image::imageops::FilterType::Triangle);
    let mut view_jpeg = std::io::Cursor::new(Vec::new());
    view.to_rgb8()
        .write_to(&mut view_jpeg, image::ImageFormat::Jpeg)
        .unwrap();
    fs::write(
        models.join("prd001/prd001_e1_r00.jpg"),
        view_jpeg.into_inner(),
    )
    .unwrap();
    run_expecting(curator(&store).args(["ingest", "models"]).arg(&models), 0);

    let queries = root.join("queries");
    let put = |relative: &str, source: PathBuf| {
        let target = queries.join(relative);
        fs::create_dir_all(target.parent().unwrap()).unwrap();
        fs::copy(&source, target).unwrap();
    };
    put(
        "v01/sighted/prd001/IMG_0001.HEIC",
        heif_fixture("heif_special/xiaomi.heic"),
    );
    put(
        "v01/blindfolded/prd002/camera.heic",
        heif_fixture("heif_other/L_exif_xmp_iptc.heic"),
    );
    put(
        "v01/sighted/prd001/cut.heic",
        heif_fixture("heif_truncated/truncated.heic"),
    );
    put(
        "v01/sighted/prd002/broken.heic",
        heif_fixture("heif_corrupted/corrupted.heic"),
    );
    put(
        "v01/sighted/prd002/tower.jpg",
        fixtures().join("image-rs-jpeg-decoder/benches/tower.jpg"),
    );
    fs::write(
        queries.join("v01/volunteer.toml"),
        "consent = \"short-consent-2014-v1\"\n",
    )
    .unwrap();

    // The broken files are named with their problem; the rest of the batch is stored.
    let output = run_expecting(
        curator(&store)
            .args(["ingest", "queries", "--json"])
            .arg(&queries),
        3,
    );
    let summary: Value = serde_json::from_str(stdout(&output).trim()).unwrap();
    assert_eq!(summary["added"], 3, "{summary}");
    let rejected: BTreeMap<String, String> = summary["rejected"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            (
                r["path"]
                    .as_str()
                    .unwrap()
                    .rsplit('/')
                    .next()
                    .unwrap()
                    .to_owned(),
                r["reason"].as_str().unwrap().to_owned(),
            )
        })
        .collect();
    assert_eq!(rejected.len(), 2, "{rejected:?}");
    assert!(
        rejected["cut.heic"].starts_with("truncated HEIF: the mdat box at byte 607"),
        "{rejected:?}"
    );
    assert!(
        rejected["broken.heic"].contains("box at byte 36 declares 7627008 bytes"),
        "{rejected:?}"
    );

    // Stored as query stills with the capture time and phone from the Exif item.
    let records = json_lines(&stdout(&run_expecting(
        curator(&store).args(["list", "assets", "--json"]),
        0,
    )));
    let record = |path: &str| {
        records
            .iter()
            .find(|r| r["path"] == path)
            .unwrap_or_else(|| panic!("{path} is not stored"))
            .clone()
    };
    let phone = record("v01/sighted/prd001/IMG_0001.HEIC");
    assert_eq!(phone["role"], "query_still");
    assert_eq!(phone["group"], "ST-SG");
    assert_eq!(phone["media_type"], "image/heic");
    assert_eq!(phone["captured_at"], "2023-04-27T19:44:18.732");
    assert_eq!(
        (&phone["device_make"], &phone["device_model"]),
        (&Value::from("Xiaomi"), &Value::from("M2012K11AG"))
    );
    assert_eq!(phone["device_source"], "metadata");
    assert_eq!(
        (phone["width"].as_u64(), phone["height"].as_u64()),
        (Some(2592), Some(1944))
    );
    let camera = record("v01/blindfolded/prd002/camera.heic");
    assert_eq!(camera["captured_at_utc"], "2020-09-14T16:09:34.641Z");
    assert_eq!(camera["device_model"], "ILCE-7SM3");

    // The SHORT checks ran on the decoded pixels: the phone's still is found to be the model
    // view made from it (difference hash and thumbnail), and the camera's 64×64 is measured.
    let validation = run_expecting(curator(&store).args(["validate", "short", "--json"]), 3);
    let findings: Vec<Value> = json_of(&validation)["findings"].as_array().unwrap().clone();
    let finding = |code: &str, path: &str| {
        findings
            .iter()
            .find(|f| f["code"] == code && f["path"] == path)
            .map(|f| f["message"].as_str().unwrap().to_owned())
    };
    let duplicate = finding("duplicate-perceptual", "v01/sighted/prd001/IMG_0001.HEIC")
        .unwrap_or_else(|| panic!("no duplicate found: {findings:?}"));
    assert!(duplicate.contains("prd001_e1_r00"), "{duplicate}");
    let size = finding(
        "query-resolution-out-of-range",
        "v01/blindfolded/prd002/camera.heic",
    )
    .unwrap();
    assert!(size.ends_with("found 64x64"), "{size}");
    assert!(
        !findings.iter().any(|f| f["code"] == "query-unreadable"),
        "{findings:?}"
    );

    // Released and exported as captured: no position, serial or owner left, same length,
    // same pixels. (A store of its own, without the view that duplicates the phone's still,
    // which export's check across the folds' sides would refuse.)
    let root = &root.join("release");
    fs::create_dir_all(root).unwrap();
    let store = store_with_products(root, &[1, 2]);
    let models = root.join("models");
    curator_testdata::write_model_tree(&models, &[1, 2], 99, 65).unwrap();
    run_expecting(curator(&store).args(["ingest", "models"]).arg(&models), 0);
    run_expecting(curator(&store).args(["ingest", "queries"]).arg(&queries), 3);
    for c in json_lines(&stdout(&run_expecting(
        curator(&store).args(["review", "list", "--json"]),
        0,
    ))) {
        let id = c["id"].as_i64().unwrap().to_string();
        run_expecting(
            curator(&store).args(["review", "accept", &id, "--by", "mia"]),
            0,
        );
    }
    let created = run(curator(&store).args([
        "release",
        "create",
        "--dataset",
        "short",
        "--version",
        "1.0.0",
        "--notes",
        "heic",
        "--view-size",
        "99x65",
        "--by",
        "mia",
    ]));
    assert!(created.status.success(), "{}", stderr(&created));
    let export = |benchmark: &str, out: &Path, stills: Option<&str>| {
        let mut command = curator(&store);
        command
            .args(["export", "short-1.0.0", "--benchmark", benchmark, "--out"])
            .arg(out);
        if let Some(stills) = stills {
            command.args(["--stills", stills]);
        }
        run_expecting(&mut command, 0);
    };
    let captured = root.join("exports/captured");
    export("short30-st-sg", &captured, None);
    let exported = captured.join("files/queries/v01/sighted/prd001/IMG_0001.HEIC");
    let after = fs::read(&exported).unwrap();
    assert_eq!(after.len(), phone_heic.len(), "rewritten in place");
    assert!(!exiftool_private(&heif_fixture("heif_special/xiaomi.heic")).is_empty());
    assert_eq!(exiftool_private(&exported), Vec::<String>::new());
    let read_back = json_lines(&stdout(&run_expecting(
        curator(&store).args(["inspect", "--json"]).arg(&exported),
        0,
    )));
    assert_eq!(
        read_back[0]["gps_latitude"],
        Value::Null,
        "{:?}",
        read_back[0]
    );
    assert_eq!(read_back[0]["camera_make"], "Xiaomi");
    assert_eq!(read_back[0]["captured_at"], "2023-04-27T19:44:18.732");
    assert_eq!(read_back[0]["error"], Value::Null);
    let decoded = curator_validate::still::decode_heif(&after).unwrap();
    assert!(
        decoded == phone_pixels,
        "the exported HEIC decodes to other pixels"
    );
    let privacy = read_json(&captured.join("privacy.json"));
    let entry = privacy["files"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["file"] == "files/queries/v01/sighted/prd001/IMG_0001.HEIC")
        .expect("privacy.json lists the HEIC");
    assert!(
        entry["removed"]
            .as_array()
            .unwrap()
            .iter()
            .any(|r| r["field"] == "GPSLatitude" && r["category"] == "gps"),
        "{entry}"
    );
    assert_eq!(
        read_json(&captured.join("benchmark.json"))["stills"],
        "as-captured"
    );

    let blindfolded = root.join("exports/blindfolded");
    export("short30-st-bf", &blindfolded, None);
    let exported = blindfolded.join("files/queries/v01/blindfolded/prd002/camera.heic");
    let before = exiftool_private(&heif_fixture("heif_other/L_exif_xmp_iptc.heic"));
    assert!(
        before.iter().any(|k| k.contains("SerialNumber")),
        "{before:?}"
    );
    assert_eq!(exiftool_private(&exported), Vec::<String>::new());
    assert_eq!(
        curator_validate::still::decode_heif(&fs::read(&exported).unwrap()).unwrap(),
        curator_validate::still::decode_heif(
            &fs::read(heif_fixture("heif_other/L_exif_xmp_iptc.heic")).unwrap()
        )
        .unwrap()
    );

    // As JPEG: the HEIC becomes `IMG_0001.HEIC.jpg`, upright at its size, named by the tables
    // and benchmark.json; the JPEG still stays as captured.
    let as_jpeg = root.join("exports/jpeg");
    export("short30-st-sg", &as_jpeg, Some("jpeg"));
    let rendition = "files/queries/v01/sighted/prd001/IMG_0001.HEIC.jpg";
    let bytes = fs::read(as_jpeg.join(rendition)).unwrap();
    assert_eq!(
        image::guess_format(&bytes).unwrap(),
        image::ImageFormat::Jpeg
    );
    let jpeg = image::load_from_memory(&bytes).unwrap();
    assert_eq!((jpeg.width(), jpeg.height()), (2592, 1944));
    assert!(
        !as_jpeg
            .join("files/queries/v01/sighted/prd001/IMG_0001.HEIC")
            .exists()
    );
    assert!(
        as_jpeg
            .join("files/queries/v01/sighted/prd002/tower.jpg")
            .is_file()
    );
    let rows = all_rows(&as_jpeg);
    let row = rows
        .iter()
        .find(|r| r["record_id"] == "v01/sighted/prd001/IMG_0001.HEIC")
        .expect("the HEIC still has a row");
    assert_eq!(row["file"], rendition);
    let benchmark = read_json(&as_jpeg.join("benchmark.json"));
    assert_eq!(benchmark["stills"], "jpeg");
    let privacy = read_json(&as_jpeg.join("privacy.json"));
    assert!(
        privacy["files"]
            .as_array()
            .unwrap()
            .iter()
            .any(|f| f["file"] == rendition && f["removed"][0]["field"] == "all metadata"),
        "{privacy}"
    );
    let sums = fs::read_to_string(as_jpeg.join("SHA256SUMS")).unwrap();
    assert!(sums.contains(rendition), "SHA256SUMS names the rendition");

    // --stills is a SHORT flag.
    let refused = run_expecting(
        curator(&store)
            .args([
                "export",
                "short-1.0.0",
                "--benchmark",
                "rsm-loo",
                "--stills",
                "jpeg",
                "--out",
            ])
            .arg(root.join("exports/rsm")),
        1,
    );
    assert!(
        stderr(&refused).contains("--stills applies to short benchmarks only"),
        "{}",
        stderr(&refused)
    );
}

/// Built without the `heif` feature (`cargo test --no-default-features`), curator has no
/// libheif: a HEIC still is rejected with what to install, and the rest of the batch is stored.
#[cfg(not(feature = "heif"))]
#[test]
fn without_libheif_heic_stills_are_rejected_with_what_to_install() {
    let dir = tempfile::tempdir().unwrap();
    let store = store_with_products(dir.path(), &[1]);
    let queries = dir.path().join("queries");
    let folder = queries.join("v01/sighted/prd001");
    fs::create_dir_all(&folder).unwrap();
    fs::copy(
        heif_fixture("heif_special/xiaomi.heic"),
        folder.join("IMG_0001.HEIC"),
    )
    .unwrap();
    fs::copy(
        fixtures().join("image-rs-jpeg-decoder/benches/tower.jpg"),
        folder.join("tower.jpg"),
    )
    .unwrap();
    let output = run_expecting(
        curator(&store)
            .args(["ingest", "queries", "--json"])
            .arg(&queries),
        3,
    );
    let summary: Value = serde_json::from_str(stdout(&output).trim()).unwrap();
    assert_eq!(summary["added"], 1, "{summary}");
    assert_eq!(
        summary["rejected"][0]["reason"],
        "HEIC support was not built in: install libheif-dev (Debian: apt-get install \
         libheif-dev libheif1) and rebuild"
    );
}
