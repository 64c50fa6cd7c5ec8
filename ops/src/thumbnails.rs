//! Small JPEG previews of stored pictures for the review pages: a still or a video frame as
//! it is (turned upright as its EXIF orientation says; a HEIC still is decoded upright by
//! libheif), a model view with its mask laid over it
//! (the background dimmed, so a mask that misses the product shows at a glance). Each is made
//! once and kept in `<store>/thumbnails/`: blobs never change, so neither do their previews.

use std::io::Cursor;
use std::path::PathBuf;

use curator_schema::{Sha256, Store};
use image::imageops::FilterType;
use image::metadata::Orientation;
use image::{DynamicImage, GrayImage, RgbImage};

/// The longest side of a preview, pixels: sharp enough for a phone's screen at two device
/// pixels per CSS pixel in a 160 px tile.
pub const THUMBNAIL_SIDE: u32 = 320;

/// Bumped when previews are drawn differently, so that old ones are not served.
const VERSION: u32 = 1;

/// What to preview.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Preview {
    /// A still, a video frame or a mask as it is.
    Picture(Sha256),
    /// A model view with its mask over it.
    Masked { view: Sha256, mask: Sha256 },
}

impl Preview {
    fn name(self) -> String {
        match self {
            Self::Picture(sha) => format!("{}-v{VERSION}", sha.to_hex()),
            Self::Masked { view, mask } => {
                format!("{}-{}-v{VERSION}", view.to_hex(), &mask.to_hex()[..16])
            }
        }
    }
}

/// The preview's JPEG file, made now if it was not yet. `None` when it cannot be made: a blob
/// is missing, or is not a JPEG, PNG or HEIF picture that decodes (a video, a broken file).
pub async fn thumbnail(store: &Store, preview: Preview) -> std::io::Result<Option<PathBuf>> {
    let path = curator_schema::layout::thumbnail(store.root(), &preview.name());
    if path.is_file() {
        return Ok(Some(path));
    }
    let blob = |sha: Sha256| store.blobs().path_for(&sha);
    let (picture, mask) = match preview {
        Preview::Picture(sha) => (blob(sha), None),
        Preview::Masked { view, mask } => (blob(view), Some(blob(mask))),
    };
    tokio::task::spawn_blocking(move || -> std::io::Result<Option<PathBuf>> {
        let Some(jpeg) = draw(&picture, mask.as_deref())? else {
            return Ok(None);
        };
        if let Some(folder) = path.parent() {
            std::fs::create_dir_all(folder)?;
        }
        curator_schema::durable::write_file(&path, &jpeg)?;
        Ok(Some(path))
    })
    .await
    .map_err(std::io::Error::other)?
}

/// The preview's JPEG bytes; `None` when a file is missing or does not decode as a picture.
fn draw(
    picture: &std::path::Path,
    mask: Option<&std::path::Path>,
) -> std::io::Result<Option<Vec<u8>>> {
    let read = |path: &std::path::Path| match std::fs::read(path) {
        Ok(bytes) => Ok(Some(bytes)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(e),
    };
    let Some(bytes) = read(picture)? else {
        return Ok(None);
    };
    let Some((image, orientation)) = decode(&bytes) else {
        return Ok(None);
    };
    let mut small = image.thumbnail(THUMBNAIL_SIDE, THUMBNAIL_SIDE).into_rgb8();
    if let Some(mask) = mask {
        // A view and its mask share their pixel grid as stored: the mask goes on before any
        // turn (model views are not turned).
        let Some(mask_bytes) = read(mask)? else {
            return Ok(None);
        };
        let Some((mask, _)) = decode(&mask_bytes) else {
            return Ok(None);
        };
        let mask = image::imageops::resize(
            &mask.into_luma8(),
            small.width(),
            small.height(),
            FilterType::Nearest,
        );
        dim_background(&mut small, &mask);
    } else if orientation != Orientation::NoTransforms {
        let mut turned = DynamicImage::ImageRgb8(small);
        turned.apply_orientation(orientation);
        small = turned.into_rgb8();
    }
    let mut out = Cursor::new(Vec::new());
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 82)
        .encode_image(&small)
        .map_err(std::io::Error::other)?;
    Ok(Some(out.into_inner()))
}

/// Where the mask says background (below mid grey), the picture is dimmed towards a dark blue.
fn dim_background(picture: &mut RgbImage, mask: &GrayImage) {
    const TINT: [u16; 3] = [20, 40, 80];
    for (pixel, level) in picture.pixels_mut().zip(mask.pixels()) {
        if level.0[0] < 128 {
            for (channel, tint) in pixel.0.iter_mut().zip(TINT) {
                // A quarter of the picture, three quarters of the tint.
                *channel = u8::try_from((u16::from(*channel) + 3 * tint) / 4).unwrap_or(u8::MAX);
            }
        }
    }
}

/// A JPEG, PNG or HEIF still decoded within limits, with the turn that makes it upright (none
/// for HEIF, which libheif decodes upright): the one still decoder of `curator-validate`.
fn decode(bytes: &[u8]) -> Option<(DynamicImage, Orientation)> {
    let still = curator_validate::still::decode(bytes).ok()?;
    Some((still.image, still.orientation))
}

#[cfg(test)]
mod tests {
    use super::*;

    use image::ImageFormat;

    fn png(image: &DynamicImage) -> Vec<u8> {
        let mut out = Cursor::new(Vec::new());
        image.write_to(&mut out, ImageFormat::Png).unwrap();
        out.into_inner()
    }

    #[cfg(feature = "heif")]
    #[tokio::test]
    async fn a_phone_heic_still_gets_a_preview() {
        let dir = tempfile::tempdir().unwrap();
        let (store, _) = Store::init(dir.path()).await.unwrap();
        let heic = std::fs::read(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../tests/fixtures/third-party/bigcat88-pillow_heif/tests/images/heif_special/xiaomi.heic"
        ))
        .unwrap();
        let sha = Sha256::of_bytes(&heic);
        let path = store.blobs().path_for(&sha);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, &heic).unwrap();
        let preview = thumbnail(&store, Preview::Picture(sha))
            .await
            .unwrap()
            .unwrap();
        let decoded = image::open(&preview).unwrap();
        // 2592 × 1944 shrunk to fit 320 × 320.
        assert_eq!((decoded.width(), decoded.height()), (320, 240));
    }

    #[tokio::test]
    async fn previews_are_small_made_once_and_dim_what_the_mask_leaves_out() {
        let dir = tempfile::tempdir().unwrap();
        let (store, _) = Store::init(dir.path()).await.unwrap();
        let view =
            DynamicImage::ImageRgb8(RgbImage::from_pixel(800, 400, image::Rgb([240, 240, 240])));
        let mut mask = GrayImage::new(800, 400);
        for (x, _, p) in mask.enumerate_pixels_mut() {
            p.0[0] = if x < 400 { 255 } else { 0 };
        }
        let put = |bytes: Vec<u8>| {
            let sha = Sha256::of_bytes(&bytes);
            let path = store.blobs().path_for(&sha);
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            std::fs::write(&path, bytes).unwrap();
            sha
        };
        let view_sha = put(png(&view));
        let mask_sha = put(png(&DynamicImage::ImageLuma8(mask)));

        let plain = thumbnail(&store, Preview::Picture(view_sha))
            .await
            .unwrap()
            .unwrap();
        let decoded = image::open(&plain).unwrap();
        assert_eq!((decoded.width(), decoded.height()), (320, 160));
        let made = std::fs::metadata(&plain).unwrap().modified().unwrap();
        let again = thumbnail(&store, Preview::Picture(view_sha))
            .await
            .unwrap()
            .unwrap();
        assert_eq!(again, plain);
        assert_eq!(
            std::fs::metadata(&again).unwrap().modified().unwrap(),
            made,
            "kept, not redrawn"
        );

        let masked = thumbnail(
            &store,
            Preview::Masked {
                view: view_sha,
                mask: mask_sha,
            },
        )
        .await
        .unwrap()
        .unwrap();
        let masked = image::open(masked).unwrap().into_rgb8();
        let (object, background) = (masked.get_pixel(80, 80).0, masked.get_pixel(240, 80).0);
        assert!(object[0] > 220, "the object keeps its pixels: {object:?}");
        assert!(
            background[0] < 100 && background[2] > background[0],
            "dimmed: {background:?}"
        );

        // Not a picture, or not there: no preview, and nothing written.
        let text = put(b"not a picture".to_vec());
        assert_eq!(
            thumbnail(&store, Preview::Picture(text)).await.unwrap(),
            None
        );
        let absent = Sha256::of_bytes(b"absent");
        assert_eq!(
            thumbnail(&store, Preview::Picture(absent)).await.unwrap(),
            None
        );
        let written = std::fs::read_dir(dir.path().join("thumbnails"))
            .unwrap()
            .count();
        assert!(written >= 1);
    }
}
