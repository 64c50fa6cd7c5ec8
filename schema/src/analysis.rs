//! What validation learnt from a blob's pixels, kept per blob so that validation only looks at
//! new content: a blob's bytes never change, so neither does its analysis.

use std::collections::HashMap;

use serde::Serialize;
use sqlx::Row;

use crate::records::{ROWS_PER_STATEMENT, now_unix_ns};
use crate::sha256::Sha256;
use crate::store::{Store, StoreError};

/// How a blob is analysed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum AnalysisKind {
    /// A model view or a query still: decoded, perceptual hash.
    Picture,
    /// A model-view mask: decoded, grey levels, object pixels, bounding box.
    Mask,
}

impl AnalysisKind {
    fn as_str(self) -> &'static str {
        match self {
            Self::Picture => "picture",
            Self::Mask => "mask",
        }
    }
}

/// Statistics of a mask's pixels.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct MaskStats {
    /// The distinct grey levels, ascending.
    pub levels: Vec<u8>,
    /// Pixels that are not 0.
    pub object_pixels: u64,
    /// The object's bounding box `(x0, y0, x1, y1)`, inclusive; `None` for an empty mask.
    pub bbox: Option<(u32, u32, u32, u32)>,
    /// The frame edges the object touches, as letters of "tblr" (top, bottom, left, right).
    pub edges: String,
}

/// One blob's analysis.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BlobAnalysis {
    pub sha256: Sha256,
    /// Which analysis wrote it (see the analysing code's version constant).
    pub version: u32,
    pub kind: AnalysisKind,
    /// Whether the pixels decoded completely.
    pub decoded: bool,
    /// Why not, when they did not.
    pub error: Option<String>,
    pub width: Option<u32>,
    pub height: Option<u32>,
    /// 64-bit difference hash (pictures).
    pub dhash: Option<u64>,
    /// 16 × 16 grey thumbnail (pictures), to confirm a close hash.
    #[serde(skip)]
    pub thumbnail: Option<Vec<u8>>,
    pub mask: Option<MaskStats>,
}

impl Store {
    /// Blobs of model views, masks and query stills (and, with `video_frames`, of the frames
    /// of query videos) without an analysis of `version` or newer.
    pub async fn blobs_to_analyse(
        &self,
        version: u32,
        video_frames: bool,
    ) -> Result<Vec<(Sha256, AnalysisKind)>, StoreError> {
        let rows: Vec<(String, String)> = sqlx::query_as(
            "SELECT sha256, role FROM (
                 SELECT a.sha256, a.role FROM assets a
                 WHERE a.role IN ('model_view', 'model_mask', 'query_still')
                 UNION
                 SELECT f.sha256, 'video_frame' FROM video_frames f WHERE ?2
             ) AS wanted
             WHERE NOT EXISTS (SELECT 1 FROM blob_analysis x
                               WHERE x.sha256 = wanted.sha256 AND x.version >= ?1)
             ORDER BY sha256, role",
        )
        .bind(version)
        .bind(video_frames)
        .fetch_all(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        self.analysis_kinds(rows)
    }

    /// As [`Store::blobs_to_analyse`] (without video frames), among the blobs `shas` only:
    /// what a few new records need, read without going over every record.
    pub async fn blobs_to_analyse_among(
        &self,
        version: u32,
        shas: &[Sha256],
    ) -> Result<Vec<(Sha256, AnalysisKind)>, StoreError> {
        let mut rows: Vec<(String, String)> = Vec::new();
        for chunk in shas.chunks(ROWS_PER_STATEMENT) {
            let mut select = sqlx::QueryBuilder::<sqlx::Sqlite>::new(
                "SELECT DISTINCT a.sha256, a.role FROM assets a
                 WHERE a.role IN ('model_view', 'model_mask', 'query_still')
                 AND NOT EXISTS (SELECT 1 FROM blob_analysis x
                                 WHERE x.sha256 = a.sha256 AND x.version >= ",
            );
            select.push_bind(version).push(") AND a.sha256 IN (");
            let mut list = select.separated(", ");
            for sha in chunk {
                list.push_bind(sha.to_hex());
            }
            select.push(")");
            rows.extend(
                select
                    .build_query_as::<(String, String)>()
                    .fetch_all(self.pool())
                    .await
                    .map_err(|e| self.database_error(e))?,
            );
        }
        rows.sort();
        self.analysis_kinds(rows)
    }

    /// The blobs of `(sha256, role)` rows sorted by both, each with the kind it is analysed
    /// as.
    fn analysis_kinds(
        &self,
        rows: Vec<(String, String)>,
    ) -> Result<Vec<(Sha256, AnalysisKind)>, StoreError> {
        let mut out = Vec::with_capacity(rows.len());
        for (sha, role) in rows {
            let sha: Sha256 = sha
                .parse()
                .map_err(|e| self.database_error(sqlx::Error::Decode(Box::new(e))))?;
            let kind = if role == "model_mask" {
                AnalysisKind::Mask
            } else {
                AnalysisKind::Picture
            };
            // The same bytes could be both a mask and a picture; analyse them once per kind is
            // not needed: the later kind wins, which validation then reports as a wrong role.
            out.push((sha, kind));
        }
        out.dedup_by(|a, b| a.0 == b.0);
        Ok(out)
    }

    /// Stores analyses, replacing older ones of the same blobs, in one transaction.
    pub async fn save_analyses(&self, analyses: &[BlobAnalysis]) -> Result<(), StoreError> {
        let now = now_unix_ns();
        let mut tx = self
            .pool()
            .begin()
            .await
            .map_err(|e| self.database_error(e))?;
        for chunk in analyses.chunks(ROWS_PER_STATEMENT) {
            let mut insert = sqlx::QueryBuilder::<sqlx::Sqlite>::new(
                "INSERT OR REPLACE INTO blob_analysis (sha256, version, kind, decoded, error,
                     width, height, dhash, thumbnail, mask_levels, mask_object_pixels, bbox_x0,
                     bbox_y0, bbox_x1, bbox_y1, mask_edges, analysed_unix_ns) ",
            );
            insert.push_values(chunk, |mut row, a| {
                let mask = a.mask.as_ref();
                let bbox = mask.and_then(|m| m.bbox);
                row.push_bind(a.sha256.to_hex())
                    .push_bind(a.version)
                    .push_bind(a.kind.as_str())
                    .push_bind(a.decoded)
                    .push_bind(a.error.clone())
                    .push_bind(a.width)
                    .push_bind(a.height)
                    .push_bind(a.dhash.map(|h| h as i64))
                    .push_bind(a.thumbnail.clone())
                    .push_bind(mask.map(|m| serde_json::to_string(&m.levels).unwrap_or_default()))
                    .push_bind(mask.map(|m| i64::try_from(m.object_pixels).unwrap_or(i64::MAX)))
                    .push_bind(bbox.map(|b| b.0))
                    .push_bind(bbox.map(|b| b.1))
                    .push_bind(bbox.map(|b| b.2))
                    .push_bind(bbox.map(|b| b.3))
                    .push_bind(mask.map(|m| m.edges.clone()))
                    .push_bind(now);
            });
            insert
                .build()
                .execute(&mut *tx)
                .await
                .map_err(|e| self.database_error(e))?;
        }
        tx.commit().await.map_err(|e| self.database_error(e))
    }

    /// Every stored analysis, by blob.
    pub async fn analyses(&self) -> Result<HashMap<Sha256, BlobAnalysis>, StoreError> {
        let rows = sqlx::query(sqlx::AssertSqlSafe(format!(
            "SELECT {ANALYSIS_COLUMNS} FROM blob_analysis"
        )))
        .fetch_all(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        Ok(analyses_from_rows(rows))
    }

    /// The stored analyses of the blobs `shas`, by blob: what a few new records need.
    pub async fn analyses_of(
        &self,
        shas: &[Sha256],
    ) -> Result<HashMap<Sha256, BlobAnalysis>, StoreError> {
        let mut out = HashMap::with_capacity(shas.len());
        for chunk in shas.chunks(ROWS_PER_STATEMENT) {
            let mut select = sqlx::QueryBuilder::<sqlx::Sqlite>::new(format!(
                "SELECT {ANALYSIS_COLUMNS} FROM blob_analysis WHERE sha256 IN ("
            ));
            let mut list = select.separated(", ");
            for sha in chunk {
                list.push_bind(sha.to_hex());
            }
            select.push(")");
            let rows = select
                .build()
                .fetch_all(self.pool())
                .await
                .map_err(|e| self.database_error(e))?;
            out.extend(analyses_from_rows(rows));
        }
        Ok(out)
    }
}

/// The columns [`analyses_from_rows`] reads, in its order.
const ANALYSIS_COLUMNS: &str = "sha256, version, kind, decoded, error, width, height, dhash, \
    mask_levels, mask_object_pixels, bbox_x0, bbox_y0, bbox_x1, bbox_y1, mask_edges, thumbnail";

/// Analyses from rows of [`ANALYSIS_COLUMNS`], by blob; a row whose hash does not parse is
/// skipped.
fn analyses_from_rows(rows: Vec<sqlx::sqlite::SqliteRow>) -> HashMap<Sha256, BlobAnalysis> {
    let mut out = HashMap::with_capacity(rows.len());
    for row in rows {
        let Ok(sha256) = row.get::<String, _>(0).parse::<Sha256>() else {
            continue;
        };
        let kind = if row.get::<String, _>(2) == "mask" {
            AnalysisKind::Mask
        } else {
            AnalysisKind::Picture
        };
        let mask = match kind {
            AnalysisKind::Mask if row.get::<bool, _>(3) => {
                let levels: Option<String> = row.get(8);
                let bbox = match (
                    row.get::<Option<u32>, _>(10),
                    row.get::<Option<u32>, _>(11),
                    row.get::<Option<u32>, _>(12),
                    row.get::<Option<u32>, _>(13),
                ) {
                    (Some(a), Some(b), Some(c), Some(d)) => Some((a, b, c, d)),
                    _ => None,
                };
                Some(MaskStats {
                    levels: levels
                        .and_then(|l| serde_json::from_str(&l).ok())
                        .unwrap_or_default(),
                    object_pixels: u64::try_from(row.get::<Option<i64>, _>(9).unwrap_or(0))
                        .unwrap_or(0),
                    bbox,
                    edges: row.get::<Option<String>, _>(14).unwrap_or_default(),
                })
            }
            _ => None,
        };
        out.insert(
            sha256,
            BlobAnalysis {
                sha256,
                version: row.get(1),
                kind,
                decoded: row.get(3),
                error: row.get(4),
                width: row.get(5),
                height: row.get(6),
                dhash: row.get::<Option<i64>, _>(7).map(|h| h as u64),
                thumbnail: row.get(15),
                mask,
            },
        );
    }
    out
}
