//! `POST /api/v1/blobs/missing`.

use axum::Json;
use axum::extract::State;
use axum::extract::rejection::JsonRejection;
use curator_ops::{submission, wire};
use serde_json::Value;

use super::contributions::submission_error;
use super::{json_body, render};
use crate::AppState;
use crate::auth::Caller;
use crate::error::ApiResult;

/// The contents neither in the store nor among the caller's complete uploads, each with the
/// caller's unfinished upload of it to resume, if any.
pub(super) async fn missing(
    State(state): State<AppState>,
    caller: Caller,
    body: Result<Json<wire::MissingRequest>, JsonRejection>,
) -> ApiResult<Json<Value>> {
    let request = json_body(body)?;
    let missing = submission::missing(state.curation(), caller.name(), &request.sha256)
        .map_err(submission_error)?;
    let missing = missing
        .into_iter()
        .map(|m| wire::MissingBlob {
            sha256: m.sha256,
            upload: m
                .resumable
                .as_ref()
                .map(|r| format!("{}/{}", crate::uploads::UPLOADS_PATH, r.id)),
            offset: m.resumable.map(|r| r.offset),
        })
        .collect();
    render(&wire::MissingAnswer { missing })
}
