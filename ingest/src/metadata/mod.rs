//! Reading a file's metadata from its headers, without decoding pixels.
//!
//! [`describe`] sniffs the media type from the first bytes (never from the file name), then walks
//! the container's structure with seeks: JPEG marker segments, PNG chunks, RIFF/WebP chunks,
//! ISO-BMFF boxes for HEIF, and the TIFF header of TIFF files. The EXIF block found on the way
//! is handed to kamadak-exif and turned into the few fields curator keeps (see [`exif`]).
//!
//! This module must never panic, hang or allocate without bound on hostile input: every loop is
//! bounded by the file length or an explicit cap, and every length read from the file is checked
//! against the file's length before anything is allocated for it. Problems that were survived
//! become `warnings`; a file that cannot be read as an image gets `error`. Video containers are
//! only recognised here (their metadata is read elsewhere).

mod exif;
mod heif;
mod jpeg;
mod png;
mod sniff;
mod source;
mod tiff;
mod webp;

#[cfg(test)]
mod tests;

use std::io::{Read, Seek};
use std::path::Path;

use curator_schema::MediaMetadata;

use sniff::Format;
use source::Source;

/// Unix seconds as `YYYY-MM-DDTHH:MM:SSZ`.
pub fn format_unix_utc(seconds: i64) -> String {
    let days = seconds.div_euclid(86_400);
    let of_day = seconds.rem_euclid(86_400);
    let (year, month, day) = exif::civil_from_days(days);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        of_day / 3600,
        of_day % 3600 / 60,
        of_day % 60
    )
}

/// `YYYY-MM-DDTHH:MM:SS` local time at `+HH:MM` offset, as UTC `YYYY-MM-DDTHH:MM:SSZ`.
pub fn local_to_utc(local: &str, offset: &str) -> Option<String> {
    let number = |range: std::ops::Range<usize>| local.get(range)?.parse::<i64>().ok();
    let (year, month, day) = (number(0..4)?, number(5..7)?, number(8..10)?);
    let (hour, minute, second) = (number(11..13)?, number(14..16)?, number(17..19)?);
    let sign = match offset.as_bytes().first()? {
        b'+' => 1,
        b'-' => -1,
        _ => return None,
    };
    let offset_minutes = sign
        * (offset.get(1..3)?.parse::<i64>().ok()? * 60 + offset.get(4..6)?.parse::<i64>().ok()?);
    if !(1..=12).contains(&month) || !(1..=31).contains(&day) {
        return None;
    }
    let days = exif::days_from_civil(year, month as u32, day as u32);
    let seconds = days * 86_400 + hour * 3600 + minute * 60 + second - offset_minutes * 60;
    Some(format_unix_utc(seconds))
}

/// The largest metadata block (EXIF, HEIF `meta` box) read into memory. Real EXIF blocks are
/// at most a few hundred KiB; anything larger is hostile or broken and is not worth the memory.
const MAX_METADATA_BLOCK: u64 = 16 * 1024 * 1024;

/// Describes the file behind `reader`, whose total length is `len` bytes.
///
/// Reads headers only. Never panics: unreadable content gives `error`, survivable oddities give
/// `warnings`, and the other fields hold whatever could be read.
pub fn describe<R: Read + Seek>(reader: &mut R, len: u64) -> MediaMetadata {
    let mut meta = MediaMetadata::default();
    if len == 0 {
        meta.error = Some("empty file".to_owned());
        return meta;
    }
    let mut src = Source::new(reader, len);
    let format = match sniff::sniff(&mut src) {
        Ok(format) => format,
        Err(message) => {
            meta.error = Some(message);
            return meta;
        }
    };
    meta.media_type = format.media_type().map(str::to_owned);
    let outcome = match format {
        Format::Jpeg => jpeg::describe(&mut src, &mut meta),
        Format::Png => png::describe(&mut src, &mut meta),
        Format::WebP => webp::describe(&mut src, &mut meta),
        Format::Gif => describe_gif(&mut src, &mut meta),
        Format::Tiff => tiff::describe(&mut src, &mut meta),
        Format::BigTiff => {
            meta.warnings
                .push("BigTIFF metadata is not read (only classic TIFF is supported)".to_owned());
            Ok(())
        }
        Format::Heif { .. } => heif::describe(&mut src, &mut meta),
        // Video metadata (duration, creation time, frames) is read by the video module; here a
        // video is only recognised.
        Format::Video(_) => Ok(()),
        Format::Audio(media_type) => Err(format!(
            "{media_type} is audio, expected an image or a video"
        )),
    };
    if let Err(message) = outcome {
        meta.error = Some(message);
    }
    meta
}

/// Describes the file at `path`; a file that cannot be opened or read gives `error`.
pub fn describe_path(path: &Path) -> MediaMetadata {
    let opened = crate::inspect::open_regular(path).and_then(|file| {
        let len = file.metadata()?.len();
        Ok((file, len))
    });
    match opened {
        Ok((mut file, len)) => describe(&mut file, len),
        Err(e) => MediaMetadata {
            error: Some(format!("cannot read the file: {e}")),
            ..MediaMetadata::default()
        },
    }
}

/// GIF: the logical screen size from the header. GIF is recognised so that `inspect` can name
/// it, but the project stores no GIFs, so its blocks are not walked.
fn describe_gif<R: Read + Seek>(
    src: &mut Source<'_, R>,
    meta: &mut MediaMetadata,
) -> Result<(), String> {
    if src.len() < 10 {
        return Err(format!(
            "truncated GIF: the header needs 10 bytes, the file has {}",
            src.len()
        ));
    }
    let mut header = [0u8; 10];
    src.read_at(0, &mut header)?;
    let width = u16::from_le_bytes([header[6], header[7]]);
    let height = u16::from_le_bytes([header[8], header[9]]);
    set_dimensions(meta, "GIF logical screen", width.into(), height.into())
}

/// Stores a header's pixel size, refusing a zero dimension: no decoder can make an image of it,
/// so reporting it would only pass a wrong value on.
fn set_dimensions(
    meta: &mut MediaMetadata,
    what: &str,
    width: u32,
    height: u32,
) -> Result<(), String> {
    if width == 0 || height == 0 {
        return Err(format!(
            "{what} declares {width}x{height}, expected a width and a height of at least 1"
        ));
    }
    meta.width = Some(width);
    meta.height = Some(height);
    Ok(())
}

/// Formats up to `max` bytes as hex pairs for messages (`ff d8 ff e0`).
fn hex_bytes(bytes: &[u8], max: usize) -> String {
    let shown: Vec<String> = bytes.iter().take(max).map(|b| format!("{b:02x}")).collect();
    let mut text = shown.join(" ");
    if bytes.len() > max {
        text.push_str(" ..");
    }
    text
}

/// Formats a four-character code for messages, escaping bytes that are not printable ASCII.
fn fourcc(code: &[u8]) -> String {
    code.iter()
        .map(|&b| {
            if b.is_ascii_graphic() || b == b' ' {
                char::from(b).to_string()
            } else {
                format!("\\x{b:02x}")
            }
        })
        .collect()
}
