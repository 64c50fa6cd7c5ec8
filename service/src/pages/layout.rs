//! The frame every page shares: language, title, a skip link, the navigation, one `<h1>` and
//! `<main id="main">`; plain CSS with a visible focus ring; and the headers pages are sent with.

use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use curator_schema::{Role, TokenInfo};
use maud::{DOCTYPE, Markup, PreEscaped, html};

/// Which navigation entry a page is, so it can be marked as the current one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Nav {
    Dashboard,
    Contributions,
    Coverage,
    Journeys,
    Releases,
    People,
    Invitations,
    Mine,
    Contribute,
    /// A page that is no entry of the navigation.
    None,
}

const CSS: &str = r#"
:root { color-scheme: light; }
* { box-sizing: border-box; }
body { margin: 0; font: 16px/1.5 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif;
  color: #1b1b1b; background: #ffffff; }
a { color: #0b4f9c; }
a:visited { color: #5a2d91; }
:focus-visible { outline: 3px solid #d35400; outline-offset: 2px; }
.skip { position: absolute; left: 0.5rem; top: -3rem; padding: 0.5rem 1rem; background: #ffffff;
  border: 2px solid #0b4f9c; z-index: 10; }
.skip:focus { top: 0.5rem; }
header { background: #14325c; color: #ffffff; padding: 0.5rem 1.5rem; }
header nav ul { list-style: none; margin: 0; padding: 0; display: flex; flex-wrap: wrap;
  gap: 0.25rem 1.25rem; align-items: center; }
header a, header a:visited { color: #ffffff; }
header a[aria-current="page"] { font-weight: bold; text-decoration-thickness: 3px; }
header .who { margin-left: auto; }
header button { font: inherit; }
main { padding: 1rem 1.5rem 3rem; max-width: 90rem; overflow-wrap: anywhere; }
h1 { font-size: 1.75rem; margin: 0.5rem 0 1rem; }
h2 { font-size: 1.35rem; margin: 2rem 0 0.5rem; }
h3 { font-size: 1.1rem; margin: 1.25rem 0 0.5rem; }
table { border-collapse: collapse; margin: 0.5rem 0 1rem; }
caption { text-align: left; font-weight: bold; padding: 0.25rem 0; }
th, td { border: 1px solid #8a8a8a; padding: 0.25rem 0.5rem; text-align: left; vertical-align: top; }
thead th { background: #e8edf4; }
.num { text-align: right; font-variant-numeric: tabular-nums; }
.grid td { font-size: 0.8rem; min-width: 5.25rem; }
.grid td a { display: inline-block; margin-right: 0.3rem; min-width: 24px; min-height: 24px;
  line-height: 24px; }
.scroll { overflow-x: auto; max-width: 100%; position: relative; }
.cell-sound { background: #dff3e4; }
.cell-missing { background: #f2f2f2; outline: 2px dashed #6b6b6b; outline-offset: -4px; }
.cell-duplicate { background: #fde2c7; }
.cell-bad-mask { background: #eadcf2; }
.cell-wrong-size, .cell-unsound { background: #f8d0d0; }
.state { display: block; font-weight: bold; }
.error, .warning { font-weight: bold; }
.error { color: #a0001c; }
.warning { color: #7a4a00; }
.notice { border-left: 4px solid #0b4f9c; background: #eef4fb; padding: 0.5rem 1rem; }
.alert { border-left: 4px solid #a0001c; background: #fbeeee; padding: 0.5rem 1rem; }
dl.facts { display: grid; grid-template-columns: max-content minmax(0, 1fr); gap: 0.25rem 1.5rem; }
dl.facts dt { font-weight: bold; }
dl.facts dd { margin: 0; }
form.stacked { margin: 1rem 0; max-width: 40rem; }
form.stacked label { display: block; font-weight: bold; margin: 0.75rem 0 0.25rem; }
form.stacked input[type=text], form.stacked input[type=password], form.stacked input[type=email],
form.stacked textarea, form.stacked select {
  width: 100%; font: inherit; padding: 0.4rem; border: 2px solid #5c5c5c; border-radius: 3px; }
form.inline { display: inline; }
form.stacked label.inline { display: inline; font-weight: normal; margin: 0 0 0 0.4rem; }
form.stacked fieldset { margin: 1rem 0; border: 1px solid #8a8a8a; }
form.stacked fieldset div, form.stacked > div { margin: 0.5rem 0; min-height: 44px; }
input[type=radio], input[type=checkbox] { width: 1.4rem; height: 1.4rem; vertical-align: middle; }
.consent-form { border: 1px solid #8a8a8a; padding: 0 1rem; max-width: 48rem; }
pre { white-space: pre-wrap; word-break: break-all; }
button { font: inherit; padding: 0.35rem 1rem; border: 2px solid #14325c; border-radius: 3px;
  background: #14325c; color: #ffffff; cursor: pointer; }
button.secondary { background: #ffffff; color: #14325c; }
.hint { color: #4a4a4a; font-size: 0.9rem; margin: 0.25rem 0; }
ul.cards { list-style: none; padding: 0; margin: 0.5rem 0 1rem; display: grid; gap: 0.75rem; }
ul.cards > li { border: 1px solid #8a8a8a; border-radius: 4px; padding: 0.5rem 0.75rem; }
ul.cards p { margin: 0.25rem 0; }
code.wrap, pre.report { overflow-wrap: anywhere; white-space: pre-wrap; }
pre.report { background: #f6f6f6; border: 1px solid #c4c4c4; padding: 0.5rem; font-size: 0.9rem; }
form.stacked select { font: inherit; padding: 0.4rem; min-height: 2.75rem; border: 2px solid #5c5c5c; }
form.stacked fieldset { margin: 1rem 0 0; border: 1px solid #8a8a8a; }
form.stacked .check { display: flex; align-items: center; gap: 0.5rem; min-height: 2.75rem; }
form.stacked .check label { display: inline; margin: 0; font-weight: normal; }
form.stacked input[type=checkbox] { width: 1.5rem; height: 1.5rem; }
ul.tiles { list-style: none; padding: 0; margin: 0.5rem 0 1rem; display: grid; gap: 0.75rem;
  grid-template-columns: repeat(auto-fill, minmax(10.5rem, 1fr)); }
li.tile { border: 1px solid #8a8a8a; border-radius: 4px; padding: 0.4rem; overflow-wrap: anywhere; }
li.tile.has-error { border: 3px solid #a0001c; }
li.tile img { display: block; width: 100%; height: auto; background: #e8e8e8; }
li.tile p { margin: 0.25rem 0; }
ul.findings { padding-left: 1rem; margin: 0.25rem 0; font-size: 0.9rem; }
ul.choices { list-style: none; padding: 0; margin: 0.25rem 0; }
ul.choices li { display: flex; align-items: center; gap: 0.5rem; min-height: 2.75rem; }
ul.choices label { display: inline; margin: 0; font-weight: normal; overflow-wrap: anywhere; }
details > summary { cursor: pointer; min-height: 1.5rem; padding: 0.4rem 0; }
form.filters { display: flex; flex-wrap: wrap; gap: 0.5rem 1rem; align-items: end; margin: 0.5rem 0 1rem; }
form.filters label { display: block; font-weight: bold; }
form.filters select { font: inherit; padding: 0.3rem; min-height: 2.75rem; border: 2px solid #5c5c5c; }
form.filters .check { display: flex; align-items: center; gap: 0.5rem; min-height: 2.75rem; }
form.filters .check label { font-weight: normal; }
form.filters input[type=checkbox] { width: 1.5rem; height: 1.5rem; }
ul.pager { list-style: none; padding: 0; display: flex; gap: 1.5rem; }
ul.pager a { display: inline-block; padding: 0.6rem 0; }
img.plot { max-width: 100%; height: auto; border: 1px solid #c4c4c4; }
ul.products { list-style: none; padding: 0; margin: 0; display: grid; gap: 0.25rem 1rem;
  grid-template-columns: repeat(auto-fill, minmax(15rem, 1fr)); }
ul.products li { display: flex; align-items: center; gap: 0.5rem; min-height: 44px; }
ul.products label { display: flex; align-items: center; gap: 0.5rem; font-weight: normal;
  margin: 0; min-height: 44px; flex: 1; }
ul.products img { width: 64px; height: auto; background: #e8e8e8; }
form.upload input[type=file] { display: block; width: 100%; min-height: 44px; font: inherit;
  padding: 0.4rem; border: 2px dashed #5c5c5c; border-radius: 3px; }
form.upload button[type=submit] { min-height: 44px; min-width: 44px; margin-top: 0.75rem; }
form.stacked input[type=radio] { min-width: 1.5rem; }
ul.progress { padding-left: 1.25rem; }
ul.progress li.failed { color: #a0001c; font-weight: bold; }
ul.history { list-style: none; padding: 0; display: grid; gap: 0.75rem; }
ul.history > li { border: 1px solid #8a8a8a; border-radius: 4px; padding: 0.5rem 0.75rem; }
ul.sent { list-style: none; padding: 0; display: grid; gap: 0.5rem;
  grid-template-columns: repeat(auto-fill, minmax(10.5rem, 1fr)); }
ul.sent > li { overflow-wrap: anywhere; }
ul.sent img { display: block; width: 100%; height: auto; background: #e8e8e8; }
.sr-only { position: absolute; width: 1px; height: 1px; padding: 0; margin: -1px; overflow: hidden;
  clip: rect(0, 0, 0, 0); white-space: nowrap; border: 0; }
/* On a phone a table reads as a list: one block per row, its cells one under another. */
@media (max-width: 600px) {
  main { padding: 0.75rem 0.75rem 2rem; }
  table:not(.grid), table:not(.grid) caption, table:not(.grid) tbody, table:not(.grid) tr,
  table:not(.grid) th, table:not(.grid) td { display: block; }
  table:not(.grid) thead { position: absolute; width: 1px; height: 1px; overflow: hidden;
    clip: rect(0, 0, 0, 0); }
  table:not(.grid) tr { border: 1px solid #8a8a8a; margin: 0 0 0.5rem; padding: 0.25rem 0.5rem; }
  table:not(.grid) th, table:not(.grid) td { border: 0; padding: 0.1rem 0; }
  table:not(.grid) td[data-label]::before { content: attr(data-label) ": "; font-weight: bold; }
  dl.facts { grid-template-columns: minmax(0, 1fr); }
  dl.facts dd { margin-bottom: 0.4rem; }
}
"#;

/// A whole page: `title` is both the document's title and its one `<h1>`; `body` goes into
/// `<main>` and starts its headings at `<h2>`.
pub(super) fn page(viewer: Option<&TokenInfo>, current: Nav, title: &str, body: Markup) -> Markup {
    let maintainer = viewer.is_some_and(|v| v.role == Role::Maintainer);
    let here = |nav: Nav| (nav == current).then_some("page");
    html! {
        (DOCTYPE)
        html lang="en" {
            head {
                meta charset="utf-8";
                meta name="viewport" content="width=device-width, initial-scale=1";
                title { (title) " · curator" }
                style { (PreEscaped(CSS)) }
            }
            body {
                a.skip href="#main" { "Skip to main content" }
                header {
                    nav aria-label="Main" {
                        ul {
                            @if maintainer {
                                li { a href="/" aria-current=[here(Nav::Dashboard)] { "Dashboard" } }
                                li { a href="/contributions" aria-current=[here(Nav::Contributions)] { "Contributions" } }
                                li { a href="/coverage" aria-current=[here(Nav::Coverage)] { "Coverage" } }
                                li { a href="/people" aria-current=[here(Nav::People)] { "People" } }
                                li { a href="/invitations" aria-current=[here(Nav::Invitations)] { "Invitations" } }
                            }
                            @if viewer.is_some() {
                                li { a href="/journeys" aria-current=[here(Nav::Journeys)] { "Journeys" } }
                            }
                            li { a href="/releases" aria-current=[here(Nav::Releases)] { "Releases" } }
                            @if let Some(viewer) = viewer {
                                li { a href="/contribute" aria-current=[here(Nav::Contribute)] { "Contribute" } }
                                li { a href="/me" aria-current=[here(Nav::Mine)] { "My contributions" } }
                                li.who { "Signed in as " (viewer.name) " (" (viewer.role.as_str()) ")" }
                                li {
                                    form.inline method="post" action="/logout" {
                                        button.secondary type="submit" { "Sign out" }
                                    }
                                }
                            } @else {
                                li { a href="/login" { "Sign in" } }
                            }
                        }
                    }
                }
                main id="main" tabindex="-1" {
                    h1 { (title) }
                    (body)
                }
            }
        }
    }
}

/// An HTML response with the headers every page carries: no caching of signed-in content, no
/// framing, nothing loaded from elsewhere, and scripts only the service's own files (the upload
/// page's; no inline script runs).
pub(super) fn respond(status: StatusCode, markup: Markup) -> Response {
    let mut response = (status, markup).into_response();
    let headers = response.headers_mut();
    headers.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    headers.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    headers.insert(
        header::REFERRER_POLICY,
        HeaderValue::from_static("same-origin"),
    );
    headers.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static(
            "default-src 'none'; img-src 'self'; style-src 'unsafe-inline'; \
             script-src 'self'; connect-src 'self'; form-action 'self'; \
             frame-ancestors 'none'; base-uri 'none'",
        ),
    );
    response
}

/// An HTML page answered with 200 OK.
pub(super) fn ok(markup: Markup) -> Response {
    respond(StatusCode::OK, markup)
}

/// An SVG picture drawn by the service, sent so that it cannot run anything.
pub(super) fn svg(text: String) -> Response {
    let mut response = text.into_response();
    let headers = response.headers_mut();
    headers.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("image/svg+xml; charset=utf-8"),
    );
    headers.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    headers.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    headers.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static("default-src 'none'; style-src 'unsafe-inline'; sandbox"),
    );
    response
}

/// A contribution kind in words.
pub(super) fn kind_words(kind: curator_schema::ContributionKind) -> &'static str {
    match kind {
        curator_schema::ContributionKind::Journey => "journey",
        curator_schema::ContributionKind::Queries => "queries",
        curator_schema::ContributionKind::ModelViews => "model views",
    }
}

/// Whether a contribution's consent is recorded, in words.
pub(super) fn consent_words(contribution: &curator_schema::Contribution) -> String {
    match (&contribution.consent, contribution.consent_required) {
        (_, false) => "not needed".to_owned(),
        _ if contribution.withdrawn => "withdrawn".to_owned(),
        (Some(version), true) if !version.trim().is_empty() => format!("recorded ({version})"),
        _ => "missing".to_owned(),
    }
}

/// `n` and the noun in the form that agrees with it: `1 contribution`, `3 contributions`.
pub(super) fn counted(n: usize, one: &str, many: &str) -> String {
    if n == 1 {
        format!("1 {one}")
    } else {
        format!("{n} {many}")
    }
}
