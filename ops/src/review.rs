//! The read models of review: what the dashboard, the review, coverage, journey and "my
//! contributions" pages and the contributions API show, computed from the store (which
//! contributions a caller may see, what waits, which journeys' alignments found something,
//! which files fill which cell of a SHORT grid), and the decisions on contributions. The
//! adapters only render what these return.

use std::collections::{BTreeMap, HashMap};
use std::io::Seek;
use std::sync::Arc;

use curator_schema::{
    AssetRecord, AssetRole, Contribution, ContributionKind, Elevation, ReleaseRow, ReviewState,
    Sha256, StoreError, StoredAlignment, StoredJourney,
};
use curator_validate::short::{Severity, ShortInventory, ShortReport};

use crate::curation::{Caller, Curation};
use crate::wire;

/// Releases the dashboard lists, newest first.
pub const LATEST_RELEASES: usize = 10;

/// Why a read or a decision was refused.
#[derive(Debug, thiserror::Error)]
pub enum ReviewError {
    #[error("state {0:?}: expected pending, accepted or rejected")]
    InvalidState(String),
    #[error("{0:?} is not a contribution id (a whole number)")]
    InvalidId(String),
    #[error("no contribution {0} of yours")]
    NotFound(i64),
    #[error("a rejection needs a reason, which the volunteer will read")]
    ReasonRequired,
    #[error("only an acceptance leaves files out: a rejection turns down every file")]
    LeaveOutOnReject,
    #[error("contribution {contribution} has no file {path}: nothing was decided")]
    NotAFile { contribution: i64, path: String },
    #[error("the reason is {0} characters; keep it under {MAX_REASON_CHARS}")]
    ReasonTooLong(usize),
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// The SHORT checks over the whole store, with the catalogue and its model views and masks.
#[derive(Debug)]
pub struct ShortSnapshot {
    pub report: ShortReport,
    pub models: ShortInventory,
}

/// Whether `caller` may see `contribution`: a maintainer sees all, a volunteer their own.
pub fn visible(caller: &Caller, contribution: &Contribution) -> bool {
    caller.maintainer || contribution.volunteer.as_deref() == Some(caller.name.as_str())
}

/// A contribution id as a client writes it.
pub fn contribution_id(text: &str) -> Result<i64, ReviewError> {
    text.parse()
        .map_err(|_| ReviewError::InvalidId(text.to_string()))
}

/// A review state to filter by; none, empty or `all` means every state.
pub fn state_filter(text: Option<&str>) -> Result<Option<ReviewState>, ReviewError> {
    match text {
        None | Some("") | Some("all") => Ok(None),
        Some(text) => ReviewState::parse(text)
            .map(Some)
            .ok_or_else(|| ReviewError::InvalidState(text.to_string())),
    }
}

/// The contributions in state `wanted` (all when `None`) that `caller` may see.
pub async fn contributions(
    curation: &Curation,
    caller: &Caller,
    wanted: Option<ReviewState>,
) -> Result<Vec<Contribution>, StoreError> {
    Ok(curation
        .reader()
        .contributions(wanted)
        .await?
        .into_iter()
        .filter(|c| visible(caller, c))
        .collect())
}

/// The contributions recorded under `name`, whatever the caller's role.
pub async fn own_contributions(
    curation: &Curation,
    name: &str,
) -> Result<Vec<Contribution>, StoreError> {
    Ok(curation
        .reader()
        .contributions(None)
        .await?
        .into_iter()
        .filter(|c| c.volunteer.as_deref() == Some(name))
        .collect())
}

/// Contribution `id` if `caller` may see it.
pub async fn contribution(
    curation: &Curation,
    caller: &Caller,
    id: i64,
) -> Result<Contribution, ReviewError> {
    curation
        .reader()
        .contribution(id)
        .await?
        .filter(|c| visible(caller, c))
        .ok_or(ReviewError::NotFound(id))
}

/// Contribution `id` as the API shows it: with its journey's alignment for a journey.
pub async fn contribution_answer(
    curation: &Curation,
    caller: &Caller,
    id: i64,
) -> Result<wire::ContributionAnswer, ReviewError> {
    let contribution = contribution(curation, caller, id).await?;
    let mut journey = None;
    if contribution.kind == ContributionKind::Journey
        && let Ok(journey_id) = contribution.subject.parse::<i64>()
    {
        let alignment = curation.reader().alignment(journey_id).await?;
        journey = Some(wire::JourneyAlignment {
            id: journey_id,
            aligned: alignment.is_some(),
            offset_s: alignment.as_ref().map(|a| a.offset_s),
            offset_source: alignment.as_ref().map(|a| a.offset_source.clone()),
            findings: alignment
                .map(|a| {
                    a.findings
                        .iter()
                        .map(wire::AlignmentFinding::from)
                        .collect()
                })
                .unwrap_or_default(),
        });
    }
    Ok(wire::ContributionAnswer {
        contribution: (&contribution).into(),
        journey,
    })
}

/// A maintainer's decision on a contribution.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DecisionRequest {
    pub contribution_id: i64,
    pub to: ReviewState,
    /// Trimmed here; an empty reason is none.
    pub reason: Option<String>,
    /// The maintainer's name, recorded with the decision.
    pub by: String,
    /// Paths of the contribution's files to accept it without (an acceptance only).
    pub leave_out: Vec<String>,
}

/// Longest reason kept with a decision, in characters (the review form holds as much).
pub const MAX_REASON_CHARS: usize = 2000;

/// Records a decision, a rejection only with a reason (the volunteer reads it).
pub async fn decide(
    curation: &Curation,
    request: &DecisionRequest,
) -> Result<Contribution, ReviewError> {
    let reason = request
        .reason
        .as_deref()
        .map(str::trim)
        .filter(|r| !r.is_empty());
    if request.to == ReviewState::Rejected && reason.is_none() {
        return Err(ReviewError::ReasonRequired);
    }
    if let Some(length) = reason.map(|r| r.chars().count())
        && length > MAX_REASON_CHARS
    {
        return Err(ReviewError::ReasonTooLong(length));
    }
    if request.to == ReviewState::Rejected && !request.leave_out.is_empty() {
        return Err(ReviewError::LeaveOutOnReject);
    }
    let _guard = curation.ingest_guard().await;
    let store = curation.store();
    let leave_out = records_at(store, request.contribution_id, &request.leave_out).await?;
    let decided = store
        .decide_leaving_out(
            request.contribution_id,
            request.to,
            reason,
            &request.by,
            &leave_out,
        )
        .await
        .map_err(|error| match error {
            curator_schema::ReviewError::NotFound(id) => ReviewError::NotFound(id),
            curator_schema::ReviewError::NotInContribution {
                contribution,
                asset,
            } => ReviewError::NotAFile {
                contribution,
                path: format!("(record {asset})"),
            },
            curator_schema::ReviewError::Store(error) => ReviewError::Store(error),
        })?;
    tracing::info!(
        contribution = decided.contribution_id,
        state = decided.state.as_str(),
        left_out = leave_out.len(),
        by = %request.by,
        "contribution decided"
    );
    Ok(decided)
}

/// The records of contribution `id` at `paths` (every record a path names), or the first path
/// that names none of its files.
pub async fn records_at(
    store: &curator_schema::Store,
    id: i64,
    paths: &[String],
) -> Result<Vec<i64>, ReviewError> {
    if paths.is_empty() {
        return Ok(Vec::new());
    }
    let files = store.assets_of_contribution(id).await?;
    let mut records = Vec::new();
    for path in paths {
        let before = records.len();
        records.extend(files.iter().filter(|f| &f.path == path).map(|f| f.asset_id));
        if records.len() == before {
            return Err(ReviewError::NotAFile {
                contribution: id,
                path: path.clone(),
            });
        }
    }
    Ok(records)
}

/// The releases that hold contribution `id` as it was when they were made: a release never
/// changes, so a new decision on the contribution reaches only the releases made after it.
pub async fn releases_keeping(curation: &Curation, id: i64) -> Result<Vec<String>, StoreError> {
    curation.reader().releases_holding(id).await
}

/// The files the latest decision on contribution `id` left out, by path.
pub async fn left_out_now(curation: &Curation, id: i64) -> Result<Vec<String>, StoreError> {
    let history = curation.reader().decisions_of(id).await?;
    Ok(history
        .last()
        .map(|d| d.left_out.clone())
        .unwrap_or_default())
}

/// The records that arrived in contribution `id`, by path.
pub async fn contribution_files(
    curation: &Curation,
    id: i64,
) -> Result<Vec<AssetRecord>, StoreError> {
    curation.reader().assets_of_contribution(id).await
}

/// A journey whose alignment found errors or warnings.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FlaggedJourney {
    pub journey_id: i64,
    pub corridor: String,
    pub pass: u32,
    pub volunteer: String,
    pub errors: usize,
    pub warnings: usize,
    /// The findings' codes, sorted, each once.
    pub codes: Vec<String>,
}

/// What the maintainers' dashboard shows.
#[derive(Debug)]
pub struct Dashboard {
    pub pending: Vec<Contribution>,
    /// The latest releases, newest first.
    pub releases: Vec<ReleaseRow>,
    pub short: Arc<ShortSnapshot>,
    /// SHORT findings by code: their severity and how many, leaving out those about files
    /// only rejected contributions hold.
    pub short_codes: BTreeMap<&'static str, (Severity, usize)>,
    pub journeys: usize,
    pub unaligned: usize,
    pub flagged: Vec<FlaggedJourney>,
}

/// What waits for review, the latest releases and what the checks found.
pub async fn dashboard(curation: &Curation) -> Result<Dashboard, StoreError> {
    let reader = curation.reader();
    let pending = reader.contributions(Some(ReviewState::Pending)).await?;
    let mut releases = reader.releases().await?;
    releases.sort_by_key(|r| std::cmp::Reverse(r.created_unix_ns));
    releases.truncate(LATEST_RELEASES);

    let short = curation.short_snapshot().await?;
    // A turned-down file's findings (rejected, or left out) no longer ask anything of anyone.
    let turned_down = reader.turned_down_paths().await?;
    let mut short_codes: BTreeMap<&'static str, (Severity, usize)> = BTreeMap::new();
    let standing = short
        .report
        .findings
        .iter()
        .filter(|f| f.path.as_ref().is_none_or(|p| !turned_down.contains(p)));
    for finding in standing {
        short_codes
            .entry(finding.code)
            .or_insert((finding.severity, 0))
            .1 += 1;
    }

    let journeys = reader.list_journeys().await?;
    let unaligned = journeys.iter().filter(|j| j.offset_s.is_none()).count();
    let mut flagged = Vec::new();
    let rejected_journeys: std::collections::HashSet<i64> = reader
        .contributions(Some(ReviewState::Rejected))
        .await?
        .iter()
        .map(|c| c.contribution_id)
        .collect();
    let standing = journeys.iter().filter(|j| {
        j.findings > 0
            && j.contribution_id
                .is_none_or(|id| !rejected_journeys.contains(&id))
    });
    for journey in standing {
        let Some(alignment) = reader.alignment(journey.journey_id).await? else {
            continue;
        };
        let count = |severity: &str| {
            alignment
                .findings
                .iter()
                .filter(|f| f.severity == severity)
                .count()
        };
        let (errors, warnings) = (count("error"), count("warning"));
        if errors + warnings == 0 {
            continue;
        }
        let mut codes: Vec<String> = alignment.findings.iter().map(|f| f.code.clone()).collect();
        codes.sort();
        codes.dedup();
        flagged.push(FlaggedJourney {
            journey_id: journey.journey_id,
            corridor: journey.corridor.clone(),
            pass: journey.pass,
            volunteer: journey.volunteer.clone(),
            errors,
            warnings,
            codes,
        });
    }
    Ok(Dashboard {
        pending,
        releases,
        short,
        short_codes,
        journeys: journeys.len(),
        unaligned,
        flagged,
    })
}

/// Journey `id` if `caller` may see it: a maintainer sees all, a volunteer their own.
async fn visible_journey(
    curation: &Curation,
    caller: &Caller,
    id: &str,
) -> Result<Option<StoredJourney>, StoreError> {
    let Ok(journey_id) = id.parse::<i64>() else {
        return Ok(None);
    };
    Ok(curation
        .reader()
        .journey(journey_id)
        .await?
        .filter(|j| caller.maintainer || j.fields.volunteer == caller.name))
}

/// Journey `id` and its alignment, if `caller` may see the journey.
pub async fn aligned_journey(
    curation: &Curation,
    caller: &Caller,
    id: &str,
) -> Result<Option<(StoredJourney, Option<StoredAlignment>)>, StoreError> {
    let Some(journey) = visible_journey(curation, caller, id).await? else {
        return Ok(None);
    };
    let alignment = curation.reader().alignment(journey.journey_id).await?;
    Ok(Some((journey, alignment)))
}

/// A journey with its alignment and the contribution it arrived in.
#[derive(Debug)]
pub struct JourneyView {
    pub journey: StoredJourney,
    pub alignment: Option<StoredAlignment>,
    pub contribution: Option<Contribution>,
}

/// Journey `id` as its page shows it, if `caller` may see it.
pub async fn journey_view(
    curation: &Curation,
    caller: &Caller,
    id: &str,
) -> Result<Option<JourneyView>, StoreError> {
    let Some((journey, alignment)) = aligned_journey(curation, caller, id).await? else {
        return Ok(None);
    };
    let reader = curation.reader();
    let contribution = match reader
        .list_journeys()
        .await?
        .into_iter()
        .find(|j| j.journey_id == journey.journey_id)
        .and_then(|j| j.contribution_id)
    {
        Some(cid) => reader.contribution(cid).await?,
        None => None,
    };
    Ok(Some(JourneyView {
        journey,
        alignment,
        contribution,
    }))
}

/// The views and masks that claim one cell of a SHORT grid, by path.
#[derive(Debug, Default)]
pub struct CellFiles<'a> {
    pub views: Vec<&'a AssetRecord>,
    pub masks: Vec<&'a AssetRecord>,
}

/// A cell of a product's grid: the product, the elevation's index in
/// [`Elevation::HEIGHTS_CM`] and the rotation's index (30° steps).
pub type Cell = (String, usize, usize);

/// The model files of `records` by the grid cell they claim; records off the grid are left out.
pub fn cell_files(records: &[AssetRecord]) -> HashMap<Cell, CellFiles<'_>> {
    let mut cells: HashMap<Cell, CellFiles<'_>> = HashMap::new();
    for record in records {
        let (Some(cm), Some(deg)) = (record.elevation_cm, record.rotation_deg) else {
            continue;
        };
        let Some(e) = Elevation::HEIGHTS_CM.iter().position(|&h| h == cm) else {
            continue;
        };
        if deg % 30 != 0 || deg > 330 {
            continue;
        }
        let key = (record.product_id.to_string(), e, usize::from(deg / 30));
        let files = cells.entry(key).or_default();
        match record.role {
            AssetRole::ModelView => files.views.push(record),
            AssetRole::ModelMask => files.masks.push(record),
            AssetRole::QueryStill | AssetRole::QueryVideo => {}
        }
    }
    for files in cells.values_mut() {
        files.views.sort_by(|a, b| a.path.cmp(&b.path));
        files.masks.sort_by(|a, b| a.path.cmp(&b.path));
    }
    cells
}

/// A stored file opened to be shown, with what its bytes are.
#[derive(Debug)]
pub struct BlobFile {
    pub file: std::fs::File,
    pub length: u64,
    /// As the ingest would describe it; `None` when unknown.
    pub media_type: Option<String>,
}

/// Opens the blob `sha256` and reads its media type; `None` when the store has no such blob.
pub async fn open_blob(
    curation: &Curation,
    sha256: Sha256,
) -> Result<Option<BlobFile>, std::io::Error> {
    let path = curation.store().blobs().path_for(&sha256);
    let opened = tokio::task::spawn_blocking(move || -> std::io::Result<_> {
        let mut file = std::fs::File::open(&path)?;
        let length = file.metadata()?.len();
        // The same header-only recognition that described the blob when it was stored.
        let media_type = curator_ingest::metadata::describe(&mut file, length).media_type;
        file.rewind()?;
        Ok(BlobFile {
            file,
            length,
            media_type,
        })
    })
    .await
    .map_err(std::io::Error::other)?;
    match opened {
        Ok(found) => Ok(Some(found)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(e),
    }
}

/// Release `name` as the API shows it, with the benchmarks it can be exported as.
pub async fn release_answer(
    curation: &Curation,
    name: &str,
) -> Result<wire::ReleaseAnswer, curator_export::prepare::PrepareError> {
    let (row, manifest) = curator_export::prepare::find_release(curation.reader(), name).await?;
    let benchmarks = curator_export::benchmarks::benchmarks()
        .into_iter()
        .filter(|b| b.dataset.as_str() == row.dataset)
        .map(|b| b.name())
        .collect();
    let withdrawn = crate::consent::withdrawn_records(curation.reader(), &manifest).await?;
    Ok(wire::ReleaseAnswer {
        release: row,
        created: manifest.created,
        tool_version: manifest.tool_version,
        contributions: manifest.contributions.len(),
        benchmarks,
        withdrawn,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn contribution(volunteer: Option<&str>) -> Contribution {
        Contribution {
            contribution_id: 1,
            kind: ContributionKind::Queries,
            subject: "v01".into(),
            state: ReviewState::Pending,
            volunteer: volunteer.map(str::to_string),
            consent: None,
            consent_required: true,
            withdrawn: false,
            reason: None,
            decided_by: None,
            decided_unix_ns: None,
            created_unix_ns: 0,
            corridor: None,
            pass: None,
            device: None,
            counts: Default::default(),
            summary: String::new(),
        }
    }

    #[test]
    fn a_volunteer_sees_their_own_and_a_maintainer_all() {
        let v01 = Caller {
            name: "v01".into(),
            maintainer: false,
        };
        let maintainer = Caller {
            name: "m".into(),
            maintainer: true,
        };
        assert!(visible(&v01, &contribution(Some("v01"))));
        assert!(!visible(&v01, &contribution(Some("v02"))));
        assert!(!visible(&v01, &contribution(None)));
        assert!(visible(&maintainer, &contribution(None)));
    }

    #[test]
    fn filters_and_ids() {
        assert_eq!(state_filter(None).unwrap(), None);
        assert_eq!(state_filter(Some("all")).unwrap(), None);
        assert_eq!(
            state_filter(Some("pending")).unwrap(),
            Some(ReviewState::Pending)
        );
        assert!(matches!(
            state_filter(Some("done")),
            Err(ReviewError::InvalidState(_))
        ));
        assert_eq!(contribution_id("12").unwrap(), 12);
        assert_eq!(
            contribution_id("x").unwrap_err().to_string(),
            "\"x\" is not a contribution id (a whole number)"
        );
    }
}
