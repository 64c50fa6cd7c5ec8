//! `release create`: freezes the accepted, consented records of one dataset into a manifest,
//! after validating exactly those records; a blocking finding refuses the release unless the
//! maintainer allows its code.

use std::collections::{BTreeMap, BTreeSet, HashSet};
use std::path::PathBuf;

use curator_schema::{
    Contribution, ContributionKind, NewRelease, ReleaseRow, ReviewState, Sha256, Store, StoreError,
};
use curator_validate::short::ShortConfig;

use crate::description::Dataset;
use crate::manifest::{
    CodeCount, LeftOut, MANIFEST_FORMAT, Manifest, ManifestError, ParentRef, ReleasedContribution,
    ReleasedFinding, RemovedField, ValidationSummary, parse_version,
};
use crate::privacy;

mod gather;

use gather::{gather_rsm, gather_short};

/// Finding codes of the release itself (beside those of SHORT validation and of the journey
/// checks).
pub const RELEASE_CODES: &[(&str, &str)] = &[(
    "journey-not-aligned",
    "the journey has no alignment, so its frames have no ground truth: run `curator align`",
)];

/// What the maintainer asked for.
#[derive(Debug, Clone)]
pub struct ReleaseRequest {
    pub dataset: Dataset,
    pub version: String,
    pub notes: String,
    pub license: Option<String>,
    pub citation: Option<String>,
    pub created_by: String,
    /// Error codes that may stay (`--allow-findings`).
    pub allow_findings: Vec<String>,
    /// SHORT validation settings.
    pub short_config: ShortConfig,
    pub jobs: usize,
}

/// A release that was written.
#[derive(Debug, Clone)]
pub struct CreatedRelease {
    pub row: ReleaseRow,
    pub manifest: Manifest,
    /// Allowed codes that matched no finding (likely typos).
    pub unused_allowances: Vec<String>,
}

/// Why a release was refused.
#[derive(Debug, thiserror::Error)]
pub enum ReleaseError {
    #[error("--version {0:?}: expected X.Y.Z, three whole numbers like 1.0.0")]
    BadVersion(String),
    #[error("{0} already exists, and releases never change: choose a new --version")]
    Exists(String),
    #[error(
        "nothing to release for {dataset}: no accepted contribution with recorded consent \
         ({pending} pending, {unconsented} accepted without consent); see `curator review list`"
    )]
    Nothing {
        dataset: &'static str,
        pending: usize,
        unconsented: usize,
    },
    #[error("{0}")]
    Conflict(String),
    #[error(
        "{name} refused: {total} blocking finding(s) ({summary}); fix them, reject the \
         contributions, or name the codes with --allow-findings"
    )]
    Blocked {
        name: String,
        total: usize,
        summary: String,
        findings: Vec<ReleasedFinding>,
    },
    #[error(
        "{count} file(s) cannot be published (unreadable, damaged, or with private metadata \
         that cannot be removed); the first: {first}; repair the store, or reject their \
         contributions or replace the files"
    )]
    Unpublishable {
        count: usize,
        first: String,
        all: Vec<PrivacyScanError>,
    },
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// Why one file of a release cannot be published: it cannot be read, its bytes are not what
/// its name says, or its private metadata cannot be removed.
#[derive(Debug, thiserror::Error)]
pub enum PrivacyScanError {
    #[error("{record} (blob {}): cannot be read: {source}", path.display())]
    Read {
        record: String,
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{record} (blob {sha256}): {source}")]
    Strip {
        record: String,
        sha256: Sha256,
        source: privacy::PrivacyError,
    },
    #[error(
        "{record}: the stored blob {expected} is damaged (its bytes hash to {found}); \
         `curator check --blobs --repair --from DIR` puts it back from the original"
    )]
    Damaged {
        record: String,
        expected: Sha256,
        found: Sha256,
    },
}

fn unix_ns_to_rfc3339(ns: i64) -> String {
    jiff::Timestamp::from_nanosecond(i128::from(ns))
        .map(|t| t.strftime("%Y-%m-%dT%H:%M:%SZ").to_string())
        .unwrap_or_else(|_| "1970-01-01T00:00:00Z".into())
}

fn now_unix_ns() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
        .unwrap_or(0)
}

/// The kinds of contribution a dataset's release is made of.
fn kinds_of(dataset: Dataset) -> &'static [ContributionKind] {
    match dataset {
        Dataset::Rsm => &[ContributionKind::Journey],
        Dataset::Short => &[ContributionKind::Queries, ContributionKind::ModelViews],
    }
}

/// Creates the release: validate, freeze, store. Nothing is written when it is refused.
pub async fn create_release(
    store: &Store,
    request: &ReleaseRequest,
) -> Result<CreatedRelease, ReleaseError> {
    let semver = parse_version(&request.version)
        .ok_or_else(|| ReleaseError::BadVersion(request.version.clone()))?;
    let dataset = request.dataset;
    let name = format!("{}-{}", dataset.as_str(), request.version);
    let releases = store.releases().await?;
    if releases.iter().any(|r| r.name == name) {
        return Err(ReleaseError::Exists(name));
    }
    // The parent is the newest release of the dataset with a smaller version.
    let parent = releases
        .iter()
        .filter(|r| r.dataset == dataset.as_str())
        .filter_map(|r| parse_version(&r.version).map(|v| (v, r)))
        .filter(|(v, _)| *v < semver)
        .max_by_key(|(v, _)| *v)
        .map(|(_, r)| r.clone());

    let all = store.contributions(None).await?;
    let (included, left_out) = select_contributions(&all, dataset)?;
    let ids: HashSet<i64> = included.iter().map(|c| c.contribution_id).collect();

    let mut findings = Vec::new();
    let mut manifest = new_manifest(request, &name, parent.as_ref(), &included, left_out);
    manifest.withdrawn = withdrawn_volunteers(&all, dataset);
    match dataset {
        Dataset::Rsm => {
            manifest.rsm = Some(gather_rsm(store, &ids, &mut findings).await?);
            manifest.validation.settings = serde_json::json!({ "checks": "journey alignment" });
        }
        Dataset::Short => {
            let left_out = store.left_out_records().await?;
            record_left_out_files(store, &mut manifest, &ids, &left_out).await?;
            let (release, privacy) = gather_short(
                store,
                &ids,
                &left_out,
                &request.short_config,
                request.jobs,
                &mut findings,
            )
            .await?;
            manifest.short = Some(release);
            manifest.privacy = privacy;
            manifest.validation.settings =
                serde_json::to_value(&request.short_config).unwrap_or(serde_json::Value::Null);
        }
    }
    let forms: BTreeMap<String, Sha256> = store
        .consent_forms(None)
        .await?
        .into_iter()
        .map(|f| (f.version, f.sha256))
        .collect();
    fill_consent(&mut manifest, &forms);
    let unused_allowances = judge_findings(&mut manifest, findings, &name)?;
    let row = store_release(
        store,
        &mut manifest,
        request,
        semver,
        parent.as_ref(),
        &name,
    )
    .await?;
    Ok(CreatedRelease {
        row,
        manifest,
        unused_allowances,
    })
}

/// The dataset's accepted contributions with consent, and the accepted ones left out for want
/// of it (or because the volunteer withdrew it); refused when there is nothing to release.
fn select_contributions(
    all: &[Contribution],
    dataset: Dataset,
) -> Result<(Vec<&Contribution>, Vec<LeftOut>), ReleaseError> {
    let kinds = kinds_of(dataset);
    let mine: Vec<&Contribution> = all.iter().filter(|c| kinds.contains(&c.kind)).collect();
    let included: Vec<&Contribution> = mine
        .iter()
        .copied()
        .filter(|c| c.state == ReviewState::Accepted && c.consented())
        .collect();
    let left_out: Vec<LeftOut> = mine
        .iter()
        .filter(|c| c.state == ReviewState::Accepted && !c.consented())
        .map(|c| LeftOut {
            id: c.contribution_id,
            kind: c.kind.as_str().into(),
            subject: c.subject.clone(),
            reason: if c.withdrawn {
                curator_schema::WITHDRAWN_REASON.into()
            } else {
                "no consent recorded for the volunteer".into()
            },
        })
        .collect();
    if included.is_empty() {
        return Err(ReleaseError::Nothing {
            dataset: dataset.as_str(),
            pending: mine
                .iter()
                .filter(|c| c.state == ReviewState::Pending)
                .count(),
            unconsented: left_out.len(),
        });
    }
    Ok((included, left_out))
}

/// Names, per released contribution, the files its acceptance left out (none are released).
async fn record_left_out_files(
    store: &Store,
    manifest: &mut Manifest,
    ids: &HashSet<i64>,
    left_out: &HashSet<i64>,
) -> Result<(), ReleaseError> {
    if left_out.is_empty() {
        return Ok(());
    }
    let records = store
        .assets_where(|r| {
            left_out.contains(&r.asset_id) && r.contribution_id.is_some_and(|id| ids.contains(&id))
        })
        .await?;
    let mut by_contribution: BTreeMap<i64, Vec<String>> = BTreeMap::new();
    for r in records {
        if let Some(id) = r.contribution_id {
            by_contribution.entry(id).or_default().push(r.path);
        }
    }
    for c in &mut manifest.contributions {
        if let Some(mut paths) = by_contribution.remove(&c.id) {
            paths.sort();
            c.left_out_files = paths;
        }
    }
    Ok(())
}

/// The volunteers among the dataset's contributions who withdrew their consent, in name order.
fn withdrawn_volunteers(all: &[Contribution], dataset: Dataset) -> Vec<String> {
    let kinds = kinds_of(dataset);
    all.iter()
        .filter(|c| kinds.contains(&c.kind) && c.withdrawn)
        .filter_map(|c| c.volunteer.clone())
        .collect::<BTreeSet<String>>()
        .into_iter()
        .collect()
}

/// Each record's consent form version and each contribution's form hash, from the
/// contributions and the stored forms.
fn fill_consent(manifest: &mut Manifest, forms: &BTreeMap<String, Sha256>) {
    let mut by_contribution = BTreeMap::new();
    for c in &mut manifest.contributions {
        c.consent_sha256 = c.consent.as_ref().and_then(|v| forms.get(v)).copied();
        by_contribution.insert(c.id, c.consent.clone());
    }
    for q in manifest.short.iter_mut().flat_map(|s| &mut s.queries) {
        q.consent = by_contribution.get(&q.contribution_id).cloned().flatten();
    }
}

/// The manifest before the records are gathered and validated: no records, no findings, and
/// no creation time yet.
fn new_manifest(
    request: &ReleaseRequest,
    name: &str,
    parent: Option<&ReleaseRow>,
    included: &[&Contribution],
    left_out: Vec<LeftOut>,
) -> Manifest {
    Manifest {
        format: MANIFEST_FORMAT.into(),
        dataset: request.dataset,
        version: request.version.clone(),
        name: name.to_string(),
        parent: parent.map(|p| ParentRef {
            name: p.name.clone(),
            manifest_sha256: p.manifest_sha256,
        }),
        created: String::new(),
        created_by: request.created_by.clone(),
        tool_version: env!("CARGO_PKG_VERSION").into(),
        notes: request.notes.clone(),
        license: request.license.clone(),
        citation: request.citation.clone(),
        validation: ValidationSummary {
            settings: serde_json::Value::Null,
            allowed: {
                let mut allowed = request.allow_findings.clone();
                allowed.sort();
                allowed.dedup();
                allowed
            },
            counts: Vec::new(),
            findings: Vec::new(),
        },
        contributions: included
            .iter()
            .map(|c| ReleasedContribution {
                id: c.contribution_id,
                kind: c.kind.as_str().into(),
                subject: c.subject.clone(),
                volunteer: c.volunteer.clone(),
                consent: c.consent.clone(),
                consent_sha256: None,
                decided_by: c.decided_by.clone().unwrap_or_default(),
                reason: c.reason.clone(),
                left_out_files: Vec::new(),
            })
            .collect(),
        left_out,
        withdrawn: Vec::new(),
        rsm: None,
        short: None,
        privacy: Vec::new(),
    }
}

/// Findings, counted into the manifest; the blocking ones refuse the release unless allowed.
/// Returns the allowed codes that matched no finding.
fn judge_findings(
    manifest: &mut Manifest,
    mut findings: Vec<ReleasedFinding>,
    name: &str,
) -> Result<Vec<String>, ReleaseError> {
    findings.sort_by(|a: &ReleasedFinding, b| {
        (&a.code, &a.subject, &a.message).cmp(&(&b.code, &b.subject, &b.message))
    });
    let mut counts: BTreeMap<(String, String), u64> = BTreeMap::new();
    for f in &findings {
        *counts
            .entry((f.code.clone(), f.severity.clone()))
            .or_default() += 1;
    }
    manifest.validation.counts = counts
        .into_iter()
        .map(|((code, severity), count)| CodeCount {
            code,
            severity,
            count,
        })
        .collect();
    let allowed: BTreeSet<&str> = manifest
        .validation
        .allowed
        .iter()
        .map(String::as_str)
        .collect();
    let blocking: Vec<ReleasedFinding> = findings
        .iter()
        .filter(|f| f.severity == "error" && !allowed.contains(f.code.as_str()))
        .cloned()
        .collect();
    if !blocking.is_empty() {
        let mut by_code: BTreeMap<&str, usize> = BTreeMap::new();
        for f in &blocking {
            *by_code.entry(f.code.as_str()).or_default() += 1;
        }
        let summary = by_code
            .iter()
            .map(|(code, n)| format!("{n} × {code}"))
            .collect::<Vec<_>>()
            .join(", ");
        return Err(ReleaseError::Blocked {
            name: name.to_string(),
            total: blocking.len(),
            summary,
            findings: blocking,
        });
    }
    let present: BTreeSet<&str> = findings.iter().map(|f| f.code.as_str()).collect();
    let unused_allowances = allowed
        .iter()
        .filter(|code| !present.contains(*code))
        .map(|code| (*code).to_string())
        .collect();
    manifest.validation.findings = findings;
    Ok(unused_allowances)
}

/// Stamps the manifest with its creation time, stores it as a blob and records the release;
/// returns the release's row as read back.
async fn store_release(
    store: &Store,
    manifest: &mut Manifest,
    request: &ReleaseRequest,
    semver: (u64, u64, u64),
    parent: Option<&ReleaseRow>,
    name: &str,
) -> Result<ReleaseRow, ReleaseError> {
    let created_unix_ns = now_unix_ns();
    manifest.created = unix_ns_to_rfc3339(created_unix_ns);
    let bytes = manifest.to_bytes();
    let staged = store
        .blobs()
        .stage_bytes(&bytes)
        .map_err(|e| StoreError::Io {
            action: "staging the release manifest in",
            path: store.blobs().tmp_dir().to_path_buf(),
            source: e,
        })?;
    let manifest_sha256 = staged.sha256;
    store
        .blobs()
        .publish(vec![staged])
        .map_err(|e| StoreError::Io {
            action: "publishing the release manifest in",
            path: store.blobs().blobs_dir().to_path_buf(),
            source: e,
        })?;
    let contribution_ids: Vec<i64> = manifest.contributions.iter().map(|c| c.id).collect();
    let records = manifest.record_count();
    store
        .insert_release(&NewRelease {
            dataset: request.dataset.as_str(),
            version: &request.version,
            semver,
            parent_release_id: parent.map(|p| p.release_id),
            manifest_sha256,
            manifest_bytes: bytes.len() as u64,
            records,
            notes: &request.notes,
            created_by: &request.created_by,
            created_unix_ns,
            contributions: &contribution_ids,
        })
        .await?;
    let row = store
        .releases()
        .await?
        .into_iter()
        .find(|r| r.name == name)
        .ok_or_else(|| {
            ReleaseError::Conflict(format!("{name} was written but cannot be read back"))
        })?;
    Ok(row)
}

/// The manifest's form of a privacy report.
pub fn removed_fields(report: &privacy::PrivacyReport) -> Vec<RemovedField> {
    report
        .removed
        .iter()
        .map(|r| RemovedField {
            field: r.field.clone(),
            category: serde_json::to_value(r.category)
                .ok()
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_else(|| "other".into()),
            location: r.location.clone(),
        })
        .collect()
}

/// Why a release's stored manifest cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum StoredManifestError {
    #[error("{}: the manifest of {release} cannot be read: {source}", path.display())]
    Read {
        path: PathBuf,
        release: String,
        source: std::io::Error,
    },
    /// The blob's bytes no longer hash to the release's identity.
    #[error(
        "{}: the manifest of {release} is damaged: expected SHA-256 {expected}, found {found}",
        path.display()
    )]
    Damaged {
        path: PathBuf,
        release: String,
        expected: Sha256,
        found: Sha256,
    },
    #[error("{release}: {source}")]
    Invalid {
        release: String,
        source: ManifestError,
    },
}

/// Reads a release's manifest from the store.
pub fn read_manifest(store: &Store, row: &ReleaseRow) -> Result<Manifest, StoredManifestError> {
    let path = store.blobs().path_for(&row.manifest_sha256);
    let bytes = match std::fs::read(&path) {
        Ok(bytes) => bytes,
        Err(source) => {
            return Err(StoredManifestError::Read {
                path,
                release: row.name.clone(),
                source,
            });
        }
    };
    let found = Sha256::of_bytes(&bytes);
    if found != row.manifest_sha256 {
        return Err(StoredManifestError::Damaged {
            path,
            release: row.name.clone(),
            expected: row.manifest_sha256,
            found,
        });
    }
    Manifest::from_bytes(&bytes).map_err(|source| StoredManifestError::Invalid {
        release: row.name.clone(),
        source,
    })
}
