//! What curator knows about one file's content: the fields `curator inspect` prints and the
//! store keeps beside every blob.

use serde::{Deserialize, Serialize};

/// Metadata read from a file's own bytes (headers and EXIF, never decoded pixels).
///
/// Every field is `None` where the file does not say. `width` and `height` are the encoded pixel
/// size from the image header, before EXIF orientation is applied. `error` is set when the file
/// cannot be read as an image at all (then the other fields hold whatever was read before the
/// failure); `warnings` lists oddities that were survived, such as a broken EXIF block whose
/// values were dropped instead of being trusted.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MediaMetadata {
    /// IANA media type sniffed from the content (`image/jpeg`, `image/png`, `video/mp4`, ...).
    pub media_type: Option<String>,
    pub width: Option<u32>,
    pub height: Option<u32>,
    /// EXIF orientation, 1 to 8.
    pub orientation: Option<u16>,
    pub camera_make: Option<String>,
    pub camera_model: Option<String>,
    /// Local capture time as `YYYY-MM-DDTHH:MM:SS`, with `.fff…` sub-seconds when the file has them.
    pub captured_at: Option<String>,
    /// The capture time's UTC offset as `+03:00`, from OffsetTimeOriginal.
    pub captured_at_offset: Option<String>,
    /// The capture instant in UTC (`YYYY-MM-DDTHH:MM:SS[.fff]Z`), only when the offset is known.
    pub captured_at_utc: Option<String>,
    /// Signed decimal degrees, north positive.
    pub gps_latitude: Option<f64>,
    /// Signed decimal degrees, east positive.
    pub gps_longitude: Option<f64>,
    /// Metres above sea level (negative below).
    pub gps_altitude_m: Option<f64>,
    pub warnings: Vec<String>,
    pub error: Option<String>,
}

impl MediaMetadata {
    /// Whether the file is a still image this project can store as a photo or a model view.
    pub fn is_still_image(&self) -> bool {
        self.error.is_none() && is_still_image_type(self.media_type.as_deref())
    }

    /// Whether the file is a video container (MP4, MOV, 3GP).
    pub fn is_video(&self) -> bool {
        self.error.is_none() && is_video_type(self.media_type.as_deref())
    }
}

/// Whether `media_type` is a still image type this project can store as a photo or a view.
pub fn is_still_image_type(media_type: Option<&str>) -> bool {
    matches!(
        media_type,
        Some(
            "image/jpeg"
                | "image/png"
                | "image/webp"
                | "image/tiff"
                | "image/heic"
                | "image/heif"
                | "image/avif"
        )
    )
}

/// The HEIF stills curator decodes (through libheif): HEIC (iPhones' default), HEIF and AVIF.
pub const HEIF_STILL_TYPES: [&str; 3] = ["image/heic", "image/heif", "image/avif"];

/// Why a HEIF still is refused by a curator built without its `heif` feature (no libheif).
pub const HEIF_NOT_BUILT: &str = "HEIC support was not built in: install libheif-dev \
     (Debian: apt-get install libheif-dev libheif1) and rebuild";

/// Whether `media_type` is a video container's (MP4, MOV, 3GP).
pub fn is_video_type(media_type: Option<&str>) -> bool {
    media_type.is_some_and(|t| t.starts_with("video/"))
}
