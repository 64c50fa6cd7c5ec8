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

/// Whether `bytes` start like an ISO-BMFF image whose pixels libheif reads: an `ftyp` box
/// naming a HEIF brand (HEVC, AVIF or the generic MIAF/HEIF brands) as its major brand or
/// among its compatible ones. Videos (MP4, QuickTime) name none of them.
pub fn is_heif(bytes: &[u8]) -> bool {
    const BRANDS: [&[u8; 4]; 9] = [
        b"heic", b"heix", b"heim", b"heis", b"mif1", b"mif2", b"miaf", b"avif", b"avis",
    ];
    let Some(header) = bytes.get(..8) else {
        return false;
    };
    if &header[4..8] != b"ftyp" {
        return false;
    }
    let size = u32::from_be_bytes([header[0], header[1], header[2], header[3]]) as usize;
    let Some(ftyp) = bytes.get(8..size.max(8)) else {
        return false;
    };
    // Major brand, minor version, then compatible brands.
    let major = ftyp.get(..4);
    let compatible = ftyp.get(8..).unwrap_or_default().chunks_exact(4);
    major
        .into_iter()
        .chain(compatible)
        .any(|brand| BRANDS.iter().any(|b| b.as_slice() == brand))
}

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
    use libheif_rs::{ColorSpace, HeifContext, LibHeif, RgbChroma};
    use std::sync::OnceLock;

    // libheif's own initialisation is counted; one handle for the process keeps it loaded.
    static LIBHEIF: OnceLock<LibHeif> = OnceLock::new();
    let lib = LIBHEIF.get_or_init(LibHeif::new);
    let heif_error = |e: libheif_rs::HeifError| StillError::Heif(lower_first(&e.message));
    let context = HeifContext::read_from_bytes(bytes).map_err(heif_error)?;
    let handle = context.primary_image_handle().map_err(heif_error)?;
    let (width, height) = (handle.width(), handle.height());
    if width > MAX_SIDE || height > MAX_SIDE || u64::from(width) * u64::from(height) * 3 > MAX_ALLOC
    {
        return Err(StillError::TooLarge { width, height });
    }
    let decoded = lib
        .decode(&handle, ColorSpace::Rgb(RgbChroma::Rgb), None)
        .map_err(heif_error)?;
    let short = || StillError::Heif("libheif gave a pixel plane shorter than its size".to_owned());
    let Some(plane) = decoded.planes().interleaved else {
        return Err(StillError::Heif(
            "libheif gave no RGB pixel plane".to_owned(),
        ));
    };
    if plane.storage_bits_per_pixel != 24 {
        return Err(StillError::Heif(format!(
            "libheif gave {} bits a pixel, expected 24 (8-bit RGB)",
            plane.storage_bits_per_pixel
        )));
    }
    let row = plane.width as usize * 3;
    let mut pixels = Vec::with_capacity(row * plane.height as usize);
    for y in 0..plane.height as usize {
        let start = y * plane.stride;
        pixels.extend_from_slice(plane.data.get(start..start + row).ok_or_else(short)?);
    }
    let image = image::RgbImage::from_raw(plane.width, plane.height, pixels).ok_or_else(short)?;
    Ok(DynamicImage::ImageRgb8(image))
}

/// Without libheif, every HEIF still is refused with what to install.
#[cfg(not(feature = "heif"))]
pub fn decode_heif(_bytes: &[u8]) -> Result<DynamicImage, StillError> {
    Err(StillError::HeifNotBuilt)
}

/// libheif's messages start with a capital and may end with a period or a line break; ours
/// do neither.
#[cfg_attr(not(feature = "heif"), allow(dead_code))]
fn lower_first(message: &str) -> String {
    let message = message.trim().trim_end_matches('.');
    let mut chars = message.chars();
    match chars.next() {
        Some(first) => first.to_lowercase().chain(chars).collect(),
        None => String::new(),
    }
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
