//! The predictions reader (`curator_evaluate::predictions::parse_predictions`) for both
//! datasets on arbitrary bytes. It must never panic, and predictions it accepts must survive
//! the round trip through `write_predictions` (the baselines' writer) unchanged.

#![no_main]

use std::path::Path;

use curator_evaluate::predictions::{Predictions, parse_predictions, write_predictions};
use curator_schema::Dataset;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    for dataset in Dataset::ALL {
        let Ok(parsed) = parse_predictions(Path::new("predictions.csv"), data, dataset) else {
            continue;
        };
        let written = write_predictions(&parsed);
        let again = parse_predictions(Path::new("written.csv"), &written, dataset)
            .unwrap_or_else(|e| panic!("written predictions do not parse again: {e}"));
        assert_eq!(without_lines(parsed), without_lines(again));
    }
});

/// The predictions with their line numbers cleared, which differ between the two files.
fn without_lines(mut predictions: Predictions) -> Predictions {
    match &mut predictions {
        Predictions::Rsm(rows) => rows.iter_mut().for_each(|r| r.line = 0),
        Predictions::Short(rows) => rows.iter_mut().for_each(|r| r.line = 0),
    }
    predictions
}
