//! JPEG: a walk over the marker segments, with the metadata segments dropped or rebuilt and
//! everything else (tables, frame and scan headers, entropy-coded data, stray bytes between
//! segments) copied as it is.
//!
//! The walk resynchronises on stray bytes the way decoders and exiftool do (skip to the next
//! 0xFF), skips entropy-coded data to the next real marker (not a stuffed `FF 00` or a restart
//! marker), and so follows every scan of a progressive file. Where the primary picture ends is
//! decided at its first scan by `curator_schema::jpeg::primary_end`, the rule the metadata
//! reader applies too, so that a file the reader accepts as whole is never released cut
//! short: what follows its end-of-image marker is a trailer. A picture cut short by a marker
//! that cannot continue it (a second SOI, say) is an error, as the reader refuses it too: what
//! follows the cut could be neither dropped (the picture would no longer read as it did) nor
//! kept unread. A segment whose length runs past the end of the file before the first scan is
//! an error; after it, the rest of the file is copied as it is, as decoders stop there too.

use std::ops::Range;

use curator_schema::jpeg::{self as boundary, PrimaryEnd};

use super::tiff::{self, Cleaned};
use super::{Category, PrivacyError, PrivacyReport};

const SOS: u8 = 0xda;
const EOI: u8 = 0xd9;
const EXIF_HEADER_LEN: usize = 6;
/// Payload bytes a segment can hold: its 16-bit length counts itself.
const MAX_PAYLOAD: usize = 0xffff - 2;

/// A change to the input: `range` is dropped and `replacement`, if any, written instead.
#[derive(Debug)]
struct Edit {
    range: Range<usize>,
    replacement: Option<Vec<u8>>,
    report: PrivacyReport,
}

fn damaged(detail: String) -> PrivacyError {
    PrivacyError::Damaged {
        format: "JPEG",
        detail,
    }
}

pub(super) fn strip(
    input: &[u8],
    report: &mut PrivacyReport,
) -> Result<Option<Vec<u8>>, PrivacyError> {
    if input.get(..2) != Some(&[0xff, 0xd8][..]) {
        let found = match input.len() {
            0 => "an empty file".to_owned(),
            _ => input
                .iter()
                .take(4)
                .map(|b| format!("{b:02X}"))
                .collect::<Vec<_>>()
                .join(" "),
        };
        return Err(damaged(format!(
            "expected the start-of-image marker FF D8, found {found}"
        )));
    }
    let len = input.len();
    let mut edits = Vec::new();
    let mut multi_picture = Vec::new();
    let mut seen_scan = false;
    // Where the primary picture ends: known at its end-of-image marker before any scan, or at
    // its first scan, from which the shared rule walks the rest of it.
    let mut picture_end = len;
    // Where the scan data of a picture with no end-of-image marker starts.
    let mut unterminated = None;
    let mut pos = 2;
    // Stray bytes between segments (garbage, a stuffed zero or a restart marker out of place)
    // are skipped by decoders. Behind a segment that goes they would land where its marker was:
    // right after SOI say, where every reader expects a marker, or right after a scan's data,
    // which decoders would then read on into them. They go with it.
    // After a scan's data, though, decoders may read stray bytes on as scan data: removing a
    // segment there, and so the bytes behind it, would change what they show. Such a picture
    // (a damaged one: no encoder writes stray bytes) is refused; `stray_after_scan` is where.
    let mut stray_after_scan = None;
    let stray = |edits: &mut Vec<Edit>, from: usize, to: usize| -> bool {
        if let Some(edit) = edits.last_mut()
            && edit.range.end == from
        {
            edit.range.end = to;
            return true;
        }
        false
    };
    // Fill bytes (0xFF) before a marker belong to it: a segment that goes takes them along, or
    // one left behind would pair with the byte after the segment into a marker of its own.
    let mut fill_from = None;
    while pos < picture_end {
        if input[pos] != 0xff {
            fill_from = None;
            let next = next_ff(input, pos);
            if stray(&mut edits, pos, next) && seen_scan {
                stray_after_scan.get_or_insert(pos);
            }
            pos = next;
            continue;
        }
        let Some(&marker) = input[..picture_end].get(pos + 1) else {
            break;
        };
        match marker {
            // A fill byte before a marker.
            0xff => {
                fill_from.get_or_insert(pos);
                pos += 1;
                continue;
            }
            EOI => {
                picture_end = pos + 2;
                break;
            }
            // Markers without a length: TEM, restart markers, a repeated SOI, and a stuffed
            // zero out of place.
            0x00 | 0x01 | 0xd0..=0xd8 => {
                fill_from = None;
                if stray(&mut edits, pos, pos + 2) && seen_scan {
                    stray_after_scan.get_or_insert(pos);
                }
                pos += 2;
                continue;
            }
            _ => {}
        }
        let start = fill_from.take().unwrap_or(pos);
        let declared = input
            .get(pos + 2..pos + 4)
            .map(|b| usize::from(u16::from_be_bytes([b[0], b[1]])));
        let end = declared.filter(|&l| l >= 2).map(|l| pos + 2 + l);
        let Some(end) = end.filter(|&end| end <= picture_end) else {
            if seen_scan {
                break;
            }
            return Err(damaged(match declared {
                Some(l) if l < 2 => format!(
                    "segment {} at byte {pos} declares a length of {l}, less than its own 2 bytes",
                    marker_name(marker)
                ),
                Some(l) => format!(
                    "segment {} at byte {pos} declares {l} bytes but only {} remain",
                    marker_name(marker),
                    len - pos - 2
                ),
                None => format!(
                    "the file ends inside the {} marker at byte {pos}",
                    marker_name(marker)
                ),
            }));
        };
        let payload = &input[pos + 4..end];
        let mut segment_report = PrivacyReport::default();
        match segment(marker, payload, &mut segment_report)? {
            Action::Keep => {}
            Action::KeepUnlessTrailerGoes => multi_picture.push(start..end),
            Action::Drop => edits.push(Edit {
                range: start..end,
                replacement: None,
                report: segment_report,
            }),
            Action::Replace(bytes) => edits.push(Edit {
                range: start..end,
                replacement: Some(bytes),
                report: segment_report,
            }),
        }
        pos = end;
        if marker == SOS {
            if !seen_scan {
                let primary = boundary::primary_end(input, end as u64);
                match primary {
                    // The metadata reader refuses such a picture as truncated. What follows
                    // the cut is no part of it and cannot be walked as part of it: dropped, the
                    // picture would no longer read as it did; kept, it would be released
                    // unread.
                    PrimaryEnd::Interrupted { marker, at } => {
                        return Err(damaged(format!(
                            "the scan data that starts at byte {end} is cut short by {} at byte {at}, a marker that cannot follow scan data",
                            marker_name(marker)
                        )));
                    }
                    PrimaryEnd::BadLength { marker, at, length } => {
                        return Err(damaged(format!(
                            "segment {} at byte {at} after the first scan declares a length of {length}, less than its own 2 bytes",
                            marker_name(marker)
                        )));
                    }
                    // Without its end-of-image marker, what decoders make of the bytes after a
                    // segment between scans is their own: no cut there can promise the same
                    // pixels (checked once every edit is known). The metadata reader refuses
                    // such a picture as truncated, so it is never stored.
                    PrimaryEnd::EndOfFile => unterminated = Some(end),
                    PrimaryEnd::Eoi { .. } => {}
                }
                picture_end = primary.boundary(len as u64) as usize;
            }
            seen_scan = true;
            pos = skip_entropy_coded(&input[..picture_end], pos);
        }
    }

    // Bytes after the end-of-image marker belong to no picture a decoder shows: phones put a
    // second picture there (indexed by the MPF segment), a motion-photo video or vendor
    // records, each with metadata of its own. Zero or 0xFF padding holds nothing and stays.
    // The end-of-image marker is the primary picture's own, found as the metadata reader finds
    // it, so what is released is the picture the reader accepted.
    if let Some(scan) = unterminated
        && edits.iter().any(|e: &Edit| e.range.start >= scan)
    {
        return Err(damaged(format!(
            "the file ends inside the picture: no end-of-image marker (FF D9) after the scan data that starts at byte {scan}, so metadata after it cannot be removed without changing what decoders show"
        )));
    }
    if let Some(at) = stray_after_scan {
        return Err(damaged(format!(
            "stray bytes at byte {at} follow a segment after the scan data: decoders read them as part of the picture, so the segment cannot be removed without changing what they show"
        )));
    }
    if picture_end < len && input[picture_end..].iter().any(|&b| b != 0x00 && b != 0xff) {
        let mut trailer = PrivacyReport::default();
        trailer.push("Trailer", Category::Other, "after EOI");
        edits.push(Edit {
            range: picture_end..len,
            replacement: None,
            report: trailer,
        });
        for range in multi_picture {
            let mut mpf = PrivacyReport::default();
            mpf.push("MPF", Category::Other, "APP2");
            edits.push(Edit {
                range,
                replacement: None,
                report: mpf,
            });
        }
    }

    if edits.is_empty() {
        return Ok(None);
    }
    edits.sort_by_key(|edit| edit.range.start);
    let mut out = Vec::with_capacity(len);
    let mut cursor = 0;
    for edit in edits {
        out.extend_from_slice(&input[cursor..edit.range.start]);
        if let Some(bytes) = &edit.replacement {
            out.extend_from_slice(bytes);
        }
        cursor = edit.range.end;
        report.removed.extend(edit.report.removed);
    }
    out.extend_from_slice(&input[cursor..]);
    Ok(Some(out))
}

/// What to do with one segment.
#[derive(Debug)]
enum Action {
    Keep,
    /// The MPF index of the pictures after the end-of-image marker: harmless on its own, but
    /// it must go when they do.
    KeepUnlessTrailerGoes,
    Drop,
    Replace(Vec<u8>),
}

fn segment(marker: u8, payload: &[u8], report: &mut PrivacyReport) -> Result<Action, PrivacyError> {
    let starts = |prefix: &[u8]| payload.starts_with(prefix);
    let mut drop = |field: &str, location: &str| {
        report.push(field, Category::Other, location);
        Ok(Action::Drop)
    };
    match marker {
        0xe0 if starts(b"JFIF\0") || starts(b"JFXX\0") || starts(b"AVI1") => Ok(Action::Keep),
        0xe1 if starts(b"Exif\0") => exif(payload, report),
        0xe1 if starts(b"http://ns.adobe.com/xap/1.0/\0") => drop("XMP", "XMP (APP1)"),
        0xe1 if starts(b"http://ns.adobe.com/xmp/extension/\0") => {
            drop("XMP", "XMP extension (APP1)")
        }
        0xe2 if starts(b"ICC_PROFILE\0") => Ok(Action::Keep),
        0xe2 if starts(b"MPF\0") => Ok(Action::KeepUnlessTrailerGoes),
        0xed if starts(b"Photoshop 3.0\0") => {
            // Resource 0x0404 is the IPTC record (by-line, city, copyright, ...).
            let iptc = payload.windows(6).any(|w| w == b"8BIM\x04\x04");
            drop(
                if iptc { "IPTC" } else { "Photoshop" },
                "Photoshop IRB (APP13)",
            )
        }
        // Adobe's segment says how the colour channels are coded: the decoder needs it.
        0xee if starts(b"Adobe") => Ok(Action::Keep),
        0xe0..=0xef => {
            let location = format!("APP{}", marker - 0xe0);
            let field = identifier(payload).unwrap_or_else(|| location.clone());
            drop(&field, &location)
        }
        0xfe => drop("Comment", "COM"),
        _ => Ok(Action::Keep),
    }
}

/// An EXIF APP1 segment, rebuilt with its safe tags.
fn exif(payload: &[u8], report: &mut PrivacyReport) -> Result<Action, PrivacyError> {
    let tiff = payload.get(EXIF_HEADER_LEN..).unwrap_or_default();
    match tiff::clean(tiff, report) {
        Cleaned::Unchanged => Ok(Action::Keep),
        Cleaned::Empty => Ok(Action::Drop),
        Cleaned::Unreadable => {
            report.push("EXIF", Category::Other, "APP1");
            Ok(Action::Drop)
        }
        Cleaned::Rebuilt(tiff) => {
            let payload_len = EXIF_HEADER_LEN + tiff.len();
            if payload_len > MAX_PAYLOAD {
                return Err(PrivacyError::ExifTooLarge(tiff.len()));
            }
            let mut segment = Vec::with_capacity(4 + payload_len);
            segment.extend_from_slice(&[0xff, 0xe1]);
            segment.extend_from_slice(&((payload_len + 2) as u16).to_be_bytes());
            segment.extend_from_slice(b"Exif\0\0");
            segment.extend_from_slice(&tiff);
            Ok(Action::Replace(segment))
        }
    }
}

/// The printable name a vendor APPn segment starts with ("Ducky", "GoPro", "FPXR").
fn identifier(payload: &[u8]) -> Option<String> {
    let end = payload.iter().take(32).position(|&b| b == 0)?;
    let name = &payload[..end];
    (!name.is_empty()
        && name
            .iter()
            .all(|b| b.is_ascii_alphanumeric() || b" _-.:".contains(b)))
    .then(|| String::from_utf8_lossy(name).into_owned())
}

fn marker_name(marker: u8) -> String {
    match marker {
        0xe0..=0xef => format!("APP{}", marker - 0xe0),
        0xc4 => "DHT".to_owned(),
        0xdb => "DQT".to_owned(),
        0xda => "SOS".to_owned(),
        0xd8 => "SOI".to_owned(),
        0xfe => "COM".to_owned(),
        0xc0..=0xcf => format!("SOF{}", marker - 0xc0),
        _ => format!("FF{marker:02X}"),
    }
}

fn next_ff(input: &[u8], from: usize) -> usize {
    input[from..]
        .iter()
        .position(|&b| b == 0xff)
        .map_or(input.len(), |at| from + at)
}

/// The position of the first marker after the entropy-coded data starting at `from`, fill
/// bytes before it included: a run of 0xFF followed by something other than a stuffed zero or
/// a restart marker.
fn skip_entropy_coded(input: &[u8], from: usize) -> usize {
    let mut at = from;
    loop {
        at = next_ff(input, at);
        let run = at;
        while input.get(at + 1) == Some(&0xff) {
            at += 1;
        }
        match input.get(at + 1) {
            None => return input.len(),
            Some(0x00 | 0xd0..=0xd7) => at += 2,
            Some(_) => return run,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn segment_bytes(marker: u8, payload: &[u8]) -> Vec<u8> {
        let mut out = vec![0xff, marker];
        out.extend_from_slice(&((payload.len() + 2) as u16).to_be_bytes());
        out.extend_from_slice(payload);
        out
    }

    /// A JPEG-shaped byte string: SOI, the given segments, a scan whose data holds stuffed
    /// bytes and a restart marker, EOI, then `trailer`.
    fn jpeg(segments: &[Vec<u8>], trailer: &[u8]) -> Vec<u8> {
        let mut out = vec![0xff, 0xd8];
        for s in segments {
            out.extend_from_slice(s);
        }
        out.extend_from_slice(&segment_bytes(0xdb, &[0; 65]));
        out.extend_from_slice(&segment_bytes(SOS, &[1, 1, 0, 0, 63, 0]));
        out.extend_from_slice(&[0x12, 0xff, 0x00, 0x34, 0xff, 0xd0, 0x56, 0xff, 0xff, 0xd9]);
        out.extend_from_slice(trailer);
        out
    }

    fn strip_jpeg(input: &[u8]) -> (Option<Vec<u8>>, PrivacyReport) {
        let mut report = PrivacyReport::default();
        let out = strip(input, &mut report).expect("strips");
        (out, report)
    }

    #[test]
    fn metadata_segments_go_and_the_rest_stays() {
        let jfif = segment_bytes(0xe0, b"JFIF\0\x01\x02\0\0\x01\0\x01\0\0");
        let icc = segment_bytes(0xe2, b"ICC_PROFILE\0\x01\x01abc");
        let adobe = segment_bytes(0xee, b"Adobe\0\x64\0\0\0\0\x01");
        let xmp = segment_bytes(0xe1, b"http://ns.adobe.com/xap/1.0/\0<x:xmpmeta/>");
        let comment = segment_bytes(0xfe, b"taken by Jane");
        let ducky = segment_bytes(0xec, b"Ducky\0\x01\x02");
        let iptc = segment_bytes(0xed, b"Photoshop 3.0\08BIM\x04\x04\0\0\0\0\0\x02ab");
        let mut exif = b"Exif\0\0".to_vec();
        exif.extend_from_slice(&tiff::tests::sample(true));
        let exif = segment_bytes(0xe1, &exif);
        let input = jpeg(
            &[
                jfif.clone(),
                exif,
                icc.clone(),
                xmp,
                comment,
                ducky,
                iptc,
                adobe.clone(),
            ],
            b"",
        );
        let (out, report) = strip_jpeg(&input);
        let out = out.expect("something was removed");
        let fields: Vec<_> = report
            .removed
            .iter()
            .map(|r| (r.field.as_str(), r.location.as_str()))
            .collect();
        assert_eq!(
            fields,
            [
                ("Artist", "IFD0"),
                ("MakerNote", "EXIF IFD"),
                ("SerialNumber", "EXIF IFD"),
                ("GPSLatitudeRef", "EXIF GPS IFD"),
                ("GPSLatitude", "EXIF GPS IFD"),
                ("XMP", "XMP (APP1)"),
                ("Comment", "COM"),
                ("Ducky", "APP12"),
                ("IPTC", "Photoshop IRB (APP13)"),
            ]
        );
        // Kept segments are found unchanged, in order, and the scan is untouched.
        let find = |needle: &[u8]| out.windows(needle.len()).position(|w| w == needle);
        let (j, i, a) = (
            find(&jfif).unwrap(),
            find(&icc).unwrap(),
            find(&adobe).unwrap(),
        );
        assert!(j < i && i < a);
        let scan_in = input.windows(2).position(|w| w == [0xff, SOS]).unwrap();
        let scan_out = out.windows(2).position(|w| w == [0xff, SOS]).unwrap();
        assert_eq!(input[scan_in..], out[scan_out..]);
        // And the cleaned file is clean.
        assert_eq!(strip_jpeg(&out).0, None);
    }

    #[test]
    fn a_trailer_goes_with_its_index_but_padding_stays() {
        let mpf = segment_bytes(0xe2, b"MPF\0II*\0");
        let input = jpeg(
            std::slice::from_ref(&mpf),
            b"\xff\xd8second picture\xff\xd9",
        );
        let (out, report) = strip_jpeg(&input);
        let out = out.unwrap();
        assert_eq!(
            report
                .removed
                .iter()
                .map(|r| r.field.as_str())
                .collect::<Vec<_>>(),
            ["MPF", "Trailer"]
        );
        assert!(out.ends_with(&[0xff, 0xd9]));
        assert_eq!(out.len(), input.len() - mpf.len() - 18);

        let padded = jpeg(&[mpf], &[0; 64]);
        assert_eq!(strip_jpeg(&padded).0, None);
    }

    #[test]
    fn stray_bytes_and_fill_bytes_are_walked_over() {
        // Stray bytes behind a kept segment stay where they are; behind a removed one they go
        // with it, or they would follow the marker before it (SOI here) in place of a marker.
        // Fill bytes before a removed segment's marker go with it too.
        let jfif = segment_bytes(0xe0, b"JFIF\0\x01\x02\0\0\x01\0\x01\0\0");
        let comment = segment_bytes(0xfe, b"hello");
        let mut input = vec![0xff, 0xd8, 0xff, 0xff];
        input.extend_from_slice(&comment);
        input.extend_from_slice(b"junk");
        input.extend_from_slice(&jfif);
        input.extend_from_slice(b"kept");
        let tail = jpeg(&[], b"");
        input.extend_from_slice(&tail[2..]);
        let (out, report) = strip_jpeg(&input);
        assert_eq!(report.removed.len(), 1);
        let out = out.unwrap();
        assert_eq!(out.len(), input.len() - 2 - comment.len() - 4);
        // SOI, then the JFIF marker: the fill bytes before the comment went with it.
        assert_eq!(&out[..4], &[0xff, 0xd8, 0xff, 0xe0], "{:02x?}", &out[..8]);
        assert!(!out.windows(4).any(|w| w == b"junk"));
        assert!(out.windows(4).any(|w| w == b"kept"));
    }

    /// Found by the `privacy_strip` fuzz target: scan data ended by a fill byte before an APPn
    /// segment that goes. The fill byte stayed and paired with the byte after the segment into
    /// a marker that cut the picture short, so the stripped file could not be stripped again:
    /// it goes with the segment. With stray bytes behind the segment, decoders read on from the
    /// scan's data into them, so removing the segment (and them) changes the pixels: refused.
    #[test]
    fn a_segment_that_goes_takes_its_fill_bytes_along() {
        let scan = |tail: &[u8]| {
            let mut input = vec![0xff, 0xd8];
            input.extend_from_slice(&segment_bytes(0xdb, &[0; 65]));
            input.extend_from_slice(&segment_bytes(SOS, &[1, 1, 0, 0, 63, 0]));
            input.extend_from_slice(&[0x12, 0xff, 0x00, 0x34, 0xff, 0xff]);
            let app = input.len() - 1;
            input.extend_from_slice(&segment_bytes(0xea, b"vendor\0"));
            let after = input.len();
            input.extend_from_slice(tail);
            (input, app, after)
        };
        let (input, app, after) = scan(&[0xff, 0xd9]);
        let (out, report) = strip_jpeg(&input);
        let out = out.expect("the APP10 segment went");
        assert_eq!(report.removed.len(), 1);
        assert_eq!(out, [&input[..app - 1], &input[after..]].concat());
        assert_eq!(strip_jpeg(&out).0, None);

        let (input, _, after) = scan(&[0x47, 0x11, 0xff, 0xd9]);
        let error = strip(&input, &mut PrivacyReport::default()).unwrap_err();
        assert_eq!(
            error.to_string(),
            format!(
                "damaged JPEG: stray bytes at byte {after} follow a segment after the scan data: \
                 decoders read them as part of the picture, so the segment cannot be removed \
                 without changing what they show"
            )
        );
    }

    #[test]
    fn damaged_headers_are_errors_not_panics() {
        let cases: [&[u8]; 6] = [
            b"",
            b"\xff",
            b"\x00\x00\x00\x18ftypheic",
            b"\xff\xd8\xff\xee\x30\x30\xff\xd9",
            b"\xff\xd8\xff\xe1\x00",
            b"\xff\xd8\xff\xe1\x00\x01",
        ];
        for case in cases {
            let mut report = PrivacyReport::default();
            let error = strip(case, &mut report).unwrap_err();
            assert!(
                matches!(error, PrivacyError::Damaged { format: "JPEG", .. }),
                "{error}"
            );
        }
        let mut report = PrivacyReport::default();
        let error = strip(b"\xff\xd8\xff\xee\x30\x30\xff\xd9", &mut report).unwrap_err();
        assert_eq!(
            error.to_string(),
            "damaged JPEG: segment APP14 at byte 2 declares 12336 bytes but only 4 remain"
        );
    }

    #[test]
    fn every_truncation_of_a_file_is_handled() {
        let mut exif = b"Exif\0\0".to_vec();
        exif.extend_from_slice(&tiff::tests::sample(false));
        let input = jpeg(&[segment_bytes(0xe1, &exif)], b"trailer");
        for len in 0..input.len() {
            let mut report = PrivacyReport::default();
            if let Ok(Some(out)) = strip(&input[..len], &mut report) {
                assert!(
                    !out.windows(4).any(|w| w == b"\x25\x88\x04\x00"),
                    "GPS pointer kept at {len}"
                );
                assert_eq!(strip_jpeg(&out).0, None, "second pass at {len}");
            }
        }
    }
}
