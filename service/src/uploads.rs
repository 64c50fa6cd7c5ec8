//! Resumable uploads over HTTP: the tus 1.0 protocol (core, creation, creation-with-upload,
//! checksum with sha256, termination) at `/api/v1/uploads` for a bearer token, and the same
//! handlers at `/contribute/uploads` for the upload page in a browser (its sign-in session,
//! and only from the service's own pages: the API takes no cookie for a change of state), over
//! the upload store of [`curator_ops::uploads`]. This module reads and writes the protocol's
//! headers and status codes; what is kept, appended, synced and hashed is the store's.

use std::collections::HashMap;

use axum::Router;
use axum::body::Body;
use axum::extract::{FromRequestParts, Path as UrlPath, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::post;
use base64::Engine;
use base64::engine::general_purpose::STANDARD as BASE64;
use curator_ops::uploads::{self as store, ChecksumError, NewUpload, UploadError};
use curator_schema::Sha256;

use crate::AppState;
use crate::auth::Caller;
use crate::error::ApiError;

/// The protocol version spoken.
pub const TUS_VERSION: &str = "1.0.0";
/// The extensions supported.
pub const TUS_EXTENSIONS: &str = "creation,creation-with-upload,checksum,termination";

/// The `expiration` extension, offered when uploads expire (`upload_expiry_hours` > 0).
const TUS_EXPIRATION: &str = "expiration";
/// The one checksum algorithm supported.
pub const TUS_CHECKSUM: &str = "sha256";
/// The route prefix of uploads.
pub const UPLOADS_PATH: &str = "/api/v1/uploads";
const OFFSET_CONTENT_TYPE: &str = "application/offset+octet-stream";
/// tus's status for a checksum that does not match.
const CHECKSUM_MISMATCH: u16 = 460;

/// The answer to a failure of the upload store, in the protocol's words. `busy` is what to say
/// when another request holds the upload, which depends on what was asked.
fn upload_error(error: UploadError, busy: &'static str) -> ApiError {
    use UploadError as E;
    match error {
        E::NotFound { id } => ApiError::not_found(
            "upload-not-found",
            format!("no upload {id} of yours on this server (it may have expired or been removed)"),
        ),
        E::Removed { .. } => ApiError::not_found("upload-not-found", "the upload was removed"),
        E::TooMany { limit } => ApiError::new(
            StatusCode::TOO_MANY_REQUESTS,
            "too-many-uploads",
            format!(
                "this token already has {limit} uploads in progress, the server's limit (max_concurrent_uploads); wait for one to finish"
            ),
        ),
        E::Quota { .. } => ApiError::new(
            StatusCode::TOO_MANY_REQUESTS,
            "upload-quota",
            format!(
                "{error}; submit the finished uploads as a contribution, or remove unfinished \
                 ones, first (max_pending_uploads, max_pending_bytes)"
            ),
        ),
        E::TooLarge { length, limit } => ApiError::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            "upload-too-large",
            format!(
                "the file is {length} bytes; this server takes uploads of at most {limit} bytes (max_upload_bytes)"
            ),
        ),
        E::Busy { .. } => ApiError::new(StatusCode::LOCKED, "upload-busy", busy),
        E::Complete { .. } => {
            ApiError::conflict("upload-complete", "this upload is already complete")
        }
        E::Checksum(ChecksumError::Algorithm(algorithm)) => ApiError::bad_request(
            "checksum-algorithm",
            format!("Upload-Checksum algorithm {algorithm:?} is not supported; use sha256"),
        ),
        E::Checksum(ChecksumError::Format) => ApiError::bad_request(
            "checksum-format",
            "Upload-Checksum: expected `sha256 <base64 of the 32-byte digest>`",
        ),
        E::OffsetMismatch { claimed, start } => ApiError::conflict(
            "offset-mismatch",
            format!(
                "Upload-Offset is {claimed} but the server has {start} bytes of this upload; continue from {start}"
            ),
        ),
        E::BeyondLength { length } => ApiError::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            "beyond-upload-length",
            format!("this PATCH goes past the declared Upload-Length of {length} bytes"),
        ),
        E::ChunkMismatch { written, start } => checksum_mismatch(format!(
            "the {written} bytes of this PATCH do not have the SHA-256 given in Upload-Checksum; they were dropped, send them again from offset {start}"
        )),
        E::ContentMismatch { found, declared } => checksum_mismatch(format!(
            "the uploaded content has SHA-256 {found}, not the {declared} declared in Upload-Metadata; the upload was removed, start it again"
        )),
        E::BodyIncomplete => ApiError::bad_request(
            "body-incomplete",
            "the request body ended before it was complete",
        ),
        error @ E::Io { .. } => ApiError::internal(error),
    }
}

/// What a PATCH is told when another PATCH holds the upload.
const PATCH_BUSY: &str =
    "another PATCH to this upload is still in progress; ask for the offset (HEAD) and try again";

fn checksum_mismatch(message: String) -> ApiError {
    ApiError::new(
        StatusCode::from_u16(CHECKSUM_MISMATCH).expect("460 is a valid status"),
        "checksum-mismatch",
        message,
    )
}

/// The route prefix of the upload page's uploads (session cookie, same origin only).
pub const PAGE_UPLOADS_PATH: &str = "/contribute/uploads";

/// Who owns the uploads a request makes, and where those uploads live.
pub trait Uploader: FromRequestParts<AppState> + Send + Sync + 'static {
    /// The route prefix of this caller's uploads (their `Location`s start with it).
    const PATH: &'static str;
    /// The name the uploads are kept under.
    fn owner(&self) -> &str;
}

impl Uploader for Caller {
    const PATH: &'static str = UPLOADS_PATH;
    fn owner(&self) -> &str {
        self.name()
    }
}

/// The upload page's caller: signed in by session (or bearer token), and sending from the
/// service's own pages when the request changes anything (`Origin` names this host, the
/// browser does not flag it as cross-site).
#[derive(Debug, Clone)]
pub struct PageUploader(pub curator_schema::TokenInfo);

impl FromRequestParts<AppState> for PageUploader {
    type Rejection = Response;

    async fn from_request_parts(
        parts: &mut axum::http::request::Parts,
        state: &AppState,
    ) -> Result<Self, Response> {
        let reads = matches!(
            parts.method,
            axum::http::Method::HEAD | axum::http::Method::GET | axum::http::Method::OPTIONS
        );
        if !reads && !crate::pages::from_this_site(parts) {
            return Err(tus_error(ApiError::forbidden(
                "uploads here are taken only from this service's own upload page",
            )));
        }
        match crate::auth::identify(&parts.headers, state).await {
            Ok(Some(info)) => Ok(Self(info)),
            Ok(None) => Err(tus_error(ApiError::new(
                StatusCode::UNAUTHORIZED,
                "invalid-session",
                "the sign-in session has ended: sign in again, then choose the files again",
            ))),
            Err(error) => Err(tus_error(ApiError::internal(error))),
        }
    }
}

impl Uploader for PageUploader {
    const PATH: &'static str = PAGE_UPLOADS_PATH;
    fn owner(&self) -> &str {
        &self.0.name
    }
}

/// The routes of `/api/v1/uploads`.
pub fn router() -> Router<AppState> {
    router_for::<Caller>()
}

/// The routes of `/contribute/uploads`, for the upload page.
pub fn page_router() -> Router<AppState> {
    router_for::<PageUploader>()
}

fn router_for<U: Uploader>() -> Router<AppState> {
    Router::new()
        .route(U::PATH, post(create::<U>).options(options))
        .route(
            &format!("{}/{{id}}", U::PATH),
            axum::routing::head(head::<U>)
                .patch(patch::<U>)
                .delete(terminate::<U>)
                .options(options),
        )
}

fn tus_headers(headers: &mut HeaderMap) {
    headers.insert("tus-resumable", HeaderValue::from_static(TUS_VERSION));
    headers.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
}

/// A tus answer: the status, the protocol headers and any others.
fn tus_response(status: StatusCode, extra: &[(&'static str, String)]) -> Response {
    let mut response = status.into_response();
    let headers = response.headers_mut();
    tus_headers(headers);
    for (name, value) in extra {
        if let Ok(value) = HeaderValue::from_str(value) {
            headers.insert(*name, value);
        }
    }
    response
}

/// `Upload-Expires` (an HTTP date) for upload `id`, when uploads expire.
fn expires_header(uploads: &store::Uploads, id: &str) -> Option<(&'static str, String)> {
    let at = jiff::Timestamp::try_from(uploads.expires(id)?).ok()?;
    let date = jiff::fmt::rfc2822::DateTimePrinter::new()
        .timestamp_to_rfc9110_string(&at)
        .ok()?;
    Some(("upload-expires", date))
}

/// tus errors carry the protocol header too.
fn tus_error(error: ApiError) -> Response {
    let mut response = error.into_response();
    tus_headers(response.headers_mut());
    response
}

fn header_text<'a>(headers: &'a HeaderMap, name: &str) -> Option<&'a str> {
    headers.get(name).and_then(|v| v.to_str().ok())
}

fn check_version(headers: &HeaderMap) -> Result<(), Response> {
    match header_text(headers, "tus-resumable") {
        Some(TUS_VERSION) => Ok(()),
        other => {
            let mut response = ApiError::new(
                StatusCode::PRECONDITION_FAILED,
                "tus-version",
                format!(
                    "this server speaks tus {TUS_VERSION}: send `Tus-Resumable: {TUS_VERSION}` (got {})",
                    other.map_or("none".to_string(), |v| format!("{v:?}"))
                ),
            )
            .into_response();
            tus_headers(response.headers_mut());
            response
                .headers_mut()
                .insert("tus-version", HeaderValue::from_static(TUS_VERSION));
            Err(response)
        }
    }
}

/// `OPTIONS`: what this server supports.
async fn options(State(state): State<AppState>) -> Response {
    let extensions = if state.uploads().expire() {
        format!("{TUS_EXTENSIONS},{TUS_EXPIRATION}")
    } else {
        TUS_EXTENSIONS.to_string()
    };
    tus_response(
        StatusCode::NO_CONTENT,
        &[
            ("tus-version", TUS_VERSION.to_string()),
            ("tus-extension", extensions),
            (
                "tus-max-size",
                state.uploads().max_upload_bytes().to_string(),
            ),
            ("tus-checksum-algorithm", TUS_CHECKSUM.to_string()),
        ],
    )
}

/// The longest `Upload-Metadata` taken, bytes: a file name and a hash need a few hundred.
const MAX_METADATA_BYTES: usize = 4096;

/// `Upload-Metadata`: comma-separated `key base64value` pairs.
#[doc(hidden)]
pub fn parse_metadata(text: &str) -> Result<HashMap<String, String>, ApiError> {
    let bad =
        |why: String| ApiError::bad_request("invalid-metadata", format!("Upload-Metadata: {why}"));
    if text.len() > MAX_METADATA_BYTES {
        return Err(bad(format!(
            "{} bytes; at most {MAX_METADATA_BYTES} are taken (a file name and its SHA-256)",
            text.len()
        )));
    }
    let mut out = HashMap::new();
    for pair in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (key, value) = pair.split_once(' ').unwrap_or((pair, ""));
        let decoded = BASE64
            .decode(value.trim())
            .map_err(|_| bad(format!("the value of {key:?} is not base64")))?;
        let decoded = String::from_utf8(decoded)
            .map_err(|_| bad(format!("the value of {key:?} is not UTF-8 text")))?;
        if out.insert(key.to_string(), decoded).is_some() {
            return Err(bad(format!("{key:?} appears twice")));
        }
    }
    Ok(out)
}

/// `Upload-Length` at creation: the size of the whole file, a whole number of bytes.
#[doc(hidden)]
pub fn parse_upload_length(headers: &HeaderMap) -> Result<u64, ApiError> {
    header_text(headers, "upload-length")
        .ok_or_else(|| {
            ApiError::bad_request(
                "upload-length",
                "send Upload-Length: the size of the file in bytes",
            )
        })?
        .trim()
        .parse()
        .map_err(|_| {
            ApiError::bad_request(
                "upload-length",
                "Upload-Length must be a whole number of bytes",
            )
        })
}

/// The `sha256` the client declared in `Upload-Metadata`, when it did.
#[doc(hidden)]
pub fn declared_sha256(metadata: &HashMap<String, String>) -> Result<Option<Sha256>, ApiError> {
    metadata
        .get("sha256")
        .map(|text| {
            text.trim().parse::<Sha256>().map_err(|_| {
                ApiError::bad_request(
                    "invalid-sha256",
                    "Upload-Metadata sha256 must be the 64-character hex SHA-256 of the whole file",
                )
            })
        })
        .transpose()
}

/// `Upload-Offset` of a PATCH: where its bytes start.
#[doc(hidden)]
pub fn parse_upload_offset(headers: &HeaderMap) -> Result<u64, ApiError> {
    header_text(headers, "upload-offset")
        .and_then(|v| v.trim().parse().ok())
        .ok_or_else(|| {
            ApiError::bad_request(
                "upload-offset",
                "send Upload-Offset: the offset this PATCH's bytes start at",
            )
        })
}

/// `POST /api/v1/uploads`: creates an upload, with its first bytes when a body is sent.
async fn create<U: Uploader>(
    State(state): State<AppState>,
    caller: U,
    headers: HeaderMap,
    body: Body,
) -> Response {
    if let Err(response) = check_version(&headers) {
        return response;
    }
    match create_inner(&state, &caller, &headers, body).await {
        Ok(response) => response,
        Err(error) => tus_error(error),
    }
}

async fn create_inner<U: Uploader>(
    state: &AppState,
    caller: &U,
    headers: &HeaderMap,
    body: Body,
) -> Result<Response, ApiError> {
    let uploads = state.uploads();
    let refused = |error| upload_error(error, PATCH_BUSY);
    if headers.contains_key("upload-defer-length") {
        return Err(ApiError::bad_request(
            "defer-length-unsupported",
            "this server needs Upload-Length at creation (creation-defer-length is not supported)",
        ));
    }
    let length = parse_upload_length(headers)?;
    uploads.check_length(length).map_err(refused)?;
    let metadata = match header_text(headers, "upload-metadata") {
        Some(text) => parse_metadata(text)?,
        None => HashMap::new(),
    };
    let declared = declared_sha256(&metadata)?;
    let new = NewUpload {
        owner: caller.owner().to_string(),
        length,
        filename: metadata.get("filename").cloned(),
        declared,
    };
    let with_body =
        header_text(headers, header::CONTENT_TYPE.as_str()) == Some(OFFSET_CONTENT_TYPE);
    let slot = if with_body {
        Some(uploads.take_slot(caller.owner()).map_err(refused)?)
    } else {
        None
    };
    let id = store::create(uploads, new).await.map_err(refused)?;
    tracing::info!(upload = %id, owner = caller.owner(), length, "upload created");
    let location = format!("{}/{id}", U::PATH);
    let mut offset = 0;
    if with_body {
        let entry = uploads.entry(caller.owner(), &id).map_err(refused)?;
        let busy = entry.hold().await;
        let appended = store::append(
            uploads,
            &entry,
            0,
            parse_checksum(headers),
            body.into_data_stream(),
        )
        .await;
        drop(busy);
        drop(slot);
        offset = match appended {
            Ok(offset) => offset,
            Err(error) => {
                // The refusal carries no Location, so the client could never resume or
                // remove this upload: it goes now instead of waiting for its expiry.
                uploads.remove(&id);
                return Err(refused(error));
            }
        };
    } else if length == 0 {
        uploads.finish(&id).map_err(refused)?;
    }
    let mut extra = vec![
        ("location", location),
        ("upload-offset", offset.to_string()),
    ];
    extra.extend(expires_header(uploads, &id));
    Ok(tus_response(StatusCode::CREATED, &extra))
}

/// `HEAD /api/v1/uploads/{id}`: the durable offset.
async fn head<U: Uploader>(
    State(state): State<AppState>,
    caller: U,
    UrlPath(id): UrlPath<String>,
    headers: HeaderMap,
) -> Response {
    if let Err(response) = check_version(&headers) {
        return response;
    }
    let uploads = state.uploads();
    let entry = match uploads.entry(caller.owner(), &id) {
        Ok(entry) => entry,
        Err(error) => return tus_response(upload_error(error, PATCH_BUSY).status, &[]),
    };
    // The synced offset, not the file's length: an append still in progress may have written
    // bytes it has not synced, and a client resuming from them could lose them to a crash.
    let offset = entry.synced_offset();
    let mut extra = vec![
        ("upload-offset", offset.to_string()),
        ("upload-length", entry.length().to_string()),
    ];
    if let Some(sha) = entry.complete() {
        extra.push(("upload-sha256", sha.to_hex()));
    }
    extra.extend(expires_header(uploads, &id));
    tus_response(StatusCode::OK, &extra)
}

/// `PATCH /api/v1/uploads/{id}`: appends the body at `Upload-Offset`.
async fn patch<U: Uploader>(
    State(state): State<AppState>,
    caller: U,
    UrlPath(id): UrlPath<String>,
    headers: HeaderMap,
    body: Body,
) -> Response {
    if let Err(response) = check_version(&headers) {
        return response;
    }
    match patch_inner(&state, &caller, &id, &headers, body).await {
        Ok(offset) => {
            let mut extra = vec![("upload-offset", offset.to_string())];
            extra.extend(expires_header(state.uploads(), &id));
            tus_response(StatusCode::NO_CONTENT, &extra)
        }
        Err(error) => tus_error(error),
    }
}

async fn patch_inner<U: Uploader>(
    state: &AppState,
    caller: &U,
    id: &str,
    headers: &HeaderMap,
    body: Body,
) -> Result<u64, ApiError> {
    if header_text(headers, header::CONTENT_TYPE.as_str()) != Some(OFFSET_CONTENT_TYPE) {
        return Err(ApiError::new(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "unsupported-media-type",
            format!("a PATCH body must be sent as Content-Type: {OFFSET_CONTENT_TYPE}"),
        ));
    }
    let claimed = parse_upload_offset(headers)?;
    let refused = |error| upload_error(error, PATCH_BUSY);
    let uploads = state.uploads();
    let entry = uploads.entry(caller.owner(), id).map_err(refused)?;
    let _slot = uploads.take_slot(caller.owner()).map_err(refused)?;
    let _busy = entry.try_hold().map_err(refused)?;
    store::append(
        uploads,
        &entry,
        claimed,
        parse_checksum(headers),
        body.into_data_stream(),
    )
    .await
    .map_err(refused)
}

/// `Upload-Checksum: sha256 <base64 digest>`; a header that cannot be read is reported by the
/// append, where the checksum would have been checked.
#[doc(hidden)]
pub fn parse_checksum(headers: &HeaderMap) -> Result<Option<[u8; 32]>, ChecksumError> {
    let Some(text) = header_text(headers, "upload-checksum") else {
        return Ok(None);
    };
    let (algorithm, value) = text.trim().split_once(' ').unwrap_or((text, ""));
    if !algorithm.eq_ignore_ascii_case(TUS_CHECKSUM) {
        return Err(ChecksumError::Algorithm(algorithm.to_string()));
    }
    let digest = BASE64
        .decode(value.trim())
        .ok()
        .and_then(|bytes| <[u8; 32]>::try_from(bytes).ok())
        .ok_or(ChecksumError::Format)?;
    Ok(Some(digest))
}

/// `DELETE /api/v1/uploads/{id}` (termination).
async fn terminate<U: Uploader>(
    State(state): State<AppState>,
    caller: U,
    UrlPath(id): UrlPath<String>,
    headers: HeaderMap,
) -> Response {
    if let Err(response) = check_version(&headers) {
        return response;
    }
    let refused = |error| tus_error(upload_error(error, "a PATCH to this upload is in progress"));
    let uploads = state.uploads();
    let entry = match uploads.entry(caller.owner(), &id) {
        Ok(entry) => entry,
        Err(error) => return refused(error),
    };
    let _busy = match entry.try_hold() {
        Ok(busy) => busy,
        Err(error) => return refused(error),
    };
    uploads.remove(&id);
    tus_response(StatusCode::NO_CONTENT, &[])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metadata_pairs() {
        let parsed =
            parse_metadata("filename dmlkZW8ubXA0,sha256 YWJj, empty").expect("valid metadata");
        assert_eq!(parsed["filename"], "video.mp4");
        assert_eq!(parsed["sha256"], "abc");
        assert_eq!(parsed["empty"], "");
        assert!(parse_metadata("filename !!!").is_err());
        assert!(parse_metadata("a YQ==,a YQ==").is_err());
    }

    #[test]
    fn checksums() {
        let mut headers = HeaderMap::new();
        assert_eq!(parse_checksum(&headers), Ok(None));
        let digest = Sha256::of_bytes(b"abc");
        let value = format!("sha256 {}", BASE64.encode(digest.as_bytes()));
        headers.insert("upload-checksum", HeaderValue::from_str(&value).unwrap());
        assert_eq!(parse_checksum(&headers), Ok(Some(*digest.as_bytes())));
        headers.insert("upload-checksum", HeaderValue::from_static("md5 YWJj"));
        assert_eq!(
            parse_checksum(&headers),
            Err(ChecksumError::Algorithm("md5".into()))
        );
        headers.insert("upload-checksum", HeaderValue::from_static("sha256 YWJj"));
        assert_eq!(parse_checksum(&headers), Err(ChecksumError::Format));
    }
}
