//! Signing in with an access token, which opens a server-side session whose id (never the
//! token) the browser keeps in its cookie, and signing out, which ends that session.

use axum::Form;
use axum::extract::{Query, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Redirect, Response};
use curator_schema::Role;
use maud::{Markup, html};
use serde::Deserialize;

use super::layout::{self, Nav};
use super::{MaybeViewer, PageResult, SameOrigin};
use crate::AppState;
use crate::auth::{self, SESSION_COOKIE};

/// Where to go after signing in, as the sign-in link carries it.
#[derive(Debug, Default, Deserialize)]
#[serde(default)]
pub(super) struct Next {
    next: Option<String>,
}

/// The sign-in form as posted.
#[derive(Debug, Default, Deserialize)]
#[serde(default)]
pub(super) struct LoginForm {
    token: String,
    next: Option<String>,
}

/// A path on this site to go back to, or nothing: never another site (`//host`, `/\host`).
fn safe_next(next: Option<&str>) -> Option<&str> {
    let next = next?.trim();
    let local = next.starts_with('/')
        && !next.starts_with("//")
        && !next.starts_with("/\\")
        && next.len() <= 512
        // A Location header is ASCII: a path with other characters comes percent-encoded.
        && next.is_ascii()
        && !next.chars().any(|c| c.is_control());
    local.then_some(next)
}

fn login_page(error: Option<&str>, next: Option<&str>, signed_in: Option<&str>) -> Markup {
    let body = html! {
        @if let Some(name) = signed_in {
            p.notice { "You are signed in as " (name) ". Signing in again replaces that session." }
        }
        p {
            "Paste the access token a maintainer gave you (it starts with "
            code { "cur_" } "). This browser then stays signed in until you sign out, or \
             until it has not been used for a while."
        }
        @if let Some(error) = error {
            p.alert id="token-error" role="alert" { (error) }
        }
        form.stacked method="post" action="/login" {
            label for="token" { "Access token" }
            input type="password" id="token" name="token" required autocomplete="off"
                spellcheck="false" aria-invalid=[error.map(|_| "true")]
                aria-describedby=[error.map(|_| "token-error")];
            @if let Some(next) = next {
                input type="hidden" name="next" value=(next);
            }
            p { button type="submit" { "Sign in" } }
        }
    };
    layout::page(None, Nav::None, "Sign in", body)
}

/// `; Secure` when the browser reached the service over HTTPS through a proxy in front of it
/// (the service itself speaks plain HTTP), so the cookie never travels unencrypted.
fn secure_attribute(headers: &HeaderMap) -> &'static str {
    let https = headers
        .get("x-forwarded-proto")
        .and_then(|v| v.to_str().ok())
        .is_some_and(|proto| proto.trim().eq_ignore_ascii_case("https"));
    if https { "; Secure" } else { "" }
}

/// The session cookie's `Set-Cookie` value. SameSite=Lax, so that a link to a review sent by
/// mail or chat opens signed in; another site's form POST does not carry it, and the pages'
/// forms check their origin besides.
pub(super) fn session_cookie(value: &str, max_age_s: u64, headers: &HeaderMap) -> String {
    format!(
        "{SESSION_COOKIE}={value}; HttpOnly; SameSite=Lax; Path=/; Max-Age={max_age_s}{}",
        secure_attribute(headers)
    )
}

/// `GET /login`: the sign-in form, or, for a browser signed in already that was sent here to
/// come back to a page, that page.
pub(super) async fn form(MaybeViewer(viewer): MaybeViewer, Query(next): Query<Next>) -> Response {
    let next = safe_next(next.next.as_deref());
    if let (Some(_), Some(next)) = (&viewer, next) {
        return Redirect::to(next).into_response();
    }
    layout::ok(login_page(
        None,
        next,
        viewer.as_ref().map(|v| v.name.as_str()),
    ))
}

/// `POST /login`: checks the token, opens a session for it (ending the one this browser had)
/// and goes on to the caller's start page (or back to the page that sent them here).
pub(super) async fn submit(
    _origin: SameOrigin,
    State(state): State<AppState>,
    headers: HeaderMap,
    Form(form): Form<LoginForm>,
) -> PageResult {
    let token = form.token.trim();
    let next = safe_next(form.next.as_deref());
    let refused = |message| {
        layout::respond(
            StatusCode::UNAUTHORIZED,
            login_page(Some(message), next, None),
        )
    };
    let Some(info) = state.reader().authenticate(token).await? else {
        let message = if token.is_empty() {
            "Enter your access token."
        } else {
            "This token is not known or has been revoked. Check that you pasted all of it."
        };
        return Ok(refused(message));
    };
    auth::end_session(&state, &headers).await?;
    let Some(session) = auth::open_session(&state, &info)
        .await
        .map_err(super::PageError::internal)?
    else {
        return Ok(refused("This token has just been revoked."));
    };
    let to = next.unwrap_or(match info.role {
        Role::Maintainer => "/",
        Role::Volunteer => "/me",
    });
    let max_age_s = state.config().session_max_days.saturating_mul(24 * 3600);
    // A session id is 64 hex digits, which a cookie may hold as they are.
    let cookie = HeaderValue::from_str(&session_cookie(&session, max_age_s, &headers))
        .map_err(super::PageError::internal)?;
    let mut response = Redirect::to(to).into_response();
    response.headers_mut().insert(header::SET_COOKIE, cookie);
    Ok(response)
}

/// `POST /logout`: ends the session in the store, so its id no longer signs anyone in, and
/// clears the cookie.
pub(super) async fn logout(
    _origin: SameOrigin,
    State(state): State<AppState>,
    headers: HeaderMap,
) -> PageResult {
    auth::end_session(&state, &headers).await?;
    let mut response = Redirect::to("/login").into_response();
    let cleared = format!(
        "{}; Expires=Thu, 01 Jan 1970 00:00:00 GMT",
        session_cookie("", 0, &headers)
    );
    if let Ok(cleared) = HeaderValue::from_str(&cleared) {
        response.headers_mut().insert(header::SET_COOKIE, cleared);
    }
    Ok(response)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cookie_is_secure_behind_https() {
        let mut headers = HeaderMap::new();
        assert_eq!(secure_attribute(&headers), "");
        headers.insert("x-forwarded-proto", HeaderValue::from_static("https"));
        assert_eq!(secure_attribute(&headers), "; Secure");
        headers.insert("x-forwarded-proto", HeaderValue::from_static("http"));
        assert_eq!(secure_attribute(&headers), "");
    }

    #[test]
    fn only_local_paths_are_followed() {
        assert_eq!(safe_next(Some("/review/3")), Some("/review/3"));
        assert_eq!(safe_next(Some("//evil.example/")), None);
        assert_eq!(safe_next(Some("/\\evil.example/")), None);
        assert_eq!(safe_next(Some("https://evil.example/")), None);
        assert_eq!(safe_next(Some("/a\nb")), None);
        assert_eq!(safe_next(None), None);
    }
}
