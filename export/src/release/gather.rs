//! Gathering the records of a release from the store and validating them: journeys for
//! RSM; products, views and queries, with the privacy scan of their files, for SHORT.

use std::collections::{BTreeSet, HashMap, HashSet};

use curator_schema::{AssetRecord, AssetRole, Sha256, Store};
use curator_validate::short::{self, Severity, ShortConfig, ShortInventory};

use super::{PrivacyScanError, ReleaseError, removed_fields};
use crate::manifest::{
    Corridor, PrivacyEntry, ReleasedFinding, ReleasedFrame, ReleasedJourney, ReleasedProduct,
    ReleasedQuery, ReleasedVideoFrame, ReleasedView, RsmRelease, ShortRelease, journey_record_id,
};
use crate::privacy;

pub(super) async fn gather_rsm(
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

pub(super) async fn gather_short(
    store: &Store,
    ids: &HashSet<i64>,
    left_out: &HashSet<i64>,
    config: &ShortConfig,
    jobs: usize,
    findings: &mut Vec<ReleasedFinding>,
) -> Result<(ShortRelease, Vec<PrivacyEntry>), ReleaseError> {
    let records = store
        .assets_where(|r| {
            r.contribution_id.is_some_and(|id| ids.contains(&id)) && !left_out.contains(&r.asset_id)
        })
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
                    // Filled from the contribution once the manifest is whole.
                    consent: None,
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
    // The bytes are read for the scan anyway: a release must not freeze a blob that no
    // longer is what its name says.
    let found = Sha256::of_bytes(&bytes);
    if found != sha256 {
        return Err(PrivacyScanError::Damaged {
            record: record.to_owned(),
            expected: sha256,
            found,
        });
    }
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
