//! `curator stats short`: the per-group table of SPEC §2 from what is stored.

use std::fs;

use serde_json::Value;

use crate::support::*;

#[test]
fn the_group_table_counts_stills_per_group_and_product() {
    let dir = tempfile::tempdir().unwrap();
    // prd001..prd003 are SHORT-30; prd031 is a SHORT-100 distractor without queries.
    let store = store_with_products(dir.path(), &[1, 2, 3, 31]);
    let queries = dir.path().join("queries");
    // Two volunteers × both sessions × prd001 and prd002 × 3 stills; prd003 has none.
    let written = curator_testdata::write_query_tree(&queries, 2, &[1, 2], 3).unwrap();
    assert_eq!(written, 24);
    run_expecting(curator(&store).args(["ingest", "queries"]).arg(&queries), 0);

    let output = run_expecting(curator(&store).args(["stats", "short", "--json"]), 0);
    let stats: Value = serde_json::from_str(stdout(&output).trim()).unwrap();
    let group = |name: &str| &stats["groups"][name];
    for name in ["ST-SG", "ST-BF"] {
        assert_eq!(group(name)["images"], 12, "{stats}");
        // Over the three SHORT-30 products: 6, 6 and 0.
        assert_eq!(group(name)["per_product_min"], 0);
        assert_eq!(group(name)["per_product_max"], 6);
        assert!((group(name)["per_product_mean"].as_f64().unwrap() - 4.0).abs() < 1e-9);
    }
    assert_eq!(group("VF-SG")["images"], 0);
    assert_eq!(group("all")["images"], 24);
    assert_eq!(group("all")["per_product_max"], 12);
    assert_eq!(stats["products"], 3);

    let text = stdout(&run_expecting(curator(&store).args(["stats", "short"]), 0));
    assert!(
        text.lines()
            .any(|l| l.starts_with("ST-SG") && l.contains(" 12 ")),
        "{text}"
    );
}

/// A query set built to the published per-group figures of SPEC §2, scaled down by twenty for
/// the stills (ST-SG per-product mean 93.23 → 4.67, ST-BF 40.83 → 2.03 over the 30 products),
/// with one volunteer who took too few stills, and (when ffmpeg is there) videos whose frames
/// are the VF queries.
#[test]
fn a_query_set_built_to_the_published_figures_reproduces_them() {
    let dir = tempfile::tempdir().unwrap();
    let products: Vec<u32> = (1..=30).collect();
    let store = store_with_products(dir.path(), &products);
    let queries = dir.path().join("queries");
    let mut expected_sg = Vec::new();
    let mut expected_bf = Vec::new();
    let mut index = 0u64;
    let mut write = |volunteer: &str, condition: &str, product: u32, count: usize| {
        let folder = queries
            .join(volunteer)
            .join(condition)
            .join(format!("prd{product:03}"));
        fs::create_dir_all(&folder).unwrap();
        for _ in 0..count {
            fs::write(
                folder.join(format!("IMG_{index:05}.jpg")),
                curator_testdata::phone_jpeg(index),
            )
            .unwrap();
            index += 1;
        }
    };
    for &product in &products {
        let sighted = if product % 3 == 0 { 4 } else { 5 };
        let blindfolded = if product % 25 == 0 { 3 } else { 2 };
        write("v01", "sighted", product, sighted);
        write("v01", "blindfolded", product, blindfolded);
        expected_sg.push(sighted as u64);
        expected_bf.push(blindfolded as u64);
    }
    // v03 took a single still of one product.
    write("v03", "sighted", 7, 1);
    expected_sg[6] += 1;
    let decoder = std::process::Command::new("ffmpeg")
        .arg("-version")
        .output()
        .is_ok();
    let video = fixtures().join("drewnoakes-metadata-extractor-images/mp4/with-gps.mp4");
    if decoder {
        // Three products get a sighted video of three frames each.
        for product in [1, 2, 4] {
            let folder = queries.join("v01/sighted").join(format!("prd{product:03}"));
            fs::copy(&video, folder.join("VID_0001.mp4")).unwrap();
        }
    }
    let output = run(curator(&store).args(["ingest", "queries"]).arg(&queries));
    assert!(output.status.code() == Some(0), "{}", stderr(&output));

    let stats: Value = serde_json::from_str(
        stdout(&run_expecting(
            curator(&store).args(["stats", "short", "--json"]),
            0,
        ))
        .trim(),
    )
    .unwrap();
    let check = |group: &str, expected: &[u64], published_mean: f64| {
        let g = &stats["groups"][group];
        assert_eq!(
            g["images"],
            expected.iter().sum::<u64>(),
            "{group}: {stats}"
        );
        assert_eq!(
            g["per_product_min"],
            *expected.iter().min().unwrap(),
            "{group}"
        );
        assert_eq!(
            g["per_product_max"],
            *expected.iter().max().unwrap(),
            "{group}"
        );
        let mean = g["per_product_mean"].as_f64().unwrap();
        let exact = expected.iter().sum::<u64>() as f64 / expected.len() as f64;
        assert!((mean - exact).abs() < 1e-9, "{group}");
        assert!(
            (mean - published_mean / 20.0).abs() < 0.1,
            "{group}: mean {mean}"
        );
    };
    check("ST-SG", &expected_sg, 93.23);
    check("ST-BF", &expected_bf, 40.83);
    if decoder {
        assert_eq!(
            stats["groups"]["VF-SG"]["images"], 9,
            "three videos of three frames"
        );
        assert_eq!(stats["groups"]["VF-SG"]["per_product_max"], 3);
    }

    // With two stills requested per volunteer, product and session, v03's single still of
    // prd007 is flagged, and nothing else is.
    let report: Value = serde_json::from_str(
        stdout(&run(curator(&store).args([
            "validate",
            "short",
            "--json",
            "--min-stills",
            "2",
        ])))
        .trim(),
    )
    .unwrap();
    let too_few: Vec<&Value> = report["findings"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|f| f["code"] == "query-too-few-stills")
        .collect();
    assert_eq!(too_few.len(), 1, "{too_few:?}");
    let message = too_few[0]["message"].as_str().unwrap();
    assert!(
        message.contains("v03") && message.contains("prd007") && message.contains("sighted"),
        "{message}"
    );
}
