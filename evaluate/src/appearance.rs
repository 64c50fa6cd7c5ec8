//! The appearance baselines the tool computes itself and attaches to every release: one for RSM
//! localisation and one for SHORT recognition, both cheap enough to run on a full release on a
//! two-core machine, and both pure functions of the pictures' bytes.
//!
//! **RSM, `hog-grid-chi2`.** A frame's descriptor is a grid of gradient-orientation histograms
//! ([`rsm_descriptor`]); a query frame is matched to the database frame at the smallest χ²
//! distance ([`best_matches`]), whose position is the estimate (SPEC §6).
//!
//! **SHORT, `colour-gradient-chi2`.** A picture's descriptor is a colour histogram followed by
//! a coarse grid of gradient-orientation histograms, each part adding up to 1
//! ([`short_descriptor`]); a model view counts only the pixels its mask marks as the object,
//! a query its centred part. A product's score for a query is minus the smallest χ² distance to
//! any training view of that product ([`product_scores`]).
//!
//! Every parameter is a constant here and is written beside the scores by [`rsm_parameters`]
//! and [`short_parameters`]. The arithmetic is IEEE `f32` with a fixed order of operations, so a
//! descriptor is the same on every machine given the same decoded pixels; decoding itself is the
//! `image` crate's.
//!
//! This module learns nothing from data, so the leave-one-journey-out protocol only asks that a
//! query's database leave its own journey out, which is the caller's choice of `database`.

mod histogram;
#[cfg(test)]
mod tests;

use std::io::Cursor;
use std::ops::Range;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use image::metadata::Orientation;
use image::{DynamicImage, ImageDecoder, ImageFormat, ImageReader, Limits, RgbImage};
use serde_json::json;

/// Why a picture (or a model view's mask) cannot be described.
#[derive(Debug, thiserror::Error)]
pub enum AppearanceError {
    #[error("cannot read the picture: {source}")]
    Read { source: std::io::Error },
    /// Only JPEG, PNG and HEIF are described; `found` names the format recognised, if any.
    #[error("expected a JPEG, PNG or HEIC picture, found {found}")]
    Format { found: String },
    /// A HEIC/HEIF/AVIF picture that libheif cannot decode, or a build without libheif.
    #[error("cannot decode the HEIF picture: {message}")]
    Heif { message: String },
    #[error("cannot decode the picture: {source}")]
    Decode { source: image::ImageError },
    #[error("mask: {source}")]
    Mask { source: Box<AppearanceError> },
    #[error("the mask is empty")]
    EmptyMask,
    #[error(
        "the mask is {}×{} but its image is {}×{}: expected the same shape",
        mask.0,
        mask.1,
        image.0,
        image.1
    )]
    MaskShape {
        mask: (usize, usize),
        image: (usize, usize),
    },
    #[error("the mask marks no pixel as the object")]
    NoObject,
}

use self::histogram::{
    COLOUR_BINS, DARK_VALUE, GREY_EDGES, GREY_SATURATION, GREYS, Grid, HUES, Region, Rgb,
    SATURATION_EDGES, SATURATIONS, colour_histogram, l1_normalise, orientation_histogram,
};

/// The RSM method's name, as written beside its scores.
pub const RSM_METHOD: &str = "hog-grid-chi2";
/// The SHORT method's name, as written beside its scores.
pub const SHORT_METHOD: &str = "colour-gradient-chi2";

/// RSM frames larger than this on their long side are shrunk first (the published frames are
/// 208 × 117 and are used as they are).
const RSM_MAX_SIDE_PX: usize = 256;
/// RSM grid: 4 × 4 cells of 8 orientations, 128 numbers. Four rows keep apart the ceiling, the
/// wall's upper and lower halves and the floor; four columns the near and far sides of a
/// corridor seen along it, or the doors and posters of a wall seen from the side.
const RSM_GRID: Grid = Grid {
    columns: 4,
    rows: 4,
    bins: 8,
};

/// SHORT pictures are shrunk to at most this on their long side: a phone photo's detail is
/// wasted on a descriptor this coarse, and the arithmetic then costs the same for every phone.
const SHORT_MAX_SIDE_PX: usize = 256;
/// SHORT gradient grid: 3 × 3 cells of 8 orientations, 72 numbers; coarse, because a query is
/// framed by hand and a view by its mask.
const SHORT_GRID: Grid = Grid {
    columns: 3,
    rows: 3,
    bins: 8,
};
/// A query's descriptor is taken over the centred rectangle of this fraction of its width and
/// height: volunteers aim at the product, and the outer band is mostly background.
const QUERY_CROP: f64 = 0.8;
/// A mask pixel at or above this level is the object.
const MASK_OBJECT_LEVEL: u8 = 128;
/// A mask whose aspect ratio differs from its image's by more than this is refused.
const MASK_ASPECT_TOLERANCE: f64 = 0.02;
/// Decoding refuses pictures wider or taller than this.
const MAX_DIMENSION_PX: u32 = 20_000;
/// Queries are handed to threads in blocks of this many, and each block is compared with one
/// database descriptor at a time: the block stays in the L1 cache while the database streams
/// through once per block rather than once per query.
const QUERY_BLOCK: usize = 16;

/// Every parameter of the RSM method, to write next to its scores.
pub fn rsm_parameters() -> serde_json::Value {
    json!({
        "method": RSM_METHOD,
        "decode": "image crate (JPEG, PNG); EXIF orientation applied",
        "max_side_px": RSM_MAX_SIDE_PX,
        "shrink": "box mean over k x k blocks, k = ceil(long side / max_side_px), remainder rows and columns dropped",
        "grey": "BT.601 luma: (299 R + 587 G + 114 B) / 1000, rounded to the nearest level",
        "blur": "binomial [1, 2, 1] / 4 along rows then columns, edges replicated",
        "gradient": "central differences at pixels with four neighbours; vote = magnitude",
        "orientation": "unsigned, 0 to 180 degrees",
        "orientation_bins": RSM_GRID.bins,
        "orientation_interpolation": "linear between the two nearest bin centres, (k + 1/2) x 180 / bins degrees",
        "grid_columns": RSM_GRID.columns,
        "grid_rows": RSM_GRID.rows,
        "grid_region": "the whole frame",
        "spatial_interpolation": "bilinear between the four nearest cell centres, clamped to the outer cells",
        "normalisation": "the whole vector sums to 1 (L1)",
        "descriptor_length": RSM_GRID.len(),
        "distance": "chi2: sum over i of (a_i - b_i)^2 / (a_i + b_i), 0 where both are 0",
        "match": "the database frame at the smallest distance, ties to the lowest index",
        "estimate": "the matched database frame's position",
    })
}

/// Every parameter of the SHORT method, to write next to its scores.
pub fn short_parameters() -> serde_json::Value {
    json!({
        "method": SHORT_METHOD,
        "decode": "image crate (JPEG, PNG); EXIF orientation applied to queries, not to model views (their masks label the pixels as stored)",
        "max_side_px": SHORT_MAX_SIDE_PX,
        "shrink": "box mean over k x k blocks, k = ceil(long side / max_side_px), remainder rows and columns dropped",
        "model_view_region": "the bounding box of the mask's object pixels; only object pixels vote",
        "mask": "8-bit, object where level >= 128, read at the centre of each shrunk pixel (scaled when the mask's size differs from the image's)",
        "query_region": format!("the centred {}% of width and height; every pixel votes", QUERY_CROP * 100.0),
        "colour": {
            "space": "HSV from 8-bit RGB: V = max / 255, S = (max - min) / max",
            "black": format!("V < {DARK_VALUE}"),
            "grey": format!("S < {GREY_SATURATION}, {} levels of V split at {:?}", GREYS - 1, GREY_EDGES),
            "hue_bins": HUES,
            "hue_interpolation": "linear between the two nearest of 30-degree bins centred at 15 + 30 k degrees",
            "saturation_bands": SATURATIONS,
            "saturation_edges": SATURATION_EDGES,
            "bins": COLOUR_BINS,
            "normalisation": "sums to 1 (L1)",
        },
        "gradient": {
            "grey": "BT.601 luma: (299 R + 587 G + 114 B) / 1000, rounded to the nearest level",
            "blur": "binomial [1, 2, 1] / 4 along rows then columns, edges replicated",
            "gradient": "central differences at pixels with four neighbours; vote = magnitude",
            "orientation": "unsigned, 0 to 180 degrees",
            "orientation_bins": SHORT_GRID.bins,
            "orientation_interpolation": "linear between the two nearest bin centres",
            "grid_columns": SHORT_GRID.columns,
            "grid_rows": SHORT_GRID.rows,
            "spatial_interpolation": "bilinear between the four nearest cell centres, clamped to the outer cells",
            "normalisation": "sums to 1 (L1)",
        },
        "descriptor": "colour histogram then gradient histograms",
        "descriptor_length": COLOUR_BINS + SHORT_GRID.len(),
        "distance": "chi2: sum over i of (a_i - b_i)^2 / (a_i + b_i), 0 where both are 0",
        "score": "minus the smallest distance to a training view of the product; -inf for a product without one",
    })
}

/// The RSM descriptor of a frame (JPEG or PNG): 4 × 4 cells × 8 orientations, summing to 1.
///
/// The frame is decoded, shrunk if its long side exceeds 256 px, turned grey (BT.601 luma) and
/// blurred with [1, 2, 1] / 4 in both directions. Each pixel's gradient (central differences)
/// votes its magnitude, shared between the two nearest of 8 unsigned orientation bins and the
/// four nearest of the 4 × 4 cells covering the frame. The whole vector is then divided by its
/// sum rather than cell by cell: a featureless cell (a blank stretch of wall, the ceiling)
/// stays small instead of having its noise blown up to the weight of a door frame, and a change
/// of exposure or contrast, which scales every gradient alike, cancels out. A flat frame gives
/// all zeros.
pub fn rsm_descriptor(jpeg_or_png_bytes: &[u8]) -> Result<Vec<f32>, AppearanceError> {
    let picture = decode(jpeg_or_png_bytes, true, RSM_MAX_SIDE_PX)?;
    let plane = picture.luma().blurred();
    let region = Region::whole(plane.width, plane.height);
    let mut descriptor = orientation_histogram(&plane, region, None, RSM_GRID);
    l1_normalise(&mut descriptor);
    Ok(descriptor)
}

/// The SHORT descriptor of a model view (with its mask) or of a query (without): 40 colour bins
/// then 3 × 3 cells × 8 orientations, each part summing to 1.
///
/// The picture is decoded and shrunk to at most 256 px on its long side. For a model view, the
/// region is the bounding box of the mask's object pixels and only those pixels count: the
/// chroma-key cloth would otherwise dominate. For a query, the region is the centred 80 % of
/// the width and the height, and every pixel counts. The colour part is a hue × saturation
/// histogram (12 hues × 3 bands) with four grey bins (black, and three levels of grey) for
/// pixels whose hue is not to be trusted; the gradient part is the histogram of
/// [`rsm_descriptor`] over the region on a 3 × 3 grid. See [`short_parameters`] for every figure.
pub fn short_descriptor(
    image_bytes: &[u8],
    mask_png: Option<&[u8]>,
) -> Result<Vec<f32>, AppearanceError> {
    let (picture, mask) = match mask_png {
        Some(mask_bytes) => {
            let (width, height, pixels) = decode_full(image_bytes)?;
            let mask = decode_mask(mask_bytes, width, height, SHORT_MAX_SIDE_PX)?;
            (
                Rgb::shrunk(width, height, &pixels, SHORT_MAX_SIDE_PX),
                Some(mask),
            )
        }
        None => (decode(image_bytes, true, SHORT_MAX_SIDE_PX)?, None),
    };
    let region = match &mask {
        Some(mask) => Region::bounding(mask, picture.width).ok_or(AppearanceError::NoObject)?,
        None => Region::centred(picture.width, picture.height, QUERY_CROP),
    };
    let mask = mask.as_deref();
    let mut colour = colour_histogram(&picture, region, mask);
    l1_normalise(&mut colour);
    let plane = picture.luma().blurred();
    let mut gradient = orientation_histogram(&plane, region, mask, SHORT_GRID);
    l1_normalise(&mut gradient);
    colour.extend(gradient);
    Ok(colour)
}

/// The χ² distance Σ (aᵢ − bᵢ)² / (aᵢ + bᵢ), with 0/0 taken as 0, for histograms (entries ≥ 0).
///
/// The sum runs in eight lanes over chunks of eight, which the compiler turns into vector
/// instructions, and the lanes are added in a fixed order, so the result is the same on every
/// machine. A zero denominator is replaced by the smallest normal `f32`, which gives exactly 0
/// when both entries are 0 and keeps the loop free of branches.
///
/// # Panics
/// When the two slices differ in length.
pub fn chi2(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len(), "chi2 of descriptors of different lengths");
    chi2_same_length(a, b)
}

fn chi2_same_length(a: &[f32], b: &[f32]) -> f32 {
    let (a_chunks, a_rest) = a.as_chunks::<8>();
    let (b_chunks, b_rest) = b.as_chunks::<8>();
    let mut lanes = [0f32; 8];
    for (x, y) in a_chunks.iter().zip(b_chunks) {
        // The terms of a chunk first, then the lanes: in this shape the compiler keeps the
        // chunk in two full vector registers (written as one loop, it used half of each).
        let mut terms = [0f32; 8];
        for lane in 0..8 {
            terms[lane] = chi2_term(x[lane], y[lane]);
        }
        for lane in 0..8 {
            lanes[lane] += terms[lane];
        }
    }
    let mut total = 0f32;
    for lane in lanes {
        total += lane;
    }
    for (x, y) in a_rest.iter().zip(b_rest) {
        total += chi2_term(*x, *y);
    }
    total
}

#[inline(always)]
fn chi2_term(a: f32, b: f32) -> f32 {
    let difference = a - b;
    let sum = a + b;
    // Written as a comparison and not `max`, whose NaN rules cost extra instructions.
    let denominator = if sum > f32::MIN_POSITIVE {
        sum
    } else {
        f32::MIN_POSITIVE
    };
    difference * difference / denominator
}

/// For each query, the index of the database descriptor at the smallest [`chi2`] distance,
/// ties to the lowest index; `None` only when the database is empty.
///
/// Runs on `jobs` threads (0: as many as the machine has); the result does not depend on it.
///
/// # Panics
/// When the descriptors are not all of one length.
pub fn best_matches<Q, D>(queries: &[Q], database: &[D], jobs: usize) -> Vec<Option<usize>>
where
    Q: AsRef<[f32]> + Sync,
    D: AsRef<[f32]> + Sync,
{
    let Some(first) = database.first() else {
        return vec![None; queries.len()];
    };
    let length = first.as_ref().len();
    check_lengths(length, queries.iter().map(AsRef::as_ref));
    check_lengths(length, database.iter().map(AsRef::as_ref));
    in_parallel(queries.len(), jobs, |range| {
        let block = &queries[range];
        // (distance, index) of the best so far; a NaN distance never wins, and index 0 stands
        // when nothing is finite.
        let mut best = vec![(f32::INFINITY, 0usize); block.len()];
        for (index, item) in database.iter().enumerate() {
            for (query, slot) in block.iter().zip(&mut best) {
                let distance = chi2_same_length(query.as_ref(), item.as_ref());
                if distance < slot.0 {
                    *slot = (distance, index);
                }
            }
        }
        best.into_iter().map(|(_, index)| Some(index)).collect()
    })
}

/// `scores[q][p]` for each query `q` and each product index `p` below `products`: minus the
/// smallest [`chi2`] distance from the query to a training descriptor of product `p`, or −∞
/// when the product has no training descriptor.
///
/// Runs on `jobs` threads (0: as many as the machine has); the result does not depend on it.
///
/// # Panics
/// When a training item names a product index of `products` or more, or when the descriptors
/// are not all of one length.
pub fn product_scores(
    queries: &[Vec<f32>],
    train: &[(usize, Vec<f32>)],
    products: usize,
    jobs: usize,
) -> Vec<Vec<f64>> {
    for (item, (product, _)) in train.iter().enumerate() {
        assert!(
            *product < products,
            "training item {item} names product index {product}, but there are {products} products"
        );
    }
    if let Some((_, first)) = train.first() {
        check_lengths(
            first.len(),
            queries
                .iter()
                .chain(train.iter().map(|(_, d)| d))
                .map(Vec::as_slice),
        );
    }
    in_parallel(queries.len(), jobs, |range| {
        queries[range]
            .iter()
            .map(|query| {
                let mut nearest = vec![f32::INFINITY; products];
                for (product, item) in train {
                    let distance = chi2_same_length(query, item);
                    if distance < nearest[*product] {
                        nearest[*product] = distance;
                    }
                }
                nearest
                    .into_iter()
                    .map(|distance| -f64::from(distance))
                    .collect()
            })
            .collect()
    })
}

fn check_lengths<'a>(length: usize, descriptors: impl Iterator<Item = &'a [f32]>) {
    for descriptor in descriptors {
        assert_eq!(descriptor.len(), length, "descriptors of different lengths");
    }
}

/// Runs `work` over blocks of [`QUERY_BLOCK`] of `0..count` on `jobs` threads (0: all cores),
/// each thread taking the next block as it finishes one, and returns the results in order.
fn in_parallel<T: Send>(
    count: usize,
    jobs: usize,
    work: impl Fn(Range<usize>) -> Vec<T> + Sync,
) -> Vec<T> {
    let blocks = count.div_ceil(QUERY_BLOCK);
    let jobs = if jobs == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        jobs
    };
    let threads = jobs.min(blocks).max(1);
    let block_range = |block: usize| block * QUERY_BLOCK..((block + 1) * QUERY_BLOCK).min(count);
    if threads == 1 {
        return (0..blocks)
            .flat_map(|block| work(block_range(block)))
            .collect();
    }
    let next = AtomicUsize::new(0);
    let done: Mutex<Vec<(usize, Vec<T>)>> = Mutex::new(Vec::with_capacity(blocks));
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| {
                let mut mine = Vec::new();
                loop {
                    let block = next.fetch_add(1, Ordering::Relaxed);
                    if block >= blocks {
                        break;
                    }
                    mine.push((block, work(block_range(block))));
                }
                done.lock()
                    .unwrap_or_else(|poisoned| poisoned.into_inner())
                    .extend(mine);
            });
        }
    });
    let mut done = done
        .into_inner()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    done.sort_unstable_by_key(|(block, _)| *block);
    done.into_iter().flat_map(|(_, results)| results).collect()
}

/// Decodes a JPEG or PNG to 8-bit RGB at full size, as stored: `(width, height, pixels)`.
fn decode_full(bytes: &[u8]) -> Result<(usize, usize, Vec<u8>), AppearanceError> {
    let (image, _) = decode_image(bytes)?;
    Ok(rgb8(image))
}

/// The pixels as 8-bit RGB: `(width, height, pixels)`. Grey pictures are spread to three
/// channels here, because the `image` crate's general conversion is several times slower.
fn rgb8(image: DynamicImage) -> (usize, usize, Vec<u8>) {
    let (width, height) = (image.width() as usize, image.height() as usize);
    let pixels = match image {
        DynamicImage::ImageRgb8(buffer) => buffer.into_raw(),
        DynamicImage::ImageLuma8(buffer) => buffer
            .as_raw()
            .iter()
            .flat_map(|level| [*level; 3])
            .collect(),
        other => other.into_rgb8().into_raw(),
    };
    (width, height, pixels)
}

/// Decodes a JPEG or PNG, shrinks it to at most `max_side` px on its long side and, with
/// `orient`, turns it upright as its EXIF orientation says (after shrinking, which is cheaper).
fn decode(bytes: &[u8], orient: bool, max_side: usize) -> Result<Rgb, AppearanceError> {
    let (image, orientation) = decode_image(bytes)?;
    let (width, height, pixels) = rgb8(image);
    let small = Rgb::shrunk(width, height, &pixels, max_side);
    if !orient || orientation == Orientation::NoTransforms {
        return Ok(small);
    }
    let buffer = RgbImage::from_raw(small.width as u32, small.height as u32, small.pixels)
        .expect("the shrunk buffer has the size it says");
    let mut turned = DynamicImage::ImageRgb8(buffer);
    turned.apply_orientation(orientation);
    let (width, height) = (turned.width() as usize, turned.height() as usize);
    Ok(Rgb {
        width,
        height,
        pixels: turned.into_rgb8().into_raw(),
    })
}

/// Decodes a JPEG, PNG or HEIF (nothing else, and nothing over 20,000 px on a side), with its
/// EXIF orientation (none when it has no readable one; none for HEIF, which libheif decodes
/// upright).
fn decode_image(bytes: &[u8]) -> Result<(DynamicImage, Orientation), AppearanceError> {
    if curator_schema::heif::is_heif(bytes) {
        return Ok((decode_heif(bytes)?, Orientation::NoTransforms));
    }
    let mut reader = ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|source| AppearanceError::Read { source })?;
    match reader.format() {
        Some(ImageFormat::Jpeg | ImageFormat::Png) => {}
        Some(other) => {
            return Err(AppearanceError::Format {
                found: format!("{other:?}"),
            });
        }
        None => {
            return Err(AppearanceError::Format {
                found: "an unknown format".to_owned(),
            });
        }
    }
    let mut limits = Limits::default();
    limits.max_image_width = Some(MAX_DIMENSION_PX);
    limits.max_image_height = Some(MAX_DIMENSION_PX);
    reader.limits(limits);
    let mut decoder = reader
        .into_decoder()
        .map_err(|source| AppearanceError::Decode { source })?;
    let orientation = decoder.orientation().unwrap_or(Orientation::NoTransforms);
    let image =
        DynamicImage::from_decoder(decoder).map_err(|source| AppearanceError::Decode { source })?;
    Ok((image, orientation))
}

/// A HEIF still's primary image through the system libheif (`curator_schema::heif`).
#[cfg(feature = "heif")]
fn decode_heif(bytes: &[u8]) -> Result<DynamicImage, AppearanceError> {
    use curator_schema::heif::{HeifDecodeError, decode_rgb8};
    let max_side = MAX_DIMENSION_PX;
    let (width, height, pixels) =
        decode_rgb8(bytes, max_side, 512 * 1024 * 1024).map_err(|e| AppearanceError::Heif {
            message: match e {
                HeifDecodeError::TooLarge { width, height } => {
                    format!("{width}×{height} is beyond {max_side} pixels a side")
                }
                HeifDecodeError::Decode(message) => message,
            },
        })?;
    RgbImage::from_raw(width, height, pixels)
        .map(DynamicImage::ImageRgb8)
        .ok_or_else(|| AppearanceError::Heif {
            message: "libheif gave fewer pixels than its size".to_owned(),
        })
}

#[cfg(not(feature = "heif"))]
fn decode_heif(_bytes: &[u8]) -> Result<DynamicImage, AppearanceError> {
    Err(AppearanceError::Heif {
        message: curator_schema::media::HEIF_NOT_BUILT.to_owned(),
    })
}

/// Decodes a mask for an image of `width` × `height` and reads it at the centre of each pixel
/// of the image shrunk for `max_side`: `true` for the object.
fn decode_mask(
    bytes: &[u8],
    width: usize,
    height: usize,
    max_side: usize,
) -> Result<Vec<bool>, AppearanceError> {
    let mask = decode_image(bytes)
        .map_err(|error| AppearanceError::Mask {
            source: Box::new(error),
        })?
        .0
        .into_luma8();
    let (mask_width, mask_height) = (mask.width() as usize, mask.height() as usize);
    if mask_width == 0 || mask_height == 0 {
        return Err(AppearanceError::EmptyMask);
    }
    let aspect = |w: usize, h: usize| w as f64 / h as f64;
    if (aspect(mask_width, mask_height) / aspect(width, height) - 1.0).abs() > MASK_ASPECT_TOLERANCE
    {
        return Err(AppearanceError::MaskShape {
            mask: (mask_width, mask_height),
            image: (width, height),
        });
    }
    let factor = histogram::factor(width, height, max_side);
    let (small_width, small_height) = (width / factor, height / factor);
    let pixels = mask.as_raw();
    let mut inside = Vec::with_capacity(small_width * small_height);
    for y in 0..small_height {
        // The centre of the block, in the image's pixels, then in the mask's.
        let my = ((y * factor) as f64 + 0.5 * factor as f64) * mask_height as f64 / height as f64;
        let my = (my as usize).min(mask_height - 1);
        for x in 0..small_width {
            let mx = ((x * factor) as f64 + 0.5 * factor as f64) * mask_width as f64 / width as f64;
            let mx = (mx as usize).min(mask_width - 1);
            inside.push(pixels[my * mask_width + mx] >= MASK_OBJECT_LEVEL);
        }
    }
    Ok(inside)
}
