//! `/api/v1/consent-forms` (maintainers): add a version of a dataset's consent form, and list
//! them, as `curator consent add` and `consent list` do.

use axum::Json;
use axum::extract::State;
use axum::extract::rejection::JsonRejection;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use curator_ops::consent::{self, AddForm};
use curator_ops::wire;
use curator_schema::ConsentError;
use serde_json::Value;

use super::{json_body, render};
use crate::AppState;
use crate::auth::Maintainer;
use crate::error::{ApiError, ApiResult};

/// `POST /api/v1/consent-forms`: from then on the dataset's join page shows this form.
pub(super) async fn add_form(
    State(state): State<AppState>,
    maintainer: Maintainer,
    body: Result<Json<wire::NewConsentForm>, JsonRejection>,
) -> ApiResult<Response> {
    let body = json_body(body)?;
    let dataset = super::dataset(&body.dataset)?;
    let added = consent::add_form(
        state.store(),
        &AddForm {
            dataset,
            version: &body.version,
            body: &body.body,
            added_by: &maintainer.0.name,
        },
    )
    .await
    .map_err(|error| match error {
        ConsentError::VersionTaken { .. } => {
            ApiError::conflict("consent-version-taken", error.to_string())
        }
        ConsentError::BadVersion(_) | ConsentError::EmptyForm => {
            ApiError::bad_request("invalid-consent-form", error.to_string())
        }
        other => ApiError::internal(other),
    })?;
    tracing::info!(version = %added.version, by = %maintainer.0.name, "consent form added");
    Ok((
        StatusCode::CREATED,
        render(&wire::ConsentForm::from(&added))?,
    )
        .into_response())
}

/// `GET /api/v1/consent-forms`: every form's dataset, version and SHA-256, oldest first.
pub(super) async fn list_forms(
    State(state): State<AppState>,
    _maintainer: Maintainer,
) -> ApiResult<Json<Value>> {
    let forms = consent::forms(state.reader(), None).await?;
    render(&wire::ConsentForms {
        forms: forms.iter().map(wire::ConsentForm::from).collect(),
    })
}
