//! The store's queries: the product catalogue, volunteers, and batched writes and listing of
//! dataset records.

use std::collections::HashMap;
use std::time::{SystemTime, UNIX_EPOCH};

use serde::Serialize;
use sqlx::Row;

use crate::blobs::BlobStore;
use crate::media::MediaMetadata;
use crate::sha256::Sha256;
use crate::short::{
    AssetRole, Condition, Elevation, FirstRelease, ProductId, QueryGroup, Rotation,
};
use crate::store::{Store, StoreError};

/// A row of the product catalogue.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Product {
    pub product_id: ProductId,
    pub name: String,
    pub first_release: FirstRelease,
}

/// What writing the catalogue changed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct CatalogueChange {
    pub added: usize,
    pub updated: usize,
    pub unchanged: usize,
}

/// A volunteer's declarations from `volunteer.toml`.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct Volunteer {
    pub volunteer: String,
    pub consent: Option<String>,
    pub phone_make: Option<String>,
    pub phone_model: Option<String>,
}

/// Where a record's phone make and model came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DeviceSource {
    /// The file's own EXIF or container metadata.
    Metadata,
    /// The volunteer's declaration, for files without metadata.
    Declared,
}

impl DeviceSource {
    fn as_str(self) -> &'static str {
        match self {
            Self::Metadata => "metadata",
            Self::Declared => "declared",
        }
    }
}

/// The dataset role of a new record.
#[derive(Debug, Clone, PartialEq)]
pub enum Placement {
    Model {
        role: AssetRole,
        product_id: ProductId,
        elevation: Elevation,
        rotation: Rotation,
    },
    Query {
        role: AssetRole,
        product_id: ProductId,
        volunteer: String,
        condition: Condition,
        device_make: Option<String>,
        device_model: Option<String>,
        device_source: Option<DeviceSource>,
    },
}

/// A record to write, with its blob already published.
#[derive(Debug, Clone)]
pub struct NewAsset {
    pub sha256: Sha256,
    pub bytes: u64,
    pub metadata: MediaMetadata,
    /// The file's path relative to the ingested folder, with `/` separators.
    pub source_path: String,
    pub placement: Placement,
}

/// A stored record with its blob's metadata, as `curator list assets` prints it.
#[derive(Debug, Clone, Serialize)]
pub struct AssetRecord {
    pub asset_id: i64,
    /// The path the file had inside the folder it was ingested from.
    pub path: String,
    pub sha256: Sha256,
    pub bytes: u64,
    #[serde(flatten)]
    pub metadata: MediaMetadata,
    pub role: AssetRole,
    pub product_id: ProductId,
    pub elevation_cm: Option<u16>,
    pub rotation_deg: Option<u16>,
    pub group: Option<QueryGroup>,
    pub volunteer: Option<String>,
    pub condition: Option<Condition>,
    pub device_make: Option<String>,
    pub device_model: Option<String>,
    pub device_source: Option<DeviceSource>,
    pub frames_state: Option<String>,
    /// For a query video: how many frames (VF queries) are stored.
    pub frames: Option<u64>,
    /// The blob's path relative to the store folder.
    pub blob_path: String,
    /// The contribution under review that the record arrived in.
    pub contribution_id: Option<i64>,
}

/// The columns of a record as `AssetRecord` reads them, for a `WHERE` to follow.
const RECORD_COLUMNS: &str = "SELECT a.asset_id, a.source_path, a.sha256, b.bytes, b.media_type,
        b.width, b.height, b.orientation, b.camera_make, b.camera_model, b.captured_at,
        b.captured_at_offset, b.captured_at_utc, b.gps_latitude, b.gps_longitude,
        b.gps_altitude_m, b.warnings, a.role, a.product_id, a.elevation_index,
        a.rotation_index, a.volunteer, a.condition, a.device_make, a.device_model,
        a.device_source, a.frames_state, a.contribution_id,
        CASE a.role WHEN 'query_video' THEN
            (SELECT COUNT(*) FROM video_frames f WHERE f.asset_id = a.asset_id)
        END AS frames
 FROM assets a JOIN blobs b ON b.sha256 = a.sha256";

/// Rows per multi-row statement: one round trip per chunk instead of one or two per row, which
/// is most of the writer's time on a large tree. 100 rows × 16 columns stays far below SQLite's
/// limit on bound parameters.
pub(crate) const ROWS_PER_STATEMENT: usize = 100;

/// A blob's row: its identity, size and what its bytes say.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BlobRow<'a> {
    pub sha256: &'a Sha256,
    pub bytes: u64,
    pub metadata: &'a MediaMetadata,
}

pub(crate) fn now_unix_ns() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
        .unwrap_or(0)
}

impl Store {
    /// Writes the product catalogue: new products are added, changed names or releases updated.
    pub async fn upsert_products(
        &self,
        products: &[Product],
    ) -> Result<CatalogueChange, StoreError> {
        let existing = self.products().await?;
        let mut change = CatalogueChange::default();
        let mut tx = self
            .pool()
            .begin()
            .await
            .map_err(|e| self.database_error(e))?;
        for product in products {
            match existing.get(&product.product_id) {
                Some(old) if old == product => change.unchanged += 1,
                found => {
                    sqlx::query(
                        "INSERT INTO products (product_id, name, first_release) VALUES (?, ?, ?)
                         ON CONFLICT (product_id) DO UPDATE SET name = excluded.name,
                             first_release = excluded.first_release",
                    )
                    .bind(product.product_id.to_string())
                    .bind(&product.name)
                    .bind(product.first_release.as_str())
                    .execute(&mut *tx)
                    .await
                    .map_err(|e| self.database_error(e))?;
                    if found.is_some() {
                        change.updated += 1;
                    } else {
                        change.added += 1;
                    }
                }
            }
        }
        tx.commit().await.map_err(|e| self.database_error(e))?;
        Ok(change)
    }

    /// The whole product catalogue.
    pub async fn products(&self) -> Result<HashMap<ProductId, Product>, StoreError> {
        let rows = sqlx::query("SELECT product_id, name, first_release FROM products")
            .fetch_all(self.pool())
            .await
            .map_err(|e| self.database_error(e))?;
        let mut products = HashMap::with_capacity(rows.len());
        for row in rows {
            let id: String = row.get(0);
            let release: String = row.get(2);
            // The CHECK constraints guarantee both parse; a row that does not is skipped
            // rather than crashing a reader of a hand-edited database.
            let (Ok(product_id), Some(first_release)) = (id.parse(), FirstRelease::parse(&release))
            else {
                tracing::warn!(product_id = id, "skipping a malformed product row");
                continue;
            };
            products.insert(
                product_id,
                Product {
                    product_id,
                    name: row.get(1),
                    first_release,
                },
            );
        }
        Ok(products)
    }

    /// A volunteer's recorded declarations, if any.
    pub async fn volunteer(&self, name: &str) -> Result<Option<Volunteer>, StoreError> {
        let row = sqlx::query(
            "SELECT volunteer, consent, phone_make, phone_model FROM volunteers WHERE volunteer = ?",
        )
        .bind(name)
        .fetch_optional(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        Ok(row.map(|row| Volunteer {
            volunteer: row.get("volunteer"),
            consent: row.get("consent"),
            phone_make: row.get("phone_make"),
            phone_model: row.get("phone_model"),
        }))
    }

    /// Records or updates a volunteer's declarations. A declared consent becomes a consent
    /// record (channel `declared`) in the same transaction; a declaration that names no
    /// consent leaves the one recorded before in place, since only a withdrawal ends it.
    pub async fn upsert_volunteer(&self, volunteer: &Volunteer) -> Result<(), StoreError> {
        let error = |e| self.database_error(e);
        let mut tx = self.pool().begin().await.map_err(error)?;
        let consent = volunteer
            .consent
            .as_deref()
            .map(str::trim)
            .filter(|c| !c.is_empty());
        sqlx::query(
            "INSERT INTO volunteers (volunteer, consent, phone_make, phone_model) VALUES (?, ?, ?, ?)
             ON CONFLICT (volunteer) DO UPDATE SET
                 consent = COALESCE(excluded.consent, volunteers.consent),
                 phone_make = excluded.phone_make, phone_model = excluded.phone_model",
        )
        .bind(&volunteer.volunteer)
        .bind(consent)
        .bind(&volunteer.phone_make)
        .bind(&volunteer.phone_model)
        .execute(&mut *tx)
        .await
        .map_err(error)?;
        if let Some(consent) = consent {
            crate::consent::record_declared(
                &mut tx,
                &volunteer.volunteer,
                consent,
                "volunteer.toml",
                None,
                now_unix_ns(),
            )
            .await
            .map_err(error)?;
        }
        tx.commit().await.map_err(error)?;
        Ok(())
    }

    /// Inserts blob rows that are not there yet (a blob's row never changes once written,
    /// since it only describes the bytes). Chunked into multi-row statements.
    pub(crate) async fn insert_blob_rows(
        &self,
        tx: &mut sqlx::Transaction<'_, sqlx::Sqlite>,
        rows: &[BlobRow<'_>],
        now: i64,
    ) -> Result<(), StoreError> {
        for chunk in rows.chunks(ROWS_PER_STATEMENT) {
            let mut blobs = sqlx::QueryBuilder::<sqlx::Sqlite>::new(
                "INSERT INTO blobs (sha256, bytes, media_type, width, height, orientation,
                     camera_make, camera_model, captured_at, captured_at_offset, captured_at_utc,
                     gps_latitude, gps_longitude, gps_altitude_m, warnings, first_stored_unix_ns) ",
            );
            blobs.push_values(chunk, |mut row, blob| {
                let m = blob.metadata;
                let warnings = serde_json::to_string(&m.warnings).unwrap_or_else(|_| "[]".into());
                row.push_bind(blob.sha256.to_hex())
                    .push_bind(i64::try_from(blob.bytes).unwrap_or(i64::MAX))
                    .push_bind(m.media_type.clone())
                    .push_bind(m.width)
                    .push_bind(m.height)
                    .push_bind(m.orientation)
                    .push_bind(m.camera_make.clone())
                    .push_bind(m.camera_model.clone())
                    .push_bind(m.captured_at.clone())
                    .push_bind(m.captured_at_offset.clone())
                    .push_bind(m.captured_at_utc.clone())
                    .push_bind(m.gps_latitude)
                    .push_bind(m.gps_longitude)
                    .push_bind(m.gps_altitude_m)
                    .push_bind(warnings)
                    .push_bind(now);
            });
            blobs.push(" ON CONFLICT (sha256) DO NOTHING");
            blobs
                .build()
                .execute(&mut **tx)
                .await
                .map_err(|e| self.database_error(e))?;
        }
        Ok(())
    }

    /// Writes a batch of records in one transaction. Their blobs must already be published.
    /// Returns how many records were added; the others (the same file at the same place with
    /// the same bytes) were stored before.
    pub async fn insert_assets(&self, assets: &[NewAsset]) -> Result<usize, StoreError> {
        let now = now_unix_ns();
        let mut added = 0;
        let mut tx = self
            .pool()
            .begin()
            .await
            .map_err(|e| self.database_error(e))?;
        for chunk in assets.chunks(ROWS_PER_STATEMENT) {
            let rows: Vec<BlobRow<'_>> = chunk
                .iter()
                .map(|asset| BlobRow {
                    sha256: &asset.sha256,
                    bytes: asset.bytes,
                    metadata: &asset.metadata,
                })
                .collect();
            self.insert_blob_rows(&mut tx, &rows, now).await?;

            let mut records = sqlx::QueryBuilder::<sqlx::Sqlite>::new(
                "INSERT INTO assets (sha256, role, source_path, product_id, elevation_index,
                     rotation_index, volunteer, condition, device_make, device_model,
                     device_source, frames_state, ingested_unix_ns) ",
            );
            records.push_values(chunk, |mut row, asset| {
                row.push_bind(asset.sha256.to_hex());
                match &asset.placement {
                    Placement::Model {
                        role,
                        product_id,
                        elevation,
                        rotation,
                    } => {
                        row.push_bind(role.as_str())
                            .push_bind(asset.source_path.clone())
                            .push_bind(product_id.to_string())
                            .push_bind(elevation.index())
                            .push_bind(rotation.index())
                            .push_bind(None::<String>)
                            .push_bind(None::<String>)
                            .push_bind(None::<String>)
                            .push_bind(None::<String>)
                            .push_bind(None::<String>)
                            .push_bind(None::<String>);
                    }
                    Placement::Query {
                        role,
                        product_id,
                        volunteer,
                        condition,
                        device_make,
                        device_model,
                        device_source,
                    } => {
                        row.push_bind(role.as_str())
                            .push_bind(asset.source_path.clone())
                            .push_bind(product_id.to_string())
                            .push_bind(None::<u8>)
                            .push_bind(None::<u8>)
                            .push_bind(volunteer.clone())
                            .push_bind(condition.as_str())
                            .push_bind(device_make.clone())
                            .push_bind(device_model.clone())
                            .push_bind(device_source.map(DeviceSource::as_str))
                            .push_bind((*role == AssetRole::QueryVideo).then_some("pending"));
                    }
                }
                row.push_bind(now);
            });
            records.push(" ON CONFLICT (role, source_path, sha256) DO NOTHING");
            let result = records
                .build()
                .execute(&mut *tx)
                .await
                .map_err(|e| self.database_error(e))?;
            added += usize::try_from(result.rows_affected()).unwrap_or(usize::MAX);
        }
        if added > 0 {
            assign_contributions(&mut tx, now)
                .await
                .map_err(|e| self.database_error(e))?;
        }
        tx.commit().await.map_err(|e| self.database_error(e))?;
        Ok(added)
    }

    /// Which of these `(source path, content)` pairs are already records (of any role): what a
    /// new ingest of the same files would count as duplicates.
    pub async fn existing_records(
        &self,
        files: &[(String, Sha256)],
    ) -> Result<std::collections::HashSet<(String, Sha256)>, StoreError> {
        let mut found = std::collections::HashSet::new();
        for chunk in files.chunks(ROWS_PER_STATEMENT * 4) {
            let wanted: std::collections::HashSet<&(String, Sha256)> = chunk.iter().collect();
            let mut query = sqlx::QueryBuilder::<sqlx::Sqlite>::new(
                "SELECT source_path, sha256 FROM assets WHERE source_path IN (",
            );
            let mut list = query.separated(", ");
            for (path, _) in chunk {
                list.push_bind(path.clone());
            }
            query.push(")");
            let rows = query
                .build()
                .fetch_all(self.pool())
                .await
                .map_err(|e| self.database_error(e))?;
            for row in rows {
                let path: String = row.get("source_path");
                let sha: String = row.get("sha256");
                if let Ok(sha) = sha.parse::<Sha256>() {
                    let pair = (path, sha);
                    if wanted.contains(&pair) {
                        found.insert(pair);
                    }
                }
            }
        }
        Ok(found)
    }

    /// Up to `limit` records with `asset_id > after`, in id order; page through with the last id.
    pub async fn list_assets(
        &self,
        after: i64,
        limit: u32,
    ) -> Result<Vec<AssetRecord>, StoreError> {
        // A fixed text: the columns above and a condition on bound values.
        let sql = sqlx::AssertSqlSafe(format!(
            "{RECORD_COLUMNS} WHERE a.asset_id > ? ORDER BY a.asset_id LIMIT ?"
        ));
        let rows = sqlx::query(sql)
            .bind(after)
            .bind(limit)
            .fetch_all(self.pool())
            .await
            .map_err(|e| self.database_error(e))?;
        Ok(Self::records_of_rows(rows))
    }

    /// The records that arrived in contribution `id`, by path.
    pub async fn assets_of_contribution(&self, id: i64) -> Result<Vec<AssetRecord>, StoreError> {
        // A fixed text: the columns above and a condition on a bound value.
        let sql = sqlx::AssertSqlSafe(format!(
            "{RECORD_COLUMNS} WHERE a.contribution_id = ? ORDER BY a.source_path, a.asset_id"
        ));
        let rows = sqlx::query(sql)
            .bind(id)
            .fetch_all(self.pool())
            .await
            .map_err(|e| self.database_error(e))?;
        Ok(Self::records_of_rows(rows))
    }

    /// The query records (stills and videos) of product `product`, by path.
    pub async fn queries_of_product(
        &self,
        product: ProductId,
    ) -> Result<Vec<AssetRecord>, StoreError> {
        // A fixed text: the columns above and a condition on a bound value.
        let sql = sqlx::AssertSqlSafe(format!(
            "{RECORD_COLUMNS} WHERE a.product_id = ? AND a.role IN ('query_still', 'query_video')
             ORDER BY a.source_path, a.asset_id"
        ));
        let rows = sqlx::query(sql)
            .bind(product.to_string())
            .fetch_all(self.pool())
            .await
            .map_err(|e| self.database_error(e))?;
        Ok(Self::records_of_rows(rows))
    }

    fn records_of_rows(rows: Vec<sqlx::sqlite::SqliteRow>) -> Vec<AssetRecord> {
        let mut records = Vec::with_capacity(rows.len());
        for row in rows {
            let sha_text: String = row.get("sha256");
            let role_text: String = row.get("role");
            let product_text: String = row.get("product_id");
            let (Ok(sha256), Some(role), Ok(product_id)) = (
                sha_text.parse::<Sha256>(),
                AssetRole::parse(&role_text),
                product_text.parse::<ProductId>(),
            ) else {
                tracing::warn!(
                    asset_id = row.get::<i64, _>("asset_id"),
                    "skipping a malformed asset row"
                );
                continue;
            };
            let warnings: String = row.get("warnings");
            let condition = row
                .get::<Option<String>, _>("condition")
                .as_deref()
                .and_then(Condition::parse);
            let elevation = row
                .get::<Option<u8>, _>("elevation_index")
                .and_then(Elevation::from_index);
            let rotation = row
                .get::<Option<u8>, _>("rotation_index")
                .and_then(Rotation::from_index);
            let device_source = match row.get::<Option<String>, _>("device_source").as_deref() {
                Some("metadata") => Some(DeviceSource::Metadata),
                Some("declared") => Some(DeviceSource::Declared),
                _ => None,
            };
            records.push(AssetRecord {
                asset_id: row.get("asset_id"),
                path: row.get("source_path"),
                blob_path: BlobStore::relative_path_for(&sha256),
                sha256,
                bytes: u64::try_from(row.get::<i64, _>("bytes")).unwrap_or(0),
                metadata: MediaMetadata {
                    media_type: row.get("media_type"),
                    width: row.get("width"),
                    height: row.get("height"),
                    orientation: row.get("orientation"),
                    camera_make: row.get("camera_make"),
                    camera_model: row.get("camera_model"),
                    captured_at: row.get("captured_at"),
                    captured_at_offset: row.get("captured_at_offset"),
                    captured_at_utc: row.get("captured_at_utc"),
                    gps_latitude: row.get("gps_latitude"),
                    gps_longitude: row.get("gps_longitude"),
                    gps_altitude_m: row.get("gps_altitude_m"),
                    warnings: serde_json::from_str(&warnings).unwrap_or_default(),
                    error: None,
                },
                role,
                product_id,
                elevation_cm: elevation.map(Elevation::height_cm),
                rotation_deg: rotation.map(Rotation::degrees),
                group: condition.and_then(|c| role.query_group(c)),
                volunteer: row.get("volunteer"),
                condition,
                device_make: row.get("device_make"),
                device_model: row.get("device_model"),
                device_source,
                frames_state: row.get("frames_state"),
                frames: row
                    .get::<Option<i64>, _>("frames")
                    .and_then(|n| u64::try_from(n).ok()),
                contribution_id: row.get("contribution_id"),
            });
        }
        records
    }

    /// Every record for which `keep` is true, in id order. The table is read 5,000 rows at a
    /// time, so that only the kept records, never the whole table, are held at once.
    pub async fn assets_where(
        &self,
        keep: impl FnMut(&AssetRecord) -> bool,
    ) -> Result<Vec<AssetRecord>, StoreError> {
        self.assets_after_where(0, keep).await
    }

    /// Every record with `asset_id > after`, in id order: the records added since a reader
    /// saw the record `after` (ids only grow).
    pub async fn assets_after(&self, after: i64) -> Result<Vec<AssetRecord>, StoreError> {
        self.assets_after_where(after, |_| true).await
    }

    /// The record with `asset_id`, if there is one.
    pub async fn asset(&self, asset_id: i64) -> Result<Option<AssetRecord>, StoreError> {
        let mut page = self.list_assets(asset_id.saturating_sub(1), 1).await?;
        Ok(page.pop().filter(|record| record.asset_id == asset_id))
    }

    async fn assets_after_where(
        &self,
        mut after: i64,
        mut keep: impl FnMut(&AssetRecord) -> bool,
    ) -> Result<Vec<AssetRecord>, StoreError> {
        const PAGE: u32 = 5000;
        let mut records = Vec::new();
        loop {
            let page = self.list_assets(after, PAGE).await?;
            let Some(last) = page.last() else { break };
            after = last.asset_id;
            records.extend(page.into_iter().filter(|record| keep(record)));
        }
        Ok(records)
    }
}

/// Puts every record without a contribution into its subject's pending contribution (a
/// volunteer's queries, a product's model views), opening one where none is pending; a
/// withdrawn volunteer's is rejected at once with that reason.
async fn assign_contributions(
    tx: &mut sqlx::Transaction<'_, sqlx::Sqlite>,
    now: i64,
) -> Result<(), sqlx::Error> {
    const KIND: &str = "CASE WHEN assets.role IN ('model_view', 'model_mask')
                        THEN 'model_views' ELSE 'queries' END";
    const SUBJECT: &str = "CASE WHEN assets.role IN ('model_view', 'model_mask')
                           THEN assets.product_id ELSE assets.volunteer END";
    sqlx::query(sqlx::AssertSqlSafe(format!(
        "INSERT INTO contributions (kind, subject, created_unix_ns)
         SELECT DISTINCT {KIND}, {SUBJECT}, ? FROM assets WHERE assets.contribution_id IS NULL
         ON CONFLICT (kind, subject) WHERE state = 'pending' DO NOTHING"
    )))
    .bind(now)
    .execute(&mut **tx)
    .await?;
    sqlx::query(sqlx::AssertSqlSafe(format!(
        "UPDATE assets SET contribution_id = (
             SELECT c.contribution_id FROM contributions c
             WHERE c.state = 'pending' AND c.kind = {KIND} AND c.subject = {SUBJECT})
         WHERE assets.contribution_id IS NULL"
    )))
    .execute(&mut **tx)
    .await?;
    crate::consent::reject_withdrawn_pending(tx, now).await?;
    Ok(())
}
