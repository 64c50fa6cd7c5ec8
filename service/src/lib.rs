//! The curation service: volunteers upload files (tus 1.0) and submit contributions, maintainers
//! review them and cut releases, researchers download exports; JSON under `/api/v1/` and
//! server-rendered pages for browsers.
//!
//! The service is the store's writer while it runs (it holds `curator.lock`); it reads through
//! a second, read-only pool so that pages and listings never wait behind an ingest.
//!
//! It is an adapter: its handlers parse a request, call a use case of `curator-ops` (submit,
//! the upload store, export downloads, the review read models) and render the outcome as JSON
//! ([`curator_ops::wire`]) or HTML. It must not run SQL, open blob or upload paths, lay out
//! store files or make a domain decision (who may submit what, what a submission stores).

pub mod api;
pub mod auth;
pub mod config;
pub mod error;
pub mod openapi;
pub mod pages;
pub mod uploads;

use std::future::Future;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use axum::Router;
use axum::extract::{DefaultBodyLimit, State};
use axum::http::{HeaderName, Request, StatusCode};
use axum::response::IntoResponse;
use axum::routing::get;
use curator_ops::curation::Curation;
use curator_ops::uploads::{UploadLimits, Uploads};
use curator_schema::{Store, StoreError};
use tower_http::request_id::{
    MakeRequestId, PropagateRequestIdLayer, RequestId, SetRequestIdLayer,
};
use tower_http::timeout::TimeoutLayer;
use tower_http::trace::TraceLayer;

pub use config::ServiceConfig;
use error::ApiError;

/// The header carrying each request's id, set by the service (or kept from a proxy in front).
pub const REQUEST_ID_HEADER: &str = "x-request-id";

/// What every handler shares: the store as the use cases of `curator-ops` see it, and the
/// service's settings.
#[derive(Debug, Clone)]
pub struct AppState {
    inner: Arc<Inner>,
}

#[derive(Debug)]
struct Inner {
    curation: Curation,
    config: ServiceConfig,
    clock: Clock,
    /// Submissions per token in the last hour (`max_submissions_per_hour`).
    submissions: curator_ops::submission::SubmissionQuota,
    /// Failed invitation codes per client address.
    join_attempts: curator_ops::invitations::JoinAttempts,
    /// The last scheduled check of the stored blobs.
    blob_check: std::sync::Mutex<Option<BlobCheck>>,
}

/// What the last scheduled blob check found, as `/readyz` shows it.
#[derive(Debug, Clone, serde::Serialize)]
struct BlobCheck {
    finished_unix_s: u64,
    hashed: usize,
    missing: usize,
    damaged: usize,
}

/// Invitation codes that did not work, per client address and window, before the join page
/// stops answering that address for a while: enough for a mistyped link or two, far too few
/// to guess a 256-bit code.
const JOIN_FAILURES: usize = 10;
const JOIN_WINDOW: Duration = Duration::from_secs(15 * 60);

/// The address a request's connection came from, put in its extensions by [`serve`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ClientAddress(pub std::net::IpAddr);

/// The wall clock the service reads for sign-in sessions, in nanoseconds since 1970. The
/// system's clock, except in tests that need time to pass without waiting for it.
#[derive(Clone)]
pub struct Clock(Arc<dyn Fn() -> i64 + Send + Sync>);

impl Clock {
    /// The system's clock.
    pub fn system() -> Self {
        Self(Arc::new(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
        }))
    }

    /// A clock that reads `now`.
    pub fn from_fn(now: impl Fn() -> i64 + Send + Sync + 'static) -> Self {
        Self(Arc::new(now))
    }

    pub fn now_unix_ns(&self) -> i64 {
        (self.0)()
    }
}

impl std::fmt::Debug for Clock {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_tuple("Clock").field(&self.now_unix_ns()).finish()
    }
}

impl AppState {
    /// Opens the store at `root` for writing (holding its lock) and for reading.
    pub async fn open(root: &Path, config: ServiceConfig) -> Result<Self, StoreError> {
        Self::open_with_clock(root, config, Clock::system()).await
    }

    /// [`AppState::open`] with another clock than the system's.
    pub async fn open_with_clock(
        root: &Path,
        config: ServiceConfig,
        clock: Clock,
    ) -> Result<Self, StoreError> {
        let limits = UploadLimits {
            max_upload_bytes: config.max_upload_bytes,
            max_concurrent: config.max_concurrent_uploads,
            expiry: Duration::from_secs(config.upload_expiry_hours.saturating_mul(3600)),
            max_pending_uploads: config.max_pending_uploads,
            max_pending_bytes: config.max_pending_bytes,
        };
        let curation = Curation::open(root, limits, |kept| config.short_config(kept)).await?;
        let submissions =
            curator_ops::submission::SubmissionQuota::new(config.max_submissions_per_hour);
        Ok(Self {
            inner: Arc::new(Inner {
                curation,
                config,
                clock,
                submissions,
                join_attempts: curator_ops::invitations::JoinAttempts::new(
                    JOIN_FAILURES,
                    JOIN_WINDOW,
                ),
                blob_check: std::sync::Mutex::new(None),
            }),
        })
    }

    /// Failed invitation codes per client address, for the join page.
    pub fn join_attempts(&self) -> &curator_ops::invitations::JoinAttempts {
        &self.inner.join_attempts
    }

    /// The store, its uploads and locks, for the use cases.
    pub fn curation(&self) -> &Curation {
        &self.inner.curation
    }

    /// The writing store.
    pub fn store(&self) -> &Store {
        self.inner.curation.store()
    }

    /// The read-only pool over the same store.
    pub fn reader(&self) -> &Store {
        self.inner.curation.reader()
    }

    pub fn config(&self) -> &ServiceConfig {
        &self.inner.config
    }

    /// Now, by the service's clock, in nanoseconds since 1970.
    pub fn now_unix_ns(&self) -> i64 {
        self.inner.clock.now_unix_ns()
    }

    /// The submissions-per-hour quota of every token.
    pub fn submission_quota(&self) -> &curator_ops::submission::SubmissionQuota {
        &self.inner.submissions
    }

    pub fn uploads(&self) -> &Arc<Uploads> {
        self.inner.curation.uploads()
    }
}

/// Request ids: a per-process prefix and a counter, short enough to read in a log.
#[derive(Debug, Clone)]
struct Counter {
    prefix: String,
    next: Arc<AtomicU64>,
}

impl MakeRequestId for Counter {
    fn make_request_id<B>(&mut self, _request: &Request<B>) -> Option<RequestId> {
        let n = self.next.fetch_add(1, Ordering::Relaxed);
        format!("{}-{n:06}", self.prefix)
            .parse()
            .ok()
            .map(RequestId::new)
    }
}

/// The whole service as one router.
pub fn app(state: AppState) -> Router {
    let header = HeaderName::from_static(REQUEST_ID_HEADER);
    let started = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    let counter = Counter {
        prefix: format!("{:x}", started.as_secs() & 0xffff_ffff),
        next: Arc::new(AtomicU64::new(1)),
    };
    let timeout = Duration::from_secs(state.config().request_timeout_s.max(1));
    let json_limit = state.config().max_json_bytes;
    // A plain (no JavaScript) upload form sends its files in one request: at most what one
    // upload may be, each file checked against the same limit as it is received.
    let form_limit = usize::try_from(state.config().max_upload_bytes).unwrap_or(usize::MAX);
    Router::new()
        .route("/healthz", get(healthz))
        .route("/readyz", get(readyz))
        .merge(
            api::router()
                .layer(DefaultBodyLimit::max(json_limit))
                .layer(axum::middleware::map_response(errors_as_json)),
        )
        .merge(
            uploads::router()
                .layer(DefaultBodyLimit::disable())
                .layer(axum::middleware::map_response(errors_as_json)),
        )
        .merge(
            uploads::page_router()
                .layer(DefaultBodyLimit::disable())
                .layer(axum::middleware::map_response(errors_as_json)),
        )
        .merge(pages::form_uploads_router().layer(DefaultBodyLimit::max(form_limit)))
        .merge(pages::router().layer(DefaultBodyLimit::max(json_limit)))
        .fallback(not_found)
        .with_state(state)
        .layer(TimeoutLayer::with_status_code(
            StatusCode::REQUEST_TIMEOUT,
            timeout,
        ))
        .layer(axum::middleware::map_response(timeout_as_json))
        .layer(
            TraceLayer::new_for_http().make_span_with(|request: &Request<_>| {
                let id = request
                    .headers()
                    .get(REQUEST_ID_HEADER)
                    .and_then(|v| v.to_str().ok())
                    .unwrap_or("-");
                tracing::info_span!(
                    "request",
                    id = %id,
                    method = %request.method(),
                    path = %request.uri().path()
                )
            }),
        )
        .layer(PropagateRequestIdLayer::new(header.clone()))
        .layer(SetRequestIdLayer::new(header, counter))
        .layer(axum::middleware::map_request(drop_unsafe_request_id))
}

/// The longest request id a client may bring.
const MAX_REQUEST_ID: usize = 64;

/// Whether a client's request id may be kept: letters, digits and `-_.:`, at most 64 of them.
fn safe_request_id(id: &[u8]) -> bool {
    !id.is_empty()
        && id.len() <= MAX_REQUEST_ID
        && id
            .iter()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'-' | b'_' | b'.' | b':'))
}

/// A client's `X-Request-Id` goes into every log line of its request, so one that could forge
/// a line (a line break, quotes) or bloat the log is dropped, and the service's own id is used.
async fn drop_unsafe_request_id(mut request: axum::extract::Request) -> axum::extract::Request {
    let headers = request.headers_mut();
    let ids = headers.get_all(REQUEST_ID_HEADER);
    let keep = ids.iter().count() == 1 && ids.iter().all(|v| safe_request_id(v.as_bytes()));
    if !keep {
        headers.remove(REQUEST_ID_HEADER);
    }
    request
}

/// The timeout layer answers a bare 408; give it the API's error body.
async fn timeout_as_json(response: axum::response::Response) -> axum::response::Response {
    if response.status() == StatusCode::REQUEST_TIMEOUT
        && !response
            .headers()
            .contains_key(axum::http::header::CONTENT_TYPE)
    {
        return ApiError::new(
            StatusCode::REQUEST_TIMEOUT,
            "request-timeout",
            "the request took longer than the server allows (request_timeout_s); an upload resumes from its offset",
        )
        .into_response();
    }
    response
}

/// The API answers every error as `{"error": {"code", "message"}}`; the framework's own
/// refusals (a wrong method, a path parameter that is not UTF-8, a body over the limit, a
/// query given twice) come as plain text or empty, and are rewritten here by their status.
async fn errors_as_json(response: axum::response::Response) -> axum::response::Response {
    let status = response.status();
    let is_json = response
        .headers()
        .get(axum::http::header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.starts_with("application/json"));
    if !(status.is_client_error() || status.is_server_error()) || is_json {
        return response;
    }
    let (code, message) = match status {
        StatusCode::METHOD_NOT_ALLOWED => (
            "method-not-allowed",
            "this address does not take that method (see /api/v1/openapi.json)",
        ),
        StatusCode::PAYLOAD_TOO_LARGE => (
            "body-too-large",
            "the request body is larger than the server takes (max_json_bytes)",
        ),
        StatusCode::UNSUPPORTED_MEDIA_TYPE => (
            "unsupported-media-type",
            "send the body as Content-Type: application/json",
        ),
        StatusCode::REQUEST_TIMEOUT => (
            "request-timeout",
            "the request took longer than the server allows (request_timeout_s); an upload resumes from its offset",
        ),
        StatusCode::PRECONDITION_FAILED => (
            "tus-version",
            "this server speaks tus 1.0.0: send Tus-Resumable: 1.0.0",
        ),
        StatusCode::NOT_FOUND => ("not-found", "no such address"),
        status if status.is_server_error() => ("internal", "the server failed; the log says why"),
        _ => (
            "bad-request",
            "the request's address, query or body could not be read",
        ),
    };
    let mut json = ApiError::new(status, code, message).into_response();
    // Headers the handler set for the client (tus version, Allow) stay.
    for (name, value) in response.headers() {
        if name != axum::http::header::CONTENT_TYPE && name != axum::http::header::CONTENT_LENGTH {
            json.headers_mut().insert(name.clone(), value.clone());
        }
    }
    json
}

/// Unknown addresses: an HTML page for a browser, the JSON error for everyone else.
async fn not_found(headers: axum::http::HeaderMap) -> axum::response::Response {
    let wants_html = headers
        .get(axum::http::header::ACCEPT)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|accept| accept.contains("text/html"));
    if wants_html {
        pages::not_found_page()
    } else {
        ApiError::not_found("not-found", "no such page or endpoint").into_response()
    }
}

/// Liveness: the process answers.
async fn healthz() -> &'static str {
    "ok\n"
}

/// Readiness: the database answers and the uploads folder is writable.
async fn readyz(State(state): State<AppState>) -> axum::response::Response {
    let database = state.reader().schema_version().await.is_ok();
    let uploads = state.uploads().writable();
    let blobs = state
        .inner
        .blob_check
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .clone();
    let blobs_sound = blobs.as_ref().is_none_or(|b| b.missing + b.damaged == 0);
    let status = if database && uploads && blobs_sound {
        StatusCode::OK
    } else {
        StatusCode::SERVICE_UNAVAILABLE
    };
    (
        status,
        axum::Json(serde_json::json!({"database": database, "uploads": uploads, "blobs": blobs})),
    )
        .into_response()
}

/// Hashes every stored blob again every `interval`, keeps the result for `/readyz` and logs
/// what it found: a flipped byte on disk shows up here, not at the next export.
async fn check_blobs_every(state: AppState, interval: Duration) {
    loop {
        tokio::time::sleep(interval).await;
        let root = state.store().root().to_path_buf();
        let request = curator_ops::check::CheckRequest {
            store: &root,
            blobs: true,
            repair: false,
            from: None,
            jobs: 1,
        };
        match curator_ops::check::check(&request, &curator_ops::check::NoProgress).await {
            Ok(report) => {
                let result = BlobCheck {
                    finished_unix_s: std::time::SystemTime::now()
                        .duration_since(std::time::UNIX_EPOCH)
                        .map_or(0, |d| d.as_secs()),
                    hashed: report.hashed,
                    missing: report.missing.len(),
                    damaged: report.damaged.len(),
                };
                if result.missing + result.damaged > 0 {
                    tracing::error!(
                        missing = ?report.missing,
                        damaged = ?report.damaged,
                        "stored blobs are missing or damaged: run `curator check --blobs --repair --from DIR`"
                    );
                } else {
                    tracing::info!(hashed = result.hashed, "stored blobs checked: all sound");
                }
                *state
                    .inner
                    .blob_check
                    .lock()
                    .unwrap_or_else(|e| e.into_inner()) = Some(result);
            }
            Err(error) => tracing::warn!(%error, "the scheduled blob check could not run"),
        }
    }
}

/// Serves `app(state)` on `listener` until `shutdown` completes, then finishes the requests in
/// flight.
pub async fn serve(
    listener: tokio::net::TcpListener,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let expiry = state.clone();
    tokio::spawn(async move {
        loop {
            expiry.uploads().remove_expired();
            tokio::time::sleep(Duration::from_secs(3600)).await;
        }
    });
    let interval = state.config().blob_check_interval_s;
    if interval > 0 {
        tokio::spawn(check_blobs_every(
            state.clone(),
            Duration::from_secs(interval),
        ));
    }
    let limits = ConnectionLimits {
        header_read_timeout: Duration::from_secs(state.config().header_read_timeout_s.max(1)),
        max_connections: state.config().max_connections.max(1),
    };
    serve_connections(listener, app(state), limits, shutdown).await
}

/// What one connection may take of the server.
#[derive(Debug, Clone, Copy)]
struct ConnectionLimits {
    header_read_timeout: Duration,
    max_connections: usize,
}

/// How long connections still open at shutdown get to finish.
const SHUTDOWN_GRACE: Duration = Duration::from_secs(10);

/// The accept loop: each connection served by hyper with a timeout on reading request
/// headers (which also ends a connection idle between requests), at most `max_connections`
/// at once, and a graceful shutdown that lets requests in flight finish.
async fn serve_connections(
    listener: tokio::net::TcpListener,
    app: Router,
    limits: ConnectionLimits,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    use hyper_util::rt::{TokioExecutor, TokioIo, TokioTimer};
    use hyper_util::server::conn::auto::Builder;
    use hyper_util::service::TowerToHyperService;

    let mut builder = Builder::new(TokioExecutor::new());
    builder
        .http1()
        .timer(TokioTimer::new())
        .header_read_timeout(limits.header_read_timeout);
    builder.http2().timer(TokioTimer::new());
    let open = Arc::new(tokio::sync::Semaphore::new(limits.max_connections));
    let graceful = hyper_util::server::graceful::GracefulShutdown::new();
    let mut last_refusal_logged: Option<std::time::Instant> = None;
    tokio::pin!(shutdown);
    loop {
        let accepted = tokio::select! {
            () = &mut shutdown => break,
            accepted = listener.accept() => accepted,
        };
        let (stream, peer) = match accepted {
            Ok(accepted) => accepted,
            Err(error) => {
                // Out of file descriptors, mostly: wait for connections to close.
                tracing::warn!(%error, "cannot accept a connection");
                tokio::time::sleep(Duration::from_millis(100)).await;
                continue;
            }
        };
        let Ok(permit) = Arc::clone(&open).try_acquire_owned() else {
            let now = std::time::Instant::now();
            if last_refusal_logged.is_none_or(|at| now.duration_since(at) > Duration::from_secs(10))
            {
                tracing::warn!(
                    %peer,
                    max_connections = limits.max_connections,
                    "connection limit reached: closing new connections until some end"
                );
                last_refusal_logged = Some(now);
            }
            drop(stream);
            continue;
        };
        let service = tower::ServiceExt::map_request(
            app.clone(),
            move |mut request: Request<hyper::body::Incoming>| {
                request.extensions_mut().insert(ClientAddress(peer.ip()));
                request
            },
        );
        let service = TowerToHyperService::new(service);
        let connection = builder.serve_connection_with_upgrades(TokioIo::new(stream), service);
        let connection = graceful.watch(connection.into_owned());
        tokio::spawn(async move {
            if let Err(error) = connection.await {
                tracing::debug!(%peer, %error, "connection ended with an error");
            }
            drop(permit);
        });
    }
    drop(listener);
    if tokio::time::timeout(SHUTDOWN_GRACE, graceful.shutdown())
        .await
        .is_err()
    {
        tracing::warn!("connections still open after the shutdown grace period were dropped");
    }
    Ok(())
}
