//! The store's RSM queries: corridors, journeys with their frames and wheel samples, their
//! alignments and findings; and the frames of SHORT query videos.

use std::collections::HashMap;

use serde::Serialize;
use sqlx::Row;

use crate::media::MediaMetadata;
use crate::records::{BlobRow, ROWS_PER_STATEMENT, now_unix_ns};
use crate::sha256::Sha256;
use crate::short::{Condition, QueryGroup};
use crate::store::{Store, StoreError};

/// A blob a new row will point at; it must already be published.
#[derive(Debug, Clone)]
pub struct BlobRef {
    pub sha256: Sha256,
    pub bytes: u64,
    pub metadata: MediaMetadata,
}

impl BlobRef {
    fn row(&self) -> BlobRow<'_> {
        BlobRow {
            sha256: &self.sha256,
            bytes: self.bytes,
            metadata: &self.metadata,
        }
    }
}

/// A frame to store: of a journey, or of a SHORT query video.
#[derive(Debug, Clone)]
pub struct NewFrame {
    pub index: usize,
    pub pts_s: f64,
    pub blob: BlobRef,
    pub motion_energy: Option<f64>,
}

/// A wheel-log sample as stored.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StoredWheelSample {
    pub line: u64,
    pub t_unix_ns: i64,
    pub ticks: Option<i64>,
    pub distance_m: f64,
}

/// How much of a wheel log is stored for a journey: its sample count and its first and last
/// samples. A log can hold a million rows, and a journey read for a page, a release or an
/// alignment needs only these; [`Store::wheel_samples`] streams the rows themselves.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct WheelExtent {
    pub samples: usize,
    pub first: Option<StoredWheelSample>,
    pub last: Option<StoredWheelSample>,
}

impl WheelExtent {
    /// Seconds and metres from the first sample to the last.
    pub fn span(&self) -> Option<(f64, f64)> {
        let (a, b) = self.first.zip(self.last)?;
        Some((
            (b.t_unix_ns - a.t_unix_ns) as f64 / 1e9,
            b.distance_m - a.distance_m,
        ))
    }
}

/// A journey's fields from `journey.toml` and what ingest derived.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JourneyFields {
    pub corridor: String,
    pub pass: u32,
    pub device: String,
    pub volunteer: String,
    pub consent: Option<String>,
    pub notes: Option<String>,
    /// The folder it was ingested from.
    pub source_path: String,
    /// The first frame's time on the phone clock, Unix nanoseconds.
    pub video_start_unix_ns: i64,
    /// How `video_start_unix_ns` was obtained (for example `creation-time-is-start`).
    pub start_rule: String,
    /// How far the start may be off, seconds.
    pub start_uncertainty_s: f64,
    pub clock_offset_s: Option<f64>,
    /// `[[sync]]` events as JSON.
    pub sync_events: String,
}

/// A journey to store, with every blob already published.
#[derive(Debug, Clone)]
pub struct NewJourney {
    pub content_key: Sha256,
    pub fields: JourneyFields,
    pub manifest: BlobRef,
    pub video: Option<BlobRef>,
    pub wheel: BlobRef,
    pub wheel_metadata: Vec<(String, String)>,
    pub wheel_samples: Vec<StoredWheelSample>,
    pub frames: Vec<NewFrame>,
}

/// A stored frame of a journey.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StoredFrame {
    pub index: usize,
    pub pts_s: f64,
    pub sha256: Sha256,
    pub motion_energy: Option<f64>,
}

/// A stored journey, whole.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StoredJourney {
    pub journey_id: i64,
    #[serde(flatten)]
    pub fields: JourneyFields,
    pub manifest_sha256: Sha256,
    pub video_sha256: Option<Sha256>,
    pub wheel_sha256: Sha256,
    pub wheel_metadata: Vec<(String, String)>,
    pub wheel: WheelExtent,
    pub frames: Vec<StoredFrame>,
}

/// One line of `curator journey list`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JourneySummary {
    pub journey_id: i64,
    pub corridor: String,
    pub pass: u32,
    pub device: String,
    pub volunteer: String,
    pub frame_count: usize,
    pub offset_source: Option<String>,
    pub offset_s: Option<f64>,
    pub findings: usize,
    /// The contribution under review that the journey is.
    pub contribution_id: Option<i64>,
    pub consent: Option<String>,
}

/// A frame's stored position.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StoredPosition {
    pub index: usize,
    pub t_wheel_unix_s: f64,
    pub position_m: Option<f64>,
    pub uncertainty_m: Option<f64>,
}

/// A stored journey finding.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StoredFinding {
    pub code: String,
    pub severity: String,
    pub message: String,
    pub first_frame: Option<usize>,
    pub last_frame: Option<usize>,
}

/// A journey's stored alignment.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StoredAlignment {
    pub offset_s: f64,
    pub offset_source: String,
    pub drift_ppm: f64,
    pub confidence: f64,
    pub scale: f64,
    pub residuals_s: Vec<f64>,
    /// Each frame's position with its status (`ok`, `before-log`, ...).
    pub frames: Vec<(StoredPosition, String)>,
    pub findings: Vec<StoredFinding>,
}

fn to_i64(value: u64) -> i64 {
    i64::try_from(value).unwrap_or(i64::MAX)
}

fn parse_sha(text: &str) -> Result<Sha256, sqlx::Error> {
    text.parse()
        .map_err(|e: crate::sha256::ParseSha256Error| sqlx::Error::Decode(Box::new(e)))
}

impl Store {
    /// Writes the corridors catalogue (new corridors added, lengths updated).
    pub async fn upsert_corridors(&self, corridors: &[(String, f64)]) -> Result<(), StoreError> {
        let mut tx = self
            .pool()
            .begin()
            .await
            .map_err(|e| self.database_error(e))?;
        for (corridor, length_m) in corridors {
            sqlx::query(
                "INSERT INTO corridors (corridor, length_m) VALUES (?, ?)
                 ON CONFLICT (corridor) DO UPDATE SET length_m = excluded.length_m",
            )
            .bind(corridor)
            .bind(length_m)
            .execute(&mut *tx)
            .await
            .map_err(|e| self.database_error(e))?;
        }
        tx.commit().await.map_err(|e| self.database_error(e))
    }

    /// The corridors catalogue: corridor → surveyed length in metres.
    pub async fn corridors(&self) -> Result<HashMap<String, f64>, StoreError> {
        let rows: Vec<(String, f64)> = sqlx::query_as("SELECT corridor, length_m FROM corridors")
            .fetch_all(self.pool())
            .await
            .map_err(|e| self.database_error(e))?;
        Ok(rows.into_iter().collect())
    }

    /// Stores a journey in one transaction. Returns its id and whether it was new (`false`: the
    /// same manifest, video and wheel log were stored before, and nothing changed).
    pub async fn insert_journey(&self, journey: &NewJourney) -> Result<(i64, bool), StoreError> {
        let now = now_unix_ns();
        let key = journey.content_key.to_hex();
        let mut tx = self
            .pool()
            .begin()
            .await
            .map_err(|e| self.database_error(e))?;
        let existing: Option<(i64,)> =
            sqlx::query_as("SELECT journey_id FROM journeys WHERE content_key = ?")
                .bind(&key)
                .fetch_optional(&mut *tx)
                .await
                .map_err(|e| self.database_error(e))?;
        if let Some((journey_id,)) = existing {
            return Ok((journey_id, false));
        }
        let mut blobs = vec![journey.manifest.row(), journey.wheel.row()];
        blobs.extend(journey.video.iter().map(BlobRef::row));
        blobs.extend(journey.frames.iter().map(|f| f.blob.row()));
        self.insert_blob_rows(&mut tx, &blobs, now).await?;

        let f = &journey.fields;
        let result = sqlx::query(
            "INSERT INTO journeys (content_key, corridor, pass, device, volunteer, consent, notes,
                 source_path, manifest_sha256, video_sha256, wheel_sha256, video_start_unix_ns,
                 start_rule, start_uncertainty_s, clock_offset_s, sync_events, frame_count,
                 ingested_unix_ns)
             VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
        )
        .bind(&key)
        .bind(&f.corridor)
        .bind(f.pass)
        .bind(&f.device)
        .bind(&f.volunteer)
        .bind(&f.consent)
        .bind(&f.notes)
        .bind(&f.source_path)
        .bind(journey.manifest.sha256.to_hex())
        .bind(journey.video.as_ref().map(|v| v.sha256.to_hex()))
        .bind(journey.wheel.sha256.to_hex())
        .bind(f.video_start_unix_ns)
        .bind(&f.start_rule)
        .bind(f.start_uncertainty_s)
        .bind(f.clock_offset_s)
        .bind(&f.sync_events)
        .bind(to_i64(journey.frames.len() as u64))
        .bind(now)
        .execute(&mut *tx)
        .await
        .map_err(|e| self.database_error(e))?;
        let journey_id = result.last_insert_rowid();
        if let Some(consent) = &f.consent {
            crate::consent::record_declared(
                &mut tx,
                &f.volunteer,
                consent,
                "journey.toml",
                Some(journey_id),
                now,
            )
            .await
            .map_err(|e| self.database_error(e))?;
        }
        let contribution = sqlx::query(
            "INSERT INTO contributions (kind, subject, created_unix_ns) VALUES ('journey', ?, ?)",
        )
        .bind(journey_id.to_string())
        .bind(now)
        .execute(&mut *tx)
        .await
        .map_err(|e| self.database_error(e))?;
        sqlx::query("UPDATE journeys SET contribution_id = ? WHERE journey_id = ?")
            .bind(contribution.last_insert_rowid())
            .bind(journey_id)
            .execute(&mut *tx)
            .await
            .map_err(|e| self.database_error(e))?;
        crate::consent::reject_withdrawn_pending(&mut tx, now)
            .await
            .map_err(|e| self.database_error(e))?;

        for chunk in journey.frames.chunks(ROWS_PER_STATEMENT) {
            let mut insert = sqlx::QueryBuilder::<sqlx::Sqlite>::new(
                "INSERT INTO journey_frames (journey_id, frame_index, pts_s, sha256, motion_energy) ",
            );
            insert.push_values(chunk, |mut row, frame| {
                row.push_bind(journey_id)
                    .push_bind(to_i64(frame.index as u64))
                    .push_bind(frame.pts_s)
                    .push_bind(frame.blob.sha256.to_hex())
                    .push_bind(frame.motion_energy);
            });
            insert
                .build()
                .execute(&mut *tx)
                .await
                .map_err(|e| self.database_error(e))?;
        }
        for chunk in journey.wheel_samples.chunks(ROWS_PER_STATEMENT * 2) {
            let mut insert = sqlx::QueryBuilder::<sqlx::Sqlite>::new(
                "INSERT INTO wheel_samples (journey_id, line, t_unix_ns, ticks, distance_m) ",
            );
            insert.push_values(chunk, |mut row, sample| {
                row.push_bind(journey_id)
                    .push_bind(to_i64(sample.line))
                    .push_bind(sample.t_unix_ns)
                    .push_bind(sample.ticks)
                    .push_bind(sample.distance_m);
            });
            insert
                .build()
                .execute(&mut *tx)
                .await
                .map_err(|e| self.database_error(e))?;
        }
        for (position, (key, value)) in journey.wheel_metadata.iter().enumerate() {
            sqlx::query(
                "INSERT INTO wheel_metadata (journey_id, position, key, value) VALUES (?, ?, ?, ?)",
            )
            .bind(journey_id)
            .bind(to_i64(position as u64))
            .bind(key)
            .bind(value)
            .execute(&mut *tx)
            .await
            .map_err(|e| self.database_error(e))?;
        }
        tx.commit().await.map_err(|e| self.database_error(e))?;
        Ok((journey_id, true))
    }

    /// The id of the journey stored with this content key, if any.
    pub async fn journey_id_by_content_key(
        &self,
        content_key: &Sha256,
    ) -> Result<Option<i64>, StoreError> {
        let found: Option<(i64,)> =
            sqlx::query_as("SELECT journey_id FROM journeys WHERE content_key = ?")
                .bind(content_key.to_hex())
                .fetch_optional(self.pool())
                .await
                .map_err(|e| self.database_error(e))?;
        Ok(found.map(|(id,)| id))
    }

    /// Loads a stored journey with its frames and wheel samples, or `None` if there is none
    /// with this id.
    pub async fn journey(&self, journey_id: i64) -> Result<Option<StoredJourney>, StoreError> {
        let error = |e| self.database_error(e);
        let Some(row) = sqlx::query(
            "SELECT corridor, pass, device, volunteer, consent, notes, source_path,
                    manifest_sha256, video_sha256, wheel_sha256, video_start_unix_ns, start_rule,
                    start_uncertainty_s, clock_offset_s, sync_events
             FROM journeys WHERE journey_id = ?",
        )
        .bind(journey_id)
        .fetch_optional(self.pool())
        .await
        .map_err(error)?
        else {
            return Ok(None);
        };
        let fields = JourneyFields {
            corridor: row.get("corridor"),
            pass: row.get("pass"),
            device: row.get("device"),
            volunteer: row.get("volunteer"),
            consent: row.get("consent"),
            notes: row.get("notes"),
            source_path: row.get("source_path"),
            video_start_unix_ns: row.get("video_start_unix_ns"),
            start_rule: row.get("start_rule"),
            start_uncertainty_s: row.get("start_uncertainty_s"),
            clock_offset_s: row.get("clock_offset_s"),
            sync_events: row.get("sync_events"),
        };
        let manifest_sha256 = parse_sha(row.get("manifest_sha256")).map_err(error)?;
        let wheel_sha256 = parse_sha(row.get("wheel_sha256")).map_err(error)?;
        let video_sha256 = match row.get::<Option<String>, _>("video_sha256") {
            Some(text) => Some(parse_sha(&text).map_err(error)?),
            None => None,
        };
        let frames = sqlx::query(
            "SELECT frame_index, pts_s, sha256, motion_energy FROM journey_frames
             WHERE journey_id = ? ORDER BY frame_index",
        )
        .bind(journey_id)
        .fetch_all(self.pool())
        .await
        .map_err(error)?
        .into_iter()
        .map(|row| {
            Ok(StoredFrame {
                index: usize::try_from(row.get::<i64, _>(0)).unwrap_or(0),
                pts_s: row.get(1),
                sha256: parse_sha(row.get(2))?,
                motion_energy: row.get(3),
            })
        })
        .collect::<Result<Vec<_>, sqlx::Error>>()
        .map_err(error)?;
        let wheel = self.wheel_extent(journey_id).await?;
        let wheel_metadata: Vec<(String, String)> = sqlx::query_as(
            "SELECT key, value FROM wheel_metadata WHERE journey_id = ? ORDER BY position",
        )
        .bind(journey_id)
        .fetch_all(self.pool())
        .await
        .map_err(error)?;
        Ok(Some(StoredJourney {
            journey_id,
            fields,
            manifest_sha256,
            video_sha256,
            wheel_sha256,
            wheel_metadata,
            wheel,
            frames,
        }))
    }

    /// The count and the first and last of a journey's stored wheel samples, read through the
    /// primary key without visiting the rows between.
    async fn wheel_extent(&self, journey_id: i64) -> Result<WheelExtent, StoreError> {
        let error = |e| self.database_error(e);
        let samples: i64 =
            sqlx::query_scalar("SELECT COUNT(*) FROM wheel_samples WHERE journey_id = ?")
                .bind(journey_id)
                .fetch_one(self.pool())
                .await
                .map_err(error)?;
        let mut ends = [None, None];
        for (end, sql) in ends.iter_mut().zip([
            "SELECT line, t_unix_ns, ticks, distance_m FROM wheel_samples
             WHERE journey_id = ? ORDER BY line ASC LIMIT 1",
            "SELECT line, t_unix_ns, ticks, distance_m FROM wheel_samples
             WHERE journey_id = ? ORDER BY line DESC LIMIT 1",
        ]) {
            *end = sqlx::query(sql)
                .bind(journey_id)
                .fetch_optional(self.pool())
                .await
                .map_err(error)?
                .map(|row| wheel_sample(&row));
        }
        let [first, last] = ends;
        Ok(WheelExtent {
            samples: usize::try_from(samples).unwrap_or(0),
            first,
            last,
        })
    }

    /// Every stored wheel sample of a journey in line order, handed to `each` one at a time as
    /// they are read: a million-row log is never held as database rows.
    pub async fn wheel_samples(
        &self,
        journey_id: i64,
        mut each: impl FnMut(StoredWheelSample),
    ) -> Result<(), StoreError> {
        let error = |e| self.database_error(e);
        let mut rows = sqlx::query(
            "SELECT line, t_unix_ns, ticks, distance_m FROM wheel_samples
             WHERE journey_id = ? ORDER BY line",
        )
        .bind(journey_id)
        .fetch(self.pool());
        while let Some(row) = futures_util::TryStreamExt::try_next(&mut rows)
            .await
            .map_err(error)?
        {
            each(wheel_sample(&row));
        }
        Ok(())
    }

    /// Every journey, in id order, with its alignment state.
    pub async fn list_journeys(&self) -> Result<Vec<JourneySummary>, StoreError> {
        let rows = sqlx::query(
            "SELECT j.journey_id, j.corridor, j.pass, j.device, j.volunteer, j.frame_count,
                    a.offset_source, a.offset_s,
                    (SELECT COUNT(*) FROM journey_findings f WHERE f.journey_id = j.journey_id),
                    j.contribution_id, j.consent
             FROM journeys j LEFT JOIN alignments a ON a.journey_id = j.journey_id
             ORDER BY j.journey_id",
        )
        .fetch_all(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        Ok(rows
            .into_iter()
            .map(|row| JourneySummary {
                journey_id: row.get(0),
                corridor: row.get(1),
                pass: row.get(2),
                device: row.get(3),
                volunteer: row.get(4),
                frame_count: usize::try_from(row.get::<i64, _>(5)).unwrap_or(0),
                offset_source: row.get(6),
                offset_s: row.get(7),
                findings: usize::try_from(row.get::<i64, _>(8)).unwrap_or(0),
                contribution_id: row.get(9),
                consent: row.get(10),
            })
            .collect())
    }

    /// Replaces a journey's alignment, positions and findings in one transaction.
    pub async fn save_alignment(
        &self,
        journey_id: i64,
        alignment: &StoredAlignment,
    ) -> Result<(), StoreError> {
        let error = |e| self.database_error(e);
        let mut tx = self.pool().begin().await.map_err(error)?;
        // Positions and findings go with the alignment row (ON DELETE CASCADE).
        sqlx::query("DELETE FROM alignments WHERE journey_id = ?")
            .bind(journey_id)
            .execute(&mut *tx)
            .await
            .map_err(error)?;
        sqlx::query(
            "INSERT INTO alignments (journey_id, offset_s, offset_source, drift_ppm, confidence,
                 scale, residuals_s, aligned_unix_ns) VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
        )
        .bind(journey_id)
        .bind(alignment.offset_s)
        .bind(&alignment.offset_source)
        .bind(alignment.drift_ppm)
        .bind(alignment.confidence)
        .bind(alignment.scale)
        .bind(serde_json::to_string(&alignment.residuals_s).unwrap_or_else(|_| "[]".into()))
        .bind(now_unix_ns())
        .execute(&mut *tx)
        .await
        .map_err(error)?;
        for chunk in alignment.frames.chunks(ROWS_PER_STATEMENT) {
            let mut insert = sqlx::QueryBuilder::<sqlx::Sqlite>::new(
                "INSERT INTO frame_positions (journey_id, frame_index, t_wheel_unix_s, position_m,
                     uncertainty_m, status) ",
            );
            insert.push_values(chunk, |mut row, (position, status)| {
                row.push_bind(journey_id)
                    .push_bind(to_i64(position.index as u64))
                    .push_bind(position.t_wheel_unix_s)
                    .push_bind(position.position_m)
                    .push_bind(position.uncertainty_m)
                    .push_bind(status.clone());
            });
            insert.build().execute(&mut *tx).await.map_err(error)?;
        }
        for (position, finding) in alignment.findings.iter().enumerate() {
            sqlx::query(
                "INSERT INTO journey_findings (journey_id, position, code, severity, message,
                     first_frame, last_frame) VALUES (?, ?, ?, ?, ?, ?, ?)",
            )
            .bind(journey_id)
            .bind(to_i64(position as u64))
            .bind(&finding.code)
            .bind(&finding.severity)
            .bind(&finding.message)
            .bind(finding.first_frame.map(|f| to_i64(f as u64)))
            .bind(finding.last_frame.map(|f| to_i64(f as u64)))
            .execute(&mut *tx)
            .await
            .map_err(error)?;
        }
        tx.commit().await.map_err(error)
    }

    /// A journey's stored alignment, if it has been aligned.
    pub async fn alignment(&self, journey_id: i64) -> Result<Option<StoredAlignment>, StoreError> {
        let error = |e| self.database_error(e);
        let Some(row) = sqlx::query(
            "SELECT offset_s, offset_source, drift_ppm, confidence, scale, residuals_s
             FROM alignments WHERE journey_id = ?",
        )
        .bind(journey_id)
        .fetch_optional(self.pool())
        .await
        .map_err(error)?
        else {
            return Ok(None);
        };
        let frames = sqlx::query(
            "SELECT frame_index, t_wheel_unix_s, position_m, uncertainty_m, status
             FROM frame_positions WHERE journey_id = ? ORDER BY frame_index",
        )
        .bind(journey_id)
        .fetch_all(self.pool())
        .await
        .map_err(error)?
        .into_iter()
        .map(|row| {
            (
                StoredPosition {
                    index: usize::try_from(row.get::<i64, _>(0)).unwrap_or(0),
                    t_wheel_unix_s: row.get(1),
                    position_m: row.get(2),
                    uncertainty_m: row.get(3),
                },
                row.get::<String, _>(4),
            )
        })
        .collect();
        let findings = sqlx::query(
            "SELECT code, severity, message, first_frame, last_frame FROM journey_findings
             WHERE journey_id = ? ORDER BY position",
        )
        .bind(journey_id)
        .fetch_all(self.pool())
        .await
        .map_err(error)?
        .into_iter()
        .map(|row| StoredFinding {
            code: row.get(0),
            severity: row.get(1),
            message: row.get(2),
            first_frame: row
                .get::<Option<i64>, _>(3)
                .and_then(|f| usize::try_from(f).ok()),
            last_frame: row
                .get::<Option<i64>, _>(4)
                .and_then(|f| usize::try_from(f).ok()),
        })
        .collect();
        let residuals: String = row.get("residuals_s");
        Ok(Some(StoredAlignment {
            offset_s: row.get("offset_s"),
            offset_source: row.get("offset_source"),
            drift_ppm: row.get("drift_ppm"),
            confidence: row.get("confidence"),
            scale: row.get("scale"),
            residuals_s: serde_json::from_str(&residuals).unwrap_or_default(),
            frames,
            findings,
        }))
    }

    /// Query videos whose frames have not been extracted yet: `(asset_id, video sha256)`.
    pub async fn videos_pending_frames(&self) -> Result<Vec<(i64, Sha256)>, StoreError> {
        let rows: Vec<(i64, String)> = sqlx::query_as(
            "SELECT asset_id, sha256 FROM assets
             WHERE role = 'query_video' AND frames_state = 'pending' ORDER BY asset_id",
        )
        .fetch_all(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        rows.into_iter()
            .map(|(id, sha)| {
                parse_sha(&sha)
                    .map(|sha| (id, sha))
                    .map_err(|e| self.database_error(e))
            })
            .collect()
    }

    /// The source paths of these records: `asset_id → path`.
    pub async fn asset_paths(&self, ids: &[i64]) -> Result<HashMap<i64, String>, StoreError> {
        let mut paths = HashMap::with_capacity(ids.len());
        for id in ids {
            let found: Option<(String,)> =
                sqlx::query_as("SELECT source_path FROM assets WHERE asset_id = ?")
                    .bind(id)
                    .fetch_optional(self.pool())
                    .await
                    .map_err(|e| self.database_error(e))?;
            if let Some((path,)) = found {
                paths.insert(*id, path);
            }
        }
        Ok(paths)
    }

    /// Stores the frames of a query video and marks it extracted, in one transaction.
    pub async fn insert_video_frames(
        &self,
        asset_id: i64,
        frames: &[NewFrame],
    ) -> Result<(), StoreError> {
        let error = |e| self.database_error(e);
        let now = now_unix_ns();
        let mut tx = self.pool().begin().await.map_err(error)?;
        let blobs: Vec<BlobRow<'_>> = frames.iter().map(|f| f.blob.row()).collect();
        self.insert_blob_rows(&mut tx, &blobs, now).await?;
        for chunk in frames.chunks(ROWS_PER_STATEMENT) {
            let mut insert = sqlx::QueryBuilder::<sqlx::Sqlite>::new(
                "INSERT INTO video_frames (asset_id, frame_index, pts_s, sha256) ",
            );
            insert.push_values(chunk, |mut row, frame| {
                row.push_bind(asset_id)
                    .push_bind(to_i64(frame.index as u64))
                    .push_bind(frame.pts_s)
                    .push_bind(frame.blob.sha256.to_hex());
            });
            insert.push(" ON CONFLICT (asset_id, frame_index) DO NOTHING");
            insert.build().execute(&mut *tx).await.map_err(error)?;
        }
        sqlx::query("UPDATE assets SET frames_state = 'extracted' WHERE asset_id = ?")
            .bind(asset_id)
            .execute(&mut *tx)
            .await
            .map_err(error)?;
        tx.commit().await.map_err(error)
    }

    /// Query images per product and group: stills (ST) and extracted video frames (VF), by
    /// condition. Returns `(product_id, group, images)` rows, and the number of query videos
    /// whose frames are still pending.
    pub async fn query_image_counts(
        &self,
    ) -> Result<(Vec<(String, QueryGroup, u64)>, u64), StoreError> {
        let error = |e| self.database_error(e);
        // The group is named in Rust from the condition and the kind of query, where the
        // vocabulary is declared, not spelled again in SQL.
        let rows: Vec<(String, String, bool, i64)> = sqlx::query_as(
            "SELECT product_id, condition, 0, COUNT(*)
             FROM assets WHERE role = 'query_still' GROUP BY 1, 2
             UNION ALL
             SELECT a.product_id, a.condition, 1, COUNT(*)
             FROM video_frames f JOIN assets a ON a.asset_id = f.asset_id GROUP BY 1, 2",
        )
        .fetch_all(self.pool())
        .await
        .map_err(error)?;
        let (pending,): (i64,) = sqlx::query_as(
            "SELECT COUNT(*) FROM assets WHERE role = 'query_video' AND frames_state = 'pending'",
        )
        .fetch_one(self.pool())
        .await
        .map_err(error)?;
        let mut counts = Vec::with_capacity(rows.len());
        for (product, condition, video, n) in rows {
            let condition = Condition::parse(&condition).ok_or_else(|| {
                self.inconsistent(format!("a query record has the condition {condition:?}"))
            })?;
            counts.push((
                product,
                QueryGroup::of(video, condition),
                u64::try_from(n).unwrap_or(0),
            ));
        }
        Ok((counts, u64::try_from(pending).unwrap_or(0)))
    }

    /// How many frames each query video has: `asset_id → frames`.
    pub async fn video_frame_counts(&self) -> Result<HashMap<i64, usize>, StoreError> {
        let rows: Vec<(i64, i64)> =
            sqlx::query_as("SELECT asset_id, COUNT(*) FROM video_frames GROUP BY asset_id")
                .fetch_all(self.pool())
                .await
                .map_err(|e| self.database_error(e))?;
        Ok(rows
            .into_iter()
            .map(|(id, n)| (id, usize::try_from(n).unwrap_or(0)))
            .collect())
    }
}

fn wheel_sample(row: &sqlx::sqlite::SqliteRow) -> StoredWheelSample {
    StoredWheelSample {
        line: u64::try_from(row.get::<i64, _>(0)).unwrap_or(0),
        t_unix_ns: row.get(1),
        ticks: row.get(2),
        distance_m: row.get(3),
    }
}
