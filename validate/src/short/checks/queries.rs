//! The query checks: each query's product, file and capture, and enough stills per
//! volunteer, product and session.

use std::collections::{BTreeMap, HashMap};

use curator_schema::{AssetRole, BlobAnalysis, FirstRelease, Product, ProductId, Sha256};

use super::record::CheckRecord;
use super::{Findings, pixel_size, size_text};
use crate::short::ShortConfig;

/// Whether a size lies in the published range, comparing smaller with smaller side and larger
/// with larger, so portrait and landscape shots are judged alike.
fn in_range(size: (u32, u32), min: (u32, u32), max: (u32, u32)) -> bool {
    let sorted = |(a, b): (u32, u32)| (a.min(b), a.max(b));
    let (small, large) = sorted(size);
    let (min_small, min_large) = sorted(min);
    let (max_small, max_large) = sorted(max);
    (min_small..=max_small).contains(&small) && (min_large..=max_large).contains(&large)
}

/// The volunteer, product and session a query still is counted under.
pub(super) type StillsKey = (String, ProductId, String);

/// The query checks: each query's product, file and capture, then the number of stills per
/// volunteer, product and session.
pub(super) fn check_queries(
    records: &[CheckRecord],
    analyses: &HashMap<Sha256, BlobAnalysis>,
    config: &ShortConfig,
    catalogue: &BTreeMap<ProductId, &Product>,
    queries: &[usize],
    out: &mut Findings,
) {
    let mut stills: BTreeMap<StillsKey, usize> = BTreeMap::new();
    for &q in queries {
        let query = &records[q];
        if let Some(key) = check_query(query, analyses.get(&query.sha256), config, catalogue, out) {
            *stills.entry(key).or_default() += 1;
        }
    }
    for (key, count) in &stills {
        check_stills(key, *count, config, out);
    }
}

/// Checks one query's product, file and capture; returns the key its still counts under.
/// Stills are counted only for SHORT-30 products: others are already reported as wrong
/// products, and counting them would only add noise.
pub(super) fn check_query(
    query: &CheckRecord,
    analysis: Option<&BlobAnalysis>,
    config: &ShortConfig,
    catalogue: &BTreeMap<ProductId, &Product>,
    out: &mut Findings,
) -> Option<StillsKey> {
    let is_still = query.role == AssetRole::QueryStill;
    let short30 = check_query_product(query, catalogue, out);
    check_query_file(query, analysis, config, out);
    check_query_capture(query, out);
    (is_still && short30).then(|| {
        let volunteer = query.volunteer.as_deref().unwrap_or("unknown").to_owned();
        let session = query
            .condition
            .map_or_else(|| "unknown".to_owned(), |c| c.as_str().to_owned());
        (volunteer, query.product_id, session)
    })
}

/// Reports a volunteer, product and session with fewer stills than requested.
pub(super) fn check_stills(
    (volunteer, product, session): &StillsKey,
    count: usize,
    config: &ShortConfig,
    out: &mut Findings,
) {
    if count < config.min_stills {
        out.push(
            "query-too-few-stills",
            Some(*product),
            None,
            None,
            format!(
                "expected at least {} stills from volunteer {volunteer} of {product} in the \
                 {session} session, found {count}",
                config.min_stills
            ),
        );
        out.about_volunteer(volunteer);
    }
}

/// Checks that a query's product is a SHORT-30 product of the catalogue; returns whether it
/// is.
fn check_query_product(
    query: &CheckRecord,
    catalogue: &BTreeMap<ProductId, &Product>,
    out: &mut Findings,
) -> bool {
    let product = Some(query.product_id);
    let path = Some(&*query.path);
    let mut short30 = false;
    match catalogue.get(&query.product_id) {
        None => out.push(
            "query-product-unknown",
            product,
            None,
            path,
            format!("expected a catalogue product, found {}", query.product_id),
        ),
        Some(p) if p.first_release != FirstRelease::Short30 => out.push(
            "query-product-not-short30",
            product,
            None,
            path,
            format!(
                "expected a SHORT-30 product, found {} of {}",
                query.product_id,
                p.first_release.as_str()
            ),
        ),
        Some(_) => short30 = true,
    }
    short30
}

/// Checks a query's file: that it reads, that its kind matches its group, and that its
/// resolution is in the published range.
fn check_query_file(
    query: &CheckRecord,
    analysis: Option<&BlobAnalysis>,
    config: &ShortConfig,
    out: &mut Findings,
) {
    let product = Some(query.product_id);
    let path = Some(&*query.path);
    let is_still = query.role == AssetRole::QueryStill;
    let unreadable = query.metadata.error.as_deref().or_else(|| {
        analysis
            .filter(|a| is_still && !a.decoded)
            .map(|a| a.error.as_deref().unwrap_or("a decoding failure"))
    });
    if let Some(error) = &unreadable {
        out.push(
            "query-unreadable",
            product,
            None,
            path,
            format!("expected a readable file, found {error}"),
        );
    } else {
        let media = query
            .metadata
            .media_type
            .as_deref()
            .unwrap_or("no media type");
        if is_still && !query.metadata.is_still_image() {
            out.push(
                "query-group-mismatch",
                product,
                None,
                path,
                format!("expected an image for a still query, found {media}"),
            );
        } else if !is_still && !query.metadata.is_video() {
            out.push(
                "query-group-mismatch",
                product,
                None,
                path,
                format!("expected a video for a video query, found {media}"),
            );
        } else if let (Some(group), Some(expected)) = (
            query.group,
            query.condition.and_then(|c| query.role.query_group(c)),
        ) && group != expected
        {
            out.push(
                "query-group-mismatch",
                product,
                None,
                path,
                format!("expected group {expected}, found {group}"),
            );
        }
        if let Some(size) = pixel_size(query, analysis)
            && !in_range(size, config.query_min, config.query_max)
        {
            out.push(
                "query-resolution-out-of-range",
                product,
                None,
                path,
                format!(
                    "expected between {} and {} in either orientation, found {}",
                    size_text(Some(config.query_min)),
                    size_text(Some(config.query_max)),
                    size_text(Some(size))
                ),
            );
        }
    }
}

/// Checks what a query says of its capture: the phone it was taken with and, for a video,
/// that its frames are extracted.
fn check_query_capture(query: &CheckRecord, out: &mut Findings) {
    let product = Some(query.product_id);
    let path = Some(&*query.path);
    let is_still = query.role == AssetRole::QueryStill;
    let no_phone = query.device_make.is_none()
        && query.device_model.is_none()
        && query.metadata.camera_make.is_none()
        && query.metadata.camera_model.is_none();
    if no_phone {
        out.push(
            "query-phone-unknown",
            product,
            None,
            path,
            "expected a phone make and model from metadata or the volunteer's declaration, \
             found neither"
                .to_owned(),
        );
    }
    if !is_still && query.frames_state.as_deref() != Some("extracted") {
        out.push(
            "query-video-frames-pending",
            product,
            None,
            path,
            format!(
                "expected extracted frames, found frames {}",
                query.frames_state.as_deref().unwrap_or("not recorded")
            ),
        );
    }
}
