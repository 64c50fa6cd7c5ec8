//! The HTTP client of the curation service: the API's JSON calls and tus's requests (create,
//! HEAD, PATCH), with the retry rules: a failed connection is retried a couple of times with
//! short pauses, "too busy" answers are waited out up to a limit.

use std::time::Duration;

use anyhow::{Context, Result, anyhow, bail};
use base64::Engine as _;
use base64::engine::general_purpose::STANDARD as BASE64;
use curator_schema::Sha256;
use reqwest::header::{HeaderMap, RETRY_AFTER};
use reqwest::{Method, RequestBuilder, Response, StatusCode, Url};
use serde_json::Value;

use super::walk::LocalFile;
use curator_ops::wire::{
    ErrorBody, Me, MissingAnswer, MissingBlob, MissingRequest, SubmissionBody, SubmittedFile,
};

const TUS_VERSION: &str = "1.0.0";
/// Pauses before the retries of a request whose connection failed; then the run gives up.
pub(super) const CONNECTION_RETRY_DELAYS: [Duration; 2] =
    [Duration::from_millis(300), Duration::from_millis(1000)];
/// How long a run waits in total on "too many concurrent uploads" answers before giving up.
const BUSY_WAIT_LIMIT: Duration = Duration::from_secs(120);
/// tus's status for a chunk whose `Upload-Checksum` does not match its bytes.
pub(super) const CHECKSUM_MISMATCH: u16 = 460;

/// What a HEAD of an upload says.
#[derive(Debug, Clone, Copy)]
pub(super) struct UploadState {
    pub(super) offset: u64,
    pub(super) length: u64,
}

/// The HTTP client of the service: its address, the caller's token, and the retry rules.
#[derive(Debug)]
pub(super) struct Client {
    http: reqwest::Client,
    base: Url,
    token: String,
}

impl Client {
    pub(super) fn new(server: &str, token: String) -> Result<Self> {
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
    pub(super) fn resolve(&self, location: &str) -> Result<Url> {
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

    pub(super) async fn missing(&self, hashes: &[Sha256]) -> Result<Vec<MissingBlob>> {
        let body = serde_json::to_value(MissingRequest {
            sha256: hashes.iter().map(Sha256::to_hex).collect(),
        })?;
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
    pub(super) async fn create_upload(&self, file: &LocalFile) -> Result<Url> {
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
    pub(super) async fn head(&self, url: &Url, name: &str) -> Result<Option<UploadState>> {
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
    pub(super) async fn patch(&self, url: &Url, offset: u64, chunk: &[u8]) -> Result<Response> {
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
    pub(super) async fn whoami(&self) -> Result<(String, String)> {
        let me: Me = self
            .call_json(Method::GET, "api/v1/me", None, "checking the token")
            .await?;
        Ok((me.name, me.role))
    }

    /// Creates the contribution from every file's path and hash; returns the server's answer.
    pub(super) async fn create_contribution(
        &self,
        kind: &str,
        files: &[LocalFile],
    ) -> Result<Value> {
        let body = serde_json::to_value(SubmissionBody {
            kind: kind.to_owned(),
            files: files
                .iter()
                .map(|f| SubmittedFile {
                    path: f.relative.clone(),
                    sha256: f.sha256.to_hex(),
                })
                .collect(),
        })?;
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

pub(super) fn offset_header(headers: &HeaderMap) -> Result<u64> {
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
pub(super) async fn api_error(response: Response) -> anyhow::Error {
    let status = response.status();
    let text = response.text().await.unwrap_or_default();
    match serde_json::from_str::<ErrorBody>(&text) {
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

#[cfg(test)]
mod tests {
    use super::*;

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
