//! `curator validate short` on a generated model set with a known list of damaged cells: the
//! findings name exactly those cells, and the coverage picture shows them.

use std::collections::BTreeSet;
use std::fs;

use serde_json::Value;

use crate::support::*;

const W: u32 = 99;
const H: u32 = 65;

fn reencode(bytes: &[u8], quality: u8) -> Vec<u8> {
    let image = image::load_from_memory(bytes).unwrap().to_rgb8();
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, quality)
        .encode_image(&image)
        .unwrap();
    out
}

#[test]
fn findings_name_exactly_the_damaged_cells() {
    let dir = tempfile::tempdir().unwrap();
    let products: Vec<u32> = (1..=100).collect();
    let store = store_with_products(dir.path(), &products);
    let models = dir.path().join("models");
    curator_testdata::write_model_tree(&models, &products, W, H).unwrap();
    let view = |stem: &str| models.join(&stem[..6]).join(format!("{stem}.jpg"));
    let mask = |stem: &str| models.join(&stem[..6]).join(format!("{stem}_mask.png"));

    // 1. A deleted cell: view and mask gone.
    fs::remove_file(view("prd002_e1_r03")).unwrap();
    fs::remove_file(mask("prd002_e1_r03")).unwrap();
    // 2. A swapped-in file: prd004's view stands in prd005's cell, byte for byte.
    fs::copy(view("prd004_e3_r00"), view("prd005_e3_r00")).unwrap();
    // 3. A re-encoded duplicate: prd006's r01 picture, saved again, in the r02 cell.
    let again = reencode(&fs::read(view("prd006_e1_r01")).unwrap(), 70);
    fs::write(view("prd006_e1_r02"), again).unwrap();
    // 4. A blank mask.
    let blank = image::GrayImage::new(W, H);
    blank.save(mask("prd001_e1_r05")).unwrap();
    // 5. A mask of the wrong size.
    fs::write(
        mask("prd002_e3_r11"),
        curator_testdata::mask_png(W / 2, H / 2, 7),
    )
    .unwrap();
    // 6. One view from another camera.
    let canon = curator_testdata::Exif {
        make: Some("Canon".into()),
        model: Some("Canon EOS 600D".into()),
        ..Default::default()
    };
    fs::write(
        view("prd003_e1_r00"),
        curator_testdata::jpeg_with_exif(W, H, 99, 90, Some(&canon)),
    )
    .unwrap();

    run_expecting(curator(&store).args(["ingest", "models"]).arg(&models), 0);
    let picture = dir.path().join("coverage.svg");
    let output = run_expecting(
        curator(&store)
            .args([
                "validate",
                "short",
                "--json",
                "--view-size",
                "99x65",
                "--picture",
            ])
            .arg(&picture),
        3,
    );
    let report: Value = serde_json::from_str(stdout(&output).trim()).unwrap();
    let found: BTreeSet<(String, String, u64, u64)> = report["findings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            (
                f["code"].as_str().unwrap().to_string(),
                f["product_id"].as_str().unwrap_or("-").to_string(),
                f["elevation_cm"].as_u64().unwrap_or(0),
                f["rotation_deg"].as_u64().unwrap_or(0),
            )
        })
        .collect();
    let expected: BTreeSet<(String, String, u64, u64)> = [
        ("view-missing", "prd002", 17, 90),
        // A copy is reported on the later cell, naming the earlier one, which stays sound.
        ("duplicate-exact", "prd005", 68, 0),
        ("duplicate-perceptual", "prd006", 17, 60),
        // Saving the picture again dropped its EXIF, so its camera is not the product's.
        ("view-camera-mismatch", "prd006", 17, 60),
        ("mask-empty", "prd001", 17, 150),
        ("mask-size-mismatch", "prd002", 68, 330),
        ("view-camera-mismatch", "prd003", 17, 0),
    ]
    .into_iter()
    .map(|(c, p, e, r)| (c.to_string(), p.to_string(), e, r))
    .collect();
    // Each damaged cell is named, and nothing else is.
    let cells = |set: &BTreeSet<(String, String, u64, u64)>| -> BTreeSet<(String, u64, u64)> {
        set.iter().map(|(_, p, e, r)| (p.clone(), *e, *r)).collect()
    };
    assert_eq!(cells(&found), cells(&expected), "findings: {found:#?}");
    for item in &expected {
        assert!(found.contains(item), "missing {item:?} in {found:#?}");
    }
    assert_eq!(report["products"], 100);
    // prd004 keeps its original view; prd001, 002, 003, 005 and 006 have a damaged cell.
    assert_eq!(report["covered"], 95, "{}", report["coverage"]);
    assert_eq!(report["config"]["dhash_threshold"], 6);

    let svg = fs::read_to_string(&picture).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.contains("prd006"),
        "{}",
        &svg[..200]
    );
    assert!(
        svg.contains("prd002 17 cm 90°: missing"),
        "the picture names the missing cell"
    );

    // Incremental: nothing new to analyse, the same report; with the view size kept in the
    // store's settings, no flag is needed for it.
    let kept = run_expecting(
        curator(&store).args(["settings", "set", "--view-size", "99x65"]),
        0,
    );
    assert!(
        stdout(&kept).contains("view sizes        99x65\n"),
        "{}",
        stdout(&kept)
    );
    let again = run_expecting(curator(&store).args(["validate", "short", "--json"]), 3);
    let again: Value = serde_json::from_str(stdout(&again).trim()).unwrap();
    assert_eq!(again["findings"], report["findings"]);
    assert_eq!(again["config"]["view_sizes"], serde_json::json!([[99, 65]]));
    // A flag still wins over the store's settings, for that run only.
    let full_size = run_expecting(
        curator(&store).args(["validate", "short", "--json", "--view-size", "4928x3264"]),
        3,
    );
    let full_size: Value = serde_json::from_str(stdout(&full_size).trim()).unwrap();
    let wrong_size = full_size["findings"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|f| f["code"] == "view-wrong-size")
        .count();
    assert!(wrong_size > 3000, "{wrong_size} views of the wrong size");
    let shown = stdout(&run_expecting(
        curator(&store).args(["settings", "show", "--json"]),
        0,
    ));
    let shown: Value = serde_json::from_str(shown.trim()).unwrap();
    assert_eq!(
        shown["short_checks"]["view_sizes"],
        serde_json::json!([[99, 65]])
    );
    // A setting that does not make sense is refused, naming it, and nothing is kept.
    let refused = run_expecting(
        curator(&store).args(["settings", "set", "--mask-levels", "0,300"]),
        1,
    );
    assert!(
        stderr(&refused).contains("--mask-levels: \"300\""),
        "{}",
        stderr(&refused)
    );
    run_expecting(curator(&store).args(["settings", "reset"]), 0);
    let defaults = stdout(&run_expecting(
        curator(&store).args(["settings", "show"]),
        0,
    ));
    assert!(defaults.contains("the defaults"), "{defaults}");

    // Every code explains itself.
    let explained = run_expecting(
        curator(&store).args(["validate", "--explain", "view-missing"]),
        0,
    );
    assert!(
        stdout(&explained).contains("error"),
        "{}",
        stdout(&explained)
    );
    run_expecting(
        curator(&store).args(["validate", "--explain", "no-such-code"]),
        1,
    );
}
