//! Deterministic pictures: phone-like JPEGs, studio model views and their masks.

use std::f64::consts::PI;

use image::codecs::jpeg::JpegEncoder;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ExtendedColorType, GrayImage, ImageEncoder, Rgb, RgbImage};

use crate::exif::{Exif, exif_app1};

/// A xorshift64* generator: tiny, fast and stable across versions, which a dependency is not
/// promised to be, and stability is the point (same seed, same bytes, forever).
#[derive(Debug, Clone)]
pub(crate) struct Rng(u64);

impl Rng {
    pub(crate) fn new(seed: u64) -> Rng {
        // Run the seed through splitmix64 so that nearby seeds give unrelated streams and a zero
        // seed does not lock xorshift at zero.
        let z = curator_schema::random::splitmix64(seed);
        Rng(if z == 0 { 1 } else { z })
    }

    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// A value in `0..bound`; the slight modulo bias does not matter for test pictures.
    pub(crate) fn below(&mut self, bound: u64) -> u64 {
        self.next_u64() % bound
    }

    /// A value in `[0, 1)`.
    pub(crate) fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Noise amplitude (± grey levels) that, at quality 90, gives a 640×480 JPEG of about 100 KB:
/// without noise a gradient compresses to a few KB, which would make every timing too kind.
const PHONE_NOISE: u8 = 10;
const PHONE_WIDTH: u32 = 640;
const PHONE_HEIGHT: u32 = 480;
const PHONE_QUALITY: u8 = 90;

/// A smooth two-colour gradient with a soft blob, plus seeded per-pixel noise of ±`noise`.
fn scene(width: u32, height: u32, seed: u64, noise: u8) -> RgbImage {
    let mut rng = Rng::new(seed);
    let from: [f64; 3] = std::array::from_fn(|_| 30.0 + rng.unit() * 160.0);
    let to: [f64; 3] = std::array::from_fn(|_| 30.0 + rng.unit() * 160.0);
    let angle = rng.unit() * 2.0 * PI;
    let (dx, dy) = (angle.cos(), angle.sin());
    let blob = (
        rng.unit() * f64::from(width),
        rng.unit() * f64::from(height),
    );
    let blob_radius = 0.15 + rng.unit() * 0.2;
    let scale = f64::from(width.max(height).max(1));
    // The blob's light is separable, exp(-(x² + y²)) = exp(-x²)·exp(-y²): tabulate both factors
    // once instead of calling exp for every pixel.
    let falloff = |offset: f64| (-(offset / scale).powi(2) / (blob_radius * blob_radius)).exp();
    let light_x: Vec<f64> = (0..width).map(|x| falloff(f64::from(x) - blob.0)).collect();
    let light_y: Vec<f64> = (0..height)
        .map(|y| falloff(f64::from(y) - blob.1))
        .collect();
    let span = u64::from(noise) * 2 + 1;
    let mut image = RgbImage::new(width, height);
    for (x, y, pixel) in image.enumerate_pixels_mut() {
        let (u, v) = (f64::from(x) / scale, f64::from(y) / scale);
        let t = ((u - 0.5) * dx + (v - 0.5) * dy + 0.5).clamp(0.0, 1.0);
        let light = 40.0 * light_x[x as usize] * light_y[y as usize];
        // One draw per pixel, a 16-bit slice of it per channel.
        let draw = rng.next_u64();
        *pixel = Rgb(std::array::from_fn(|channel| {
            let base = from[channel] + (to[channel] - from[channel]) * t + light;
            let jitter = ((draw >> (16 * channel)) & 0xFFFF) % span;
            (base + jitter as f64 - f64::from(noise)).clamp(0.0, 255.0) as u8
        }));
    }
    image
}

/// Encodes `image` and, when `exif` is given, replaces the encoder's JFIF APP0 with an EXIF
/// APP1 right after SOI, where EXIF readers (and phones) put it.
pub(crate) fn encode_jpeg(image: &RgbImage, quality: u8, exif: Option<&Exif>) -> Vec<u8> {
    let mut encoded = Vec::new();
    JpegEncoder::new_with_quality(&mut encoded, quality)
        .encode(
            image.as_raw(),
            image.width(),
            image.height(),
            ExtendedColorType::Rgb8,
        )
        .expect("encoding a jpeg into memory cannot fail");
    let Some(exif) = exif else {
        return encoded;
    };
    assert_eq!(
        &encoded[..2],
        &[0xFF, 0xD8],
        "encoder output does not start with soi"
    );
    let mut rest = &encoded[2..];
    if rest.starts_with(&[0xFF, 0xE0]) {
        let length = u16::from_be_bytes([rest[2], rest[3]]) as usize;
        rest = &rest[2 + length..];
    }
    let app1 = exif_app1(exif);
    let mut jpeg = Vec::with_capacity(2 + app1.len() + rest.len());
    jpeg.extend_from_slice(&[0xFF, 0xD8]);
    jpeg.extend_from_slice(&app1);
    jpeg.extend_from_slice(rest);
    jpeg
}

/// A deterministic JPEG (gradient plus seeded noise) with an optional EXIF APP1.
pub fn jpeg_with_exif(
    width: u32,
    height: u32,
    seed: u64,
    quality: u8,
    exif: Option<&Exif>,
) -> Vec<u8> {
    encode_jpeg(&scene(width, height, seed, PHONE_NOISE), quality, exif)
}

/// Real phones of the SHORT era, as their EXIF spells them. Thirty, one per volunteer slot,
/// because the published query set came from about 30 volunteers with 30 different phones.
pub const PHONES: [(&str, &str); 30] = [
    ("Apple", "iPhone 4"),
    ("Apple", "iPhone 4S"),
    ("Apple", "iPhone 5"),
    ("Apple", "iPhone 5c"),
    ("Apple", "iPhone 5s"),
    ("Apple", "iPhone 3GS"),
    ("SAMSUNG", "GT-I9300"),
    ("samsung", "GT-I9505"),
    ("SAMSUNG", "GT-N7100"),
    ("SAMSUNG", "GT-I8190"),
    ("SAMSUNG", "GT-I9100"),
    ("SAMSUNG", "GT-S5830"),
    ("LGE", "Nexus 4"),
    ("LGE", "LG-P880"),
    ("LGE", "LG-E610"),
    ("HTC", "HTC One"),
    ("HTC", "HTC One X"),
    ("HTC", "HTC Desire HD A9191"),
    ("HTC", "HTC Sensation Z710e"),
    ("Sony", "C6603"),
    ("Sony", "C5303"),
    ("Sony", "LT26i"),
    ("Sony Ericsson", "LT15i"),
    ("motorola", "XT1032"),
    ("NOKIA", "Lumia 920"),
    ("NOKIA", "Lumia 620"),
    ("Nokia", "N8-00"),
    ("BlackBerry", "BlackBerry Z10"),
    ("HUAWEI", "HUAWEI G510-0100"),
    ("asus", "Nexus 7"),
];

/// The volunteer slot (0..30) an index belongs to; it fixes the phone, so that a volunteer's
/// photos all come from one phone when trees place index `i` under volunteer `i % 30`.
pub fn phone_slot(index: u64) -> usize {
    (index % PHONES.len() as u64) as usize
}

/// Days since 1970-01-01 to a civil date (Howard Hinnant's algorithm).
fn civil_from_days(days: i64) -> (i64, u32, u32) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let day_of_era = z.rem_euclid(146_097);
    let year_of_era =
        (day_of_era - day_of_era / 1460 + day_of_era / 36_524 - day_of_era / 146_096) / 365;
    let day_of_year = day_of_era - (365 * year_of_era + year_of_era / 4 - year_of_era / 100);
    let month_index = (5 * day_of_year + 2) / 153;
    let day = (day_of_year - (153 * month_index + 2) / 5 + 1) as u32;
    let month = if month_index < 10 {
        month_index + 3
    } else {
        month_index - 9
    } as u32;
    let year = year_of_era + era * 400 + i64::from(month <= 2);
    (year, month, day)
}

/// Local seconds since 1970 as EXIF's `YYYY:MM:DD HH:MM:SS`.
pub(crate) fn exif_datetime(local_s: i64) -> String {
    let (year, month, day) = civil_from_days(local_s.div_euclid(86_400));
    let second_of_day = local_s.rem_euclid(86_400);
    let (hour, minute, second) = (
        second_of_day / 3600,
        second_of_day / 60 % 60,
        second_of_day % 60,
    );
    format!("{year:04}:{month:02}:{day:02} {hour:02}:{minute:02}:{second:02}")
}

/// 2013-06-10 09:00:00 local time, the first day of the simulated query sessions.
const QUERY_SESSIONS_START_S: i64 = 1_370_854_800;

/// The EXIF a phone would write for photo `index`: the slot's phone, a capture time on the
/// slot's day with milliseconds and the UTC offset, orientation 1 or 6, and GPS near a London
/// campus on most photos (some without altitude, a few below ground).
pub fn phone_exif(index: u64) -> Exif {
    let slot = phone_slot(index);
    let ordinal = index / PHONES.len() as u64;
    let mut rng = Rng::new(index ^ 0x5048_4F4E_4500_0000);
    let (make, model) = PHONES[slot];
    let local_s =
        QUERY_SESSIONS_START_S + slot as i64 * 86_400 + ordinal as i64 * 41 + rng.below(20) as i64;
    // Most volunteers were in the UK in summer (BST); a few phones were set to other zones.
    let offset = match slot % 10 {
        7 => "+02:00",
        9 => "+00:00",
        _ => "+01:00",
    };
    let orientation = if rng.below(5) < 2 { 6 } else { 1 };
    let gps = (rng.below(8) != 0).then(|| {
        let latitude = 51.498_8 + (rng.unit() - 0.5) * 0.002;
        let longitude = -0.174_9 + (rng.unit() - 0.5) * 0.003;
        let altitude_m = match rng.below(10) {
            0 => None,
            1 => Some(-4.2 - rng.below(30) as f64 / 10.0),
            _ => Some(10.0 + rng.below(3000) as f64 / 100.0),
        };
        (latitude, longitude, altitude_m)
    });
    Exif {
        make: Some(make.to_owned()),
        model: Some(model.to_owned()),
        datetime_original: Some(exif_datetime(local_s)),
        subsec_original: Some(format!("{:03}", rng.below(1000))),
        offset_time_original: Some(offset.to_owned()),
        orientation: Some(orientation),
        gps,
    }
}

/// A phone-sized JPEG (640×480, quality 90, about 100 KB) with the EXIF of [`phone_exif`].
pub fn phone_jpeg(index: u64) -> Vec<u8> {
    let exif = phone_exif(index);
    jpeg_with_exif(PHONE_WIDTH, PHONE_HEIGHT, index, PHONE_QUALITY, Some(&exif))
}

/// An axis-aligned ellipse in pixel coordinates.
#[derive(Debug, Clone, Copy)]
struct Ellipse {
    cx: f64,
    cy: f64,
    rx: f64,
    ry: f64,
}

impl Ellipse {
    /// Tests the pixel's centre, so a mask and its image agree pixel for pixel.
    fn contains(&self, x: u32, y: u32) -> bool {
        let dx = (f64::from(x) + 0.5 - self.cx) / self.rx;
        let dy = (f64::from(y) + 0.5 - self.cy) / self.ry;
        dx * dx + dy * dy <= 1.0
    }

    /// The object of a picture: centred, a quarter to a third of the width across, and never
    /// smaller than one pixel so that even a tiny mask has an object.
    fn centred(width: u32, height: u32, seed: u64, width_factor: f64) -> Ellipse {
        let mut rng = Rng::new(seed ^ 0x4D41_534B);
        let (w, h) = (f64::from(width), f64::from(height));
        Ellipse {
            cx: w / 2.0,
            cy: h / 2.0,
            rx: (w * (0.22 + rng.unit() * 0.1) * width_factor).max(0.75),
            ry: (h * (0.30 + rng.unit() * 0.1)).max(0.75),
        }
    }
}

fn encode_png(mask: &GrayImage) -> Vec<u8> {
    let mut png = Vec::new();
    // Masks are mostly runs of 0 and 255: best compression makes them a few hundred bytes.
    PngEncoder::new_with_quality(&mut png, CompressionType::Best, FilterType::Adaptive)
        .write_image(
            mask.as_raw(),
            mask.width(),
            mask.height(),
            ExtendedColorType::L8,
        )
        .expect("encoding a png into memory cannot fail");
    png
}

fn mask_of(width: u32, height: u32, ellipse: Ellipse) -> GrayImage {
    GrayImage::from_fn(width, height, |x, y| {
        image::Luma([if ellipse.contains(x, y) { 255 } else { 0 }])
    })
}

/// An 8-bit grey PNG mask: 0 background, 255 object (an ellipse in the middle, sized by `seed`).
pub fn mask_png(width: u32, height: u32, seed: u64) -> Vec<u8> {
    encode_png(&mask_of(
        width,
        height,
        Ellipse::centred(width, height, seed, 1.0),
    ))
}

/// One SHORT model view, identified as in SPEC §4: product number, elevation 1..=3, rotation 0..=11.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct View {
    pub product: u32,
    pub elevation: u32,
    pub rotation: u32,
}

impl View {
    /// `prdNNN_eE_rRR`, the stem of the view's JPEG and mask.
    pub fn stem(&self) -> String {
        format!(
            "prd{:03}_e{}_r{:02}",
            self.product, self.elevation, self.rotation
        )
    }

    fn seed(&self) -> u64 {
        u64::from(self.product) * 1000 + u64::from(self.elevation) * 100 + u64::from(self.rotation)
    }

    /// The object's outline: the same ellipse per product, narrower as it turns side-on, the
    /// way a box on a turntable would look.
    fn ellipse(&self, width: u32, height: u32) -> Ellipse {
        let angle = f64::from(self.rotation) * PI / 6.0;
        let width_factor = 0.75 + 0.25 * angle.cos().abs();
        Ellipse::centred(width, height, u64::from(self.product), width_factor)
    }
}

/// A studio model view: a chroma-key cloth (blue or green by product), the product as a
/// striped ellipse matching [`model_view_mask_png`], and the EXIF of the studio's Nikon D7000.
pub fn model_view_jpeg(view: View, width: u32, height: u32) -> Vec<u8> {
    let ellipse = view.ellipse(width, height);
    let mut rng = Rng::new(view.seed());
    let mut colour_rng = Rng::new(u64::from(view.product));
    let cloth: [f64; 3] = if view.product.is_multiple_of(3) {
        [40.0, 150.0, 70.0]
    } else {
        [30.0, 70.0, 190.0]
    };
    let product: [f64; 3] = std::array::from_fn(|_| 70.0 + colour_rng.unit() * 100.0);
    // The print's colours differ from the packet's in brightness too, as a label's do, so that
    // faces stay apart in grey, where perceptual hashes look.
    let label: [f64; 3] = product.map(|channel| 0.3 * channel + 178.0);
    let ink: [f64; 3] = product.map(|channel| 0.25 * channel);
    // Each view shows another face of the packet: a coarse 4 × 4 print whose blocks take the
    // product's three colours in an order drawn from the view. Views of one product then differ
    // as much as the faces of a real box do, so that a perceptual hash tells them apart.
    let mut face_rng = Rng::new(view.seed() ^ 0x5EED_FACE);
    let face: Vec<[f64; 3]> = (0..16)
        .map(|_| match face_rng.below(3) {
            0 => product,
            1 => label,
            _ => ink,
        })
        .collect();
    let mut image = RgbImage::new(width, height);
    for (x, y, pixel) in image.enumerate_pixels_mut() {
        let colour = if ellipse.contains(x, y) {
            let u = (f64::from(x) + 0.5 - (ellipse.cx - ellipse.rx)) / (2.0 * ellipse.rx);
            let v = (f64::from(y) + 0.5 - (ellipse.cy - ellipse.ry)) / (2.0 * ellipse.ry);
            let block = (u * 4.0).clamp(0.0, 3.0) as usize + 4 * (v * 4.0).clamp(0.0, 3.0) as usize;
            face[block]
        } else {
            // Studio lights make the cloth brighter towards the top.
            let shade = 1.1 - 0.3 * f64::from(y) / f64::from(height.max(1));
            cloth.map(|channel| channel * shade)
        };
        // A little sensor noise, kept small because the sample is committed to the repository.
        *pixel = Rgb(
            colour.map(|channel| (channel + rng.below(3) as f64 - 1.0).clamp(0.0, 255.0) as u8)
        );
    }
    let exif = model_view_exif(view);
    encode_jpeg(&image, 85, Some(&exif))
}

/// The view's mask: exactly the pixels of the object in [`model_view_jpeg`].
pub fn model_view_mask_png(view: View, width: u32, height: u32) -> Vec<u8> {
    encode_png(&mask_of(width, height, view.ellipse(width, height)))
}

/// 2013-07-01 10:00 (SHORT-30, summer 2013) and 2014-04-01 10:00 (SHORT-100's 70 additions).
const SHORT_30_STUDIO_S: i64 = 1_372_672_800;
const SHORT_100_STUDIO_S: i64 = 1_396_346_400;

fn model_view_exif(view: View) -> Exif {
    // Ten products a day, 36 views about 40 s apart.
    let (start, nth) = if view.product <= 30 {
        (SHORT_30_STUDIO_S, view.product - 1)
    } else {
        (SHORT_100_STUDIO_S, view.product - 31)
    };
    let day = i64::from(nth / 10) * 86_400;
    let slot =
        i64::from(nth % 10) * 3_600 + i64::from((view.elevation - 1) * 12 + view.rotation) * 40;
    Exif {
        make: Some("NIKON CORPORATION".to_owned()),
        model: Some("NIKON D7000".to_owned()),
        datetime_original: Some(exif_datetime(start + day + slot)),
        subsec_original: Some(format!("{:02}", Rng::new(view.seed()).below(100))),
        offset_time_original: None,
        orientation: Some(1),
        gps: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn civil_dates_round_trip_known_days() {
        assert_eq!(exif_datetime(0), "1970:01:01 00:00:00");
        assert_eq!(exif_datetime(QUERY_SESSIONS_START_S), "2013:06:10 09:00:00");
        assert_eq!(exif_datetime(SHORT_30_STUDIO_S), "2013:07:01 10:00:00");
        assert_eq!(exif_datetime(SHORT_100_STUDIO_S), "2014:04:01 10:00:00");
        assert_eq!(exif_datetime(951_782_400 + 86_399), "2000:02:29 23:59:59");
    }

    #[test]
    fn same_seed_gives_same_bytes_and_other_seeds_differ() {
        let exif = phone_exif(3);
        let first = jpeg_with_exif(64, 48, 7, 85, Some(&exif));
        assert_eq!(first, jpeg_with_exif(64, 48, 7, 85, Some(&exif)));
        assert_ne!(first, jpeg_with_exif(64, 48, 8, 85, Some(&exif)));
        assert_eq!(phone_jpeg(11), phone_jpeg(11));
        assert_ne!(phone_jpeg(11), phone_jpeg(12));
    }

    #[test]
    fn exif_replaces_jfif_right_after_soi() {
        let plain = jpeg_with_exif(32, 24, 1, 90, None);
        assert_eq!(&plain[..4], &[0xFF, 0xD8, 0xFF, 0xE0]);
        let with_exif = jpeg_with_exif(32, 24, 1, 90, Some(&phone_exif(0)));
        assert_eq!(&with_exif[..4], &[0xFF, 0xD8, 0xFF, 0xE1]);
        assert_eq!(&with_exif[6..12], b"Exif\0\0");
        let decoded = image::load_from_memory(&with_exif).unwrap();
        assert_eq!((decoded.width(), decoded.height()), (32, 24));
    }

    #[test]
    fn phone_jpegs_are_about_100_kb() {
        for index in [0, 1, 7, 29, 30, 9_999] {
            let size = phone_jpeg(index).len();
            assert!(
                (80_000..=130_000).contains(&size),
                "phone_jpeg({index}) is {size} bytes"
            );
        }
    }

    #[test]
    fn a_slot_keeps_its_phone() {
        assert_eq!(phone_exif(5).model, phone_exif(35).model);
        assert_ne!(phone_exif(5).model, phone_exif(6).model);
    }

    #[test]
    fn mask_is_binary_and_has_an_object_in_the_middle() {
        for (width, height, seed) in [(99, 65, 0), (1, 1, 3), (640, 480, 12)] {
            let png = mask_png(width, height, seed);
            let mask = image::load_from_memory(&png).unwrap();
            assert_eq!(mask.color(), image::ColorType::L8);
            let mask = mask.to_luma8();
            assert!(
                mask.pixels()
                    .all(|pixel| pixel.0[0] == 0 || pixel.0[0] == 255)
            );
            assert_eq!(mask.get_pixel(width / 2, height / 2).0[0], 255);
            if width > 1 {
                assert_eq!(mask.get_pixel(0, 0).0[0], 0);
            }
        }
    }

    #[test]
    fn model_view_mask_matches_the_object() {
        let view = View {
            product: 7,
            elevation: 2,
            rotation: 3,
        };
        let mask = image::load_from_memory(&model_view_mask_png(view, 99, 65))
            .unwrap()
            .to_luma8();
        let photo = image::load_from_memory(&model_view_jpeg(view, 99, 65))
            .unwrap()
            .to_rgb8();
        // The cloth is blue for this product: background pixels are blue-dominant, object ones
        // need not be. Check the corners and the centre only, away from jpeg ringing at the edge.
        let corner = photo.get_pixel(1, 1).0;
        assert!(
            corner[2] > corner[0] + 60,
            "corner {corner:?} is not the blue cloth"
        );
        assert_eq!(mask.get_pixel(1, 1).0[0], 0);
        assert_eq!(mask.get_pixel(49, 32).0[0], 255);
        // Side-on views are narrower than front-on ones.
        let front = View {
            rotation: 0,
            ..view
        };
        let front_mask = image::load_from_memory(&model_view_mask_png(front, 99, 65))
            .unwrap()
            .to_luma8();
        let area = |mask: &GrayImage| mask.pixels().filter(|pixel| pixel.0[0] == 255).count();
        assert!(area(&mask) < area(&front_mask));
    }
}
