//! The integer box average that shrinks a picture before its hash is taken (see
//! `shrink_for_hash` in [`super::analyse`]). It gives exactly what the image crate's
//! `thumbnail_exact` gives when the picture is at least twice the target size each way (every
//! output pixel is then the rounded mean of a whole block of source pixels), but reads the
//! decoded buffer a row at a time instead of calling a generic per-pixel accessor, which made
//! the shrink cost a third of a validation run.

use image::{ImageBuffer, Pixel};

/// The picture `image` shrunk to `width` × `height` by averaging blocks of pixels, or `None`
/// when it is not at least twice that size each way (where `thumbnail_exact` blends fractions
/// of pixels, which this does not do).
pub(super) fn shrink<P>(
    image: &ImageBuffer<P, Vec<u8>>,
    width: u32,
    height: u32,
) -> Option<ImageBuffer<P, Vec<u8>>>
where
    P: Pixel<Subpixel = u8>,
{
    let (source_width, source_height) = image.dimensions();
    if width == 0 || height == 0 || source_width < width * 2 || source_height < height * 2 {
        return None;
    }
    let channels = usize::from(P::CHANNEL_COUNT);
    let columns = windows(source_width, width);
    let rows = windows(source_height, height);
    let stride = source_width as usize * channels;
    let raw = image.as_raw();
    let mut out = Vec::with_capacity(width as usize * height as usize * channels);
    let mut sums = vec![0u32; width as usize * channels];
    for &(top, bottom) in &rows {
        sums.fill(0);
        for y in top..bottom {
            let row = &raw[y as usize * stride..(y as usize + 1) * stride];
            for (sum, &(left, right)) in sums.chunks_exact_mut(channels).zip(&columns) {
                let block = &row[left as usize * channels..right as usize * channels];
                for pixel in block.chunks_exact(channels) {
                    for (s, &value) in sum.iter_mut().zip(pixel) {
                        *s += u32::from(value);
                    }
                }
            }
        }
        for (sum, &(left, right)) in sums.chunks_exact(channels).zip(&columns) {
            let n = (right - left) * (bottom - top);
            out.extend(sum.iter().map(|&s| ((s + n / 2) / n) as u8));
        }
    }
    ImageBuffer::from_raw(width, height, out)
}

/// The source range `[start, end)` that each of `target` output pixels averages along one
/// side of `source` pixels, computed in `f32` exactly as the image crate's `thumbnail` does so
/// that the blocks (and so the averages) are the same.
fn windows(source: u32, target: u32) -> Vec<(u32, u32)> {
    let ratio = source as f32 / target as f32;
    (0..target)
        .map(|i| {
            let startf = i as f32 * ratio;
            let endf = startf + ratio;
            let start = (startf.ceil() as u32).clamp(0, source - 1);
            let end = (endf.ceil() as u32).clamp(start, source);
            (start, end)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::imageops::thumbnail;
    use image::{GrayImage, Luma, Rgb, RgbImage, Rgba, RgbaImage};

    /// A picture with structure at every scale: gradients, a checkerboard and noise.
    fn pattern(x: u32, y: u32, channel: u32) -> u8 {
        let noise = (x.wrapping_mul(7919) ^ y.wrapping_mul(104_729) ^ channel.wrapping_mul(31))
            .wrapping_mul(2_654_435_761)
            >> 24;
        let checker = if (x / 5 + y / 3).is_multiple_of(2) {
            60
        } else {
            0
        };
        ((x * 3 + y * 2 + channel * 50 + checker + noise) % 256) as u8
    }

    /// The plain definition: each output pixel is the rounded mean of the source pixels whose
    /// indices lie in its window, summed pixel by pixel.
    fn reference<P: Pixel<Subpixel = u8>>(
        image: &ImageBuffer<P, Vec<u8>>,
        width: u32,
        height: u32,
    ) -> Vec<u8> {
        let columns = windows(image.width(), width);
        let rows = windows(image.height(), height);
        let mut out = Vec::new();
        for &(top, bottom) in &rows {
            for &(left, right) in &columns {
                for c in 0..usize::from(P::CHANNEL_COUNT) {
                    let mut sum = 0u64;
                    for y in top..bottom {
                        for x in left..right {
                            sum += u64::from(image.get_pixel(x, y).channels()[c]);
                        }
                    }
                    let n = u64::from((right - left) * (bottom - top));
                    out.push(((sum + n / 2) / n) as u8);
                }
            }
        }
        out
    }

    const SIZES: [(u32, u32); 6] = [
        (986, 653),
        (640, 480),
        (288, 256),
        (301, 977),
        (1201, 803),
        (4000, 259),
    ];

    #[test]
    fn equals_the_image_crate_thumbnail_and_the_plain_definition() {
        for (w, h) in SIZES {
            let rgb = RgbImage::from_fn(w, h, |x, y| {
                Rgb([pattern(x, y, 0), pattern(x, y, 1), pattern(x, y, 2)])
            });
            let fast = shrink(&rgb, 144, 128).unwrap();
            assert_eq!(fast.dimensions(), (144, 128));
            assert_eq!(fast, thumbnail(&rgb, 144, 128), "rgb {w}×{h}");
            assert_eq!(fast.as_raw(), &reference(&rgb, 144, 128), "rgb {w}×{h}");

            let grey = GrayImage::from_fn(w, h, |x, y| Luma([pattern(x, y, 0)]));
            let fast = shrink(&grey, 144, 128).unwrap();
            assert_eq!(fast, thumbnail(&grey, 144, 128), "grey {w}×{h}");

            let rgba = RgbaImage::from_fn(w, h, |x, y| {
                Rgba([pattern(x, y, 0), pattern(x, y, 1), 255, pattern(x, y, 3)])
            });
            let fast = shrink(&rgba, 144, 128).unwrap();
            assert_eq!(fast, thumbnail(&rgba, 144, 128), "rgba {w}×{h}");
        }
    }

    #[test]
    fn odd_targets_and_uniform_pictures() {
        let rgb = RgbImage::from_fn(500, 400, |x, y| {
            Rgb([pattern(x, y, 0), pattern(x, y, 1), pattern(x, y, 2)])
        });
        for (w, h) in [(9, 8), (16, 16), (1, 1), (250, 200), (7, 199)] {
            assert_eq!(
                shrink(&rgb, w, h).unwrap(),
                thumbnail(&rgb, w, h),
                "{w}×{h}"
            );
        }
        let flat = GrayImage::from_pixel(333, 222, Luma([77]));
        let small = shrink(&flat, 16, 16).unwrap();
        assert!(small.pixels().all(|p| p.0 == [77]));
    }

    #[test]
    fn refuses_what_is_not_twice_the_target() {
        let grey = GrayImage::new(287, 300);
        assert!(shrink(&grey, 144, 128).is_none());
        assert!(shrink(&GrayImage::new(300, 255), 144, 128).is_none());
        assert!(shrink(&GrayImage::new(300, 300), 0, 128).is_none());
        assert!(shrink(&GrayImage::new(288, 256), 144, 128).is_some());
    }
}
