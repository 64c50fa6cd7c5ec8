//! Resumable uploads: the tus 1.0 protocol (core, creation, creation-with-upload, checksum with
//! sha256, termination) at `/api/v1/uploads`.
//!
//! An upload lives in `<store>/uploads/<id>/`: `info.json` (written once, before the upload is
//! announced) and `data`, the bytes received so far. A PATCH appends to `data` and syncs it
//! before answering 204, so an answered PATCH survives a crash; the offset is the length of
//! `data`. When the last byte arrives, the whole file is hashed and checked against the SHA-256
//! the client declared, and a `sha256` file marks it complete. A complete upload is not yet a
//! blob: it becomes one when a contribution names it and the ingest stores it (staged, synced,
//! renamed), so a half-upload can never be mistaken for one.

use std::collections::HashMap;
use std::fs::{self, File};
use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, SystemTime};

use axum::Router;
use axum::body::Body;
use axum::extract::{Path as UrlPath, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::post;
use base64::Engine;
use base64::engine::general_purpose::STANDARD as BASE64;
use curator_schema::{Hasher, Sha256};
use futures_util::StreamExt;
use serde::{Deserialize, Serialize};
use sha2::Digest;

use crate::auth::Caller;
use crate::error::ApiError;
use crate::{AppState, ServiceConfig};

/// The protocol version spoken.
pub const TUS_VERSION: &str = "1.0.0";
/// The extensions supported.
pub const TUS_EXTENSIONS: &str = "creation,creation-with-upload,checksum,termination";
/// The one checksum algorithm supported.
pub const TUS_CHECKSUM: &str = "sha256";
/// The route prefix of uploads.
pub const UPLOADS_PATH: &str = "/api/v1/uploads";
const OFFSET_CONTENT_TYPE: &str = "application/offset+octet-stream";
/// tus's status for a checksum that does not match.
const CHECKSUM_MISMATCH: u16 = 460;

/// What is known of one upload.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Info {
    id: String,
    /// The token name that created it; nobody else sees it.
    owner: String,
    length: u64,
    filename: Option<String>,
    /// The SHA-256 the client declared for the whole content.
    declared: Option<Sha256>,
    created_unix_s: u64,
}

#[derive(Debug, Clone)]
struct Entry {
    info: Info,
    /// Set once every byte arrived and the content was hashed.
    complete: Option<Sha256>,
    /// Held by the PATCH in progress.
    busy: Arc<tokio::sync::Mutex<()>>,
}

/// The uploads by id, and by owner and content (declared or hashed) for the lookups of
/// submissions and resumption.
#[derive(Debug, Default)]
struct Table {
    by_id: HashMap<String, Entry>,
    by_content: HashMap<(String, Sha256), Vec<String>>,
}

impl Table {
    fn keys_of(entry: &Entry) -> impl Iterator<Item = (String, Sha256)> + '_ {
        let declared = entry.info.declared;
        let complete = entry.complete.filter(|sha| Some(*sha) != declared);
        declared
            .into_iter()
            .chain(complete)
            .map(|sha| (entry.info.owner.clone(), sha))
    }

    fn insert(&mut self, entry: Entry) {
        for key in Self::keys_of(&entry) {
            self.by_content
                .entry(key)
                .or_default()
                .push(entry.info.id.clone());
        }
        self.by_id.insert(entry.info.id.clone(), entry);
    }

    fn remove(&mut self, id: &str) {
        let Some(entry) = self.by_id.remove(id) else {
            return;
        };
        for key in Self::keys_of(&entry) {
            if let Some(ids) = self.by_content.get_mut(&key) {
                ids.retain(|other| other != id);
                if ids.is_empty() {
                    self.by_content.remove(&key);
                }
            }
        }
    }

    fn set_complete(&mut self, id: &str, sha256: Sha256) {
        if let Some(mut entry) = self.by_id.get(id).cloned() {
            self.remove(id);
            entry.complete = Some(sha256);
            self.insert(entry);
        }
    }

    /// `owner`'s uploads declared as, or hashed to, `sha256`.
    fn with_content(&self, owner: &str, sha256: &Sha256) -> Vec<&Entry> {
        self.by_content
            .get(&(owner.to_string(), *sha256))
            .into_iter()
            .flatten()
            .filter_map(|id| self.by_id.get(id))
            .collect()
    }
}

/// An unfinished upload a client may resume.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Resumable {
    pub id: String,
    pub offset: u64,
}

/// The uploads folder and what is in it.
#[derive(Debug)]
pub struct Uploads {
    dir: PathBuf,
    max_upload_bytes: u64,
    max_concurrent: usize,
    expiry: Duration,
    entries: Mutex<Table>,
    in_flight: Mutex<HashMap<String, usize>>,
}

fn sync_dir(dir: &Path) -> io::Result<()> {
    File::open(dir)?.sync_all()
}

fn unix_now() -> u64 {
    SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

/// Writes `bytes` to `path` whole or not at all (not synced).
fn write_atomically(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut temp = tempfile::NamedTempFile::with_prefix_in(".write-", dir)?;
    temp.write_all(bytes)?;
    temp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

fn hash_file(path: &Path) -> io::Result<(Sha256, u64)> {
    let mut file = File::open(path)?;
    let mut hasher = Hasher::new();
    let mut buffer = vec![0u8; 1 << 20];
    loop {
        let n = file.read(&mut buffer)?;
        if n == 0 {
            break;
        }
        hasher.update(&buffer[..n]);
    }
    Ok(hasher.finish())
}

/// Releases a token's in-flight slot when dropped.
struct Slot<'a> {
    uploads: &'a Uploads,
    owner: String,
}

impl Drop for Slot<'_> {
    fn drop(&mut self) {
        let mut in_flight = self
            .uploads
            .in_flight
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        if let Some(n) = in_flight.get_mut(&self.owner) {
            *n = n.saturating_sub(1);
            if *n == 0 {
                in_flight.remove(&self.owner);
            }
        }
    }
}

impl Uploads {
    /// Opens `<root>/uploads`, forgetting folders of uploads whose creation never finished.
    pub fn open(root: &Path, config: &ServiceConfig) -> io::Result<Self> {
        let dir = root.join("uploads");
        fs::create_dir_all(&dir)?;
        let mut entries = Table::default();
        for item in fs::read_dir(&dir)? {
            let item = item?;
            let path = item.path();
            let name = item.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') {
                // A creation (or a write) that did not finish.
                if path.is_dir() {
                    fs::remove_dir_all(&path)?;
                } else {
                    fs::remove_file(&path)?;
                }
                continue;
            }
            let info: Info = match fs::read(path.join("info.json"))
                .map_err(|e| e.to_string())
                .and_then(|b| serde_json::from_slice(&b).map_err(|e| e.to_string()))
            {
                Ok(info) => info,
                Err(reason) => {
                    tracing::warn!(upload = %name, %reason, "removing an unreadable upload");
                    fs::remove_dir_all(&path)?;
                    continue;
                }
            };
            let complete = fs::read_to_string(path.join("sha256"))
                .ok()
                .and_then(|text| text.trim().parse().ok());
            // Bytes written by a PATCH that was never answered are kept: the client asks for
            // the offset (HEAD) before it goes on, and the whole content is hashed at the end.
            entries.insert(Entry {
                info,
                complete,
                busy: Arc::default(),
            });
        }
        let whole: Vec<String> = entries
            .by_id
            .values()
            .filter(|e| {
                e.complete.is_none()
                    && fs::metadata(dir.join(&e.info.id).join("data"))
                        .is_ok_and(|m| m.len() == e.info.length)
            })
            .map(|e| e.info.id.clone())
            .collect();
        let uploads = Self {
            dir,
            max_upload_bytes: config.max_upload_bytes,
            max_concurrent: config.max_concurrent_uploads.max(1),
            expiry: Duration::from_secs(config.upload_expiry_hours.saturating_mul(3600)),
            entries: Mutex::new(entries),
            in_flight: Mutex::default(),
        };
        // Uploads that received their last byte but were not marked complete before a crash.
        for id in whole {
            if let Err(error) = uploads.finish(&id) {
                tracing::warn!(upload = %id, error = %error.message, "an upload found whole could not be finished");
            }
        }
        Ok(uploads)
    }

    /// Whether the uploads folder can be written to.
    pub fn writable(&self) -> bool {
        tempfile::NamedTempFile::with_prefix_in(".ready-", &self.dir).is_ok()
    }

    fn entries(&self) -> std::sync::MutexGuard<'_, Table> {
        self.entries.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn data_path(&self, id: &str) -> PathBuf {
        self.dir.join(id).join("data")
    }

    fn offset(&self, id: &str) -> io::Result<u64> {
        Ok(fs::metadata(self.data_path(id))?.len())
    }

    /// The upload `id` if `owner` may see it.
    fn entry(&self, owner: &str, id: &str) -> Result<Entry, ApiError> {
        let entries = self.entries();
        match entries.by_id.get(id) {
            Some(entry) if entry.info.owner == owner => Ok(entry.clone()),
            _ => Err(ApiError::not_found(
                "upload-not-found",
                format!(
                    "no upload {id} of yours on this server (it may have expired or been removed)"
                ),
            )),
        }
    }

    fn take_slot(&self, owner: &str) -> Result<Slot<'_>, ApiError> {
        let mut in_flight = self.in_flight.lock().unwrap_or_else(|e| e.into_inner());
        let n = in_flight.entry(owner.to_string()).or_insert(0);
        if *n >= self.max_concurrent {
            return Err(ApiError::new(
                StatusCode::TOO_MANY_REQUESTS,
                "too-many-uploads",
                format!(
                    "this token already has {} uploads in progress, the server's limit (max_concurrent_uploads); wait for one to finish",
                    self.max_concurrent
                ),
            ));
        }
        *n += 1;
        Ok(Slot {
            uploads: self,
            owner: owner.to_string(),
        })
    }

    /// The data file of `owner`'s complete upload of `sha256`, if there is one.
    pub fn complete_file(&self, owner: &str, sha256: &Sha256) -> Option<PathBuf> {
        let entries = self.entries();
        entries
            .with_content(owner, sha256)
            .into_iter()
            .find(|e| e.complete.as_ref() == Some(sha256))
            .map(|e| self.data_path(&e.info.id))
    }

    /// `owner`'s unfinished upload declared as `sha256`, to resume.
    pub fn resumable(&self, owner: &str, sha256: &Sha256) -> Option<Resumable> {
        let candidates: Vec<String> = self
            .entries()
            .with_content(owner, sha256)
            .into_iter()
            .filter(|e| e.complete.is_none() && e.info.declared.as_ref() == Some(sha256))
            .map(|e| e.info.id.clone())
            .collect();
        // The one furthest along, if several.
        candidates
            .into_iter()
            .filter_map(|id| self.offset(&id).ok().map(|offset| Resumable { id, offset }))
            .max_by_key(|r| r.offset)
    }

    /// Whether `owner` has an unfinished upload declared as `sha256`.
    pub fn incomplete_named(&self, owner: &str, sha256: &Sha256) -> bool {
        self.entries()
            .with_content(owner, sha256)
            .into_iter()
            .any(|e| e.complete.is_none() && e.info.declared.as_ref() == Some(sha256))
    }

    /// Removes `owner`'s complete uploads of these contents, once a submission has used them.
    pub fn consume(&self, owner: &str, stored: &[Sha256]) {
        let ids: Vec<String> = {
            let entries = self.entries();
            stored
                .iter()
                .flat_map(|sha| {
                    entries
                        .with_content(owner, sha)
                        .into_iter()
                        .filter(|e| e.complete.as_ref() == Some(sha))
                        .map(|e| e.info.id.clone())
                })
                .collect()
        };
        for id in ids {
            self.remove(&id);
        }
    }

    fn remove(&self, id: &str) {
        self.entries().remove(id);
        let path = self.dir.join(id);
        // Renamed first so that a crash half-way leaves a dot folder, removed at the next start.
        let trash = self.dir.join(format!(".removed-{id}"));
        let result = fs::rename(&path, &trash).and_then(|()| fs::remove_dir_all(&trash));
        if let Err(error) = result
            && path.exists()
        {
            tracing::warn!(upload = id, %error, "could not remove an upload");
        }
    }

    /// Removes uploads untouched for longer than the configured expiry.
    pub fn remove_expired(&self) {
        if self.expiry.is_zero() {
            return;
        }
        let ids: Vec<String> = self.entries().by_id.keys().cloned().collect();
        for id in ids {
            let touched = fs::metadata(self.data_path(&id)).and_then(|m| m.modified());
            let old = touched
                .ok()
                .and_then(|t| t.elapsed().ok())
                .is_some_and(|age| age > self.expiry);
            if old {
                tracing::info!(upload = %id, "removing an expired upload");
                self.remove(&id);
            }
        }
    }

    /// Creates an upload: its folder is complete (info and empty data) before it is renamed
    /// into place and announced. Nothing is synced yet: an upload lost to a crash before its
    /// first PATCH is simply created again, and the first PATCH makes the folder durable.
    fn create(&self, info: Info) -> io::Result<()> {
        let staging = self.dir.join(format!(".new-{}", info.id));
        fs::create_dir(&staging)?;
        let bytes = serde_json::to_vec_pretty(&info).map_err(io::Error::other)?;
        fs::write(staging.join("info.json"), bytes)?;
        File::create(staging.join("data"))?;
        fs::rename(&staging, self.dir.join(&info.id))?;
        self.entries().insert(Entry {
            info,
            complete: None,
            busy: Arc::default(),
        });
        Ok(())
    }

    /// Hashes a fully received upload and marks it complete, or removes it when its content is
    /// not what was declared.
    fn finish(&self, id: &str) -> Result<Sha256, ApiError> {
        let entry = self
            .entries()
            .by_id
            .get(id)
            .cloned()
            .ok_or_else(|| ApiError::not_found("upload-not-found", "the upload was removed"))?;
        let (sha256, _) = hash_file(&self.data_path(id)).map_err(ApiError::internal)?;
        if let Some(declared) = entry.info.declared
            && declared != sha256
        {
            self.remove(id);
            return Err(checksum_mismatch(format!(
                "the uploaded content has SHA-256 {sha256}, not the {declared} declared in Upload-Metadata; the upload was removed, start it again"
            )));
        }
        // The mark needs no sync: an upload found whole without it is hashed again at start.
        write_atomically(
            &self.dir.join(id).join("sha256"),
            format!("{sha256}\n").as_bytes(),
        )
        .map_err(ApiError::internal)?;
        self.entries().set_complete(id, sha256);
        tracing::info!(upload = id, %sha256, bytes = entry.info.length, "upload complete");
        Ok(sha256)
    }
}

fn checksum_mismatch(message: String) -> ApiError {
    ApiError::new(
        StatusCode::from_u16(CHECKSUM_MISMATCH).expect("460 is a valid status"),
        "checksum-mismatch",
        message,
    )
}

/// The routes of `/api/v1/uploads`.
pub fn router() -> Router<AppState> {
    Router::new()
        .route(UPLOADS_PATH, post(create).options(options))
        .route(
            &format!("{UPLOADS_PATH}/{{id}}"),
            axum::routing::head(head)
                .patch(patch)
                .delete(terminate)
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
    tus_response(
        StatusCode::NO_CONTENT,
        &[
            ("tus-version", TUS_VERSION.to_string()),
            ("tus-extension", TUS_EXTENSIONS.to_string()),
            ("tus-max-size", state.uploads().max_upload_bytes.to_string()),
            ("tus-checksum-algorithm", TUS_CHECKSUM.to_string()),
        ],
    )
}

/// `Upload-Metadata`: comma-separated `key base64value` pairs.
fn parse_metadata(text: &str) -> Result<HashMap<String, String>, ApiError> {
    let bad =
        |why: String| ApiError::bad_request("invalid-metadata", format!("Upload-Metadata: {why}"));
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

fn new_id() -> Result<String, ApiError> {
    let mut bytes = [0u8; 16];
    getrandom::fill(&mut bytes).map_err(ApiError::internal)?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

/// `POST /api/v1/uploads`: creates an upload, with its first bytes when a body is sent.
async fn create(
    State(state): State<AppState>,
    caller: Caller,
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

async fn create_inner(
    state: &AppState,
    caller: &Caller,
    headers: &HeaderMap,
    body: Body,
) -> Result<Response, ApiError> {
    let uploads = state.uploads();
    if headers.contains_key("upload-defer-length") {
        return Err(ApiError::bad_request(
            "defer-length-unsupported",
            "this server needs Upload-Length at creation (creation-defer-length is not supported)",
        ));
    }
    let length: u64 = header_text(headers, "upload-length")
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
        })?;
    if length > uploads.max_upload_bytes {
        return Err(ApiError::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            "upload-too-large",
            format!(
                "the file is {length} bytes; this server takes uploads of at most {} bytes (max_upload_bytes)",
                uploads.max_upload_bytes
            ),
        ));
    }
    let metadata = match header_text(headers, "upload-metadata") {
        Some(text) => parse_metadata(text)?,
        None => HashMap::new(),
    };
    let declared = match metadata.get("sha256") {
        Some(text) => Some(text.trim().parse::<Sha256>().map_err(|_| {
            ApiError::bad_request(
                "invalid-sha256",
                "Upload-Metadata sha256 must be the 64-character hex SHA-256 of the whole file",
            )
        })?),
        None => None,
    };
    let info = Info {
        id: new_id()?,
        owner: caller.name().to_string(),
        length,
        filename: metadata.get("filename").cloned(),
        declared,
        created_unix_s: unix_now(),
    };
    let id = info.id.clone();
    let with_body =
        header_text(headers, header::CONTENT_TYPE.as_str()) == Some(OFFSET_CONTENT_TYPE);
    let slot = if with_body {
        Some(uploads.take_slot(caller.name())?)
    } else {
        None
    };
    {
        let info = info.clone();
        let uploads_state = state.clone();
        tokio::task::spawn_blocking(move || uploads_state.uploads().create(info))
            .await
            .map_err(ApiError::internal)?
            .map_err(ApiError::internal)?;
    }
    tracing::info!(upload = %id, owner = caller.name(), length, "upload created");
    let location = format!("{UPLOADS_PATH}/{id}");
    let mut offset = 0;
    if with_body {
        let entry = uploads.entry(caller.name(), &id)?;
        let _busy = entry.busy.lock().await;
        offset = append(state, &entry, 0, headers, body).await?;
        drop(slot);
    } else if length == 0 {
        uploads.finish(&id)?;
    }
    Ok(tus_response(
        StatusCode::CREATED,
        &[
            ("location", location),
            ("upload-offset", offset.to_string()),
        ],
    ))
}

/// `HEAD /api/v1/uploads/{id}`: the durable offset.
async fn head(
    State(state): State<AppState>,
    caller: Caller,
    UrlPath(id): UrlPath<String>,
    headers: HeaderMap,
) -> Response {
    if let Err(response) = check_version(&headers) {
        return response;
    }
    let uploads = state.uploads();
    let entry = match uploads.entry(caller.name(), &id) {
        Ok(entry) => entry,
        Err(error) => return tus_response(error.status, &[]),
    };
    let offset = match uploads.offset(&id) {
        Ok(offset) => offset,
        Err(error) => return tus_error(ApiError::internal(error)),
    };
    let mut extra = vec![
        ("upload-offset", offset.to_string()),
        ("upload-length", entry.info.length.to_string()),
    ];
    if let Some(sha) = entry.complete {
        extra.push(("upload-sha256", sha.to_hex()));
    }
    tus_response(StatusCode::OK, &extra)
}

/// `PATCH /api/v1/uploads/{id}`: appends the body at `Upload-Offset`.
async fn patch(
    State(state): State<AppState>,
    caller: Caller,
    UrlPath(id): UrlPath<String>,
    headers: HeaderMap,
    body: Body,
) -> Response {
    if let Err(response) = check_version(&headers) {
        return response;
    }
    match patch_inner(&state, &caller, &id, &headers, body).await {
        Ok(offset) => tus_response(
            StatusCode::NO_CONTENT,
            &[("upload-offset", offset.to_string())],
        ),
        Err(error) => tus_error(error),
    }
}

async fn patch_inner(
    state: &AppState,
    caller: &Caller,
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
    let claimed: u64 = header_text(headers, "upload-offset")
        .and_then(|v| v.trim().parse().ok())
        .ok_or_else(|| {
            ApiError::bad_request(
                "upload-offset",
                "send Upload-Offset: the offset this PATCH's bytes start at",
            )
        })?;
    let uploads = state.uploads();
    let entry = uploads.entry(caller.name(), id)?;
    let _slot = uploads.take_slot(caller.name())?;
    let Ok(_busy) = entry.busy.try_lock() else {
        return Err(ApiError::new(
            StatusCode::LOCKED,
            "upload-busy",
            "another PATCH to this upload is still in progress; ask for the offset (HEAD) and try again",
        ));
    };
    append(state, &entry, claimed, headers, body).await
}

/// `Upload-Checksum: sha256 <base64 digest>`.
fn parse_checksum(headers: &HeaderMap) -> Result<Option<[u8; 32]>, ApiError> {
    let Some(text) = header_text(headers, "upload-checksum") else {
        return Ok(None);
    };
    let (algorithm, value) = text.trim().split_once(' ').unwrap_or((text, ""));
    if !algorithm.eq_ignore_ascii_case(TUS_CHECKSUM) {
        return Err(ApiError::bad_request(
            "checksum-algorithm",
            format!("Upload-Checksum algorithm {algorithm:?} is not supported; use sha256"),
        ));
    }
    let digest = BASE64
        .decode(value.trim())
        .ok()
        .and_then(|bytes| <[u8; 32]>::try_from(bytes).ok())
        .ok_or_else(|| {
            ApiError::bad_request(
                "checksum-format",
                "Upload-Checksum: expected `sha256 <base64 of the 32-byte digest>`",
            )
        })?;
    Ok(Some(digest))
}

/// Appends `body` to the upload at `claimed`, syncs it, and finishes the upload when it is
/// whole. Returns the new offset.
async fn append(
    state: &AppState,
    entry: &Entry,
    claimed: u64,
    headers: &HeaderMap,
    body: Body,
) -> Result<u64, ApiError> {
    let uploads = state.uploads();
    let id = entry.info.id.as_str();
    if entry.complete.is_some()
        || uploads
            .entries()
            .by_id
            .get(id)
            .is_some_and(|e| e.complete.is_some())
    {
        return Err(ApiError::conflict(
            "upload-complete",
            "this upload is already complete",
        ));
    }
    let checksum = parse_checksum(headers)?;
    let path = uploads.data_path(id);
    let start = uploads.offset(id).map_err(ApiError::internal)?;
    if claimed != start {
        return Err(ApiError::conflict(
            "offset-mismatch",
            format!(
                "Upload-Offset is {claimed} but the server has {start} bytes of this upload; continue from {start}"
            ),
        ));
    }
    let length = entry.info.length;
    let mut file = tokio::fs::OpenOptions::new()
        .append(true)
        .open(&path)
        .await
        .map_err(ApiError::internal)?;
    let mut hasher = sha2::Sha256::new();
    let mut written = 0u64;
    let mut stream = body.into_data_stream();
    let mut failure: Option<ApiError> = None;
    let mut cut = false;
    while let Some(chunk) = stream.next().await {
        let chunk = match chunk {
            Ok(chunk) => chunk,
            Err(error) => {
                tracing::info!(upload = id, %error, written, "the request body ended early");
                cut = true;
                break;
            }
        };
        if start + written + chunk.len() as u64 > length {
            failure = Some(ApiError::new(
                StatusCode::PAYLOAD_TOO_LARGE,
                "beyond-upload-length",
                format!("this PATCH goes past the declared Upload-Length of {length} bytes"),
            ));
            break;
        }
        if checksum.is_some() {
            hasher.update(&chunk);
        }
        if let Err(error) = tokio::io::AsyncWriteExt::write_all(&mut file, &chunk).await {
            failure = Some(ApiError::internal(error));
            break;
        }
        written += chunk.len() as u64;
    }
    let mismatch = checksum.is_some_and(|expected| {
        failure.is_none() && !cut && hasher.finalize().as_slice() != expected
    });
    // Bytes that cannot be vouched for are dropped: those of a refused PATCH, and those of a
    // cut one whose checksum could not be checked. A cut PATCH without a checksum keeps what
    // arrived, so the client resumes from there.
    let keep = failure.is_none() && !mismatch && !(cut && checksum.is_some());
    let file = file.into_std().await;
    let first_bytes = keep && start == 0 && written > 0;
    let upload_dir = uploads.dir.join(id);
    let uploads_dir = uploads.dir.clone();
    let synced = tokio::task::spawn_blocking(move || -> io::Result<()> {
        if !keep {
            file.set_len(start)?;
        }
        file.sync_data()?;
        if first_bytes {
            // The upload's folder becomes durable with its first answered bytes.
            sync_dir(&upload_dir)?;
            sync_dir(&uploads_dir)?;
        }
        Ok(())
    })
    .await
    .map_err(ApiError::internal)?;
    synced.map_err(ApiError::internal)?;
    if let Some(error) = failure {
        return Err(error);
    }
    if mismatch {
        return Err(checksum_mismatch(format!(
            "the {written} bytes of this PATCH do not have the SHA-256 given in Upload-Checksum; they were dropped, send them again from offset {start}"
        )));
    }
    if cut {
        return Err(ApiError::bad_request(
            "body-incomplete",
            "the request body ended before it was complete",
        ));
    }
    let offset = start + written;
    if offset == length {
        let id = id.to_string();
        let finishing = state.clone();
        tokio::task::spawn_blocking(move || finishing.uploads().finish(&id))
            .await
            .map_err(ApiError::internal)??;
    }
    Ok(offset)
}

/// `DELETE /api/v1/uploads/{id}` (termination).
async fn terminate(
    State(state): State<AppState>,
    caller: Caller,
    UrlPath(id): UrlPath<String>,
    headers: HeaderMap,
) -> Response {
    if let Err(response) = check_version(&headers) {
        return response;
    }
    let uploads = state.uploads();
    let entry = match uploads.entry(caller.name(), &id) {
        Ok(entry) => entry,
        Err(error) => return tus_error(error),
    };
    let Ok(_busy) = entry.busy.try_lock() else {
        return tus_error(ApiError::new(
            StatusCode::LOCKED,
            "upload-busy",
            "a PATCH to this upload is in progress",
        ));
    };
    uploads.remove(&id);
    tus_response(StatusCode::NO_CONTENT, &[])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(id: &str, owner: &str, declared: Option<Sha256>) -> Entry {
        Entry {
            info: Info {
                id: id.into(),
                owner: owner.into(),
                length: 1,
                filename: None,
                declared,
                created_unix_s: 0,
            },
            complete: None,
            busy: Arc::default(),
        }
    }

    #[test]
    fn the_table_finds_uploads_by_owner_and_content() {
        let a = Sha256::of_bytes(b"a");
        let b = Sha256::of_bytes(b"b");
        let mut table = Table::default();
        table.insert(entry("1", "v01", Some(a)));
        table.insert(entry("2", "v01", None));
        table.insert(entry("3", "v02", Some(a)));
        assert_eq!(table.with_content("v01", &a).len(), 1);
        assert!(table.with_content("v01", &b).is_empty());
        // An upload without a declared hash is found by its content once complete.
        table.set_complete("2", b);
        assert_eq!(table.with_content("v01", &b)[0].info.id, "2");
        assert_eq!(table.with_content("v01", &b)[0].complete, Some(b));
        table.set_complete("1", a);
        assert_eq!(table.with_content("v01", &a).len(), 1, "indexed once");
        table.remove("1");
        table.remove("2");
        assert!(table.with_content("v01", &a).is_empty());
        assert!(table.with_content("v01", &b).is_empty());
        assert_eq!(table.with_content("v02", &a).len(), 1);
        assert_eq!(table.by_content.len(), 1);
    }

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
}
