//! Decoding a still to pixels, the one way every crate does it: JPEG and PNG through the image
//! crate, HEIC/HEIF/AVIF through the system libheif (the `heif` feature). The SHORT pixel
//! analysis, the review pages' previews and export's JPEG renditions all decode here, so a
//! still that one of them can read, the others can too.
//!
//! HEIF stores a picture's turn as transform properties (`irot`, `imir`, `clap`), which libheif
//! applies while decoding: a decoded HEIF is upright. Its EXIF `Orientation` only repeats those
//! properties (ISO/IEC 23008-12 says readers ignore it), so applying it too would turn the
//! picture twice. JPEG and PNG are decoded as stored, with their EXIF orientation beside them.

use std::io::Cursor;

use image::metadata::Orientation;
use image::{DynamicImage, ImageDecoder, ImageFormat, ImageReader, Limits};

/// Largest width or height decoded. SHORT's largest pictures are 4928 × 3264; a header claiming
/// far more is refused before any pixel is decoded.
pub const MAX_SIDE: u32 = 20_000;

/// Largest allocation a decoder may make (the image crate's own default, stated explicitly).
pub const MAX_ALLOC: u64 = 512 * 1024 * 1024;

/// Whether HEIC/HEIF/AVIF stills can be decoded: curator was built with the `heif` feature.
pub const HEIF_SUPPORTED: bool = cfg!(feature = "heif");

pub use curator_schema::media::{HEIF_NOT_BUILT, HEIF_STILL_TYPES};

/// A decoded still and the turn that makes it upright.
#[derive(Debug)]
pub struct Still {
    pub image: DynamicImage,
    /// What EXIF says to do to the pixels as decoded; always `NoTransforms` for HEIF, whose
    /// decoder has already turned them.
    pub orientation: Orientation,
}

impl Still {
    /// The picture as it is meant to be seen.
    pub fn upright(self) -> DynamicImage {
        let mut image = self.image;
        if self.orientation != Orientation::NoTransforms {
            image.apply_orientation(self.orientation);
        }
        image
    }
}

/// Why a still's pixels cannot be had. Messages are lower-case, without the file's name (the
/// caller names it).
#[derive(Debug, thiserror::Error)]
pub enum StillError {
    #[error("the file is not a recognised image format")]
    UnknownFormat,
    #[error("{HEIF_NOT_BUILT}")]
    HeifNotBuilt,
    #[error("the image is {width}×{height}, beyond the decoding limit of {MAX_SIDE} pixels a side")]
    TooLarge { width: u32, height: u32 },
    /// libheif could not read the file's structure or decode its pixels.
    #[error("the HEIF does not decode: {0}")]
    Heif(String),
    #[error("the pixels do not decode: {0}")]
    Image(#[from] image::ImageError),
}

pub use curator_schema::heif::is_heif;

/// Decodes a JPEG, PNG or HEIF still within the limits.
pub fn decode(bytes: &[u8]) -> Result<Still, StillError> {
    if is_heif(bytes) {
        return Ok(Still {
            image: decode_heif(bytes)?,
            orientation: Orientation::NoTransforms,
        });
    }
    let mut reader = ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| StillError::Image(image::ImageError::IoError(e)))?;
    if !matches!(reader.format(), Some(ImageFormat::Jpeg | ImageFormat::Png)) {
        return Err(StillError::UnknownFormat);
    }
    reader.limits(limits());
    let mut decoder = reader.into_decoder()?;
    let orientation = decoder.orientation().unwrap_or(Orientation::NoTransforms);
    let image = DynamicImage::from_decoder(decoder)?;
    Ok(Still { image, orientation })
}

/// The image crate's limits for a still.
pub fn limits() -> Limits {
    let mut limits = Limits::default();
    limits.max_image_width = Some(MAX_SIDE);
    limits.max_image_height = Some(MAX_SIDE);
    limits.max_alloc = Some(MAX_ALLOC);
    limits
}

/// The primary image of a HEIF file, upright (its transform properties applied), as 8-bit RGB
/// (a monochrome picture comes as three equal channels; an alpha channel is left out).
#[cfg(feature = "heif")]
pub fn decode_heif(bytes: &[u8]) -> Result<DynamicImage, StillError> {
    use curator_schema::heif::{HeifDecodeError, decode_rgb8};
    let (width, height, pixels) = decode_rgb8(bytes, MAX_SIDE, MAX_ALLOC).map_err(|e| match e {
        HeifDecodeError::TooLarge { width, height } => StillError::TooLarge { width, height },
        HeifDecodeError::Decode(message) => StillError::Heif(message),
    })?;
    let image = image::RgbImage::from_raw(width, height, pixels)
        .ok_or_else(|| StillError::Heif("libheif gave fewer pixels than its size".to_owned()))?;
    Ok(DynamicImage::ImageRgb8(image))
}

/// Without libheif, every HEIF still is refused with what to install.
#[cfg(not(feature = "heif"))]
pub fn decode_heif(_bytes: &[u8]) -> Result<DynamicImage, StillError> {
    Err(StillError::HeifNotBuilt)
}

#[cfg(all(test, feature = "heif"))]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn fixture(name: &str) -> Vec<u8> {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../tests/fixtures/third-party/bigcat88-pillow_heif/tests/images")
            .join(name);
        std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
    }

    #[test]
    fn a_phone_heic_decodes_upright_at_its_size() {
        let bytes = fixture("heif_special/xiaomi.heic");
        assert!(is_heif(&bytes));
        let still = decode(&bytes).unwrap();
        assert_eq!(still.orientation, Orientation::NoTransforms);
        let image = still.upright();
        assert_eq!((image.width(), image.height()), (2592, 1944));
        let rgb = image.into_rgb8();
        let mean = rgb.as_raw().iter().map(|&v| u64::from(v)).sum::<u64>() / rgb.len() as u64;
        // A real photo: neither black nor white.
        assert!((20..235).contains(&mean), "mean level {mean}");
    }

    #[test]
    fn a_monochrome_heic_decodes_as_rgb() {
        let image = decode_heif(&fixture("heif_other/L_exif_xmp_iptc.heic")).unwrap();
        assert!(matches!(image, DynamicImage::ImageRgb8(_)));
        assert_eq!((image.width(), image.height()), (64, 64));
    }

    #[test]
    fn broken_heic_files_say_what_is_wrong() {
        let truncated = decode(&fixture("heif_truncated/truncated.heic")).unwrap_err();
        assert!(truncated.to_string().contains("end of file"), "{truncated}");
        let corrupted = decode(&fixture("heif_corrupted/corrupted.heic")).unwrap_err();
        assert!(
            corrupted.to_string().contains("No 'meta' box"),
            "{corrupted}"
        );
    }

    #[test]
    fn videos_and_jpegs_are_not_taken_for_heif() {
        let mut mp4 = b"\0\0\0\x18ftypisom\0\0\0\0isommp41".to_vec();
        mp4.extend_from_slice(&[0; 16]);
        assert!(!is_heif(&mp4));
        assert!(!is_heif(b"\xff\xd8\xff\xe0"));
        assert!(is_heif(b"\0\0\0\x18ftypmif1\0\0\0\0mif1heic"));
    }
}
