//! Row-by-row reading of PNG masks for [`super::analyse`]. A mask's statistics (grey levels,
//! object pixels, bounding box, touched edges) need every pixel but not all of them at once,
//! so a PNG mask is read one row at a time and memory stays at a row whatever its size.
//!
//! It is a shortcut, never the verdict: whenever the row reader cannot serve a file (an
//! interlaced PNG, a size beyond the limits, an unusual pixel format, a decoding error) it
//! answers `None` and the file goes through the full decode of the image crate, which decides
//! whether it decodes and with which error, exactly as before.

use std::io::Cursor;

use image::{DynamicImage, GrayImage, ImageBuffer, Luma, LumaA, Rgb, Rgba};

use curator_schema::MaskStats;

use super::analyse::{MAX_ALLOC, MAX_SIDE, MaskTally};

/// The statistics of a PNG mask read row by row, with its size, or `None` when the row reader
/// cannot stand in for the full decode (see the module's paragraph). Each row is made grey by
/// the image crate's own conversion, so colour, 16-bit, alpha and palette masks give the grey
/// levels the full decode gives.
pub(super) fn streamed_png_mask(bytes: &[u8]) -> Option<(u32, u32, MaskStats)> {
    // The same settings as the image crate's PNG decoder: its allocation limit, its expansion
    // of palettes and bit depths below 8, text chunks read.
    let limits = png::Limits {
        bytes: usize::try_from(MAX_ALLOC).ok()?,
    };
    let mut decoder = png::Decoder::new_with_limits(Cursor::new(bytes), limits);
    decoder.set_ignore_text_chunk(false);
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().ok()?;
    let info = reader.info();
    let (width, height) = (info.width, info.height);
    if info.interlaced || width > MAX_SIDE || height > MAX_SIDE {
        return None;
    }
    let (colour, depth) = reader.output_color_type();
    let mut tally = MaskTally::new(width);
    for y in 0..height {
        let row = reader.next_row().ok()??;
        let data = row.data();
        if (colour, depth) == (png::ColorType::Grayscale, png::BitDepth::Eight) {
            tally.add_row(y, data);
        } else {
            tally.add_row(y, grey_row(data, width, colour, depth)?.as_raw());
        }
    }
    // Reading past the last row finishes the image data, as the full decode does.
    if reader.next_row().ok()?.is_some() {
        return None;
    }
    Some((width, height, tally.finish(height)))
}

/// One decoded PNG row (big-endian samples) made grey by the image crate's conversion.
fn grey_row(
    data: &[u8],
    width: u32,
    colour: png::ColorType,
    depth: png::BitDepth,
) -> Option<GrayImage> {
    use png::BitDepth::{Eight, Sixteen};
    use png::ColorType::{Grayscale, GrayscaleAlpha, Rgb as PngRgb, Rgba as PngRgba};
    let wide = || -> Vec<u16> {
        data.chunks_exact(2)
            .map(|pair| u16::from_be_bytes([pair[0], pair[1]]))
            .collect()
    };
    let owned = data.to_vec();
    let image = match (colour, depth) {
        (Grayscale, Eight) => {
            DynamicImage::ImageLuma8(ImageBuffer::<Luma<u8>, _>::from_raw(width, 1, owned)?)
        }
        (GrayscaleAlpha, Eight) => {
            DynamicImage::ImageLumaA8(ImageBuffer::<LumaA<u8>, _>::from_raw(width, 1, owned)?)
        }
        (PngRgb, Eight) => {
            DynamicImage::ImageRgb8(ImageBuffer::<Rgb<u8>, _>::from_raw(width, 1, owned)?)
        }
        (PngRgba, Eight) => {
            DynamicImage::ImageRgba8(ImageBuffer::<Rgba<u8>, _>::from_raw(width, 1, owned)?)
        }
        (Grayscale, Sixteen) => {
            DynamicImage::ImageLuma16(ImageBuffer::<Luma<u16>, _>::from_raw(width, 1, wide())?)
        }
        (GrayscaleAlpha, Sixteen) => {
            DynamicImage::ImageLumaA16(ImageBuffer::<LumaA<u16>, _>::from_raw(width, 1, wide())?)
        }
        (PngRgb, Sixteen) => {
            DynamicImage::ImageRgb16(ImageBuffer::<Rgb<u16>, _>::from_raw(width, 1, wide())?)
        }
        (PngRgba, Sixteen) => {
            DynamicImage::ImageRgba16(ImageBuffer::<Rgba<u16>, _>::from_raw(width, 1, wide())?)
        }
        // Palettes and depths below 8 are expanded by the reader; anything else is left to
        // the full decode.
        _ => return None,
    };
    Some(image.into_luma8())
}
