//! Checks of the appearance baselines: the χ² distance and the matching rules, the descriptors'
//! definitions, and the methods at work on generated corridors and products, against RANDOM.
//!
//! The timings asked of the methods are `#[ignore]`d tests, run in release:
//! `cargo test --release -p curator-evaluate --lib appearance::tests::timing -- --ignored --nocapture`.

use std::time::Instant;

use curator_testdata::journey::{GeneratedJourney, JourneySpec, generate_journey, render_frame};
use curator_testdata::{
    Exif, View, exif_app1, jpeg_with_exif, model_view_jpeg, model_view_mask_png,
};
use image::codecs::jpeg::JpegEncoder;
use image::codecs::png::PngEncoder;
use image::{ExtendedColorType, ImageEncoder, RgbImage};

use super::*;
use crate::random::{SplitMix64, random_matches, random_products};

fn unit(generator: &mut SplitMix64) -> f64 {
    (generator.next_u64() >> 11) as f64 / (1u64 << 53) as f64
}

/// A descriptor-like vector: `length` non-negative entries summing to 1, about a third zero.
fn random_histogram(generator: &mut SplitMix64, length: usize) -> Vec<f32> {
    let mut values: Vec<f32> = (0..length)
        .map(|_| {
            let draw = unit(generator);
            if draw < 0.3 { 0.0 } else { draw as f32 }
        })
        .collect();
    l1_normalise(&mut values);
    values
}

fn jpeg(pixels: &[u8], width: u32, height: u32, colour: ExtendedColorType, quality: u8) -> Vec<u8> {
    let mut out = Vec::new();
    JpegEncoder::new_with_quality(&mut out, quality)
        .encode(pixels, width, height, colour)
        .expect("encoding a jpeg into memory cannot fail");
    out
}

fn png(pixels: &[u8], width: u32, height: u32, colour: ExtendedColorType) -> Vec<u8> {
    let mut out = Vec::new();
    PngEncoder::new(&mut out)
        .write_image(pixels, width, height, colour)
        .expect("encoding a png into memory cannot fail");
    out
}

/// `jpeg_bytes` with an EXIF APP1 saying `orientation`, in place of its JFIF APP0.
fn with_orientation(jpeg_bytes: &[u8], orientation: u16) -> Vec<u8> {
    let mut rest = &jpeg_bytes[2..];
    if rest.starts_with(&[0xFF, 0xE0]) {
        let length = usize::from(u16::from_be_bytes([rest[2], rest[3]]));
        rest = &rest[2 + length..];
    }
    let exif = Exif {
        orientation: Some(orientation),
        ..Exif::default()
    };
    [&[0xFF, 0xD8][..], &exif_app1(&exif), rest].concat()
}

// χ² and the matching rules.

#[test]
fn chi2_agrees_with_the_definition_and_its_properties() {
    let mut generator = SplitMix64::new(11);
    for length in [0, 1, 7, 8, 9, 40, 112, 128, 131] {
        let a = random_histogram(&mut generator, length);
        let b = random_histogram(&mut generator, length);
        let expected: f64 = a
            .iter()
            .zip(&b)
            .filter(|(x, y)| **x + **y > 0.0)
            .map(|(x, y)| {
                let (x, y) = (f64::from(*x), f64::from(*y));
                (x - y).powi(2) / (x + y)
            })
            .sum();
        let found = chi2(&a, &b);
        assert!(
            (f64::from(found) - expected).abs() <= 1e-6 * (1.0 + expected),
            "length {length}: {found} against {expected}"
        );
        assert_eq!(found, chi2(&b, &a), "symmetric");
        assert_eq!(chi2(&a, &a), 0.0, "zero to itself");
        assert!(found >= 0.0);
        // For histograms summing to 1, χ² is at most 2 (reached for disjoint supports).
        assert!(found <= 2.0 + 1e-6);
    }
    // 0/0 counts as 0; disjoint supports give the sum of both.
    assert_eq!(chi2(&[0.0; 9], &[0.0; 9]), 0.0);
    let a = [0.5, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let b = [0.0, 0.0, 0.25, 0.75, 0.0, 0.0, 0.0, 0.0, 0.0];
    assert_eq!(chi2(&a, &b), 2.0);
}

#[test]
#[should_panic(expected = "different lengths")]
fn chi2_refuses_descriptors_of_different_lengths() {
    chi2(&[1.0, 0.0], &[1.0]);
}

#[test]
fn best_matches_finds_the_nearest_ties_to_the_lowest_and_ignores_jobs() {
    let mut generator = SplitMix64::new(5);
    let database: Vec<Vec<f32>> = (0..300)
        .map(|_| random_histogram(&mut generator, 24))
        .collect();
    // Queries near database items, plus exact copies of item 17, which item 230 duplicates.
    let mut database = database;
    database[230] = database[17].clone();
    let mut queries: Vec<Vec<f32>> = (0..70)
        .map(|q| {
            let mut near = database[q * 4].clone();
            near[q % 24] += 0.001;
            near
        })
        .collect();
    queries.push(database[17].clone());
    let one = best_matches(&queries, &database, 1);
    for (q, found) in one.iter().enumerate().take(70) {
        let brute = (0..database.len())
            .min_by(|&i, &j| {
                chi2(&queries[q], &database[i])
                    .partial_cmp(&chi2(&queries[q], &database[j]))
                    .unwrap()
                    .then(i.cmp(&j))
            })
            .unwrap();
        assert_eq!(*found, Some(brute));
    }
    assert_eq!(one[70], Some(17), "a tie goes to the lowest index");
    assert_eq!(best_matches(&queries, &database, 2), one);
    assert_eq!(best_matches(&queries, &database, 3), one);
    assert_eq!(best_matches(&queries, &database, 0), one);
    assert_eq!(
        best_matches(&queries, &[] as &[Vec<f32>], 2),
        vec![None; 71]
    );
    assert!(best_matches(&[] as &[Vec<f32>], &database, 2).is_empty());
}

#[test]
fn product_scores_are_minus_the_nearest_view_of_each_product() {
    let mut generator = SplitMix64::new(8);
    let train: Vec<(usize, Vec<f32>)> = (0..40)
        .map(|i| (i % 3, random_histogram(&mut generator, 16)))
        .collect();
    let queries: Vec<Vec<f32>> = (0..35)
        .map(|_| random_histogram(&mut generator, 16))
        .collect();
    let scores = product_scores(&queries, &train, 4, 1);
    assert_eq!(scores.len(), 35);
    for (query, row) in queries.iter().zip(&scores) {
        assert_eq!(row.len(), 4);
        for (product, score) in row.iter().enumerate().take(3) {
            let nearest = train
                .iter()
                .filter(|(p, _)| *p == product)
                .map(|(_, d)| chi2(query, d))
                .fold(f32::INFINITY, f32::min);
            assert_eq!(*score, -f64::from(nearest));
        }
        assert_eq!(row[3], f64::NEG_INFINITY, "product 3 has no view");
    }
    assert_eq!(product_scores(&queries, &train, 4, 2), scores);
    assert_eq!(
        product_scores(&queries, &[], 2, 2),
        vec![vec![f64::NEG_INFINITY; 2]; 35]
    );
}

#[test]
#[should_panic(expected = "names product index 5")]
fn product_scores_refuses_a_product_out_of_range() {
    product_scores(&[vec![1.0]], &[(5, vec![1.0])], 3, 1);
}

// The descriptors' definitions.

fn corridor_frame_jpeg(journey: &GeneratedJourney, index: usize) -> Vec<u8> {
    jpeg(&journey.frame(index), 208, 117, ExtendedColorType::L8, 85)
}

#[test]
fn rsm_descriptor_is_a_normalised_grid_and_ignores_exposure() {
    let journey = generate_journey(&JourneySpec {
        corridor_length_m: 8.0,
        stops: 0,
        ..JourneySpec::default()
    });
    let index = journey.frames_pts_s.len() / 2;
    let frame = journey.frame(index);
    let descriptor = rsm_descriptor(&corridor_frame_jpeg(&journey, index)).unwrap();
    assert_eq!(descriptor.len(), 128);
    assert_eq!(descriptor.len(), rsm_parameters()["descriptor_length"]);
    let sum: f32 = descriptor.iter().sum();
    assert!((sum - 1.0).abs() < 1e-5, "{sum}");
    assert!(descriptor.iter().all(|v| *v >= 0.0));
    // Same bytes, same bits.
    assert_eq!(
        descriptor,
        rsm_descriptor(&corridor_frame_jpeg(&journey, index)).unwrap()
    );
    // A PNG of the same pixels gives nearly the same descriptor (JPEG's loss aside), and so
    // does a darker, flatter exposure; the frame a metre on does not.
    let lossless = rsm_descriptor(&png(&frame, 208, 117, ExtendedColorType::L8)).unwrap();
    let dimmer: Vec<u8> = frame
        .iter()
        .map(|v| (f32::from(*v) * 0.7 + 20.0) as u8)
        .collect();
    let dimmer = rsm_descriptor(&png(&dimmer, 208, 117, ExtendedColorType::L8)).unwrap();
    let elsewhere = journey
        .camera_position_m
        .iter()
        .position(|p| *p > journey.camera_position_m[index] + 1.0)
        .unwrap();
    let elsewhere = rsm_descriptor(&corridor_frame_jpeg(&journey, elsewhere)).unwrap();
    let (to_lossless, to_dimmer, to_elsewhere) = (
        chi2(&descriptor, &lossless),
        chi2(&lossless, &dimmer),
        chi2(&descriptor, &elsewhere),
    );
    assert!(
        to_lossless < 0.2 * to_elsewhere && to_dimmer < 0.2 * to_elsewhere,
        "png {to_lossless}, dimmer {to_dimmer}, a metre on {to_elsewhere}"
    );
    // Colour frames are turned grey; a flat frame has no gradient at all.
    let rgb: Vec<u8> = frame.iter().flat_map(|v| [*v, *v, *v]).collect();
    assert_eq!(
        rsm_descriptor(&png(&rgb, 208, 117, ExtendedColorType::Rgb8)).unwrap(),
        lossless
    );
    let flat = rsm_descriptor(&png(&[90; 208 * 117], 208, 117, ExtendedColorType::L8)).unwrap();
    assert!(flat.iter().all(|v| *v == 0.0));
}

/// FNV-1a over the descriptor's bits.
fn fingerprint(descriptor: &[f32]) -> u64 {
    descriptor
        .iter()
        .flat_map(|value| value.to_bits().to_le_bytes())
        .fold(0xcbf2_9ce4_8422_2325, |hash, byte| {
            (hash ^ u64::from(byte)).wrapping_mul(0x0000_0100_0000_01b3)
        })
}

#[test]
fn descriptors_are_pinned_bit_for_bit() {
    // Lossless pictures made by formula, so that only the descriptors' definitions are pinned.
    // Scores published with a method's name were computed with these exact numbers: a change
    // here is a new method, to be given a new name.
    let (width, height) = (208u32, 117u32);
    let grey: Vec<u8> = (0..width * height)
        .map(|i| {
            let (x, y) = (i % width, i / width);
            ((x * 7 + y * 3 + (x * y) % 23 + if (x / 20 + y / 15) % 2 == 0 { 90 } else { 0 }) % 256)
                as u8
        })
        .collect();
    let frame = rsm_descriptor(&png(&grey, width, height, ExtendedColorType::L8)).unwrap();
    let colour: Vec<u8> = (0..width * height)
        .flat_map(|i| {
            let (x, y) = (i % width, i / width);
            [(x + y) as u8, (x * 3 % 256) as u8, (255 - y * 2) as u8]
        })
        .collect();
    let mask: Vec<u8> = (0..width * height)
        .map(|i| {
            if (i % width).abs_diff(104) < 60 && (i / width).abs_diff(58) < 40 {
                255
            } else {
                0
            }
        })
        .collect();
    let colour = png(&colour, width, height, ExtendedColorType::Rgb8);
    let mask = png(&mask, width, height, ExtendedColorType::L8);
    let query = short_descriptor(&colour, None).unwrap();
    let view = short_descriptor(&colour, Some(&mask)).unwrap();
    assert_eq!(
        [fingerprint(&frame), fingerprint(&query), fingerprint(&view)],
        [
            12_667_715_817_926_821_617,
            6_632_315_023_223_057_101,
            10_461_369_555_689_286_740
        ]
    );
}

#[test]
fn descriptors_refuse_what_is_not_a_jpeg_png_or_heic() {
    let error = rsm_descriptor(b"not a picture at all")
        .unwrap_err()
        .to_string();
    assert!(error.contains("expected a JPEG, PNG or HEIC"), "{error}");
    // A GIF header is recognised, and refused by name.
    let error = short_descriptor(b"GIF89a\x01\x00\x01\x00\x00\x00\x00;", None)
        .unwrap_err()
        .to_string();
    assert!(error.contains("Gif"), "{error}");
    let mut truncated = corridor_frame_jpeg(
        &generate_journey(&JourneySpec {
            corridor_length_m: 4.0,
            stops: 0,
            ..JourneySpec::default()
        }),
        0,
    );
    truncated.truncate(300);
    assert!(rsm_descriptor(&truncated).is_err());
}

fn view(product: u32, elevation: u32, rotation: u32) -> View {
    View {
        product,
        elevation,
        rotation,
    }
}

#[test]
fn short_descriptor_counts_the_object_of_a_view_and_the_centre_of_a_query() {
    let (width, height) = (300, 200);
    let shot = view(4, 2, 3);
    let photo = model_view_jpeg(shot, width, height);
    let mask = model_view_mask_png(shot, width, height);
    let with_mask = short_descriptor(&photo, Some(&mask)).unwrap();
    let without = short_descriptor(&photo, None).unwrap();
    assert_eq!(with_mask.len(), 112);
    assert_eq!(with_mask.len(), short_parameters()["descriptor_length"]);
    for descriptor in [&with_mask, &without] {
        let colour: f32 = descriptor[..COLOUR_BINS].iter().sum();
        let gradient: f32 = descriptor[COLOUR_BINS..].iter().sum();
        assert!((colour - 1.0).abs() < 1e-5 && (gradient - 1.0).abs() < 1e-5);
    }
    // A red object on blue cloth: the view with its mask sees only red, the query mostly blue.
    let inside = |x: u32, y: u32| {
        let (dx, dy) = ((f64::from(x) - 150.0) / 60.0, (f64::from(y) - 100.0) / 50.0);
        dx * dx + dy * dy <= 1.0
    };
    let pixels: Vec<u8> = (0..200)
        .flat_map(|y| (0..300).map(move |x| (x, y)))
        .flat_map(|(x, y)| {
            if inside(x, y) {
                [200, 40, 40]
            } else {
                [30, 70, 190]
            }
        })
        .collect();
    let mask_pixels: Vec<u8> = (0..200)
        .flat_map(|y| (0..300).map(move |x| (x, y)))
        .map(|(x, y)| if inside(x, y) { 255 } else { 0 })
        .collect();
    let picture = png(&pixels, 300, 200, ExtendedColorType::Rgb8);
    let red_on_blue = png(&mask_pixels, 300, 200, ExtendedColorType::L8);
    let share = |descriptor: &[f32], hues: [usize; 2]| -> f32 {
        hues.iter()
            .map(|hue| descriptor[(SATURATIONS - 1) * HUES + hue])
            .sum()
    };
    // Red is at 0°, between hue bins 11 and 0; this blue at 225°, the centre of bin 7.
    let (red, blue) = ([11, 0], [7, 7]);
    let object = short_descriptor(&picture, Some(&red_on_blue)).unwrap();
    // Shrinking to 150 × 100 blends the outline's pixels: a few per cent of purple there.
    assert!(
        share(&object, red) > 0.95 && share(&object, blue) < 0.01,
        "{object:?}"
    );
    let query = short_descriptor(&picture, None).unwrap();
    // The centred 240 × 160 holds the whole ellipse (π · 60 · 50 px) and cloth around it.
    let ellipse_share = std::f32::consts::PI * 60.0 * 50.0 / (240.0 * 160.0);
    assert!(
        (share(&query, red) - ellipse_share).abs() < 0.03,
        "{query:?}"
    );
    assert!(
        (share(&query, blue) / 2.0 - (1.0 - ellipse_share)).abs() < 0.03,
        "{query:?}"
    );
    // Both see the ellipse's outline, framed differently (its bounding box, the centred 80 %):
    // over all cells, the orientations agree.
    let orientations = |descriptor: &[f32]| -> Vec<f32> {
        (0..8)
            .map(|bin| descriptor[COLOUR_BINS..].iter().skip(bin).step_by(8).sum())
            .collect()
    };
    let outline = chi2(&orientations(&object), &orientations(&query));
    assert!(outline < 0.02, "{outline}");
    // A mask at another size of the same shape reads the same object.
    let half_mask = model_view_mask_png(shot, width / 2, height / 2);
    let from_half = short_descriptor(&photo, Some(&half_mask)).unwrap();
    assert!(
        chi2(&from_half, &with_mask) < 0.05,
        "{}",
        chi2(&from_half, &with_mask)
    );
    // Refused: a mask of another shape, a mask with no object.
    let error = short_descriptor(&photo, Some(&model_view_mask_png(shot, 200, 200)))
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("200×200") && error.contains("300×200"),
        "{error}"
    );
    let empty = png(&vec![0; 300 * 200], 300, 200, ExtendedColorType::L8);
    let error = short_descriptor(&photo, Some(&empty))
        .unwrap_err()
        .to_string();
    assert!(error.contains("no pixel"), "{error}");
}

#[test]
fn queries_are_turned_upright_as_exif_says() {
    let upright = image::load_from_memory(&model_view_jpeg(view(7, 1, 1), 300, 200))
        .unwrap()
        .into_rgb8();
    let encode = |image: &RgbImage| {
        jpeg(
            image.as_raw(),
            image.width(),
            image.height(),
            ExtendedColorType::Rgb8,
            90,
        )
    };
    // Orientation 6: the stored pixels are the upright picture turned a quarter anticlockwise.
    let stored = image::imageops::rotate270(&upright);
    let tagged = short_descriptor(&with_orientation(&encode(&stored), 6), None).unwrap();
    let untagged = short_descriptor(&encode(&stored), None).unwrap();
    let reference = short_descriptor(&encode(&upright), None).unwrap();
    let (turned, not_turned) = (chi2(&tagged, &reference), chi2(&untagged, &reference));
    assert!(turned < 0.2 * not_turned, "{turned} against {not_turned}");
}

#[test]
fn phone_photos_are_shrunk_before_anything_else() {
    // The same scene at two sizes gives nearly the same descriptor.
    let large = jpeg_with_exif(1200, 900, 3, 90, None);
    let picture = image::load_from_memory(&large).unwrap().into_rgb8();
    let small = image::imageops::resize(&picture, 400, 300, image::imageops::FilterType::Triangle);
    let small = jpeg(small.as_raw(), 400, 300, ExtendedColorType::Rgb8, 90);
    let (a, b) = (
        short_descriptor(&large, None).unwrap(),
        short_descriptor(&small, None).unwrap(),
    );
    let other = short_descriptor(&jpeg_with_exif(400, 300, 4, 90, None), None).unwrap();
    assert!(
        chi2(&a, &b) < 0.25 * chi2(&a, &other),
        "{} {}",
        chi2(&a, &b),
        chi2(&a, &other)
    );
}

// The methods at work.

/// Passes of one corridor: journeys from different walk seeds, all rendered on the wall of the
/// first, so that they walk past the same doors and posters as passes of a real corridor do.
struct Corridor {
    passes: Vec<GeneratedJourney>,
}

impl Corridor {
    fn new(length_m: f64, seeds: &[u64]) -> Corridor {
        let passes = seeds
            .iter()
            .enumerate()
            .map(|(pass, seed)| {
                generate_journey(&JourneySpec {
                    seed: *seed,
                    pass: pass as u32 + 1,
                    corridor_length_m: length_m,
                    stops: 1,
                    ..JourneySpec::default()
                })
            })
            .collect();
        Corridor { passes }
    }

    /// Frame `index` of pass `pass`, with `gain` and `offset` applied (another camera's
    /// exposure), as a JPEG of `quality`.
    fn frame_jpeg(
        &self,
        pass: usize,
        index: usize,
        gain: f32,
        offset: f32,
        quality: u8,
    ) -> Vec<u8> {
        let journey = &self.passes[pass];
        let frame = render_frame(
            &self.passes[0].wall,
            journey.camera_position_m[index],
            journey.noise_seed.wrapping_add(index as u64),
        );
        let exposed: Vec<u8> = frame
            .iter()
            .map(|v| (f32::from(*v) * gain + offset).round().clamp(0.0, 255.0) as u8)
            .collect();
        jpeg(&exposed, 208, 117, ExtendedColorType::L8, quality)
    }
}

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

#[test]
fn appearance_localises_on_a_generated_corridor_and_random_does_not() {
    let length_m = 30.0;
    let corridor = Corridor::new(length_m, &[101, 202, 303]);
    // The database: every other frame of passes 1 and 2. The queries: every sixth frame of
    // pass 3, taken with a darker exposure and a harsher JPEG quality.
    let mut database = Vec::new();
    let mut database_m = Vec::new();
    for pass in 0..2 {
        let journey = &corridor.passes[pass];
        for index in (0..journey.frames_pts_s.len()).step_by(2) {
            database.push(rsm_descriptor(&corridor.frame_jpeg(pass, index, 1.0, 0.0, 90)).unwrap());
            database_m.push(journey.camera_position_m[index]);
        }
    }
    let held_out = &corridor.passes[2];
    let mut queries = Vec::new();
    let mut truth_m = Vec::new();
    for index in (0..held_out.frames_pts_s.len()).step_by(6) {
        queries.push(rsm_descriptor(&corridor.frame_jpeg(2, index, 0.8, 15.0, 75)).unwrap());
        truth_m.push(held_out.camera_position_m[index]);
    }
    let errors = |matches: Vec<Option<usize>>| -> Vec<f64> {
        matches
            .iter()
            .zip(&truth_m)
            .map(|(found, truth)| (database_m[found.unwrap()] - truth).abs())
            .collect()
    };
    let appearance = errors(best_matches(&queries, &database, 2));
    let random = errors(random_matches(queries.len(), database.len(), 0x5eed));
    let (appearance_median, random_median) = (median(appearance.clone()), median(random));
    let within_half_metre =
        appearance.iter().filter(|e| **e <= 0.5).count() as f64 / appearance.len() as f64;
    eprintln!(
        "rsm on a generated {length_m} m corridor: {} queries, {} database frames; median |error| \
         {appearance_median:.3} m (P(|error| <= 0.5 m) = {within_half_metre:.3}), random {random_median:.2} m",
        queries.len(),
        database.len()
    );
    assert!(appearance_median < 2.0, "{appearance_median} m");
    assert!(random_median > length_m / 4.0, "{random_median} m");
}

#[test]
fn appearance_recognises_generated_products_and_random_does_not() {
    // Train on one elevation's twelve rotations (a TS3-like subset), query with views from the
    // two other elevations, cropped off-centre, rescaled, noised and recompressed as phones do.
    let products: Vec<u32> = (1..=12).collect();
    let (width, height) = (300, 200);
    let mut train = Vec::new();
    for (index, product) in products.iter().enumerate() {
        for rotation in 0..12 {
            let shot = view(*product, 2, rotation);
            let photo = model_view_jpeg(shot, width, height);
            let mask = model_view_mask_png(shot, width, height);
            train.push((index, short_descriptor(&photo, Some(&mask)).unwrap()));
        }
    }
    let mut generator = SplitMix64::new(77);
    let mut queries = Vec::new();
    let mut truth = Vec::new();
    for (index, product) in products.iter().enumerate() {
        for elevation in [1, 3] {
            for rotation in [0, 4, 7, 10] {
                let photo = model_view_jpeg(view(*product, elevation, rotation), width, height);
                let picture = image::load_from_memory(&photo).unwrap().into_rgb8();
                // Keep 75–95 % of each side, anywhere in the picture.
                let keep = |side: u32, generator: &mut SplitMix64| {
                    (f64::from(side) * (0.75 + 0.2 * unit(generator))) as u32
                };
                let (crop_width, crop_height) =
                    (keep(width, &mut generator), keep(height, &mut generator));
                let left = generator.below(u64::from(width - crop_width + 1)) as u32;
                let top = generator.below(u64::from(height - crop_height + 1)) as u32;
                let cropped =
                    image::imageops::crop_imm(&picture, left, top, crop_width, crop_height)
                        .to_image();
                let scale = 0.6 + 0.9 * unit(&mut generator);
                let mut scaled = image::imageops::resize(
                    &cropped,
                    (f64::from(crop_width) * scale) as u32,
                    (f64::from(crop_height) * scale) as u32,
                    image::imageops::FilterType::Triangle,
                );
                for channel in scaled.iter_mut() {
                    let noise = generator.below(13) as i32 - 6;
                    *channel = (i32::from(*channel) + noise).clamp(0, 255) as u8;
                }
                let bytes = jpeg(
                    scaled.as_raw(),
                    scaled.width(),
                    scaled.height(),
                    ExtendedColorType::Rgb8,
                    80,
                );
                queries.push(short_descriptor(&bytes, None).unwrap());
                truth.push(index);
            }
        }
    }
    let scores = product_scores(&queries, &train, products.len(), 2);
    let top1 = |row: &Vec<f64>| {
        // The highest score, ties to the lowest index.
        (0..row.len())
            .reduce(|best, p| if row[p] > row[best] { p } else { best })
            .unwrap()
    };
    let appearance = scores
        .iter()
        .zip(&truth)
        .filter(|(row, t)| top1(row) == **t)
        .count() as f64
        / truth.len() as f64;
    let names: Vec<String> = products.iter().map(|p| format!("prd{p:03}")).collect();
    let random = random_products(truth.len(), &names, 0x5eed)
        .iter()
        .zip(&truth)
        .filter(|(drawn, t)| drawn.as_deref() == Some(names[**t].as_str()))
        .count() as f64
        / truth.len() as f64;
    eprintln!(
        "short on {} generated products: {} queries against {} views; top-1 {appearance:.3}, \
         random {random:.3}",
        products.len(),
        queries.len(),
        train.len()
    );
    assert!(appearance >= 0.6, "top-1 {appearance}");
    assert!(
        appearance >= 4.0 * random.max(1.0 / 12.0),
        "{appearance} against {random}"
    );
}

// Timings, in release on this machine; see the module's comment for the command.

#[test]
#[ignore = "a timing, to run in release"]
fn timing_best_matches_1500_by_13500() {
    let mut generator = SplitMix64::new(1);
    let queries: Vec<Vec<f32>> = (0..1500)
        .map(|_| random_histogram(&mut generator, 128))
        .collect();
    let database: Vec<Vec<f32>> = (0..13_500)
        .map(|_| random_histogram(&mut generator, 128))
        .collect();
    for jobs in [1, 2] {
        let start = Instant::now();
        let matches = best_matches(&queries, &database, jobs);
        let seconds = start.elapsed().as_secs_f64();
        assert_eq!(matches.len(), 1500);
        let evaluations = 1500.0 * 13_500.0;
        eprintln!(
            "best_matches 1,500 x 13,500 x 128 on {jobs} thread(s): {seconds:.2} s, \
             {:.1} ns per chi2; a full rsm-loo (60 such folds) about {:.0} s",
            seconds * 1e9 / evaluations,
            seconds * 60.0
        );
    }
}

fn time_per_call(label: &str, calls: usize, mut f: impl FnMut()) -> f64 {
    f();
    let start = Instant::now();
    for _ in 0..calls {
        f();
    }
    let per_call = start.elapsed().as_secs_f64() / calls as f64;
    eprintln!("{label}: {:.3} ms", per_call * 1e3);
    per_call
}

#[test]
#[ignore = "a timing, to run in release"]
fn timing_descriptors() {
    let journey = generate_journey(&JourneySpec {
        corridor_length_m: 8.0,
        stops: 0,
        ..JourneySpec::default()
    });
    let frame = corridor_frame_jpeg(&journey, journey.frames_pts_s.len() / 2);
    eprintln!("rsm frame 208x117 grey JPEG q85: {} bytes", frame.len());
    let decode = time_per_call("  decode only", 500, || {
        image::load_from_memory(&frame).unwrap();
    });
    let total = time_per_call("  rsm_descriptor", 500, || {
        rsm_descriptor(&frame).unwrap();
    });
    eprintln!("  90,000 frames: {:.0} s on one core", total * 90_000.0);
    let _ = decode;

    let shot = view(5, 2, 4);
    let photo = model_view_jpeg(shot, 986, 653);
    let mask = model_view_mask_png(shot, 986, 653);
    eprintln!(
        "model view 986x653: {} bytes, mask {} bytes",
        photo.len(),
        mask.len()
    );
    time_per_call("  decode only", 50, || {
        image::load_from_memory(&photo).unwrap();
    });
    let view_time = time_per_call("  short_descriptor with mask", 50, || {
        short_descriptor(&photo, Some(&mask)).unwrap();
    });
    let mut query_times = Vec::new();
    for (width, height) in [
        (320, 240),
        (640, 480),
        (1600, 1200),
        (2592, 1944),
        (3264, 2448),
    ] {
        let photo = jpeg_with_exif(width, height, 9, 90, None);
        eprintln!("phone photo {width}x{height} q90: {} bytes", photo.len());
        time_per_call("  decode only", 10, || {
            image::load_from_memory(&photo).unwrap();
        });
        query_times.push(time_per_call("  short_descriptor", 10, || {
            short_descriptor(&photo, None).unwrap();
        }));
    }
    let mut generator = SplitMix64::new(2);
    let queries: Vec<Vec<f32>> = (0..2800)
        .map(|_| random_histogram(&mut generator, 112))
        .collect();
    let train: Vec<(usize, Vec<f32>)> = (0..1080)
        .map(|i| (i / 36, random_histogram(&mut generator, 112)))
        .collect();
    time_per_call("product_scores 2,800 x 1,080 on 2 threads", 3, || {
        product_scores(&queries, &train, 30, 2);
    });
    eprintln!(
        "short30-st-sg, descriptors on one core: 1,080 views {:.1} s; 2,800 queries {:.1} s if all \
         3264x2448, {:.1} s if all 1600x1200",
        view_time * 1080.0,
        query_times[4] * 2800.0,
        query_times[2] * 2800.0
    );

    // Real phones' files, where the shared fixtures are beside the checkout.
    let fixtures =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/fixtures/third-party");
    for name in [
        "ianare-exif-samples/jpg/mobile/HMD_Nokia_8.3_5G.jpg",
        "drewnoakes-metadata-extractor-images/jpg/Samsung_SM-J327T1.jpg",
    ] {
        let Ok(bytes) = std::fs::read(fixtures.join(name)) else {
            continue;
        };
        let Ok(picture) = image::load_from_memory(&bytes) else {
            continue;
        };
        eprintln!(
            "{name}: {}x{}, {} bytes",
            picture.width(),
            picture.height(),
            bytes.len()
        );
        time_per_call("  short_descriptor", 5, || {
            short_descriptor(&bytes, None).unwrap();
        });
    }
}

#[cfg(feature = "heif")]
#[test]
fn a_phone_heic_is_described_as_its_decoded_pixels() {
    let heic = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../tests/fixtures/third-party/bigcat88-pillow_heif/tests/images/heif_special/xiaomi.heic"
    ))
    .unwrap();
    let (width, height, pixels) =
        curator_schema::heif::decode_rgb8(&heic, 20_000, 512 * 1024 * 1024).unwrap();
    assert_eq!((width, height), (2592, 1944));
    let lossless = png(&pixels, width, height, ExtendedColorType::Rgb8);
    let from_heic = short_descriptor(&heic, None).unwrap();
    assert_eq!(from_heic, short_descriptor(&lossless, None).unwrap());
    assert!(!from_heic.is_empty() && from_heic.iter().any(|&v| v > 0.0));
    let broken = short_descriptor(b"\0\0\0\x18ftypheic\0\0\0\0mif1heic", None).unwrap_err();
    assert!(
        broken
            .to_string()
            .starts_with("cannot decode the HEIF picture: "),
        "{broken}"
    );
}
