//! Generators of sample data, test trees and benchmark inputs for curator.
//!
//! This crate owns deterministic fakes: JPEGs with hand-written EXIF, binary masks, product
//! catalogues and whole trees in the layouts of SPEC §4 (model views and queries). Same
//! arguments, same bytes, on every machine, so that generated fixtures can be committed and
//! benchmarks repeated. It must not depend on any other crate of the workspace, because its
//! output is what those crates are tested against; and it must not be used to stand in for the
//! real third-party files where a test is about how real phones write their files.

mod exif;
mod images;
pub mod journey;
mod trees;
pub mod video;

pub use exif::{Exif, exif_app1, exif_tiff};
pub use images::{
    PHONES, View, jpeg_with_exif, mask_png, model_view_jpeg, model_view_mask_png, phone_exif,
    phone_jpeg, phone_slot,
};
pub use trees::{
    SAMPLE_MISSING_VIEW, SAMPLE_PRODUCTS, SAMPLE_VIEW_SIZE, write_model_tree, write_phone_jpegs,
    write_products_csv, write_products_csv_for, write_query_tree, write_sample, write_views,
};

#[cfg(test)]
mod exiftool_tests {
    //! Cross-checks against exiftool, the reference reader: if it reads back what was written,
    //! the offsets, types and counts are right, not merely consistent with our own reader.

    use std::path::Path;
    use std::process::Command;

    use super::*;

    /// Runs `exiftool -n -json` on `path`, or returns `None` (with a note) when exiftool is not
    /// installed; on CI (env `CI` set) a missing exiftool fails the test instead.
    fn exiftool(path: &Path) -> Option<serde_json::Value> {
        let output = match Command::new("exiftool")
            .args(["-n", "-json"])
            .arg(path)
            .output()
        {
            Ok(output) => output,
            Err(error) if std::env::var_os("CI").is_none() => {
                eprintln!(
                    "skipping the exiftool cross-check: cannot run exiftool ({error}); apt-get install libimage-exiftool-perl"
                );
                return None;
            }
            Err(error) => panic!("CI is set but exiftool cannot run: {error}"),
        };
        assert!(
            output.status.success(),
            "exiftool failed: {}",
            String::from_utf8_lossy(&output.stderr)
        );
        let mut json: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
        Some(json[0].take())
    }

    fn assert_close(json: &serde_json::Value, key: &str, expected: f64) {
        let found = json[key]
            .as_f64()
            .unwrap_or_else(|| panic!("exiftool gave no number for {key}: {json}"));
        assert!(
            (found - expected).abs() < 1e-6,
            "{key}: wrote {expected}, exiftool read {found}"
        );
    }

    #[test]
    fn exiftool_reads_back_every_field() {
        let cases = [
            Exif {
                make: Some("samsung".into()),
                model: Some("GT-I9505".into()),
                datetime_original: Some("2013:06:14 17:03:59".into()),
                subsec_original: Some("042".into()),
                offset_time_original: Some("+03:00".into()),
                orientation: Some(6),
                gps: Some((-33.856_784, 151.215_297, Some(-12.25))),
            },
            Exif {
                // Strings of 1 to 4 bytes with the NUL are stored inline in the entry.
                make: Some("LG".into()),
                model: Some("Nexus 4".into()),
                datetime_original: Some("2014:01:31 23:59:59".into()),
                subsec_original: Some("7".into()),
                offset_time_original: Some("-05:00".into()),
                orientation: Some(1),
                gps: Some((51.498_8, -0.174_9, None)),
            },
            phone_exif(12),
        ];
        let dir = tempfile::tempdir().unwrap();
        for (number, exif) in cases.iter().enumerate() {
            let path = dir.path().join(format!("case{number}.jpg"));
            std::fs::write(&path, jpeg_with_exif(48, 32, number as u64, 90, Some(exif))).unwrap();
            let Some(json) = exiftool(&path) else { return };
            assert!(json.get("Warning").is_none(), "exiftool warns: {json}");
            let text = |key: &str| json[key].as_str().map(str::to_owned);
            assert_eq!(text("Make"), exif.make, "{json}");
            assert_eq!(text("Model"), exif.model);
            assert_eq!(text("DateTimeOriginal"), exif.datetime_original);
            assert_eq!(text("OffsetTimeOriginal"), exif.offset_time_original);
            // exiftool prints digit-only strings as numbers, so compare the text of the value.
            let subsec = json["SubSecTimeOriginal"]
                .to_string()
                .trim_matches('"')
                .to_owned();
            assert_eq!(Some(subsec), exif.subsec_original);
            assert_eq!(
                json["Orientation"].as_u64().map(|value| value as u16),
                exif.orientation
            );
            let (latitude, longitude, altitude_m) = exif.gps.unwrap();
            assert_close(&json, "GPSLatitude", latitude);
            assert_close(&json, "GPSLongitude", longitude);
            match altitude_m {
                Some(altitude_m) => assert_close(&json, "GPSAltitude", altitude_m),
                None => assert!(json.get("GPSAltitude").is_none()),
            }
            assert_eq!(json["ImageWidth"], 48);
        }
    }

    #[test]
    fn exiftool_reads_model_views_as_the_studio_camera() {
        let dir = tempfile::tempdir().unwrap();
        let view = View {
            product: 31,
            elevation: 3,
            rotation: 11,
        };
        let path = dir.path().join("view.jpg");
        std::fs::write(&path, model_view_jpeg(view, 99, 65)).unwrap();
        let Some(json) = exiftool(&path) else { return };
        assert_eq!(json["Make"], "NIKON CORPORATION");
        assert_eq!(json["Model"], "NIKON D7000");
        assert!(json.get("GPSLatitude").is_none());
        assert_eq!(
            json["DateTimeOriginal"].as_str().unwrap()[..10],
            *"2014:04:01"
        );
    }
}
