//! Review decisions and releases: accepting or rejecting contributions, creating a release
//! (an immutable manifest of the accepted, consented records of a dataset), and the read
//! models of a release that `curator release show` and `--json` report.

use std::collections::BTreeMap;

use curator_export::manifest::Manifest;
use curator_schema::{Contribution, ReleaseRow, ReviewError, ReviewState, Store, StoreError};

pub use curator_export::prepare::{PrepareError, find_release};
pub use curator_export::release::{CreatedRelease, ReleaseError, ReleaseRequest};

/// Why a review decision was refused.
#[derive(Debug, thiserror::Error)]
pub enum DecisionError {
    /// Some ids name no contribution; nothing was decided.
    #[error("no contribution {}: nothing was decided", join(.0))]
    Unknown(Vec<i64>),
    /// A rejection must say why.
    #[error("a rejection needs a reason: say why the contribution is rejected")]
    NoReason,
    /// A file to leave out is not one of the contribution's.
    #[error(transparent)]
    LeaveOut(#[from] crate::review::ReviewError),
    #[error(transparent)]
    Review(#[from] ReviewError),
    #[error(transparent)]
    Store(#[from] StoreError),
}

fn join(ids: &[i64]) -> String {
    ids.iter()
        .map(i64::to_string)
        .collect::<Vec<_>>()
        .join(", ")
}

/// Accept or reject contributions.
#[derive(Debug, Clone)]
pub struct DecisionRequest<'a> {
    pub ids: &'a [i64],
    /// `Accepted` or `Rejected`.
    pub state: ReviewState,
    pub reason: Option<&'a str>,
    pub decided_by: &'a str,
    /// Paths of files to accept the contribution without (one contribution, accepted).
    pub leave_out: &'a [String],
}

/// Decides every contribution of the request, or none: every id must exist before any is
/// decided, so a typo changes nothing. Gives the contributions as decided.
pub async fn decide(
    store: &Store,
    request: &DecisionRequest<'_>,
) -> Result<Vec<Contribution>, DecisionError> {
    if request.state == ReviewState::Rejected && request.reason.is_none_or(|r| r.trim().is_empty())
    {
        return Err(DecisionError::NoReason);
    }
    let mut unknown = Vec::new();
    for &id in request.ids {
        if store.contribution(id).await?.is_none() {
            unknown.push(id);
        }
    }
    if !unknown.is_empty() {
        return Err(DecisionError::Unknown(unknown));
    }
    if request.state == ReviewState::Rejected && !request.leave_out.is_empty() {
        return Err(crate::review::ReviewError::LeaveOutOnReject.into());
    }
    let mut leave_out = Vec::new();
    for &id in request.ids {
        leave_out.push(crate::review::records_at(store, id, request.leave_out).await?);
    }
    let mut decided = Vec::with_capacity(request.ids.len());
    for (&id, leave_out) in request.ids.iter().zip(&leave_out) {
        decided.push(
            store
                .decide_leaving_out(
                    id,
                    request.state,
                    request.reason,
                    request.decided_by,
                    leave_out,
                )
                .await?,
        );
    }
    Ok(decided)
}

/// A pending contribution and whether it was accepted.
#[derive(Debug, Clone)]
pub struct PendingDecision {
    pub contribution: Contribution,
    /// False when it was left pending because no consent is recorded.
    pub accepted: bool,
}

/// Accepts every pending contribution whose consent is recorded (the demo's review); the
/// others stay pending. Gives every pending contribution, in the store's order.
pub async fn accept_consented(
    store: &Store,
    reason: &str,
    decided_by: &str,
) -> Result<Vec<PendingDecision>, DecisionError> {
    let pending = store.contributions(Some(ReviewState::Pending)).await?;
    let mut decisions = Vec::with_capacity(pending.len());
    for contribution in pending {
        let accepted = contribution.consented();
        if accepted {
            store
                .decide(
                    contribution.contribution_id,
                    ReviewState::Accepted,
                    Some(reason),
                    decided_by,
                )
                .await?;
        }
        decisions.push(PendingDecision {
            contribution,
            accepted,
        });
    }
    Ok(decisions)
}

/// Creates a release as `curator release create` asks: the accepted, consented contributions
/// of the dataset, validated, frozen and stored.
pub async fn create(
    store: &Store,
    request: &ReleaseRequest,
) -> Result<CreatedRelease, ReleaseError> {
    curator_export::release::create_release(store, request).await
}

/// A release's facts and counts, as `release show --json` and `release create --json` print
/// them.
pub fn facts(row: &ReleaseRow, m: &Manifest) -> serde_json::Value {
    serde_json::json!({
        "name": row.name,
        "dataset": row.dataset,
        "version": row.version,
        "parent": row.parent,
        "manifest_sha256": row.manifest_sha256,
        "records": row.records,
        "created": m.created,
        "created_by": m.created_by,
        "tool_version": m.tool_version,
        "notes": m.notes,
        "license": m.license,
        "contributions": m.contributions,
        "left_out": m.left_out,
        "validation": {
            "allowed": m.validation.allowed,
            "counts": m.validation.counts,
        },
        "journeys": m.rsm.as_ref().map(|r| r.journeys.len()),
        "views": m.short.as_ref().map(|s| s.views.len()),
        "queries": m.short.as_ref().map(|s| s.queries.len()),
        "privacy_files": m.privacy.len(),
    })
}

/// The query images of a SHORT release per query group: a still counts once, a video query
/// once per extracted frame.
pub fn query_images_by_group(m: &Manifest) -> BTreeMap<&str, usize> {
    let mut groups = BTreeMap::<&str, usize>::new();
    for q in m.short.iter().flat_map(|s| &s.queries) {
        *groups.entry(q.group.name()).or_default() += if q.is_video() { q.frames.len() } else { 1 };
    }
    groups
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn a_decision_needs_known_ids_and_a_rejection_a_reason() {
        let dir = tempfile::tempdir().unwrap();
        let (store, _) = Store::init(&dir.path().join("store")).await.unwrap();
        let ids = [3, 5];
        let request = DecisionRequest {
            ids: &ids,
            state: ReviewState::Accepted,
            reason: None,
            decided_by: "maintainer",
            leave_out: &[],
        };
        let error = decide(&store, &request).await.unwrap_err();
        assert!(matches!(&error, DecisionError::Unknown(ids) if ids == &[3, 5]));
        assert_eq!(
            error.to_string(),
            "no contribution 3, 5: nothing was decided"
        );

        let rejection = DecisionRequest {
            state: ReviewState::Rejected,
            reason: Some("  "),
            ..request
        };
        let error = decide(&store, &rejection).await.unwrap_err();
        assert!(matches!(error, DecisionError::NoReason), "{error}");
        assert!(accept_consented(&store, "r", "m").await.unwrap().is_empty());
        store.close().await;
    }
}
