//! Whose file a stored content is, for the previews a volunteer may see: a studio picture
//! (model view or mask) is nobody's, a query file or a frame of a query video is its
//! volunteer's.

use sqlx::Row;

use crate::sha256::Sha256;
use crate::store::{Store, StoreError};

/// Who a stored content belongs to.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct BlobOwners {
    /// A model view or mask has this content (studio work, shown to every signed-in caller).
    pub studio: bool,
    /// The volunteers whose query files (or query videos' frames) have this content.
    pub volunteers: Vec<String>,
}

impl Store {
    /// Who the content `sha256` belongs to, by the records that hold it.
    pub async fn blob_owners(&self, sha256: &Sha256) -> Result<BlobOwners, StoreError> {
        let error = |e| self.database_error(e);
        let hex = sha256.to_hex();
        let rows = sqlx::query(
            "SELECT role, volunteer FROM assets WHERE sha256 = ?
             UNION
             SELECT a.role, a.volunteer FROM video_frames f
             JOIN assets a ON a.asset_id = f.asset_id WHERE f.sha256 = ?",
        )
        .bind(&hex)
        .bind(&hex)
        .fetch_all(self.pool())
        .await
        .map_err(error)?;
        let mut owners = BlobOwners::default();
        for row in rows {
            let role: String = row.get(0);
            let volunteer: Option<String> = row.get(1);
            if role == "model_view" || role == "model_mask" {
                owners.studio = true;
            }
            if let Some(volunteer) = volunteer
                && !owners.volunteers.contains(&volunteer)
            {
                owners.volunteers.push(volunteer);
            }
        }
        Ok(owners)
    }
}

impl Store {
    /// Each product's front view: its model view at 0° from 47 cm (or, lacking that one,
    /// from another height), by product id.
    pub async fn front_views(&self) -> Result<Vec<(String, Sha256)>, StoreError> {
        let error = |e| self.database_error(e);
        let rows = sqlx::query(
            "SELECT product_id, sha256 FROM assets
             WHERE role = 'model_view' AND rotation_index = 0
             ORDER BY product_id, CASE elevation_index WHEN 2 THEN 0 ELSE elevation_index END,
                      asset_id",
        )
        .fetch_all(self.pool())
        .await
        .map_err(error)?;
        let mut out: Vec<(String, Sha256)> = Vec::new();
        for row in rows {
            let product: String = row.get(0);
            if out.last().is_some_and(|(p, _)| *p == product) {
                continue;
            }
            let sha: String = row.get(1);
            let sha = sha
                .parse()
                .map_err(|_| self.inconsistent(format!("asset sha256 {sha:?}")))?;
            out.push((product, sha));
        }
        Ok(out)
    }
}
