//! The JSON API under `/api/v1/`: who the token is, tokens, consent forms, invitations, which contents the server lacks,
//! contributions (submit, list, show, accept, reject), releases (list, show, create, diff) and
//! export downloads. One module per resource; each handler parses its request, calls a use
//! case of `curator-ops` and renders the outcome as the bodies of [`curator_ops::wire`].

mod blobs;
mod consent_forms;
mod contributions;
mod exports;
mod invitations;
mod me;
mod releases;
mod tokens;

use axum::Json;
use axum::Router;
use axum::extract::rejection::JsonRejection;
use axum::routing::{get, post};
use serde::Serialize;
use serde_json::Value;

use crate::AppState;
use crate::auth::Caller;
use crate::error::{ApiError, ApiResult};

/// The API's routes.
pub fn router() -> Router<AppState> {
    Router::new()
        .route("/api/v1/openapi.json", get(openapi))
        .route("/api/v1/me", get(me::me))
        .route(
            "/api/v1/tokens",
            get(tokens::list_tokens).post(tokens::create_token),
        )
        .route(
            "/api/v1/tokens/{name}",
            axum::routing::delete(tokens::revoke_token),
        )
        .route(
            "/api/v1/consent-forms",
            get(consent_forms::list_forms).post(consent_forms::add_form),
        )
        .route(
            "/api/v1/invitations",
            get(invitations::list_invitations).post(invitations::create_invitation),
        )
        .route(
            "/api/v1/invitations/{id}",
            axum::routing::delete(invitations::revoke_invitation),
        )
        .route("/api/v1/blobs/missing", post(blobs::missing))
        .route(
            "/api/v1/contributions",
            get(contributions::list_contributions).post(contributions::submit),
        )
        .route(
            "/api/v1/contributions/{id}",
            get(contributions::show_contribution),
        )
        .route(
            "/api/v1/contributions/{id}/accept",
            post(contributions::accept),
        )
        .route(
            "/api/v1/contributions/{id}/reject",
            post(contributions::reject),
        )
        .route(
            "/api/v1/releases",
            get(releases::list_releases).post(releases::create_release),
        )
        .route("/api/v1/releases/{name}", get(releases::show_release))
        .route(
            "/api/v1/releases/{name}/diff/{other}",
            get(releases::diff_releases),
        )
        .route(
            "/api/v1/releases/{name}/exports/{benchmark}",
            get(exports::download_export),
        )
}

async fn openapi() -> Json<Value> {
    Json(crate::openapi::document())
}

/// A JSON body, or the answer to one that could not be read.
fn json_body<T>(body: Result<Json<T>, JsonRejection>) -> ApiResult<T> {
    body.map(|Json(value)| value).map_err(ApiError::from)
}

/// A wire body as the answer's JSON. Through a `Value`, whose object keys are sorted, so that
/// every answer lists its fields in one order whatever the struct's.
fn render<T: Serialize>(body: &T) -> ApiResult<Json<Value>> {
    serde_json::to_value(body)
        .map(Json)
        .map_err(ApiError::internal)
}

/// A request's `dataset` field, or the answer to one that names no dataset.
fn dataset(text: &str) -> ApiResult<curator_schema::Dataset> {
    text.parse()
        .map_err(|e: curator_schema::ParseDatasetError| {
            ApiError::bad_request("invalid-dataset", e.to_string())
        })
}

/// The caller as the use cases see it.
fn who(caller: &Caller) -> curator_ops::curation::Caller {
    (&caller.0).into()
}
