//! JPEG: the marker segments up to the first scan, and a truncation check without decoding.
//!
//! The walk follows each segment's length to the next marker, skipping fill bytes (`FF FF`)
//! and standalone markers. Stray bytes where a marker should be are skipped up to the next
//! `FF`, as libjpeg and exiftool do, because some writers get one APP segment's length wrong by
//! a few bytes and the rest of the file is fine. A length below 2 or past the end of the file
//! ends the walk.
//!
//! A file whose scan was cut off still has intact headers, so the size alone says nothing. Two
//! cheap checks stand in for decoding. The primary picture must end with its own end-of-image
//! marker (`FF D9`), found by walking its scans as a decoder does (`curator_schema::jpeg`, the
//! rule the privacy stripper uses too): phones append second pictures after it, so an EOI
//! further on proves nothing, and a marker that cannot continue the picture (the SOI of an
//! appended picture, say) means it was cut short. And its scan data must be long enough for the
//! declared size: Huffman coding spends at least one bit per 8x8 block, so a 186-byte file
//! cannot hold 65535x65535 pixels.

use std::io::{Read, Seek};

use curator_schema::MediaMetadata;
use curator_schema::jpeg::{PrimaryEnd, ScanWalk};

use super::source::Source;
use super::{MAX_METADATA_BLOCK, exif};

/// More segments than any real header has (a few dozen, or some hundreds of ICC chunks); a walk
/// that gets here is lost in garbage.
const MAX_SEGMENTS: u32 = 100_000;

/// The start of a TIFF header, which begins a new EXIF block rather than continuing one.
fn is_tiff_header(data: &[u8]) -> bool {
    data.starts_with(b"MM\0*") || data.starts_with(b"II*\0")
}

/// The frame header (SOFn): the image's size and its components' sampling factors.
#[derive(Debug)]
struct Frame {
    marker: u8,
    width: u16,
    height: u16,
    /// (horizontal, vertical) sampling factor of each component.
    sampling: Vec<(u8, u8)>,
}

/// Why the marker walk ended.
#[derive(Debug)]
enum Stop {
    /// The first scan's header (SOS) starts at this byte; its data follows the segment.
    Scan {
        at: u64,
        data_start: u64,
    },
    Eoi(u64),
    EndOfFile,
    PastEnd {
        marker: u8,
        at: u64,
        declared: u64,
        remaining: u64,
    },
    BadLength {
        marker: u8,
        at: u64,
        length: u64,
    },
    TooManySegments(u64),
}

/// EXIF data gathered from APP1 segments.
#[derive(Debug, Default)]
struct ExifSegments {
    data: Option<Vec<u8>>,
    /// Whether the segment just read was the EXIF block, so that the next one may continue it.
    open: bool,
    continuations: u32,
    ignored: u32,
    oversized: bool,
}

/// Stray bytes skipped between segments.
#[derive(Debug, Default)]
struct Junk {
    places: u32,
    bytes: u64,
    first_at: u64,
}

impl Junk {
    fn record(&mut self, at: u64, bytes: u64) {
        if self.places == 0 {
            self.first_at = at;
        }
        self.places += 1;
        self.bytes += bytes;
    }
}

pub(super) fn describe<R: Read + Seek>(
    src: &mut Source<'_, R>,
    meta: &mut MediaMetadata,
) -> Result<(), String> {
    let Walk {
        stop,
        frame,
        exif_segments,
        junk,
    } = walk(src, meta)?;

    if let Some(frame) = &frame
        && frame.width != 0
        && frame.height != 0
    {
        meta.width = Some(frame.width.into());
        meta.height = Some(frame.height.into());
    }
    if junk.places > 0 {
        meta.warnings.push(format!(
            "skipped {} stray bytes between JPEG segments in {} place(s), first at byte {} (a segment length is probably wrong)",
            junk.bytes, junk.places, junk.first_at
        ));
    }
    apply_exif(exif_segments, meta);

    let (scan_at, data_start) = match stop {
        Stop::Scan { at, data_start } => (at, data_start),
        Stop::Eoi(at) => {
            return Err(format!(
                "truncated JPEG: end-of-image marker at byte {at} before any scan (SOS), the file has headers but no image data"
            ));
        }
        Stop::EndOfFile => {
            return Err(format!(
                "truncated JPEG: the file ends at byte {} before any scan (SOS)",
                src.len()
            ));
        }
        Stop::PastEnd {
            marker,
            at,
            declared,
            remaining,
        } => {
            return Err(format!(
                "truncated JPEG: {} segment at byte {at} declares {declared} bytes but only {remaining} remain",
                marker_name(marker)
            ));
        }
        Stop::BadLength { marker, at, length } => {
            meta.warnings.push(format!(
                "{} segment at byte {at} has length {length}, expected at least 2; stopped reading segments",
                marker_name(marker)
            ));
            return Err(format!(
                "truncated JPEG: no scan (SOS) found before the unreadable segment at byte {at}"
            ));
        }
        Stop::TooManySegments(at) => {
            meta.warnings.push(format!(
                "more than {MAX_SEGMENTS} JPEG segments before byte {at}; stopped reading segments"
            ));
            return Err(format!(
                "truncated JPEG: no scan (SOS) found before byte {at}"
            ));
        }
    };
    let Some(frame) = frame else {
        return Err(format!(
            "not a valid JPEG: the scan (SOS) at byte {scan_at} comes before any frame header (SOFn)"
        ));
    };
    if frame.width == 0 || frame.height == 0 {
        // Height 0 is legal in theory (a DNL marker gives it after the first scan), but no
        // common decoder supports it, and width 0 never is.
        return Err(format!(
            "JPEG frame header ({}) declares {}x{}, expected a width and a height of at least 1",
            marker_name(frame.marker),
            frame.width,
            frame.height
        ));
    }
    let (eoi_at, scan_bytes) = match primary_end(src, data_start)? {
        PrimaryEnd::Eoi { at, scan_bytes } => (at, scan_bytes),
        PrimaryEnd::EndOfFile => {
            return Err(format!(
                "truncated JPEG: no end-of-image marker (FF D9) after the scan that starts at byte {scan_at}"
            ));
        }
        PrimaryEnd::Interrupted { marker: 0xD8, at } => {
            return Err(format!(
                "truncated JPEG: the scan data that starts at byte {data_start} is cut short by a start-of-image marker (SOI) at byte {at}, where another picture begins"
            ));
        }
        PrimaryEnd::Interrupted { marker, at } => {
            return Err(format!(
                "truncated JPEG: the scan data that starts at byte {data_start} is cut short by {} at byte {at}, a marker that cannot follow scan data",
                marker_name(marker)
            ));
        }
        PrimaryEnd::BadLength { marker, at, length } => {
            return Err(format!(
                "truncated JPEG: {} segment at byte {at} after the scan that starts at byte {scan_at} has length {length}, expected at least 2",
                marker_name(marker)
            ));
        }
    };
    if let Some(minimum) = minimum_scan_bytes(&frame)
        && scan_bytes < minimum
    {
        // What follows the picture's end (a second picture, a trailer) cannot make up for it.
        let after = src.len() - (eoi_at + 2);
        let trailer = if after > 0 {
            format!(", followed by {after} bytes that are not part of the picture")
        } else {
            String::new()
        };
        return Err(format!(
            "truncated JPEG: a {}x{} image needs at least {minimum} bytes of scan data, found {scan_bytes} between byte {data_start} and the end-of-image marker at byte {eoi_at}{trailer}",
            frame.width, frame.height
        ));
    }
    Ok(())
}

/// What the marker walk found.
#[derive(Debug)]
struct Walk {
    stop: Stop,
    frame: Option<Frame>,
    exif_segments: ExifSegments,
    junk: Junk,
}

/// Follows the marker segments from the start of the file to the first scan (or to where they
/// cannot be followed any more).
fn walk<R: Read + Seek>(src: &mut Source<'_, R>, meta: &mut MediaMetadata) -> Result<Walk, String> {
    let mut pos: u64 = 2;
    let mut frame: Option<Frame> = None;
    let mut exif_segments = ExifSegments::default();
    let mut junk = Junk::default();
    let mut segments = 0u32;
    let stop = loop {
        segments += 1;
        if segments > MAX_SEGMENTS {
            break Stop::TooManySegments(pos);
        }
        let Some(byte) = src.byte_at(pos)? else {
            break Stop::EndOfFile;
        };
        if byte != 0xFF {
            let start = pos;
            while let Some(b) = src.byte_at(pos + 1)? {
                pos += 1;
                if b == 0xFF {
                    break;
                }
            }
            if src.byte_at(pos)? != Some(0xFF) {
                pos = src.len();
            }
            junk.record(start, pos - start);
            continue;
        }
        // Any number of FF fill bytes may precede the marker code.
        let mut code_at = pos + 1;
        let code = loop {
            match src.byte_at(code_at)? {
                Some(0xFF) => code_at += 1,
                other => break other,
            }
        };
        let Some(code) = code else {
            break Stop::EndOfFile;
        };
        let marker_at = code_at - 1;
        // Whatever the previous segment was, this marker ends a run of EXIF segments.
        let exif_was_open = std::mem::take(&mut exif_segments.open);
        match code {
            // FF 00 is stuffing inside scan data, meaningless here: more junk.
            0x00 => {
                junk.record(pos, code_at + 1 - pos);
                pos = code_at + 1;
                continue;
            }
            0x01 | 0xD0..=0xD7 => {
                pos = code_at + 1;
                continue;
            }
            0xD8 => {
                meta.warnings.push(format!(
                    "unexpected second start-of-image marker at byte {marker_at}"
                ));
                pos = code_at + 1;
                continue;
            }
            0xD9 => break Stop::Eoi(marker_at),
            _ => {}
        }
        let length_at = code_at + 1;
        let remaining = src.len().saturating_sub(length_at);
        if remaining < 2 {
            break Stop::PastEnd {
                marker: code,
                at: marker_at,
                declared: 2,
                remaining,
            };
        }
        let mut length_bytes = [0u8; 2];
        src.read_at(length_at, &mut length_bytes)?;
        let length = u64::from(u16::from_be_bytes(length_bytes));
        if length < 2 {
            break Stop::BadLength {
                marker: code,
                at: marker_at,
                length,
            };
        }
        if length > remaining {
            break Stop::PastEnd {
                marker: code,
                at: marker_at,
                declared: length,
                remaining,
            };
        }
        let content_at = length_at + 2;
        let content_len = length - 2;
        let end = length_at + length;
        if code == 0xE1 {
            read_app1(
                src,
                content_at,
                content_len,
                exif_was_open,
                &mut exif_segments,
            )?;
        } else if is_sof(code) {
            if frame.is_some() {
                meta.warnings.push(format!(
                    "second frame header ({}) at byte {marker_at} ignored",
                    marker_name(code)
                ));
            } else {
                frame = Some(read_frame(
                    src,
                    code,
                    marker_at,
                    content_at,
                    content_len,
                    meta,
                )?);
            }
        } else if code == 0xDA {
            break Stop::Scan {
                at: marker_at,
                data_start: end,
            };
        }
        pos = end;
    };
    Ok(Walk {
        stop,
        frame,
        exif_segments,
        junk,
    })
}

/// Collects an APP1 segment if it carries EXIF. A segment right after the EXIF one that also
/// says `Exif\0` but does not start a new TIFF header continues the block (some writers split
/// EXIF larger than 64 KiB that way); exiftool joins such segments, and so do we. A second
/// complete EXIF block is ignored: the first one describes the image, as every reader assumes.
fn read_app1<R: Read + Seek>(
    src: &mut Source<'_, R>,
    content_at: u64,
    content_len: u64,
    exif_was_open: bool,
    segments: &mut ExifSegments,
) -> Result<(), String> {
    if content_len < 6 {
        return Ok(());
    }
    let mut header = [0u8; 6];
    src.read_at(content_at, &mut header)?;
    // exiftool accepts any byte after "Exif\0"; a few writers put FF there.
    if &header[..5] != b"Exif\0" {
        return Ok(());
    }
    let data = src.read_vec(content_at + 6, content_len - 6, u64::from(u16::MAX))?;
    match &mut segments.data {
        None => {
            segments.data = Some(data);
            segments.open = true;
        }
        Some(existing) if exif_was_open && !is_tiff_header(&data) => {
            if (existing.len() + data.len()) as u64 > MAX_METADATA_BLOCK {
                segments.oversized = true;
            } else {
                existing.extend_from_slice(&data);
                segments.continuations += 1;
                segments.open = true;
            }
        }
        Some(_) => segments.ignored += 1,
    }
    Ok(())
}

fn apply_exif(segments: ExifSegments, meta: &mut MediaMetadata) {
    if segments.continuations > 0 {
        meta.warnings.push(format!(
            "exif block is split over {} APP1 segments, joined them as exiftool does",
            segments.continuations + 1
        ));
    }
    if segments.oversized {
        meta.warnings.push(format!(
            "exif block continues past {MAX_METADATA_BLOCK} bytes; read only the first part"
        ));
    }
    if segments.ignored > 0 {
        meta.warnings.push(format!(
            "found {} more APP1 Exif segment(s) after the first exif block; ignored them",
            segments.ignored
        ));
    }
    if let Some(data) = segments.data {
        exif::apply(data, meta);
    }
}

fn read_frame<R: Read + Seek>(
    src: &mut Source<'_, R>,
    marker: u8,
    marker_at: u64,
    content_at: u64,
    content_len: u64,
    meta: &mut MediaMetadata,
) -> Result<Frame, String> {
    // Precision, height, width and the component count come first: 6 bytes.
    if content_len < 6 {
        meta.warnings.push(format!(
            "frame header ({}) at byte {marker_at} has {content_len} bytes, expected at least 6",
            marker_name(marker)
        ));
        return Ok(Frame {
            marker,
            width: 0,
            height: 0,
            sampling: Vec::new(),
        });
    }
    let content = src.read_vec(content_at, content_len, u64::from(u16::MAX))?;
    let height = u16::from_be_bytes([content[1], content[2]]);
    let width = u16::from_be_bytes([content[3], content[4]]);
    let declared = usize::from(content[5]);
    let present = (content.len() - 6) / 3;
    if declared != present {
        meta.warnings.push(format!(
            "frame header ({}) at byte {marker_at} declares {declared} components but holds {present}",
            marker_name(marker)
        ));
    }
    let sampling = content[6..]
        .chunks_exact(3)
        .take(declared)
        .map(|c| (c[1] >> 4, c[1] & 0x0F))
        .collect();
    Ok(Frame {
        marker,
        width,
        height,
        sampling,
    })
}

/// The least scan data a Huffman-coded frame of this size can have: one bit per 8x8 block of
/// every component (the shortest DC code) for DCT frames, one bit per sample for lossless ones.
/// Arithmetic-coded and hierarchical frames can be smaller than that, so they are not checked.
fn minimum_scan_bytes(frame: &Frame) -> Option<u64> {
    let lossless = match frame.marker {
        0xC0..=0xC2 => false,
        0xC3 => true,
        _ => return None,
    };
    let default = [(1, 1)];
    let sampling: &[(u8, u8)] = if frame.sampling.is_empty() {
        &default
    } else {
        &frame.sampling
    };
    let factor = |f: u8| u64::from(f.clamp(1, 4));
    let h_max = sampling.iter().map(|&(h, _)| factor(h)).max().unwrap_or(1);
    let v_max = sampling.iter().map(|&(_, v)| factor(v)).max().unwrap_or(1);
    let (width, height) = (u64::from(frame.width), u64::from(frame.height));
    let units: u64 = sampling
        .iter()
        .map(|&(h, v)| {
            let component_width = (width * factor(h)).div_ceil(h_max);
            let component_height = (height * factor(v)).div_ceil(v_max);
            if lossless {
                component_width * component_height
            } else {
                component_width.div_ceil(8) * component_height.div_ceil(8)
            }
        })
        .sum();
    Some(units.div_ceil(8))
}

/// How the primary picture ends, its first scan's data starting at `data_start`: the scans are
/// walked in pieces the size of a large read, so that the file is read once and not kept.
fn primary_end<R: Read + Seek>(
    src: &mut Source<'_, R>,
    data_start: u64,
) -> Result<PrimaryEnd, String> {
    let mut walk = ScanWalk::new(data_start);
    let mut piece = vec![0u8; 256 * 1024];
    loop {
        let at = walk.position();
        if at >= src.len() {
            return Ok(PrimaryEnd::EndOfFile);
        }
        let count = (src.len() - at).min(piece.len() as u64) as usize;
        src.read_at(at, &mut piece[..count])?;
        if let Some(end) = walk.feed(&piece[..count]) {
            return Ok(end);
        }
    }
}

fn is_sof(code: u8) -> bool {
    matches!(code, 0xC0..=0xCF) && !matches!(code, 0xC4 | 0xC8 | 0xCC)
}

fn marker_name(code: u8) -> String {
    match code {
        0xC4 => "DHT".to_owned(),
        0xC8 => "JPG".to_owned(),
        0xCC => "DAC".to_owned(),
        0xC0..=0xCF => format!("SOF{}", code - 0xC0),
        0xD0..=0xD7 => format!("RST{}", code - 0xD0),
        0xD8 => "SOI".to_owned(),
        0xD9 => "EOI".to_owned(),
        0xDA => "SOS".to_owned(),
        0xDB => "DQT".to_owned(),
        0xDC => "DNL".to_owned(),
        0xDD => "DRI".to_owned(),
        0xDE => "DHP".to_owned(),
        0xDF => "EXP".to_owned(),
        0xE0..=0xEF => format!("APP{}", code - 0xE0),
        0xFE => "COM".to_owned(),
        other => format!("marker FF {other:02X}"),
    }
}

#[cfg(test)]
mod unit {
    use std::io::Cursor;

    use super::*;

    /// exiftool reads multiple_exif.jpg's ImageDescription as "firstsecond": the second APP1
    /// segment continues the first. The joined block must say the same.
    #[test]
    fn split_exif_is_joined_as_exiftool_joins_it() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../tests/fixtures/third-party/python-pillow-Pillow/Tests/images/multiple_exif.jpg"
        );
        let bytes = std::fs::read(path).expect("fixture reads");
        let mut reader = Cursor::new(&bytes[..]);
        let mut src = Source::new(&mut reader, bytes.len() as u64);
        let mut meta = MediaMetadata::default();
        let walked = walk(&mut src, &mut meta).expect("walk reads the file");
        assert_eq!(walked.exif_segments.continuations, 1);
        let block = walked.exif_segments.data.expect("an exif block");
        let parsed = ::exif::Reader::new()
            .read_raw(block)
            .expect("joined block parses");
        let description = parsed
            .get_field(::exif::Tag::ImageDescription, ::exif::In::PRIMARY)
            .map(|f| f.display_value().to_string());
        assert_eq!(description.as_deref(), Some("\"firstsecond\""));
    }

    #[test]
    fn minimum_scan_size_counts_blocks_per_component() {
        // 4:2:0 colour: a 64x64 luma plane is 64 blocks, each chroma plane 16: 96 bits.
        let frame = Frame {
            marker: 0xC0,
            width: 64,
            height: 64,
            sampling: vec![(2, 2), (1, 1), (1, 1)],
        };
        assert_eq!(minimum_scan_bytes(&frame), Some(12));
        let arithmetic = Frame {
            marker: 0xC9,
            ..frame
        };
        assert_eq!(minimum_scan_bytes(&arithmetic), None);
    }
}
