//! Pixel-level analysis of one blob (SPEC §2): whether a model view, mask or query still
//! decodes, its pixel size, a perceptual hash of pictures and the statistics of masks.
//!
//! A blob's bytes never change, so its analysis is computed once and cached in the store
//! ([`BlobAnalysis`]); [`analyse_pending`] only decodes blobs without an analysis of
//! [`ANALYSIS_VERSION`]. Bump the version whenever what [`analyse`] computes changes, so that
//! stores re-analyse.

use std::io::Cursor;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicUsize, Ordering};

use image::imageops::{FilterType, resize};
use image::{DynamicImage, ImageError, ImageReader, Limits};
use serde::Serialize;

use curator_schema::{AnalysisKind, BlobAnalysis, MaskStats, Sha256, Store, StoreError};

use super::{box_average, mask_rows, scaled_jpeg};

/// The version of what [`analyse`] computes, stored with each analysis.
/// Version 3: JPEG pictures are hashed from a reduced-scale decode (the hashes and thumbnails
/// move by a little, so stored ones are redone).
pub const ANALYSIS_VERSION: u32 = 3;

/// Largest width or height decoded. SHORT's largest pictures are 4928 × 3264; the default
/// `Limits` of the image crate cap memory but not dimensions, so a header claiming an absurd
/// size would otherwise be trusted up to the allocation cap.
pub(super) const MAX_SIDE: u32 = crate::still::MAX_SIDE;

/// Largest allocation a decoder may make (the image crate's own default, stated explicitly).
pub(super) const MAX_ALLOC: u64 = crate::still::MAX_ALLOC;

/// Largest mask decoded, in pixels. A mask is the size of its view, and SHORT's largest views
/// are 4928 × 3264 (16 megapixels); a mask header claiming far more is refused from its
/// header, before hundreds of megabytes are decoded for it.
const MAX_MASK_PIXELS: u64 = 40_000_000;

/// Analyses saved per transaction: large enough to be quick, small enough that an interrupted
/// run keeps most of its work.
const SAVE_BATCH: usize = 500;

/// Analyses one blob's bytes. Never panics: anything that stops decoding (a truncated or corrupt
/// file, an unknown format, a size beyond the limits) gives `decoded: false` and a reason.
pub fn analyse(sha256: Sha256, bytes: &[u8], kind: AnalysisKind) -> BlobAnalysis {
    let mut out = BlobAnalysis {
        sha256,
        version: ANALYSIS_VERSION,
        kind,
        decoded: false,
        error: None,
        width: None,
        height: None,
        dhash: None,
        thumbnail: None,
        mask: None,
    };
    // Decoders are written for untrusted input, but a panic in one must not take down a
    // validation run over thousands of files.
    let result = catch_unwind(AssertUnwindSafe(|| {
        analyse_pixels(bytes, kind, Decode::Shortcuts)
    }));
    match result {
        Ok(Ok(pixels)) => {
            out.decoded = true;
            out.width = Some(pixels.width);
            out.height = Some(pixels.height);
            out.dhash = pixels.dhash;
            out.thumbnail = pixels.thumbnail;
            out.mask = pixels.mask;
        }
        Ok(Err(error)) => out.error = Some(error.to_string()),
        Err(_) => out.error = Some("the image decoder failed unexpectedly".to_owned()),
    }
    out
}

/// The Hamming distance between two difference hashes: how many of the 64 bits differ.
pub fn hamming(a: u64, b: u64) -> u32 {
    (a ^ b).count_ones()
}

/// Why a blob's pixels cannot be analysed; its text is the analysis's stored `error`.
#[derive(Debug, thiserror::Error)]
enum PixelError {
    #[error("the image cannot be read: {}", lower_first(&.source.to_string()))]
    Read { source: std::io::Error },
    #[error("the file is not a recognised image format")]
    UnknownFormat,
    /// The decoder refused the pixels: beyond the limits, unsupported, truncated or corrupt.
    #[error("{}", decode_reason(.source))]
    Decode { source: ImageError },
    /// A HEIF still that libheif cannot read, or a curator built without libheif.
    #[error("{source}")]
    Still { source: crate::still::StillError },
    #[error("the jpeg is truncated: it has no end-of-image marker")]
    NoEndMarker,
    #[error("the image has no pixels")]
    NoPixels,
    #[error(
        "the mask is {width}×{height} ({} megapixels): a mask is the size of its view, and \
         masks above {} megapixels are not decoded",
        (*.width as u64 * *.height as u64) / 1_000_000,
        MAX_MASK_PIXELS / 1_000_000
    )]
    MaskTooLarge { width: u32, height: u32 },
}

/// What a successful decode yields.
struct Pixels {
    width: u32,
    height: u32,
    dhash: Option<u64>,
    thumbnail: Option<Vec<u8>>,
    mask: Option<MaskStats>,
}

/// Whether [`analyse_pixels`] may take its shortcuts (the reduced-scale JPEG decode), or must
/// decode in full, as tests comparing the two ask.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Decode {
    Shortcuts,
    #[cfg_attr(not(test), allow(dead_code))]
    Full,
}

fn analyse_pixels(bytes: &[u8], kind: AnalysisKind, decode: Decode) -> Result<Pixels, PixelError> {
    // HEIC/HEIF/AVIF (phones' stills) decode through libheif, upright; the image crate has no
    // decoder for them.
    if crate::still::is_heif(bytes) {
        let image =
            crate::still::decode_heif(bytes).map_err(|source| PixelError::Still { source })?;
        let (width, height) = (image.width(), image.height());
        if width == 0 || height == 0 {
            return Err(PixelError::NoPixels);
        }
        return Ok(match kind {
            AnalysisKind::Picture => picture_pixels(width, height, &image),
            AnalysisKind::Mask => Pixels {
                width,
                height,
                dhash: None,
                thumbnail: None,
                mask: Some(mask_stats(&image.into_luma8())),
            },
        });
    }
    let mut reader = ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|source| PixelError::Read { source })?;
    if reader.format().is_none() {
        return Err(PixelError::UnknownFormat);
    }
    let mut limits = Limits::default();
    limits.max_image_width = Some(MAX_SIDE);
    limits.max_image_height = Some(MAX_SIDE);
    limits.max_alloc = Some(MAX_ALLOC);
    reader.limits(limits);
    let is_jpeg = reader.format() == Some(image::ImageFormat::Jpeg);
    if kind == AnalysisKind::Mask {
        // The header alone says the size: a second reader reads it without decoding.
        let header = ImageReader::new(Cursor::new(bytes)).with_guessed_format();
        if let Ok((width, height)) = header
            .map_err(image::ImageError::IoError)
            .and_then(ImageReader::into_dimensions)
            && u64::from(width) * u64::from(height) > MAX_MASK_PIXELS
        {
            return Err(PixelError::MaskTooLarge { width, height });
        }
        // A PNG mask is read row by row, never held whole; the full decode below is for
        // other formats and for the PNGs the row reader leaves to it.
        if reader.format() == Some(image::ImageFormat::Png)
            && let Some((width, height, stats)) = mask_rows::streamed_png_mask(bytes)
            && width > 0
            && height > 0
        {
            return Ok(Pixels {
                width,
                height,
                dhash: None,
                thumbnail: None,
                mask: Some(stats),
            });
        }
    }
    // A JPEG picture is decoded at reduced scale when it can be: the hash and the thumbnail
    // need no more, and the full decode below decides every file the shortcut leaves to it.
    if is_jpeg
        && kind == AnalysisKind::Picture
        && decode == Decode::Shortcuts
        && ends_with_jpeg_eoi(bytes)
        && let Some(scaled) = scaled_jpeg::decode(bytes)
    {
        return Ok(picture_pixels(scaled.width, scaled.height, &scaled.image));
    }
    let image = reader
        .decode()
        .map_err(|source| PixelError::Decode { source })?;
    // The JPEG decoder is lenient: a file cut short decodes, with the missing part filled in.
    // A complete JPEG ends with the end-of-image marker, so its absence means truncation.
    if is_jpeg && !ends_with_jpeg_eoi(bytes) {
        return Err(PixelError::NoEndMarker);
    }
    let (width, height) = (image.width(), image.height());
    if width == 0 || height == 0 {
        return Err(PixelError::NoPixels);
    }
    Ok(match kind {
        AnalysisKind::Picture => picture_pixels(width, height, &image),
        AnalysisKind::Mask => Pixels {
            width,
            height,
            dhash: None,
            thumbnail: None,
            mask: Some(mask_stats(&image.into_luma8())),
        },
    })
}

/// The analysis of a picture `width` × `height` pixels large, from `image`: the picture itself
/// or a reduced-scale decode of it.
fn picture_pixels(width: u32, height: u32, image: &DynamicImage) -> Pixels {
    let grey = shrink_for_hash(image).to_luma8();
    Pixels {
        width,
        height,
        dhash: Some(dhash(&grey)),
        thumbnail: Some(thumbnail(&grey)),
        mask: None,
    }
}

/// Whether an end-of-image marker (FF D9) follows the last start-of-scan marker (FF DA). Neither
/// pair can occur inside entropy-coded data (an FF there is stuffed or a restart marker), and
/// looking after the last scan rather than at the very end keeps files with a trailer appended
/// after the image (some phones add one) from counting as truncated.
fn ends_with_jpeg_eoi(bytes: &[u8]) -> bool {
    let last_scan = bytes
        .windows(2)
        .rposition(|w| w == [0xFF, 0xDA])
        .unwrap_or(0);
    bytes[last_scan..].windows(2).any(|w| w == [0xFF, 0xD9])
}

/// A clear lower-case reason for a decoding failure.
fn decode_reason(error: &ImageError) -> String {
    match error {
        ImageError::Limits(_) => format!(
            "the image is beyond the decoding limits ({MAX_SIDE} pixels a side, {} MiB)",
            MAX_ALLOC / (1024 * 1024)
        ),
        ImageError::Unsupported(e) => {
            format!(
                "the image format is not supported: {}",
                lower_first(&e.to_string())
            )
        }
        ImageError::IoError(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
            "the image is truncated".to_owned()
        }
        other => format!(
            "the pixels do not decode: {}",
            lower_first(&other.to_string())
        ),
    }
}

/// Library messages start with a capital and may end with a period; ours do neither.
fn lower_first(message: &str) -> String {
    let message = message.trim().trim_end_matches('.');
    let mut chars = message.chars();
    match chars.next() {
        Some(first) => first.to_lowercase().chain(chars).collect(),
        None => String::new(),
    }
}

/// Size a picture is box-averaged down to before the hash's own resize.
const HASH_PRESHRINK: (u32, u32) = (9 * 16, 8 * 16);

/// Shrinks a large picture by area averaging before it is made grey: on a 4928 × 3264 view,
/// converting every pixel to grey and resizing it with a wide triangle filter cost more than
/// the decode itself. Grey is a weighted sum of the channels and averaging is linear, so this
/// gives the same hash up to rounding.
fn shrink_for_hash(image: &DynamicImage) -> std::borrow::Cow<'_, DynamicImage> {
    let (w, h) = HASH_PRESHRINK;
    if image.width() <= w * 2 || image.height() <= h * 2 {
        return std::borrow::Cow::Borrowed(image);
    }
    // The common 8-bit layouts go through the row-wise box average; it gives the same pixels
    // as `thumbnail_exact`, which stays for the rest.
    let shrunk = match image {
        DynamicImage::ImageRgb8(rgb) => box_average::shrink(rgb, w, h).map(DynamicImage::from),
        DynamicImage::ImageLuma8(grey) => box_average::shrink(grey, w, h).map(DynamicImage::from),
        DynamicImage::ImageRgba8(rgba) => box_average::shrink(rgba, w, h).map(DynamicImage::from),
        DynamicImage::ImageLumaA8(grey) => box_average::shrink(grey, w, h).map(DynamicImage::from),
        _ => None,
    };
    std::borrow::Cow::Owned(shrunk.unwrap_or_else(|| image.thumbnail_exact(w, h)))
}

/// Side of the grey thumbnail kept to confirm a perceptual match.
pub const THUMBNAIL_SIDE: u32 = 16;

/// The grey picture shrunk to 16 × 16. Two pictures whose hashes are close are only the same
/// picture when these also agree: the hash alone cannot tell the faces of one product on a
/// turntable apart, whose outlines against the same cloth are alike.
fn thumbnail(grey: &image::GrayImage) -> Vec<u8> {
    resize(grey, THUMBNAIL_SIDE, THUMBNAIL_SIDE, FilterType::Triangle).into_raw()
}

/// RMS grey-level difference of two 16 × 16 thumbnails up to which a close hash is confirmed
/// as the same picture. On generated views of 99 × 65 and more, re-encoded and half-size copies
/// differ by at most 2 levels, and different faces of one product by 4.5 or more.
pub const THUMBNAIL_MAX_DIFFERENCE: f64 = 3.0;

/// Whether two analysed blobs are the same picture, and if so how many bits their difference
/// hashes are apart: both decoded, hashes within `threshold` bits, and, when both have a
/// thumbnail, thumbnails within [`THUMBNAIL_MAX_DIFFERENCE`]. Without thumbnails (an older
/// analysis) the hash alone decides. The one rule for the SHORT duplicate checks and for the
/// duplicate check across the sides of an export's folds.
pub fn same_picture(a: &BlobAnalysis, b: &BlobAnalysis, threshold: u32) -> Option<u32> {
    let (Some(hash_a), Some(hash_b)) =
        (a.dhash.filter(|_| a.decoded), b.dhash.filter(|_| b.decoded))
    else {
        return None;
    };
    let distance = hamming(hash_a, hash_b);
    if distance > threshold {
        return None;
    }
    let confirmed = match (a.thumbnail.as_deref(), b.thumbnail.as_deref()) {
        (Some(a), Some(b)) => thumbnail_difference(a, b)
            .is_none_or(|difference| difference <= THUMBNAIL_MAX_DIFFERENCE),
        _ => true,
    };
    confirmed.then_some(distance)
}

/// Root-mean-square difference of two thumbnails, in grey levels (`None` when sizes differ).
/// The square weighs a few strongly different pixels (another face of a packet) above many
/// slightly different ones (the noise of re-encoding or resizing).
pub fn thumbnail_difference(a: &[u8], b: &[u8]) -> Option<f64> {
    (a.len() == b.len() && !a.is_empty()).then(|| {
        let sum: f64 = a
            .iter()
            .zip(b)
            .map(|(x, y)| f64::from(x.abs_diff(*y)).powi(2))
            .sum();
        (sum / a.len() as f64).sqrt()
    })
}

/// The 64-bit difference hash: the grey picture shrunk to 9 × 8, one bit per horizontal pair of
/// neighbours, set when brightness rises to the right. It survives re-encoding and resizing,
/// which is what finding the same picture under two names needs.
fn dhash(grey: &image::GrayImage) -> u64 {
    let small = resize(grey, 9, 8, FilterType::Triangle);
    let mut hash = 0u64;
    for row in 0..8 {
        for col in 0..8 {
            let left = small.get_pixel(col, row).0[0];
            let right = small.get_pixel(col + 1, row).0[0];
            if left < right {
                hash |= 1 << (row * 8 + col);
            }
        }
    }
    hash
}

/// Grey levels, object pixels, bounding box and touched edges of a mask (object = not 0).
fn mask_stats(grey: &image::GrayImage) -> MaskStats {
    let mut tally = MaskTally::new(grey.width());
    let width = usize::try_from(grey.width()).unwrap_or(usize::MAX).max(1);
    for (y, row) in (0u32..).zip(grey.as_raw().chunks_exact(width)) {
        tally.add_row(y, row);
    }
    tally.finish(grey.height())
}

/// The running statistics of a mask fed one row of grey levels at a time, so that a mask read
/// row by row never needs to be held whole.
pub(super) struct MaskTally {
    width: u32,
    seen: [bool; 256],
    object_pixels: u64,
    /// Bounding box of the object so far: left, top, right, bottom (inclusive).
    bbox: Option<(u32, u32, u32, u32)>,
}

impl MaskTally {
    pub(super) fn new(width: u32) -> Self {
        Self {
            width,
            seen: [false; 256],
            object_pixels: 0,
            bbox: None,
        }
    }

    /// Adds row `y` (`width` grey levels).
    pub(super) fn add_row(&mut self, y: u32, row: &[u8]) {
        let mut first = None;
        let mut last = 0;
        for (x, &level) in row.iter().enumerate() {
            self.seen[usize::from(level)] = true;
            if level != 0 {
                self.object_pixels += 1;
                first.get_or_insert(x);
                last = x;
            }
        }
        if let Some(first) = first {
            let (x0, x1) = (first as u32, last as u32);
            self.bbox = Some(match self.bbox {
                None => (x0, y, x1, y),
                Some((bx0, by0, bx1, by1)) => (bx0.min(x0), by0.min(y), bx1.max(x1), by1.max(y)),
            });
        }
    }

    /// The statistics of a mask `height` rows high, once every row was added.
    pub(super) fn finish(self, height: u32) -> MaskStats {
        let levels = (0..=255u8).filter(|&l| self.seen[usize::from(l)]).collect();
        let mut edges = String::new();
        if let Some((x0, y0, x1, y1)) = self.bbox {
            for (letter, touches) in [
                ('t', y0 == 0),
                ('b', y1 == height - 1),
                ('l', x0 == 0),
                ('r', x1 == self.width - 1),
            ] {
                if touches {
                    edges.push(letter);
                }
            }
        }
        MaskStats {
            levels,
            object_pixels: self.object_pixels,
            bbox: self.bbox,
            edges,
        }
    }
}

/// The outcome of [`analyse_pending`].
#[derive(Debug, Clone, Default, Serialize)]
pub struct AnalysisRun {
    /// Blobs analysed in this run (including those that did not decode or could not be read).
    pub analysed: usize,
    /// Blobs whose stored file could not be read, with the reason. They are also saved as
    /// undecoded analyses, so validation reports them.
    pub failed_to_read: Vec<(Sha256, String)>,
    /// Analyses of the current version already in the store before this run. Counted over the
    /// whole analysis table, so a blob no longer used by any asset still counts.
    pub cached: usize,
}

/// Analyses every model view, mask and query still without a current analysis, on `jobs`
/// threads, and saves the results in batches. Each worker holds one decoded image at a time.
pub async fn analyse_pending(store: &Store, jobs: usize) -> Result<AnalysisRun, StoreError> {
    analyse_pending_in(store, jobs, false).await
}

/// As [`analyse_pending`], and also the frames of query videos (the VF queries), whose
/// perceptual hashes a benchmark export compares across its splits.
pub async fn analyse_pending_with_video_frames(
    store: &Store,
    jobs: usize,
) -> Result<AnalysisRun, StoreError> {
    analyse_pending_in(store, jobs, true).await
}

async fn analyse_pending_in(
    store: &Store,
    jobs: usize,
    video_frames: bool,
) -> Result<AnalysisRun, StoreError> {
    let cached = store
        .analyses()
        .await?
        .values()
        .filter(|a| a.version >= ANALYSIS_VERSION)
        .count();
    let pending = store
        .blobs_to_analyse(ANALYSIS_VERSION, video_frames)
        .await?;
    let run = analyse_blobs(store, pending, jobs).await?;
    Ok(AnalysisRun { cached, ..run })
}

/// Analyses the blobs `pending` on `jobs` threads and saves the results in batches (whether
/// they had an analysis or not): the work of [`analyse_pending`], for callers that know which
/// blobs are new.
pub async fn analyse_blobs(
    store: &Store,
    pending: Vec<(Sha256, AnalysisKind)>,
    jobs: usize,
) -> Result<AnalysisRun, StoreError> {
    let mut run = AnalysisRun::default();
    if pending.is_empty() {
        return Ok(run);
    }
    let jobs = jobs.clamp(1, pending.len());
    let blobs = store.blobs().clone();
    // A bounded channel keeps workers from running far ahead of the saving.
    let (tx, mut rx) = tokio::sync::mpsc::channel::<(BlobAnalysis, Option<String>)>(SAVE_BATCH * 2);
    let workers = tokio::task::spawn_blocking(move || {
        let next = AtomicUsize::new(0);
        std::thread::scope(|scope| {
            for _ in 0..jobs {
                let tx = tx.clone();
                let (next, pending, blobs) = (&next, &pending, &blobs);
                scope.spawn(move || {
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(&(sha, kind)) = pending.get(i) else {
                            break;
                        };
                        let path = blobs.path_for(&sha);
                        let message = match std::fs::read(&path) {
                            Ok(bytes) => (analyse(sha, &bytes, kind), None),
                            Err(e) => {
                                let reason = format!("the stored blob cannot be read: {e}");
                                let mut a = analyse(sha, &[], kind);
                                a.error = Some(reason.clone());
                                (a, Some(reason))
                            }
                        };
                        // The receiver is gone only when saving failed; stop then.
                        if tx.blocking_send(message).is_err() {
                            break;
                        }
                    }
                });
            }
        });
    });
    let mut batch = Vec::with_capacity(SAVE_BATCH);
    while let Some((analysis, read_error)) = rx.recv().await {
        if let Some(reason) = read_error {
            tracing::warn!(sha256 = %analysis.sha256.to_hex(), %reason, "blob not analysed");
            run.failed_to_read.push((analysis.sha256, reason));
        }
        batch.push(analysis);
        run.analysed += 1;
        if batch.len() >= SAVE_BATCH {
            store.save_analyses(&batch).await?;
            batch.clear();
        }
    }
    if !batch.is_empty() {
        store.save_analyses(&batch).await?;
    }
    workers.await.map_err(|e| StoreError::Io {
        action: "analysing the blobs of",
        path: store.root().to_path_buf(),
        source: std::io::Error::other(e.to_string()),
    })?;
    Ok(run)
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{GrayImage, ImageFormat, Luma};

    fn sha(bytes: &[u8]) -> Sha256 {
        Sha256::of_bytes(bytes)
    }

    fn picture(bytes: &[u8]) -> BlobAnalysis {
        analyse(sha(bytes), bytes, AnalysisKind::Picture)
    }

    fn mask(bytes: &[u8]) -> BlobAnalysis {
        analyse(sha(bytes), bytes, AnalysisKind::Mask)
    }

    fn png(image: &GrayImage) -> Vec<u8> {
        let mut out = Cursor::new(Vec::new());
        image.write_to(&mut out, ImageFormat::Png).unwrap();
        out.into_inner()
    }

    #[test]
    fn dhash_survives_reencoding_and_resizing_but_not_another_picture() {
        let original = curator_testdata::jpeg_with_exif(640, 480, 7, 90, None);
        let a = picture(&original);
        assert!(a.decoded, "{:?}", a.error);
        assert_eq!((a.width, a.height), (Some(640), Some(480)));

        let decoded = image::load_from_memory(&original).unwrap();
        let half = decoded.resize_exact(320, 240, FilterType::Triangle);
        let mut reencoded = Cursor::new(Vec::new());
        half.write_with_encoder(image::codecs::jpeg::JpegEncoder::new_with_quality(
            &mut reencoded,
            60,
        ))
        .unwrap();
        let b = picture(&reencoded.into_inner());
        assert!(b.decoded, "{:?}", b.error);
        assert_eq!(b.width, Some(320));
        let near = hamming(a.dhash.unwrap(), b.dhash.unwrap());
        assert!(near <= 6, "same picture at distance {near}");

        let other = picture(&curator_testdata::jpeg_with_exif(640, 480, 8, 90, None));
        let far = hamming(a.dhash.unwrap(), other.dhash.unwrap());
        assert!(far > 20, "different pictures at distance {far}");
        assert!(a.mask.is_none());
    }

    #[cfg(feature = "heif")]
    #[test]
    fn a_phone_heic_is_analysed_like_a_jpeg_of_the_same_picture() {
        let folder = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../tests/fixtures/third-party/bigcat88-pillow_heif/tests/images");
        let heic = std::fs::read(folder.join("heif_special/xiaomi.heic")).unwrap();
        let a = picture(&heic);
        assert!(a.decoded, "{:?}", a.error);
        assert_eq!((a.width, a.height), (Some(2592), Some(1944)));
        assert!(a.dhash.is_some() && a.thumbnail.is_some());

        // The same pixels as a JPEG hash alike: the duplicate checks see one picture.
        let pixels = crate::still::decode_heif(&heic).unwrap();
        let mut jpeg = Cursor::new(Vec::new());
        pixels
            .write_with_encoder(image::codecs::jpeg::JpegEncoder::new_with_quality(
                &mut jpeg, 85,
            ))
            .unwrap();
        let b = picture(&jpeg.into_inner());
        assert!(b.decoded, "{:?}", b.error);
        assert!(same_picture(&a, &b, 6).is_some(), "{a:?} against {b:?}");

        for (file, needle) in [
            ("heif_truncated/truncated.heic", "end of file"),
            ("heif_corrupted/corrupted.heic", "No 'meta' box"),
        ] {
            let broken = picture(&std::fs::read(folder.join(file)).unwrap());
            assert!(!broken.decoded);
            let error = broken.error.unwrap();
            assert!(
                error.starts_with("the HEIF does not decode") && error.contains(needle),
                "{file}: {error}"
            );
        }
    }

    #[test]
    fn preshrinking_keeps_the_hash() {
        let bytes = curator_testdata::jpeg_with_exif(1200, 800, 11, 90, None);
        let image = image::load_from_memory(&bytes).unwrap();
        let direct = dhash(&image.to_luma8());
        let shrunk = picture(&bytes).dhash.unwrap();
        assert!(
            hamming(direct, shrunk) <= 2,
            "{direct:016x} vs {shrunk:016x}"
        );
    }

    #[test]
    fn hamming_counts_differing_bits() {
        assert_eq!(hamming(0, 0), 0);
        assert_eq!(hamming(0, u64::MAX), 64);
        assert_eq!(hamming(0b1010, 0b0110), 2);
    }

    #[test]
    fn generated_mask_is_binary_and_inside_the_frame() {
        let a = mask(&curator_testdata::mask_png(200, 150, 3));
        assert!(a.decoded, "{:?}", a.error);
        assert_eq!((a.width, a.height), (Some(200), Some(150)));
        assert!(a.dhash.is_none());
        let m = a.mask.unwrap();
        assert_eq!(m.levels, vec![0, 255]);
        let (x0, y0, x1, y1) = m.bbox.unwrap();
        assert!(x0 > 0 && y0 > 0 && x1 < 199 && y1 < 149, "{:?}", m.bbox);
        assert!(m.object_pixels > 0);
        assert_eq!(m.edges, "");
    }

    #[test]
    fn full_empty_and_grey_masks() {
        let white = mask(&png(&GrayImage::from_pixel(40, 30, Luma([255]))))
            .mask
            .unwrap();
        assert_eq!(white.edges, "tblr");
        assert_eq!(white.bbox, Some((0, 0, 39, 29)));
        assert_eq!(white.object_pixels, 1200);
        assert_eq!(white.levels, vec![255]);

        let black = mask(&png(&GrayImage::new(40, 30))).mask.unwrap();
        assert_eq!(black.object_pixels, 0);
        assert_eq!(black.bbox, None);
        assert_eq!(black.edges, "");
        assert_eq!(black.levels, vec![0]);

        let mut grey = GrayImage::new(40, 30);
        grey.put_pixel(10, 0, Luma([128]));
        grey.put_pixel(39, 12, Luma([255]));
        let grey = mask(&png(&grey)).mask.unwrap();
        assert_eq!(grey.levels, vec![0, 128, 255]);
        assert_eq!(grey.object_pixels, 2);
        assert_eq!(grey.bbox, Some((10, 0, 39, 12)));
        assert_eq!(grey.edges, "tr");
    }

    /// A real PNG whose header is rewritten to claim `width`×`height` (CRC fixed), so the
    /// claim is read from the header without a picture of that size being made.
    fn png_claiming(width: u32, height: u32) -> Vec<u8> {
        let mut bytes = png(&GrayImage::from_pixel(8, 8, Luma([255])));
        // Signature (8), IHDR length (4), "IHDR" (4), width, height, 5 more bytes, CRC.
        bytes[16..20].copy_from_slice(&width.to_be_bytes());
        bytes[20..24].copy_from_slice(&height.to_be_bytes());
        let crc = crc32(&bytes[12..29]);
        bytes[29..33].copy_from_slice(&crc.to_be_bytes());
        bytes
    }

    #[test]
    fn a_mask_claiming_hundreds_of_megapixels_is_refused_from_its_header() {
        let error = mask(&png_claiming(20_000, 20_000)).error.unwrap();
        assert_eq!(
            error,
            "the mask is 20000×20000 (400 megapixels): a mask is the size of its view, and masks \
             above 40 megapixels are not decoded"
        );
        // A view-sized mask is still decoded (and here found to be cut short).
        let error = mask(&png_claiming(4928, 3264)).error.unwrap();
        assert!(!error.contains("megapixels"), "{error}");
    }

    #[test]
    fn colour_mask_is_read_as_grey() {
        let rgb = DynamicImage::ImageLuma8(GrayImage::from_pixel(8, 8, Luma([255]))).to_rgb8();
        let mut out = Cursor::new(Vec::new());
        rgb.write_to(&mut out, ImageFormat::Png).unwrap();
        let m = mask(&out.into_inner()).mask.unwrap();
        assert_eq!(m.levels, vec![255]);
    }

    #[test]
    fn truncated_and_garbage_bytes_do_not_decode() {
        let jpeg = curator_testdata::jpeg_with_exif(320, 240, 1, 90, None);
        let cut = picture(&jpeg[..jpeg.len() / 2]);
        assert!(!cut.decoded);
        let reason = cut.error.unwrap();
        assert!(!reason.is_empty() && !reason.ends_with('.'), "{reason}");
        assert_eq!(reason, reason.to_lowercase());

        let png_bytes = curator_testdata::mask_png(64, 48, 1);
        let cut = mask(&png_bytes[..png_bytes.len() / 2]);
        assert!(!cut.decoded);
        assert!(cut.error.is_some());
        assert!(cut.mask.is_none());

        let garbage = picture(b"this is not an image at all, just some text");
        assert!(!garbage.decoded);
        assert_eq!(
            garbage.error.as_deref(),
            Some("the file is not a recognised image format")
        );
        let empty = picture(&[]);
        assert!(!empty.decoded);
    }

    #[test]
    fn absurd_dimensions_are_refused_without_allocating() {
        // A PNG header claiming 60000 × 60000 pixels, its checksum fixed so that the limit,
        // not the checksum, is what refuses it.
        let a = picture(&png_claiming(60_000, 60_000));
        assert!(!a.decoded);
        let reason = a.error.unwrap();
        assert!(reason.contains("limits"), "{reason}");
    }

    fn crc32(data: &[u8]) -> u32 {
        let mut crc = 0xFFFF_FFFFu32;
        for &byte in data {
            crc ^= u32::from(byte);
            for _ in 0..8 {
                crc = if crc & 1 == 1 {
                    (crc >> 1) ^ 0xEDB8_8320
                } else {
                    crc >> 1
                };
            }
        }
        !crc
    }

    #[test]
    fn streamed_mask_stats_equal_the_full_decode_for_every_png_kind() {
        let mut grey = GrayImage::new(37, 23);
        for (x, y) in [(3, 2), (30, 2), (12, 20), (36, 9)] {
            grey.put_pixel(x, y, Luma([255]));
        }
        grey.put_pixel(20, 11, Luma([90]));
        let dynamic = DynamicImage::ImageLuma8(grey);
        let kinds = [
            dynamic.clone(),
            DynamicImage::ImageLuma16(dynamic.to_luma16()),
            DynamicImage::ImageLumaA8(dynamic.to_luma_alpha8()),
            DynamicImage::ImageRgb8(dynamic.to_rgb8()),
            DynamicImage::ImageRgba16(dynamic.to_rgba16()),
        ];
        for image in kinds {
            let mut bytes = Cursor::new(Vec::new());
            image.write_to(&mut bytes, ImageFormat::Png).unwrap();
            let bytes = bytes.into_inner();
            let (width, height, streamed) = mask_rows::streamed_png_mask(&bytes).unwrap();
            assert_eq!((width, height), (37, 23));
            let full = mask_stats(&image::load_from_memory(&bytes).unwrap().into_luma8());
            assert_eq!(streamed, full, "{:?}", image.color());
            assert_eq!(full.bbox, Some((3, 2, 36, 20)));
        }
        // A 1-bit palette mask, expanded as the full decode expands it.
        let bytes = png_rows(
            64,
            8,
            png::ColorType::Indexed,
            png::BitDepth::One,
            |y, row| {
                row[0] = if y == 3 { 0b0001_0000 } else { 0 };
            },
        );
        let (_, _, streamed) = mask_rows::streamed_png_mask(&bytes).unwrap();
        let full = mask_stats(&image::load_from_memory(&bytes).unwrap().into_luma8());
        assert_eq!(streamed, full);
        assert_eq!(full.bbox, Some((3, 3, 3, 3)));
    }

    /// A PNG written row by row by the png crate; `fill(y, row)` writes row `y`'s raw bytes.
    /// An indexed PNG gets a two-entry palette, black and white.
    fn png_rows(
        width: u32,
        height: u32,
        colour: png::ColorType,
        depth: png::BitDepth,
        mut fill: impl FnMut(u32, &mut [u8]),
    ) -> Vec<u8> {
        let mut out = Vec::new();
        let mut encoder = png::Encoder::new(&mut out, width, height);
        encoder.set_color(colour);
        encoder.set_depth(depth);
        encoder.set_compression(png::Compression::Fast);
        if colour == png::ColorType::Indexed {
            encoder.set_palette(vec![0, 0, 0, 255, 255, 255]);
        }
        let mut writer = encoder.write_header().unwrap();
        let bits = u64::from(width) * u64::from(colour.samples() as u8) * depth as u64;
        let mut row = vec![0u8; usize::try_from(bits.div_ceil(8)).unwrap()];
        {
            let mut stream = writer.stream_writer().unwrap();
            for y in 0..height {
                row.fill(0);
                fill(y, &mut row);
                std::io::Write::write_all(&mut stream, &row).unwrap();
            }
            stream.finish().unwrap();
        }
        writer.finish().unwrap();
        out
    }

    #[test]
    fn a_large_allowed_mask_is_read_row_by_row() {
        // 35 megapixels, under the 40-megapixel cap: an object from (1000, 500) to
        // (6999, 4999) touching the right and bottom edges, one grey pixel at (10, 20).
        let (width, height) = (7000, 5000);
        let bytes = png_rows(
            width,
            height,
            png::ColorType::Grayscale,
            png::BitDepth::Eight,
            |y, row| {
                if y >= 500 {
                    row[1000..].fill(255);
                }
                if y == 20 {
                    row[10] = 128;
                }
            },
        );
        let (w, h, stats) = mask_rows::streamed_png_mask(&bytes).unwrap();
        assert_eq!((w, h), (width, height));
        let a = mask(&bytes);
        assert!(a.decoded, "{:?}", a.error);
        assert_eq!(a.mask.as_ref(), Some(&stats));
        assert_eq!(stats.levels, vec![0, 128, 255]);
        assert_eq!(stats.object_pixels, 6000 * 4500 + 1);
        assert_eq!(stats.bbox, Some((10, 20, 6999, 4999)));
        assert_eq!(stats.edges, "br");
    }

    /// An Adam7-interlaced 8-bit grey PNG, which the png crate's encoder does not write: the
    /// seven passes' rows, each with filter 0, in one stored (uncompressed) deflate block.
    fn interlaced_grey_png(width: u32, height: u32, pixel: impl Fn(u32, u32) -> u8) -> Vec<u8> {
        const PASSES: [(u32, u32, u32, u32); 7] = [
            (0, 0, 8, 8),
            (4, 0, 8, 8),
            (0, 4, 4, 8),
            (2, 0, 4, 4),
            (0, 2, 2, 4),
            (1, 0, 2, 2),
            (0, 1, 1, 2),
        ];
        let mut raw = Vec::new();
        for (x0, y0, dx, dy) in PASSES {
            if x0 >= width || y0 >= height {
                continue;
            }
            for y in (y0..height).step_by(dy as usize) {
                raw.push(0);
                raw.extend((x0..width).step_by(dx as usize).map(|x| pixel(x, y)));
            }
        }
        let len = u16::try_from(raw.len()).unwrap();
        let mut zlib = vec![0x78, 0x01, 0x01];
        zlib.extend(len.to_le_bytes());
        zlib.extend((!len).to_le_bytes());
        zlib.extend(&raw);
        let (mut a, mut b) = (1u32, 0u32);
        for &byte in &raw {
            a = (a + u32::from(byte)) % 65_521;
            b = (b + a) % 65_521;
        }
        zlib.extend(((b << 16) | a).to_be_bytes());
        let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
        let mut header = Vec::new();
        header.extend(width.to_be_bytes());
        header.extend(height.to_be_bytes());
        header.extend([8, 0, 0, 0, 1]);
        for (kind, data) in [(b"IHDR", header), (b"IDAT", zlib), (b"IEND", Vec::new())] {
            out.extend(u32::try_from(data.len()).unwrap().to_be_bytes());
            let start = out.len();
            out.extend(kind);
            out.extend(&data);
            let crc = crc32(&out[start..]);
            out.extend(crc.to_be_bytes());
        }
        out
    }

    #[test]
    fn an_interlaced_mask_goes_through_the_full_decode() {
        let bytes = interlaced_grey_png(16, 16, |x, y| if (x, y) == (7, 5) { 255 } else { 0 });
        let full = image::load_from_memory(&bytes).unwrap().into_luma8();
        assert_eq!(full.get_pixel(7, 5).0, [255]);
        assert!(mask_rows::streamed_png_mask(&bytes).is_none());
        let m = mask(&bytes).mask.unwrap();
        assert_eq!(m.bbox, Some((7, 5, 7, 5)));
        assert_eq!(m.object_pixels, 1);
    }

    /// Every JPEG among the third-party fixtures (real phones' photos and real broken files).
    fn fixture_jpegs() -> Vec<std::path::PathBuf> {
        let root =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/third-party");
        let mut found = Vec::new();
        let mut folders = vec![root];
        while let Some(folder) = folders.pop() {
            for entry in std::fs::read_dir(&folder).unwrap() {
                let path = entry.unwrap().path();
                if path.is_dir() {
                    folders.push(path);
                } else if path.extension().is_some_and(|e| {
                    e.eq_ignore_ascii_case("jpg") || e.eq_ignore_ascii_case("jpeg")
                }) {
                    found.push(path);
                }
            }
        }
        found.sort();
        found
    }

    /// The analysis of a picture through the full decode only, as before the reduced-scale
    /// shortcut.
    fn picture_in_full(bytes: &[u8]) -> BlobAnalysis {
        let mut out = picture(bytes);
        match analyse_pixels(bytes, AnalysisKind::Picture, Decode::Full) {
            Ok(pixels) => {
                out.decoded = true;
                out.error = None;
                (out.width, out.height) = (Some(pixels.width), Some(pixels.height));
                (out.dhash, out.thumbnail) = (pixels.dhash, pixels.thumbnail);
            }
            Err(error) => {
                out.decoded = false;
                out.error = Some(error.to_string());
                (out.width, out.height, out.dhash, out.thumbnail) = (None, None, None, None);
            }
        }
        out
    }

    #[test]
    fn the_reduced_scale_decode_agrees_with_the_full_decode_on_the_fixtures() {
        let files = fixture_jpegs();
        assert!(files.len() >= 50, "{} fixtures", files.len());
        let (mut decoded, mut scaled) = (0, 0);
        for path in &files {
            let bytes = std::fs::read(path).unwrap();
            let fast = picture(&bytes);
            let full = picture_in_full(&bytes);
            let name = path.display();
            assert_eq!(fast.decoded, full.decoded, "{name}: {:?}", full.error);
            assert_eq!(fast.error, full.error, "{name}");
            assert_eq!(
                (fast.width, fast.height),
                (full.width, full.height),
                "{name}"
            );
            if !full.decoded {
                continue;
            }
            decoded += 1;
            if ends_with_jpeg_eoi(&bytes) && scaled_jpeg::decode(&bytes).is_some() {
                scaled += 1;
            }
            // The crash tests are files made to break decoders: both decoders read them, but
            // what their broken blocks become is each decoder's own guess.
            if path.components().any(|c| c.as_os_str() == "crashtest") {
                continue;
            }
            let distance = hamming(fast.dhash.unwrap(), full.dhash.unwrap());
            let difference = thumbnail_difference(
                fast.thumbnail.as_deref().unwrap(),
                full.thumbnail.as_deref().unwrap(),
            )
            .unwrap();
            assert!(
                same_picture(&fast, &full, 6).is_some(),
                "{name}: dhash {distance} bits apart, thumbnails {difference:.2} levels"
            );
        }
        // The shortcut served most real photos; the rest went through the full decode.
        assert!(
            decoded >= 30 && scaled * 4 >= decoded * 3,
            "{scaled} of {decoded}"
        );
    }

    #[test]
    fn a_jpeg_and_a_png_of_one_picture_are_the_same_picture_and_another_is_not() {
        for (w, h) in [(986, 653), (640, 480), (4928, 3264), (320, 240), (99, 65)] {
            let jpeg = curator_testdata::jpeg_with_exif(w, h, 21, 90, None);
            let mut png = Cursor::new(Vec::new());
            image::load_from_memory(&jpeg)
                .unwrap()
                .write_to(&mut png, ImageFormat::Png)
                .unwrap();
            let (a, b) = (picture(&jpeg), picture(&png.into_inner()));
            assert!(a.decoded && b.decoded, "{:?} {:?}", a.error, b.error);
            assert_eq!((a.width, a.height), (Some(w), Some(h)));
            assert_eq!((b.width, b.height), (Some(w), Some(h)));
            assert!(same_picture(&a, &b, 6).is_some(), "{w}×{h}");
            let other = picture(&curator_testdata::jpeg_with_exif(w, h, 22, 90, None));
            assert!(same_picture(&a, &other, 6).is_none(), "{w}×{h}");
        }
    }

    #[test]
    fn a_jpeg_cut_short_is_truncated_whichever_decode_reads_it() {
        let jpeg = curator_testdata::jpeg_with_exif(986, 653, 5, 90, None);
        let cut = picture(&jpeg[..jpeg.len() * 2 / 3]);
        assert!(!cut.decoded);
        assert_eq!(cut, picture_in_full(&jpeg[..jpeg.len() * 2 / 3]));
        // Cut short with an end-of-image marker put back: the full decode, lenient, decides.
        let mut patched = jpeg[..jpeg.len() * 2 / 3].to_vec();
        patched.extend([0xFF, 0xD9]);
        let (fast, full) = (picture(&patched), picture_in_full(&patched));
        assert_eq!(
            (fast.decoded, &fast.error, fast.width, fast.height),
            (full.decoded, &full.error, full.width, full.height)
        );
    }

    #[tokio::test]
    async fn nothing_pending_in_an_empty_store() {
        let dir = tempfile::tempdir().unwrap();
        let (store, _) = Store::init(dir.path()).await.unwrap();
        let run = analyse_pending(&store, 4).await.unwrap();
        assert_eq!(run.analysed, 0);
        assert_eq!(run.cached, 0);
        assert!(run.failed_to_read.is_empty());
    }
}
