//! Server-rendered pages for browsers: sign-in, the maintainers' dashboard, the SHORT coverage
//! grid, journey pages with their alignment plot, the review of contributions, joining by
//! invitation, the upload page, and a volunteer's own contributions and account (token,
//! consent, withdrawal). They need no JavaScript: every action is a form (the upload page runs
//! its own script, served by the service, to upload resumably, and works as a plain form
//! without it), and every picture has a text alternative that states what it shows.
//!
//! A browser signs in once with its token, which opens a server-side session whose random id
//! is kept in an HttpOnly, SameSite=Lax cookie ([`crate::auth::SESSION_COOKIE`]); a bearer
//! header is honoured too. Lax lets a link from mail or chat open a page signed in; every form
//! POST is refused when its `Origin` names another site than the one it was sent to.

mod account;
mod contribute;
mod coverage;
mod dashboard;
mod invitations;
mod join;
mod journeys;
mod layout;
mod login;
mod markdown;
mod people;
mod products;
mod queue;
mod releases;
mod review;

use axum::Router;
use axum::extract::FromRequestParts;
use axum::http::request::Parts;
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use curator_schema::{Role, StoreError, TokenInfo};
use maud::html;

use crate::AppState;

/// The pages' routes.
pub fn router() -> Router<AppState> {
    Router::new()
        .route("/login", get(login::form).post(login::submit))
        .route("/logout", post(login::logout))
        .route("/", get(dashboard::dashboard))
        .route("/me", get(dashboard::mine))
        .route("/contribute", get(contribute::page))
        .route("/contribute/missing", post(contribute::missing))
        .route(contribute::TUS_JS_PATH, get(contribute::tus_js))
        .route(contribute::PAGE_JS_PATH, get(contribute::page_js))
        .route("/me/token", post(account::new_token))
        .route(
            "/me/withdraw",
            get(account::withdraw_form).post(account::withdraw),
        )
        .route("/join/{code}", get(join::page).post(join::accept))
        .route(
            "/invitations",
            get(invitations::page).post(invitations::create),
        )
        .route("/invitations/{id}/revoke", post(invitations::revoke))
        .route("/coverage", get(coverage::page))
        .route("/coverage.svg", get(coverage::picture))
        .route("/files/{sha256}", get(coverage::file))
        .route("/thumbs/{sha256}", get(coverage::thumbnail))
        .route("/journeys", get(journeys::list))
        .route("/journeys/{id}", get(journeys::page))
        .route("/journeys/{id}/plot.svg", get(journeys::plot))
        .route("/contributions", get(queue::page))
        .route("/people", get(people::page))
        .route("/products/{id}", get(products::page))
        .route("/people/tokens", post(people::create))
        .route("/people/tokens/revoke", post(people::revoke))
        .route("/releases", get(releases::list).post(releases::create))
        .route("/releases/{name}", get(releases::show))
        .route("/releases/{from}/diff/{to}", get(releases::diff))
        .route("/review/{id}", get(review::page))
        .route("/review/{id}/confirm", post(review::confirm))
        .route("/review/{id}/decide", post(review::decide))
}

/// The upload forms' routes, which take bodies as large as an upload (`max_upload_bytes`).
pub fn form_uploads_router() -> Router<AppState> {
    Router::new()
        .route("/contribute/queries", post(contribute::queries))
        .route("/contribute/journey", post(contribute::journey))
        .route("/contribute/models", post(contribute::models))
}

/// The answer to an address that is neither a page nor an endpoint, for a browser.
pub(crate) fn not_found_page() -> Response {
    PageError::new(
        StatusCode::NOT_FOUND,
        "Not found",
        "There is no page at this address.",
    )
    .into_response()
}

/// A page that could not be shown, answered as an HTML page with the right status.
#[derive(Debug, Clone)]
struct PageError {
    status: StatusCode,
    title: &'static str,
    message: String,
    /// Who asked, when known, so the page keeps its navigation.
    viewer: Option<Box<TokenInfo>>,
    /// For a sign-in page: the page to come back to afterwards.
    next: Option<String>,
}

impl PageError {
    fn new(status: StatusCode, title: &'static str, message: impl Into<String>) -> Self {
        Self {
            status,
            title,
            message: message.into(),
            viewer: None,
            next: None,
        }
    }

    /// No session, or one whose token is unknown or revoked; `next` is the page asked for.
    fn unauthenticated(next: Option<String>) -> Self {
        let mut error = Self::new(
            StatusCode::UNAUTHORIZED,
            "Sign-in needed",
            "This page needs you to be signed in.",
        );
        error.next = next;
        error
    }

    /// A signed-in caller without the role the page needs.
    fn forbidden(viewer: &TokenInfo, message: impl Into<String>) -> Self {
        Self::new(StatusCode::FORBIDDEN, "Not allowed", message).with_viewer(viewer)
    }

    fn not_found(viewer: &TokenInfo, message: impl Into<String>) -> Self {
        Self::new(StatusCode::NOT_FOUND, "Not found", message).with_viewer(viewer)
    }

    fn bad_request(viewer: Option<&TokenInfo>, message: impl Into<String>) -> Self {
        let error = Self::new(StatusCode::BAD_REQUEST, "Bad request", message);
        match viewer {
            Some(viewer) => error.with_viewer(viewer),
            None => error,
        }
    }

    /// A failure of the server itself: the detail goes to the log, never to the page.
    fn internal(detail: impl std::fmt::Display) -> Self {
        tracing::error!(error = %detail, "internal error while rendering a page");
        Self::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "Server error",
            "The server failed to show this page; its log has the details under this \
             request's id.",
        )
    }

    fn with_viewer(mut self, viewer: &TokenInfo) -> Self {
        self.viewer = Some(Box::new(viewer.clone()));
        self
    }
}

impl From<StoreError> for PageError {
    fn from(error: StoreError) -> Self {
        Self::internal(error)
    }
}

impl IntoResponse for PageError {
    fn into_response(self) -> Response {
        let unauthenticated = self.status == StatusCode::UNAUTHORIZED;
        let login = match &self.next {
            Some(next) => format!("/login?next={}", query_escape(next)),
            None => "/login".to_owned(),
        };
        let body = html! {
            p { (self.message) }
            @if unauthenticated {
                p { a href=(login) { "Sign in" } " with your access token to continue." }
            } @else if self.viewer.is_some() {
                p { a href="/me" { "Go to your contributions" } }
            }
        };
        layout::respond(
            self.status,
            layout::page(self.viewer.as_deref(), layout::Nav::None, self.title, body),
        )
    }
}

/// The page's result type.
type PageResult<T = Response> = Result<T, PageError>;

/// The signed-in caller of a page, any role.
#[derive(Debug, Clone)]
struct Viewer(TokenInfo);

/// A signed-in caller who may or may not be there; an unknown token reads as none.
#[derive(Debug, Clone)]
struct MaybeViewer(Option<TokenInfo>);

/// A signed-in maintainer.
#[derive(Debug, Clone)]
struct MaintainerViewer(TokenInfo);

impl Viewer {
    fn is_maintainer(&self) -> bool {
        self.0.role == Role::Maintainer
    }
}

impl FromRequestParts<AppState> for MaybeViewer {
    type Rejection = PageError;

    async fn from_request_parts(parts: &mut Parts, state: &AppState) -> PageResult<Self> {
        Ok(Self(crate::auth::identify(&parts.headers, state).await?))
    }
}

impl FromRequestParts<AppState> for Viewer {
    type Rejection = PageError;

    async fn from_request_parts(parts: &mut Parts, state: &AppState) -> PageResult<Self> {
        match MaybeViewer::from_request_parts(parts, state).await?.0 {
            Some(info) => Ok(Self(info)),
            None => {
                // Coming back after signing in makes sense only for a page to look at.
                let next = (parts.method == axum::http::Method::GET)
                    .then(|| parts.uri.path_and_query().map(|p| p.as_str().to_owned()))
                    .flatten();
                Err(PageError::unauthenticated(next))
            }
        }
    }
}

impl FromRequestParts<AppState> for MaintainerViewer {
    type Rejection = PageError;

    async fn from_request_parts(parts: &mut Parts, state: &AppState) -> PageResult<Self> {
        let viewer = Viewer::from_request_parts(parts, state).await?;
        if viewer.is_maintainer() {
            Ok(Self(viewer.0))
        } else {
            Err(PageError::forbidden(
                &viewer.0,
                "Only a maintainer may see this page; you are signed in as a volunteer.",
            ))
        }
    }
}

/// The client's address as the connection gave it (a proxy's, behind one), for the limits
/// kept per address; `unknown` when the service is called without a connection (in tests).
#[derive(Debug, Clone)]
struct ClientAddress(String);

impl<S: Send + Sync> FromRequestParts<S> for ClientAddress {
    type Rejection = std::convert::Infallible;

    async fn from_request_parts(parts: &mut Parts, _state: &S) -> Result<Self, Self::Rejection> {
        Ok(Self(
            parts
                .extensions
                .get::<crate::ClientAddress>()
                .map_or_else(|| "unknown".to_owned(), |a| a.0.to_string()),
        ))
    }
}

/// A form POST sent from the service's own pages: when the browser names the page's origin,
/// it must be this host. With the SameSite=Lax session cookie (which browsers do not send with
/// another site's POST) this keeps other sites, other ports and sibling subdomains from
/// submitting forms in a signed-in maintainer's name.
#[derive(Debug, Clone, Copy)]
struct SameOrigin;

impl<S: Send + Sync> FromRequestParts<S> for SameOrigin {
    type Rejection = PageError;

    async fn from_request_parts(parts: &mut Parts, _state: &S) -> PageResult<Self> {
        if from_this_site(parts) {
            Ok(Self)
        } else {
            Err(PageError::new(
                StatusCode::FORBIDDEN,
                "Form refused",
                "This form was sent from another site than this one, so it was refused. \
                 Open the page here and send the form again.",
            ))
        }
    }
}

/// Whether a request comes from this service's own pages, by its `Origin` and `Sec-Fetch-Site`
/// (see [`SameOrigin`]).
pub(crate) fn from_this_site(parts: &Parts) -> bool {
    let host = parts
        .headers
        .get(header::HOST)
        .and_then(|v| v.to_str().ok())
        .map(str::to_owned)
        .or_else(|| parts.uri.authority().map(|a| a.as_str().to_owned()));
    same_origin(&parts.headers, host.as_deref())
}

/// Whether a request's `Origin` (if any) names `host`, and the browser did not flag it as
/// cross-site.
fn same_origin(headers: &HeaderMap, host: Option<&str>) -> bool {
    if headers
        .get("sec-fetch-site")
        .and_then(|v| v.to_str().ok())
        .is_some_and(|site| site.eq_ignore_ascii_case("cross-site"))
    {
        return false;
    }
    let Some(origin) = headers.get(header::ORIGIN) else {
        return true;
    };
    let Ok(origin) = origin.to_str() else {
        return false;
    };
    let Some(authority) = origin
        .strip_prefix("http://")
        .or_else(|| origin.strip_prefix("https://"))
    else {
        // `null` (a sandboxed or privacy-sensitive context) and other schemes.
        return false;
    };
    host.is_some_and(|host| authority.eq_ignore_ascii_case(host))
}

/// `text` made safe as a query value: everything but unreserved characters and `/` is
/// percent-encoded.
fn query_escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for b in text.bytes() {
        if b.is_ascii_alphanumeric() || matches!(b, b'-' | b'_' | b'.' | b'~' | b'/') {
            out.push(char::from(b));
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

/// The UTC date and time of a Unix timestamp in nanoseconds, as `2026-03-10 14:05 UTC`.
fn format_time(unix_ns: i64) -> String {
    jiff::Timestamp::from_nanosecond(i128::from(unix_ns))
        .map(|t| t.strftime("%Y-%m-%d %H:%M UTC").to_string())
        .unwrap_or_else(|_| format!("{unix_ns} ns after 1970"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use axum::http::HeaderValue;

    #[test]
    fn origins() {
        let mut headers = HeaderMap::new();
        assert!(same_origin(&headers, Some("127.0.0.1:8080")));
        headers.insert(
            header::ORIGIN,
            HeaderValue::from_static("http://127.0.0.1:8080"),
        );
        assert!(same_origin(&headers, Some("127.0.0.1:8080")));
        assert!(!same_origin(&headers, Some("127.0.0.1:9090")));
        assert!(!same_origin(&headers, None));
        headers.insert(header::ORIGIN, HeaderValue::from_static("null"));
        assert!(!same_origin(&headers, Some("127.0.0.1:8080")));
        headers.insert(
            header::ORIGIN,
            HeaderValue::from_static("https://evil.example"),
        );
        assert!(!same_origin(&headers, Some("127.0.0.1:8080")));
        let mut headers = HeaderMap::new();
        headers.insert("sec-fetch-site", HeaderValue::from_static("cross-site"));
        assert!(!same_origin(&headers, Some("127.0.0.1:8080")));
    }

    #[test]
    fn query_values() {
        assert_eq!(query_escape("/review/3"), "/review/3");
        assert_eq!(query_escape("/a?b=c&d"), "/a%3Fb%3Dc%26d");
    }

    #[test]
    fn times() {
        assert_eq!(format_time(0), "1970-01-01 00:00 UTC");
        assert_eq!(
            format_time(1_426_011_395_000_000_000),
            "2015-03-10 18:16 UTC"
        );
        assert_eq!(format_time(951_782_400_000_000_000), "2000-02-29 00:00 UTC");
    }
}
