//! The JSON API under `/api/v1/`: which contents the server lacks, contributions (submit, list,
//! show, accept, reject), releases (list, show, create, diff) and export downloads.

use std::collections::{BTreeSet, HashSet};
use std::path::{Path, PathBuf};

use axum::Json;
use axum::Router;
use axum::body::{Body, Bytes};
use axum::extract::rejection::JsonRejection;
use axum::extract::{Path as UrlPath, Query, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use curator_export::Dataset;
use curator_ingest::align::AlignOptions;
use curator_ingest::align::prepared::{Prepared, to_stored};
use curator_ingest::{IngestError, IngestOptions, NoProgress, TreeKind, ingest_tree};
use curator_schema::{Contribution, ContributionKind, ReviewError, ReviewState, Sha256};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use crate::AppState;
use crate::auth::{Caller, Maintainer, MaybeCaller};
use crate::error::{ApiError, ApiResult};

/// Most files one contribution may name.
pub const MAX_FILES: usize = 100_000;

/// The API's routes.
pub fn router() -> Router<AppState> {
    Router::new()
        .route("/api/v1/openapi.json", get(openapi))
        .route("/api/v1/me", get(me))
        .route("/api/v1/tokens", get(list_tokens).post(create_token))
        .route("/api/v1/tokens/{name}", axum::routing::delete(revoke_token))
        .route("/api/v1/blobs/missing", post(missing))
        .route(
            "/api/v1/contributions",
            get(list_contributions).post(submit),
        )
        .route("/api/v1/contributions/{id}", get(show_contribution))
        .route("/api/v1/contributions/{id}/accept", post(accept))
        .route("/api/v1/contributions/{id}/reject", post(reject))
        .route("/api/v1/releases", get(list_releases).post(create_release))
        .route("/api/v1/releases/{name}", get(show_release))
        .route("/api/v1/releases/{name}/diff/{other}", get(diff_releases))
        .route(
            "/api/v1/releases/{name}/exports/{benchmark}",
            get(download_export),
        )
}

async fn openapi() -> Json<Value> {
    Json(crate::openapi::document())
}

/// `GET /api/v1/me`: who the token is, so a client can stop before uploading what its role
/// may not submit.
async fn me(caller: Caller) -> Json<Value> {
    Json(json!({"name": caller.0.name, "role": caller.0.role}))
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct NewToken {
    name: String,
    role: String,
}

fn token_error(error: curator_schema::TokenError) -> ApiError {
    use curator_schema::TokenError as E;
    match error {
        E::NameTaken(_) => ApiError::conflict("token-name-taken", error.to_string()),
        E::NotFound(_) => ApiError::not_found("token-not-found", error.to_string()),
        E::BadName(_) => ApiError::bad_request("invalid-token-name", error.to_string()),
        E::Random(_) | E::Store(_) => ApiError::internal(error),
    }
}

/// `POST /api/v1/tokens` (maintainers): enrols a volunteer (or maintainer) while the service
/// runs. The token is in this answer only; the store keeps its SHA-256.
async fn create_token(
    State(state): State<AppState>,
    maintainer: Maintainer,
    body: Result<Json<NewToken>, JsonRejection>,
) -> ApiResult<Response> {
    let body = json_body(body)?;
    let role = curator_schema::Role::parse(&body.role).ok_or_else(|| {
        ApiError::bad_request(
            "invalid-role",
            format!("role {:?}: expected volunteer or maintainer", body.role),
        )
    })?;
    let (token, info) = state
        .store()
        .create_token(&body.name, role)
        .await
        .map_err(token_error)?;
    tracing::info!(name = %info.name, role = role.as_str(), by = %maintainer.0.name, "token created");
    Ok((
        StatusCode::CREATED,
        [(header::CACHE_CONTROL, "no-store")],
        Json(json!({"token": token, "name": info.name, "role": info.role})),
    )
        .into_response())
}

/// `GET /api/v1/tokens` (maintainers): names, roles and states; never a token.
async fn list_tokens(
    State(state): State<AppState>,
    _maintainer: Maintainer,
) -> ApiResult<Json<Value>> {
    Ok(Json(json!({"tokens": state.reader().tokens().await?})))
}

/// `DELETE /api/v1/tokens/{name}` (maintainers): revokes at once.
async fn revoke_token(
    State(state): State<AppState>,
    maintainer: Maintainer,
    UrlPath(name): UrlPath<String>,
) -> ApiResult<Json<Value>> {
    let info = state
        .store()
        .revoke_token(&name)
        .await
        .map_err(token_error)?;
    tracing::info!(name = %info.name, by = %maintainer.0.name, "token revoked");
    Ok(Json(json!({"token": info})))
}

fn json_body<T>(body: Result<Json<T>, JsonRejection>) -> ApiResult<T> {
    body.map(|Json(value)| value).map_err(ApiError::from)
}

fn parse_sha(text: &str) -> ApiResult<Sha256> {
    text.trim().parse().map_err(|_| {
        ApiError::bad_request(
            "invalid-sha256",
            format!("{text:?} is not a SHA-256 (64 hexadecimal characters)"),
        )
    })
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MissingRequest {
    sha256: Vec<String>,
}

#[derive(Debug, Serialize)]
struct MissingItem {
    sha256: Sha256,
    upload: Option<String>,
    offset: Option<u64>,
}

/// `POST /api/v1/blobs/missing`: the contents neither in the store nor among the caller's
/// complete uploads, each with the caller's unfinished upload of it to resume, if any.
async fn missing(
    State(state): State<AppState>,
    caller: Caller,
    body: Result<Json<MissingRequest>, JsonRejection>,
) -> ApiResult<Json<Value>> {
    let request = json_body(body)?;
    if request.sha256.len() > MAX_FILES {
        return Err(ApiError::bad_request(
            "too-many-files",
            format!("ask about at most {MAX_FILES} contents at a time"),
        ));
    }
    let blobs = state.store().blobs();
    let uploads = state.uploads();
    let mut out = Vec::new();
    let mut seen = HashSet::new();
    for text in &request.sha256 {
        let sha = parse_sha(text)?;
        if !seen.insert(sha)
            || blobs.contains(&sha)
            || uploads.complete_file(caller.name(), &sha).is_some()
        {
            continue;
        }
        let resumable = uploads.resumable(caller.name(), &sha);
        out.push(MissingItem {
            sha256: sha,
            upload: resumable
                .as_ref()
                .map(|r| format!("{}/{}", crate::uploads::UPLOADS_PATH, r.id)),
            offset: resumable.map(|r| r.offset),
        });
    }
    Ok(Json(json!({ "missing": out })))
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Submission {
    kind: String,
    files: Vec<SubmittedFile>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SubmittedFile {
    path: String,
    sha256: String,
}

/// What became of one submitted file.
#[derive(Debug, Clone, Serialize)]
pub struct FileVerdict {
    pub path: String,
    pub sha256: Sha256,
    /// `accepted`, `duplicate`, `rejected` or `ignored`.
    pub verdict: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// Checks a submitted relative path: `/`-separated, no empty, `.` or `..` component, nothing
/// absolute, no backslash or control character, no hidden component.
pub fn check_path(path: &str) -> Result<(), String> {
    if path.is_empty() {
        return Err("the path is empty".into());
    }
    if path.len() > 1024 {
        return Err("the path is longer than 1024 bytes".into());
    }
    if path.starts_with('/') {
        return Err("the path is absolute; give it relative to the folder submitted".into());
    }
    if path.contains('\\') {
        return Err("the path contains a backslash; separate folders with /".into());
    }
    if path.chars().any(char::is_control) {
        return Err("the path contains a control character".into());
    }
    for component in path.split('/') {
        match component {
            "" => return Err("the path has an empty component (//)".into()),
            "." | ".." => {
                return Err(format!(
                    "the path has a {component:?} component; paths stay inside the folder submitted"
                ));
            }
            c if c.starts_with('.') => {
                return Err(format!("{c:?} is a hidden file or folder"));
            }
            c if c.len() > 255 => return Err("a component is longer than 255 bytes".into()),
            _ => {}
        }
    }
    Ok(())
}

fn kind_of(text: &str) -> ApiResult<ContributionKind> {
    ContributionKind::parse(text)
        .or(match text {
            "models" | "model-views" => Some(ContributionKind::ModelViews),
            _ => None,
        })
        .ok_or_else(|| {
            ApiError::bad_request(
                "invalid-kind",
                format!("kind {text:?}: expected journey, queries or model_views"),
            )
        })
}

/// Where a submitted file's bytes are on this server.
fn locate(state: &AppState, owner: &str, sha: &Sha256) -> Option<PathBuf> {
    let blobs = state.store().blobs();
    if blobs.contains(sha) {
        return Some(blobs.path_for(sha));
    }
    state.uploads().complete_file(owner, sha)
}

/// Lays the submitted files out as the folder they came from, by hard links (or copies).
fn build_tree(root: &Path, files: &[(String, Sha256, PathBuf)]) -> std::io::Result<()> {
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
fn journey_volunteer(bytes: &[u8]) -> ApiResult<String> {
    #[derive(Deserialize)]
    struct Who {
        volunteer: String,
    }
    let text = std::str::from_utf8(bytes).map_err(|_| {
        ApiError::unprocessable("invalid-manifest", "journey.toml is not UTF-8 text")
    })?;
    toml::from_str::<Who>(text)
        .map(|w| w.volunteer)
        .map_err(|e| {
            ApiError::unprocessable("invalid-manifest", format!("journey.toml: {}", e.message()))
        })
}

/// `POST /api/v1/contributions`: stores the named files as a journey, a query batch or a set
/// of model views, through the same ingest as the command line, and answers a verdict per file.
async fn submit(
    State(state): State<AppState>,
    caller: Caller,
    body: Result<Json<Submission>, JsonRejection>,
) -> ApiResult<Response> {
    let submission = json_body(body)?;
    let kind = kind_of(&submission.kind)?;
    if submission.files.is_empty() {
        return Err(ApiError::bad_request(
            "no-files",
            "a contribution names at least one file",
        ));
    }
    if submission.files.len() > MAX_FILES {
        return Err(ApiError::bad_request(
            "too-many-files",
            format!("a contribution names at most {MAX_FILES} files; submit in parts"),
        ));
    }
    if kind == ContributionKind::ModelViews && !caller.is_maintainer() {
        return Err(ApiError::forbidden(
            "model views are studio work: only a maintainer submits them",
        ));
    }
    let mut files = Vec::with_capacity(submission.files.len());
    let mut paths = HashSet::new();
    for file in &submission.files {
        check_path(&file.path).map_err(|why| {
            ApiError::bad_request("invalid-path", format!("{:?}: {why}", file.path))
        })?;
        if !paths.insert(file.path.as_str()) {
            return Err(ApiError::bad_request(
                "invalid-path",
                format!("{:?} is named twice", file.path),
            ));
        }
        files.push((file.path.clone(), parse_sha(&file.sha256)?));
    }
    if kind == ContributionKind::Queries
        && !caller.is_maintainer()
        && let Some((path, _)) = files
            .iter()
            .find(|(p, _)| p.split('/').next() != Some(caller.name()))
    {
        return Err(ApiError::forbidden(format!(
            "{path:?}: a volunteer submits only their own queries, under {}/",
            caller.name()
        )));
    }

    // From here on one submission at a time: what is located stays there until it is stored
    // (another submission of the same caller could otherwise use up the same uploads).
    let guard = state.ingest_guard().await;
    let mut located = Vec::with_capacity(files.len());
    let mut absent = Vec::new();
    let mut incomplete = Vec::new();
    for (path, sha) in &files {
        match locate(&state, caller.name(), sha) {
            Some(source) => located.push((path.clone(), *sha, source)),
            None if state.uploads().incomplete_named(caller.name(), sha) => {
                incomplete.push(path.as_str());
            }
            None => absent.push(path.as_str()),
        }
    }
    if !incomplete.is_empty() {
        return Err(ApiError::unprocessable(
            "upload-incomplete",
            format!(
                "the uploads of {} are not complete: finish them (HEAD gives the offset) first",
                list(&incomplete)
            ),
        ));
    }
    if !absent.is_empty() {
        return Err(ApiError::unprocessable(
            "blob-missing",
            format!(
                "the server has no content with the SHA-256 given for {}: upload it first",
                list(&absent)
            ),
        ));
    }
    if kind == ContributionKind::Journey {
        let Some((_, _, manifest)) = located.iter().find(|(p, _, _)| p == "journey.toml") else {
            return Err(ApiError::unprocessable(
                "invalid-manifest",
                "a journey needs its journey.toml",
            ));
        };
        let bytes = std::fs::read(manifest).map_err(ApiError::internal)?;
        let volunteer = journey_volunteer(&bytes)?;
        if !caller.is_maintainer() && volunteer != caller.name() {
            return Err(ApiError::forbidden(format!(
                "journey.toml names volunteer {volunteer:?}; a volunteer submits only their own journeys ({})",
                caller.name()
            )));
        }
    }

    let store = state.store();
    let scratch = tempfile::Builder::new()
        .prefix("submission-")
        .tempdir_in(store.blobs().tmp_dir())
        .map_err(ApiError::internal)?;
    let root = scratch.path().to_path_buf();
    {
        let root = root.clone();
        let located = located.clone();
        tokio::task::spawn_blocking(move || build_tree(&root, &located))
            .await
            .map_err(ApiError::internal)?
            .map_err(ApiError::internal)?;
    }
    let outcome = match kind {
        ContributionKind::Journey => submit_journey(&state, &root, &files).await,
        _ => submit_tree(&state, kind, &root, &files).await,
    };
    state.records_changed();
    drop(guard);
    let mut outcome = outcome?;
    drop(scratch);
    if kind != ContributionKind::Journey {
        // The checks run with the store's records as they are now, the submission's included
        // (outside the ingest lock: the snapshot takes it for its analysis).
        outcome.findings = short_findings(&state, kind, &files, &outcome.subjects).await?;
    }
    // The uploads named are used up: what was stored is a blob now, and what was rejected
    // leaves nothing behind (sending it again means uploading it again).
    let named: Vec<Sha256> = files.iter().map(|(_, sha)| *sha).collect();
    state.uploads().consume(caller.name(), &named);

    let count = |v: &str| outcome.files.iter().filter(|f| f.verdict == v).count();
    let accepted = count("accepted");
    let status = if accepted > 0 {
        StatusCode::CREATED
    } else {
        StatusCode::OK
    };
    tracing::info!(
        kind = kind.as_str(),
        by = caller.name(),
        accepted,
        duplicates = count("duplicate"),
        rejected = count("rejected"),
        "contribution submitted"
    );
    let body = json!({
        "contribution": outcome.contributions.first(),
        "contributions": outcome.contributions,
        "files": outcome.files,
        "accepted": accepted,
        "duplicates": count("duplicate"),
        "rejected": count("rejected"),
        "ignored": count("ignored"),
        "findings": outcome.findings,
    });
    Ok((status, Json(body)).into_response())
}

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

struct Outcome {
    files: Vec<FileVerdict>,
    contributions: Vec<Contribution>,
    findings: Vec<Value>,
    /// The volunteers or products the stored files are of.
    subjects: BTreeSet<String>,
}

async fn submit_tree(
    state: &AppState,
    kind: ContributionKind,
    root: &Path,
    files: &[(String, Sha256)],
) -> ApiResult<Outcome> {
    let store = state.store();
    let before = store.existing_records(files).await?;
    // Declarations already recorded word for word are duplicates too.
    let mut same_declaration = HashSet::new();
    if kind == ContributionKind::Queries {
        for (path, _) in files {
            let Some(volunteer) = path.strip_suffix("/volunteer.toml") else {
                continue;
            };
            let declared = curator_ingest::layout::read_volunteer_file(volunteer, &root.join(path));
            if let Ok(declared) = declared
                && store.volunteer(volunteer).await?.as_ref() == Some(&declared)
            {
                same_declaration.insert(path.clone());
            }
        }
    }
    let tree = if kind == ContributionKind::Queries {
        TreeKind::Queries
    } else {
        TreeKind::Models
    };
    let options = IngestOptions {
        jobs: 2,
        ..IngestOptions::default()
    };
    let summary = ingest_tree(store, tree, root, &options, &NoProgress)
        .await
        .map_err(|error| match error {
            IngestError::NoCatalogue => ApiError::new(
                StatusCode::CONFLICT,
                "no-catalogue",
                "the server has no product catalogue yet; a maintainer loads products.csv first",
            ),
            other => ApiError::internal(other),
        })?;
    let relative = |full: &str| scrub(full, root);
    let mut rejected: std::collections::HashMap<String, String> = summary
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
        let (verdict, reason) = if let Some(reason) = rejected.remove(path) {
            ("rejected", Some(reason))
        } else if ignored.contains(path) {
            (
                "ignored",
                Some("not a contribution file (system clutter)".to_string()),
            )
        } else if same_declaration.contains(path) {
            (
                "duplicate",
                Some("the same declarations are already recorded".to_string()),
            )
        } else if kind == ContributionKind::Queries && path.ends_with("/volunteer.toml") {
            ("accepted", None)
        } else if before.contains(&(path.clone(), *sha)) {
            (
                "duplicate",
                Some("the same file at the same place is already stored".into()),
            )
        } else {
            ("accepted", None)
        };
        if (verdict == "accepted" || verdict == "duplicate")
            && let Some(first) = path.split('/').next()
        {
            subjects.insert(first.to_string());
        }
        verdicts.push(FileVerdict {
            path: path.clone(),
            sha256: *sha,
            verdict,
            reason,
        });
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
    let contributions = newest_per_subject(contributions);
    Ok(Outcome {
        files: verdicts,
        contributions,
        findings: Vec::new(),
        subjects,
    })
}

/// The SHORT checks of `validate short`, run over the store with the submission in it: the
/// findings about the submitted files (and, for model views, about their products' grids).
async fn short_findings(
    state: &AppState,
    kind: ContributionKind,
    files: &[(String, Sha256)],
    subjects: &BTreeSet<String>,
) -> ApiResult<Vec<Value>> {
    let snapshot = state.short_snapshot().await?;
    let report = &snapshot.report;
    let paths: HashSet<&str> = files.iter().map(|(p, _)| p.as_str()).collect();
    Ok(report
        .findings
        .iter()
        .filter(|f| match f.path.as_deref() {
            Some(path) => paths.contains(path),
            None => {
                kind == ContributionKind::ModelViews
                    && f.product_id.as_ref().is_some_and(|p| subjects.contains(p))
            }
        })
        .map(|f| serde_json::to_value(f).unwrap_or(Value::Null))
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
    state: &AppState,
    root: &Path,
    files: &[(String, Sha256)],
) -> ApiResult<Outcome> {
    let store = state.store();
    let all = |verdict: &'static str, reason: Option<String>| -> Vec<FileVerdict> {
        files
            .iter()
            .map(|(path, sha)| FileVerdict {
                path: path.clone(),
                sha256: *sha,
                verdict,
                reason: reason.clone(),
            })
            .collect()
    };
    let outcome = match curator_ingest::journey::ingest_journey(store, root).await {
        Ok(outcome) => outcome,
        Err(curator_ingest::journey::JourneyError::Store(error)) => {
            return Err(ApiError::internal(error));
        }
        Err(error) => {
            let reason = scrub(&error.to_string(), root);
            return Ok(Outcome {
                files: all("rejected", Some(reason)),
                contributions: Vec::new(),
                findings: Vec::new(),
                subjects: BTreeSet::new(),
            });
        }
    };
    let journey_id = outcome.journey_id;
    let mut findings = Vec::new();
    if outcome.added {
        // Aligned at once, as `curator align` would with its defaults, so the volunteer sees the
        // findings now.
        let journey = store
            .journey(journey_id)
            .await?
            .ok_or_else(|| ApiError::internal("a journey vanished after its ingest"))?;
        let corridor_length = store
            .corridors()
            .await?
            .get(&journey.fields.corridor)
            .copied();
        let aligned = Prepared::from_store(store, journey)
            .map_err(|e| e.to_string())
            .and_then(|p| {
                p.align(corridor_length, &AlignOptions::default())
                    .map_err(|e| e.to_string())
            });
        match aligned {
            Ok(alignment) => {
                let stored = to_stored(&alignment);
                for f in &stored.findings {
                    findings.push(json!({
                        "code": f.code, "severity": f.severity, "message": f.message,
                        "first_frame": f.first_frame, "last_frame": f.last_frame,
                    }));
                }
                store.save_alignment(journey_id, &stored).await?;
            }
            Err(reason) => findings.push(json!({
                "code": "not-aligned",
                "severity": "warning",
                "message": format!("the journey is stored but could not be aligned yet: {reason}"),
            })),
        }
    }
    let contributions = store
        .contributions(None)
        .await?
        .into_iter()
        .filter(|c| c.kind == ContributionKind::Journey && c.subject == journey_id.to_string())
        .collect();
    let files = if outcome.added {
        all("accepted", None)
    } else {
        all(
            "duplicate",
            Some(format!(
                "this journey is already stored (journey {journey_id})"
            )),
        )
    };
    Ok(Outcome {
        files,
        contributions,
        findings,
        subjects: BTreeSet::new(),
    })
}

#[derive(Debug, Deserialize)]
struct ListQuery {
    state: Option<String>,
}

fn visible(caller: &Caller, c: &Contribution) -> bool {
    caller.is_maintainer() || c.volunteer.as_deref() == Some(caller.name())
}

/// `GET /api/v1/contributions[?state=]`: a maintainer sees all, a volunteer their own.
async fn list_contributions(
    State(state): State<AppState>,
    caller: Caller,
    Query(query): Query<ListQuery>,
) -> ApiResult<Json<Value>> {
    let wanted = match query.state.as_deref() {
        None | Some("") | Some("all") => None,
        Some(text) => Some(ReviewState::parse(text).ok_or_else(|| {
            ApiError::bad_request(
                "invalid-state",
                format!("state {text:?}: expected pending, accepted or rejected"),
            )
        })?),
    };
    let all: Vec<Contribution> = state
        .reader()
        .contributions(wanted)
        .await?
        .into_iter()
        .filter(|c| visible(&caller, c))
        .collect();
    Ok(Json(json!({ "contributions": all })))
}

fn parse_id(text: &str) -> ApiResult<i64> {
    text.parse().map_err(|_| {
        ApiError::bad_request(
            "invalid-id",
            format!("{text:?} is not a contribution id (a whole number)"),
        )
    })
}

fn no_contribution(id: i64) -> ApiError {
    ApiError::not_found("not-found", format!("no contribution {id} of yours"))
}

/// `GET /api/v1/contributions/{id}`, with its journey's alignment findings for a journey.
async fn show_contribution(
    State(state): State<AppState>,
    caller: Caller,
    UrlPath(id): UrlPath<String>,
) -> ApiResult<Json<Value>> {
    let id = parse_id(&id)?;
    let store = state.reader();
    let contribution = store
        .contribution(id)
        .await?
        .filter(|c| visible(&caller, c))
        .ok_or_else(|| no_contribution(id))?;
    let mut body = json!({ "contribution": contribution });
    if contribution.kind == ContributionKind::Journey
        && let Ok(journey_id) = contribution.subject.parse::<i64>()
    {
        let alignment = store.alignment(journey_id).await?;
        body["journey"] = json!({
            "id": journey_id,
            "aligned": alignment.is_some(),
            "offset_s": alignment.as_ref().map(|a| a.offset_s),
            "offset_source": alignment.as_ref().map(|a| a.offset_source.clone()),
            "findings": alignment.map(|a| a.findings.iter().map(|f| json!({
                "code": f.code, "severity": f.severity, "message": f.message,
                "first_frame": f.first_frame, "last_frame": f.last_frame,
            })).collect::<Vec<_>>()).unwrap_or_default(),
        });
    }
    Ok(Json(body))
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct Decision {
    reason: Option<String>,
}

/// An optional JSON body: empty means `{}`.
fn decision(body: &Bytes) -> ApiResult<Decision> {
    if body.iter().all(u8::is_ascii_whitespace) {
        return Ok(Decision::default());
    }
    serde_json::from_slice(body).map_err(|e| ApiError::bad_request("invalid-json", e.to_string()))
}

async fn decide(
    state: &AppState,
    maintainer: &Maintainer,
    id: &str,
    to: ReviewState,
    body: &Bytes,
) -> ApiResult<Json<Value>> {
    let id = parse_id(id)?;
    let decision = decision(body)?;
    let reason = decision
        .reason
        .as_deref()
        .map(str::trim)
        .filter(|r| !r.is_empty());
    if to == ReviewState::Rejected && reason.is_none() {
        return Err(ApiError::unprocessable(
            "reason-required",
            "a rejection needs a reason, which the volunteer will read: send {\"reason\": \"...\"}",
        ));
    }
    let _guard = state.ingest_guard().await;
    let contribution = state
        .store()
        .decide(id, to, reason, &maintainer.0.name)
        .await
        .map_err(|error| match error {
            ReviewError::NotFound(id) => no_contribution(id),
            ReviewError::Store(error) => ApiError::internal(error),
        })?;
    tracing::info!(id, state = to.as_str(), by = %maintainer.0.name, "contribution decided");
    Ok(Json(json!({ "contribution": contribution })))
}

/// `POST /api/v1/contributions/{id}/accept` (maintainers).
async fn accept(
    State(state): State<AppState>,
    maintainer: Maintainer,
    UrlPath(id): UrlPath<String>,
    body: Bytes,
) -> ApiResult<Json<Value>> {
    decide(&state, &maintainer, &id, ReviewState::Accepted, &body).await
}

/// `POST /api/v1/contributions/{id}/reject` (maintainers; a reason is required).
async fn reject(
    State(state): State<AppState>,
    maintainer: Maintainer,
    UrlPath(id): UrlPath<String>,
    body: Bytes,
) -> ApiResult<Json<Value>> {
    decide(&state, &maintainer, &id, ReviewState::Rejected, &body).await
}

/// `GET /api/v1/releases`: published releases are public.
async fn list_releases(
    State(state): State<AppState>,
    _caller: MaybeCaller,
) -> ApiResult<Json<Value>> {
    let releases = state.reader().releases().await?;
    Ok(Json(json!({ "releases": releases })))
}

fn release_error(error: curator_export::prepare::PrepareError) -> ApiError {
    use curator_export::prepare::PrepareError as E;
    match error {
        E::NoRelease { .. } | E::NoReleases { .. } => {
            ApiError::not_found("release-not-found", error.to_string())
        }
        E::Benchmark(e) => ApiError::unprocessable("benchmark-not-available", e.to_string()),
        E::Manifest(e) => ApiError::internal(e),
        E::Baseline { .. } | E::Store(_) => ApiError::internal(error),
    }
}

/// `GET /api/v1/releases/{name}`.
async fn show_release(
    State(state): State<AppState>,
    UrlPath(name): UrlPath<String>,
) -> ApiResult<Json<Value>> {
    let (row, manifest) = curator_export::prepare::find_release(state.reader(), &name)
        .await
        .map_err(release_error)?;
    let benchmarks: Vec<String> = curator_export::benchmarks::benchmarks()
        .into_iter()
        .filter(|b| b.dataset.as_str() == row.dataset)
        .map(|b| b.name())
        .collect();
    Ok(Json(json!({
        "release": row,
        "created": manifest.created,
        "tool_version": manifest.tool_version,
        "contributions": manifest.contributions.len(),
        "benchmarks": benchmarks,
    })))
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ReleaseBody {
    dataset: String,
    version: String,
    notes: String,
    license: Option<String>,
    citation: Option<String>,
    #[serde(default)]
    allow_findings: Vec<String>,
}

/// `POST /api/v1/releases` (maintainers): the same release as `curator release create`.
async fn create_release(
    State(state): State<AppState>,
    maintainer: Maintainer,
    body: Result<Json<ReleaseBody>, JsonRejection>,
) -> ApiResult<Response> {
    let body = json_body(body)?;
    let dataset = Dataset::parse(&body.dataset).ok_or_else(|| {
        ApiError::bad_request(
            "invalid-dataset",
            format!("dataset {:?}: expected rsm or short", body.dataset),
        )
    })?;
    let request = curator_export::release::ReleaseRequest {
        dataset,
        version: body.version,
        notes: body.notes,
        license: body.license,
        citation: body.citation,
        created_by: maintainer.0.name.clone(),
        allow_findings: body.allow_findings,
        short_config: state.config().short_config(),
        jobs: 2,
    };
    let _guard = state.ingest_guard().await;
    let created = curator_export::release::create_release(state.store(), &request)
        .await
        .map_err(|error| {
            use curator_export::release::ReleaseError as E;
            match &error {
                E::BadVersion(_) => ApiError::bad_request("invalid-version", error.to_string()),
                E::Exists(_) => ApiError::conflict("release-exists", error.to_string()),
                E::Store(_) => ApiError::internal(error),
                _ => ApiError::unprocessable("release-refused", error.to_string()),
            }
        })?;
    tracing::info!(release = %created.row.name, by = %maintainer.0.name, "release created");
    Ok((
        StatusCode::CREATED,
        Json(json!({
            "release": created.row,
            "unused_allowances": created.unused_allowances,
        })),
    )
        .into_response())
}

/// `GET /api/v1/releases/{name}/diff/{other}`: what changed from `name` to `other`.
async fn diff_releases(
    State(state): State<AppState>,
    UrlPath((name, other)): UrlPath<(String, String)>,
) -> ApiResult<Json<Value>> {
    let (_, a) = curator_export::prepare::find_release(state.reader(), &name)
        .await
        .map_err(release_error)?;
    let (_, b) = curator_export::prepare::find_release(state.reader(), &other)
        .await
        .map_err(release_error)?;
    let diff = curator_export::diff::diff(&a, &b)
        .map_err(|e| ApiError::unprocessable("not-comparable", e.to_string()))?;
    Ok(Json(
        serde_json::to_value(diff).map_err(ApiError::internal)?,
    ))
}

/// `GET /api/v1/releases/{name}/exports/{benchmark}`: the export as an uncompressed tar of
/// one folder, built once and kept for the next download (releases never change).
async fn download_export(
    State(state): State<AppState>,
    UrlPath((name, benchmark)): UrlPath<(String, String)>,
) -> ApiResult<Response> {
    let benchmark: curator_schema::BenchmarkId =
        benchmark
            .parse()
            .map_err(|e: curator_schema::UnknownBenchmark| {
                ApiError::not_found("benchmark-not-found", e.to_string())
            })?;
    let prepared = curator_export::prepare::prepare_export(state.reader(), &name, benchmark, 0)
        .await
        .map_err(release_error)?;
    let folder = format!("{}-{}", prepared.row.name, benchmark);
    let cache = state.store().root().join("exports-cache");
    let tar_path = cache.join(format!("{folder}.tar"));
    if !tar_path.is_file() {
        // Exports read only the release's manifest and blobs, which never change: no need to
        // wait for ingests, only for another download building the same file.
        let _guard = state.export_guard().await;
        if !tar_path.is_file() {
            let blobs = state.store().blobs().clone();
            let cache = cache.clone();
            let folder = folder.clone();
            tokio::task::spawn_blocking(move || {
                build_export_tar(&blobs, &prepared, &cache, &folder)
            })
            .await
            .map_err(ApiError::internal)?
            .map_err(ApiError::internal)?;
        }
    }
    let file = tokio::fs::File::open(&tar_path)
        .await
        .map_err(ApiError::internal)?;
    let length = file.metadata().await.map_err(ApiError::internal)?.len();
    let body = Body::from_stream(tokio_util::io::ReaderStream::new(file));
    Ok((
        [
            (header::CONTENT_TYPE, "application/x-tar".to_string()),
            (header::CONTENT_LENGTH, length.to_string()),
            (
                header::CONTENT_DISPOSITION,
                format!("attachment; filename=\"{folder}.tar\""),
            ),
        ],
        body,
    )
        .into_response())
}

fn build_export_tar(
    blobs: &curator_schema::BlobStore,
    prepared: &curator_export::prepare::PreparedExport,
    cache: &Path,
    folder: &str,
) -> Result<(), String> {
    std::fs::create_dir_all(cache).map_err(|e| e.to_string())?;
    let scratch = tempfile::Builder::new()
        .prefix(".export-")
        .tempdir_in(cache)
        .map_err(|e| e.to_string())?;
    let out = scratch.path().join(folder);
    let options = curator_export::write::ExportOptions {
        out: out.clone(),
        jobs: 2,
        link: true,
        seed: 0,
    };
    let stored: Vec<Value> = prepared.stored.iter().map(|(_, e)| e.clone()).collect();
    let computed = |_: &Path| -> Result<Vec<Value>, curator_export::write::BaselineFailure> {
        Ok(stored.clone())
    };
    curator_export::write::write_export(
        blobs,
        &prepared.manifest,
        prepared.row.manifest_sha256,
        &prepared.benchmark,
        &prepared.folds,
        &options,
        &computed,
    )
    .map_err(|e| e.to_string())?;
    let tar_temp = scratch.path().join("export.tar");
    let file = std::fs::File::create(&tar_temp).map_err(|e| e.to_string())?;
    let mut builder = tar::Builder::new(std::io::BufWriter::new(file));
    builder.follow_symlinks(false);
    builder.mode(tar::HeaderMode::Deterministic);
    builder
        .append_dir_all(folder, &out)
        .map_err(|e| e.to_string())?;
    let writer = builder.into_inner().map_err(|e| e.to_string())?;
    let file = writer.into_inner().map_err(|e| e.to_string())?;
    file.sync_all().map_err(|e| e.to_string())?;
    std::fs::rename(&tar_temp, cache.join(format!("{folder}.tar"))).map_err(|e| e.to_string())?;
    std::fs::File::open(cache)
        .and_then(|d| d.sync_all())
        .map_err(|e| e.to_string())?;
    Ok(())
}
