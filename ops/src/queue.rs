//! The maintainers' queue of contributions: every contribution, filtered by state, kind,
//! volunteer and whether the checks found errors in it, sorted and paged; the next pending
//! one after a decision; and a contribution's history of decisions.

use std::collections::{HashMap, HashSet};

use curator_schema::{Contribution, ContributionKind, Decision, ReviewState, StoreError};
use curator_validate::short::Severity;

use crate::curation::Curation;

/// Contributions on one page of the queue.
pub const PAGE_SIZE: usize = 50;

/// Which order the queue is in.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Order {
    /// The longest waiting first.
    #[default]
    Oldest,
    Newest,
}

/// What the queue shows.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct QueueFilter {
    pub state: Option<ReviewState>,
    pub kind: Option<ContributionKind>,
    pub volunteer: Option<String>,
    /// Only those whose files (or whose product's grid) have an error finding.
    pub with_errors: bool,
    pub order: Order,
    /// From 1.
    pub page: usize,
}

/// A contribution in the queue with what the checks found in it.
#[derive(Debug, Clone)]
pub struct QueueEntry {
    pub contribution: Contribution,
    pub errors: usize,
    pub warnings: usize,
}

/// One page of the queue.
#[derive(Debug, Clone)]
pub struct Queue {
    pub entries: Vec<QueueEntry>,
    /// How many contributions the filter keeps, over all pages.
    pub matching: usize,
    pub page: usize,
    pub pages: usize,
    /// Everyone contributions are recorded under, for the volunteer filter.
    pub volunteers: Vec<String>,
}

/// The queue as `filter` asks.
pub async fn queue(curation: &Curation, filter: &QueueFilter) -> Result<Queue, StoreError> {
    let all = curation.reader().contributions(None).await?;
    let mut volunteers: Vec<String> = all.iter().filter_map(|c| c.volunteer.clone()).collect();
    volunteers.sort();
    volunteers.dedup();
    let counts = finding_counts(curation, &all).await?;
    let mut kept: Vec<QueueEntry> = all
        .into_iter()
        .filter(|c| filter.state.is_none_or(|s| c.state == s))
        .filter(|c| filter.kind.is_none_or(|k| c.kind == k))
        .filter(|c| {
            filter
                .volunteer
                .as_ref()
                .is_none_or(|v| c.volunteer.as_ref() == Some(v))
        })
        .map(|c| {
            let (errors, warnings) = counts.get(&c.contribution_id).copied().unwrap_or((0, 0));
            QueueEntry {
                contribution: c,
                errors,
                warnings,
            }
        })
        .filter(|e| !filter.with_errors || e.errors > 0)
        .collect();
    kept.sort_by_key(|e| {
        (
            e.contribution.created_unix_ns,
            e.contribution.contribution_id,
        )
    });
    if filter.order == Order::Newest {
        kept.reverse();
    }
    let matching = kept.len();
    let pages = matching.div_ceil(PAGE_SIZE).max(1);
    let page = filter.page.clamp(1, pages);
    let entries = kept
        .into_iter()
        .skip((page - 1) * PAGE_SIZE)
        .take(PAGE_SIZE)
        .collect();
    Ok(Queue {
        entries,
        matching,
        page,
        pages,
        volunteers,
    })
}

/// Errors and warnings per contribution: the SHORT findings about its files, its product's grid
/// (model views) or its volunteer's queries as a whole, and a journey's alignment findings.
async fn finding_counts(
    curation: &Curation,
    contributions: &[Contribution],
) -> Result<HashMap<i64, (usize, usize)>, StoreError> {
    let mut counts: HashMap<i64, (usize, usize)> = HashMap::new();
    let mut add = |id: i64, error: bool| {
        let entry = counts.entry(id).or_default();
        if error {
            entry.0 += 1;
        } else {
            entry.1 += 1;
        }
    };
    let snapshot = curation.short_snapshot().await?;
    let findings = &snapshot.report.findings;
    let paths: Vec<&str> = findings
        .iter()
        .filter_map(|f| f.path.as_deref())
        .collect::<HashSet<_>>()
        .into_iter()
        .collect();
    let mut by_path: HashMap<String, Vec<i64>> = HashMap::new();
    for (path, id) in curation.reader().contributions_of_paths(&paths).await? {
        by_path.entry(path).or_default().push(id);
    }
    let mut grids: HashMap<&str, Vec<i64>> = HashMap::new();
    let mut queries: HashMap<&str, Vec<i64>> = HashMap::new();
    for c in contributions {
        match c.kind {
            ContributionKind::ModelViews => {
                grids.entry(&c.subject).or_default().push(c.contribution_id)
            }
            ContributionKind::Queries => {
                if let Some(v) = &c.volunteer {
                    queries.entry(v).or_default().push(c.contribution_id);
                }
            }
            ContributionKind::Journey => {}
        }
    }
    for f in findings {
        let error = f.severity == Severity::Error;
        let ids: &[i64] = match (&f.path, &f.volunteer, &f.product_id) {
            (Some(path), _, _) => by_path.get(path).map_or(&[], Vec::as_slice),
            (None, Some(volunteer), _) => {
                queries.get(volunteer.as_str()).map_or(&[], Vec::as_slice)
            }
            (None, None, Some(product))
                if f.code.starts_with("view-") || f.code.starts_with("mask-") =>
            {
                grids.get(product.as_str()).map_or(&[], Vec::as_slice)
            }
            _ => &[],
        };
        for &id in ids {
            add(id, error);
        }
    }
    for journey in curation.reader().list_journeys().await? {
        let Some(id) = journey.contribution_id.filter(|_| journey.findings > 0) else {
            continue;
        };
        if let Some(alignment) = curation.reader().alignment(journey.journey_id).await? {
            for f in &alignment.findings {
                add(id, f.severity == "error");
            }
        }
    }
    Ok(counts)
}

/// The pending contribution to review after `after`: the oldest one other than it.
pub async fn next_pending(curation: &Curation, after: i64) -> Result<Option<i64>, StoreError> {
    let mut pending = curation
        .reader()
        .contributions(Some(ReviewState::Pending))
        .await?;
    pending.sort_by_key(|c| (c.created_unix_ns, c.contribution_id));
    Ok(pending
        .iter()
        .map(|c| c.contribution_id)
        .find(|&id| id != after))
}

/// Every decision taken on contribution `id`, oldest first.
pub async fn history(curation: &Curation, id: i64) -> Result<Vec<Decision>, StoreError> {
    curation.reader().decisions_of(id).await
}
