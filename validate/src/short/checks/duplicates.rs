//! Exact and perceptual duplicates: among the model views of different cells, and between
//! query stills and model views.

use std::collections::{HashMap, HashSet};

use curator_schema::{AssetRole, BlobAnalysis, Sha256};

use super::record::CheckRecord;
use super::{Findings, describe, record_cell};
use crate::short::ShortConfig;
use crate::short::analyse::same_picture;

/// Exact and perceptual duplicates among model views of different cells (two files of one
/// cell are already `view-duplicate-cell`). Returns the records reported, whose cells are
/// then unsound.
pub(super) fn find_view_duplicates(
    records: &[CheckRecord],
    analyses: &HashMap<Sha256, BlobAnalysis>,
    config: &ShortConfig,
    views: &[(usize, u32)],
    out: &mut Findings,
) -> HashSet<usize> {
    let mut duplicated = HashSet::new();
    let mut first_by_sha: HashMap<Sha256, (usize, u32)> = HashMap::new();
    for &(i, key) in views {
        let record = &records[i];
        match first_by_sha.get(&record.sha256) {
            Some(&(first, first_key)) if first_key != key => {
                exact_view(records, i, first, out);
                duplicated.insert(i);
            }
            Some(_) => {}
            None => {
                first_by_sha.insert(record.sha256, (i, key));
            }
        }
    }

    // A tight loop over (analysis, cell key, record): 3,600 views make 6.5 M pairs.
    let hashed: Vec<(&BlobAnalysis, u32, usize)> = views
        .iter()
        .filter_map(|&(i, key)| {
            let analysis = analyses.get(&records[i].sha256)?;
            (analysis.decoded && analysis.dhash.is_some()).then_some((analysis, key, i))
        })
        .collect();
    for (j, &(aj, kj, rj)) in hashed.iter().enumerate() {
        if duplicated.contains(&rj) {
            continue;
        }
        let found = hashed[..j].iter().find_map(|&(ai, ki, ri)| {
            if ki == kj || records[ri].sha256 == records[rj].sha256 {
                return None;
            }
            same_picture(ai, aj, config.dhash_threshold).map(|distance| (distance, ri))
        });
        if let Some((distance, ri)) = found {
            perceptual_view(records, config, rj, (distance, ri), out);
            duplicated.insert(rj);
        }
    }
    duplicated
}

/// Query stills equal to a model view, exactly or perceptually: training data in a test.
pub(super) fn check_queries_against_views(
    records: &[CheckRecord],
    analyses: &HashMap<Sha256, BlobAnalysis>,
    config: &ShortConfig,
    views: &[(usize, u32)],
    queries: &[usize],
    out: &mut Findings,
) {
    let mut by_sha: HashMap<Sha256, usize> = HashMap::new();
    for &(i, _) in views {
        by_sha.entry(records[i].sha256).or_insert(i);
    }
    let hashed: Vec<(&BlobAnalysis, usize)> = views
        .iter()
        .filter_map(|&(i, _)| {
            let analysis = analyses.get(&records[i].sha256)?;
            (analysis.decoded && analysis.dhash.is_some()).then_some((analysis, i))
        })
        .collect();
    for &q in queries {
        let query = &records[q];
        if query.role != AssetRole::QueryStill {
            continue;
        }
        if let Some(&view) = by_sha.get(&query.sha256) {
            exact_query(records, q, view, out);
            continue;
        }
        let Some(aq) = analyses.get(&query.sha256) else {
            continue;
        };
        let found = hashed.iter().find_map(|&(av, view)| {
            same_picture(av, aq, config.dhash_threshold).map(|distance| (distance, view))
        });
        if let Some(found) = found {
            perceptual_query(records, config, q, found, out);
        }
    }
}

/// Reports view `i` as the same bytes as the earlier view `first` of another cell.
pub(super) fn exact_view(records: &[CheckRecord], i: usize, first: usize, out: &mut Findings) {
    let record = &records[i];
    out.push(
        "duplicate-exact",
        Some(record.product_id),
        record_cell(record),
        Some(&record.path),
        format!(
            "expected distinct bytes per view, found the same bytes as {}",
            describe(&records[first])
        ),
    );
}

/// Reports view `j` as the same picture as the earlier view `i` of another cell, `distance`
/// bits apart.
pub(super) fn perceptual_view(
    records: &[CheckRecord],
    config: &ShortConfig,
    j: usize,
    (distance, i): (u32, usize),
    out: &mut Findings,
) {
    let record = &records[j];
    out.push(
        "duplicate-perceptual",
        Some(record.product_id),
        record_cell(record),
        Some(&record.path),
        format!(
            "expected a distinct picture per view, found the same picture as {} \
             (dhash distance {}, threshold {})",
            describe(&records[i]),
            distance,
            config.dhash_threshold
        ),
    );
}

/// Reports query still `q` as the same bytes as model view `view`.
pub(super) fn exact_query(records: &[CheckRecord], q: usize, view: usize, out: &mut Findings) {
    let query = &records[q];
    out.push(
        "duplicate-exact",
        Some(query.product_id),
        None,
        Some(&query.path),
        format!(
            "expected a query distinct from every model view, found the same bytes as {}",
            describe(&records[view])
        ),
    );
}

/// Reports query still `q` as the same picture as model view `view`, `distance` bits apart.
pub(super) fn perceptual_query(
    records: &[CheckRecord],
    config: &ShortConfig,
    q: usize,
    (distance, view): (u32, usize),
    out: &mut Findings,
) {
    let query = &records[q];
    out.push(
        "duplicate-perceptual",
        Some(query.product_id),
        None,
        Some(&query.path),
        format!(
            "expected a query distinct from every model view, found the same picture \
             as {} (dhash distance {}, threshold {})",
            describe(&records[view]),
            distance,
            config.dhash_threshold
        ),
    );
}
