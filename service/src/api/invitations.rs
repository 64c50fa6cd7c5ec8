//! `/api/v1/invitations` (maintainers): make, list and revoke invitations to join a dataset.

use std::time::Duration;

use axum::Json;
use axum::extract::rejection::JsonRejection;
use axum::extract::{Path as UrlPath, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use curator_ops::invitations::{self, InviteError, NewInvitation};
use curator_ops::wire;
use curator_schema::InvitationError;
use serde_json::Value;

use super::{json_body, render};
use crate::AppState;
use crate::auth::Maintainer;
use crate::error::{ApiError, ApiResult};

fn invite_error(error: InviteError) -> ApiError {
    match error {
        InviteError::BadExpiry(_) => ApiError::bad_request("invalid-expiry", error.to_string()),
        InviteError::BadUses(_) => ApiError::bad_request("invalid-uses", error.to_string()),
        InviteError::Invitation(InvitationError::NotFound(_)) => {
            ApiError::not_found("invitation-not-found", error.to_string())
        }
        other => ApiError::internal(other),
    }
}

/// `POST /api/v1/invitations`: the link is in this answer only; the store keeps the code's
/// SHA-256.
pub(super) async fn create_invitation(
    State(state): State<AppState>,
    maintainer: Maintainer,
    body: Result<Json<wire::NewInvitation>, JsonRejection>,
) -> ApiResult<Response> {
    let body = json_body(body)?;
    let dataset = super::dataset(&body.dataset)?;
    let expires_in = match body.expires.as_deref() {
        Some(text) => invitations::parse_expiry(text).map_err(invite_error)?,
        None => Duration::from_secs(7 * 24 * 3600),
    };
    let now = state.now_unix_ns();
    let created = invitations::create(
        state.store(),
        &NewInvitation {
            dataset,
            uses: body.uses.unwrap_or(1),
            expires_in,
            created_by: &maintainer.0.name,
            now_unix_ns: now,
        },
    )
    .await
    .map_err(invite_error)?;
    tracing::info!(
        invitation = created.invitation.invitation_id,
        dataset = dataset.as_str(),
        by = %maintainer.0.name,
        "invitation created"
    );
    let answer = wire::CreatedInvitation {
        invitation: wire::Invitation::at(&created.invitation, now),
        link: created.path,
    };
    Ok((
        StatusCode::CREATED,
        [(header::CACHE_CONTROL, "no-store")],
        render(&answer)?,
    )
        .into_response())
}

/// `GET /api/v1/invitations`: every invitation with its state; never a code.
pub(super) async fn list_invitations(
    State(state): State<AppState>,
    _maintainer: Maintainer,
) -> ApiResult<Json<Value>> {
    let now = state.now_unix_ns();
    let listed = invitations::list(state.reader()).await?;
    render(&wire::Invitations {
        invitations: listed
            .iter()
            .map(|i| wire::Invitation::at(i, now))
            .collect(),
    })
}

/// `DELETE /api/v1/invitations/{id}`: revokes at once.
pub(super) async fn revoke_invitation(
    State(state): State<AppState>,
    maintainer: Maintainer,
    UrlPath(id): UrlPath<i64>,
) -> ApiResult<Json<Value>> {
    let now = state.now_unix_ns();
    let revoked = invitations::revoke(state.store(), id, now)
        .await
        .map_err(invite_error)?;
    tracing::info!(invitation = id, by = %maintainer.0.name, "invitation revoked");
    render(&wire::Invitation::at(&revoked, now))
}
