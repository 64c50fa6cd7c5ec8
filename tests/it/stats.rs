//! `curator stats short`: the per-group table of SPEC §2 from what is stored.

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
