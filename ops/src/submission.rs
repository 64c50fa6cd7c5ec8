//! Ingest-and-check a contribution from uploaded blobs: the files a client names (path and
//! SHA-256, each already in the store or among the caller's complete uploads) are laid out as
//! the folder they came from and go through the same ingest as `curator ingest`; a journey is
//! aligned on arrival and the SHORT checks run over the store with the submission in it. The
//! outcome says what became of every file.
//!
//! Who may submit what is decided here too: model views are a maintainer's, a volunteer submits
//! only their own queries and journeys.

use std::collections::{BTreeSet, HashMap, HashSet};
use std::path::{Path, PathBuf};

use curator_ingest::{IngestError, IngestOptions, NoProgress, TreeKind, ingest_tree};
use curator_schema::{Contribution, ContributionKind, ReviewState, Sha256, Store, StoreError};
use serde::Deserialize;

use crate::curation::{Caller, Curation};
use crate::journey::{AlignRequest, JourneyError, align_stored};
use crate::uploads::Resumable;
use crate::wire::{self, FileVerdict, Verdict};

/// Most files one contribution may name (and one question about missing contents may ask):
/// a volunteer's session of photos is hundreds; one submission is ingested while the next
/// waits, so it must not hold the queue for minutes.
pub const MAX_FILES: usize = 10_000;

mod quota;
pub use quota::{QuotaExceeded, SubmissionQuota};

/// Why a submission (or a question about missing contents) was refused.
#[derive(Debug, thiserror::Error)]
pub enum SubmissionError {
    #[error("kind {0:?}: expected journey, queries or model_views")]
    InvalidKind(String),
    #[error("a contribution names at least one file")]
    NoFiles,
    #[error("a contribution names at most {MAX_FILES} files; submit in parts")]
    TooManyFiles,
    #[error("ask about at most {MAX_FILES} contents at a time")]
    TooManyAsked,
    #[error("{0:?} is not a SHA-256 (64 hexadecimal characters)")]
    InvalidSha256(String),
    #[error("{path:?}: {problem}")]
    InvalidPath { path: String, problem: PathError },
    #[error("{0:?} is named twice")]
    NamedTwice(String),
    #[error("model views are studio work: only a maintainer submits them")]
    StudioWork,
    #[error("{path:?}: a volunteer submits only their own queries, under {caller}/")]
    OthersQueries { path: String, caller: String },
    #[error(
        "journey.toml names volunteer {volunteer:?}; a volunteer submits only their own journeys ({caller})"
    )]
    OthersJourney { volunteer: String, caller: String },
    #[error("{0:?} withdrew their consent: no contribution is taken under that name any more")]
    Withdrawn(String),
    #[error("the uploads of {0} are not complete: finish them (HEAD gives the offset) first")]
    UploadIncomplete(String),
    #[error("the server has no content with the SHA-256 given for {0}: upload it first")]
    BlobMissing(String),
    #[error("a journey needs its journey.toml")]
    NoManifest,
    #[error("journey.toml is not UTF-8 text")]
    ManifestNotText,
    #[error("journey.toml: {0}")]
    InvalidManifest(String),
    #[error("the server has no product catalogue yet; a maintainer loads products.csv first")]
    NoCatalogue,
    #[error("journey {0} vanished after its ingest")]
    JourneyVanished(i64),
    #[error("ingesting the submission: {0}")]
    Ingest(#[source] IngestError),
    #[error("{action}: {source}")]
    Io {
        action: &'static str,
        source: std::io::Error,
    },
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// What is wrong with a submitted relative path.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PathError {
    #[error("the path is empty")]
    Empty,
    #[error("the path is longer than 1024 bytes")]
    TooLong,
    #[error("the path is absolute; give it relative to the folder submitted")]
    Absolute,
    #[error("the path contains a backslash; separate folders with /")]
    Backslash,
    #[error("the path contains a control character")]
    Control,
    #[error("the path has an empty component (//)")]
    EmptyComponent,
    #[error("the path has a {0:?} component; paths stay inside the folder submitted")]
    Dots(String),
    #[error("{0:?} is a hidden file or folder")]
    Hidden(String),
    #[error("a component is longer than 255 bytes")]
    LongComponent,
    #[error("the path is also the folder of {0:?}; a file and a folder cannot share a name")]
    AlsoAFolder(String),
}

/// A contribution as a client names it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SubmissionRequest {
    pub submitter: Caller,
    pub body: wire::SubmissionBody,
}

/// What became of a submission.
#[derive(Debug, Clone, PartialEq)]
pub struct SubmissionOutcome {
    pub kind: ContributionKind,
    pub files: Vec<FileVerdict>,
    /// The contributions the stored files are now part of, oldest first.
    pub contributions: Vec<Contribution>,
    pub findings: Vec<wire::Finding>,
}

impl SubmissionOutcome {
    /// How many files got `verdict`.
    pub fn count(&self, verdict: Verdict) -> usize {
        self.files.iter().filter(|f| f.verdict == verdict).count()
    }

    /// The answer as the API sends it.
    pub fn answer(&self) -> wire::SubmissionAnswer {
        let contributions = wire::contributions(&self.contributions);
        wire::SubmissionAnswer {
            contribution: contributions.first().cloned(),
            contributions,
            files: self.files.clone(),
            accepted: self.count(Verdict::Accepted),
            duplicates: self.count(Verdict::Duplicate),
            rejected: self.count(Verdict::Rejected),
            ignored: self.count(Verdict::Ignored),
            findings: self.findings.clone(),
        }
    }
}

/// A content the server lacks, with the caller's unfinished upload of it, if any.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MissingContent {
    pub sha256: Sha256,
    pub resumable: Option<Resumable>,
}

/// Reads a SHA-256 as a client sends it (hex, surrounding blanks allowed).
pub fn parse_sha256(text: &str) -> Result<Sha256, SubmissionError> {
    text.trim()
        .parse()
        .map_err(|_| SubmissionError::InvalidSha256(text.to_string()))
}

/// The contents among `sha256` that are neither in the store nor among `owner`'s complete
/// uploads, each once, in the order asked.
pub fn missing(
    curation: &Curation,
    owner: &str,
    sha256: &[String],
) -> Result<Vec<MissingContent>, SubmissionError> {
    if sha256.len() > MAX_FILES {
        return Err(SubmissionError::TooManyAsked);
    }
    let blobs = curation.store().blobs();
    let uploads = curation.uploads();
    let mut out = Vec::new();
    let mut seen = HashSet::new();
    for text in sha256 {
        let sha = parse_sha256(text)?;
        if !seen.insert(sha) || blobs.contains(&sha) || uploads.complete_file(owner, &sha).is_some()
        {
            continue;
        }
        out.push(MissingContent {
            sha256: sha,
            resumable: uploads.resumable(owner, &sha),
        });
    }
    Ok(out)
}

/// Checks a submitted relative path: `/`-separated, no empty, `.` or `..` component, nothing
/// absolute, no backslash or control character, no hidden component.
pub fn check_path(path: &str) -> Result<(), PathError> {
    if path.is_empty() {
        return Err(PathError::Empty);
    }
    if path.len() > 1024 {
        return Err(PathError::TooLong);
    }
    if path.starts_with('/') {
        return Err(PathError::Absolute);
    }
    if path.contains('\\') {
        return Err(PathError::Backslash);
    }
    if path.chars().any(char::is_control) {
        return Err(PathError::Control);
    }
    for component in path.split('/') {
        match component {
            "" => return Err(PathError::EmptyComponent),
            "." | ".." => return Err(PathError::Dots(component.to_string())),
            c if c.starts_with('.') => return Err(PathError::Hidden(c.to_string())),
            c if c.len() > 255 => return Err(PathError::LongComponent),
            _ => {}
        }
    }
    Ok(())
}

/// The kind a client names, with the older spellings of model views.
fn kind_of(text: &str) -> Result<ContributionKind, SubmissionError> {
    ContributionKind::parse(text)
        .or(match text {
            "models" | "model-views" => Some(ContributionKind::ModelViews),
            _ => None,
        })
        .ok_or_else(|| SubmissionError::InvalidKind(text.to_string()))
}

/// The named files, checked: kind, count, paths, hashes and who may submit them.
fn checked_files(
    request: &SubmissionRequest,
) -> Result<(ContributionKind, Vec<(String, Sha256)>), SubmissionError> {
    let body = &request.body;
    let who = &request.submitter;
    let kind = kind_of(&body.kind)?;
    if body.files.is_empty() {
        return Err(SubmissionError::NoFiles);
    }
    if body.files.len() > MAX_FILES {
        return Err(SubmissionError::TooManyFiles);
    }
    if kind == ContributionKind::ModelViews && !who.maintainer {
        return Err(SubmissionError::StudioWork);
    }
    let mut files = Vec::with_capacity(body.files.len());
    let mut paths = HashSet::new();
    for file in &body.files {
        check_path(&file.path).map_err(|problem| SubmissionError::InvalidPath {
            path: file.path.clone(),
            problem,
        })?;
        if !paths.insert(file.path.as_str()) {
            return Err(SubmissionError::NamedTwice(file.path.clone()));
        }
        files.push((file.path.clone(), parse_sha256(&file.sha256)?));
    }
    // A path that is also the folder of another (`a/b` and `a/b/c`) cannot be laid out.
    for path in &paths {
        let mut folder = String::new();
        for component in path.split('/') {
            if !folder.is_empty() && paths.contains(folder.as_str()) {
                return Err(SubmissionError::InvalidPath {
                    path: folder.clone(),
                    problem: PathError::AlsoAFolder((*path).to_owned()),
                });
            }
            if !folder.is_empty() {
                folder.push('/');
            }
            folder.push_str(component);
        }
    }
    if kind == ContributionKind::Queries
        && !who.maintainer
        && let Some((path, _)) = files
            .iter()
            .find(|(p, _)| p.split('/').next() != Some(who.name.as_str()))
    {
        return Err(SubmissionError::OthersQueries {
            path: path.clone(),
            caller: who.name.clone(),
        });
    }
    Ok((kind, files))
}

/// A named file and where its bytes are on this server.
type Located = (String, Sha256, PathBuf);

/// Where every named file's bytes are: in the store or among `owner`'s complete uploads.
fn locate_all(
    curation: &Curation,
    owner: &str,
    files: &[(String, Sha256)],
) -> Result<Vec<Located>, SubmissionError> {
    let blobs = curation.store().blobs();
    let uploads = curation.uploads();
    let mut located = Vec::with_capacity(files.len());
    let mut absent = Vec::new();
    let mut incomplete = Vec::new();
    for (path, sha) in files {
        let source = if blobs.contains(sha) {
            Some(blobs.path_for(sha))
        } else {
            uploads.complete_file(owner, sha)
        };
        match source {
            Some(source) => located.push((path.clone(), *sha, source)),
            None if uploads.incomplete_named(owner, sha) => incomplete.push(path.as_str()),
            None => absent.push(path.as_str()),
        }
    }
    if !incomplete.is_empty() {
        return Err(SubmissionError::UploadIncomplete(list(&incomplete)));
    }
    if !absent.is_empty() {
        return Err(SubmissionError::BlobMissing(list(&absent)));
    }
    Ok(located)
}

/// A journey names its volunteer in `journey.toml`; a volunteer submits only their own.
fn check_journey_volunteer(located: &[Located], who: &Caller) -> Result<(), SubmissionError> {
    let Some((_, _, manifest)) = located.iter().find(|(p, _, _)| p == "journey.toml") else {
        return Err(SubmissionError::NoManifest);
    };
    let bytes = std::fs::read(manifest).map_err(|source| SubmissionError::Io {
        action: "reading a submitted journey.toml",
        source,
    })?;
    let volunteer = journey_volunteer(&bytes)?;
    if !who.maintainer && volunteer != who.name {
        return Err(SubmissionError::OthersJourney {
            volunteer,
            caller: who.name.clone(),
        });
    }
    Ok(())
}

/// Stores the named files as a journey, a query batch or a set of model views, through the
/// same ingest as the command line, and says what became of each file. The uploads named are
/// used up afterwards: what was stored is a blob now, and what was rejected leaves nothing
/// behind (sending it again means uploading it again).
pub async fn submit(
    curation: &Curation,
    request: SubmissionRequest,
) -> Result<SubmissionOutcome, SubmissionError> {
    let (kind, files) = checked_files(&request)?;
    let who = &request.submitter;
    if !who.maintainer && curation.reader().withdrawal(&who.name).await?.is_some() {
        return Err(SubmissionError::Withdrawn(who.name.clone()));
    }

    // From here on one submission at a time: what is located stays there until it is stored
    // (another submission of the same caller could otherwise use up the same uploads).
    let guard = curation.ingest_guard().await;
    let located = locate_all(curation, &who.name, &files)?;
    if kind == ContributionKind::Journey {
        check_journey_volunteer(&located, who)?;
    }
    let store = curation.store();
    let scratch = tempfile::Builder::new()
        .prefix("submission-")
        .tempdir_in(store.blobs().tmp_dir())
        .map_err(|source| SubmissionError::Io {
            action: "creating the submission's folder",
            source,
        })?;
    let root = scratch.path().to_path_buf();
    {
        let root = root.clone();
        tokio::task::spawn_blocking(move || build_tree(&root, &located))
            .await
            .map_err(std::io::Error::other)
            .and_then(|built| built)
            .map_err(|source| SubmissionError::Io {
                action: "laying out the submitted files",
                source,
            })?;
    }
    let stored = match kind {
        ContributionKind::Journey => submit_journey(store, &root, &files).await,
        _ => submit_tree(store, kind, &root, &files).await,
    };
    curation.records_changed();
    drop(guard);
    let mut stored = stored?;
    drop(scratch);
    if kind != ContributionKind::Journey {
        // The checks take in the store's records as they are now, the submission's included
        // (outside the ingest lock: they take it to analyse the new blobs).
        stored.findings = short_findings(curation, kind, &files, &stored.subjects).await?;
    }
    // The files are stored whatever happens here: the answer matters more than its copy.
    if let Err(error) = record(curation.store(), &who.name, kind, &stored).await {
        tracing::error!(%error, "the submission's files are stored, but its verdicts could not be kept");
    }
    let named: Vec<Sha256> = files.iter().map(|(_, sha)| *sha).collect();
    curation.uploads().consume(&who.name, &named);
    Ok(SubmissionOutcome {
        kind,
        files: stored.files,
        contributions: stored.contributions,
        findings: stored.findings,
    })
}

/// Keeps the verdicts the submission is answered with, for its review and its volunteer.
async fn record(
    store: &curator_schema::Store,
    submitter: &str,
    kind: ContributionKind,
    stored: &Stored,
) -> Result<(), StoreError> {
    let files: Vec<curator_schema::SubmittedFile> = stored
        .files
        .iter()
        .map(|f| curator_schema::SubmittedFile {
            path: f.path.clone(),
            sha256: f.sha256,
            verdict: f.verdict.as_str().to_owned(),
            reason: f.reason.clone(),
        })
        .collect();
    let contributions: Vec<i64> = stored
        .contributions
        .iter()
        .map(|c| c.contribution_id)
        .collect();
    store
        .record_submission(&curator_schema::NewSubmission {
            submitter,
            kind,
            contributions: &contributions,
            files: &files,
        })
        .await?;
    Ok(())
}

/// Up to ten paths, quoted, and how many more.
fn list(paths: &[&str]) -> String {
    const SHOWN: usize = 10;
    let mut text = paths
        .iter()
        .take(SHOWN)
        .map(|p| format!("{p:?}"))
        .collect::<Vec<_>>()
        .join(", ");
    if paths.len() > SHOWN {
        text.push_str(&format!(" and {} more", paths.len() - SHOWN));
    }
    text
}

/// Lays the submitted files out as the folder they came from, by hard links (or copies).
fn build_tree(root: &Path, files: &[Located]) -> std::io::Result<()> {
    for (path, _, source) in files {
        let destination = root.join(path);
        if let Some(parent) = destination.parent() {
            std::fs::create_dir_all(parent)?;
        }
        if std::fs::hard_link(source, &destination).is_err() {
            std::fs::copy(source, &destination)?;
        }
    }
    Ok(())
}

/// Removes the server's folder names from a message meant for a client.
fn scrub(text: &str, root: &Path) -> String {
    let root = root.display().to_string();
    text.replace(&format!("{root}/"), "").replace(&root, ".")
}

/// The volunteer named in a submitted `journey.toml`.
fn journey_volunteer(bytes: &[u8]) -> Result<String, SubmissionError> {
    #[derive(Deserialize)]
    struct Who {
        volunteer: String,
    }
    let text = std::str::from_utf8(bytes).map_err(|_| SubmissionError::ManifestNotText)?;
    toml::from_str::<Who>(text)
        .map(|w| w.volunteer)
        .map_err(|e| SubmissionError::InvalidManifest(e.message().to_string()))
}

/// What the ingest of a submission stored.
struct Stored {
    files: Vec<FileVerdict>,
    contributions: Vec<Contribution>,
    findings: Vec<wire::Finding>,
    /// The volunteers or products the stored files are of.
    subjects: BTreeSet<String>,
}

fn verdict(path: &str, sha256: Sha256, verdict: Verdict, reason: Option<String>) -> FileVerdict {
    FileVerdict {
        path: path.to_string(),
        sha256,
        verdict,
        reason,
    }
}

/// Declarations of a query batch already recorded word for word: duplicates too.
async fn same_declarations(
    store: &Store,
    root: &Path,
    files: &[(String, Sha256)],
) -> Result<HashSet<String>, StoreError> {
    let mut same = HashSet::new();
    for (path, _) in files {
        let Some(volunteer) = path.strip_suffix("/volunteer.toml") else {
            continue;
        };
        let declared = curator_ingest::layout::read_volunteer_file(volunteer, &root.join(path));
        if let Ok(declared) = declared
            && store.volunteer(volunteer).await?.as_ref() == Some(&declared)
        {
            same.insert(path.clone());
        }
    }
    Ok(same)
}

async fn submit_tree(
    store: &Store,
    kind: ContributionKind,
    root: &Path,
    files: &[(String, Sha256)],
) -> Result<Stored, SubmissionError> {
    let before = store.existing_records(files).await?;
    let (tree, same_declaration) = if kind == ContributionKind::Queries {
        (
            TreeKind::Queries,
            same_declarations(store, root, files).await?,
        )
    } else {
        (TreeKind::Models, HashSet::new())
    };
    let options = IngestOptions {
        jobs: 2,
        ..IngestOptions::default()
    };
    let summary = ingest_tree(store, tree, root, &options, &NoProgress)
        .await
        .map_err(|error| match error {
            IngestError::NoCatalogue => SubmissionError::NoCatalogue,
            other => SubmissionError::Ingest(other),
        })?;
    let relative = |full: &str| scrub(full, root);
    let mut rejected: HashMap<String, String> = summary
        .rejected
        .iter()
        .map(|r| {
            let reason = match r.line {
                Some(line) => format!("line {line}: {}", scrub(&r.reason, root)),
                None => scrub(&r.reason, root),
            };
            (relative(&r.path), reason)
        })
        .collect();
    let ignored: HashSet<String> = summary.ignored.iter().map(|p| relative(p)).collect();
    let mut verdicts = Vec::with_capacity(files.len());
    let mut subjects = BTreeSet::new();
    for (path, sha) in files {
        let (verdict_of, reason) = if let Some(reason) = rejected.remove(path) {
            (Verdict::Rejected, Some(reason))
        } else if ignored.contains(path) {
            (
                Verdict::Ignored,
                Some("not a contribution file (system clutter)".to_string()),
            )
        } else if same_declaration.contains(path) {
            (
                Verdict::Duplicate,
                Some("the same declarations are already recorded".to_string()),
            )
        } else if kind == ContributionKind::Queries && path.ends_with("/volunteer.toml") {
            (Verdict::Accepted, None)
        } else if before.contains(&(path.clone(), *sha)) {
            (
                Verdict::Duplicate,
                Some("the same file at the same place is already stored".into()),
            )
        } else {
            (Verdict::Accepted, None)
        };
        if matches!(verdict_of, Verdict::Accepted | Verdict::Duplicate)
            && let Some(first) = path.split('/').next()
        {
            subjects.insert(first.to_string());
        }
        verdicts.push(verdict(path, *sha, verdict_of, reason));
    }
    // Rejections about files that were not named one by one (a folder that cannot be read).
    for (path, reason) in rejected {
        tracing::warn!(%path, %reason, "a rejection not matched to a submitted file");
    }
    let contributions = store
        .contributions(None)
        .await?
        .into_iter()
        .filter(|c| c.kind == kind && subjects.contains(&c.subject))
        .filter(|c| c.state == ReviewState::Pending || subjects.len() == 1)
        .collect::<Vec<_>>();
    Ok(Stored {
        files: verdicts,
        contributions: newest_per_subject(contributions),
        findings: Vec::new(),
        subjects,
    })
}

/// The SHORT checks of `validate short`, brought up to date with the submission's records:
/// the findings about the submitted files (and, for model views, about their products'
/// grids).
async fn short_findings(
    curation: &Curation,
    kind: ContributionKind,
    files: &[(String, Sha256)],
    subjects: &BTreeSet<String>,
) -> Result<Vec<wire::Finding>, StoreError> {
    let paths: HashSet<&str> = files.iter().map(|(p, _)| p.as_str()).collect();
    let products = if kind == ContributionKind::ModelViews {
        subjects.clone()
    } else {
        BTreeSet::new()
    };
    let candidates = curation
        .short_checks(|checks| checks.findings_about(paths.iter().copied(), &products))
        .await?;
    Ok(candidates
        .iter()
        .filter(|f| match f.path.as_deref() {
            Some(path) => paths.contains(path),
            None => {
                kind == ContributionKind::ModelViews
                    && f.product_id.as_ref().is_some_and(|p| subjects.contains(p))
            }
        })
        .map(|f| wire::Finding::Short(f.into()))
        .collect())
}

/// The newest contribution of each subject (a subject has at most one pending one).
fn newest_per_subject(mut all: Vec<Contribution>) -> Vec<Contribution> {
    all.sort_by(|a, b| {
        a.subject
            .cmp(&b.subject)
            .then(b.contribution_id.cmp(&a.contribution_id))
    });
    all.dedup_by(|a, b| a.subject == b.subject);
    all.sort_by_key(|c| c.contribution_id);
    all
}

async fn submit_journey(
    store: &Store,
    root: &Path,
    files: &[(String, Sha256)],
) -> Result<Stored, SubmissionError> {
    let all = |verdict_of: Verdict, reason: Option<String>| -> Vec<FileVerdict> {
        files
            .iter()
            .map(|(path, sha)| verdict(path, *sha, verdict_of, reason.clone()))
            .collect()
    };
    let outcome = match curator_ingest::journey::ingest_journey(store, root).await {
        Ok(outcome) => outcome,
        Err(curator_ingest::journey::JourneyError::Store(error)) => return Err(error.into()),
        Err(error) => {
            return Ok(Stored {
                files: all(Verdict::Rejected, Some(scrub(&error.to_string(), root))),
                contributions: Vec::new(),
                findings: Vec::new(),
                subjects: BTreeSet::new(),
            });
        }
    };
    let journey_id = outcome.journey_id;
    let findings = if outcome.added {
        align_on_arrival(store, journey_id).await?
    } else {
        Vec::new()
    };
    let contributions = store
        .contributions(None)
        .await?
        .into_iter()
        .filter(|c| c.kind == ContributionKind::Journey && c.subject == journey_id.to_string())
        .collect();
    let files = if outcome.added {
        all(Verdict::Accepted, None)
    } else {
        all(
            Verdict::Duplicate,
            Some(format!(
                "this journey is already stored (journey {journey_id})"
            )),
        )
    };
    Ok(Stored {
        files,
        contributions,
        findings,
        subjects: BTreeSet::new(),
    })
}

/// Aligns a journey just stored, as `curator align` would with its defaults, so that the
/// volunteer sees the findings now; a journey that cannot be aligned yet stays stored, with a
/// notice saying why.
async fn align_on_arrival(
    store: &Store,
    journey_id: i64,
) -> Result<Vec<wire::Finding>, SubmissionError> {
    match align_stored(store, &AlignRequest::with_defaults(journey_id)).await {
        Ok(outcome) => Ok(outcome
            .stored
            .findings
            .iter()
            .map(|f| wire::Finding::Alignment(f.into()))
            .collect()),
        Err(JourneyError::Store(error)) => Err(error.into()),
        Err(JourneyError::NoJourney(id) | JourneyError::Vanished(id)) => {
            Err(SubmissionError::JourneyVanished(id))
        }
        Err(reason) => Ok(vec![wire::Finding::Notice(wire::Notice {
            code: "not-aligned".into(),
            severity: "warning".into(),
            message: format!("the journey is stored but could not be aligned yet: {reason}"),
        })]),
    }
}

#[cfg(test)]
mod tests;
