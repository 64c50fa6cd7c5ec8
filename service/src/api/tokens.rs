//! `/api/v1/tokens` (maintainers): enrol, list and revoke tokens while the service runs.

use axum::Json;
use axum::extract::rejection::JsonRejection;
use axum::extract::{Path as UrlPath, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use curator_ops::wire;
use curator_schema::TokenError;
use serde_json::Value;

use super::{json_body, render};
use crate::AppState;
use crate::auth::Maintainer;
use crate::error::{ApiError, ApiResult};

fn token_error(error: TokenError) -> ApiError {
    use TokenError as E;
    match error {
        E::NameTaken(_) => ApiError::conflict("token-name-taken", error.to_string()),
        E::NotFound(_) => ApiError::not_found("token-not-found", error.to_string()),
        E::BadName(_) => ApiError::bad_request("invalid-token-name", error.to_string()),
        E::Random(_) | E::Store(_) => ApiError::internal(error),
    }
}

/// `POST /api/v1/tokens`: enrols a volunteer (or maintainer). The token is in this answer
/// only; the store keeps its SHA-256.
pub(super) async fn create_token(
    State(state): State<AppState>,
    maintainer: Maintainer,
    body: Result<Json<wire::NewToken>, JsonRejection>,
) -> ApiResult<Response> {
    let body = json_body(body)?;
    let role = curator_schema::Role::parse(&body.role).ok_or_else(|| {
        ApiError::bad_request(
            "invalid-role",
            format!("role {:?}: expected volunteer or maintainer", body.role),
        )
    })?;
    let (token, info) = curator_ops::people::create_token(state.store(), &body.name, role)
        .await
        .map_err(token_error)?;
    tracing::info!(name = %info.name, role = role.as_str(), by = %maintainer.0.name, "token created");
    let created = wire::CreatedToken {
        token,
        name: info.name,
        role: info.role.as_str().to_string(),
    };
    Ok((
        StatusCode::CREATED,
        [(header::CACHE_CONTROL, "no-store")],
        render(&created)?,
    )
        .into_response())
}

/// `GET /api/v1/tokens`: names, roles and states; never a token.
pub(super) async fn list_tokens(
    State(state): State<AppState>,
    _maintainer: Maintainer,
) -> ApiResult<Json<Value>> {
    let tokens = state.reader().tokens().await?;
    render(&wire::Tokens {
        tokens: tokens.iter().map(wire::Token::from).collect(),
    })
}

/// `DELETE /api/v1/tokens/{name}`: revokes at once.
pub(super) async fn revoke_token(
    State(state): State<AppState>,
    maintainer: Maintainer,
    UrlPath(name): UrlPath<String>,
) -> ApiResult<Json<Value>> {
    let info = curator_ops::people::revoke_token(state.store(), &name)
        .await
        .map_err(token_error)?;
    tracing::info!(name = %info.name, by = %maintainer.0.name, "token revoked");
    render(&wire::RevokedToken {
        token: (&info).into(),
    })
}
