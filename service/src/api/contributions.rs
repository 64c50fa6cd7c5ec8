//! `/api/v1/contributions`: submit, list, show, accept and reject.

use axum::Json;
use axum::body::Bytes;
use axum::extract::rejection::JsonRejection;
use axum::extract::{Path as UrlPath, Query, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use curator_ops::review::{self, DecisionRequest, ReviewError};
use curator_ops::submission::{self, SubmissionError, SubmissionRequest};
use curator_ops::wire::{self, Verdict};
use curator_schema::ReviewState;
use serde::Deserialize;
use serde_json::Value;

use super::{json_body, render, who};
use crate::AppState;
use crate::auth::{Caller, Maintainer};
use crate::error::{ApiError, ApiResult};

/// The answer to a refused submission (or question about missing contents).
pub(super) fn submission_error(error: SubmissionError) -> ApiError {
    use SubmissionError as E;
    let message = error.to_string();
    match error {
        E::InvalidKind(_) => ApiError::bad_request("invalid-kind", message),
        E::NoFiles => ApiError::bad_request("no-files", message),
        E::TooManyFiles | E::TooManyAsked => ApiError::bad_request("too-many-files", message),
        E::InvalidSha256(_) => ApiError::bad_request("invalid-sha256", message),
        E::InvalidPath { .. } | E::NamedTwice(_) => ApiError::bad_request("invalid-path", message),
        E::StudioWork | E::OthersQueries { .. } | E::OthersJourney { .. } => {
            ApiError::forbidden(message)
        }
        E::Withdrawn(_) => ApiError::new(StatusCode::FORBIDDEN, "consent-withdrawn", message),
        E::UploadIncomplete(_) => ApiError::unprocessable("upload-incomplete", message),
        E::BlobMissing(_) => ApiError::unprocessable("blob-missing", message),
        E::NoManifest | E::ManifestNotText | E::InvalidManifest(_) => {
            ApiError::unprocessable("invalid-manifest", message)
        }
        E::NoCatalogue => ApiError::conflict("no-catalogue", message),
        E::JourneyVanished(_) | E::Ingest(_) | E::Io { .. } | E::Store(_) => {
            ApiError::internal(error)
        }
    }
}

/// 429 `submission-quota`, with the seconds until a submission is taken again.
fn quota_exceeded(refused: &submission::QuotaExceeded) -> Response {
    let mut response = ApiError::new(
        StatusCode::TOO_MANY_REQUESTS,
        "submission-quota",
        format!("{refused} (max_submissions_per_hour)"),
    )
    .into_response();
    response.headers_mut().insert(
        axum::http::header::RETRY_AFTER,
        axum::http::HeaderValue::from(refused.retry_after.as_secs()),
    );
    response
}

fn review_error(error: ReviewError) -> ApiError {
    use ReviewError as E;
    let message = error.to_string();
    match error {
        E::InvalidState(_) => ApiError::bad_request("invalid-state", message),
        E::InvalidId(_) => ApiError::bad_request("invalid-id", message),
        E::NotFound(_) => ApiError::not_found("not-found", message),
        E::ReasonRequired => ApiError::unprocessable(
            "reason-required",
            format!("{message}: send {{\"reason\": \"...\"}}"),
        ),
        E::ReasonTooLong(_) => ApiError::unprocessable("reason-too-long", message),
        E::LeaveOutOnReject => ApiError::unprocessable("leave-out-on-reject", message),
        E::NotAFile { .. } => ApiError::unprocessable("not-a-file", message),
        E::Store(error) => ApiError::internal(error),
    }
}

/// `POST /api/v1/contributions`: stores the named files as a journey, a query batch or a set
/// of model views, through the same ingest as the command line, and answers a verdict per file.
pub(super) async fn submit(
    State(state): State<AppState>,
    caller: Caller,
    body: Result<Json<wire::SubmissionBody>, JsonRejection>,
) -> ApiResult<Response> {
    let body = json_body(body)?;
    if let Err(refused) = state
        .submission_quota()
        .admit(caller.name(), std::time::Instant::now())
    {
        return Ok(quota_exceeded(&refused));
    }
    let request = SubmissionRequest {
        submitter: who(&caller),
        body,
    };
    let outcome = submission::submit(state.curation(), request)
        .await
        .map_err(submission_error)?;
    let answer = outcome.answer();
    let status = if answer.accepted > 0 {
        StatusCode::CREATED
    } else {
        StatusCode::OK
    };
    tracing::info!(
        kind = outcome.kind.as_str(),
        by = caller.name(),
        accepted = answer.accepted,
        duplicates = outcome.count(Verdict::Duplicate),
        rejected = outcome.count(Verdict::Rejected),
        "contribution submitted"
    );
    Ok((status, render(&answer)?).into_response())
}

#[derive(Debug, Deserialize)]
pub(super) struct ListQuery {
    state: Option<String>,
}

/// `GET /api/v1/contributions[?state=]`: a maintainer sees all, a volunteer their own.
pub(super) async fn list_contributions(
    State(state): State<AppState>,
    caller: Caller,
    Query(query): Query<ListQuery>,
) -> ApiResult<Json<Value>> {
    let wanted = review::state_filter(query.state.as_deref()).map_err(review_error)?;
    let all = review::contributions(state.curation(), &who(&caller), wanted).await?;
    render(&wire::Contributions {
        contributions: wire::contributions(&all),
    })
}

/// `GET /api/v1/contributions/{id}`, with its journey's alignment findings for a journey.
pub(super) async fn show_contribution(
    State(state): State<AppState>,
    caller: Caller,
    UrlPath(id): UrlPath<String>,
) -> ApiResult<Json<Value>> {
    let id = review::contribution_id(&id).map_err(review_error)?;
    let answer = review::contribution_answer(state.curation(), &who(&caller), id)
        .await
        .map_err(review_error)?;
    render(&answer)
}

/// An optional JSON body: empty means `{}`.
fn decision(body: &Bytes) -> ApiResult<wire::Decision> {
    if body.iter().all(u8::is_ascii_whitespace) {
        return Ok(wire::Decision::default());
    }
    serde_json::from_slice(body).map_err(|e| ApiError::bad_request("invalid-json", e.to_string()))
}

async fn decide(
    state: &AppState,
    maintainer: &Maintainer,
    id: &str,
    to: ReviewState,
    body: &Bytes,
) -> ApiResult<Json<Value>> {
    let id = review::contribution_id(id).map_err(review_error)?;
    let decision = decision(body)?;
    let request = DecisionRequest {
        contribution_id: id,
        to,
        reason: decision.reason,
        by: maintainer.0.name.clone(),
        leave_out: decision.leave_out,
    };
    let contribution = review::decide(state.curation(), &request)
        .await
        .map_err(review_error)?;
    render(&wire::ContributionAnswer {
        contribution: (&contribution).into(),
        journey: None,
    })
}

/// `POST /api/v1/contributions/{id}/accept` (maintainers).
pub(super) async fn accept(
    State(state): State<AppState>,
    maintainer: Maintainer,
    UrlPath(id): UrlPath<String>,
    body: Bytes,
) -> ApiResult<Json<Value>> {
    decide(&state, &maintainer, &id, ReviewState::Accepted, &body).await
}

/// `POST /api/v1/contributions/{id}/reject` (maintainers; a reason is required).
pub(super) async fn reject(
    State(state): State<AppState>,
    maintainer: Maintainer,
    UrlPath(id): UrlPath<String>,
    body: Bytes,
) -> ApiResult<Json<Value>> {
    decide(&state, &maintainer, &id, ReviewState::Rejected, &body).await
}
