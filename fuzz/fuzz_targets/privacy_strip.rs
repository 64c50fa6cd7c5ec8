//! The privacy strippers (`curator_export::privacy::strip`) on arbitrary bytes, typed by the
//! metadata reader's sniffing as an export types them. Besides never panicking, a file that is
//! released (stripped, or passed as having nothing to remove) must keep the promises of the
//! module:
//!
//! - it still reads: the same media type, size and frame times as before, and no error when
//!   the input read without one (a file the reader rejects is never stored, so never released);
//! - the picture is untouched: when the input decodes, the output decodes to the same pixels,
//!   byte for byte; a video keeps its length, so the media data stays where it was;
//! - nothing the readers find as a position is left in it, and stripping it again removes
//!   nothing more.

#![no_main]

use std::io::Cursor;

use curator_export::privacy::strip;
use curator_ingest::metadata::describe;
use curator_ingest::video::{VideoInfo, read_video};
use curator_schema::MediaMetadata;
use image::{ImageFormat, ImageReader, Limits};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let before = describe(&mut Cursor::new(data), data.len() as u64);
    let Some(media_type) = before.media_type.clone() else {
        return;
    };
    let Ok((stripped, report)) = strip(&media_type, data) else {
        return;
    };
    assert_eq!(stripped.is_some(), !report.removed.is_empty(), "{report:?}");
    let released = stripped.as_deref().unwrap_or(data);
    if let Some(output) = stripped.as_deref() {
        let after = describe(&mut Cursor::new(output), output.len() as u64);
        still_reads(&before, &after);
        if media_type.starts_with("image/") {
            same_pixels(&media_type, data, output);
        } else {
            assert_eq!(output.len(), data.len(), "a video keeps its length");
            same_video(data, output);
        }
        let (again, report) = strip(&media_type, output)
            .unwrap_or_else(|e| panic!("the stripped file cannot be stripped again: {e}"));
        assert!(again.is_none(), "stripping again removed {report:?}");
    }
    no_position(&media_type, released);
});

/// A file the metadata reader rejects is never stored, so never exported: only what it reads
/// without error must read the same once stripped.
fn still_reads(before: &MediaMetadata, after: &MediaMetadata) {
    if before.error.is_some() {
        return;
    }
    assert_eq!(before.media_type, after.media_type);
    assert_eq!(after.error, None, "the stripped file no longer reads");
    assert_eq!((before.width, before.height), (after.width, after.height));
}

/// Decoded pixels, within limits that keep a hostile header from costing the fuzzer its memory.
fn decode(format: ImageFormat, bytes: &[u8]) -> Option<image::DynamicImage> {
    let mut reader = ImageReader::with_format(Cursor::new(bytes), format);
    let mut limits = Limits::default();
    limits.max_image_width = Some(4096);
    limits.max_image_height = Some(4096);
    limits.max_alloc = Some(64 << 20);
    reader.limits(limits);
    reader.decode().ok()
}

fn same_pixels(media_type: &str, input: &[u8], output: &[u8]) {
    let format = match media_type {
        "image/jpeg" => ImageFormat::Jpeg,
        "image/png" => ImageFormat::Png,
        _ => return,
    };
    let Some(original) = decode(format, input) else {
        return;
    };
    let stripped =
        decode(format, output).unwrap_or_else(|| panic!("the stripped file no longer decodes"));
    assert_eq!(original.color(), stripped.color());
    assert_eq!(
        (original.width(), original.height()),
        (stripped.width(), stripped.height())
    );
    assert!(
        original.as_bytes() == stripped.as_bytes(),
        "the pixels changed"
    );
}

fn video(bytes: &[u8]) -> Option<VideoInfo> {
    read_video(&mut Cursor::new(bytes), bytes.len() as u64).ok()
}

fn same_video(input: &[u8], output: &[u8]) {
    let Some(original) = video(input) else {
        return;
    };
    let stripped = video(output).unwrap_or_else(|| panic!("the stripped video no longer reads"));
    assert_eq!(original.codec, stripped.codec);
    assert_eq!(original.timescale, stripped.timescale);
    assert_eq!(original.frames_pts_ticks, stripped.frames_pts_ticks);
    assert_eq!(
        (original.width, original.height),
        (stripped.width, stripped.height)
    );
}

fn no_position(media_type: &str, released: &[u8]) {
    if media_type.starts_with("image/") {
        let meta = describe(&mut Cursor::new(released), released.len() as u64);
        assert_eq!(
            (meta.gps_latitude, meta.gps_longitude, meta.gps_altitude_m),
            (None, None, None),
            "a released file still holds a position"
        );
    } else if let Some(info) = video(released) {
        assert_eq!(
            info.location, None,
            "a released video still holds a location"
        );
    }
}
