//! What the SHORT checks read of a stored record. A service keeps every record of the store
//! in its [`super::ShortState`], so the checks hold [`CheckRecord`]s: an [`AssetRecord`]
//! without what no check reads (capture times and places, metadata warnings, the blob's
//! path, the contribution), with the texts that repeat from record to record (makes, models,
//! media types, volunteers) shared, not copied.

use std::collections::HashSet;
use std::sync::Arc;

use curator_schema::{
    AssetRecord, AssetRole, Condition, ProductId, QueryGroup, Sha256, is_still_image_type,
    is_video_type,
};

/// A record as the checks see it; the fields are the [`AssetRecord`] fields of that name.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckRecord {
    pub asset_id: i64,
    pub path: Box<str>,
    pub sha256: Sha256,
    pub metadata: CheckMetadata,
    pub role: AssetRole,
    pub product_id: ProductId,
    pub elevation_cm: Option<u16>,
    pub rotation_deg: Option<u16>,
    pub group: Option<QueryGroup>,
    pub volunteer: Option<Arc<str>>,
    pub condition: Option<Condition>,
    pub device_make: Option<Arc<str>>,
    pub device_model: Option<Arc<str>>,
    pub frames_state: Option<Arc<str>>,
}

/// What the checks read of a record's [`curator_schema::MediaMetadata`].
#[derive(Debug, Clone, PartialEq)]
pub struct CheckMetadata {
    pub media_type: Option<Arc<str>>,
    pub width: Option<u32>,
    pub height: Option<u32>,
    pub orientation: Option<u16>,
    pub camera_make: Option<Arc<str>>,
    pub camera_model: Option<Arc<str>>,
    pub error: Option<Box<str>>,
}

impl CheckMetadata {
    /// As [`curator_schema::MediaMetadata::is_still_image`].
    pub fn is_still_image(&self) -> bool {
        self.error.is_none() && is_still_image_type(self.media_type.as_deref())
    }

    /// As [`curator_schema::MediaMetadata::is_video`].
    pub fn is_video(&self) -> bool {
        self.error.is_none() && is_video_type(self.media_type.as_deref())
    }
}

/// One shared copy of each text seen; what [`CheckRecord`]s point at.
#[derive(Debug, Clone, Default)]
pub struct Texts(HashSet<Arc<str>>);

impl Texts {
    fn share(&mut self, text: Option<String>) -> Option<Arc<str>> {
        let text = text?;
        if let Some(shared) = self.0.get(text.as_str()) {
            return Some(Arc::clone(shared));
        }
        let shared: Arc<str> = Arc::from(text);
        self.0.insert(Arc::clone(&shared));
        Some(shared)
    }
}

impl CheckRecord {
    /// The checks' view of `record`, its texts shared through `texts`.
    pub fn new(record: AssetRecord, texts: &mut Texts) -> Self {
        let metadata = record.metadata;
        Self {
            asset_id: record.asset_id,
            path: record.path.into_boxed_str(),
            sha256: record.sha256,
            metadata: CheckMetadata {
                media_type: texts.share(metadata.media_type),
                width: metadata.width,
                height: metadata.height,
                orientation: metadata.orientation,
                camera_make: texts.share(metadata.camera_make),
                camera_model: texts.share(metadata.camera_model),
                error: metadata.error.map(String::into_boxed_str),
            },
            role: record.role,
            product_id: record.product_id,
            elevation_cm: record.elevation_cm,
            rotation_deg: record.rotation_deg,
            group: record.group,
            volunteer: texts.share(record.volunteer),
            condition: record.condition,
            device_make: texts.share(record.device_make),
            device_model: texts.share(record.device_model),
            frames_state: texts.share(record.frames_state),
        }
    }

    /// The checks' view of every record, in order.
    pub fn all(records: &[AssetRecord]) -> Vec<Self> {
        let mut texts = Texts::default();
        records
            .iter()
            .map(|r| Self::new(r.clone(), &mut texts))
            .collect()
    }
}
