//! Who is calling: a bearer token (`Authorization: Bearer cur_…`) or, for the pages, the same
//! token kept in an HttpOnly cookie after the login form. Every handler states the role it
//! needs by the extractor it takes.

use axum::extract::FromRequestParts;
use axum::http::request::Parts;
use axum::http::{StatusCode, header};
use curator_schema::{Role, TokenInfo};

use crate::AppState;
use crate::error::ApiError;

/// The cookie the login page sets.
pub const SESSION_COOKIE: &str = "curator_session";

/// An authenticated caller, any role.
#[derive(Debug, Clone)]
pub struct Caller(pub TokenInfo);

/// An authenticated maintainer.
#[derive(Debug, Clone)]
pub struct Maintainer(pub TokenInfo);

/// A caller who may or may not have presented a (valid) token.
#[derive(Debug, Clone)]
pub struct MaybeCaller(pub Option<TokenInfo>);

impl Caller {
    pub fn name(&self) -> &str {
        &self.0.name
    }

    pub fn is_maintainer(&self) -> bool {
        self.0.role == Role::Maintainer
    }
}

/// The token presented with a request: the bearer header first, then the session cookie.
pub fn presented_token(parts: &Parts) -> Option<String> {
    presented(parts).map(|(token, _)| token)
}

/// How a token came: in the `Authorization` header, or in the pages' cookie.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Channel {
    Bearer,
    Cookie,
}

fn presented(parts: &Parts) -> Option<(String, Channel)> {
    if let Some(value) = parts.headers.get(header::AUTHORIZATION) {
        let text = value.to_str().ok()?;
        let (scheme, token) = text.split_once(' ')?;
        return scheme
            .eq_ignore_ascii_case("bearer")
            .then(|| (token.trim().to_string(), Channel::Bearer));
    }
    let mut found: Option<String> = None;
    for value in parts.headers.get_all(header::COOKIE) {
        let Ok(text) = value.to_str() else { continue };
        for pair in text.split(';') {
            if let Some((name, token)) = pair.trim().split_once('=')
                && name == SESSION_COOKIE
            {
                // Two different session cookies (one planted by a sibling site, say) leave
                // no way to tell which session is meant: neither counts.
                if found.as_deref().is_some_and(|first| first != token) {
                    return None;
                }
                found = Some(token.to_string());
            }
        }
    }
    found.map(|token| (token, Channel::Cookie))
}

/// Whether a request changes state (anything but a read).
fn changes_state(parts: &Parts) -> bool {
    !matches!(
        parts.method,
        axum::http::Method::GET | axum::http::Method::HEAD | axum::http::Method::OPTIONS
    )
}

async fn lookup(parts: &Parts, state: &AppState) -> Result<Option<TokenInfo>, ApiError> {
    let Some((token, channel)) = presented(parts) else {
        return Ok(None);
    };
    // The pages' cookie goes with every request the browser makes to this host, whoever asks
    // for it; the pages' own forms check where a request comes from, the API does not, so the
    // API changes state only for a token sent on purpose in the header.
    if channel == Channel::Cookie && parts.uri.path().starts_with("/api/") && changes_state(parts) {
        return Err(ApiError::new(
            StatusCode::FORBIDDEN,
            "bearer-token-required",
            "the API changes state only with `Authorization: Bearer <token>`; the pages' sign-in \
             cookie is not accepted for it",
        ));
    }
    match state.reader().authenticate(&token).await? {
        Some(info) => Ok(Some(info)),
        None => Err(ApiError::new(
            StatusCode::UNAUTHORIZED,
            "invalid-token",
            "the token is not known or has been revoked",
        )),
    }
}

impl FromRequestParts<AppState> for Caller {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &AppState) -> Result<Self, ApiError> {
        match lookup(parts, state).await? {
            Some(info) => Ok(Self(info)),
            None => Err(ApiError::new(
                StatusCode::UNAUTHORIZED,
                "unauthenticated",
                "send a token as `Authorization: Bearer <token>` (`curator token create` makes one)",
            )),
        }
    }
}

impl FromRequestParts<AppState> for Maintainer {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &AppState) -> Result<Self, ApiError> {
        let caller = Caller::from_request_parts(parts, state).await?;
        if caller.is_maintainer() {
            Ok(Self(caller.0))
        } else {
            Err(ApiError::forbidden(
                "only a maintainer may do this; this token is a volunteer's",
            ))
        }
    }
}

impl FromRequestParts<AppState> for MaybeCaller {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &AppState) -> Result<Self, ApiError> {
        // A bad token on a public page reads as no token: the page shows the public view.
        Ok(Self(lookup(parts, state).await.ok().flatten()))
    }
}
