//! The upload store: resumable uploads kept in the store's `uploads/` folder until a
//! submission turns them into blobs. The protocol that fills it (tus, with its headers and
//! status codes) is the service's; this module only keeps the files and the rules about them.
//!
//! An upload lives in `<store>/uploads/<id>/`: `info.json` (written once, before the upload is
//! announced) and `data`, the bytes received so far. An append writes to `data` and syncs it
//! before it returns, so an acknowledged append survives a crash; the offset is the length of
//! `data`. When the last byte arrives, the whole file is hashed and checked against the SHA-256
//! the client declared, and a `sha256` file marks it complete. A complete upload is not yet a
//! blob: it becomes one when a contribution names it and the ingest stores it (staged, synced,
//! renamed), so a half-upload can never be mistaken for one.

use std::collections::HashMap;
use std::fmt::Display;
use std::fs::{self, File};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, SystemTime};

use curator_schema::layout;
use curator_schema::{Hasher, Sha256};
use futures_util::{Stream, StreamExt};
use serde::{Deserialize, Serialize};

/// A failure of the upload store, one variant per answer a client can act on.
#[derive(Debug, thiserror::Error)]
pub enum UploadError {
    #[error("no upload {id} of this owner (it may have expired or been removed)")]
    NotFound { id: String },
    #[error("upload {id} was removed while it was being finished")]
    Removed { id: String },
    #[error("the owner already has {limit} uploads in progress, the limit")]
    TooMany { limit: usize },
    #[error("the file is {length} bytes, more than the limit of {limit} bytes")]
    TooLarge { length: u64, limit: u64 },
    #[error(
        "the owner already has {uploads} uploads of {bytes} bytes waiting to be submitted; the \
         limits are {max_uploads} uploads and {max_bytes} bytes"
    )]
    Quota {
        uploads: usize,
        bytes: u64,
        max_uploads: usize,
        max_bytes: u64,
    },
    #[error("another append to upload {id} is still in progress")]
    Busy { id: String },
    #[error("upload {id} is already complete")]
    Complete { id: String },
    #[error("the checksum given for the bytes cannot be used: {0}")]
    Checksum(ChecksumError),
    #[error("the append starts at offset {claimed} but the upload has {start} bytes")]
    OffsetMismatch { claimed: u64, start: u64 },
    #[error("the append goes past the upload's length of {length} bytes")]
    BeyondLength { length: u64 },
    #[error(
        "the {written} bytes appended at offset {start} do not have the SHA-256 given; they were dropped"
    )]
    ChunkMismatch { written: u64, start: u64 },
    #[error(
        "the uploaded content has SHA-256 {found}, not the {declared} declared; the upload was removed"
    )]
    ContentMismatch { found: Sha256, declared: Sha256 },
    #[error("the bytes of the append ended before they were complete")]
    BodyIncomplete,
    #[error("{action} upload {id}: {source}")]
    Io {
        action: &'static str,
        id: String,
        source: io::Error,
    },
}

/// A checksum of an append that could not be read, found by the adapter that parsed it and
/// reported when the append reaches the point where it would have been checked.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ChecksumError {
    #[error("algorithm {0:?} is not supported; use sha256")]
    Algorithm(String),
    #[error("expected the base64 of a 32-byte SHA-256 digest")]
    Format,
}

/// The limits an upload store enforces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UploadLimits {
    /// Largest upload accepted, bytes.
    pub max_upload_bytes: u64,
    /// Appends (or creations with bytes) one owner may have in progress at once.
    pub max_concurrent: usize,
    /// Unfinished uploads untouched for this long are removed; zero keeps them.
    pub expiry: Duration,
    /// Uploads one owner may hold at once, finished or not, until a submission uses them up.
    pub max_pending_uploads: usize,
    /// Their declared lengths added up, bytes: what one owner may make the server keep.
    pub max_pending_bytes: u64,
}

/// What is known of one upload, as `info.json` holds it.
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

/// One upload as the store knows it.
#[derive(Debug, Clone)]
pub struct Entry {
    info: Info,
    /// Set once every byte arrived and the content was hashed.
    complete: Option<Sha256>,
    /// Held by the append in progress.
    busy: Arc<tokio::sync::Mutex<()>>,
    /// The bytes on disk that an append has synced (or that were there at start): what a
    /// client may resume from, even while another append is still writing past it.
    synced: Arc<std::sync::atomic::AtomicU64>,
}

/// Held while an append to an upload is in progress.
#[derive(Debug)]
pub struct Busy {
    _guard: tokio::sync::OwnedMutexGuard<()>,
}

impl Entry {
    pub fn id(&self) -> &str {
        &self.info.id
    }

    /// The bytes received and synced so far: while an append is in progress, the bytes it has
    /// written but not yet synced are not counted.
    pub fn synced_offset(&self) -> u64 {
        self.synced.load(std::sync::atomic::Ordering::Acquire)
    }

    /// The length declared at creation, bytes.
    pub fn length(&self) -> u64 {
        self.info.length
    }

    /// The content's SHA-256 once the upload is complete.
    pub fn complete(&self) -> Option<Sha256> {
        self.complete
    }

    /// Waits for the append in progress, if any, and holds the upload.
    pub async fn hold(&self) -> Busy {
        Busy {
            _guard: Arc::clone(&self.busy).lock_owned().await,
        }
    }

    /// Holds the upload, or says that an append is in progress.
    pub fn try_hold(&self) -> Result<Busy, UploadError> {
        Arc::clone(&self.busy)
            .try_lock_owned()
            .map(|guard| Busy { _guard: guard })
            .map_err(|_| UploadError::Busy {
                id: self.info.id.clone(),
            })
    }
}

/// An upload to create.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NewUpload {
    pub owner: String,
    pub length: u64,
    pub filename: Option<String>,
    pub declared: Option<Sha256>,
}

/// The uploads by id, and by owner and content (declared or hashed) for the lookups of
/// submissions and resumption.
#[derive(Debug, Default)]
struct Table {
    by_id: HashMap<String, Entry>,
    by_content: HashMap<(String, Sha256), Vec<String>>,
    /// Per owner: how many uploads it holds and their declared lengths added up.
    held: HashMap<String, (usize, u64)>,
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
        let held = self.held.entry(entry.info.owner.clone()).or_default();
        held.0 += 1;
        held.1 = held.1.saturating_add(entry.info.length);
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
        if let Some(held) = self.held.get_mut(&entry.info.owner) {
            held.0 = held.0.saturating_sub(1);
            held.1 = held.1.saturating_sub(entry.info.length);
            if held.0 == 0 {
                self.held.remove(&entry.info.owner);
            }
        }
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
    limits: UploadLimits,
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

/// A new upload id: 16 random bytes in hex.
fn new_id() -> io::Result<String> {
    let mut bytes = [0u8; 16];
    getrandom::fill(&mut bytes).map_err(io::Error::other)?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

/// Releases an owner's in-flight slot when dropped.
#[derive(Debug)]
pub struct Slot<'a> {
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
    /// Opens `<root>/uploads`, forgetting folders of uploads whose creation never finished, and
    /// finishing those found whole.
    pub fn open(root: &Path, limits: UploadLimits) -> io::Result<Self> {
        let dir = layout::uploads_dir(root);
        fs::create_dir_all(&dir)?;
        let entries = Self::read_entries(&dir)?;
        let whole: Vec<String> = entries
            .by_id
            .values()
            .filter(|e| {
                e.complete.is_none()
                    && fs::metadata(layout::upload_data(&dir, &e.info.id))
                        .is_ok_and(|m| m.len() == e.info.length)
            })
            .map(|e| e.info.id.clone())
            .collect();
        let uploads = Self {
            dir,
            limits: UploadLimits {
                max_concurrent: limits.max_concurrent.max(1),
                ..limits
            },
            entries: Mutex::new(entries),
            in_flight: Mutex::default(),
        };
        // Uploads that received their last byte but were not marked complete before a crash.
        for id in whole {
            if let Err(error) = uploads.finish(&id) {
                tracing::warn!(upload = %id, %error, "an upload found whole could not be finished");
            }
        }
        Ok(uploads)
    }

    fn read_entries(dir: &Path) -> io::Result<Table> {
        let mut entries = Table::default();
        for item in fs::read_dir(dir)? {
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
            let info: Info = match fs::read(layout::upload_info(dir, &name))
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
            let complete = fs::read_to_string(layout::upload_sha256(dir, &name))
                .ok()
                .and_then(|text| text.trim().parse().ok());
            // Bytes written by an append that was never acknowledged are kept: the client asks
            // for the offset before it goes on, and the whole content is hashed at the end.
            let on_disk = fs::metadata(layout::upload_data(dir, &name)).map_or(0, |m| m.len());
            entries.insert(Entry {
                info,
                complete,
                busy: Arc::default(),
                synced: Arc::new(std::sync::atomic::AtomicU64::new(on_disk)),
            });
        }
        Ok(entries)
    }

    /// Whether the uploads folder can be written to.
    pub fn writable(&self) -> bool {
        tempfile::NamedTempFile::with_prefix_in(".ready-", &self.dir).is_ok()
    }

    /// Largest upload accepted, bytes.
    pub fn max_upload_bytes(&self) -> u64 {
        self.limits.max_upload_bytes
    }

    /// Refuses an upload longer than the limit.
    pub fn check_length(&self, length: u64) -> Result<(), UploadError> {
        if length > self.limits.max_upload_bytes {
            return Err(UploadError::TooLarge {
                length,
                limit: self.limits.max_upload_bytes,
            });
        }
        Ok(())
    }

    /// Refuses an upload that would take `owner` past its pending uploads or bytes.
    pub fn check_quota(&self, owner: &str, length: u64) -> Result<(), UploadError> {
        let (uploads, bytes) = self.entries().held.get(owner).copied().unwrap_or_default();
        if uploads >= self.limits.max_pending_uploads
            || bytes.saturating_add(length) > self.limits.max_pending_bytes
        {
            return Err(UploadError::Quota {
                uploads,
                bytes,
                max_uploads: self.limits.max_pending_uploads,
                max_bytes: self.limits.max_pending_bytes,
            });
        }
        Ok(())
    }

    fn entries(&self) -> std::sync::MutexGuard<'_, Table> {
        self.entries.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn io_error(action: &'static str, id: &str) -> impl FnOnce(io::Error) -> UploadError {
        let id = id.to_string();
        move |source| UploadError::Io { action, id, source }
    }

    /// The bytes of upload `id` received and synced so far.
    pub fn offset(&self, id: &str) -> Result<u64, UploadError> {
        fs::metadata(layout::upload_data(&self.dir, id))
            .map(|m| m.len())
            .map_err(Self::io_error("measuring", id))
    }

    /// The upload `id` if `owner` may see it.
    pub fn entry(&self, owner: &str, id: &str) -> Result<Entry, UploadError> {
        let entries = self.entries();
        match entries.by_id.get(id) {
            Some(entry) if entry.info.owner == owner => Ok(entry.clone()),
            _ => Err(UploadError::NotFound { id: id.to_string() }),
        }
    }

    /// One of `owner`'s in-flight slots, until the slot is dropped.
    pub fn take_slot(&self, owner: &str) -> Result<Slot<'_>, UploadError> {
        let mut in_flight = self.in_flight.lock().unwrap_or_else(|e| e.into_inner());
        let n = in_flight.entry(owner.to_string()).or_insert(0);
        if *n >= self.limits.max_concurrent {
            return Err(UploadError::TooMany {
                limit: self.limits.max_concurrent,
            });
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
            .map(|e| layout::upload_data(&self.dir, &e.info.id))
    }

    /// `owner`'s unfinished upload declared as `sha256`, to resume.
    pub fn resumable(&self, owner: &str, sha256: &Sha256) -> Option<Resumable> {
        // The one furthest along, if several, by its synced bytes (what a client may resume
        // from).
        self.entries()
            .with_content(owner, sha256)
            .into_iter()
            .filter(|e| e.complete.is_none() && e.info.declared.as_ref() == Some(sha256))
            .map(|e| Resumable {
                id: e.info.id.clone(),
                offset: e.synced_offset(),
            })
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

    /// Forgets the upload `id` and removes its folder.
    pub fn remove(&self, id: &str) {
        self.entries().remove(id);
        let path = layout::upload_dir(&self.dir, id);
        // Renamed first so that a crash half-way leaves a dot folder, removed at the next start.
        let trash = self.dir.join(format!(".removed-{id}"));
        let result = fs::rename(&path, &trash).and_then(|()| fs::remove_dir_all(&trash));
        if let Err(error) = result
            && path.exists()
        {
            tracing::warn!(upload = id, %error, "could not remove an upload");
        }
    }

    /// Whether uploads expire (an expiry of zero keeps them until submitted or removed).
    pub fn expire(&self) -> bool {
        !self.limits.expiry.is_zero()
    }

    /// When upload `id` expires: the configured expiry after it was last written to (each
    /// append moves it on). `None` when uploads do not expire or `id` is unknown.
    pub fn expires(&self, id: &str) -> Option<std::time::SystemTime> {
        if !self.expire() {
            return None;
        }
        let touched = fs::metadata(layout::upload_data(&self.dir, id))
            .and_then(|m| m.modified())
            .ok()?;
        touched.checked_add(self.limits.expiry)
    }

    /// Removes uploads untouched for longer than the configured expiry.
    pub fn remove_expired(&self) {
        if self.limits.expiry.is_zero() {
            return;
        }
        let ids: Vec<String> = self.entries().by_id.keys().cloned().collect();
        for id in ids {
            let touched =
                fs::metadata(layout::upload_data(&self.dir, &id)).and_then(|m| m.modified());
            let old = touched
                .ok()
                .and_then(|t| t.elapsed().ok())
                .is_some_and(|age| age > self.limits.expiry);
            if old {
                tracing::info!(upload = %id, "removing an expired upload");
                self.remove(&id);
            }
        }
    }

    /// Creates an upload and returns its id: its folder is complete (info and empty data)
    /// before it is renamed into place and announced. Nothing is synced yet: an upload lost to
    /// a crash before its first append is simply created again, and the first append makes the
    /// folder durable. Blocking: call it off the async threads.
    pub fn create(&self, new: NewUpload) -> Result<String, UploadError> {
        self.check_quota(&new.owner, new.length)?;
        let id = new_id().map_err(Self::io_error("naming", "(new)"))?;
        let info = Info {
            id: id.clone(),
            owner: new.owner,
            length: new.length,
            filename: new.filename,
            declared: new.declared,
            created_unix_s: unix_now(),
        };
        let staging = self.dir.join(format!(".new-{id}"));
        let created = (|| -> io::Result<()> {
            fs::create_dir(&staging)?;
            let bytes = serde_json::to_vec_pretty(&info).map_err(io::Error::other)?;
            fs::write(staging.join("info.json"), bytes)?;
            File::create(staging.join("data"))?;
            fs::rename(&staging, layout::upload_dir(&self.dir, &id))
        })();
        created.map_err(Self::io_error("creating", &id))?;
        self.entries().insert(Entry {
            info,
            complete: None,
            busy: Arc::default(),
            synced: Arc::default(),
        });
        Ok(id)
    }

    /// Hashes a fully received upload and marks it complete, or removes it when its content is
    /// not what was declared. Blocking: call it off the async threads.
    pub fn finish(&self, id: &str) -> Result<Sha256, UploadError> {
        let entry = self
            .entries()
            .by_id
            .get(id)
            .cloned()
            .ok_or_else(|| UploadError::Removed { id: id.to_string() })?;
        let (sha256, _) = File::open(layout::upload_data(&self.dir, id))
            .and_then(Sha256::of_reader)
            .map_err(Self::io_error("hashing", id))?;
        if let Some(declared) = entry.info.declared
            && declared != sha256
        {
            self.remove(id);
            return Err(UploadError::ContentMismatch {
                found: sha256,
                declared,
            });
        }
        // The mark needs no sync: an upload found whole without it is hashed again at start.
        write_atomically(
            &layout::upload_sha256(&self.dir, id),
            format!("{sha256}\n").as_bytes(),
        )
        .map_err(Self::io_error("marking complete", id))?;
        self.entries().set_complete(id, sha256);
        tracing::info!(upload = id, %sha256, bytes = entry.info.length, "upload complete");
        Ok(sha256)
    }
}

/// Appends `body` to `entry` at `claimed`, syncs it, and finishes the upload when it is whole.
/// Returns the new offset. `checksum` is the SHA-256 the bytes must have, if one was given, or
/// why the one given could not be read (reported where it would have been checked). The
/// caller holds the entry ([`Entry::hold`]).
pub async fn append<S, B, E>(
    uploads: &Arc<Uploads>,
    entry: &Entry,
    claimed: u64,
    checksum: Result<Option<[u8; 32]>, ChecksumError>,
    body: S,
) -> Result<u64, UploadError>
where
    S: Stream<Item = Result<B, E>>,
    B: AsRef<[u8]>,
    E: Display,
{
    let id = entry.info.id.as_str();
    if entry.complete.is_some()
        || uploads
            .entries()
            .by_id
            .get(id)
            .is_some_and(|e| e.complete.is_some())
    {
        return Err(UploadError::Complete { id: id.to_string() });
    }
    let checksum = checksum.map_err(UploadError::Checksum)?;
    let path = layout::upload_data(&uploads.dir, id);
    let start = entry.synced_offset();
    if uploads.offset(id)? > start {
        // An append dropped half-way (its request timed out or was cancelled) wrote bytes it
        // never synced nor acknowledged: they go, so the file and the offset agree again.
        let file = fs::OpenOptions::new()
            .write(true)
            .open(&path)
            .map_err(Uploads::io_error("opening", id))?;
        file.set_len(start)
            .and_then(|()| file.sync_data())
            .map_err(Uploads::io_error("cutting back", id))?;
    }
    if claimed != start {
        return Err(UploadError::OffsetMismatch { claimed, start });
    }
    let length = entry.info.length;
    let mut file = tokio::fs::OpenOptions::new()
        .append(true)
        .open(&path)
        .await
        .map_err(Uploads::io_error("opening", id))?;
    let mut hasher = Hasher::new();
    let mut written = 0u64;
    let mut stream = std::pin::pin!(body);
    let mut failure: Option<UploadError> = None;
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
        let chunk = chunk.as_ref();
        if start + written + chunk.len() as u64 > length {
            failure = Some(UploadError::BeyondLength { length });
            break;
        }
        if checksum.is_some() {
            hasher.update(chunk);
        }
        if let Err(source) = tokio::io::AsyncWriteExt::write_all(&mut file, chunk).await {
            failure = Some(Uploads::io_error("writing", id)(source));
            break;
        }
        written += chunk.len() as u64;
    }
    let mismatch = checksum.is_some_and(|expected| {
        failure.is_none() && !cut && hasher.finish().0.as_bytes() != &expected
    });
    // Bytes that cannot be vouched for are dropped: those of a refused append, and those of a
    // cut one whose checksum could not be checked. A cut append without a checksum keeps what
    // arrived, so the client resumes from there.
    let keep = failure.is_none() && !mismatch && !(cut && checksum.is_some());
    let file = file.into_std().await;
    let first_bytes = keep && start == 0 && written > 0;
    let upload_dir = layout::upload_dir(&uploads.dir, id);
    let uploads_dir = uploads.dir.clone();
    tokio::task::spawn_blocking(move || -> io::Result<()> {
        if !keep {
            file.set_len(start)?;
        }
        file.sync_data()?;
        if first_bytes {
            // The upload's folder becomes durable with its first acknowledged bytes.
            sync_dir(&upload_dir)?;
            sync_dir(&uploads_dir)?;
        }
        Ok(())
    })
    .await
    .map_err(io::Error::other)
    .and_then(|synced| synced)
    .map_err(Uploads::io_error("syncing", id))?;
    let durable = if keep { start + written } else { start };
    entry
        .synced
        .store(durable, std::sync::atomic::Ordering::Release);
    if let Some(error) = failure {
        return Err(error);
    }
    if mismatch {
        return Err(UploadError::ChunkMismatch { written, start });
    }
    if cut {
        return Err(UploadError::BodyIncomplete);
    }
    let offset = start + written;
    if offset == length {
        let id = id.to_string();
        let finishing = Arc::clone(uploads);
        tokio::task::spawn_blocking(move || finishing.finish(&id))
            .await
            .map_err(|e| Uploads::io_error("finishing", &entry.info.id)(io::Error::other(e)))??;
    }
    Ok(offset)
}

/// Receives a whole file whose length is not known beforehand (a file sent by a plain form,
/// or one the server writes for its caller, such as a journey's manifest) and makes it a
/// complete upload of `owner`: written to a dot file of the uploads folder, at most
/// `max_upload_bytes`, then moved into a new upload, synced and hashed. Gives the upload's id
/// and its content's SHA-256. A body that ends early or goes past the limit leaves nothing
/// behind.
pub async fn receive_whole<S, B, E>(
    uploads: &Arc<Uploads>,
    owner: &str,
    filename: Option<String>,
    body: S,
) -> Result<(String, Sha256), UploadError>
where
    S: Stream<Item = Result<B, E>>,
    B: AsRef<[u8]>,
    E: Display,
{
    let name = new_id().map_err(Uploads::io_error("naming", "(new)"))?;
    let incoming = uploads.dir.join(format!(".incoming-{name}"));
    let received = receive_into(uploads, &incoming, body).await;
    let length = match received {
        Ok(length) => length,
        Err(error) => {
            let _ = tokio::fs::remove_file(&incoming).await;
            return Err(error);
        }
    };
    let new = NewUpload {
        owner: owner.to_string(),
        length,
        filename,
        declared: None,
    };
    let id = match create(uploads, new).await {
        Ok(id) => id,
        Err(error) => {
            let _ = tokio::fs::remove_file(&incoming).await;
            return Err(error);
        }
    };
    let moving = Arc::clone(uploads);
    let moved_id = id.clone();
    let finished = tokio::task::spawn_blocking(move || -> Result<Sha256, UploadError> {
        let data = layout::upload_data(&moving.dir, &moved_id);
        let upload_dir = layout::upload_dir(&moving.dir, &moved_id);
        (|| -> io::Result<()> {
            fs::rename(&incoming, &data)?;
            sync_dir(&upload_dir)?;
            sync_dir(&moving.dir)
        })()
        .map_err(Uploads::io_error("moving in", &moved_id))?;
        if let Some(entry) = moving.entries().by_id.get(&moved_id) {
            entry
                .synced
                .store(length, std::sync::atomic::Ordering::Release);
        }
        moving.finish(&moved_id)
    })
    .await
    .map_err(|e| Uploads::io_error("finishing", &id)(io::Error::other(e)))?;
    match finished {
        Ok(sha256) => Ok((id, sha256)),
        Err(error) => {
            uploads.remove(&id);
            Err(error)
        }
    }
}

/// Writes `body` to `path`, synced, refusing more than `max_upload_bytes`; gives its length.
async fn receive_into<S, B, E>(uploads: &Uploads, path: &Path, body: S) -> Result<u64, UploadError>
where
    S: Stream<Item = Result<B, E>>,
    B: AsRef<[u8]>,
    E: Display,
{
    let limit = uploads.limits.max_upload_bytes;
    let mut file = tokio::fs::File::create(path)
        .await
        .map_err(Uploads::io_error("creating", "(incoming)"))?;
    let mut written = 0u64;
    let mut stream = std::pin::pin!(body);
    while let Some(chunk) = stream.next().await {
        let chunk = match chunk {
            Ok(chunk) => chunk,
            Err(error) => {
                tracing::info!(%error, written, "a file's body ended early");
                return Err(UploadError::BodyIncomplete);
            }
        };
        let chunk = chunk.as_ref();
        written += chunk.len() as u64;
        if written > limit {
            return Err(UploadError::TooLarge {
                length: written,
                limit,
            });
        }
        tokio::io::AsyncWriteExt::write_all(&mut file, chunk)
            .await
            .map_err(Uploads::io_error("writing", "(incoming)"))?;
    }
    file.sync_all()
        .await
        .map_err(Uploads::io_error("syncing", "(incoming)"))?;
    Ok(written)
}

/// The complete upload `id` of `owner`: its content's SHA-256 and the file name it was sent
/// with; `None` when there is no such upload or it is not complete yet.
pub fn complete_upload(
    uploads: &Uploads,
    owner: &str,
    id: &str,
) -> Option<(Sha256, Option<String>)> {
    let entry = uploads.entry(owner, id).ok()?;
    Some((entry.complete?, entry.info.filename.clone()))
}

/// Creates an upload off the async threads; see [`Uploads::create`].
pub async fn create(uploads: &Arc<Uploads>, new: NewUpload) -> Result<String, UploadError> {
    let creating = Arc::clone(uploads);
    tokio::task::spawn_blocking(move || creating.create(new))
        .await
        .map_err(|e| Uploads::io_error("creating", "(new)")(io::Error::other(e)))?
}

#[cfg(test)]
mod tests;
