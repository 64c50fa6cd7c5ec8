//! `release create`: freezes the accepted, consented records of one dataset into a manifest,
//! after validating exactly those records; a blocking finding refuses the release unless the
//! maintainer allows its code.

use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet};
use std::path::PathBuf;

use curator_schema::{
    AssetRecord, AssetRole, Contribution, ContributionKind, NewRelease, ReleaseRow, ReviewState,
    Sha256, Store, StoreError,
};
use curator_validate::short::{self, Severity, ShortConfig, ShortInventory};

use crate::description::Dataset;
use crate::manifest::{
    CodeCount, Corridor, LeftOut, MANIFEST_FORMAT, Manifest, ManifestError, ParentRef,
    PrivacyEntry, ReleasedContribution, ReleasedFinding, ReleasedFrame, ReleasedJourney,
    ReleasedProduct, ReleasedQuery, ReleasedVideoFrame, ReleasedView, RemovedField, RsmRelease,
    ShortRelease, ValidationSummary, journey_record_id, parse_version,
};
use crate::privacy;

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
        "{count} file(s) cannot be published, as their private metadata cannot be removed; \
         the first: {first}; reject their contributions or replace the files"
    )]
    Unpublishable {
        count: usize,
        first: String,
        all: Vec<PrivacyScanError>,
    },
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// Why one file of a release cannot be published: its private metadata cannot be removed.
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
    match dataset {
        Dataset::Rsm => {
            manifest.rsm = Some(gather_rsm(store, &ids, &mut findings).await?);
            manifest.validation.settings = serde_json::json!({ "checks": "journey alignment" });
        }
        Dataset::Short => {
            let (release, privacy) = gather_short(
                store,
                &ids,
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
/// of it; refused when there is nothing to release.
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
            reason: "no consent recorded for the volunteer".into(),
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
                decided_by: c.decided_by.clone().unwrap_or_default(),
                reason: c.reason.clone(),
            })
            .collect(),
        left_out,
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

async fn gather_rsm(
    store: &Store,
    ids: &HashSet<i64>,
    findings: &mut Vec<ReleasedFinding>,
) -> Result<RsmRelease, ReleaseError> {
    let mut journeys = Vec::new();
    let mut seen: HashMap<String, i64> = HashMap::new();
    for summary in store.list_journeys().await? {
        if !summary.contribution_id.is_some_and(|id| ids.contains(&id)) {
            continue;
        }
        let record_id = journey_record_id(&summary.corridor, summary.pass);
        if let Some(other) = seen.insert(record_id.clone(), summary.journey_id) {
            return Err(ReleaseError::Conflict(format!(
                "journeys {other} and {} are both {} pass {} ({record_id}); a release holds one \
                 journey per corridor and pass: reject one of them with `curator review reject`",
                summary.journey_id, summary.corridor, summary.pass
            )));
        }
        let Some(journey) = store.journey(summary.journey_id).await? else {
            continue;
        };
        let alignment = store.alignment(summary.journey_id).await?;
        let positions: HashMap<usize, (Option<f64>, Option<f64>, String)> = alignment
            .as_ref()
            .map(|a| {
                a.frames
                    .iter()
                    .map(|(p, status)| (p.index, (p.position_m, p.uncertainty_m, status.clone())))
                    .collect()
            })
            .unwrap_or_default();
        match &alignment {
            None => findings.push(ReleasedFinding {
                code: "journey-not-aligned".into(),
                severity: "error".into(),
                subject: record_id.clone(),
                message: format!(
                    "journey {} ({record_id}) has no alignment: run `curator align {}`",
                    summary.journey_id, summary.journey_id
                ),
            }),
            Some(a) => findings.extend(a.findings.iter().map(|f| ReleasedFinding {
                code: f.code.clone(),
                severity: f.severity.clone(),
                subject: record_id.clone(),
                message: f.message.clone(),
            })),
        }
        let frames = journey
            .frames
            .iter()
            .map(|f| {
                let (position_m, uncertainty_m, status) = positions
                    .get(&f.index)
                    .cloned()
                    .unwrap_or((None, None, "not-aligned".into()));
                ReleasedFrame {
                    index: f.index,
                    pts_s: f.pts_s,
                    sha256: f.sha256,
                    position_m,
                    uncertainty_m,
                    status,
                }
            })
            .collect();
        journeys.push(ReleasedJourney {
            record_id,
            contribution_id: summary.contribution_id.unwrap_or_default(),
            corridor: summary.corridor.clone(),
            pass: summary.pass,
            device: summary.device.clone(),
            volunteer: summary.volunteer.clone(),
            consent: summary.consent.clone(),
            manifest_sha256: journey.manifest_sha256,
            video_sha256: journey.video_sha256,
            wheel_sha256: journey.wheel_sha256,
            offset_s: alignment.as_ref().map_or(0.0, |a| a.offset_s),
            offset_source: alignment
                .as_ref()
                .map_or_else(|| "none".into(), |a| a.offset_source.clone()),
            drift_ppm: alignment.as_ref().map_or(0.0, |a| a.drift_ppm),
            scale: alignment.as_ref().map_or(1.0, |a| a.scale),
            frames,
        });
    }
    journeys.sort_by(|a, b| (&a.corridor, a.pass).cmp(&(&b.corridor, b.pass)));
    let used: BTreeSet<&str> = journeys.iter().map(|j| j.corridor.as_str()).collect();
    let mut corridors: Vec<Corridor> = store
        .corridors()
        .await?
        .into_iter()
        .filter(|(c, _)| used.contains(c.as_str()))
        .map(|(corridor, length_m)| Corridor { corridor, length_m })
        .collect();
    corridors.sort_by(|a, b| a.corridor.cmp(&b.corridor));
    Ok(RsmRelease {
        corridors,
        journeys,
    })
}

/// `prd001_e1_r00` for a view or mask record.
fn view_record_id(record: &AssetRecord) -> Option<String> {
    let e = match record.elevation_cm? {
        17 => 1,
        47 => 2,
        68 => 3,
        _ => return None,
    };
    Some(format!(
        "{}_e{e}_r{:02}",
        record.product_id,
        record.rotation_deg? / 30
    ))
}

/// A SHORT finding as the manifest records it, its subject named by path or by cell.
fn released_finding(f: &short::Finding) -> ReleasedFinding {
    let subject = match (&f.path, &f.product_id, f.elevation_cm, f.rotation_deg) {
        (Some(path), _, _, _) => path.clone(),
        (None, Some(p), Some(e), Some(r)) => format!("{p} {e} cm {r}°"),
        (None, Some(p), _, _) => p.clone(),
        _ => String::new(),
    };
    ReleasedFinding {
        code: f.code.into(),
        severity: match f.severity {
            Severity::Error => "error".into(),
            Severity::Warning => "warning".into(),
        },
        subject,
        message: f.message.clone(),
    }
}

async fn gather_short(
    store: &Store,
    ids: &HashSet<i64>,
    config: &ShortConfig,
    jobs: usize,
    findings: &mut Vec<ReleasedFinding>,
) -> Result<(ShortRelease, Vec<PrivacyEntry>), ReleaseError> {
    let records = store
        .assets_where(|r| r.contribution_id.is_some_and(|id| ids.contains(&id)))
        .await?;
    let mut products: Vec<_> = store.products().await?.into_values().collect();
    products.sort_by_key(|p| p.product_id);

    // Validate exactly what is released; the frames of query videos are analysed too, so
    // that exports can compare them across splits.
    let run = short::analyse::analyse_pending_with_video_frames(store, jobs).await?;
    for (sha, reason) in &run.failed_to_read {
        tracing::warn!(%sha, reason, "a stored blob could not be read");
    }
    let inventory = ShortInventory {
        products: products.clone(),
        records: records.clone(),
    };
    let analyses = store.analyses().await?;
    let report = short::checks::check_short(&inventory, &analyses, config);
    findings.extend(report.findings.iter().map(released_finding));

    let frames_by_video = store.video_frames_by_asset().await?;
    let mut masks: HashMap<String, Sha256> = HashMap::new();
    for record in records.iter().filter(|r| r.role == AssetRole::ModelMask) {
        if let Some(id) = view_record_id(record)
            && masks.insert(id.clone(), record.sha256).is_some()
        {
            return Err(ReleaseError::Conflict(format!(
                "two accepted masks claim {id}; keep one (reject the other contribution)"
            )));
        }
    }
    let mut views = Vec::new();
    let mut queries = Vec::new();
    let mut seen: HashMap<String, String> = HashMap::new();
    for record in &records {
        let record_id = match record.role {
            AssetRole::ModelView => view_record_id(record),
            AssetRole::QueryStill | AssetRole::QueryVideo => Some(record.path.clone()),
            AssetRole::ModelMask => None,
        };
        let Some(record_id) = record_id else { continue };
        if let Some(other) = seen.insert(record_id.clone(), record.path.clone()) {
            return Err(ReleaseError::Conflict(format!(
                "two accepted records are {record_id} ({other} and {}); a release holds one: \
                 reject one of their contributions",
                record.path
            )));
        }
        let media_type = record
            .metadata
            .media_type
            .clone()
            .unwrap_or_else(|| "application/octet-stream".into());
        match record.role {
            AssetRole::ModelView => views.push(ReleasedView {
                mask_sha256: masks.get(&record_id).copied(),
                record_id,
                contribution_id: record.contribution_id.unwrap_or_default(),
                product_id: record.product_id.to_string(),
                elevation_cm: record.elevation_cm.unwrap_or_default(),
                rotation_deg: record.rotation_deg.unwrap_or_default(),
                sha256: record.sha256,
                media_type,
                width: record.metadata.width,
                height: record.metadata.height,
            }),
            _ => {
                // Every query path names its condition (SPEC §4), so ingest never stores a
                // query without one; a record that somehow lacks it has no group to go in.
                let (Some(condition), Some(group)) = (record.condition, record.group) else {
                    tracing::warn!(record = %record_id, "query without a condition left out");
                    continue;
                };
                queries.push(ReleasedQuery {
                    record_id,
                    contribution_id: record.contribution_id.unwrap_or_default(),
                    product_id: record.product_id.to_string(),
                    group,
                    volunteer: record.volunteer.clone().unwrap_or_default(),
                    condition,
                    device_make: record.device_make.clone(),
                    device_model: record.device_model.clone(),
                    sha256: record.sha256,
                    media_type,
                    width: record.metadata.width,
                    height: record.metadata.height,
                    frames: frames_by_video
                        .get(&record.asset_id)
                        .map(|frames| {
                            frames
                                .iter()
                                .map(|&(index, pts_s, sha256)| ReleasedVideoFrame {
                                    index,
                                    pts_s,
                                    sha256,
                                })
                                .collect()
                        })
                        .unwrap_or_default(),
                });
            }
        }
    }
    views.sort_by(|a, b| a.record_id.cmp(&b.record_id));
    queries.sort_by(|a, b| a.record_id.cmp(&b.record_id));

    // What exports will strip from each published original (SPEC §8), recorded with the release.
    let mut originals: Vec<(Sha256, String, String)> = views
        .iter()
        .map(|v| (v.sha256, v.media_type.clone(), v.record_id.clone()))
        .chain(views.iter().filter_map(|v| {
            v.mask_sha256
                .map(|m| (m, "image/png".to_string(), format!("{} mask", v.record_id)))
        }))
        .chain(
            queries
                .iter()
                .map(|q| (q.sha256, q.media_type.clone(), q.record_id.clone())),
        )
        .collect();
    originals.sort();
    originals.dedup_by(|a, b| a.0 == b.0);
    let privacy = privacy_record(store, originals, jobs).await?;

    Ok((
        ShortRelease {
            products: products
                .iter()
                .map(|p| ReleasedProduct {
                    product_id: p.product_id.to_string(),
                    name: p.name.clone(),
                    first_release: p.first_release,
                })
                .collect(),
            views,
            queries,
            dhash_threshold: config.dhash_threshold,
        },
        privacy,
    ))
}

/// Runs the privacy stripping over the blobs (on `jobs` threads) and keeps what it removed.
/// Goes on past a file it cannot clean, and names every such file.
async fn privacy_record(
    store: &Store,
    blobs: Vec<(Sha256, String, String)>,
    jobs: usize,
) -> Result<Vec<PrivacyEntry>, ReleaseError> {
    let store_blobs = store.blobs().clone();
    let outcome = tokio::task::spawn_blocking(move || {
        crate::parallel::map_in_order(&blobs, jobs, |(sha256, media_type, record)| {
            strip_record(&store_blobs, *sha256, media_type, record)
        })
    })
    .await
    .map_err(|e| ReleaseError::Conflict(format!("the privacy scan stopped: {e}")))?;
    let mut entries = Vec::new();
    let mut failures = Vec::new();
    for result in outcome {
        match result {
            Ok(Some(entry)) => entries.push(entry),
            Ok(None) => {}
            Err(message) => failures.push(message),
        }
    }
    if !failures.is_empty() {
        failures.sort_by_cached_key(PrivacyScanError::to_string);
        return Err(ReleaseError::Unpublishable {
            count: failures.len(),
            first: failures[0].to_string(),
            all: failures,
        });
    }
    entries.sort_by_key(|e| e.sha256);
    Ok(entries)
}

fn strip_record(
    blobs: &curator_schema::BlobStore,
    sha256: Sha256,
    media_type: &str,
    record: &str,
) -> Result<Option<PrivacyEntry>, PrivacyScanError> {
    let path = blobs.path_for(&sha256);
    let bytes = match std::fs::read(&path) {
        Ok(bytes) => bytes,
        Err(source) => {
            return Err(PrivacyScanError::Read {
                record: record.to_owned(),
                path,
                source,
            });
        }
    };
    let (_, report) =
        privacy::strip(media_type, &bytes).map_err(|source| PrivacyScanError::Strip {
            record: record.to_owned(),
            sha256,
            source,
        })?;
    Ok((!report.removed.is_empty()).then(|| PrivacyEntry {
        sha256,
        removed: removed_fields(&report),
    }))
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
