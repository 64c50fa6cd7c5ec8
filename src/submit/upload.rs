//! The tus 1.0 upload of the contents the service lacks: each file created once or resumed
//! from the offset the server reports (HEAD first), sent in chunks with their checksum, and
//! the run's figures for the report.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::time::Duration;

use anyhow::{Context, Result, anyhow, bail};
use curator_schema::Sha256;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use reqwest::{StatusCode, Url};
use serde::Serialize;

use super::client::{CHECKSUM_MISMATCH, CONNECTION_RETRY_DELAYS, Client, api_error, offset_header};
use super::walk::LocalFile;

/// What the upload phase did, as `--json` reports it under `"upload"`.
#[derive(Debug, Default, Serialize)]
pub(super) struct UploadReport {
    /// Files whose content was sent in this run.
    pub(super) files: usize,
    /// Bytes the server acknowledged in this run.
    pub(super) uploaded_bytes: u64,
    /// Files whose content the server had already.
    pub(super) skipped: usize,
    /// Unfinished uploads continued, with the offset the server had kept.
    pub(super) resumed: Vec<Resumed>,
}

#[derive(Debug, Serialize)]
pub(super) struct Resumed {
    pub(super) path: String,
    pub(super) from_offset: u64,
}

/// Asks which contents the server lacks and uploads those, each once.
pub(super) async fn upload_missing(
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
    if !crate::output::stderr_is_terminal() || total == 0 {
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
