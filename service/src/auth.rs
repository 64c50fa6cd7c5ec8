//! Who is calling: a bearer token (`Authorization: Bearer cur_…`) or, for the pages, a
//! sign-in session whose random id the login form put in an HttpOnly cookie (the token itself
//! is never a cookie). Sessions are kept by the store, hashed, and end at sign-out, when their
//! token is revoked, or when idle or old past the service's settings. Every handler states the
//! role it needs by the extractor it takes.

use axum::extract::FromRequestParts;
use axum::http::request::Parts;
use axum::http::{HeaderMap, StatusCode, header};
use curator_schema::{Role, StoreError, TokenError, TokenInfo};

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

/// What a request presented: a token in the `Authorization` header, or a session id in the
/// pages' cookie.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Presented {
    Bearer(String),
    Session(String),
}

fn presented(headers: &HeaderMap) -> Option<Presented> {
    if let Some(value) = headers.get(header::AUTHORIZATION) {
        let text = value.to_str().ok()?;
        let (scheme, token) = text.split_once(' ')?;
        return scheme
            .eq_ignore_ascii_case("bearer")
            .then(|| Presented::Bearer(token.trim().to_string()));
    }
    session_cookie(headers).map(Presented::Session)
}

/// The session id in the request's `curator_session` cookie, if there is exactly one.
pub fn session_cookie(headers: &HeaderMap) -> Option<String> {
    let mut found: Option<String> = None;
    for value in headers.get_all(header::COOKIE) {
        let Ok(text) = value.to_str() else { continue };
        for pair in text.split(';') {
            if let Some((name, id)) = pair.trim().split_once('=')
                && name == SESSION_COOKIE
            {
                // Two different session cookies (one planted by a sibling site, say) leave
                // no way to tell which session is meant: neither counts.
                if found.as_deref().is_some_and(|first| first != id) {
                    return None;
                }
                found = Some(id.to_string());
            }
        }
    }
    found
}

/// Whether a request changes state (anything but a read).
fn changes_state(parts: &Parts) -> bool {
    !matches!(
        parts.method,
        axum::http::Method::GET | axum::http::Method::HEAD | axum::http::Method::OPTIONS
    )
}

/// The longest a request waits for its session's last-seen time to be written.
const TOUCH_WAIT: std::time::Duration = std::time::Duration::from_secs(2);

/// The token a live session acts for. A session's last-seen time is written (through the
/// writing store) at most once a minute, not on every request. The write runs on its own
/// task: while an ingest holds the writing store the page does not wait for it (past a short
/// while), and a write that fails only means the next request tries again.
async fn session_caller(state: &AppState, id: &str) -> Result<Option<TokenInfo>, StoreError> {
    let now = state.now_unix_ns();
    let lifetime = state.config().session_lifetime();
    let Some(session) = state.reader().session(id, now, lifetime).await? else {
        return Ok(None);
    };
    if session.needs_touch(now) {
        let writer = state.clone();
        let session_id = session.session_id;
        let touch = tokio::spawn(async move {
            if let Err(error) = writer.store().touch_session(session_id, now).await {
                tracing::warn!(%error, "could not record a session's last use");
            }
        });
        let _ = tokio::time::timeout(TOUCH_WAIT, touch).await;
    }
    Ok(Some(session.token))
}

/// Who a request comes from, by its bearer token or its session cookie; `None` when it
/// presented neither, or one that names no live token or session.
pub(crate) async fn identify(
    headers: &HeaderMap,
    state: &AppState,
) -> Result<Option<TokenInfo>, StoreError> {
    match presented(headers) {
        None => Ok(None),
        Some(Presented::Bearer(token)) => state.reader().authenticate(&token).await,
        Some(Presented::Session(id)) => session_caller(state, &id).await,
    }
}

/// Opens a sign-in session for `token` and returns its id for the cookie; `None` if the token
/// was revoked meanwhile.
pub(crate) async fn open_session(
    state: &AppState,
    token: &TokenInfo,
) -> Result<Option<String>, TokenError> {
    let now = state.now_unix_ns();
    state
        .store()
        .create_session(token.token_id, now, state.config().session_lifetime())
        .await
}

/// Ends the session named by the request's cookie, if any: its id no longer authenticates,
/// whoever kept a copy.
pub(crate) async fn end_session(state: &AppState, headers: &HeaderMap) -> Result<(), StoreError> {
    if let Some(id) = session_cookie(headers) {
        state
            .store()
            .revoke_session(&id, state.now_unix_ns())
            .await?;
    }
    Ok(())
}

async fn lookup(parts: &Parts, state: &AppState) -> Result<Option<TokenInfo>, ApiError> {
    let Some(presented) = presented(&parts.headers) else {
        return Ok(None);
    };
    let cookie = matches!(presented, Presented::Session(_));
    // The pages' cookie goes with every request the browser makes to this host, whoever asks
    // for it; the pages' own forms check where a request comes from, the API does not, so the
    // API changes state only for a token sent on purpose in the header.
    if cookie && parts.uri.path().starts_with("/api/") && changes_state(parts) {
        return Err(ApiError::new(
            StatusCode::FORBIDDEN,
            "bearer-token-required",
            "the API changes state only with `Authorization: Bearer <token>`; the pages' sign-in \
             cookie is not accepted for it",
        ));
    }
    match identify(&parts.headers, state).await? {
        Some(info) => Ok(Some(info)),
        None if cookie => Err(ApiError::new(
            StatusCode::UNAUTHORIZED,
            "invalid-session",
            "the sign-in session has ended (signed out, expired, or its token revoked): sign \
             in again at /login",
        )),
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
