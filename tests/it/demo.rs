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

    let again = stdout(&run_expecting(curator(&store).arg("demo"), 0));
    assert!(
        again.contains("models: 0 added, 214 already stored"),
        "{again}"
    );
    assert_eq!(stored_records(&store), records);
}
