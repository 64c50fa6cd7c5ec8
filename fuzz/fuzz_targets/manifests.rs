//! The hand-written files of a contribution: `journey.toml`, `volunteer.toml`, `products.csv`
//! and a frames folder's `frames.csv`. Every input goes through all four parsers (each is
//! cheap, and the fuzzer's coverage tells them apart). None may panic, and what each accepts
//! must hold what its checks promise.

#![no_main]

use std::collections::HashSet;
use std::path::Path;

use curator_ingest::journey::{parse_frames_csv, parse_journey_manifest};
use curator_ingest::layout::{parse_products_csv, parse_volunteer_file, valid_pseudonym};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok((products, errors)) = parse_products_csv(data) {
        let mut ids = HashSet::new();
        for product in &products {
            assert!(ids.insert(product.product_id), "{product:?} listed twice");
            assert!(!product.name.is_empty() && product.name.trim() == product.name);
        }
        assert!(errors.iter().all(|e| !e.reason.is_empty()));
    }
    if let Ok(pts) = parse_frames_csv(Path::new("frames.csv"), data) {
        assert!(!pts.is_empty());
        assert!(pts.iter().all(|t| t.is_finite()));
        assert!(pts.windows(2).all(|w| w[0] < w[1]), "{pts:?}");
    }
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(manifest) = parse_journey_manifest(Path::new("journey.toml"), text) {
        assert!(manifest.pass >= 1);
        assert!(valid_pseudonym(&manifest.volunteer));
        assert!(!manifest.device.trim().is_empty() && !manifest.consent.trim().is_empty());
        assert!(
            manifest
                .start_unix_s
                .is_none_or(|s| s.is_finite() && s > 0.0)
        );
    }
    if let Ok(volunteer) = parse_volunteer_file("v01", text) {
        for value in [
            &volunteer.consent,
            &volunteer.phone_make,
            &volunteer.phone_model,
        ]
        .into_iter()
        .flatten()
        {
            assert!(!value.is_empty() && value.trim() == value, "{volunteer:?}");
        }
    }
});
