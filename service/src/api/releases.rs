//! `/api/v1/releases`: list, show, create and diff releases.

use axum::Json;
use axum::extract::rejection::JsonRejection;
use axum::extract::{Path as UrlPath, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use curator_export::prepare::PrepareError;
use curator_ops::{review, wire};
use serde_json::Value;

use super::{json_body, render};
use crate::AppState;
use crate::auth::{Maintainer, MaybeCaller};
use crate::error::{ApiError, ApiResult};

/// The answer to a release (or a benchmark of one) that cannot be found or used.
pub(super) fn release_error(error: PrepareError) -> ApiError {
    use PrepareError as E;
    match error {
        E::NoRelease { .. } | E::NoReleases { .. } => {
            ApiError::not_found("release-not-found", error.to_string())
        }
        E::Benchmark(e) => ApiError::unprocessable("benchmark-not-available", e.to_string()),
        E::Manifest(e) => ApiError::internal(e),
        E::Baseline { .. } | E::Store(_) => ApiError::internal(error),
    }
}

/// `GET /api/v1/releases`: published releases are public.
pub(super) async fn list_releases(
    State(state): State<AppState>,
    _caller: MaybeCaller,
) -> ApiResult<Json<Value>> {
    let releases = state.reader().releases().await?;
    render(&wire::Releases { releases })
}

/// `GET /api/v1/releases/{name}`.
pub(super) async fn show_release(
    State(state): State<AppState>,
    UrlPath(name): UrlPath<String>,
) -> ApiResult<Json<Value>> {
    let answer = review::release_answer(state.curation(), &name)
        .await
        .map_err(release_error)?;
    render(&answer)
}

/// `POST /api/v1/releases` (maintainers): the same release as `curator release create`.
pub(super) async fn create_release(
    State(state): State<AppState>,
    maintainer: Maintainer,
    body: Result<Json<wire::NewRelease>, JsonRejection>,
) -> ApiResult<Response> {
    let body = json_body(body)?;
    let dataset = super::dataset(&body.dataset)?;
    let request = curator_ops::release::ReleaseRequest {
        dataset,
        version: body.version,
        notes: body.notes,
        license: body.license,
        citation: body.citation,
        created_by: maintainer.0.name.clone(),
        allow_findings: body.allow_findings,
        short_config: state.curation().short_config().clone(),
        jobs: 2,
    };
    let _guard = state.curation().ingest_guard().await;
    let created = curator_ops::release::create(state.store(), &request)
        .await
        .map_err(|error| {
            use curator_ops::release::ReleaseError as E;
            match &error {
                E::BadVersion(_) => ApiError::bad_request("invalid-version", error.to_string()),
                E::Exists(_) => ApiError::conflict("release-exists", error.to_string()),
                E::Store(_) => ApiError::internal(error),
                _ => ApiError::unprocessable("release-refused", error.to_string()),
            }
        })?;
    tracing::info!(release = %created.row.name, by = %maintainer.0.name, "release created");
    let answer = wire::CreatedRelease {
        release: created.row,
        unused_allowances: created.unused_allowances,
    };
    Ok((StatusCode::CREATED, render(&answer)?).into_response())
}

/// `GET /api/v1/releases/{name}/diff/{other}`: what changed from `name` to `other`.
pub(super) async fn diff_releases(
    State(state): State<AppState>,
    UrlPath((name, other)): UrlPath<(String, String)>,
) -> ApiResult<Json<Value>> {
    let (_, a) = curator_export::prepare::find_release(state.reader(), &name)
        .await
        .map_err(release_error)?;
    let (_, b) = curator_export::prepare::find_release(state.reader(), &other)
        .await
        .map_err(release_error)?;
    let diff = curator_export::diff::diff(&a, &b)
        .map_err(|e| ApiError::unprocessable("not-comparable", e.to_string()))?;
    render(&diff)
}
