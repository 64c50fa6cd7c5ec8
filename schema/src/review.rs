//! Review of contributions (pending, accepted, rejected, with who decided and why) and the
//! releases cut from accepted ones. A release row and its list of contributions never change:
//! triggers in the schema refuse updates and deletes.

use std::collections::{HashMap, HashSet};

use serde::{Deserialize, Serialize};
use sqlx::Row;

use crate::media::MediaMetadata;
use crate::records::{BlobRow, ROWS_PER_STATEMENT, now_unix_ns};
use crate::sha256::Sha256;
use crate::store::{Store, StoreError};

/// What a contribution is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ContributionKind {
    /// One RSM journey (video or frames, wheel log, manifest).
    Journey,
    /// A volunteer's SHORT query stills and videos.
    Queries,
    /// A product's SHORT model views and masks.
    ModelViews,
}

impl ContributionKind {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Journey => "journey",
            Self::Queries => "queries",
            Self::ModelViews => "model_views",
        }
    }

    pub fn parse(text: &str) -> Option<Self> {
        match text {
            "journey" => Some(Self::Journey),
            "queries" => Some(Self::Queries),
            "model_views" => Some(Self::ModelViews),
            _ => None,
        }
    }

    /// The dataset the contribution belongs to: `rsm` or `short`.
    pub fn dataset(self) -> &'static str {
        match self {
            Self::Journey => "rsm",
            Self::Queries | Self::ModelViews => "short",
        }
    }

    /// Whether the contribution comes from a volunteer, and so needs their recorded consent.
    /// Model views are the maintainers' own studio work.
    pub fn needs_consent(self) -> bool {
        !matches!(self, Self::ModelViews)
    }
}

/// Where a contribution stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ReviewState {
    Pending,
    Accepted,
    Rejected,
}

impl ReviewState {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Pending => "pending",
            Self::Accepted => "accepted",
            Self::Rejected => "rejected",
        }
    }

    pub fn parse(text: &str) -> Option<Self> {
        match text {
            "pending" => Some(Self::Pending),
            "accepted" => Some(Self::Accepted),
            "rejected" => Some(Self::Rejected),
            _ => None,
        }
    }
}

/// What a contribution holds, counted. Read back by the API's clients, which refuse a field
/// they do not know.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContributionCounts {
    pub stills: u64,
    pub videos: u64,
    pub video_frames: u64,
    pub views: u64,
    pub masks: u64,
    pub products: u64,
    pub frames: u64,
}

/// One decision on a contribution, as its history keeps it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Decision {
    pub state: ReviewState,
    pub reason: Option<String>,
    pub decided_by: String,
    pub decided_unix_ns: i64,
    /// The paths of the files an acceptance left out, in path order (none for a rejection).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub left_out: Vec<String>,
}

/// One contribution as `review list` shows it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Contribution {
    #[serde(rename = "id")]
    pub contribution_id: i64,
    pub kind: ContributionKind,
    /// The volunteer, product id or journey id it is of.
    pub subject: String,
    pub state: ReviewState,
    pub volunteer: Option<String>,
    /// The consent form version recorded for the volunteer (queries) or in the journey's
    /// manifest; `None` when none was recorded (and for model views, which need none).
    pub consent: Option<String>,
    pub consent_required: bool,
    /// Whether the volunteer withdrew their consent: no new release holds it then.
    pub withdrawn: bool,
    pub reason: Option<String>,
    pub decided_by: Option<String>,
    pub decided_unix_ns: Option<i64>,
    pub created_unix_ns: i64,
    /// For a journey: its corridor, pass and device.
    pub corridor: Option<String>,
    pub pass: Option<u32>,
    pub device: Option<String>,
    pub counts: ContributionCounts,
    /// One line: what it is and how much of it.
    pub summary: String,
}

impl Contribution {
    /// Whether its consent is recorded (or not needed), and not withdrawn.
    pub fn consented(&self) -> bool {
        let recorded = self
            .consent
            .as_deref()
            .is_some_and(|c| !c.trim().is_empty());
        !self.withdrawn && (!self.consent_required || recorded)
    }
}

fn plural(n: u64, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

fn summary(c: &Contribution) -> String {
    let n = &c.counts;
    match c.kind {
        ContributionKind::Journey => format!(
            "journey {} pass {} on {}, {}",
            c.corridor.as_deref().unwrap_or("?"),
            c.pass.unwrap_or(0),
            c.device.as_deref().unwrap_or("?"),
            plural(n.frames, "frame", "frames")
        ),
        ContributionKind::Queries => format!(
            "queries of {}: {}, {} ({} VF frames) over {}",
            c.subject,
            plural(n.stills, "still", "stills"),
            plural(n.videos, "video", "videos"),
            n.video_frames,
            plural(n.products, "product", "products")
        ),
        ContributionKind::ModelViews => format!(
            "model views of {}: {}, {}",
            c.subject,
            plural(n.views, "view", "views"),
            plural(n.masks, "mask", "masks")
        ),
    }
}

/// Why a review action was refused.
#[derive(Debug, thiserror::Error)]
pub enum ReviewError {
    #[error("no contribution {0}: `curator review list` shows the contributions")]
    NotFound(i64),
    /// A file to leave out is not one of the contribution's records; nothing was decided.
    #[error("file {asset} is not a file of contribution {contribution}: nothing was decided")]
    NotInContribution { contribution: i64, asset: i64 },
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// A release as stored, and as the API lists it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReleaseRow {
    pub release_id: i64,
    /// `rsm` or `short`.
    pub dataset: String,
    pub version: String,
    /// `rsm-1.2.0`.
    pub name: String,
    pub parent: Option<String>,
    pub manifest_sha256: Sha256,
    pub records: u64,
    pub notes: String,
    pub created_by: String,
    pub created_unix_ns: i64,
}

/// A release to write; its manifest blob must already be published.
#[derive(Debug, Clone)]
pub struct NewRelease<'a> {
    pub dataset: &'a str,
    pub version: &'a str,
    pub semver: (u64, u64, u64),
    pub parent_release_id: Option<i64>,
    pub manifest_sha256: Sha256,
    pub manifest_bytes: u64,
    pub records: u64,
    pub notes: &'a str,
    pub created_by: &'a str,
    pub created_unix_ns: i64,
    pub contributions: &'a [i64],
}

fn to_i64(value: u64) -> i64 {
    i64::try_from(value).unwrap_or(i64::MAX)
}

fn count(row: &sqlx::sqlite::SqliteRow, column: &str) -> u64 {
    u64::try_from(row.get::<i64, _>(column)).unwrap_or(0)
}

impl Store {
    /// Contributions in id order, all or only those in `state`.
    pub async fn contributions(
        &self,
        state: Option<ReviewState>,
    ) -> Result<Vec<Contribution>, StoreError> {
        self.contributions_where(state, None).await
    }

    /// The ingest paths that only turned-down records have: records of rejected contributions,
    /// and files an acceptance left out. Findings about them are about files a maintainer
    /// turned down (a path some other record also has is not among them).
    pub async fn turned_down_paths(&self) -> Result<HashSet<String>, StoreError> {
        let rows = sqlx::query(
            "WITH latest AS (
                 SELECT MAX(event_id) AS event_id FROM review_events GROUP BY contribution_id),
             turned_down AS (
                 SELECT a.asset_id FROM assets a
                 JOIN contributions c ON c.contribution_id = a.contribution_id
                 WHERE c.state = 'rejected'
                 UNION
                 SELECT l.asset_id FROM review_left_out l
                 JOIN latest ON latest.event_id = l.event_id)
             SELECT DISTINCT a.source_path FROM assets a
             WHERE a.asset_id IN turned_down
               AND NOT EXISTS (
                   SELECT 1 FROM assets b
                   WHERE b.source_path = a.source_path AND b.asset_id NOT IN turned_down)",
        )
        .fetch_all(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        Ok(rows.iter().map(|row| row.get(0)).collect())
    }

    /// One contribution.
    pub async fn contribution(&self, id: i64) -> Result<Option<Contribution>, StoreError> {
        Ok(self.contributions_where(None, Some(id)).await?.pop())
    }

    async fn contributions_where(
        &self,
        state: Option<ReviewState>,
        id: Option<i64>,
    ) -> Result<Vec<Contribution>, StoreError> {
        let rows = sqlx::query(
            "SELECT c.contribution_id, c.kind, c.subject, c.state, c.reason, c.decided_by,
                    c.decided_unix_ns, c.created_unix_ns,
                    j.corridor, j.pass, j.device, j.volunteer AS journey_volunteer,
                    j.consent AS journey_consent, COALESCE(j.frame_count, 0) AS frames,
                    v.consent AS volunteer_consent,
                    EXISTS (SELECT 1 FROM withdrawals w WHERE w.volunteer =
                        CASE c.kind WHEN 'queries' THEN c.subject
                                    WHEN 'journey' THEN j.volunteer END) AS withdrawn,
                    (SELECT COUNT(*) FROM assets a WHERE a.contribution_id = c.contribution_id
                        AND a.role = 'query_still') AS stills,
                    (SELECT COUNT(*) FROM assets a WHERE a.contribution_id = c.contribution_id
                        AND a.role = 'query_video') AS videos,
                    (SELECT COUNT(*) FROM assets a WHERE a.contribution_id = c.contribution_id
                        AND a.role = 'model_view') AS views,
                    (SELECT COUNT(*) FROM assets a WHERE a.contribution_id = c.contribution_id
                        AND a.role = 'model_mask') AS masks,
                    (SELECT COUNT(DISTINCT a.product_id) FROM assets a
                        WHERE a.contribution_id = c.contribution_id) AS products,
                    (SELECT COUNT(*) FROM video_frames f JOIN assets a ON a.asset_id = f.asset_id
                        WHERE a.contribution_id = c.contribution_id) AS video_frames
             FROM contributions c
             LEFT JOIN journeys j ON j.contribution_id = c.contribution_id
             LEFT JOIN volunteers v ON c.kind = 'queries' AND v.volunteer = c.subject
             WHERE (?1 IS NULL OR c.state = ?1) AND (?2 IS NULL OR c.contribution_id = ?2)
             ORDER BY c.contribution_id",
        )
        .bind(state.map(ReviewState::as_str))
        .bind(id)
        .fetch_all(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        let mut out = Vec::with_capacity(rows.len());
        for row in rows {
            let kind_text: String = row.get("kind");
            let state_text: String = row.get("state");
            let (Some(kind), Some(state)) = (
                ContributionKind::parse(&kind_text),
                ReviewState::parse(&state_text),
            ) else {
                tracing::warn!(
                    contribution_id = row.get::<i64, _>("contribution_id"),
                    "skipping a malformed contribution row"
                );
                continue;
            };
            let subject: String = row.get("subject");
            let (volunteer, consent) = match kind {
                ContributionKind::Journey => {
                    (row.get("journey_volunteer"), row.get("journey_consent"))
                }
                ContributionKind::Queries => (Some(subject.clone()), row.get("volunteer_consent")),
                ContributionKind::ModelViews => (None, None),
            };
            let mut contribution = Contribution {
                contribution_id: row.get("contribution_id"),
                kind,
                subject,
                state,
                volunteer,
                consent,
                consent_required: kind.needs_consent(),
                withdrawn: row.get::<i64, _>("withdrawn") != 0,
                reason: row.get("reason"),
                decided_by: row.get("decided_by"),
                decided_unix_ns: row.get("decided_unix_ns"),
                created_unix_ns: row.get("created_unix_ns"),
                corridor: row.get("corridor"),
                pass: row
                    .get::<Option<i64>, _>("pass")
                    .and_then(|p| u32::try_from(p).ok()),
                device: row.get("device"),
                counts: ContributionCounts {
                    stills: count(&row, "stills"),
                    videos: count(&row, "videos"),
                    video_frames: count(&row, "video_frames"),
                    views: count(&row, "views"),
                    masks: count(&row, "masks"),
                    products: count(&row, "products"),
                    frames: count(&row, "frames"),
                },
                summary: String::new(),
            };
            contribution.summary = summary(&contribution);
            out.push(contribution);
        }
        Ok(out)
    }

    /// Every decision taken on contribution `id`, oldest first, with the files each left out.
    pub async fn decisions_of(&self, id: i64) -> Result<Vec<Decision>, StoreError> {
        let rows: Vec<(i64, String, Option<String>, String, i64)> = sqlx::query_as(
            "SELECT event_id, state, reason, decided_by, decided_unix_ns FROM review_events
             WHERE contribution_id = ? ORDER BY event_id",
        )
        .bind(id)
        .fetch_all(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        let left_out: Vec<(i64, String)> = sqlx::query_as(
            "SELECT l.event_id, a.source_path FROM review_left_out l
             JOIN review_events e ON e.event_id = l.event_id
             JOIN assets a ON a.asset_id = l.asset_id
             WHERE e.contribution_id = ? ORDER BY l.event_id, a.source_path",
        )
        .bind(id)
        .fetch_all(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        let mut paths: HashMap<i64, Vec<String>> = HashMap::new();
        for (event, path) in left_out {
            paths.entry(event).or_default().push(path);
        }
        rows.into_iter()
            .map(|(event, state, reason, decided_by, decided_unix_ns)| {
                Ok(Decision {
                    state: ReviewState::parse(&state).ok_or_else(|| {
                        self.inconsistent(format!("review event state {state:?}"))
                    })?,
                    reason,
                    decided_by,
                    decided_unix_ns,
                    left_out: paths.remove(&event).unwrap_or_default(),
                })
            })
            .collect()
    }

    /// The records (asset ids) that the latest decision on each contribution left out: a
    /// release of those contributions holds their other files only.
    pub async fn left_out_records(&self) -> Result<HashSet<i64>, StoreError> {
        let ids: Vec<i64> = sqlx::query_scalar(
            "SELECT l.asset_id FROM review_left_out l
             JOIN review_events e ON e.event_id = l.event_id
             WHERE e.event_id = (SELECT MAX(event_id) FROM review_events
                                 WHERE contribution_id = e.contribution_id)",
        )
        .fetch_all(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        Ok(ids.into_iter().collect())
    }

    /// The names of the releases that hold contribution `id`, in release order.
    pub async fn releases_holding(&self, id: i64) -> Result<Vec<String>, StoreError> {
        let rows: Vec<(String, String)> = sqlx::query_as(
            "SELECT r.dataset, r.version FROM release_contributions rc
             JOIN releases r ON r.release_id = rc.release_id
             WHERE rc.contribution_id = ? ORDER BY r.major, r.minor, r.patch",
        )
        .bind(id)
        .fetch_all(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        Ok(rows
            .into_iter()
            .map(|(dataset, version)| format!("{dataset}-{version}"))
            .collect())
    }

    /// The contributions the records at `paths` arrived in, as (path, contribution) pairs; a
    /// path several records share gives several.
    pub async fn contributions_of_paths(
        &self,
        paths: &[&str],
    ) -> Result<Vec<(String, i64)>, StoreError> {
        let mut out = Vec::new();
        for chunk in paths.chunks(ROWS_PER_STATEMENT * 4) {
            let mut query = sqlx::QueryBuilder::<sqlx::Sqlite>::new(
                "SELECT source_path, contribution_id FROM assets
                 WHERE contribution_id IS NOT NULL AND source_path IN (",
            );
            let mut list = query.separated(", ");
            for path in chunk {
                list.push_bind(*path);
            }
            query.push(")");
            let rows = query
                .build()
                .fetch_all(self.pool())
                .await
                .map_err(|e| self.database_error(e))?;
            out.extend(rows.iter().map(|row| (row.get(0), row.get(1))));
        }
        Ok(out)
    }

    /// Accepts or rejects a contribution (again, if it was decided before; the history is kept).
    pub async fn decide(
        &self,
        id: i64,
        state: ReviewState,
        reason: Option<&str>,
        decided_by: &str,
    ) -> Result<Contribution, ReviewError> {
        self.decide_leaving_out(id, state, reason, decided_by, &[])
            .await
    }

    /// [`Store::decide`], leaving out the contribution's records `leave_out` (asset ids): a
    /// release of it holds the others. Every id must be a record of the contribution, or
    /// nothing is decided.
    pub async fn decide_leaving_out(
        &self,
        id: i64,
        state: ReviewState,
        reason: Option<&str>,
        decided_by: &str,
        leave_out: &[i64],
    ) -> Result<Contribution, ReviewError> {
        debug_assert!(
            state != ReviewState::Pending,
            "a decision accepts or rejects"
        );
        let now = now_unix_ns();
        let mut tx = self
            .pool()
            .begin()
            .await
            .map_err(|e| self.database_error(e))?;
        let updated = sqlx::query(
            "UPDATE contributions SET state = ?, reason = ?, decided_by = ?, decided_unix_ns = ?
             WHERE contribution_id = ?",
        )
        .bind(state.as_str())
        .bind(reason)
        .bind(decided_by)
        .bind(now)
        .bind(id)
        .execute(&mut *tx)
        .await
        .map_err(|e| self.database_error(e))?;
        if updated.rows_affected() == 0 {
            return Err(ReviewError::NotFound(id));
        }
        let event: i64 = sqlx::query_scalar(
            "INSERT INTO review_events (contribution_id, state, reason, decided_by, decided_unix_ns)
             VALUES (?, ?, ?, ?, ?) RETURNING event_id",
        )
        .bind(id)
        .bind(state.as_str())
        .bind(reason)
        .bind(decided_by)
        .bind(now)
        .fetch_one(&mut *tx)
        .await
        .map_err(|e| self.database_error(e))?;
        let mut leave_out = leave_out.to_vec();
        leave_out.sort_unstable();
        leave_out.dedup();
        for asset in leave_out {
            let kept = sqlx::query(
                "INSERT INTO review_left_out (event_id, asset_id)
                 SELECT ?, asset_id FROM assets WHERE asset_id = ? AND contribution_id = ?",
            )
            .bind(event)
            .bind(asset)
            .bind(id)
            .execute(&mut *tx)
            .await
            .map_err(|e| self.database_error(e))?;
            if kept.rows_affected() == 0 {
                // Dropping the transaction rolls the decision back.
                return Err(ReviewError::NotInContribution {
                    contribution: id,
                    asset,
                });
            }
        }
        tx.commit().await.map_err(|e| self.database_error(e))?;
        self.contribution(id)
            .await?
            .ok_or(ReviewError::NotFound(id))
    }

    /// Every release, by dataset and then version order.
    pub async fn releases(&self) -> Result<Vec<ReleaseRow>, StoreError> {
        let rows = sqlx::query(
            "SELECT r.release_id, r.dataset, r.version, p.version AS parent, r.manifest_sha256,
                    r.records, r.notes, r.created_by, r.created_unix_ns
             FROM releases r LEFT JOIN releases p ON p.release_id = r.parent_release_id
             ORDER BY r.dataset, r.major, r.minor, r.patch",
        )
        .fetch_all(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        let mut out = Vec::with_capacity(rows.len());
        for row in rows {
            let sha: String = row.get("manifest_sha256");
            let Ok(manifest_sha256) = sha.parse::<Sha256>() else {
                continue;
            };
            let dataset: String = row.get("dataset");
            let version: String = row.get("version");
            out.push(ReleaseRow {
                release_id: row.get("release_id"),
                name: format!("{dataset}-{version}"),
                parent: row
                    .get::<Option<String>, _>("parent")
                    .map(|v| format!("{dataset}-{v}")),
                dataset,
                version,
                manifest_sha256,
                records: count(&row, "records"),
                notes: row.get("notes"),
                created_by: row.get("created_by"),
                created_unix_ns: row.get("created_unix_ns"),
            });
        }
        Ok(out)
    }

    /// Writes a release and the list of its contributions in one transaction.
    pub async fn insert_release(&self, release: &NewRelease<'_>) -> Result<i64, StoreError> {
        let mut tx = self
            .pool()
            .begin()
            .await
            .map_err(|e| self.database_error(e))?;
        let metadata = MediaMetadata {
            media_type: Some("application/json".into()),
            ..MediaMetadata::default()
        };
        let blob = BlobRow {
            sha256: &release.manifest_sha256,
            bytes: release.manifest_bytes,
            metadata: &metadata,
        };
        self.insert_blob_rows(&mut tx, &[blob], release.created_unix_ns)
            .await?;
        let (major, minor, patch) = release.semver;
        let inserted = sqlx::query(
            "INSERT INTO releases (dataset, version, major, minor, patch, parent_release_id,
                 manifest_sha256, records, notes, created_by, created_unix_ns)
             VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
        )
        .bind(release.dataset)
        .bind(release.version)
        .bind(to_i64(major))
        .bind(to_i64(minor))
        .bind(to_i64(patch))
        .bind(release.parent_release_id)
        .bind(release.manifest_sha256.to_hex())
        .bind(to_i64(release.records))
        .bind(release.notes)
        .bind(release.created_by)
        .bind(release.created_unix_ns)
        .execute(&mut *tx)
        .await
        .map_err(|e| self.database_error(e))?;
        let release_id = inserted.last_insert_rowid();
        for id in release.contributions {
            sqlx::query(
                "INSERT INTO release_contributions (release_id, contribution_id) VALUES (?, ?)",
            )
            .bind(release_id)
            .bind(id)
            .execute(&mut *tx)
            .await
            .map_err(|e| self.database_error(e))?;
        }
        tx.commit().await.map_err(|e| self.database_error(e))?;
        Ok(release_id)
    }

    /// The frames of the query video `asset_id`: (frame index, pts, blob), in frame order.
    pub async fn video_frames_of(
        &self,
        asset_id: i64,
    ) -> Result<Vec<(usize, f64, Sha256)>, StoreError> {
        let rows: Vec<(i64, f64, String)> = sqlx::query_as(
            "SELECT frame_index, pts_s, sha256 FROM video_frames WHERE asset_id = ?
             ORDER BY frame_index",
        )
        .bind(asset_id)
        .fetch_all(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        Ok(rows
            .into_iter()
            .filter_map(|(index, pts, sha)| {
                Some((usize::try_from(index).ok()?, pts, sha.parse().ok()?))
            })
            .collect())
    }

    /// The frames of SHORT query videos, by video record: (frame index, pts, blob).
    pub async fn video_frames_by_asset(
        &self,
    ) -> Result<std::collections::HashMap<i64, Vec<(usize, f64, Sha256)>>, StoreError> {
        let rows: Vec<(i64, i64, f64, String)> = sqlx::query_as(
            "SELECT asset_id, frame_index, pts_s, sha256 FROM video_frames
             ORDER BY asset_id, frame_index",
        )
        .fetch_all(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        let mut out: std::collections::HashMap<i64, Vec<(usize, f64, Sha256)>> =
            std::collections::HashMap::new();
        for (asset, index, pts, sha) in rows {
            let (Ok(index), Ok(sha)) = (usize::try_from(index), sha.parse::<Sha256>()) else {
                continue;
            };
            out.entry(asset).or_default().push((index, pts, sha));
        }
        Ok(out)
    }
}

/// A baseline's scores on a release, as stored.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BaselineResult {
    pub release_id: i64,
    pub benchmark: String,
    pub split_seed: u64,
    pub method: String,
    pub tool_version: String,
    /// The JSON object exports list under `computed`.
    pub entry: String,
}

impl Store {
    /// Keeps (or replaces) a baseline's scores on a release.
    pub async fn save_baseline(&self, result: &BaselineResult) -> Result<(), StoreError> {
        sqlx::query(
            "INSERT INTO baseline_results (release_id, benchmark, split_seed, method, tool_version,
                 entry, computed_unix_ns)
             VALUES (?, ?, ?, ?, ?, ?, ?)
             ON CONFLICT (release_id, benchmark, split_seed, method) DO UPDATE SET
                 tool_version = excluded.tool_version, entry = excluded.entry,
                 computed_unix_ns = excluded.computed_unix_ns",
        )
        .bind(result.release_id)
        .bind(&result.benchmark)
        .bind(to_i64(result.split_seed))
        .bind(&result.method)
        .bind(&result.tool_version)
        .bind(&result.entry)
        .bind(now_unix_ns())
        .execute(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        Ok(())
    }

    /// The stored baseline scores of a release's benchmark, by method name.
    pub async fn baselines(
        &self,
        release_id: i64,
        benchmark: &str,
        split_seed: u64,
    ) -> Result<Vec<BaselineResult>, StoreError> {
        let rows: Vec<(String, String, String)> = sqlx::query_as(
            "SELECT method, tool_version, entry FROM baseline_results
             WHERE release_id = ? AND benchmark = ? AND split_seed = ? ORDER BY method",
        )
        .bind(release_id)
        .bind(benchmark)
        .bind(to_i64(split_seed))
        .fetch_all(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        Ok(rows
            .into_iter()
            .map(|(method, tool_version, entry)| BaselineResult {
                release_id,
                benchmark: benchmark.into(),
                split_seed,
                method,
                tool_version,
                entry,
            })
            .collect())
    }
}
