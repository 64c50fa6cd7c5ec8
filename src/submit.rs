//! `curator submit`: send a contribution to the curation service over HTTP.
//!
//! The files are walked and hashed locally (each read once for its hash), the service is asked
//! which contents it lacks, only those are uploaded (tus 1.0, resuming an unfinished upload
//! from the offset the server reports), and then the contribution is created from the paths
//! and hashes. The service decides every file's verdict; this command prints them.
//!
//! A run never loops on a dead server: a failed connection is retried a couple of times with
//! short pauses and is then fatal. The service keeps what it acknowledged, so the next run
//! resumes where this one stopped.

use std::fmt::Write as _;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use anyhow::{Context, Result, anyhow, bail};
use base64::Engine as _;
use base64::engine::general_purpose::STANDARD as BASE64;
use clap::{Args, Subcommand};
use curator_ingest::layout::is_clutter;
use curator_schema::Sha256;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use reqwest::header::{HeaderMap, RETRY_AFTER};
use reqwest::{Method, RequestBuilder, Response, StatusCode, Url};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

/// The environment variable holding the caller's access token.
const TOKEN_VARIABLE: &str = "CURATOR_TOKEN";
const TUS_VERSION: &str = "1.0.0";
const DEFAULT_CHUNK_BYTES: u64 = 8 * 1024 * 1024;
/// Pauses before the retries of a request whose connection failed; then the run gives up.
const CONNECTION_RETRY_DELAYS: [Duration; 2] =
    [Duration::from_millis(300), Duration::from_millis(1000)];
/// How long a run waits in total on "too many concurrent uploads" answers before giving up.
const BUSY_WAIT_LIMIT: Duration = Duration::from_secs(120);
/// tus's status for a chunk whose `Upload-Checksum` does not match its bytes.
const CHECKSUM_MISMATCH: u16 = 460;

#[derive(Debug, Subcommand)]
pub enum SubmitCommand {
    /// An RSM journey folder: journey.toml, wheel.csv, and video.mp4 (or frames.csv with
    /// frames/), sent with paths relative to the folder.
    Journey {
        dir: PathBuf,
        #[command(flatten)]
        options: SubmitOptions,
    },
    /// SHORT queries: ROOT/<volunteer>/volunteer.toml and
    /// ROOT/<volunteer>/<sighted|blindfolded>/prdNNN/<photo or video>.
    Queries {
        root: PathBuf,
        #[command(flatten)]
        options: SubmitOptions,
    },
    /// SHORT model views: ROOT/prdNNN/prdNNN_eE_rRR.jpg with prdNNN_eE_rRR_mask.png beside.
    Models {
        root: PathBuf,
        #[command(flatten)]
        options: SubmitOptions,
    },
}

#[derive(Debug, Args)]
pub struct SubmitOptions {
    /// The curation service, e.g. https://curator.example.org (the token comes from the
    /// CURATOR_TOKEN environment variable).
    #[arg(long, env = "CURATOR_SERVER")]
    server: String,
    /// Bytes sent per upload request.
    #[arg(long, value_name = "BYTES", default_value_t = DEFAULT_CHUNK_BYTES,
          value_parser = clap::value_parser!(u64).range(1..))]
    chunk_size: u64,
    /// Print the service's answer and the upload figures as one JSON object.
    #[arg(long)]
    json: bool,
}

/// Runs `curator submit`.
pub async fn run(command: SubmitCommand, jobs: usize) -> Result<ExitCode> {
    let (kind, root, options) = match command {
        SubmitCommand::Journey { dir, options } => ("journey", dir, options),
        SubmitCommand::Queries { root, options } => ("queries", root, options),
        SubmitCommand::Models { root, options } => ("model_views", root, options),
    };
    let token = std::env::var(TOKEN_VARIABLE)
        .ok()
        .filter(|t| !t.trim().is_empty())
        .with_context(|| {
            format!(
                "{TOKEN_VARIABLE} is not set: set it to your access token for the service \
                 (a maintainer makes one with `curator token create`)"
            )
        })?;
    let client = Client::new(&options.server, token.trim().to_string())?;
    // The token is checked before any file is read: a bad token or a role that may not
    // submit this kind stops here, not after the uploads.
    let (name, role) = client.whoami().await?;
    if kind == "model_views" && role != "maintainer" {
        bail!(
            "the token {name:?} is a {role}'s; model views are studio work that only a maintainer submits"
        );
    }

    let files = tokio::task::block_in_place(|| walk(&root))?;
    if files.is_empty() {
        bail!("{} holds no files to submit", root.display());
    }
    let files = tokio::task::block_in_place(|| hash_files(files, jobs))?;
    let total_bytes: u64 = files.iter().map(|f| f.bytes).sum();
    tracing::info!(
        "{} files, {:.1} MB, from {}",
        files.len(),
        total_bytes as f64 / 1e6,
        root.display()
    );

    let report = upload_missing(&client, &files, options.chunk_size).await?;
    let answer = client.create_contribution(kind, &files).await?;
    print_answer(answer, &report, files.len(), total_bytes, options.json)
}

/// One file to send: where it is, its path as sent, and its content.
#[derive(Debug)]
struct LocalFile {
    path: PathBuf,
    relative: String,
    sha256: Sha256,
    bytes: u64,
}

/// Every file under `root` that is a contribution, sorted by relative path (`/` separators).
/// Hidden files and folders and operating-system clutter are skipped; a symbolic link or
/// anything else that is not a plain file or folder is refused.
fn walk(root: &Path) -> Result<Vec<(PathBuf, String)>> {
    let metadata =
        std::fs::metadata(root).with_context(|| format!("reading {}", root.display()))?;
    if !metadata.is_dir() {
        bail!("{} is not a folder", root.display());
    }
    let mut found = Vec::new();
    let mut folders = vec![(root.to_path_buf(), String::new())];
    while let Some((folder, prefix)) = folders.pop() {
        let entries = std::fs::read_dir(&folder)
            .with_context(|| format!("reading folder {}", folder.display()))?;
        for entry in entries {
            let entry = entry.with_context(|| format!("reading folder {}", folder.display()))?;
            let path = entry.path();
            let name = entry.file_name();
            let Some(name) = name.to_str() else {
                bail!(
                    "{}: the name is not UTF-8, and paths are sent as UTF-8 text",
                    path.display()
                );
            };
            if is_clutter(name) {
                continue;
            }
            let file_type = entry
                .file_type()
                .with_context(|| format!("reading {}", path.display()))?;
            let relative = format!("{prefix}{name}");
            if file_type.is_symlink() {
                bail!(
                    "{} is a symbolic link: submit sends only plain files, so put the file \
                     itself there",
                    path.display()
                );
            } else if file_type.is_dir() {
                folders.push((path, format!("{relative}/")));
            } else if file_type.is_file() {
                found.push((path, relative));
            } else {
                bail!("{} is neither a plain file nor a folder", path.display());
            }
        }
    }
    found.sort_by(|a, b| a.1.cmp(&b.1));
    Ok(found)
}

/// Hashes the files on up to `jobs` threads, each file read once; the order is kept.
fn hash_files(files: Vec<(PathBuf, String)>, jobs: usize) -> Result<Vec<LocalFile>> {
    let next = AtomicUsize::new(0);
    let mut hashed: Vec<(usize, Result<(Sha256, u64)>)> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..jobs.clamp(1, files.len().max(1)))
            .map(|_| {
                scope.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        let index = next.fetch_add(1, Ordering::Relaxed);
                        let Some((path, _)) = files.get(index) else {
                            break done;
                        };
                        let result = File::open(path)
                            .and_then(Sha256::of_reader)
                            .with_context(|| format!("reading {}", path.display()));
                        done.push((index, result));
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|worker| worker.join().expect("a hashing thread panicked"))
            .collect()
    });
    hashed.sort_by_key(|(index, _)| *index);
    files
        .into_iter()
        .zip(hashed)
        .map(|((path, relative), (_, result))| {
            let (sha256, bytes) = result?;
            Ok(LocalFile {
                path,
                relative,
                sha256,
                bytes,
            })
        })
        .collect()
}

/// What the upload phase did, as `--json` reports it under `"upload"`.
#[derive(Debug, Default, Serialize)]
struct UploadReport {
    /// Files whose content was sent in this run.
    files: usize,
    /// Bytes the server acknowledged in this run.
    uploaded_bytes: u64,
    /// Files whose content the server had already.
    skipped: usize,
    /// Unfinished uploads continued, with the offset the server had kept.
    resumed: Vec<Resumed>,
}

#[derive(Debug, Serialize)]
struct Resumed {
    path: String,
    from_offset: u64,
}

#[derive(Debug, Deserialize)]
struct MissingAnswer {
    missing: Vec<MissingBlob>,
}

#[derive(Debug, Deserialize)]
struct MissingBlob {
    sha256: Sha256,
    upload: Option<String>,
}

/// Asks which contents the server lacks and uploads those, each once.
async fn upload_missing(
    client: &Client,
    files: &[LocalFile],
    chunk_bytes: u64,
) -> Result<UploadReport> {
    let mut hashes: Vec<Sha256> = files.iter().map(|f| f.sha256).collect();
    hashes.sort();
    hashes.dedup();
    let missing = client.missing(&hashes).await?;

    let missing: std::collections::HashMap<Sha256, Option<String>> =
        missing.into_iter().map(|m| (m.sha256, m.upload)).collect();
    let mut report = UploadReport::default();
    let mut to_send: Vec<(&LocalFile, Option<String>)> = Vec::new();
    let mut queued = std::collections::HashSet::new();
    for file in files {
        match missing.get(&file.sha256) {
            None => report.skipped += 1,
            Some(upload) => {
                report.files += 1;
                // Files with the same bytes share one upload.
                if queued.insert(file.sha256) {
                    to_send.push((file, upload.clone()));
                }
            }
        }
    }
    let upload_bytes: u64 = to_send.iter().map(|(f, _)| f.bytes).sum();
    tracing::info!(
        "{} files already on the server; uploading {} ({:.1} MB)",
        report.skipped,
        to_send.len(),
        upload_bytes as f64 / 1e6
    );
    let bar = byte_bar(upload_bytes);
    let mut failures = Vec::new();
    for (file, existing) in to_send {
        match upload_file(client, file, existing, chunk_bytes, &bar, &mut report).await {
            Ok(()) => {}
            // The server refused these bytes as a whole (the file changed while it was read,
            // or it is larger than the server takes): the other files still go up, so that the
            // next run has less to send, and the run fails at the end naming each.
            Err(UploadError::File(error)) => failures.push(error),
            Err(UploadError::Fatal(error)) => {
                bar.abandon();
                return Err(error);
            }
        }
    }
    bar.finish_and_clear();
    match failures.len() {
        0 => Ok(report),
        1 => Err(failures.remove(0)),
        n => {
            let list: Vec<String> = failures.iter().map(|e| format!("{e:#}")).collect();
            bail!("{n} files could not be uploaded:\n  {}", list.join("\n  "))
        }
    }
}

/// A failure of one file's upload, or of the whole run.
#[derive(Debug)]
enum UploadError {
    File(anyhow::Error),
    Fatal(anyhow::Error),
}

impl UploadError {
    fn context(self, context: String) -> Self {
        match self {
            Self::File(error) => Self::File(error.context(context)),
            Self::Fatal(error) => Self::Fatal(error.context(context)),
        }
    }
}

impl From<anyhow::Error> for UploadError {
    fn from(error: anyhow::Error) -> Self {
        Self::Fatal(error)
    }
}

/// Uploads one file: continues the server's unfinished upload of it from the offset the
/// server reports (HEAD first), or creates one, then sends the rest in chunks.
async fn upload_file(
    client: &Client,
    file: &LocalFile,
    existing: Option<String>,
    chunk_bytes: u64,
    bar: &ProgressBar,
    report: &mut UploadReport,
) -> Result<(), UploadError> {
    let name = &file.relative;
    let mut resumed = None;
    if let Some(location) = existing {
        let url = client.resolve(&location)?;
        match client.head(&url, name).await? {
            Some(state) if state.length == file.bytes && state.offset <= file.bytes => {
                report.resumed.push(Resumed {
                    path: name.clone(),
                    from_offset: state.offset,
                });
                resumed = Some(Target {
                    url,
                    offset: state.offset,
                    recreated: false,
                });
            }
            // Gone, or for another length than this file's: start a fresh upload.
            _ => {}
        }
    }
    let mut target = match resumed {
        Some(target) => target,
        None => Target {
            url: client.create_upload(file).await?,
            offset: 0,
            recreated: false,
        },
    };
    bar.inc(target.offset);

    let mut reader =
        File::open(&file.path).with_context(|| format!("reading {}", file.path.display()))?;
    let mut chunk = Vec::new();
    let mut checksum_resent = false;
    let mut connection_failures = 0;
    let mut conflicts = 0;
    // An empty upload is complete from its creation (tus), so it takes no PATCH.
    while target.offset < file.bytes {
        let offset = target.offset;
        let length = chunk_bytes.min(file.bytes - offset);
        tokio::task::block_in_place(|| read_chunk(&mut reader, file, offset, length, &mut chunk))?;
        let response = match client.patch(&target.url, offset, &chunk).await {
            Ok(response) => response,
            Err(error) => {
                let resume = || {
                    format!(
                        "uploading {name} (at byte {offset} of {}); run the same command again \
                         to resume",
                        file.bytes
                    )
                };
                connection_failures += 1;
                if connection_failures > CONNECTION_RETRY_DELAYS.len() {
                    return Err(UploadError::Fatal(error.context(resume())));
                }
                tokio::time::sleep(CONNECTION_RETRY_DELAYS[connection_failures - 1]).await;
                // The durable offset is the server's: ask for it before sending again.
                if let Err(failure) = target.resync(client, file, bar, report).await {
                    return Err(failure.context(resume()));
                }
                continue;
            }
        };
        connection_failures = 0;
        let status = response.status();
        match status {
            StatusCode::NO_CONTENT | StatusCode::OK => {
                let new_offset = offset_header(response.headers())
                    .with_context(|| format!("uploading {name}: the server's answer"))?;
                if new_offset < offset || new_offset > file.bytes {
                    return Err(UploadError::Fatal(anyhow!(
                        "uploading {name}: the server reported offset {new_offset} after a \
                         chunk sent at {offset} of {} bytes",
                        file.bytes
                    )));
                }
                target.advance(new_offset, bar, report);
                checksum_resent = false;
                conflicts = 0;
            }
            // Another offset than ours is durable, or the server is still finishing a PATCH
            // of ours (one cut short, say): continue from the server's offset.
            StatusCode::CONFLICT | StatusCode::LOCKED => {
                if status == StatusCode::LOCKED {
                    tokio::time::sleep(Duration::from_millis(500)).await;
                }
                conflicts += 1;
                if conflicts > 3 {
                    let error = api_error(response).await;
                    return Err(UploadError::Fatal(error.context(format!(
                        "uploading {name}: the server keeps refusing the chunk at byte {offset}"
                    ))));
                }
                target.resync(client, file, bar, report).await?;
            }
            StatusCode::NOT_FOUND | StatusCode::GONE => {
                target.recreate(client, file).await?;
            }
            StatusCode::PAYLOAD_TOO_LARGE => {
                let error = api_error(response).await;
                return Err(UploadError::File(error.context(format!(
                    "uploading {name} ({} bytes): the server does not take it",
                    file.bytes
                ))));
            }
            _ if status.as_u16() == CHECKSUM_MISMATCH => {
                let error = api_error(response).await;
                if checksum_resent {
                    return Err(UploadError::File(error.context(format!(
                        "uploading {name}: the chunk at byte {offset} arrived damaged twice"
                    ))));
                }
                checksum_resent = true;
                // A damaged chunk leaves the upload in place: send it once more, from the
                // server's offset. The whole content failing its declared SHA-256 (checked
                // when the last byte arrives) removes the upload instead.
                match client.head(&target.url, name).await? {
                    Some(state) if state.offset <= file.bytes => {
                        target.advance(state.offset, bar, report);
                    }
                    _ => {
                        return Err(UploadError::File(error.context(format!(
                            "uploading {name}: the bytes sent do not hash to the file's \
                             SHA-256 (did the file change while it was being submitted?)"
                        ))));
                    }
                }
            }
            _ => {
                let error = api_error(response).await;
                return Err(UploadError::Fatal(
                    error.context(format!("uploading {name} (at byte {offset})")),
                ));
            }
        }
    }
    Ok(())
}

/// Where one file's upload stands, as far as the server has acknowledged.
#[derive(Debug)]
struct Target {
    url: Url,
    offset: u64,
    /// Whether the upload was already created anew once in this run.
    recreated: bool,
}

impl Target {
    /// The server has the bytes up to `offset`.
    fn advance(&mut self, offset: u64, bar: &ProgressBar, report: &mut UploadReport) {
        if offset > self.offset {
            report.uploaded_bytes += offset - self.offset;
            bar.inc(offset - self.offset);
        }
        self.offset = offset;
    }

    /// Takes the server's durable offset (HEAD), or starts anew if the upload is gone.
    async fn resync(
        &mut self,
        client: &Client,
        file: &LocalFile,
        bar: &ProgressBar,
        report: &mut UploadReport,
    ) -> Result<(), UploadError> {
        match client.head(&self.url, &file.relative).await? {
            Some(state) if state.offset <= file.bytes => {
                self.advance(state.offset, bar, report);
                Ok(())
            }
            Some(state) => Err(UploadError::Fatal(anyhow!(
                "uploading {}: the server holds {} bytes of a {}-byte file",
                file.relative,
                state.offset,
                file.bytes
            ))),
            None => self.recreate(client, file).await,
        }
    }

    /// A vanished upload is created anew once per file; twice means something else is wrong.
    async fn recreate(&mut self, client: &Client, file: &LocalFile) -> Result<(), UploadError> {
        if self.recreated {
            return Err(UploadError::File(anyhow!(
                "uploading {}: the server dropped the upload twice",
                file.relative
            )));
        }
        tracing::warn!(
            "the server dropped the upload of {}; starting it anew",
            file.relative
        );
        self.recreated = true;
        self.url = client.create_upload(file).await?;
        self.offset = 0;
        Ok(())
    }
}

fn read_chunk(
    reader: &mut File,
    file: &LocalFile,
    offset: u64,
    length: u64,
    chunk: &mut Vec<u8>,
) -> Result<()> {
    let length = usize::try_from(length).context("a chunk larger than memory")?;
    chunk.resize(length, 0);
    reader
        .seek(SeekFrom::Start(offset))
        .and_then(|_| reader.read_exact(chunk))
        .with_context(|| {
            format!(
                "reading {} at byte {offset} (it was {} bytes when hashed)",
                file.path.display(),
                file.bytes
            )
        })
}

/// A byte progress bar on a terminal; nothing at all when stderr is a pipe or a file.
fn byte_bar(total: u64) -> ProgressBar {
    if !crate::stderr_is_terminal() || total == 0 {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
    let style = ProgressStyle::with_template(
        "uploading {bar:40} {bytes}/{total_bytes} ({bytes_per_sec}, eta {eta})",
    )
    .unwrap_or_else(|_| ProgressStyle::default_bar());
    bar.set_style(style);
    bar.enable_steady_tick(Duration::from_millis(200));
    bar
}

/// What a HEAD of an upload says.
#[derive(Debug, Clone, Copy)]
struct UploadState {
    offset: u64,
    length: u64,
}

/// The HTTP client of the service: its address, the caller's token, and the retry rules.
#[derive(Debug)]
struct Client {
    http: reqwest::Client,
    base: Url,
    token: String,
}

impl Client {
    fn new(server: &str, token: String) -> Result<Self> {
        let mut base = Url::parse(server)
            .with_context(|| format!("--server {server:?}: expected a URL like https://host"))?;
        if !matches!(base.scheme(), "http" | "https") {
            bail!("--server {server:?}: expected an http or https URL");
        }
        // So that API paths join below any path prefix the service is mounted at.
        if !base.path().ends_with('/') {
            base.set_path(&format!("{}/", base.path()));
        }
        let http = reqwest::Client::builder()
            .user_agent(concat!("curator/", env!("CARGO_PKG_VERSION")))
            .connect_timeout(Duration::from_secs(10))
            .read_timeout(Duration::from_secs(600))
            .build()
            .context("setting up the HTTP client")?;
        Ok(Self { http, base, token })
    }

    /// An API path (`api/v1/...`) under the server's address.
    fn api(&self, path: &str) -> Result<Url> {
        self.base
            .join(path)
            .with_context(|| format!("joining {path} to {}", self.base))
    }

    /// A location the server gave (usually an absolute path), resolved against its address.
    fn resolve(&self, location: &str) -> Result<Url> {
        self.base
            .join(location)
            .with_context(|| format!("the server gave an upload location {location:?}"))
    }

    fn request(&self, method: Method, url: &Url) -> RequestBuilder {
        self.http
            .request(method, url.clone())
            .bearer_auth(&self.token)
            .header("Tus-Resumable", TUS_VERSION)
    }

    /// Sends the request `build` makes, waiting out "too busy" answers; a failed connection is
    /// retried a couple of times when `retry_connection` (never for a PATCH, whose bytes may
    /// have arrived: the caller asks for the offset instead).
    async fn send(
        &self,
        build: impl Fn() -> RequestBuilder,
        retry_connection: bool,
    ) -> Result<Response> {
        let mut connection_failures = 0;
        let mut waited = Duration::ZERO;
        let mut busy_delay = Duration::from_millis(500);
        loop {
            let request = build().build().context("building a request")?;
            let url = request.url().clone();
            match self.http.execute(request).await {
                Ok(response) if response.status() == StatusCode::TOO_MANY_REQUESTS => {
                    let delay = retry_after(response.headers()).unwrap_or(busy_delay);
                    if waited + delay > BUSY_WAIT_LIMIT {
                        let error = api_error(response).await;
                        return Err(error.context(format!(
                            "the server stayed busy for {} s",
                            waited.as_secs()
                        )));
                    }
                    tracing::info!("the server is busy; waiting {} ms", delay.as_millis());
                    tokio::time::sleep(delay).await;
                    waited += delay;
                    busy_delay = (busy_delay * 2).min(Duration::from_secs(10));
                }
                Ok(response) => return Ok(response),
                Err(error) => {
                    let error = anyhow::Error::new(error).context(format!(
                        "cannot reach the server at {}",
                        url.origin().ascii_serialization()
                    ));
                    if !retry_connection || connection_failures >= CONNECTION_RETRY_DELAYS.len() {
                        return Err(error);
                    }
                    tracing::warn!("{error:#}; trying again");
                    tokio::time::sleep(CONNECTION_RETRY_DELAYS[connection_failures]).await;
                    connection_failures += 1;
                }
            }
        }
    }

    /// A JSON request to the API (`body` sent as JSON when given) and its JSON answer; `what`
    /// says in an error what was being done ("creating the contribution").
    async fn call_json<T: serde::de::DeserializeOwned>(
        &self,
        method: Method,
        path: &str,
        body: Option<&Value>,
        what: &str,
    ) -> Result<T> {
        let url = self.api(path)?;
        let response = self
            .send(
                || {
                    let request = self.request(method.clone(), &url);
                    match body {
                        Some(body) => request.json(body),
                        None => request,
                    }
                },
                true,
            )
            .await?;
        if !response.status().is_success() {
            return Err(api_error(response).await.context(what.to_string()));
        }
        response
            .json()
            .await
            .with_context(|| format!("reading the server's answer when {what}"))
    }

    async fn missing(&self, hashes: &[Sha256]) -> Result<Vec<MissingBlob>> {
        let body = json!({ "sha256": hashes });
        let answer: MissingAnswer = self
            .call_json(
                Method::POST,
                "api/v1/blobs/missing",
                Some(&body),
                "asking the server which files it lacks",
            )
            .await?;
        Ok(answer.missing)
    }

    /// Creates an upload for `file` and returns its address.
    async fn create_upload(&self, file: &LocalFile) -> Result<Url> {
        let url = self.api("api/v1/uploads")?;
        let metadata = format!(
            "filename {},sha256 {}",
            BASE64.encode(file.relative.as_bytes()),
            BASE64.encode(file.sha256.to_hex().as_bytes())
        );
        let response = self
            .send(
                || {
                    self.request(Method::POST, &url)
                        .header("Upload-Length", file.bytes)
                        .header("Upload-Metadata", &metadata)
                },
                true,
            )
            .await?;
        if response.status() != StatusCode::CREATED {
            return Err(api_error(response)
                .await
                .context(format!("starting the upload of {}", file.relative)));
        }
        let location = response
            .headers()
            .get(reqwest::header::LOCATION)
            .and_then(|v| v.to_str().ok())
            .with_context(|| {
                format!(
                    "starting the upload of {}: the server's answer has no Location",
                    file.relative
                )
            })?;
        self.resolve(location)
    }

    /// The server's durable offset of an upload, or `None` if the upload is gone.
    async fn head(&self, url: &Url, name: &str) -> Result<Option<UploadState>> {
        let response = self
            .send(|| self.request(Method::HEAD, url), true)
            .await
            .with_context(|| format!("asking how much of {name} the server has"))?;
        match response.status() {
            StatusCode::OK | StatusCode::NO_CONTENT => {
                let headers = response.headers();
                let state = offset_header(headers).and_then(|offset| {
                    let length = number_header(headers, "Upload-Length")?;
                    Ok(UploadState { offset, length })
                });
                state
                    .map(Some)
                    .with_context(|| format!("asking how much of {name} the server has"))
            }
            StatusCode::NOT_FOUND | StatusCode::GONE => Ok(None),
            _ => Err(api_error(response)
                .await
                .context(format!("asking how much of {name} the server has"))),
        }
    }

    /// Sends one chunk at `offset`, with its SHA-256 for the server to check.
    async fn patch(&self, url: &Url, offset: u64, chunk: &[u8]) -> Result<Response> {
        let checksum = format!(
            "sha256 {}",
            BASE64.encode(Sha256::of_bytes(chunk).as_bytes())
        );
        self.send(
            || {
                self.request(Method::PATCH, url)
                    .header("Content-Type", "application/offset+octet-stream")
                    .header("Upload-Offset", offset)
                    .header("Upload-Checksum", &checksum)
                    .body(chunk.to_vec())
            },
            false,
        )
        .await
    }

    /// The token's name and role (`GET /api/v1/me`).
    async fn whoami(&self) -> Result<(String, String)> {
        let me: Value = self
            .call_json(Method::GET, "api/v1/me", None, "checking the token")
            .await?;
        let field = |key: &str| me[key].as_str().unwrap_or_default().to_string();
        Ok((field("name"), field("role")))
    }

    /// Creates the contribution from every file's path and hash; returns the server's answer.
    async fn create_contribution(&self, kind: &str, files: &[LocalFile]) -> Result<Value> {
        let listed: Vec<Value> = files
            .iter()
            .map(|f| json!({"path": f.relative, "sha256": f.sha256}))
            .collect();
        let body = json!({"kind": kind, "files": listed});
        self.call_json(
            Method::POST,
            "api/v1/contributions",
            Some(&body),
            "creating the contribution",
        )
        .await
    }
}

fn number_header(headers: &HeaderMap, name: &str) -> Result<u64> {
    let value = headers
        .get(name)
        .with_context(|| format!("no {name} header"))?;
    value
        .to_str()
        .ok()
        .and_then(|v| v.trim().parse().ok())
        .with_context(|| format!("{name} is {value:?}, expected a byte count"))
}

fn offset_header(headers: &HeaderMap) -> Result<u64> {
    number_header(headers, "Upload-Offset")
}

/// `Retry-After` in seconds, capped so that one answer cannot stall a run.
fn retry_after(headers: &HeaderMap) -> Option<Duration> {
    let seconds: u64 = headers
        .get(RETRY_AFTER)?
        .to_str()
        .ok()?
        .trim()
        .parse()
        .ok()?;
    Some(Duration::from_secs(seconds.clamp(1, 30)))
}

/// An error answer as `server: <message> (<code>, HTTP <status>)`.
async fn api_error(response: Response) -> anyhow::Error {
    #[derive(Deserialize)]
    struct Body {
        error: Detail,
    }
    #[derive(Deserialize)]
    struct Detail {
        code: String,
        message: String,
    }
    let status = response.status();
    let text = response.text().await.unwrap_or_default();
    match serde_json::from_str::<Body>(&text) {
        Ok(body) => anyhow!(
            "server: {} ({}, HTTP {})",
            body.error.message,
            body.error.code,
            status.as_u16()
        ),
        Err(_) => {
            let excerpt: String = text.trim().chars().take(200).collect();
            if excerpt.is_empty() {
                anyhow!("server: HTTP {status}")
            } else {
                anyhow!("server: HTTP {status}: {excerpt}")
            }
        }
    }
}

/// The fields of the service's answer that the text output shows.
#[derive(Debug, Default, Deserialize)]
#[serde(default)]
struct ContributionAnswer {
    contribution: Option<Contribution>,
    files: Vec<FileVerdict>,
    accepted: u64,
    duplicates: u64,
    rejected: u64,
    findings: Vec<Finding>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(default)]
struct Contribution {
    id: i64,
    state: String,
}

#[derive(Debug, Default, Deserialize)]
#[serde(default)]
struct FileVerdict {
    path: String,
    verdict: String,
    reason: Option<String>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(default)]
struct Finding {
    code: String,
    severity: String,
    message: String,
    /// The submitted file it is about, when it is about one.
    path: Option<String>,
}

fn print_answer(
    mut answer: Value,
    report: &UploadReport,
    files: usize,
    total_bytes: u64,
    json: bool,
) -> Result<ExitCode> {
    let parsed: ContributionAnswer = serde_json::from_value(answer.clone())
        .context("reading the server's answer to the contribution")?;
    let rejected = parsed.rejected > 0 || parsed.files.iter().any(|f| f.verdict == "rejected");
    if json {
        let Some(object) = answer.as_object_mut() else {
            bail!("the server's answer to the contribution is not a JSON object");
        };
        object.insert("upload".into(), serde_json::to_value(report)?);
        write_stdout(&format!("{}\n", serde_json::to_string(&answer)?))?;
        return Ok(crate::exit_for(!rejected));
    }
    let mut out = String::new();
    for file in parsed.files.iter().filter(|f| f.verdict == "rejected") {
        let _ = writeln!(
            out,
            "rejected {}: {}",
            file.path,
            file.reason.as_deref().unwrap_or("no reason given")
        );
    }
    let ignored: Vec<&FileVerdict> = parsed
        .files
        .iter()
        .filter(|f| f.verdict == "ignored")
        .collect();
    for file in &ignored {
        let _ = writeln!(
            out,
            "ignored {}: {}",
            file.path,
            file.reason.as_deref().unwrap_or("not a contribution")
        );
    }
    let _ = writeln!(
        out,
        "{files} files: {} accepted, {} duplicate, {} rejected; uploaded {:.1} MB of {:.1} MB, \
         {} already on the server, resumed {} uploads",
        parsed.accepted,
        parsed.duplicates,
        parsed.rejected,
        report.uploaded_bytes as f64 / 1e6,
        total_bytes as f64 / 1e6,
        report.skipped,
        report.resumed.len()
    );
    match &parsed.contribution {
        Some(contribution) => {
            let _ = writeln!(
                out,
                "contribution {}: {}",
                contribution.id,
                if contribution.state.is_empty() {
                    "state not given"
                } else {
                    &contribution.state
                }
            );
        }
        None => out.push_str("no contribution: nothing new to store\n"),
    }
    for finding in &parsed.findings {
        let about = finding
            .path
            .as_deref()
            .map(|p| format!(" {p}"))
            .unwrap_or_default();
        let _ = writeln!(
            out,
            "finding {} {}{about}: {}",
            finding.severity, finding.code, finding.message
        );
    }
    write_stdout(&out)?;
    Ok(crate::exit_for(!rejected))
}

/// Writes the results; a closed pipe (`curator submit … | head`) is the reader's choice.
fn write_stdout(text: &str) -> Result<()> {
    let mut stdout = std::io::stdout().lock();
    match stdout
        .write_all(text.as_bytes())
        .and_then(|()| stdout.flush())
    {
        Err(error) if error.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(error).context("writing the report")
        }
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn walk_skips_clutter_sorts_and_refuses_links() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path();
        std::fs::create_dir_all(root.join("v01/sighted/prd001")).unwrap();
        std::fs::create_dir_all(root.join(".git")).unwrap();
        std::fs::write(root.join("v01/sighted/prd001/b.jpg"), b"b").unwrap();
        std::fs::write(root.join("v01/sighted/prd001/a.jpg"), b"a").unwrap();
        std::fs::write(root.join("v01/volunteer.toml"), b"").unwrap();
        std::fs::write(root.join("v01/.DS_Store"), b"x").unwrap();
        std::fs::write(root.join("Thumbs.db"), b"x").unwrap();
        std::fs::write(root.join(".git/config"), b"x").unwrap();
        let found: Vec<String> = walk(root).unwrap().into_iter().map(|(_, r)| r).collect();
        assert_eq!(
            found,
            [
                "v01/sighted/prd001/a.jpg",
                "v01/sighted/prd001/b.jpg",
                "v01/volunteer.toml"
            ]
        );
        let hashed = hash_files(walk(root).unwrap(), 3).unwrap();
        assert_eq!(hashed[0].sha256, Sha256::of_bytes(b"a"));
        assert_eq!(hashed[1].bytes, 1);

        #[cfg(unix)]
        {
            std::os::unix::fs::symlink(
                root.join("v01/sighted/prd001/a.jpg"),
                root.join("v01/sighted/prd001/c.jpg"),
            )
            .unwrap();
            let error = walk(root).unwrap_err().to_string();
            assert!(error.contains("c.jpg is a symbolic link"), "{error}");
        }
    }

    #[test]
    fn server_addresses_keep_their_prefix() {
        let client = Client::new("http://127.0.0.1:9/curator", "t".into()).unwrap();
        assert_eq!(
            client.api("api/v1/uploads").unwrap().as_str(),
            "http://127.0.0.1:9/curator/api/v1/uploads"
        );
        assert_eq!(
            client.resolve("/api/v1/uploads/7").unwrap().as_str(),
            "http://127.0.0.1:9/api/v1/uploads/7"
        );
        assert!(Client::new("ftp://example.invalid", "t".into()).is_err());
    }
}
