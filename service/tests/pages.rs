//! The review pages end to end: a store built from the repository's sample (SHORT products,
//! model views and queries; the RSM journey C7-P01, aligned), the service on a loopback port,
//! then plain HTTP requests for the access rules and the review flow, and headless Chromium
//! through WebDriver for signing in and reading the pages as a browser shows them.

use std::io::Write as _;
use std::net::{TcpListener as StdListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use base64::Engine as _;
use curator_ingest::align::AlignOptions;
use curator_ingest::align::prepared::{Prepared, to_stored};
use curator_ingest::{IngestOptions, NoProgress, TreeKind};
use curator_schema::{Access, AssetRole, ContributionKind, ReviewState, Role, Store};
use curator_service::{AppState, ServiceConfig};
use reqwest::StatusCode;
use reqwest::header::{CONTENT_TYPE, COOKIE, LOCATION, ORIGIN, SET_COOKIE};
use serde_json::{Value, json};

/// The sample's volunteer of journey C7-P01 (`sample/rsm/C7-P01/journey.toml`).
const JOURNEY_VOLUNTEER: &str = "v07";

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A running service over a store made from the sample.
struct Service {
    _dir: tempfile::TempDir,
    root: PathBuf,
    base: String,
    maintainer: String,
    volunteer: String,
    /// A volunteer with no journey.
    stranger: String,
    journey_id: i64,
    journey_contribution: i64,
    journey_summary: String,
    queries_contribution: i64,
    /// A model view of prd001 and its bytes.
    view_sha: String,
    view_bytes: Vec<u8>,
    shutdown: Option<tokio::sync::oneshot::Sender<()>>,
    server: Option<tokio::task::JoinHandle<std::io::Result<()>>>,
}

impl Service {
    async fn start() -> Self {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().join("store");
        let sample = repo().join("sample");
        let (store, _) = Store::init(&root).await.unwrap();
        curator_ingest::ingest_products(&store, &sample.join("short/products.csv"))
            .await
            .unwrap();
        for (kind, tree) in [
            (TreeKind::Models, "short/models"),
            (TreeKind::Queries, "short/queries"),
        ] {
            curator_ingest::ingest_tree(
                &store,
                kind,
                &sample.join(tree),
                &IngestOptions::default(),
                &NoProgress,
            )
            .await
            .unwrap();
        }
        let outcome = curator_ingest::journey::ingest_journey(&store, &sample.join("rsm/C7-P01"))
            .await
            .unwrap();
        let journey_id = outcome.journey_id;
        let journey = store.journey(journey_id).await.unwrap().unwrap();
        // The command line's defaults (`curator align`).
        let options = AlignOptions {
            offset_override_s: None,
            search_window_s: 5.0,
            max_gap_s: 1.0,
            scale_to_length: false,
        };
        let alignment = Prepared::from_store(&store, journey)
            .unwrap()
            .align(None, &options)
            .unwrap();
        store
            .save_alignment(journey_id, &to_stored(&alignment))
            .await
            .unwrap();

        let (maintainer, _) = store.create_token("mia", Role::Maintainer).await.unwrap();
        let (volunteer, _) = store
            .create_token(JOURNEY_VOLUNTEER, Role::Volunteer)
            .await
            .unwrap();
        let (stranger, _) = store.create_token("v99", Role::Volunteer).await.unwrap();

        let contributions = store.contributions(None).await.unwrap();
        let journey_contribution = contributions
            .iter()
            .find(|c| c.kind == ContributionKind::Journey)
            .unwrap();
        let queries_contribution = contributions
            .iter()
            .find(|c| c.kind == ContributionKind::Queries)
            .unwrap()
            .contribution_id;
        let view = store
            .list_assets(0, 1000)
            .await
            .unwrap()
            .into_iter()
            .find(|a| a.role == AssetRole::ModelView && a.product_id.to_string() == "prd001")
            .unwrap();
        let view_bytes = std::fs::read(store.blobs().path_for(&view.sha256)).unwrap();
        let journey_contribution_id = journey_contribution.contribution_id;
        let journey_summary = journey_contribution.summary.clone();
        store.close().await;

        let state = AppState::open(
            &root,
            ServiceConfig {
                view_sizes: vec![(99, 65)],
                ..Default::default()
            },
        )
        .await
        .unwrap();
        let (base, tx, server) = serve_on_loopback(state).await;
        Self {
            _dir: dir,
            root,
            base,
            maintainer,
            volunteer,
            stranger,
            journey_id,
            journey_contribution: journey_contribution_id,
            journey_summary,
            queries_contribution,
            view_sha: view.sha256.to_hex(),
            view_bytes,
            shutdown: Some(tx),
            server: Some(server),
        }
    }

    fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    async fn stop(mut self) {
        if let Some(tx) = self.shutdown.take() {
            let _ = tx.send(());
        }
        if let Some(server) = self.server.take() {
            server.await.unwrap().unwrap();
        }
    }
}

/// Serves `state` on a free loopback port: its address, the shutdown trigger and the task.
async fn serve_on_loopback(
    state: AppState,
) -> (
    String,
    tokio::sync::oneshot::Sender<()>,
    tokio::task::JoinHandle<std::io::Result<()>>,
) {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let base = format!("http://{}", listener.local_addr().unwrap());
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    let server = tokio::spawn(curator_service::serve(listener, state, async move {
        let _ = rx.await;
    }));
    (base, tx, server)
}

fn client() -> reqwest::Client {
    reqwest::Client::builder()
        .redirect(reqwest::redirect::Policy::none())
        .no_proxy()
        .build()
        .unwrap()
}

fn session(id: &str) -> String {
    format!("curator_session={id}")
}

/// The value a `Set-Cookie` header gives `curator_session`.
fn session_set(response: &reqwest::Response) -> String {
    let set = response.headers()[SET_COOKIE].to_str().unwrap();
    set.strip_prefix("curator_session=")
        .and_then(|rest| rest.split(';').next())
        .unwrap_or_else(|| panic!("not the session cookie: {set}"))
        .to_owned()
}

/// Signs in at `/login` with `token`, as the form does, and returns the session id the
/// service put in the cookie.
async fn sign_in(client: &reqwest::Client, base: &str, token: &str) -> String {
    let response = post(
        client,
        &format!("{base}/login"),
        None,
        Some(base),
        &[("token", token)],
    )
    .await;
    assert_eq!(response.status(), StatusCode::SEE_OTHER);
    session_set(&response)
}

/// `application/x-www-form-urlencoded`.
fn form_body(fields: &[(&str, &str)]) -> String {
    fn encode(text: &str) -> String {
        let mut out = String::new();
        for b in text.bytes() {
            match b {
                b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'_' | b'.' | b'*' => {
                    out.push(char::from(b));
                }
                b' ' => out.push('+'),
                _ => out.push_str(&format!("%{b:02X}")),
            }
        }
        out
    }
    fields
        .iter()
        .map(|(k, v)| format!("{}={}", encode(k), encode(v)))
        .collect::<Vec<_>>()
        .join("&")
}

/// GET `url`, with the session cookie `session` when given.
async fn get(client: &reqwest::Client, url: &str, session_id: Option<&str>) -> reqwest::Response {
    let mut request = client.get(url);
    if let Some(id) = session_id {
        request = request.header(COOKIE, session(id));
    }
    request.send().await.unwrap()
}

async fn post(
    client: &reqwest::Client,
    url: &str,
    session_id: Option<&str>,
    origin: Option<&str>,
    fields: &[(&str, &str)],
) -> reqwest::Response {
    let mut request = client
        .post(url)
        .header(CONTENT_TYPE, "application/x-www-form-urlencoded")
        .body(form_body(fields));
    if let Some(id) = session_id {
        request = request.header(COOKIE, session(id));
    }
    if let Some(origin) = origin {
        request = request.header(ORIGIN, origin);
    }
    request.send().await.unwrap()
}

fn location(response: &reqwest::Response) -> &str {
    response
        .headers()
        .get(LOCATION)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
}

/// The value of attribute `name` in one start tag's text.
fn attribute<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let needle = format!(" {name}=\"");
    let start = tag.find(&needle)? + needle.len();
    let end = tag[start..].find('"')?;
    Some(&tag[start..start + end])
}

/// Every start tag `<name ...>` of a page.
fn tags<'a>(html: &'a str, name: &str) -> Vec<&'a str> {
    let open = format!("<{name}");
    let mut out = Vec::new();
    let mut rest = html;
    while let Some(i) = rest.find(&open) {
        let after = &rest[i + open.len()..];
        if after.starts_with([' ', '>', '/']) {
            let end = after.find('>').unwrap_or(after.len());
            out.push(&rest[i..i + open.len() + end + 1]);
        }
        rest = after;
    }
    out
}

/// The accessibility rules every page keeps: language, title, one `<h1>`, a skip link to
/// `<main id="main">`, a label for every visible input, a caption for every table, headers with
/// a scope, and text for every picture.
fn check_accessible(html: &str, what: &str) {
    assert!(html.starts_with("<!DOCTYPE html>"), "{what}: doctype");
    assert!(html.contains("<html lang=\"en\">"), "{what}: lang");
    assert!(html.contains("<title>"), "{what}: title");
    assert_eq!(tags(html, "h1").len(), 1, "{what}: one h1");
    assert!(html.contains("href=\"#main\""), "{what}: skip link");
    assert!(html.contains("<main id=\"main\""), "{what}: main");
    let labels: Vec<&str> = tags(html, "label")
        .into_iter()
        .filter_map(|t| attribute(t, "for"))
        .collect();
    for input in tags(html, "input")
        .into_iter()
        .chain(tags(html, "textarea"))
    {
        if attribute(input, "type") == Some("hidden") {
            continue;
        }
        let id = attribute(input, "id").unwrap_or_else(|| panic!("{what}: {input} has no id"));
        assert!(labels.contains(&id), "{what}: no label for {id}");
    }
    assert_eq!(
        tags(html, "table").len(),
        tags(html, "caption").len(),
        "{what}: a caption per table"
    );
    for th in tags(html, "th") {
        assert!(
            attribute(th, "scope").is_some(),
            "{what}: {th} without scope"
        );
    }
    for img in tags(html, "img") {
        let alt = attribute(img, "alt").unwrap_or("");
        assert!(!alt.trim().is_empty(), "{what}: {img} without alt");
    }
    // Headings go down one level at a time.
    let mut last = 0;
    for (i, _) in html.match_indices("<h") {
        let Some(level) = html[i + 2..].chars().next().and_then(|c| c.to_digit(10)) else {
            continue;
        };
        assert!(level <= last + 1, "{what}: heading h{level} after h{last}");
        last = level;
    }
}

async fn page_text(client: &reqwest::Client, url: &str, session_id: &str) -> String {
    let response = get(client, url, Some(session_id)).await;
    assert_eq!(response.status(), StatusCode::OK, "{url}");
    let content_type = response.headers()[CONTENT_TYPE]
        .to_str()
        .unwrap()
        .to_owned();
    assert!(
        content_type.starts_with("text/html"),
        "{url}: {content_type}"
    );
    let html = response.text().await.unwrap();
    check_accessible(&html, url);
    html
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn access_rules_and_the_review_flow_over_http() {
    let service = Service::start().await;
    let client = client();
    let origin = service.base.clone();
    let (mt, vt) = (service.maintainer.as_str(), service.volunteer.as_str());
    let journey_page = format!("/journeys/{}", service.journey_id);
    let plot = format!("{journey_page}/plot.svg");

    // No session: the dashboard sends to the sign-in form, other pages say so.
    let response = get(&client, &service.url("/"), None).await;
    assert_eq!(response.status(), StatusCode::SEE_OTHER);
    assert_eq!(location(&response), "/login");
    let response = get(&client, &service.url("/coverage"), None).await;
    assert_eq!(response.status(), StatusCode::UNAUTHORIZED);
    let html = response.text().await.unwrap();
    assert!(html.contains("href=\"/login?next=/coverage\""), "{html}");
    check_accessible(&html, "401 page");
    let response = get(&client, &service.url("/coverage"), Some("cur_0000")).await;
    assert_eq!(response.status(), StatusCode::UNAUTHORIZED);

    // Signing in.
    let response = get(&client, &service.url("/login"), None).await;
    assert_eq!(response.status(), StatusCode::OK);
    let html = response.text().await.unwrap();
    check_accessible(&html, "/login");
    assert!(html.contains("<label for=\"token\">"), "{html}");
    let response = post(
        &client,
        &service.url("/login"),
        None,
        Some(&origin),
        &[("token", "cur_nope")],
    )
    .await;
    assert_eq!(response.status(), StatusCode::UNAUTHORIZED);
    let html = response.text().await.unwrap();
    assert!(html.contains("not known or has been revoked"), "{html}");
    check_accessible(&html, "/login with an error");
    let response = post(
        &client,
        &service.url("/login"),
        None,
        Some(&origin),
        &[("token", mt)],
    )
    .await;
    assert_eq!(response.status(), StatusCode::SEE_OTHER);
    assert_eq!(location(&response), "/");
    // The cookie holds a session's random id, never the token.
    let id = session_set(&response);
    assert!(
        id.len() == 64 && id.bytes().all(|b| b.is_ascii_hexdigit()) && !id.contains(mt),
        "{id}"
    );
    assert_eq!(
        response.headers()[SET_COOKIE].to_str().unwrap(),
        format!("curator_session={id}; HttpOnly; SameSite=Lax; Path=/; Max-Age=2592000")
    );
    let response = post(
        &client,
        &service.url("/login"),
        None,
        Some(&origin),
        &[("token", vt)],
    )
    .await;
    assert_eq!(response.status(), StatusCode::SEE_OTHER);
    assert_eq!(location(&response), "/me");
    // Back to the page that asked for a sign-in, and never to another site.
    for (next, to) in [("/coverage", "/coverage"), ("//evil.example/", "/")] {
        let response = post(
            &client,
            &service.url("/login"),
            None,
            Some(&origin),
            &[("token", mt), ("next", next)],
        )
        .await;
        assert_eq!(response.status(), StatusCode::SEE_OTHER);
        assert_eq!(location(&response), to);
    }
    let response = post(
        &client,
        &service.url("/login"),
        None,
        Some("http://evil.example"),
        &[("token", mt)],
    )
    .await;
    assert_eq!(response.status(), StatusCode::FORBIDDEN);
    assert!(response.headers().get(SET_COOKIE).is_none());
    // The pages from here on, each role with its own session.
    let sessions = [
        sign_in(&client, &origin, mt).await,
        sign_in(&client, &origin, vt).await,
        sign_in(&client, &origin, &service.stranger).await,
    ];
    let [m, v, s] = sessions.each_ref().map(String::as_str);

    // A volunteer: their own contributions and journey, nothing else.
    let response = get(&client, &service.url("/"), Some(v)).await;
    assert_eq!(response.status(), StatusCode::SEE_OTHER);
    assert_eq!(location(&response), "/me");
    for path in [
        "/coverage",
        "/coverage.svg",
        &format!("/review/{}", service.journey_contribution),
    ] {
        let response = get(&client, &service.url(path), Some(v)).await;
        assert_eq!(response.status(), StatusCode::FORBIDDEN, "{path}");
    }
    let response = get(
        &client,
        &service.url(&format!("/files/{}", service.view_sha)),
        Some(v),
    )
    .await;
    assert_eq!(response.status(), StatusCode::FORBIDDEN);
    let html = page_text(&client, &service.url("/me"), v).await;
    assert!(html.contains(&service.journey_summary), "{html}");
    assert!(html.contains(&format!("href=\"{journey_page}\"")), "{html}");
    let html = page_text(&client, &service.url(&journey_page), v).await;
    assert!(html.contains("C7"), "{html}");
    let response = get(&client, &service.url(&plot), Some(v)).await;
    assert_eq!(response.status(), StatusCode::OK);
    for path in [
        journey_page.as_str(),
        plot.as_str(),
        "/journeys/999",
        "/journeys/x",
    ] {
        let response = get(&client, &service.url(path), Some(s)).await;
        assert_eq!(response.status(), StatusCode::NOT_FOUND, "{path}");
    }
    let html = page_text(&client, &service.url("/me"), s).await;
    assert!(html.contains("no contributions yet"), "{html}");

    // A maintainer: the dashboard, the grid, the journey, the files.
    let html = page_text(&client, &service.url("/"), m).await;
    assert!(html.contains("<h1>Dashboard</h1>"), "{html}");
    assert!(html.contains("<h2>Pending contributions</h2>"), "{html}");
    assert!(html.contains(&service.journey_summary), "{html}");
    assert!(
        html.contains(&format!(
            "href=\"/review/{}\"",
            service.journey_contribution
        )),
        "{html}"
    );
    assert!(html.contains("view-missing"), "{html}");
    let html = page_text(&client, &service.url("/coverage"), m).await;
    assert!(html.contains("<h1>SHORT coverage</h1>"), "{html}");
    assert!(
        html.contains("3 products in the catalogue, 2 covered"),
        "{html}"
    );
    assert!(html.contains("src=\"/coverage.svg\""), "{html}");
    assert!(
        html.contains(&format!("href=\"/files/{}\"", service.view_sha)),
        "{html}"
    );
    let prd002 = &html[html.find("id=\"h-prd002\"").unwrap()..];
    let prd002 = &prd002[..prd002.find("</section>").unwrap()];
    assert_eq!(
        prd002
            .matches("<span class=\"state\">missing</span>")
            .count(),
        1
    );
    assert_eq!(
        prd002.matches("<span class=\"state\">sound</span>").count(),
        35
    );
    let response = get(&client, &service.url("/coverage.svg"), Some(m)).await;
    assert_eq!(response.status(), StatusCode::OK);
    assert!(
        response.headers()[CONTENT_TYPE]
            .to_str()
            .unwrap()
            .starts_with("image/svg+xml")
    );
    assert!(response.text().await.unwrap().starts_with("<svg"));
    let html = page_text(&client, &service.url(&journey_page), m).await;
    assert!(
        html.contains(&format!(
            "<h1>C7 pass 1 (journey {})</h1>",
            service.journey_id
        )),
        "{html}"
    );
    assert!(html.contains("alt=\"Alignment of C7 pass 1: "), "{html}");
    let response = get(&client, &service.url(&plot), Some(m)).await;
    assert_eq!(response.status(), StatusCode::OK);
    assert!(response.text().await.unwrap().contains("<svg"));

    let response = get(
        &client,
        &service.url(&format!("/files/{}", service.view_sha)),
        Some(m),
    )
    .await;
    assert_eq!(response.status(), StatusCode::OK);
    let headers = response.headers().clone();
    assert_eq!(headers[CONTENT_TYPE], "image/jpeg");
    assert_eq!(headers["content-disposition"], "inline");
    assert_eq!(headers["x-content-type-options"], "nosniff");
    assert_eq!(
        response.bytes().await.unwrap().as_ref(),
        service.view_bytes.as_slice()
    );
    let response = get(&client, &service.url("/files/not-a-hash"), Some(m)).await;
    assert_eq!(response.status(), StatusCode::BAD_REQUEST);
    let response = get(
        &client,
        &service.url(&format!("/files/{}", "0".repeat(64))),
        Some(m),
    )
    .await;
    assert_eq!(response.status(), StatusCode::NOT_FOUND);

    // The review flow: the form, a refused rejection without reason, the confirmation page,
    // a cross-site decision refused, then the decision.
    let id = service.journey_contribution;
    let review = service.url(&format!("/review/{id}"));
    let html = page_text(&client, &review, m).await;
    assert!(
        html.contains(&format!("<h1>Contribution {id}</h1>")),
        "{html}"
    );
    assert!(html.contains(&format!("href=\"{journey_page}\"")), "{html}");
    assert!(html.contains("<label for=\"reject-reason\">"), "{html}");
    let confirm = format!("{review}/confirm");
    let decide = format!("{review}/decide");
    let response = post(
        &client,
        &confirm,
        Some(m),
        Some(&origin),
        &[("action", "reject"), ("reason", " ")],
    )
    .await;
    assert_eq!(response.status(), StatusCode::UNPROCESSABLE_ENTITY);
    let html = response.text().await.unwrap();
    assert!(html.contains("A rejection needs a reason"), "{html}");
    check_accessible(&html, "review with an error");
    let response = post(
        &client,
        &confirm,
        Some(m),
        Some(&origin),
        &[("action", "accept"), ("reason", "")],
    )
    .await;
    assert_eq!(response.status(), StatusCode::OK);
    let html = response.text().await.unwrap();
    check_accessible(&html, "confirmation");
    assert!(
        html.contains(&format!(
            "Accept contribution {id} ({})?",
            service.journey_summary
        )),
        "{html}"
    );
    assert!(
        html.contains(&format!("action=\"/review/{id}/decide\"")),
        "{html}"
    );
    assert!(
        html.contains("<button type=\"submit\">Confirm</button>"),
        "{html}"
    );
    assert!(
        html.contains(&format!("href=\"/review/{id}\">Cancel</a>")),
        "{html}"
    );
    let response = post(
        &client,
        &decide,
        Some(m),
        Some("http://evil.example"),
        &[("action", "accept")],
    )
    .await;
    assert_eq!(response.status(), StatusCode::FORBIDDEN);
    let response = post(
        &client,
        &decide,
        Some(v),
        Some(&origin),
        &[("action", "accept")],
    )
    .await;
    assert_eq!(response.status(), StatusCode::FORBIDDEN);
    let response = post(
        &client,
        &decide,
        Some(m),
        Some(&origin),
        &[("action", "accept"), ("reason", "")],
    )
    .await;
    assert_eq!(response.status(), StatusCode::SEE_OTHER);
    assert_eq!(location(&response), format!("/review/{id}?decided=1"));
    let html = page_text(&client, &review, m).await;
    assert!(html.contains("<strong>accepted</strong> by mia"), "{html}");

    let queries = service.url(&format!("/review/{}", service.queries_contribution));
    let html = page_text(&client, &queries, m).await;
    for file in ["IMG_0001.jpg", "IMG_0002.jpg", "VID_0003.mp4"] {
        assert!(html.contains(file), "{file} listed: {html}");
    }
    // The findings about two of its files count on the dashboard until it is rejected.
    let about_its_files = [
        "<code>query-resolution-out-of-range</code>",
        "<code>query-phone-unknown</code>",
    ];
    let dashboard = page_text(&client, &service.url("/"), m).await;
    for code in about_its_files {
        assert!(dashboard.contains(code), "{code}: {dashboard}");
    }
    let response = post(
        &client,
        &format!("{queries}/decide"),
        Some(m),
        Some(&origin),
        &[
            ("action", "reject"),
            ("reason", "the stills are blurred; send them again"),
        ],
    )
    .await;
    assert_eq!(response.status(), StatusCode::SEE_OTHER);

    // The decisions as the store has them.
    let reader = Store::open(&service.root, Access::Read).await.unwrap();
    let accepted = reader.contribution(id).await.unwrap().unwrap();
    assert_eq!(accepted.state, ReviewState::Accepted);
    assert_eq!(accepted.decided_by.as_deref(), Some("mia"));
    let rejected = reader
        .contribution(service.queries_contribution)
        .await
        .unwrap()
        .unwrap();
    assert_eq!(rejected.state, ReviewState::Rejected);
    assert_eq!(
        rejected.reason.as_deref(),
        Some("the stills are blurred; send them again")
    );
    reader.close().await;
    let dashboard = page_text(&client, &service.url("/"), m).await;
    for code in about_its_files {
        assert!(!dashboard.contains(code), "{code}: {dashboard}");
    }
    // The volunteer sees the decision.
    let html = page_text(&client, &service.url("/me"), v).await;
    assert!(html.contains("<td>accepted</td>"), "{html}");

    drop(client);
    service.stop().await;
}

/// Accepts every pending contribution of `kind` over the API.
async fn accept_all(client: &reqwest::Client, service: &Service, kind: &str) {
    let listed: Value = client
        .get(service.url("/api/v1/contributions?state=pending"))
        .bearer_auth(&service.maintainer)
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let ids: Vec<i64> = listed["contributions"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["kind"] == kind && c["state"] == "pending")
        .map(|c| c["id"].as_i64().unwrap())
        .collect();
    assert!(!ids.is_empty(), "no pending {kind}: {listed}");
    for id in ids {
        let response = client
            .post(service.url(&format!("/api/v1/contributions/{id}/accept")))
            .bearer_auth(&service.maintainer)
            .json(&json!({}))
            .send()
            .await
            .unwrap();
        assert_eq!(response.status(), StatusCode::OK, "accepting {id}");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn releases_are_created_listed_and_compared_in_the_pages() {
    let service = Service::start().await;
    let client = client();
    let origin = service.base.clone();
    let m = &sign_in(&client, &service.base, &service.maintainer).await;
    let v = &sign_in(&client, &service.base, &service.volunteer).await;
    let releases = service.url("/releases");

    let html = page_text(&client, &releases, m).await;
    assert!(html.contains("No release has been cut yet."), "{html}");
    assert!(
        html.contains("<h2 id=\"create\">Create a release</h2>"),
        "{html}"
    );
    assert!(
        html.contains("aria-current=\"page\">Releases</a>"),
        "{html}"
    );
    // Releases are public; only maintainers see the form.
    let html = page_text(&client, &releases, v).await;
    assert!(!html.contains("Create a release"), "{html}");
    let anonymous = get(&client, &releases, None).await;
    assert_eq!(anonymous.status(), StatusCode::OK);
    let response = post(
        &client,
        &releases,
        Some(v),
        Some(&origin),
        &[("dataset", "short"), ("version", "1.0.0")],
    )
    .await;
    assert_eq!(response.status(), StatusCode::FORBIDDEN);

    // SHORT: the sample's prd002 lacks a view, which blocks the release until it is allowed.
    accept_all(&client, &service, "model_views").await;
    let fields = [
        ("dataset", "short"),
        ("version", "1.0.0"),
        ("notes", "the first SHORT release"),
    ];
    let response = post(&client, &releases, Some(m), Some(&origin), &fields).await;
    assert_eq!(response.status(), StatusCode::UNPROCESSABLE_ENTITY);
    let html = response.text().await.unwrap();
    check_accessible(&html, "refused release");
    assert!(html.contains("Refused: 1 blocking finding"), "{html}");
    assert!(html.contains("<code>view-missing</code> prd002"), "{html}");
    assert!(
        html.contains("id=\"allow-view-missing\" name=\"allow\" value=\"view-missing\""),
        "a box allows the code: {html}"
    );
    assert!(
        html.contains("value=\"1.0.0\""),
        "the form keeps what was typed: {html}"
    );
    assert!(
        html.contains("the first SHORT release</textarea>"),
        "{html}"
    );
    let response = post(
        &client,
        &releases,
        Some(m),
        Some("http://evil.example"),
        &[
            ("dataset", "short"),
            ("version", "1.0.0"),
            ("allow", "view-missing"),
        ],
    )
    .await;
    assert_eq!(response.status(), StatusCode::FORBIDDEN);

    let mut allowed = fields.to_vec();
    allowed.push(("allow", "view-missing"));
    let response = post(&client, &releases, Some(m), Some(&origin), &allowed).await;
    assert_eq!(response.status(), StatusCode::SEE_OTHER);
    assert_eq!(location(&response), "/releases/short-1.0.0?created=1");
    let html = page_text(&client, &service.url(location(&response)), m).await;
    assert!(html.contains("role=\"status\""), "{html}");
    assert!(
        html.contains("Created short-1.0.0 with 107 records."),
        "{html}"
    );
    assert!(
        html.contains("href=\"/api/v1/releases/short-1.0.0/exports/short30-st-sg\""),
        "{html}"
    );
    assert!(html.contains("<code>view-missing</code>: 1 "), "{html}");
    assert!(html.contains("(allowed)"), "{html}");
    assert!(html.contains("the first SHORT release"), "{html}");

    // A second one, the code typed, with a code that matches nothing said so.
    let response = post(
        &client,
        &releases,
        Some(m),
        Some(&origin),
        &[
            ("dataset", "short"),
            ("version", "1.1.0"),
            ("allow_typed", "view-missing, no-such-code"),
        ],
    )
    .await;
    assert_eq!(response.status(), StatusCode::SEE_OTHER);
    let html = page_text(&client, &service.url(location(&response)), m).await;
    assert!(html.contains("<code>no-such-code</code>"), "{html}");
    assert!(
        html.contains("href=\"/releases/short-1.0.0/diff/short-1.1.0\""),
        "the parent's diff is linked: {html}"
    );
    // A version that is not one, said on the form.
    let response = post(
        &client,
        &releases,
        Some(m),
        Some(&origin),
        &[("dataset", "short"), ("version", "2")],
    )
    .await;
    assert_eq!(response.status(), StatusCode::UNPROCESSABLE_ENTITY);
    let html = response.text().await.unwrap();
    assert!(html.contains("expected X.Y.Z"), "{html}");

    // The list, newest first, and the diff.
    let html = page_text(&client, &releases, v).await;
    let (newer, older) = (
        html.find("href=\"/releases/short-1.1.0\"").unwrap(),
        html.find("href=\"/releases/short-1.0.0\"").unwrap(),
    );
    assert!(newer < older, "{html}");
    let html = page_text(
        &client,
        &service.url("/releases/short-1.0.0/diff/short-1.1.0"),
        v,
    )
    .await;
    assert!(
        html.contains("Every benchmark&#39;s results compare")
            || html.contains("Every benchmark's results compare"),
        "{html}"
    );
    assert!(html.contains("<pre class=\"report\">"), "{html}");

    // RSM: the journey, then a diff across datasets, which cannot be.
    accept_all(&client, &service, "journey").await;
    let response = post(
        &client,
        &releases,
        Some(m),
        Some(&origin),
        &[("dataset", "rsm"), ("version", "1.0.0")],
    )
    .await;
    assert_eq!(response.status(), StatusCode::SEE_OTHER);
    let html = page_text(&client, &service.url("/releases/rsm-1.0.0"), m).await;
    assert!(html.contains("rsm-loo"), "{html}");
    let response = get(
        &client,
        &service.url("/releases/rsm-1.0.0/diff/short-1.0.0"),
        Some(m),
    )
    .await;
    assert_eq!(response.status(), StatusCode::UNPROCESSABLE_ENTITY);
    let response = get(&client, &service.url("/releases/short-9.0.0"), Some(m)).await;
    assert_eq!(response.status(), StatusCode::NOT_FOUND);
    // The dashboard links them.
    let html = page_text(&client, &service.url("/"), m).await;
    assert!(
        html.contains("<a href=\"/releases/rsm-1.0.0\">rsm-1.0.0</a>"),
        "{html}"
    );

    drop(client);
    service.stop().await;
}

/// The pending contribution of `kind` whose subject is `subject`, over the API.
async fn contribution_of(
    client: &reqwest::Client,
    service: &Service,
    kind: &str,
    subject: &str,
) -> i64 {
    let listed: Value = client
        .get(service.url("/api/v1/contributions"))
        .bearer_auth(&service.maintainer)
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    listed["contributions"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["kind"] == kind && c["subject"] == subject)
        .and_then(|c| c["id"].as_i64())
        .unwrap_or_else(|| panic!("no {kind} contribution of {subject}: {listed}"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn reviews_show_each_file_with_its_preview_and_findings() {
    let service = Service::start().await;
    let client = client();
    let origin = service.base.clone();
    let m = &sign_in(&client, &service.base, &service.maintainer).await;

    // Queries: a tile per still and video, previews included, each file's findings on it.
    let queries = service.url(&format!("/review/{}", service.queries_contribution));
    let html = page_text(&client, &queries, m).await;
    assert!(html.contains("<h2>Findings</h2>"), "{html}");
    assert!(
        html.contains("href=\"#decide\""),
        "a skip link to the decision: {html}"
    );
    let tiles = html.matches("<li class=\"tile").count();
    assert_eq!(tiles, 3, "two stills and a video: {html}");
    let previews: Vec<String> = tags(&html, "img")
        .into_iter()
        .filter_map(|t| attribute(t, "src"))
        .filter(|src| src.starts_with("/thumbs/"))
        .map(str::to_owned)
        .collect();
    assert_eq!(
        previews.len(),
        3,
        "the video shows one of its frames: {html}"
    );
    let video = html
        .split("<li class=\"tile")
        .find(|t| t.contains("VID_0003.mp4"))
        .unwrap();
    assert!(
        video.contains("query-phone-unknown"),
        "the video's finding is on it: {video}"
    );
    assert!(video.contains("3 frames"), "{video}");
    for src in &previews {
        let response = get(&client, &service.url(src), Some(m)).await;
        assert_eq!(response.status(), StatusCode::OK, "{src}");
        assert_eq!(response.headers()[CONTENT_TYPE], "image/jpeg");
        let bytes = response.bytes().await.unwrap();
        let preview = image::load_from_memory(&bytes).unwrap();
        assert!(preview.width().max(preview.height()) <= 320, "{src}");
    }
    // Made once: the second answer is the kept file.
    let kept = std::fs::read_dir(service.root.join("thumbnails"))
        .unwrap()
        .flat_map(|d| std::fs::read_dir(d.unwrap().path()).unwrap())
        .count();
    assert_eq!(kept, 3);
    let response = get(
        &client,
        &service.url(&format!("/thumbs/{}", "0".repeat(64))),
        Some(m),
    )
    .await;
    assert_eq!(response.status(), StatusCode::NOT_FOUND);

    // Model views: prd002 lacks a view, an error, said at the top with what accepting means,
    // and named again before accepting; each view shows its mask over it.
    let prd002 = contribution_of(&client, &service, "model_views", "prd002").await;
    let review = service.url(&format!("/review/{prd002}"));
    let html = page_text(&client, &review, m).await;
    assert!(
        html.contains("<strong>1 error</strong> would block a release."),
        "{html}"
    );
    assert!(
        html.contains("<code>view-missing</code>: Accepting it: the product lacks a view"),
        "{html}"
    );
    assert_eq!(html.matches("<li class=\"tile").count(), 35, "{html}");
    assert!(
        html.contains("?mask="),
        "views are previewed with their masks: {html}"
    );
    let response = post(
        &client,
        &format!("{review}/confirm"),
        Some(m),
        Some(&origin),
        &[("action", "accept"), ("reason", "")],
    )
    .await;
    assert_eq!(response.status(), StatusCode::OK);
    let html = response.text().await.unwrap();
    check_accessible(&html, "confirming over an error");
    assert!(
        html.contains("It has 1 error finding: <code>view-missing</code>."),
        "{html}"
    );

    // A product's page: its grid, its queries by group against the published minimum, and a
    // tile per query file with its findings.
    let html = page_text(&client, &service.url("/products/prd001"), m).await;
    assert!(html.contains("<h1>Product prd001</h1>"), "{html}");
    assert!(html.contains("<table class=\"grid\">"), "{html}");
    assert!(
        html.contains("<li><strong>ST-SG</strong>: 2 images (the published SHORT-30 products have at least 75)</li>"),
        "{html}"
    );
    assert!(html.contains("<strong>VF-BF</strong>: 3 images"), "{html}");
    assert_eq!(html.matches("<li class=\"tile").count(), 3, "{html}");
    assert!(html.contains("query-resolution-out-of-range"), "{html}");
    let coverage = page_text(&client, &service.url("/coverage"), m).await;
    assert!(coverage.contains("href=\"/products/prd002\""), "{coverage}");
    let response = get(&client, &service.url("/products/prd999"), Some(m)).await;
    assert_eq!(response.status(), StatusCode::NOT_FOUND);

    // A journey's review shows its alignment: the plot, linked at full size, and the findings.
    let journey = service.url(&format!("/review/{}", service.journey_contribution));
    let html = page_text(&client, &journey, m).await;
    let plot = format!("/journeys/{}/plot.svg", service.journey_id);
    assert!(
        html.contains(&format!("<a href=\"{plot}\"><img class=\"plot\"")),
        "{html}"
    );
    assert!(html.contains("<h2>Alignment</h2>"), "{html}");
    drop(client);
    service.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_queue_filters_and_each_decision_leads_to_the_next() {
    let service = Service::start().await;
    let client = client();
    let origin = service.base.clone();
    let m = &sign_in(&client, &service.base, &service.maintainer).await;
    let v = &sign_in(&client, &service.base, &service.volunteer).await;
    let shown = |html: &str| html.matches("<a href=\"/review/").count();

    let all = page_text(&client, &service.url("/contributions"), m).await;
    // The sample: three products' views, two volunteers' queries, one journey.
    assert!(all.contains("6 contributions match."), "{all}");
    assert_eq!(shown(&all), 6, "{all}");
    let html = page_text(&client, &service.url("/contributions?volunteer=v01"), m).await;
    assert!(html.contains("1 contribution matches."), "{html}");
    assert!(
        html.contains("<option value=\"v01\" selected>v01</option>"),
        "{html}"
    );
    let html = page_text(&client, &service.url("/contributions?errors=1"), m).await;
    assert!(
        html.contains("1 contribution matches."),
        "prd002's grid lacks a view: {html}"
    );
    assert!(html.contains("model views of prd002"), "{html}");
    assert!(
        html.contains("<span class=\"error\">1 error</span>"),
        "{html}"
    );
    let html = page_text(
        &client,
        &service.url("/contributions?kind=journey&state=accepted"),
        m,
    )
    .await;
    assert!(html.contains("0 contributions match."), "{html}");
    assert_eq!(
        get(&client, &service.url("/contributions"), Some(v))
            .await
            .status(),
        StatusCode::FORBIDDEN
    );

    // A decision: its status offers the next pending contribution, the oldest waiting.
    let oldest = contribution_of(&client, &service, "model_views", "prd001").await;
    let second = contribution_of(&client, &service, "model_views", "prd002").await;
    let response = post(
        &client,
        &service.url(&format!("/review/{oldest}/decide")),
        Some(m),
        Some(&origin),
        &[("action", "accept"), ("reason", "all 36 views")],
    )
    .await;
    assert_eq!(response.status(), StatusCode::SEE_OTHER);
    let html = page_text(&client, &service.url(location(&response)), m).await;
    assert!(
        html.contains(&format!(
            "<a href=\"/review/{second}\" id=\"next-pending\">"
        )),
        "{html}"
    );
    assert!(html.contains("<h2>History</h2>"), "{html}");
    // Decided again: the history keeps both.
    let response = post(
        &client,
        &service.url(&format!("/review/{oldest}/decide")),
        Some(m),
        Some(&origin),
        &[
            ("action", "reject"),
            ("reason", "mask of the back view is off"),
        ],
    )
    .await;
    assert_eq!(response.status(), StatusCode::SEE_OTHER);
    let html = page_text(&client, &service.url(&format!("/review/{oldest}")), m).await;
    let history = html.split("<h2>History</h2>").nth(1).unwrap();
    let history = history.split("</ol>").next().unwrap();
    assert_eq!(history.matches("<li>").count(), 2, "{history}");
    assert!(
        history.contains("<strong>accepted</strong> by mia"),
        "{history}"
    );
    assert!(
        history.contains(": mask of the back view is off"),
        "{history}"
    );
    let html = page_text(&client, &service.url("/contributions?state=rejected"), m).await;
    assert!(html.contains("1 contribution matches."), "{html}");

    // Journeys: the list links each, and the dashboard links the list; a volunteer sees theirs.
    let html = page_text(&client, &service.url("/journeys"), m).await;
    assert!(html.contains("1 journey."), "{html}");
    assert!(
        html.contains(&format!(
            "<a href=\"/journeys/{}\"><strong>C7 pass 1</strong></a>",
            service.journey_id
        )),
        "{html}"
    );
    assert!(html.contains("aligned, offset "), "{html}");
    let dashboard = page_text(&client, &service.url("/"), m).await;
    assert!(
        dashboard.contains("<a href=\"/journeys\">1 journey stored</a>"),
        "{dashboard}"
    );
    let html = page_text(&client, &service.url("/journeys"), v).await;
    assert!(html.contains("1 journey of yours."), "{html}");
    let s = &sign_in(&client, &service.base, &service.stranger).await;
    let html = page_text(&client, &service.url("/journeys"), s).await;
    assert!(html.contains("0 journeys of yours."), "{html}");

    drop(client);
    service.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn tokens_are_created_once_and_revoked_on_the_people_page() {
    let service = Service::start().await;
    let client = client();
    let origin = service.base.clone();
    let m = &sign_in(&client, &service.base, &service.maintainer).await;
    let v = &sign_in(&client, &service.base, &service.volunteer).await;
    let people = service.url("/people");
    let html = page_text(&client, &people, m).await;
    assert!(html.contains("<strong>mia</strong> · maintainer"), "{html}");
    assert!(
        html.contains("<strong>v01</strong>: "),
        "contributors are listed: {html}"
    );
    assert!(
        html.contains("consent short-consent-2014-v1"),
        "with their consent: {html}"
    );
    assert!(html.contains("href=\"/invitations\""), "{html}");
    assert_eq!(
        get(&client, &people, Some(v)).await.status(),
        StatusCode::FORBIDDEN
    );

    let create = service.url("/people/tokens");
    let response = post(
        &client,
        &create,
        Some(m),
        Some(&origin),
        &[("name", "v42"), ("role", "volunteer")],
    )
    .await;
    assert_eq!(response.status(), StatusCode::OK);
    assert_eq!(response.headers()["cache-control"], "no-store");
    let html = response.text().await.unwrap();
    check_accessible(&html, "token created");
    let shown = html
        .split("<code class=\"wrap\" id=\"new-token\">")
        .nth(1)
        .and_then(|rest| rest.split('<').next())
        .unwrap_or_else(|| panic!("no token shown: {html}"))
        .to_owned();
    assert!(shown.starts_with("cur_"), "{shown}");
    let me: Value = client
        .get(service.url("/api/v1/me"))
        .bearer_auth(&shown)
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(me["name"], "v42", "{me}");
    // Shown once: the page lists it by name only from now on.
    let html = page_text(&client, &people, m).await;
    assert!(html.contains("<strong>v42</strong> · volunteer"), "{html}");
    assert!(!html.contains(&shown), "{html}");

    let response = post(
        &client,
        &create,
        Some(m),
        Some(&origin),
        &[("name", "v42"), ("role", "volunteer")],
    )
    .await;
    assert_eq!(response.status(), StatusCode::UNPROCESSABLE_ENTITY);
    let html = response.text().await.unwrap();
    assert!(html.contains("exists already"), "{html}");
    assert!(
        html.contains("value=\"v42\""),
        "the form keeps the name: {html}"
    );
    let response = post(
        &client,
        &create,
        Some(m),
        Some("http://evil.example"),
        &[("name", "v43"), ("role", "maintainer")],
    )
    .await;
    assert_eq!(response.status(), StatusCode::FORBIDDEN);

    let revoke = service.url("/people/tokens/revoke");
    let response = post(&client, &revoke, Some(m), Some(&origin), &[("name", "v42")]).await;
    assert_eq!(response.status(), StatusCode::OK);
    let html = response.text().await.unwrap();
    assert!(html.contains("Revoked <strong>v42</strong>"), "{html}");
    let response = client
        .get(service.url("/api/v1/me"))
        .bearer_auth(&shown)
        .send()
        .await
        .unwrap();
    assert_eq!(response.status(), StatusCode::UNAUTHORIZED);
    let response = post(&client, &revoke, Some(m), Some(&origin), &[("name", "mia")]).await;
    assert_eq!(response.status(), StatusCode::BAD_REQUEST);

    drop(client);
    service.stop().await;
}

/// Who `/api/v1/me` says the session `id` is, or the error code it answers.
async fn who_is(client: &reqwest::Client, base: &str, id: &str) -> Result<String, String> {
    let response = get(client, &format!("{base}/api/v1/me"), Some(id)).await;
    let status = response.status();
    let body: Value = response.json().await.unwrap();
    if status == StatusCode::OK {
        Ok(body["name"].as_str().unwrap().to_owned())
    } else {
        assert_eq!(status, StatusCode::UNAUTHORIZED, "{body}");
        Err(body["error"]["code"].as_str().unwrap().to_owned())
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sessions_end_at_sign_out_at_revocation_and_when_idle_or_old() {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicI64, Ordering};
    const MINUTE: i64 = 60_000_000_000;
    const HOUR: i64 = 60 * MINUTE;

    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("store");
    let (store, _) = Store::init(&root).await.unwrap();
    let (mia, _) = store.create_token("mia", Role::Maintainer).await.unwrap();
    let (v07, _) = store.create_token("v07", Role::Volunteer).await.unwrap();
    store.close().await;
    // The service's clock, moved by the test: no waiting for sessions to expire.
    let now = Arc::new(AtomicI64::new(1_800_000_000_000_000_000));
    let clock = {
        let now = Arc::clone(&now);
        curator_service::Clock::from_fn(move || now.load(Ordering::SeqCst))
    };
    let advance = |by: i64| now.fetch_add(by, Ordering::SeqCst);
    let config = ServiceConfig {
        session_idle_hours: 12,
        session_max_days: 2,
        ..Default::default()
    };
    let state = AppState::open_with_clock(&root, config, clock)
        .await
        .unwrap();
    let (base, shutdown, server) = serve_on_loopback(state).await;
    let client = client();

    // Signing in: the cookie is a random id, and the store keeps only its hash.
    let response = post(
        &client,
        &format!("{base}/login"),
        None,
        Some(&base),
        &[("token", &mia)],
    )
    .await;
    assert_eq!(response.status(), StatusCode::SEE_OTHER);
    assert!(
        response.headers()[SET_COOKIE]
            .to_str()
            .unwrap()
            .contains("; SameSite=Lax; Path=/; Max-Age=172800"),
        "{:?}",
        response.headers()[SET_COOKIE]
    );
    let first = session_set(&response);
    assert_ne!(first, mia);
    assert_eq!(who_is(&client, &base, &first).await, Ok("mia".to_owned()));
    {
        let reader = Store::open(&root, Access::Read).await.unwrap();
        let rows = reader.sessions().await.unwrap();
        assert_eq!(rows.len(), 1);
        assert_eq!(
            rows[0].session_sha256,
            curator_schema::Sha256::of_bytes(first.as_bytes())
        );
        reader.close().await;
        for file in ["curator.db", "curator.db-wal"] {
            let bytes = std::fs::read(root.join(file)).unwrap_or_default();
            for secret in [first.as_bytes(), mia.as_bytes()] {
                assert!(
                    !bytes.windows(secret.len()).any(|w| w == secret),
                    "{file} holds a secret"
                );
            }
        }
    }
    // The raw token is no cookie, and two different session cookies name no one.
    assert_eq!(
        who_is(&client, &base, &mia).await,
        Err("invalid-session".to_owned())
    );
    let twice = format!("{first}; curator_session={}", "0".repeat(64));
    assert_eq!(
        who_is(&client, &base, &twice).await,
        Err("unauthenticated".to_owned())
    );

    // Signed in, a link that asked for a sign-in goes straight to its page; another site's
    // address is never followed.
    let response = get(&client, &format!("{base}/login?next=/me"), Some(&first)).await;
    assert_eq!(response.status(), StatusCode::SEE_OTHER);
    assert_eq!(location(&response), "/me");
    let response = get(
        &client,
        &format!("{base}/login?next=//evil.example/"),
        Some(&first),
    )
    .await;
    assert_eq!(response.status(), StatusCode::OK);
    let html = response.text().await.unwrap();
    assert!(html.contains("You are signed in as mia"), "{html}");
    let response = get(&client, &format!("{base}/login?next=/me"), None).await;
    assert_eq!(response.status(), StatusCode::OK);

    // Signing out ends the session in the store: the old cookie, replayed, signs no one in.
    let response = post(
        &client,
        &format!("{base}/logout"),
        Some(&first),
        Some(&base),
        &[],
    )
    .await;
    assert_eq!(response.status(), StatusCode::SEE_OTHER);
    assert_eq!(location(&response), "/login");
    assert!(
        response.headers()[SET_COOKIE]
            .to_str()
            .unwrap()
            .starts_with("curator_session=; HttpOnly; SameSite=Lax; Path=/; Max-Age=0")
    );
    assert_eq!(
        who_is(&client, &base, &first).await,
        Err("invalid-session".to_owned())
    );
    let response = get(&client, &format!("{base}/"), Some(&first)).await;
    assert_eq!(response.status(), StatusCode::SEE_OTHER);
    assert_eq!(location(&response), "/login");
    let response = get(&client, &format!("{base}/me"), Some(&first)).await;
    assert_eq!(response.status(), StatusCode::UNAUTHORIZED);
    // Signing out from another site is refused and ends nothing.
    let second = sign_in(&client, &base, &mia).await;
    let response = post(
        &client,
        &format!("{base}/logout"),
        Some(&second),
        Some("http://evil.example"),
        &[],
    )
    .await;
    assert_eq!(response.status(), StatusCode::FORBIDDEN);
    assert_eq!(who_is(&client, &base, &second).await, Ok("mia".to_owned()));
    // Signing in again in the same browser replaces its session.
    let response = post(
        &client,
        &format!("{base}/login"),
        Some(&second),
        Some(&base),
        &[("token", &mia)],
    )
    .await;
    let third = session_set(&response);
    assert_ne!(third, second);
    assert!(who_is(&client, &base, &second).await.is_err());

    // Idle: used every 11 hours it lives on, its last use written at most once a minute...
    let seen = |id: &str| {
        let root = root.clone();
        let hash = curator_schema::Sha256::of_bytes(id.as_bytes());
        async move {
            let reader = Store::open(&root, Access::Read).await.unwrap();
            let rows = reader.sessions().await.unwrap();
            reader.close().await;
            rows.into_iter()
                .find(|r| r.session_sha256 == hash)
                .unwrap()
                .last_seen_unix_ns
        }
    };
    // The write runs beside the request: wait for it (not for a set time).
    let written = |id: &str, at: i64| {
        let id = id.to_owned();
        let seen = &seen;
        async move {
            let give_up = Instant::now() + Duration::from_secs(60);
            while seen(&id).await != at {
                assert!(
                    Instant::now() < give_up,
                    "the session's last use was not written"
                );
                tokio::time::sleep(Duration::from_millis(20)).await;
            }
        }
    };
    let opened = seen(&third).await;
    advance(30 * 1_000_000_000);
    assert!(who_is(&client, &base, &third).await.is_ok());
    assert_eq!(seen(&third).await, opened, "not written within the minute");
    for _ in 0..2 {
        let at = advance(11 * HOUR) + 11 * HOUR;
        assert!(who_is(&client, &base, &third).await.is_ok());
        written(&third, at).await;
    }
    // ...but 12 hours unused end it.
    advance(12 * HOUR);
    assert_eq!(
        who_is(&client, &base, &third).await,
        Err("invalid-session".to_owned())
    );

    // Old: however often it is used, a session ends two days (session_max_days) after it
    // opened.
    let old = sign_in(&client, &base, &mia).await;
    for _ in 0..4 {
        let at = advance(11 * HOUR) + 11 * HOUR;
        assert!(who_is(&client, &base, &old).await.is_ok());
        written(&old, at).await;
    }
    advance(5 * HOUR);
    assert_eq!(
        who_is(&client, &base, &old).await,
        Err("invalid-session".to_owned())
    );

    // Revoking a token ends its sessions at once.
    let volunteer = sign_in(&client, &base, &v07).await;
    assert_eq!(
        who_is(&client, &base, &volunteer).await,
        Ok("v07".to_owned())
    );
    let page = get(&client, &format!("{base}/me"), Some(&volunteer)).await;
    assert_eq!(page.status(), StatusCode::OK);
    let response = client
        .delete(format!("{base}/api/v1/tokens/v07"))
        .bearer_auth(&mia)
        .send()
        .await
        .unwrap();
    assert_eq!(response.status(), StatusCode::OK);
    assert_eq!(
        who_is(&client, &base, &volunteer).await,
        Err("invalid-session".to_owned())
    );
    let page = get(&client, &format!("{base}/me"), Some(&volunteer)).await;
    assert_eq!(page.status(), StatusCode::UNAUTHORIZED);

    drop(client);
    let _ = shutdown.send(());
    server.await.unwrap().unwrap();
}

// --- WebDriver ---------------------------------------------------------------------------

/// axe-core, the accessibility engine injected into the pages (test only; see its SOURCE.md).
const AXE: &str = include_str!("vendor/axe-core-4.14.1/axe.min.js");

const CHROMIUM: &str = "/usr/bin/chromium";
const CHROMEDRIVER: &str = "/usr/bin/chromedriver";
/// The W3C key of an element reference.
const ELEMENT: &str = "element-6066-11e4-a52e-4f735466cecf";

/// Chromedriver with one browser session; both end when this is dropped, whatever happened.
struct Browser {
    driver: Child,
    port: u16,
    session: Option<String>,
    http: reqwest::Client,
    profile: tempfile::TempDir,
}

impl Browser {
    async fn start() -> Self {
        Self::start_with(&[]).await
    }

    /// A browser started with more command-line switches (`--blink-settings=…`).
    async fn start_with(extra: &[&str]) -> Self {
        let port = {
            let probe = StdListener::bind("127.0.0.1:0").unwrap();
            probe.local_addr().unwrap().port()
        };
        let profile = tempfile::tempdir().unwrap();
        let driver = Command::new(CHROMEDRIVER)
            .arg(format!("--port={port}"))
            .arg("--allowed-ips=127.0.0.1")
            .arg(format!(
                "--log-path={}",
                profile.path().join("chromedriver.log").display()
            ))
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("starting chromedriver");
        let mut browser = Self {
            driver,
            port,
            session: None,
            http: client(),
            profile,
        };
        let deadline = Instant::now() + Duration::from_secs(30);
        loop {
            let ready = browser
                .http
                .get(browser.driver_url("/status"))
                .send()
                .await
                .ok();
            if let Some(response) = ready
                && let Ok(status) = response.json::<Value>().await
                && status["value"]["ready"] == true
            {
                break;
            }
            assert!(
                Instant::now() < deadline,
                "chromedriver did not become ready"
            );
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        let data_dir = browser.profile.path().join("chromium");
        let mut args: Vec<String> = [
            "--headless=new",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-dev-shm-usage",
            "--disable-quic",
            "--no-first-run",
            "--no-proxy-server",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--window-size=1280,1024",
        ]
        .iter()
        .map(|a| (*a).to_owned())
        .collect();
        args.push(format!("--user-data-dir={}", data_dir.display()));
        args.extend(extra.iter().map(|a| (*a).to_owned()));
        let capabilities = json!({
            "capabilities": {
                "alwaysMatch": {
                    "browserName": "chrome",
                    "goog:chromeOptions": {
                        "binary": CHROMIUM,
                        "args": args,
                    }
                }
            }
        });
        let created = browser
            .command("POST", "/session", Some(capabilities))
            .await;
        let id = created["sessionId"]
            .as_str()
            .unwrap_or_else(|| panic!("no session id in {created}"))
            .to_owned();
        browser.session = Some(id);
        browser
    }

    fn driver_url(&self, path: &str) -> String {
        format!("http://127.0.0.1:{}{path}", self.port)
    }

    /// A WebDriver command; returns its `value`, failing on a WebDriver error.
    async fn command(&self, method: &str, path: &str, body: Option<Value>) -> Value {
        let url = self.driver_url(path);
        let request = match method {
            "GET" => self.http.get(&url),
            "DELETE" => self.http.delete(&url),
            _ => self
                .http
                .post(&url)
                .json(&body.unwrap_or_else(|| json!({}))),
        };
        let response = request
            .timeout(Duration::from_secs(60))
            .send()
            .await
            .unwrap_or_else(|e| panic!("{method} {path}: {e}"));
        let status = response.status();
        let value: Value = response.json().await.unwrap();
        assert!(status.is_success(), "{method} {path}: {status} {value}");
        value["value"].clone()
    }

    fn session_path(&self, rest: &str) -> String {
        format!("/session/{}{rest}", self.session.as_deref().unwrap_or(""))
    }

    async fn go(&self, url: &str) {
        self.command(
            "POST",
            &self.session_path("/url"),
            Some(json!({ "url": url })),
        )
        .await;
    }

    /// Runs `script` in the page and gives what it returns.
    async fn execute(&self, script: &str) -> Value {
        self.command(
            "POST",
            &self.session_path("/execute/sync"),
            Some(json!({ "script": script, "args": [] })),
        )
        .await
    }

    /// Resizes the window so that the page's viewport is `width` × `height` CSS pixels.
    async fn viewport(&self, width: i64, height: i64) {
        let inner = self
            .execute("return [window.innerWidth, window.innerHeight, window.outerWidth, window.outerHeight];")
            .await;
        let size = |i: usize| inner[i].as_i64().unwrap_or(0);
        let (extra_w, extra_h) = (size(2) - size(0), size(3) - size(1));
        self.command(
            "POST",
            &self.session_path("/window/rect"),
            Some(json!({ "width": width + extra_w, "height": height + extra_h })),
        )
        .await;
    }

    /// How much wider than the viewport the page is laid out, in CSS pixels (0: no sideways
    /// scrolling).
    async fn overflow_x(&self) -> i64 {
        self.execute("const e = document.documentElement; return e.scrollWidth - e.clientWidth;")
            .await
            .as_i64()
            .unwrap_or(i64::MAX)
    }

    /// The serious and critical violations axe-core finds on the page under the WCAG 2.2 A
    /// and AA rules, one line each (rule, help, the first elements).
    async fn axe(&self) -> Vec<String> {
        let script = format!(
            "{AXE}\n;return axe.run(document, {{ runOnly: {{ type: 'tag', values: \
             ['wcag2a', 'wcag2aa', 'wcag21a', 'wcag21aa', 'wcag22aa'] }} }}).then(r => \
             r.violations.filter(v => v.impact === 'serious' || v.impact === 'critical')\
             .map(v => v.id + ': ' + v.help + ' at ' + v.nodes.slice(0, 3)\
             .map(n => n.target.join(' ')).join('; ')));"
        );
        let found = self.execute(&script).await;
        found
            .as_array()
            .unwrap_or_else(|| panic!("axe gave {found}"))
            .iter()
            .map(|v| v.as_str().unwrap_or_default().to_owned())
            .collect()
    }

    async fn find_all(&self, css: &str) -> Vec<String> {
        let found = self
            .command(
                "POST",
                &self.session_path("/elements"),
                Some(json!({"using": "css selector", "value": css})),
            )
            .await;
        found
            .as_array()
            .map(|all| {
                all.iter()
                    .filter_map(|e| e[ELEMENT].as_str().map(str::to_owned))
                    .collect()
            })
            .unwrap_or_default()
    }

    async fn find(&self, css: &str) -> String {
        let all = self.find_all(css).await;
        assert!(!all.is_empty(), "no element matches {css}");
        all[0].clone()
    }

    async fn text(&self, css: &str) -> String {
        let element = self.find(css).await;
        let text = self
            .command(
                "GET",
                &self.session_path(&format!("/element/{element}/text")),
                None,
            )
            .await;
        text.as_str().unwrap_or("").to_owned()
    }

    async fn property(&self, css: &str, name: &str) -> Value {
        let element = self.find(css).await;
        self.command(
            "GET",
            &self.session_path(&format!("/element/{element}/property/{name}")),
            None,
        )
        .await
    }

    async fn type_into(&self, css: &str, text: &str) {
        let element = self.find(css).await;
        self.command(
            "POST",
            &self.session_path(&format!("/element/{element}/value")),
            Some(json!({ "text": text })),
        )
        .await;
    }

    async fn click(&self, css: &str) {
        let element = self.find(css).await;
        self.command(
            "POST",
            &self.session_path(&format!("/element/{element}/click")),
            None,
        )
        .await;
    }

    /// Waits until the browser shows `url` (a form's answer and its redirect).
    async fn wait_for_url(&self, url: &str) {
        let deadline = Instant::now() + Duration::from_secs(20);
        loop {
            let now = self.current_url().await;
            if now == url {
                return;
            }
            assert!(Instant::now() < deadline, "expected {url}, still at {now}");
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }

    /// Waits until the browser shows a page titled `title` (a form's answer at the same
    /// address as the form).
    async fn wait_for_title(&self, title: &str) {
        let deadline = Instant::now() + Duration::from_secs(20);
        loop {
            let now = self.title().await;
            if now == title {
                return;
            }
            assert!(
                Instant::now() < deadline,
                "expected {title:?}, still at {now:?}"
            );
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }

    /// Waits until the page's title is no longer `title` (a form was sent and answered).
    async fn wait_for_title_change(&self, title: &str) {
        let deadline = Instant::now() + Duration::from_secs(20);
        while self.title().await == title {
            assert!(Instant::now() < deadline, "still at {title:?}");
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }

    async fn title(&self) -> String {
        let title = self
            .command("GET", &self.session_path("/title"), None)
            .await;
        title.as_str().unwrap_or("").to_owned()
    }

    async fn current_url(&self) -> String {
        let url = self.command("GET", &self.session_path("/url"), None).await;
        url.as_str().unwrap_or("").to_owned()
    }

    /// Presses the keys of `keys` one after another (WebDriver key values: "\u{E004}" is Tab,
    /// "\u{E007}" Enter, " " the space bar), as a keyboard would, on whatever has the focus.
    async fn press(&self, keys: &str) {
        let actions: Vec<Value> = keys
            .chars()
            .flat_map(|key| {
                let key = key.to_string();
                [
                    json!({"type": "keyDown", "value": key}),
                    json!({"type": "keyUp", "value": key}),
                ]
            })
            .collect();
        self.command(
            "POST",
            &self.session_path("/actions"),
            Some(json!({"actions": [{"type": "key", "id": "keyboard", "actions": actions}]})),
        )
        .await;
    }

    /// Moves the focus with the Tab key until the element `css` has it (so it is reachable by
    /// keyboard), failing after `limit` presses.
    async fn tab_to(&self, css: &str) {
        let check = format!(
            "return document.activeElement !== null && document.activeElement.matches({});",
            serde_json::to_string(css).unwrap()
        );
        for _ in 0..250 {
            if self.execute(&check).await == Value::Bool(true) {
                return;
            }
            self.press(TAB).await;
        }
        let at = self
            .execute("return document.activeElement ? document.activeElement.outerHTML.slice(0, 200) : null;")
            .await;
        panic!("Tab never reached {css}; the focus is on {at}");
    }

    /// Waits until the page's `n` file tiles show their previews (`what` they are, for the
    /// message). They load lazily, as they scroll into view: all are asked for at once.
    async fn wait_for_previews(&self, n: u64, what: &str) {
        self.execute(
            "document.querySelectorAll('li.tile img').forEach(i => { i.loading = 'eager'; });",
        )
        .await;
        let give_up = Instant::now() + Duration::from_secs(60);
        loop {
            let loaded = self
                .execute("return Array.from(document.querySelectorAll('li.tile img')).filter(i => i.complete && i.naturalWidth > 0).length;")
                .await;
            if loaded == n {
                return;
            }
            assert!(
                Instant::now() < give_up,
                "{loaded} of {n} previews loaded ({what})"
            );
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }

    /// Saves the viewport as a PNG and returns its path.
    async fn screenshot(&self, name: &str) -> PathBuf {
        let data = self
            .command("GET", &self.session_path("/screenshot"), None)
            .await;
        let png = base64::engine::general_purpose::STANDARD
            .decode(data.as_str().unwrap_or(""))
            .unwrap();
        assert!(png.starts_with(b"\x89PNG"), "a PNG screenshot");
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("screenshots");
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(format!("{name}.png"));
        std::fs::write(&path, png).unwrap();
        println!("screenshot: {}", path.display());
        path
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        if let Some(session) = self.session.take() {
            // Drop cannot wait on the async client: a plain HTTP/1.1 DELETE over a socket.
            if let Ok(mut stream) = TcpStream::connect(("127.0.0.1", self.port)) {
                let _ = stream.set_read_timeout(Some(Duration::from_secs(10)));
                let request = format!(
                    "DELETE /session/{session} HTTP/1.1\r\nHost: 127.0.0.1:{}\r\n\
                     Content-Length: 0\r\nConnection: close\r\n\r\n",
                    self.port
                );
                if stream.write_all(request.as_bytes()).is_ok() {
                    let _ = std::io::Read::read_to_end(&mut stream, &mut Vec::new());
                }
            }
        }
        let _ = self.driver.kill();
        let _ = self.driver.wait();
    }
}

/// Whether the browser can run here: not installed is a skip on a workstation, a failure in CI.
fn browser_installed() -> bool {
    let installed = Path::new(CHROMIUM).is_file() && Path::new(CHROMEDRIVER).is_file();
    if !installed {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI needs {CHROMIUM} and {CHROMEDRIVER} (Debian packages chromium and chromium-driver)"
        );
        println!(
            "note: {CHROMIUM} or {CHROMEDRIVER} is not installed; skipping the browser checks \
             (apt-get install chromium chromium-driver)"
        );
    }
    installed
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn signing_in_and_reading_the_pages_in_chromium() {
    if !browser_installed() {
        return;
    }
    let service = Service::start().await;
    let browser = Browser::start().await;

    // Sign in through the form, as a person would.
    browser.go(&service.url("/login")).await;
    assert_eq!(browser.title().await, "Sign in · curator");
    browser.type_into("#token", &service.maintainer).await;
    browser.click("main form button[type=submit]").await;
    browser.wait_for_url(&service.url("/")).await;

    // The dashboard.
    assert_eq!(browser.title().await, "Dashboard · curator");
    assert_eq!(browser.text("h1").await, "Dashboard");
    let main = browser.text("main").await;
    assert!(main.contains(&service.journey_summary), "{main}");
    assert!(main.contains("view-missing"), "{main}");
    let dashboard = browser.screenshot("dashboard").await;

    // The coverage grid: prd002 lacks the view at 47 cm, 210°; prd001 and prd031 have all 36.
    browser.go(&service.url("/coverage")).await;
    assert_eq!(browser.title().await, "SHORT coverage · curator");
    assert_eq!(browser.text("h1").await, "SHORT coverage");
    for (product, sound) in [("prd001", 36), ("prd002", 35), ("prd031", 36)] {
        let cells = browser
            .find_all(&format!(
                "section[aria-labelledby=\"h-{product}\"] td.cell-sound"
            ))
            .await;
        assert_eq!(cells.len(), sound, "{product}");
    }
    let missing = browser
        .text(
            "section[aria-labelledby=\"h-prd002\"] tbody tr:nth-child(2) td:nth-of-type(8) .state",
        )
        .await;
    assert_eq!(missing, "missing");
    let alt = browser.property("img[src=\"/coverage.svg\"]", "alt").await;
    assert!(
        alt.as_str()
            .is_some_and(|a| a.contains("3 products, 2 covered")),
        "{alt}"
    );
    let width = browser
        .property("img[src=\"/coverage.svg\"]", "naturalWidth")
        .await;
    assert!(
        width.as_u64().is_some_and(|w| w > 0),
        "the coverage picture loads: {width}"
    );
    let coverage = browser.screenshot("coverage").await;
    browser.go(&service.url("/coverage#h-prd002")).await;
    let grid = browser.screenshot("coverage-prd002").await;

    // The journey.
    browser
        .go(&service.url(&format!("/journeys/{}", service.journey_id)))
        .await;
    let title = format!("C7 pass 1 (journey {})", service.journey_id);
    assert_eq!(browser.title().await, format!("{title} · curator"));
    assert_eq!(browser.text("h1").await, title);
    let facts = browser.text("dl.facts").await;
    assert!(facts.contains("C7"), "{facts}");
    assert!(facts.contains(JOURNEY_VOLUNTEER), "{facts}");
    let alt = browser.property("img.plot", "alt").await;
    assert!(
        alt.as_str().is_some_and(
            |a| a.starts_with("Alignment of C7 pass 1: ") && a.contains("frames placed")
        ),
        "{alt}"
    );
    let width = browser.property("img.plot", "naturalWidth").await;
    assert!(
        width.as_u64().is_some_and(|w| w > 0),
        "the plot loads: {width}"
    );
    let journey = browser.screenshot("journey").await;

    // Accepting the journey's contribution through the forms: the browser's own Origin header
    // passes the cross-site guard.
    let review = service.url(&format!("/review/{}", service.journey_contribution));
    browser.go(&review).await;
    assert_eq!(
        browser.text("h1").await,
        format!("Contribution {}", service.journey_contribution)
    );
    browser
        .type_into("#accept-reason", "wheel and frames agree")
        .await;
    let review_shot = browser.screenshot("review").await;
    browser
        .click("form[action$=\"/confirm\"] button[type=submit]")
        .await;
    browser.wait_for_url(&format!("{review}/confirm")).await;
    assert_eq!(
        browser.text("h1").await,
        format!("Accept contribution {}?", service.journey_contribution)
    );
    browser
        .click("form[action$=\"/decide\"] button[type=submit]")
        .await;
    browser.wait_for_url(&format!("{review}?decided=1")).await;
    let notice = browser.text("#status").await;
    assert!(
        notice.contains("accepted by mia") && notice.contains("wheel and frames agree"),
        "{notice}"
    );
    // The status has the focus, and offers the next pending contribution.
    assert_eq!(
        browser.execute("return document.activeElement.id;").await,
        "status"
    );
    assert!(
        notice.contains("Review the next pending contribution"),
        "{notice}"
    );

    // A queries review: every file with its preview; the previews load.
    browser
        .go(&service.url(&format!("/review/{}", service.queries_contribution)))
        .await;
    browser
        .wait_for_previews(3, "two stills and a video's frame")
        .await;
    let evidence_shot = browser.screenshot("review-queries").await;

    // A release of the accepted journey, made with the form.
    browser.go(&service.url("/releases")).await;
    assert_eq!(browser.title().await, "Releases · curator");
    browser.click("#dataset option[value=\"rsm\"]").await;
    browser.type_into("#version", "1.0.0").await;
    browser.type_into("#notes", "made in the browser").await;
    browser
        .click("form[action=\"/releases\"] button[type=submit]")
        .await;
    browser
        .wait_for_url(&service.url("/releases/rsm-1.0.0?created=1"))
        .await;
    let status = browser.text("#status").await;
    assert!(status.contains("Created rsm-1.0.0 with"), "{status}");
    assert_eq!(
        browser.execute("return document.activeElement.id;").await,
        "status",
        "the status message has the focus, so a screen reader reads it"
    );
    let release_shot = browser.screenshot("release").await;

    // At phone size the release pages lay out without sideways scrolling.
    browser.viewport(390, 844).await;
    for path in ["/releases", "/releases/rsm-1.0.0"] {
        browser.go(&service.url(path)).await;
        assert_eq!(browser.overflow_x().await, 0, "{path} is wider than 390 px");
    }
    let release_phone = browser.screenshot("release-phone").await;

    for path in [
        dashboard,
        coverage,
        grid,
        journey,
        review_shot,
        evidence_shot,
        release_shot,
        release_phone,
    ] {
        assert!(
            std::fs::metadata(&path).unwrap().len() > 1000,
            "{}",
            path.display()
        );
    }
    drop(browser);
    service.stop().await;
}

/// The value of the `<input>` whose `name` is given, on a page.
fn input_value(html: &str, name: &str) -> String {
    let needle = format!(" name=\"{name}\"");
    tags(html, "input")
        .into_iter()
        .find(|t| t.contains(&needle))
        .and_then(|t| attribute(t, "value"))
        .unwrap_or_else(|| panic!("no input {name} on the page"))
        .replace("&amp;", "&")
}

/// Invitations, consent and withdrawal through the pages: a maintainer adds a consent form
/// and makes invitations over the API; a fresh browser opens the link, reads the form, is told
/// what to correct, is shown the current form when it changed meanwhile, joins, lands signed in
/// on `/me`, makes a token for `curator submit` and later withdraws their consent in two steps.
/// Used-up, expired, revoked and unknown links and a dataset without a form each get their
/// page, and nothing is created by them; failed links are limited per address.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn joining_by_invitation_and_withdrawing_consent() {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicI64, Ordering};
    const MINUTE: i64 = 60_000_000_000;

    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("store");
    let (store, _) = Store::init(&root).await.unwrap();
    let (mia, _) = store.create_token("mia", Role::Maintainer).await.unwrap();
    let (v07, _) = store.create_token("v07", Role::Volunteer).await.unwrap();
    store.close().await;
    let now = Arc::new(AtomicI64::new(1_800_000_000_000_000_000));
    let clock = {
        let now = Arc::clone(&now);
        curator_service::Clock::from_fn(move || now.load(Ordering::SeqCst))
    };
    let state = AppState::open_with_clock(&root, ServiceConfig::default(), clock)
        .await
        .unwrap();
    let (base, shutdown, server) = serve_on_loopback(state).await;
    let api = client();
    let bearer = |token: &str| format!("Bearer {token}");
    let call = |method: reqwest::Method, path: &str, token: &str, body: Option<Value>| {
        let mut request = api
            .request(method, format!("{base}{path}"))
            .header("authorization", bearer(token));
        if let Some(body) = body {
            request = request.json(&body);
        }
        request.send()
    };

    let form_v3 = "# Consent to take part\n\nI agree that my photos are **published**.\n\n\
                   <script>alert('x')</script>\n";
    let added = call(
        reqwest::Method::POST,
        "/api/v1/consent-forms",
        &mia,
        Some(json!({"dataset": "short", "version": "short-consent-v3", "body": form_v3})),
    )
    .await
    .unwrap();
    assert_eq!(added.status(), StatusCode::CREATED);
    let refused = call(
        reqwest::Method::POST,
        "/api/v1/invitations",
        &v07,
        Some(json!({"dataset": "short"})),
    )
    .await
    .unwrap();
    assert_eq!(
        refused.status(),
        StatusCode::FORBIDDEN,
        "volunteers invite no one"
    );
    let bad = call(
        reqwest::Method::POST,
        "/api/v1/invitations",
        &mia,
        Some(json!({"dataset": "short", "expires": "forever"})),
    )
    .await
    .unwrap();
    assert_eq!(bad.status(), StatusCode::BAD_REQUEST);
    assert_eq!(
        bad.json::<Value>().await.unwrap()["error"]["code"],
        "invalid-expiry"
    );

    let invite = |dataset: &'static str, expires: &'static str| {
        let call = &call;
        let mia = &mia;
        async move {
            let response = call(
                reqwest::Method::POST,
                "/api/v1/invitations",
                mia,
                Some(json!({"dataset": dataset, "uses": 1, "expires": expires})),
            )
            .await
            .unwrap();
            assert_eq!(response.status(), StatusCode::CREATED);
            assert_eq!(response.headers()["cache-control"], "no-store");
            let body: Value = response.json().await.unwrap();
            (
                body["link"].as_str().unwrap().to_owned(),
                body["invitation"]["invitation_id"].as_i64().unwrap(),
            )
        }
    };
    let (link, invitation_id) = invite("short", "7d").await;
    assert!(link.starts_with("/join/") && link.len() == 6 + 64, "{link}");

    // A fresh browser opens the link: the form rendered, nothing of its HTML kept.
    let browser = client();
    let url = format!("{base}{link}");
    let html = page_text(&browser, &url, "").await;
    assert!(html.contains("short-consent-v3"), "{html}");
    assert!(html.contains("<strong>published</strong>"), "{html}");
    assert!(
        !html.contains("<script>") && html.contains("&lt;script&gt;"),
        "{html}"
    );
    let proposed = input_value(&html, "pseudonym");
    assert!(proposed.len() >= 3 && !proposed.contains(' '), "{proposed}");
    let v3_sha = input_value(&html, "form_sha256");
    assert!(
        html.contains("name=\"condition\""),
        "SHORT asks the condition"
    );

    let uses = || {
        let call = &call;
        let mia = &mia;
        async move {
            let listed: Value = call(reqwest::Method::GET, "/api/v1/invitations", mia, None)
                .await
                .unwrap()
                .json()
                .await
                .unwrap();
            listed["invitations"][0]["uses"].as_u64().unwrap()
        }
    };

    // Fields to correct: each named; nothing stored.
    let response = post(
        &browser,
        &url,
        None,
        Some(&base),
        &[
            ("pseudonym", "Jane Doe"),
            ("email", "jane at home"),
            ("form_sha256", &v3_sha),
        ],
    )
    .await;
    assert_eq!(response.status(), StatusCode::UNPROCESSABLE_ENTITY);
    let html = response.text().await.unwrap();
    check_accessible(&html, "join with errors");
    for words in [
        "no spaces",
        "e-mail address",
        "sighted or blindfolded",
        "Tick the box",
    ] {
        assert!(html.contains(words), "{words}: {html}");
    }
    assert!(html.contains("aria-invalid=\"true\""));
    assert_eq!(uses().await, 0);
    // Another site's form is refused.
    let response = post(
        &browser,
        &url,
        None,
        Some("http://evil.example"),
        &[("pseudonym", "calm-wren-01")],
    )
    .await;
    assert_eq!(response.status(), StatusCode::FORBIDDEN);

    // The form changes while the page is open: the current one is shown, to accept again.
    let added = call(
        reqwest::Method::POST,
        "/api/v1/consent-forms",
        &mia,
        Some(json!({"dataset": "short", "version": "short-consent-v4",
                    "body": "# Consent, fourth version\n\nI agree.\n"})),
    )
    .await
    .unwrap();
    assert_eq!(added.status(), StatusCode::CREATED);
    let join_fields = |sha: &str| -> Vec<(&'static str, String)> {
        vec![
            ("pseudonym", "calm-wren-01".to_owned()),
            ("email", String::new()),
            ("phone_make", "Apple".to_owned()),
            ("phone_model", "iPhone 12".to_owned()),
            ("condition", "blindfolded".to_owned()),
            ("consent", "yes".to_owned()),
            ("form_sha256", sha.to_owned()),
        ]
    };
    let fields = join_fields(&v3_sha);
    let borrowed: Vec<(&str, &str)> = fields.iter().map(|(k, v)| (*k, v.as_str())).collect();
    let response = post(&browser, &url, None, Some(&base), &borrowed).await;
    assert_eq!(response.status(), StatusCode::CONFLICT);
    let html = response.text().await.unwrap();
    assert!(
        html.contains("short-consent-v4") && html.contains("changed"),
        "{html}"
    );
    let consent_box = tags(&html, "input")
        .into_iter()
        .find(|t| t.contains("id=\"consent\""))
        .unwrap();
    assert!(
        !consent_box.contains("checked"),
        "the consent box is asked again: {consent_box}"
    );
    let v4_sha = input_value(&html, "form_sha256");
    assert_ne!(v3_sha, v4_sha);
    assert_eq!(uses().await, 0);

    // Accepting: enrolled, signed in with a session (never a token), on /me.
    let fields = join_fields(&v4_sha);
    let borrowed: Vec<(&str, &str)> = fields.iter().map(|(k, v)| (*k, v.as_str())).collect();
    let response = post(&browser, &url, None, Some(&base), &borrowed).await;
    assert_eq!(response.status(), StatusCode::SEE_OTHER);
    assert_eq!(location(&response), "/me");
    let set = response.headers()[SET_COOKIE].to_str().unwrap().to_owned();
    assert!(
        set.contains("HttpOnly") && set.contains("SameSite=Lax"),
        "{set}"
    );
    let session_id = session_set(&response);
    assert!(!session_id.starts_with("cur_") && session_id.len() == 64);
    assert_eq!(uses().await, 1);
    let me = page_text(&browser, &format!("{base}/me"), &session_id).await;
    assert!(
        me.contains("calm-wren-01") && me.contains("short-consent-v4"),
        "{me}"
    );
    assert!(
        me.contains("Create a new token") && me.contains("/me/withdraw"),
        "{me}"
    );

    // A token of their own for `curator submit`, shown once; the session goes on.
    let response = post(
        &browser,
        &format!("{base}/me/token"),
        Some(&session_id),
        Some(&base),
        &[],
    )
    .await;
    assert_eq!(response.status(), StatusCode::OK);
    assert!(
        response.headers().get(SET_COOKIE).is_none(),
        "no token is a cookie"
    );
    let html = response.text().await.unwrap();
    check_accessible(&html, "new token");
    let token = input_value(&html, "token");
    assert!(token.starts_with("cur_") && token.len() == 68, "{token}");
    let who: Value = call(reqwest::Method::GET, "/api/v1/me", &token, None)
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(who["name"], "calm-wren-01");
    assert_eq!(who["role"], "volunteer");
    page_text(&browser, &format!("{base}/me"), &session_id).await;
    // The page of a maintainer's own account offers no token.
    let maintainer_session = sign_in(&client(), &base, &mia).await;
    let response = post(
        &client(),
        &format!("{base}/me/token"),
        Some(&maintainer_session),
        Some(&base),
        &[],
    )
    .await;
    assert_eq!(response.status(), StatusCode::FORBIDDEN);

    // The link is used up now; a second browser is told so, and nothing is created.
    let other = client();
    let response = get(&other, &url, None).await;
    assert_eq!(response.status(), StatusCode::GONE);
    assert!(
        response
            .text()
            .await
            .unwrap()
            .contains("used as many times")
    );
    let fields = join_fields(&v4_sha);
    let mut fields: Vec<(&str, &str)> = fields.iter().map(|(k, v)| (*k, v.as_str())).collect();
    fields[0] = ("pseudonym", "brisk-heron-02");
    let response = post(&other, &url, None, Some(&base), &fields).await;
    assert_eq!(response.status(), StatusCode::GONE);
    assert!(response.headers().get(SET_COOKIE).is_none());

    // Expired, revoked, unknown, and a dataset without a form.
    let (expiring, _) = invite("short", "1m").await;
    now.fetch_add(2 * MINUTE, Ordering::SeqCst);
    let response = get(&other, &format!("{base}{expiring}"), None).await;
    assert_eq!(response.status(), StatusCode::GONE);
    assert!(response.text().await.unwrap().contains("expired"));
    let (revoked, revoked_id) = invite("short", "7d").await;
    let response = call(
        reqwest::Method::DELETE,
        &format!("/api/v1/invitations/{revoked_id}"),
        &mia,
        None,
    )
    .await
    .unwrap();
    assert_eq!(response.json::<Value>().await.unwrap()["state"], "revoked");
    let response = get(&other, &format!("{base}{revoked}"), None).await;
    assert_eq!(response.status(), StatusCode::GONE);
    assert!(
        response
            .text()
            .await
            .unwrap()
            .contains("withdrawn by the maintainers")
    );
    let response = get(&other, &format!("{base}/join/{}", "0".repeat(64)), None).await;
    assert_eq!(response.status(), StatusCode::NOT_FOUND);
    let (rsm, _) = invite("rsm", "7d").await;
    let response = get(&other, &format!("{base}{rsm}"), None).await;
    assert_eq!(response.status(), StatusCode::CONFLICT);
    let html = response.text().await.unwrap();
    check_accessible(&html, "no consent form");
    assert!(html.contains("no consent form for RSM"), "{html}");
    let listed: Value = call(reqwest::Method::GET, "/api/v1/invitations", &mia, None)
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let states: Vec<(&str, u64)> = listed["invitations"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| (i["state"].as_str().unwrap(), i["uses"].as_u64().unwrap()))
        .collect();
    assert_eq!(
        states,
        [("used-up", 1), ("expired", 0), ("revoked", 0), ("open", 0)]
    );
    assert!(
        !listed.to_string().contains(&link[6..]),
        "no code is listed"
    );
    let _ = invitation_id;

    // The maintainers' page makes, lists and revokes invitations too.
    let page = page_text(&api, &format!("{base}/invitations"), &maintainer_session).await;
    assert!(
        page.contains("1 of 1") && page.contains("used-up"),
        "{page}"
    );
    let response = get(&api, &format!("{base}/invitations"), Some(&session_id)).await;
    assert_eq!(
        response.status(),
        StatusCode::FORBIDDEN,
        "volunteers see no invitations"
    );
    let response = post(
        &api,
        &format!("{base}/invitations"),
        Some(&maintainer_session),
        Some(&base),
        &[("dataset", "short"), ("uses", "0"), ("expires", "7d")],
    )
    .await;
    assert_eq!(response.status(), StatusCode::UNPROCESSABLE_ENTITY);
    assert!(
        response
            .text()
            .await
            .unwrap()
            .contains("expected 1 to 1000")
    );
    let response = post(
        &api,
        &format!("{base}/invitations"),
        Some(&maintainer_session),
        Some(&base),
        &[("dataset", "short"), ("uses", "2"), ("expires", "3d")],
    )
    .await;
    assert_eq!(response.status(), StatusCode::OK);
    let html = response.text().await.unwrap();
    check_accessible(&html, "invitation made");
    let made = input_value(&html, "link");
    assert!(made.starts_with(&format!("{base}/join/")), "{made}");
    assert_eq!(get(&other, &made, None).await.status(), StatusCode::OK);
    let revoke_action = tags(&html, "form")
        .into_iter()
        .filter_map(|t| attribute(t, "action"))
        .rfind(|a| a.ends_with("/revoke"))
        .unwrap()
        .to_owned();
    let response = post(
        &api,
        &format!("{base}{revoke_action}"),
        Some(&maintainer_session),
        Some(&base),
        &[],
    )
    .await;
    assert_eq!(response.status(), StatusCode::SEE_OTHER);
    assert_eq!(get(&other, &made, None).await.status(), StatusCode::GONE);

    // Withdrawal, confirmed twice.
    let withdraw = format!("{base}/me/withdraw");
    let html = page_text(&browser, &withdraw, &session_id).await;
    assert!(html.contains("cannot be undone"), "{html}");
    let response = post(
        &browser,
        &withdraw,
        Some(&session_id),
        Some(&base),
        &[("step", "confirm")],
    )
    .await;
    assert_eq!(response.status(), StatusCode::UNPROCESSABLE_ENTITY);
    let response = post(
        &browser,
        &withdraw,
        Some(&session_id),
        Some(&base),
        &[
            ("step", "confirm"),
            ("understood", "yes"),
            ("reason", "moving"),
        ],
    )
    .await;
    assert_eq!(response.status(), StatusCode::OK);
    let html = response.text().await.unwrap();
    check_accessible(&html, "withdraw, second step");
    assert!(html.contains("Yes, withdraw my consent"), "{html}");
    assert!(html.contains("value=\"final\""), "{html}");
    let me = page_text(&browser, &format!("{base}/me"), &session_id).await;
    assert!(
        !me.contains("You withdrew"),
        "one step withdraws nothing: {me}"
    );
    let response = post(
        &browser,
        &withdraw,
        Some(&session_id),
        Some(&base),
        &[
            ("step", "final"),
            ("understood", "yes"),
            ("reason", "moving"),
        ],
    )
    .await;
    assert_eq!(response.status(), StatusCode::OK);
    assert!(
        response
            .text()
            .await
            .unwrap()
            .contains("Your consent is withdrawn")
    );
    let me = page_text(&browser, &format!("{base}/me"), &session_id).await;
    assert!(me.contains("You withdrew your consent"), "{me}");
    assert!(!me.contains("/me/withdraw\""), "{me}");
    // Submissions under that name are refused from now on.
    let refused = call(
        reqwest::Method::POST,
        "/api/v1/contributions",
        &token,
        Some(json!({"kind": "queries", "files": [{
            "path": "calm-wren-01/blindfolded/prd001/a.jpg", "sha256": "0".repeat(64)}]})),
    )
    .await
    .unwrap();
    assert_eq!(refused.status(), StatusCode::FORBIDDEN);
    assert_eq!(
        refused.json::<Value>().await.unwrap()["error"]["code"],
        "consent-withdrawn"
    );

    // Links that do not work are limited per address.
    let mut limited = false;
    for n in 0..12 {
        let response = get(&other, &format!("{base}/join/{n:064}"), None).await;
        if response.status() == StatusCode::TOO_MANY_REQUESTS {
            assert!(response.headers().contains_key("retry-after"));
            limited = true;
            break;
        }
        assert_eq!(response.status(), StatusCode::NOT_FOUND);
    }
    assert!(limited, "ten failed links from one address are enough");

    let _ = shutdown.send(());
    server.await.unwrap().unwrap();
    let store = Store::open(&root, Access::Read).await.unwrap();
    let volunteer = store.volunteer("calm-wren-01").await.unwrap().unwrap();
    assert_eq!(volunteer.consent.as_deref(), Some("short-consent-v4"));
    assert_eq!(volunteer.phone_model.as_deref(), Some("iPhone 12"));
    assert!(store.volunteer("brisk-heron-02").await.unwrap().is_none());
    let records = store.consent_records(Some("calm-wren-01")).await.unwrap();
    assert_eq!(records.len(), 1);
    assert_eq!(records[0].form_version, "short-consent-v4");
    assert_eq!(records[0].form_sha256.unwrap().to_hex(), v4_sha);
    let withdrawal = store.withdrawal("calm-wren-01").await.unwrap().unwrap();
    assert_eq!(withdrawal.recorded_by, "calm-wren-01");
    assert_eq!(withdrawal.reason.as_deref(), Some("moving"));
    store.close().await;
}

/// The join flow in Chromium, as a volunteer meets it: the invitation link, the consent form,
/// the proposed pseudonym, the questions, then `/me` signed in, a token of their own, and the
/// withdrawal in two steps. The browser's cookies never hold a token.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn joining_in_chromium() {
    if !browser_installed() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("store");
    let (store, _) = Store::init(&root).await.unwrap();
    let (mia, _) = store.create_token("mia", Role::Maintainer).await.unwrap();
    store.close().await;
    let state = AppState::open(&root, ServiceConfig::default())
        .await
        .unwrap();
    let (base, shutdown, server) = serve_on_loopback(state).await;
    let api = client();
    let added = api
        .post(format!("{base}/api/v1/consent-forms"))
        .header("authorization", format!("Bearer {mia}"))
        .json(&json!({"dataset": "short", "version": "short-consent-v3",
                      "body": "# Taking part\n\nI agree that my photos are published.\n"}))
        .send()
        .await
        .unwrap();
    assert_eq!(added.status(), StatusCode::CREATED);
    let created: Value = api
        .post(format!("{base}/api/v1/invitations"))
        .header("authorization", format!("Bearer {mia}"))
        .json(&json!({"dataset": "short", "uses": 3}))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let link = format!("{base}{}", created["link"].as_str().unwrap());

    let browser = Browser::start().await;
    browser.go(&link).await;
    assert_eq!(browser.title().await, "Join SHORT · curator");
    let form = browser.text("section.consent-form").await;
    assert!(
        form.contains("Taking part") && form.contains("short-consent-v3"),
        "{form}"
    );
    let proposed = browser.property("#pseudonym", "value").await;
    let proposed = proposed.as_str().unwrap().to_owned();
    assert!(proposed.len() >= 3, "a pseudonym is proposed: {proposed}");
    browser.type_into("#phone_make", "Google").await;
    browser.type_into("#phone_model", "Pixel 7").await;
    browser.click("#condition-blindfolded").await;
    browser.click("#consent").await;
    browser.screenshot("join").await;
    browser.click("main form button[type=submit]").await;
    browser.wait_for_url(&format!("{base}/me")).await;
    let main = browser.text("main").await;
    assert!(
        main.contains(&proposed) && main.contains("short-consent-v3"),
        "{main}"
    );
    browser.screenshot("me-after-joining").await;

    browser.click("form[action=\"/me/token\"] button").await;
    browser.wait_for_title("Your new token · curator").await;
    let token = browser.property("#token", "value").await;
    let token = token.as_str().unwrap().to_owned();
    assert!(token.starts_with("cur_"), "{token}");
    let cookies = browser
        .command("GET", &browser.session_path("/cookie"), None)
        .await;
    let cookies = cookies.to_string();
    assert!(cookies.contains("curator_session"), "{cookies}");
    assert!(
        !cookies.contains(&token) && !cookies.contains("cur_"),
        "{cookies}"
    );
    let who: Value = api
        .get(format!("{base}/api/v1/me"))
        .header("authorization", format!("Bearer {token}"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(who["name"], proposed.as_str());

    browser.go(&format!("{base}/me/withdraw")).await;
    browser.click("#understood").await;
    browser.click("main form button[type=submit]").await;
    browser
        .wait_for_title("Confirm the withdrawal · curator")
        .await;
    browser.click("main form button[type=submit]").await;
    browser.wait_for_title("Consent withdrawn · curator").await;
    browser.go(&format!("{base}/me")).await;
    assert!(
        browser
            .text("main")
            .await
            .contains("You withdrew your consent")
    );
    drop(browser);
    let _ = shutdown.send(());
    server.await.unwrap().unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_page_passes_axe_at_phone_and_desktop_size() {
    if !browser_installed() {
        return;
    }
    let service = Service::start().await;
    let http = client();
    // Something on every page: the journey accepted and released.
    accept_all(&http, &service, "journey").await;
    let response = http
        .post(service.url("/api/v1/releases"))
        .bearer_auth(&service.maintainer)
        .json(&json!({"dataset": "rsm", "version": "1.0.0", "notes": "for the pages"}))
        .send()
        .await
        .unwrap();
    assert_eq!(response.status(), StatusCode::CREATED);
    let browser = Browser::start().await;
    let maintainer_pages = [
        "/".to_owned(),
        "/contributions".to_owned(),
        "/coverage".to_owned(),
        "/products/prd002".to_owned(),
        "/people".to_owned(),
        "/invitations".to_owned(),
        "/journeys".to_owned(),
        format!("/journeys/{}", service.journey_id),
        format!("/review/{}", service.queries_contribution),
        format!("/review/{}", service.journey_contribution),
        "/releases".to_owned(),
        "/releases/rsm-1.0.0".to_owned(),
        "/me".to_owned(),
        "/contribute".to_owned(),
    ];
    let volunteer_pages = [
        "/me",
        "/contribute",
        "/journeys",
        "/releases",
        "/releases/rsm-1.0.0",
    ];
    let mut problems = Vec::new();
    for (token, pages) in [
        (&service.maintainer, maintainer_pages.to_vec()),
        (
            &service.volunteer,
            volunteer_pages.map(str::to_owned).to_vec(),
        ),
    ] {
        browser.viewport(1366, 900).await;
        browser.go(&service.url("/login")).await;
        problems.extend(
            browser
                .axe()
                .await
                .into_iter()
                .map(|v| format!("/login: {v}")),
        );
        browser.type_into("#token", token).await;
        browser.click("main form button[type=submit]").await;
        browser.wait_for_title_change("Sign in · curator").await;
        for (width, height) in [(1366, 900), (390, 844)] {
            browser.viewport(width, height).await;
            for page in &pages {
                browser.go(&service.url(page)).await;
                let at = format!("{page} at {width}×{height}");
                problems.extend(
                    browser
                        .axe()
                        .await
                        .into_iter()
                        .map(|v| format!("{at}: {v}")),
                );
                // Kept as test artefacts: every page, each role, each size.
                let slug: String = page
                    .chars()
                    .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
                    .collect();
                let role = if token == &service.maintainer {
                    "maintainer"
                } else {
                    "volunteer"
                };
                browser
                    .screenshot(&format!("axe-{role}-{width}{slug}"))
                    .await;
                if width == 390 {
                    let wider = browser.overflow_x().await;
                    if wider > 0 {
                        problems.push(format!("{at}: {wider} px wider than the screen"));
                    }
                }
            }
        }
        browser
            .click("header form[action=\"/logout\"] button")
            .await;
        browser.wait_for_title("Sign in · curator").await;
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    drop(browser);
    service.stop().await;
}

/// Uploads `bytes` over tus in one request, as the holder of `token`; gives their SHA-256.
async fn upload(client: &reqwest::Client, service: &Service, token: &str, bytes: &[u8]) -> String {
    let sha = curator_schema::Sha256::of_bytes(bytes).to_hex();
    let metadata = format!(
        "sha256 {}",
        base64::engine::general_purpose::STANDARD.encode(&sha)
    );
    let response = client
        .post(service.url("/api/v1/uploads"))
        .bearer_auth(token)
        .header("Tus-Resumable", "1.0.0")
        .header("Upload-Length", bytes.len().to_string())
        .header("Upload-Metadata", metadata)
        .header(CONTENT_TYPE, "application/offset+octet-stream")
        .body(bytes.to_vec())
        .send()
        .await
        .unwrap();
    let status = response.status();
    assert_eq!(
        status,
        StatusCode::CREATED,
        "{}",
        response.text().await.unwrap()
    );
    sha
}

/// The maintainer's workbench in Chromium, as the issue's scenario: a volunteer's queries
/// contribution holding an error finding, with a file the submission rejected and a duplicate;
/// found through the queue's filters, reviewed with its evidence, accepted without the file in
/// error after a confirmation that names it, then "next pending"; a release made from the page
/// with an allowed code; a new decision on the released contribution, which the release keeps;
/// a second release and the diff between them; a token made on /people. Then the same pages at
/// phone size, none wider than the screen.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_workbench_in_chromium_from_evidence_to_release() {
    if !browser_installed() {
        return;
    }
    let service = Service::start().await;
    let client = client();

    // v01 sends three more files: a phone photo of prd031 (not a SHORT-30 product: an error),
    // a truncated JPEG (rejected) and a still the store has at the same place (a duplicate).
    let created: Value = client
        .post(service.url("/api/v1/tokens"))
        .bearer_auth(&service.maintainer)
        .json(&json!({"name": "v01", "role": "volunteer"}))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let v01 = created["token"].as_str().unwrap().to_owned();
    let fixtures = repo().join("tests/fixtures/third-party");
    let phone =
        std::fs::read(fixtures.join("drewnoakes-metadata-extractor-images/jpg/HTC_Desire.jpg"))
            .unwrap();
    let cut = std::fs::read(fixtures.join("python-pillow-Pillow/Tests/images/truncated_jpeg.jpg"))
        .unwrap();
    let again =
        std::fs::read(repo().join("sample/short/queries/v01/sighted/prd001/IMG_0001.jpg")).unwrap();
    let (photo, broken, copy) = (
        "v01/sighted/prd031/htc.jpg",
        "v01/sighted/prd001/cut.jpg",
        "v01/sighted/prd001/IMG_0001.jpg",
    );
    let mut files = Vec::new();
    for (path, bytes) in [(photo, &phone), (broken, &cut), (copy, &again)] {
        let sha = upload(&client, &service, &v01, bytes).await;
        files.push(json!({"path": path, "sha256": sha}));
    }
    let answer: Value = client
        .post(service.url("/api/v1/contributions"))
        .bearer_auth(&v01)
        .json(&json!({"kind": "queries", "files": files}))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let verdicts: Vec<(String, String)> = answer["files"]
        .as_array()
        .unwrap_or_else(|| panic!("{answer}"))
        .iter()
        .map(|f| {
            (
                f["path"].as_str().unwrap().to_owned(),
                f["verdict"].as_str().unwrap().to_owned(),
            )
        })
        .collect();
    for (path, verdict) in [
        (photo, "accepted"),
        (broken, "rejected"),
        (copy, "duplicate"),
    ] {
        assert!(
            verdicts.contains(&(path.to_owned(), verdict.to_owned())),
            "{path} {verdict}: {answer}"
        );
    }
    let id = service.queries_contribution;
    let review = service.url(&format!("/review/{id}"));

    let browser = Browser::start().await;
    browser.go(&service.url("/login")).await;
    browser.type_into("#token", &service.maintainer).await;
    browser.click("main form button[type=submit]").await;
    browser.wait_for_url(&service.url("/")).await;
    let dashboard = browser.text("main").await;
    assert!(
        dashboard.contains("query-product-not-short30"),
        "{dashboard}"
    );

    // The queue, filtered by volunteer and state through its form.
    browser.go(&service.url("/contributions")).await;
    browser.click("#volunteer option[value=\"v01\"]").await;
    browser.click("#state option[value=\"pending\"]").await;
    browser.click("form.filters button[type=submit]").await;
    let deadline = Instant::now() + Duration::from_secs(20);
    while !browser.current_url().await.contains("volunteer=v01") {
        assert!(Instant::now() < deadline, "the filter was not applied");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let listed = browser.find_all("main a[href^=\"/review/\"]").await;
    assert_eq!(listed.len(), 1, "v01 has one pending contribution");
    browser
        .click(&format!("main a[href=\"/review/{id}\"]"))
        .await;
    browser.wait_for_url(&review).await;

    // The evidence: a tile per stored file with its preview, the finding with its file, and
    // the files the submission turned away with their verdicts.
    let findings = browser.text("main").await;
    assert!(
        findings.contains(&format!("query-product-not-short30 {photo}")),
        "{findings}"
    );
    assert!(
        findings.contains(&format!("rejected {broken}")) && findings.contains("truncated"),
        "{findings}"
    );
    assert!(
        findings.contains(&format!("duplicate {copy}")),
        "{findings}"
    );
    browser
        .wait_for_previews(4, "2 stills, a video's frame, the new photo")
        .await;
    let evidence = browser.screenshot("workbench-evidence").await;

    // Accepting asks for a confirmation that names the error and its file; cancel.
    browser
        .click("form[action$=\"/confirm\"] button[type=submit]")
        .await;
    browser.wait_for_url(&format!("{review}/confirm")).await;
    let alert = browser.text("[role=alert]").await;
    assert!(
        alert.contains("query-product-not-short30") && alert.contains(photo),
        "{alert}"
    );
    let confirm = browser.screenshot("workbench-confirm").await;
    browser
        .click(&format!("main a[href=\"/review/{id}\"]"))
        .await;
    browser.wait_for_url(&review).await;

    // Accept without the photo in error: ticked in the accept form.
    browser.click("details summary").await;
    browser
        .click(&format!("input[name=\"leave_out\"][value=\"{photo}\"]"))
        .await;
    browser
        .click("form[action$=\"/confirm\"] button[type=submit]")
        .await;
    browser.wait_for_url(&format!("{review}/confirm")).await;
    let main = browser.text("main").await;
    assert!(main.contains("Without 1 file"), "{main}");
    assert!(main.contains("about files left out"), "{main}");
    assert!(!main.contains("query-product-not-short30"), "{main}");
    browser
        .click("form[action$=\"/decide\"] button[type=submit]")
        .await;
    browser.wait_for_url(&format!("{review}?decided=1")).await;
    let status = browser.text("#status").await;
    assert!(
        status.contains("accepted by mia") && status.contains("accepted without 1 file"),
        "{status}"
    );
    let tile = browser.text("li.tile.has-error").await;
    assert!(tile.contains("Left out"), "{tile}");
    let history = browser.text("main ol").await;
    assert!(
        history.contains(&format!("without 1 file: {photo}")),
        "{history}"
    );
    let next = browser.property("#next-pending", "href").await;
    // The file left out no longer counts on the dashboard.
    browser.go(&service.url("/")).await;
    let dashboard = browser.text("main").await;
    assert!(
        !dashboard.contains("query-product-not-short30"),
        "{dashboard}"
    );
    browser.go(&format!("{review}?decided=1")).await;
    // "Next pending" moves on.
    let next = next.as_str().unwrap().to_owned();
    assert_ne!(next, review);
    browser.click("#next-pending").await;
    browser.wait_for_url(&next).await;

    // A release from the page, with the missing view of prd002 allowed by name.
    accept_all(&client, &service, "model_views").await;
    let release = |version: &'static str| {
        let browser = &browser;
        let service = &service;
        async move {
            browser.go(&service.url("/releases")).await;
            browser.click("#dataset option[value=\"short\"]").await;
            browser.type_into("#version", version).await;
            browser.type_into("#allow_typed", "view-missing").await;
            browser
                .click("form[action=\"/releases\"] button[type=submit]")
                .await;
            browser
                .wait_for_url(&service.url(&format!("/releases/short-{version}?created=1")))
                .await;
            browser.text("#status").await
        }
    };
    let status = release("1.0.0").await;
    assert!(status.contains("Created short-1.0.0 with"), "{status}");
    let store = Store::open(&service.root, Access::Read).await.unwrap();
    let row = store
        .releases()
        .await
        .unwrap()
        .into_iter()
        .find(|r| r.name == "short-1.0.0")
        .unwrap();
    let manifest: Value = serde_json::from_slice(
        &std::fs::read(store.blobs().path_for(&row.manifest_sha256)).unwrap(),
    )
    .unwrap();
    store.close().await;
    let released = manifest["contributions"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["id"] == id)
        .unwrap_or_else(|| panic!("contribution {id} is released: {manifest}"));
    assert_eq!(released["left_out_files"], json!([photo]), "{released}");
    let paths: Vec<&str> = manifest["short"]["queries"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|q| q["record_id"].as_str())
        .collect();
    assert!(!paths.contains(&photo), "{paths:?}");
    assert!(
        paths.contains(&"v01/sighted/prd001/IMG_0001.jpg"),
        "{paths:?}"
    );

    // Deciding again on the released contribution says that the release keeps it.
    browser.go(&review).await;
    let decide = browser.text("main").await;
    assert!(
        decide.contains("Release short-1.0.0 keeps this contribution as it was"),
        "{decide}"
    );
    browser
        .type_into("#reject-reason", "the stills are of the wrong shelf")
        .await;
    browser
        .click("form:has(#reject-reason) button[type=submit]")
        .await;
    browser.wait_for_url(&format!("{review}/confirm")).await;
    assert!(
        browser
            .text("main")
            .await
            .contains("Release short-1.0.0 keeps this contribution as it was"),
    );
    browser
        .click("form[action$=\"/decide\"] button[type=submit]")
        .await;
    browser.wait_for_url(&format!("{review}?decided=1")).await;
    let status = browser.text("#status").await;
    assert!(
        status.contains("rejected by mia") && status.contains("short-1.0.0 keeps"),
        "{status}"
    );

    // The next release follows the decision; its page links the diff to its parent.
    let status = release("1.1.0").await;
    assert!(status.contains("Created short-1.1.0 with"), "{status}");
    browser
        .click("a[href=\"/releases/short-1.0.0/diff/short-1.1.0\"]")
        .await;
    browser
        .wait_for_url(&service.url("/releases/short-1.0.0/diff/short-1.1.0"))
        .await;
    let diff = browser.text("main").await;
    assert!(
        diff.contains("IMG_0001.jpg"),
        "the rejected stills left: {diff}"
    );
    let diff_shot = browser.screenshot("workbench-diff").await;

    // A token on /people, shown once.
    browser.go(&service.url("/people")).await;
    browser.type_into("#name", "v42").await;
    browser.click("#role option[value=\"volunteer\"]").await;
    browser
        .click("form[action=\"/people/tokens\"] button[type=submit]")
        .await;
    let deadline = Instant::now() + Duration::from_secs(20);
    while browser.find_all("#new-token").await.is_empty() {
        assert!(Instant::now() < deadline, "no token was shown");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let token = browser.text("#new-token").await;
    assert!(token.starts_with(curator_schema::TOKEN_PREFIX), "{token}");
    let me: Value = client
        .get(service.url("/api/v1/me"))
        .bearer_auth(&token)
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(me["name"], "v42", "{me}");

    // At phone size, the same pages fit the screen.
    browser.viewport(390, 844).await;
    for path in [
        "/contributions?volunteer=v01".to_owned(),
        format!("/review/{id}"),
        "/releases/short-1.1.0".to_owned(),
        "/releases/short-1.0.0/diff/short-1.1.0".to_owned(),
        "/people".to_owned(),
        format!("/review/{}", service.journey_contribution),
    ] {
        browser.go(&service.url(&path)).await;
        assert_eq!(browser.overflow_x().await, 0, "{path} is wider than 390 px");
    }
    let journey_phone = browser.screenshot("workbench-journey-phone").await;
    browser.go(&review).await;
    let review_phone = browser.screenshot("workbench-review-phone").await;
    for path in [evidence, confirm, diff_shot, journey_phone, review_phone] {
        assert!(
            std::fs::metadata(&path).unwrap().len() > 1000,
            "{}",
            path.display()
        );
    }
    drop(browser);
    service.stop().await;
}

/// The Tab and Enter keys, as WebDriver names them.
const TAB: &str = "\u{E004}";
const ENTER: &str = "\u{E007}";

/// Signs in at /login with the keyboard alone, landing on `home` (a volunteer's is /me).
async fn sign_in_by_keyboard(browser: &Browser, service: &Service, token: &str, home: &str) {
    browser.go(&service.url("/login")).await;
    browser.tab_to("#token").await;
    browser.press(token).await;
    browser.press(ENTER).await;
    browser.wait_for_url(&service.url(home)).await;
}

/// Accepts contribution `id` on its review page with the keyboard alone: Tab to the accept
/// button, Enter, then Tab to the confirmation's button, Enter.
async fn accept_by_keyboard(browser: &Browser, service: &Service, id: i64) {
    let review = service.url(&format!("/review/{id}"));
    browser.go(&review).await;
    browser.tab_to("#accept-reason").await;
    browser.press("checked by keyboard").await;
    browser
        .tab_to("form:not(:has(#reject-reason)) button[type=submit]")
        .await;
    browser.press(ENTER).await;
    browser.wait_for_url(&format!("{review}/confirm")).await;
    browser
        .tab_to("form[action$=\"/decide\"] button[type=submit]")
        .await;
    browser.press(ENTER).await;
    browser.wait_for_url(&format!("{review}?decided=1")).await;
    let status = browser.text("#status").await;
    assert!(status.contains("accepted by mia"), "{status}");
}

/// Creates release `version` of `dataset` on /releases with the keyboard alone, allowing the
/// codes `allow` names.
async fn release_by_keyboard(
    browser: &Browser,
    service: &Service,
    dataset: &str,
    version: &str,
    allow: &str,
) -> String {
    browser.go(&service.url("/releases")).await;
    browser.tab_to("#dataset").await;
    // A select takes the first letters of the option it is to show.
    browser.press(dataset).await;
    assert_eq!(browser.property("#dataset", "value").await, dataset);
    browser.tab_to("#version").await;
    browser.press(version).await;
    if !allow.is_empty() {
        browser.tab_to("#allow_typed").await;
        browser.press(allow).await;
    }
    browser
        .tab_to("form[action=\"/releases\"] button[type=submit]")
        .await;
    browser.press(ENTER).await;
    browser
        .wait_for_url(&service.url(&format!("/releases/{dataset}-{version}?created=1")))
        .await;
    browser.text("#status").await
}

/// The maintainer decides and releases with the keyboard alone, and a volunteer's withdrawal
/// (with the keyboard too) reaches the next release: it leaves their stills out, the diff
/// lists them as withdrawn, and the earlier release's page names them.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn decisions_releases_and_a_withdrawal_with_the_keyboard_alone() {
    if !browser_installed() {
        return;
    }
    let service = Service::start().await;
    let client = client();
    let v02 = contribution_of(&client, &service, "queries", "v02").await;
    // The studio's model views are accepted over the API: they are not what this is about.
    accept_all(&client, &service, "model_views").await;
    let created: Value = client
        .post(service.url("/api/v1/tokens"))
        .bearer_auth(&service.maintainer)
        .json(&json!({"name": "v01", "role": "volunteer"}))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let v01 = created["token"].as_str().unwrap().to_owned();

    let maintainer = Browser::start().await;
    sign_in_by_keyboard(&maintainer, &service, &service.maintainer, "/").await;
    for id in [
        service.journey_contribution,
        service.queries_contribution,
        v02,
    ] {
        accept_by_keyboard(&maintainer, &service, id).await;
    }
    let status = release_by_keyboard(&maintainer, &service, "rsm", "1.0.0", "").await;
    assert!(status.contains("Created rsm-1.0.0 with"), "{status}");
    let page = maintainer.text("main").await;
    assert!(
        page.contains("rsm-consent-v2"),
        "the consent form's version: {page}"
    );
    let status = release_by_keyboard(&maintainer, &service, "short", "1.0.0", "view-missing").await;
    assert!(status.contains("Created short-1.0.0 with"), "{status}");
    let first: Value = client
        .get(service.url("/api/v1/releases/short-1.0.0"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();

    // v01 withdraws, in two steps, by keyboard.
    let volunteer = Browser::start().await;
    sign_in_by_keyboard(&volunteer, &service, &v01, "/me").await;
    volunteer.tab_to("a[href=\"/me/withdraw\"]").await;
    volunteer.press(ENTER).await;
    volunteer.wait_for_url(&service.url("/me/withdraw")).await;
    volunteer.tab_to("#understood").await;
    volunteer.press(" ").await;
    assert_eq!(volunteer.property("#understood", "checked").await, true);
    volunteer.tab_to("#reason").await;
    volunteer.press("moving away").await;
    volunteer
        .tab_to("form[action=\"/me/withdraw\"] button[type=submit]")
        .await;
    volunteer.press(ENTER).await;
    volunteer
        .wait_for_title("Confirm the withdrawal · curator")
        .await;
    volunteer
        .tab_to("form[action=\"/me/withdraw\"] button[type=submit]")
        .await;
    volunteer.press(ENTER).await;
    volunteer
        .wait_for_title("Consent withdrawn · curator")
        .await;
    let withdrawn = volunteer.screenshot("keyboard-withdrawn").await;

    // The next release leaves v01's stills out; the diff says why; the first release's page
    // names what is withdrawn from it.
    let status = release_by_keyboard(&maintainer, &service, "short", "1.1.0", "view-missing").await;
    assert!(status.contains("Created short-1.1.0"), "{status}");
    let next: Value = client
        .get(service.url("/api/v1/releases/short-1.1.0"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let records = |r: &Value| {
        r["release"]["records"]
            .as_u64()
            .unwrap_or_else(|| panic!("{r}"))
    };
    assert!(records(&next) < records(&first), "{first} then {next}");
    let first: Value = client
        .get(service.url("/api/v1/releases/short-1.0.0"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert!(
        first["withdrawn"].to_string().contains("v01"),
        "the first release names what is withdrawn from it: {first}"
    );
    maintainer
        .go(&service.url("/releases/short-1.0.0/diff/short-1.1.0"))
        .await;
    let diff = maintainer.text("main").await;
    assert!(diff.contains("withdrawn") && diff.contains("v01"), "{diff}");
    maintainer.go(&service.url("/releases/short-1.0.0")).await;
    let page = maintainer.text("main").await;
    assert!(page.contains("withdrawn") && page.contains("v01"), "{page}");
    let diff_shot = maintainer.screenshot("keyboard-release").await;
    for path in [withdrawn, diff_shot] {
        assert!(
            std::fs::metadata(&path).unwrap().len() > 1000,
            "{}",
            path.display()
        );
    }
    drop(volunteer);
    drop(maintainer);
    drop(client);
    service.stop().await;
}

// --- Contributing from the pages -------------------------------------------------------------

/// Real phone photos (see `tests/fixtures/third-party/SOURCES.md`).
const PHONE_STILLS: [&str; 3] = [
    "drewnoakes-metadata-extractor-images/jpg/HTC_Desire.jpg",
    "drewnoakes-metadata-extractor-images/jpg/Samsung_GT-I9000_Galaxy_S.jpg",
    "drewnoakes-metadata-extractor-images/jpg/Nokia_3110c.jpg",
];
/// A real phone video: an iPhone 6 MOV, 4 s.
const PHONE_VIDEO: &str = "drewnoakes-metadata-extractor-images/mov/with-gps.mov";
/// A real phone's HEIC still (Xiaomi, with GPS; see `tests/fixtures/third-party/SOURCES.md`).
const PHONE_HEIC: &str = "bigcat88-pillow_heif/tests/images/heif_special/xiaomi.heic";

fn third_party(path: &str) -> PathBuf {
    // Canonical: chromedriver takes only canonical paths for a file input.
    repo()
        .join("tests/fixtures/third-party")
        .join(path)
        .canonicalize()
        .unwrap()
}

/// One part of a `multipart/form-data` body: a field, or a file with its name.
enum Part<'a> {
    Field(&'a str, &'a str),
    File(&'a str, &'a str, &'a [u8]),
}

/// A `multipart/form-data` body, as a browser's plain form sends it, and its content type.
fn multipart(parts: &[Part<'_>]) -> (String, Vec<u8>) {
    let boundary = "----curator-test-boundary-7d1f";
    let mut body = Vec::new();
    for part in parts {
        body.extend_from_slice(format!("--{boundary}\r\n").as_bytes());
        match part {
            Part::Field(name, value) => {
                body.extend_from_slice(
                    format!("Content-Disposition: form-data; name=\"{name}\"\r\n\r\n{value}\r\n")
                        .as_bytes(),
                );
            }
            Part::File(name, filename, bytes) => {
                body.extend_from_slice(
                    format!(
                        "Content-Disposition: form-data; name=\"{name}\"; filename=\"{filename}\"\r\n\
                         Content-Type: application/octet-stream\r\n\r\n"
                    )
                    .as_bytes(),
                );
                body.extend_from_slice(bytes);
                body.extend_from_slice(b"\r\n");
            }
        }
    }
    body.extend_from_slice(format!("--{boundary}--\r\n").as_bytes());
    (format!("multipart/form-data; boundary={boundary}"), body)
}

/// Sends a plain upload form to `path` as the session `session_id`, from `origin`.
async fn send_form(
    client: &reqwest::Client,
    base: &str,
    path: &str,
    session_id: &str,
    origin: &str,
    parts: &[Part<'_>],
) -> (StatusCode, String) {
    let (content_type, body) = multipart(parts);
    let response = client
        .post(format!("{base}{path}"))
        .header(CONTENT_TYPE, content_type)
        .header(COOKIE, session(session_id))
        .header(ORIGIN, origin)
        .body(body)
        .send()
        .await
        .unwrap();
    let status = response.status();
    (status, response.text().await.unwrap())
}

fn sha256_hex(bytes: &[u8]) -> String {
    curator_schema::Sha256::of_bytes(bytes).to_hex()
}

/// Every file under the store's blobs folder hashes to its name; gives how many there are.
fn blobs_hash_to_their_names(root: &Path) -> usize {
    let mut count = 0;
    let mut folders = vec![root.join("blobs")];
    while let Some(folder) = folders.pop() {
        for entry in std::fs::read_dir(&folder).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                if path.file_name().is_some_and(|n| n != "tmp" && n != ".tmp") {
                    folders.push(path);
                }
                continue;
            }
            let name = format!(
                "{}{}",
                path.parent()
                    .unwrap()
                    .file_name()
                    .unwrap()
                    .to_string_lossy(),
                path.file_name().unwrap().to_string_lossy()
            );
            if name.len() != 64 {
                continue;
            }
            let bytes = std::fs::read(&path).unwrap();
            assert_eq!(
                sha256_hex(&bytes),
                name,
                "{} hashes to its name",
                path.display()
            );
            count += 1;
        }
    }
    count
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn contributing_from_the_pages_over_http() {
    let service = Service::start().await;
    let http = client();
    let base = service.base.clone();
    let v99 = sign_in(&http, &base, &service.stranger).await;
    let v07 = sign_in(&http, &base, &service.volunteer).await;

    // The page: a form that works without scripts, the camera offered, scripts only our own.
    let response = get(&http, &service.url("/contribute"), Some(&v99)).await;
    assert_eq!(response.status(), StatusCode::OK);
    let csp = response.headers()["content-security-policy"]
        .to_str()
        .unwrap()
        .to_owned();
    let scripts = csp
        .split(';')
        .map(str::trim)
        .find(|d| d.starts_with("script-src"))
        .unwrap_or_default();
    assert_eq!(scripts, "script-src 'self'", "{csp}");
    let html = response.text().await.unwrap();
    check_accessible(&html, "/contribute");
    assert!(html.contains(r#"accept="image/*,video/*"#), "{html}");
    assert!(html.contains(r#"enctype="multipart/form-data""#));
    assert!(html.contains(r#"action="/contribute/queries""#));
    assert!(html.contains(r#"<script src="/assets/tus-js-client-4.3.1/tus.min.js">"#));
    assert!(!html.contains("<script>"), "no inline script");
    assert!(html.contains("/thumbs/"), "products show their front view");
    assert!(
        !html.contains("Model views"),
        "model views are a maintainer's"
    );

    // The vendored client is the pinned file, cached for good.
    let tus = http
        .get(service.url("/assets/tus-js-client-4.3.1/tus.min.js"))
        .send()
        .await
        .unwrap();
    assert_eq!(tus.status(), StatusCode::OK);
    assert!(
        tus.headers()["cache-control"]
            .to_str()
            .unwrap()
            .contains("immutable")
    );
    assert!(
        tus.headers()[CONTENT_TYPE]
            .to_str()
            .unwrap()
            .starts_with("text/javascript")
    );
    let tus = tus.bytes().await.unwrap();
    assert_eq!(
        sha256_hex(&tus),
        "8cbb1b63fccc3bba0ae73ad1deb160ce046c3750851d0c3e94921ae3ef070eb8"
    );

    // A plain form: a real phone photo and a file that is no photo.
    let photo = std::fs::read(third_party(PHONE_STILLS[0])).unwrap();
    let photo_sha = sha256_hex(&photo);
    let parts = [
        Part::Field("product", "prd002"),
        Part::Field("condition", "sighted"),
        Part::Field("phone_make", "HTC"),
        Part::Field("phone_model", "Desire"),
        Part::File("files", "HTC_Desire.jpg", &photo),
        Part::File("files", "notes.txt", b"not a picture\n"),
    ];
    let (status, page) = send_form(&http, &base, "/contribute/queries", &v99, &base, &parts).await;
    assert_eq!(status, StatusCode::OK, "{page}");
    assert!(page.contains("Your files were sent"), "{page}");
    check_accessible(&page, "the answer to the form");
    let blob = service.root.join(format!(
        "blobs/sha256/{}/{}",
        &photo_sha[..2],
        &photo_sha[2..]
    ));
    assert!(blob.is_file(), "the photo is stored as a blob");
    let blobs_before = blobs_hash_to_their_names(&service.root);

    // The same files from a second tab: stored once, the second time a duplicate.
    let (status, page) = send_form(&http, &base, "/contribute/queries", &v99, &base, &parts).await;
    assert_eq!(status, StatusCode::OK, "{page}");
    assert!(page.contains("a duplicate"), "{page}");
    assert_eq!(blobs_hash_to_their_names(&service.root), blobs_before);

    // From another site: refused, nothing kept.
    let (status, _) = send_form(
        &http,
        &base,
        "/contribute/queries",
        &v99,
        "https://evil.example",
        &parts,
    )
    .await;
    assert_eq!(status, StatusCode::FORBIDDEN);

    // The page's missing-contents check, with the session.
    let answer: Value = http
        .post(service.url("/contribute/missing"))
        .header(COOKIE, session(&v99))
        .header(ORIGIN, &base)
        .json(&json!({"sha256": [photo_sha, sha256_hex(b"never sent")]}))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let missing = answer["missing"].as_array().unwrap();
    assert_eq!(missing.len(), 1, "{answer}");
    assert_eq!(missing[0]["sha256"], sha256_hex(b"never sent"));

    // tus for the page: the session, from this site only; the API still wants a token.
    let create = |path: &str, origin: &str| {
        http.post(service.url(path))
            .header(COOKIE, session(&v99))
            .header(ORIGIN, origin.to_owned())
            .header("tus-resumable", "1.0.0")
            .header("upload-length", "5")
            .send()
    };
    let created = create("/contribute/uploads", &base).await.unwrap();
    assert_eq!(created.status(), StatusCode::CREATED);
    let location = created.headers()[LOCATION].to_str().unwrap().to_owned();
    assert!(location.starts_with("/contribute/uploads/"), "{location}");
    let head = http
        .head(service.url(&location))
        .header(COOKIE, session(&v99))
        .header("tus-resumable", "1.0.0")
        .send()
        .await
        .unwrap();
    assert_eq!(head.status(), StatusCode::OK);
    assert_eq!(head.headers()["upload-offset"], "0");
    let other = http
        .head(service.url(&location))
        .header(COOKIE, session(&v07))
        .header("tus-resumable", "1.0.0")
        .send()
        .await
        .unwrap();
    assert_eq!(
        other.status(),
        StatusCode::NOT_FOUND,
        "another volunteer's upload"
    );
    assert_eq!(
        create("/contribute/uploads", "https://evil.example")
            .await
            .unwrap()
            .status(),
        StatusCode::FORBIDDEN
    );
    assert_eq!(
        create("/api/v1/uploads", &base).await.unwrap().status(),
        StatusCode::FORBIDDEN
    );

    // Model views are a maintainer's: the form is theirs, a volunteer's is refused.
    let maintainer = sign_in(&http, &base, &service.maintainer).await;
    let their_page = page_text(&http, &service.url("/contribute"), &maintainer).await;
    assert!(
        their_page.contains("Model views") && their_page.contains(r#"action="/contribute/models""#)
    );
    let view_name = {
        let store = Store::open(&service.root, Access::Read).await.unwrap();
        let view = store
            .list_assets(0, 1000)
            .await
            .unwrap()
            .into_iter()
            .find(|a| a.sha256.to_hex() == service.view_sha)
            .unwrap();
        store.close().await;
        view.path.rsplit('/').next().unwrap().to_owned()
    };
    let view_parts = [
        Part::Field("product", "prd001"),
        Part::File("files", &view_name, &service.view_bytes),
    ];
    let (status, page) = send_form(
        &http,
        &base,
        "/contribute/models",
        &maintainer,
        &base,
        &view_parts,
    )
    .await;
    assert_eq!(status, StatusCode::OK, "{page}");
    assert!(
        page.contains("a duplicate, not stored again"),
        "the view is stored already: {page}"
    );
    let (status, page) =
        send_form(&http, &base, "/contribute/models", &v99, &base, &view_parts).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{page}");
    assert!(page.contains("only a maintainer submits them"), "{page}");

    // History: v99 sees every file's verdict and the photo's preview; nobody else's.
    let mine = page_text(&http, &service.url("/me"), &v99).await;
    assert!(mine.contains("What became of your files"), "{mine}");
    assert!(
        mine.contains("HTC_Desire.jpg") && mine.contains("stored"),
        "{mine}"
    );
    assert!(mine.contains("notes.txt"), "{mine}");
    assert!(mine.contains("a duplicate, not stored again"), "{mine}");
    assert!(mine.contains("waiting for review"), "{mine}");
    assert!(mine.contains(&format!("/thumbs/{photo_sha}")), "{mine}");
    let thumb = get(
        &http,
        &service.url(&format!("/thumbs/{photo_sha}")),
        Some(&v99),
    )
    .await;
    assert_eq!(thumb.status(), StatusCode::OK);
    assert_eq!(thumb.headers()[CONTENT_TYPE], "image/jpeg");

    // Volunteer v07 sees nothing of v99's: not the preview, not the review, not on /me.
    let theirs = get(
        &http,
        &service.url(&format!("/thumbs/{photo_sha}")),
        Some(&v07),
    )
    .await;
    assert_eq!(theirs.status(), StatusCode::NOT_FOUND);
    let own = page_text(&http, &service.url("/me"), &v07).await;
    assert!(
        !own.contains("HTC_Desire") && !own.contains(&photo_sha),
        "{own}"
    );
    let contributions = {
        let store = Store::open(&service.root, Access::Read).await.unwrap();
        let all = store.contributions(None).await.unwrap();
        store.close().await;
        all
    };
    let v99_queries = contributions
        .iter()
        .find(|c| c.volunteer.as_deref() == Some("v99"))
        .unwrap();
    let review = get(
        &http,
        &service.url(&format!("/review/{}", v99_queries.contribution_id)),
        Some(&v07),
    )
    .await;
    assert!(
        matches!(
            review.status(),
            StatusCode::FORBIDDEN | StatusCode::NOT_FOUND
        ),
        "{}",
        review.status()
    );
    // Nor the sample's v01 stills; the studio's views every signed-in caller may see.
    let sample_still = {
        let store = Store::open(&service.root, Access::Read).await.unwrap();
        let still = store
            .list_assets(0, 1000)
            .await
            .unwrap()
            .into_iter()
            .find(|a| a.role == AssetRole::QueryStill && a.volunteer.as_deref() == Some("v01"))
            .unwrap();
        store.close().await;
        still.sha256.to_hex()
    };
    for (who, sha, expected) in [
        (&v99, sample_still.as_str(), StatusCode::NOT_FOUND),
        (&v07, service.view_sha.as_str(), StatusCode::OK),
    ] {
        let response = get(&http, &service.url(&format!("/thumbs/{sha}")), Some(who)).await;
        assert_eq!(response.status(), expected, "/thumbs/{sha}");
    }
    service.stop().await;
}

/// A service that can be stopped abruptly and started again on the same port and store: its
/// own runtime, dropped at once (every connection cut mid-request, nothing flushed or synced
/// on the way out, as a SIGKILL leaves it) and built anew.
struct Restartable {
    root: PathBuf,
    port: u16,
    config: ServiceConfig,
    runtime: Option<tokio::runtime::Runtime>,
}

impl Restartable {
    fn start(root: &Path, config: ServiceConfig) -> Self {
        let listener = StdListener::bind("127.0.0.1:0").unwrap();
        let port = listener.local_addr().unwrap().port();
        let mut service = Self {
            root: root.to_path_buf(),
            port,
            config,
            runtime: None,
        };
        service.launch(listener);
        service
    }

    fn base(&self) -> String {
        format!("http://127.0.0.1:{}", self.port)
    }

    fn launch(&mut self, listener: StdListener) {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .unwrap();
        let root = self.root.clone();
        let config = self.config.clone();
        listener.set_nonblocking(true).unwrap();
        runtime.spawn(async move {
            // The killed process's lock goes with its runtime; wait for it if need be.
            let deadline = Instant::now() + Duration::from_secs(30);
            let state = loop {
                match AppState::open(&root, config.clone()).await {
                    Ok(state) => break state,
                    Err(error) => {
                        assert!(Instant::now() < deadline, "reopening the store: {error}");
                        tokio::time::sleep(Duration::from_millis(50)).await;
                    }
                }
            };
            let listener = tokio::net::TcpListener::from_std(listener).unwrap();
            curator_service::serve(listener, state, std::future::pending()).await
        });
        self.runtime = Some(runtime);
    }

    /// Stops the service at once: its tasks are dropped where they stand.
    fn kill(&mut self) {
        if let Some(runtime) = self.runtime.take() {
            runtime.shutdown_background();
        }
    }

    /// Starts the service again on the same port and store.
    async fn restart(&mut self) {
        let deadline = Instant::now() + Duration::from_secs(30);
        let listener = loop {
            match StdListener::bind(("127.0.0.1", self.port)) {
                Ok(listener) => break listener,
                Err(error) => {
                    assert!(
                        Instant::now() < deadline,
                        "binding port {} again: {error}",
                        self.port
                    );
                    tokio::time::sleep(Duration::from_millis(50)).await;
                }
            }
        };
        self.launch(listener);
    }
}

impl Drop for Restartable {
    fn drop(&mut self) {
        self.kill();
    }
}

/// A store with the sample's catalogue and model views, a maintainer `mia` (its token given),
/// and a SHORT consent form.
async fn contribution_store(root: &Path) -> String {
    let sample = repo().join("sample");
    let (store, _) = Store::init(root).await.unwrap();
    curator_ingest::ingest_products(&store, &sample.join("short/products.csv"))
        .await
        .unwrap();
    curator_ingest::ingest_tree(
        &store,
        TreeKind::Models,
        &sample.join("short/models"),
        &IngestOptions::default(),
        &NoProgress,
    )
    .await
    .unwrap();
    let (mia, _) = store.create_token("mia", Role::Maintainer).await.unwrap();
    store.close().await;
    mia
}

/// An invitation link to SHORT, made by maintainer `token` with a consent form in place.
async fn invitation(base: &str, token: &str) -> String {
    let api = client();
    let added = api
        .post(format!("{base}/api/v1/consent-forms"))
        .bearer_auth(token)
        .json(&json!({"dataset": "short", "version": "short-consent-v3",
                      "body": "# Taking part\n\nI agree that my photos are published.\n"}))
        .send()
        .await
        .unwrap();
    assert_eq!(added.status(), StatusCode::CREATED);
    let created: Value = api
        .post(format!("{base}/api/v1/invitations"))
        .bearer_auth(token)
        .json(&json!({"dataset": "short", "uses": 3}))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    format!("{base}{}", created["link"].as_str().unwrap())
}

/// The unfinished upload of a file named `filename` in the store's uploads folder: its id and
/// the bytes it holds.
fn upload_named(root: &Path, filename: &str) -> Option<(String, u64)> {
    let uploads = root.join("uploads");
    for entry in std::fs::read_dir(&uploads).ok()? {
        let entry = entry.ok()?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') {
            continue;
        }
        let Ok(info) = std::fs::read(entry.path().join("info.json")) else {
            continue;
        };
        let Ok(info) = serde_json::from_slice::<Value>(&info) else {
            continue;
        };
        if info["filename"] == filename {
            let bytes = std::fs::metadata(entry.path().join("data")).map_or(0, |m| m.len());
            return Some((name, bytes));
        }
    }
    None
}

/// The height and width of the first element matching `css`, CSS pixels.
async fn element_size(browser: &Browser, css: &str) -> (f64, f64) {
    let size = browser
        .execute(&format!(
            "const r = document.querySelector({css:?}).getBoundingClientRect(); return [r.height, r.width];"
        ))
        .await;
    (
        size[0].as_f64().unwrap_or(0.0),
        size[1].as_f64().unwrap_or(0.0),
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn contributing_from_a_phone_in_chromium_survives_a_server_restart() {
    if !browser_installed() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("store");
    let mia = contribution_store(&root).await;
    // Small enough an upload limit that a file can be too large for it.
    let config = ServiceConfig {
        max_upload_bytes: 2 * 1024 * 1024,
        ..Default::default()
    };
    let mut service = Restartable::start(&root, config);
    let base = service.base();
    let link = invitation(&base, &mia).await;
    // Bad files among the good: no picture, too large, cut off half-way.
    let bad = tempfile::tempdir().unwrap();
    let bad_dir = bad.path().canonicalize().unwrap();
    std::fs::write(bad_dir.join("shopping-list.txt"), "beans, tomatoes\n").unwrap();
    let mut big = std::fs::read(third_party(PHONE_STILLS[0])).unwrap();
    big.resize(3 * 1024 * 1024, 0);
    std::fs::write(bad_dir.join("IMG_big.jpg"), &big).unwrap();
    let whole = std::fs::read(third_party(PHONE_STILLS[2])).unwrap();
    std::fs::write(bad_dir.join("IMG_cut.jpg"), &whole[..whole.len() / 3]).unwrap();

    // A new volunteer joins on a phone-sized screen.
    let browser = Browser::start().await;
    browser.viewport(390, 844).await;
    browser.go(&link).await;
    assert_eq!(browser.title().await, "Join SHORT · curator");
    let pseudonym = browser.property("#pseudonym", "value").await;
    let pseudonym = pseudonym.as_str().unwrap().to_owned();
    browser.click("#condition-sighted").await;
    browser.click("#consent").await;
    browser.screenshot("join-390").await;
    browser.click("main form button[type=submit]").await;
    browser.wait_for_url(&format!("{base}/me")).await;

    // Small, slow upload requests, so that the server goes down in the middle of the video.
    browser
        .go(&format!("{base}/contribute?chunk=16384&delay=150"))
        .await;
    assert_eq!(browser.title().await, "Contribute · curator");
    assert_eq!(
        browser.overflow_x().await,
        0,
        "no sideways scrolling at 390 px"
    );
    for css in [
        "#files",
        "form[action=\"/contribute/queries\"] button[type=submit]",
        "ul.products label",
        "#video",
    ] {
        let (height, width) = element_size(&browser, css).await;
        assert!(
            height >= 44.0 && width >= 44.0,
            "{css}: {width}×{height} px"
        );
    }
    browser.click("#product-prd002").await;
    // Three JPEG stills, a HEIC still from a phone (as iPhones save them) and a phone video.
    let files: Vec<PathBuf> = PHONE_STILLS
        .iter()
        .chain([&PHONE_HEIC, &PHONE_VIDEO])
        .map(|p| third_party(p))
        .collect();
    let paths: Vec<String> = files
        .iter()
        .chain(&[
            bad_dir.join("shopping-list.txt"),
            bad_dir.join("IMG_big.jpg"),
            bad_dir.join("IMG_cut.jpg"),
        ])
        .map(|p| p.display().to_string())
        .collect();
    browser.type_into("#files", &paths.join("\n")).await;
    // The phone, read from the first photo's EXIF by the page.
    let deadline = Instant::now() + Duration::from_secs(10);
    while browser.property("#phone_make", "value").await != "HTC" {
        assert!(
            Instant::now() < deadline,
            "the phone's make is filled in from EXIF"
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    browser.screenshot("contribute-390-chosen").await;
    browser
        .click("form[action=\"/contribute/queries\"] button[type=submit]")
        .await;

    // Each file that cannot be sent is named before any upload; the rest go on.
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        let progress = browser.text("#files-progress").await;
        if progress.contains("shopping-list.txt: not a photo or video")
            && progress
                .contains("IMG_big.jpg: too large (3.0 MB; this server takes at most 2.0 MB)")
        {
            break;
        }
        assert!(Instant::now() < deadline, "per-file problems: {progress}");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }

    // The video's upload is under way: the server goes down, then comes back.
    let video_len = std::fs::metadata(&files[4]).unwrap().len();
    let deadline = Instant::now() + Duration::from_secs(120);
    let (video_upload, at_kill) = loop {
        if let Some((id, bytes)) = upload_named(&root, "with-gps.mov")
            && bytes > 0
        {
            assert!(bytes < video_len, "the video was still uploading");
            break (id, bytes);
        }
        assert!(
            Instant::now() < deadline,
            "the video's upload never started"
        );
        tokio::time::sleep(Duration::from_millis(5)).await;
    };
    service.kill();
    browser.screenshot("contribute-390-server-down").await;
    tokio::time::sleep(Duration::from_secs(1)).await;
    service.restart().await;

    // The page goes on from the server's offset with the same upload and sends the form.
    let deadline = Instant::now() + Duration::from_secs(180);
    let mut seen = std::collections::BTreeSet::new();
    while browser.title().await != "Your files were sent · curator" {
        if let Some((id, _)) = upload_named(&root, "with-gps.mov") {
            seen.insert(id);
        }
        assert!(
            Instant::now() < deadline,
            "the page did not finish: {}",
            browser.text("main").await
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert!(
        seen.iter().all(|id| *id == video_upload),
        "the video resumed in its upload {video_upload} (from {at_kill} bytes), not anew: {seen:?}"
    );
    let answer = browser.text("main").await;
    assert!(
        answer.contains("6 files were sent; 5 are stored"),
        "{answer}"
    );
    assert!(
        answer.contains("IMG_cut.jpg\nrejected: truncated JPEG"),
        "the cut file is rejected with the reason: {answer}"
    );
    browser.screenshot("contribute-390-sent").await;

    // Every file's verdict on /me; every blob is what its name says.
    browser.go(&format!("{base}/me")).await;
    let mine = browser.text("main").await;
    for file in [
        "HTC_Desire.jpg",
        "Samsung_GT-I9000_Galaxy_S.jpg",
        "Nokia_3110c.jpg",
        "xiaomi.heic",
        "with-gps.mov",
    ] {
        assert!(mine.contains(file), "{file} on /me: {mine}");
    }
    assert!(mine.contains(&pseudonym), "{mine}");
    assert_eq!(mine.matches("\nstored\n").count(), 5, "{mine}");
    assert!(mine.contains("waiting for review"), "{mine}");
    assert!(mine.contains("rejected: truncated JPEG"), "{mine}");
    let pictures = browser.find_all("ul.sent img").await;
    assert!(
        pictures.len() >= 3,
        "previews of the photos: {}",
        pictures.len()
    );
    assert_eq!(browser.overflow_x().await, 0, "/me at 390 px");
    browser.screenshot("me-390-history").await;
    assert_eq!(
        browser.axe().await,
        Vec::<String>::new(),
        "/me with its history passes axe"
    );
    for file in &files {
        let bytes = std::fs::read(file).unwrap();
        let sha = sha256_hex(&bytes);
        assert!(
            root.join(format!("blobs/sha256/{}/{}", &sha[..2], &sha[2..]))
                .is_file(),
            "{} is stored",
            file.display()
        );
    }
    assert!(blobs_hash_to_their_names(&root) >= 5);

    // The same at desktop size.
    browser.viewport(1366, 900).await;
    browser.go(&format!("{base}/contribute")).await;
    assert_eq!(browser.overflow_x().await, 0);
    browser.screenshot("contribute-1366").await;
    browser.go(&format!("{base}/me")).await;
    browser.screenshot("me-1366-history").await;
    drop(browser);

    // Without JavaScript the same form stores a still as a plain upload.
    let made: Value = client()
        .post(format!("{base}/api/v1/tokens"))
        .bearer_auth(&mia)
        .json(&json!({"name": "v42", "role": "volunteer"}))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let token = made["token"].as_str().unwrap().to_owned();
    let browser = Browser::start_with(&["--blink-settings=scriptEnabled=false"]).await;
    browser.viewport(390, 844).await;
    browser.go(&format!("{base}/login")).await;
    browser.type_into("#token", &token).await;
    browser.click("main form button[type=submit]").await;
    browser.wait_for_title_change("Sign in · curator").await;
    browser.go(&format!("{base}/contribute")).await;
    let scripts = browser.execute("return 1;").await;
    assert_eq!(
        scripts,
        Value::from(1),
        "WebDriver still runs its own script"
    );
    browser.click("#product-prd002").await;
    browser.click("#condition-blindfolded").await;
    let still = third_party("drewnoakes-metadata-extractor-images/jpg/Samsung_SM-J327T1.jpg");
    browser
        .type_into("#files", &still.display().to_string())
        .await;
    browser
        .click("form[action=\"/contribute/queries\"] button[type=submit]")
        .await;
    browser
        .wait_for_title("Your files were sent · curator")
        .await;
    let answer = browser.text("main").await;
    assert!(answer.contains("1 file was sent; 1 is stored"), "{answer}");
    browser
        .screenshot("contribute-390-without-javascript")
        .await;
    let sha = sha256_hex(&std::fs::read(&still).unwrap());
    assert!(
        root.join(format!("blobs/sha256/{}/{}", &sha[..2], &sha[2..]))
            .is_file()
    );
    drop(browser);
    service.kill();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_journey_sent_through_the_form_is_aligned_on_arrival() {
    if Command::new("ffmpeg").arg("-version").output().is_err() {
        assert!(std::env::var_os("CI").is_none(), "CI needs ffmpeg");
        println!("note: ffmpeg is not installed; skipping (apt-get install ffmpeg)");
        return;
    }
    let service = Service::start().await;
    let http = client();
    let base = service.base.clone();
    let v07 = sign_in(&http, &base, &service.volunteer).await;
    let maintainer = sign_in(&http, &base, &service.maintainer).await;
    let folder = tempfile::tempdir().unwrap();
    let spec = curator_testdata::journey::JourneySpec {
        seed: 11,
        corridor: "C2".into(),
        pass: 3,
        corridor_length_m: 14.0,
        volunteer: JOURNEY_VOLUNTEER.into(),
        width: 416,
        height: 234,
        ..Default::default()
    };
    curator_testdata::journey::write_journey_folder(folder.path(), &spec).unwrap();
    curator_testdata::video::frames_folder_to_video(folder.path(), 90_000).unwrap();
    let video = std::fs::read(folder.path().join("video.mp4")).unwrap();
    let wheel = std::fs::read_to_string(folder.path().join("wheel.csv")).unwrap();

    // A wheel log with a bad row: the command line's message, with its line; the video kept.
    let mut lines: Vec<&str> = wheel.lines().collect();
    lines[6] = "not-a-time,3";
    let broken = format!("{}\n", lines.join("\n"));
    let expected =
        curator_ingest::wheel::parse_wheel_log(Path::new("wheel.csv"), broken.as_bytes())
            .unwrap_err()
            .to_string();
    assert!(expected.starts_with("wheel.csv:7"), "{expected}");
    let (status, page) = send_form(
        &http,
        &base,
        "/contribute/journey",
        &v07,
        &base,
        &[
            Part::Field("corridor", "C2"),
            Part::Field("pass", "3"),
            Part::Field("device", "nexus4"),
            Part::Field("notes", "walked slowly"),
            Part::Field("clock_offset_s", ""),
            Part::File("video", "PXL_walk.mp4", &video),
            Part::File("wheel", "wheel.csv", broken.as_bytes()),
        ],
    )
    .await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{page}");
    check_accessible(&page, "the journey form again");
    let shown = expected.replace('"', "&quot;");
    assert!(
        page.contains(&shown) || page.contains(&expected),
        "{expected} in {page}"
    );
    assert!(
        page.contains("PXL_walk.mp4") && page.contains("is kept"),
        "{page}"
    );
    let kept = tags(&page, "input")
        .into_iter()
        .find(|t| attribute(t, "name") == Some("video.upload"))
        .and_then(|t| attribute(t, "value"))
        .expect("the video's upload is kept in the form")
        .to_owned();
    assert!(
        page.contains("walked slowly"),
        "the form keeps what was typed"
    );

    // The corrected log with the video already on the server.
    let (status, page) = send_form(
        &http,
        &base,
        "/contribute/journey",
        &v07,
        &base,
        &[
            Part::Field("corridor", "C2"),
            Part::Field("pass", "3"),
            Part::Field("device", "nexus4"),
            Part::Field("notes", "walked slowly"),
            Part::Field("video.upload", &kept),
            Part::File("wheel", "wheel.csv", wheel.as_bytes()),
        ],
    )
    .await;
    assert_eq!(status, StatusCode::OK, "{page}");
    assert!(page.contains("2 files were sent; 2 are stored"), "{page}");
    assert!(
        !page.contains("journey.toml"),
        "the manifest is the server's own"
    );

    // Aligned on arrival: the maintainer's review shows its plot.
    let store = Store::open(&service.root, Access::Read).await.unwrap();
    let contribution = store
        .contributions(None)
        .await
        .unwrap()
        .into_iter()
        .filter(|c| c.kind == ContributionKind::Journey)
        .max_by_key(|c| c.contribution_id)
        .unwrap();
    let journey_id: i64 = contribution.subject.parse().unwrap();
    assert_ne!(journey_id, service.journey_id);
    let journey = store.journey(journey_id).await.unwrap().unwrap();
    assert_eq!(
        (
            journey.fields.corridor.as_str(),
            journey.fields.pass,
            journey.fields.volunteer.as_str()
        ),
        ("C2", 3, JOURNEY_VOLUNTEER)
    );
    assert!(
        store.alignment(journey_id).await.unwrap().is_some(),
        "aligned on arrival"
    );
    store.close().await;
    let review = page_text(
        &http,
        &service.url(&format!("/review/{}", contribution.contribution_id)),
        &maintainer,
    )
    .await;
    assert!(
        review.contains(&format!("/journeys/{journey_id}/plot.svg")),
        "{review}"
    );
    let mine = page_text(&http, &service.url("/me"), &v07).await;
    assert!(
        mine.contains("PXL_walk.mp4") || mine.contains("video.mp4"),
        "{mine}"
    );
    assert!(mine.contains("wheel.csv"), "{mine}");
    service.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_upload_forms_count_in_the_hourly_submission_limit() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("store");
    let mia = contribution_store(&root).await;
    let config = ServiceConfig {
        max_submissions_per_hour: 1,
        ..Default::default()
    };
    let state = AppState::open(&root, config).await.unwrap();
    let (base, shutdown, server) = serve_on_loopback(state).await;
    let http = client();
    let session_id = sign_in(&http, &base, &mia).await;
    let still = std::fs::read(third_party(PHONE_STILLS[1])).unwrap();
    let parts = [
        Part::Field("product", "prd002"),
        Part::Field("condition", "sighted"),
        Part::File("files", "IMG_1.jpg", &still),
    ];
    let (status, page) = send_form(
        &http,
        &base,
        "/contribute/queries",
        &session_id,
        &base,
        &parts,
    )
    .await;
    assert_eq!(status, StatusCode::OK, "{page}");
    let (status, page) = send_form(
        &http,
        &base,
        "/contribute/queries",
        &session_id,
        &base,
        &parts,
    )
    .await;
    assert_eq!(status, StatusCode::TOO_MANY_REQUESTS, "{page}");
    assert!(page.contains("the most this server takes"), "{page}");
    check_accessible(&page, "the form refused by the hourly limit");
    let _ = shutdown.send(());
    server.await.unwrap().unwrap();
}
