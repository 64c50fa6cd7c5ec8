//! Reduced-scale decoding of JPEG pictures for [`super::analyse`]. The difference hash and the
//! 16 × 16 thumbnail of a picture need a few thousand pixels, not millions, and a JPEG can give
//! them for little: its 8 × 8 blocks are stored as frequencies, and keeping only the lowest
//! ones (DCT scaling) yields the picture at 1/8, 1/4 or 1/2 of its size without computing the
//! full inverse transform or the colour conversion of every pixel. At 1/8 each pixel is the
//! mean of one 8 × 8 block, so the small picture is itself a box average of the full one.
//!
//! It is a shortcut, never the verdict: the picture's size comes from its frame header, and
//! whenever the reduced decode cannot serve a file (a decoding error, a pixel format other
//! than grey or colour, a size beyond the limits, a file whose last scan has no end-of-image
//! marker) it answers `None` and the file goes through the full decode of the image crate,
//! which decides whether it decodes and with which error, exactly as before.

use image::{DynamicImage, GrayImage, RgbImage};
use jpeg_decoder::{Decoder, PixelFormat};

use super::analyse::{MAX_ALLOC, MAX_SIDE};

/// Smallest width and height the reduced decode keeps: the 16 × 16 thumbnail then averages at
/// least four decoded pixels each way per cell. At 48, the thumbnails of the real photos among
/// the fixtures came up to 3.3 grey levels from those of the full decode (the same-picture
/// limit is 3.0); at 64, 2.7; at 96, 1.9, but 986 × 653 views then decode at 1/4 rather
/// than 1/8 (640 × 480 stills decode at 1/4 from 64 on).
pub(super) const MIN_SIDE: u32 = 64;

/// A JPEG decoded at reduced scale.
pub(super) struct Scaled {
    /// The picture's real size, from its frame header.
    pub(super) width: u32,
    pub(super) height: u32,
    /// The picture at the largest reduction that keeps [`MIN_SIDE`] pixels each way.
    pub(super) image: DynamicImage,
}

/// `bytes` (a JPEG ending with its end-of-image marker) decoded at reduced scale, or `None`
/// when the full decode must decide (see the module's paragraph).
pub(super) fn decode(bytes: &[u8]) -> Option<Scaled> {
    decode_keeping(bytes, MIN_SIDE)
}

/// As [`decode`], keeping at least `min_side` pixels each way.
fn decode_keeping(bytes: &[u8], min_side: u32) -> Option<Scaled> {
    let mut decoder = Decoder::new(bytes);
    decoder.set_max_decoding_buffer_size(usize::try_from(MAX_ALLOC).ok()?);
    decoder.read_info().ok()?;
    let info = decoder.info()?;
    let (width, height) = (u32::from(info.width), u32::from(info.height));
    if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
        return None;
    }
    if !matches!(info.pixel_format, PixelFormat::L8 | PixelFormat::RGB24) {
        return None;
    }
    let eighths = eighths_for(width, height, min_side);
    let (small_width, small_height) = decoder
        .scale(
            u16::try_from(scaled(width, eighths)).ok()?,
            u16::try_from(scaled(height, eighths)).ok()?,
        )
        .ok()?;
    let pixels = decoder.decode().ok()?;
    let (small_width, small_height) = (u32::from(small_width), u32::from(small_height));
    let image = match info.pixel_format {
        PixelFormat::L8 => GrayImage::from_raw(small_width, small_height, pixels)?.into(),
        PixelFormat::RGB24 => RgbImage::from_raw(small_width, small_height, pixels)?.into(),
        _ => return None,
    };
    Some(Scaled {
        width,
        height,
        image,
    })
}

/// The smallest scale, in eighths (1, 2, 4 or 8), at which a `width` × `height` picture keeps
/// [`MIN_SIDE`] pixels each way (or its full size, when it is smaller than that).
fn eighths_for(width: u32, height: u32, min_side: u32) -> u32 {
    [1, 2, 4]
        .into_iter()
        .find(|&e| scaled(width, e) >= min_side && scaled(height, e) >= min_side)
        .unwrap_or(8)
}

/// A side of `len` pixels at `eighths` / 8, rounded up as the decoder rounds it.
fn scaled(len: u32, eighths: u32) -> u32 {
    (len * eighths).div_ceil(8)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_at_least_the_minimum_side() {
        assert_eq!(eighths_for(986, 653, MIN_SIDE), 1);
        assert_eq!(eighths_for(640, 480, MIN_SIDE), 2);
        assert_eq!(eighths_for(4928, 3264, MIN_SIDE), 1);
        assert_eq!(eighths_for(320, 240, MIN_SIDE), 4);
        assert_eq!(eighths_for(3000, 200, MIN_SIDE), 4);
        assert_eq!(eighths_for(99, 65, MIN_SIDE), 8);
        assert_eq!(eighths_for(20, 20, MIN_SIDE), 8);
        assert_eq!(eighths_for(640, 480, 48), 1);
        assert_eq!(scaled(986, 1), 124);
        assert_eq!(scaled(653, 1), 82);
    }

    #[test]
    fn decodes_generated_stills_at_reduced_scale_with_their_real_size() {
        for (w, h, small) in [
            (986, 653, (124, 82)),
            (640, 480, (160, 120)),
            (99, 65, (99, 65)),
        ] {
            let bytes = curator_testdata::jpeg_with_exif(w, h, 3, 90, None);
            let scaled = decode(&bytes).unwrap();
            assert_eq!((scaled.width, scaled.height), (w, h));
            assert_eq!(
                (scaled.image.width(), scaled.image.height()),
                small,
                "{w}×{h}"
            );
        }
    }

    #[test]
    fn leaves_broken_files_to_the_full_decode() {
        let bytes = curator_testdata::jpeg_with_exif(640, 480, 3, 90, None);
        assert!(decode(&bytes[..bytes.len() / 2]).is_none());
        assert!(decode(&bytes[..20]).is_none());
        assert!(decode(b"not a jpeg").is_none());
        assert!(decode(&[]).is_none());
    }
}
