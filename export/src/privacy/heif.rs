//! HEIF stills (HEIC, HEIF, AVIF): the metadata items are rewritten in place.
//!
//! A HEIF file is ISO-BMFF: its `meta` box lists items (pictures, tiles, the EXIF block, XMP)
//! and `iloc` gives each item's bytes as absolute file offsets, usually into `mdat`. Nothing
//! may move or change size, so every change is a same-length overwrite and every offset stays
//! valid; the output is the input with some bytes changed.
//!
//! - The `Exif` item: its TIFF block is cleaned by the same rules as a JPEG's (`tiff.rs`: GPS
//!   IFD, serial numbers, owner names, maker notes and the thumbnail out), written where the
//!   old block began, and the rest of the item zeroed. A block with nothing safe left, or one
//!   that cannot be read, becomes an empty TIFF structure (a header and an IFD0 with no
//!   entries), which readers take as "no EXIF".
//! - `mime` items (XMP is `application/rdf+xml`; IPTC and others have their own types) and
//!   `uri ` items carry free-form metadata: XMP is overwritten with an empty XMP packet padded
//!   with spaces (XMP's own padding), any other with zeros.
//! - `udes` properties (a user's name, description and tags for a picture) keep their header
//!   and have their strings zeroed, which leaves them empty.
//! - At the top level, `ftyp`, `meta` and `mdat` stay; a `free`/`skip` box holding stale bytes
//!   is zeroed, and any other box that holds no item's data is blanked as `free` (as in
//!   `isobmff.rs`).
//!
//! Picture items and their properties are never touched, so the file decodes to the same
//! pixels (the tests decode both with libheif).

use std::ops::Range;

use curator_schema::heif::{Meta, parse_meta};

use super::isobmff::{BoxRef, children, fourcc};
use super::tiff::{self, Cleaned};
use super::{Category, PrivacyError, PrivacyReport, classify_name};

/// The smallest TIFF structure there is: little-endian header pointing at an IFD0 with no
/// entries and no next IFD.
const EMPTY_TIFF: [u8; 14] = [
    b'I', b'I', 0x2a, 0x00, 0x08, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
];

/// An XMP packet that says nothing, which the rest of the item pads with spaces.
const EMPTY_XMP: &[u8] = b"<?xpacket begin=\"\" id=\"W5M0MpCehiHzreSzNTczkc9d\"?>\
<x:xmpmeta xmlns:x=\"adobe:ns:meta/\"/><?xpacket end=\"w\"?>";

fn damaged(detail: String) -> PrivacyError {
    PrivacyError::Damaged {
        format: "HEIF",
        detail,
    }
}

/// Cleans a HEIF file; `None` when nothing needed removing.
pub(super) fn strip(
    input: &[u8],
    report: &mut PrivacyReport,
) -> Result<Option<Vec<u8>>, PrivacyError> {
    let top = children(input, 0..input.len(), true).map_err(damaged)?;
    let metas: Vec<&BoxRef> = top.iter().filter(|b| b.is(b"meta")).collect();
    let [meta] = metas[..] else {
        return Err(damaged(format!(
            "expected one meta box at the top level, found {}",
            metas.len()
        )));
    };
    let mut warnings = Vec::new();
    let parsed = parse_meta(&input[meta.body..meta.end], &mut warnings).map_err(damaged)?;
    let mut out = input.to_vec();
    let mut changed = false;

    // The file ranges of every item stored in this file, to keep boxes that hold item data.
    let mut item_ranges: Vec<Range<usize>> = Vec::new();
    for id in &parsed.item_order {
        if let Some(ranges) = item_ranges_of(input, meta, &parsed, *id)? {
            item_ranges.extend(ranges);
        }
    }

    for &id in &parsed.item_order {
        let Some(kind) = parsed.item_types.get(&id) else {
            continue;
        };
        match kind {
            b"Exif" => {
                let ranges = item_ranges_of(input, meta, &parsed, id)?.ok_or_else(|| {
                    damaged(format!(
                        "the Exif item {id} is stored in another file or built from other items"
                    ))
                })?;
                changed |= clean_exif(&mut out, &ranges, id, report)?;
            }
            b"mime" | b"uri " => {
                let Some(ranges) = item_ranges_of(input, meta, &parsed, id)? else {
                    return Err(damaged(format!(
                        "the {} item {id} is stored in another file or built from other items",
                        fourcc(*kind)
                    )));
                };
                let content_type = parsed.content_types.get(&id).cloned().unwrap_or_default();
                let xmp = content_type.contains("rdf+xml") || content_type.contains("xmp");
                let (field, category) = if xmp {
                    ("XMP".to_owned(), Category::Other)
                } else if kind == b"uri " {
                    ("URI item".to_owned(), Category::Other)
                } else {
                    let name = format!("mime item ({content_type})");
                    let category = classify_name(&content_type);
                    (name, category)
                };
                let length: usize = ranges.iter().map(|r| r.len()).sum();
                if length == 0 {
                    continue;
                }
                let filler: Vec<u8> = if xmp {
                    let mut packet = if length >= EMPTY_XMP.len() {
                        EMPTY_XMP.to_vec()
                    } else {
                        Vec::new()
                    };
                    packet.resize(length, b' ');
                    packet
                } else {
                    vec![0; length]
                };
                if gather(input, &ranges) != filler {
                    scatter(&mut out, &ranges, &filler);
                    report.push(field, category, format!("HEIF item {id}"));
                    changed = true;
                }
            }
            _ => {}
        }
    }

    // User descriptions of pictures (`udes`): name, description, tags, language.
    for (index, (kind, body)) in parsed.properties.iter().enumerate() {
        if kind != b"udes" || body.len() <= 4 || body[4..].iter().all(|&b| b == 0) {
            continue;
        }
        let start = body.as_ptr() as usize - input.as_ptr() as usize;
        out[start + 4..start + body.len()].fill(0);
        report.push(
            "UserDescription",
            Category::Owner,
            format!("HEIF property {}", index + 1),
        );
        changed = true;
    }

    for b in &top {
        let holds_items = item_ranges
            .iter()
            .any(|r| r.start < b.end && b.start < r.end);
        match &b.kind {
            b"ftyp" | b"meta" | b"mdat" => {}
            _ if holds_items => {}
            b"free" | b"skip" => {
                if input[b.body..b.end].iter().any(|&x| x != 0) {
                    out[b.body..b.end].fill(0);
                    report.push(fourcc(b.kind), Category::Other, "top level");
                    changed = true;
                }
            }
            _ => {
                out[b.start + 4..b.start + 8].copy_from_slice(b"free");
                out[b.body..b.end].fill(0);
                report.push(fourcc(b.kind), Category::Other, "top level");
                changed = true;
            }
        }
    }
    Ok(changed.then_some(out))
}

/// The file ranges holding item `id`'s bytes, in order; `None` for an item stored elsewhere
/// (another file, or built from other items), which holds no bytes of this file. Extents must
/// lie inside the file (or the `idat` box): a HEIF whose items point past its end is refused.
fn item_ranges_of(
    input: &[u8],
    meta: &BoxRef,
    parsed: &Meta<'_>,
    id: u32,
) -> Result<Option<Vec<Range<usize>>>, PrivacyError> {
    let Some(location) = parsed.locations.get(&id) else {
        return Ok(None);
    };
    if location.data_reference_index != 0 {
        return Ok(None);
    }
    let (base, limit) = match location.construction_method {
        0 => (0usize, input.len()),
        1 => {
            let (Some(idat), Some(offset)) = (parsed.idat, parsed.idat_offset) else {
                return Err(damaged(format!(
                    "item {id} is stored in an idat box that is not there"
                )));
            };
            let start = meta.body + offset;
            (start, start + idat.len())
        }
        _ => return Ok(None),
    };
    let mut ranges = Vec::new();
    for &(offset, length) in &location.extents {
        let start = usize::try_from(offset)
            .ok()
            .and_then(|o| base.checked_add(o))
            .filter(|&s| s <= limit);
        let Some(start) = start else {
            return Err(damaged(format!(
                "item {id} has data at byte {offset}, past the end of its container"
            )));
        };
        let end = if length == 0 {
            limit
        } else {
            match usize::try_from(length)
                .ok()
                .and_then(|l| start.checked_add(l))
            {
                Some(end) if end <= limit => end,
                _ => {
                    return Err(damaged(format!(
                        "item {id} has {length} bytes at byte {offset}, past the end of its container"
                    )));
                }
            }
        };
        ranges.push(start..end);
    }
    Ok(Some(ranges))
}

/// An item's bytes, its extents joined.
fn gather(input: &[u8], ranges: &[Range<usize>]) -> Vec<u8> {
    ranges
        .iter()
        .flat_map(|r| input[r.clone()].iter().copied())
        .collect()
}

/// Writes `data` (as long as the ranges together) back over an item's extents.
fn scatter(out: &mut [u8], ranges: &[Range<usize>], data: &[u8]) {
    let mut at = 0;
    for r in ranges {
        out[r.clone()].copy_from_slice(&data[at..at + r.len()]);
        at += r.len();
    }
}

/// Cleans the Exif item over `ranges` in `out`; whether anything changed.
fn clean_exif(
    out: &mut [u8],
    ranges: &[Range<usize>],
    id: u32,
    report: &mut PrivacyReport,
) -> Result<bool, PrivacyError> {
    let mut data = gather(out, ranges);
    let location = format!("HEIF Exif item {id}");
    // The item starts with the offset from its fifth byte to the TIFF header; some writers
    // point at a JPEG-style "Exif\0\0" prefix instead.
    let tiff_start = data
        .get(..4)
        .map(|b| u32::from_be_bytes([b[0], b[1], b[2], b[3]]) as usize)
        .and_then(|skip| 4usize.checked_add(skip))
        .filter(|&start| start <= data.len())
        .map(|start| {
            if data[start..].starts_with(b"Exif\0\0") {
                start + 6
            } else {
                start
            }
        });
    let Some(tiff_start) = tiff_start else {
        // Nothing in it can be vouched for: zero it all.
        if data.iter().any(|&b| b != 0) {
            report.push("EXIF", Category::Other, location);
            data.fill(0);
            scatter(out, ranges, &data);
            return Ok(true);
        }
        return Ok(false);
    };
    let room = data.len() - tiff_start;
    let replacement = match tiff::clean(&data[tiff_start..], report) {
        Cleaned::Unchanged => return Ok(false),
        Cleaned::Rebuilt(tiff) if tiff.len() <= room => tiff,
        Cleaned::Rebuilt(_) => {
            // Rebuilt blocks hold fewer entries than the original, so this is a block whose
            // values overlapped; nothing safe fits in place, so none of it is kept.
            report.push("EXIF", Category::Other, location);
            EMPTY_TIFF.to_vec()
        }
        Cleaned::Empty => EMPTY_TIFF.to_vec(),
        Cleaned::Unreadable => {
            report.push("EXIF", Category::Other, location);
            EMPTY_TIFF.to_vec()
        }
    };
    let tail = &mut data[tiff_start..];
    tail.fill(0);
    if replacement.len() <= tail.len() {
        tail[..replacement.len()].copy_from_slice(&replacement);
    }
    scatter(out, ranges, &data);
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixture(name: &str) -> Vec<u8> {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../tests/fixtures/third-party/bigcat88-pillow_heif/tests/images")
            .join(name);
        std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
    }

    fn strip_heif(input: &[u8]) -> (Vec<u8>, PrivacyReport) {
        let (out, report) = crate::privacy::strip("image/heic", input).unwrap();
        (out.expect("something was removed"), report)
    }

    /// The EXIF TIFF block of a cleaned file, found the way the stripper finds it.
    fn exif_of(bytes: &[u8]) -> Vec<u8> {
        let top = children(bytes, 0..bytes.len(), true).unwrap();
        let meta = top.iter().find(|b| b.is(b"meta")).unwrap();
        let parsed = parse_meta(&bytes[meta.body..meta.end], &mut Vec::new()).unwrap();
        let id = parsed
            .item_order
            .iter()
            .copied()
            .find(|id| parsed.item_types.get(id) == Some(b"Exif"))
            .unwrap();
        let ranges = item_ranges_of(bytes, meta, &parsed, id).unwrap().unwrap();
        let data = gather(bytes, &ranges);
        let skip = u32::from_be_bytes([data[0], data[1], data[2], data[3]]) as usize;
        data[4 + skip..].to_vec()
    }

    #[test]
    fn a_phone_heic_loses_its_position_in_place_and_keeps_its_pixels() {
        let input = fixture("heif_special/xiaomi.heic");
        let (out, report) = strip_heif(&input);
        assert_eq!(out.len(), input.len(), "same length: no offset moves");
        let gps: Vec<&str> = report
            .removed
            .iter()
            .filter(|r| r.category == Category::Gps)
            .map(|r| r.field.as_str())
            .collect();
        assert!(
            gps.contains(&"GPSLatitude") && gps.contains(&"GPSLongitude"),
            "{report:?}"
        );
        // What is left is clean by the same rules, and still names the phone and the time.
        let tiff = exif_of(&out);
        assert_eq!(
            tiff::clean(&tiff, &mut PrivacyReport::default()),
            Cleaned::Unchanged
        );
        let exif = exif::Reader::new().read_raw(tiff).unwrap();
        let make = exif.get_field(exif::Tag::Make, exif::In::PRIMARY).unwrap();
        assert_eq!(make.display_value().to_string(), "\"Xiaomi\"");
        assert!(
            exif.get_field(exif::Tag::DateTimeOriginal, exif::In::PRIMARY)
                .is_some()
        );
        assert!(
            exif.get_field(exif::Tag::GPSLatitude, exif::In::PRIMARY)
                .is_none()
        );
        // Stripping again finds nothing.
        assert_eq!(crate::privacy::strip("image/heic", &out).unwrap().0, None);

        #[cfg(feature = "heif")]
        {
            let before = curator_validate::still::decode_heif(&input).unwrap();
            let after = curator_validate::still::decode_heif(&out).unwrap();
            assert_eq!(before.as_bytes(), after.as_bytes(), "the same pixels");
        }
    }

    #[test]
    fn an_avif_from_a_phone_photo_loses_its_position_and_keeps_its_pixels() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/tower.avif");
        let input = std::fs::read(path).unwrap();
        let (out, report) = crate::privacy::strip("image/avif", &input).unwrap();
        let out = out.expect("GPS and XMP removed");
        assert_eq!(out.len(), input.len());
        let fields: Vec<&str> = report.removed.iter().map(|r| r.field.as_str()).collect();
        assert!(
            fields.contains(&"GPSLatitude") && fields.contains(&"XMP"),
            "{fields:?}"
        );
        let exif = exif::Reader::new().read_raw(exif_of(&out)).unwrap();
        assert!(
            exif.get_field(exif::Tag::GPSLatitude, exif::In::PRIMARY)
                .is_none()
        );
        let model = exif.get_field(exif::Tag::Model, exif::In::PRIMARY).unwrap();
        assert_eq!(model.display_value().to_string(), "\"ONEPLUS A5010\"");
        #[cfg(feature = "heif")]
        {
            let before = curator_validate::still::decode_heif(&input).unwrap();
            assert_eq!((before.width(), before.height()), (512, 512));
            let after = curator_validate::still::decode_heif(&out).unwrap();
            assert_eq!(before.as_bytes(), after.as_bytes(), "the same pixels");
        }
    }

    #[test]
    fn xmp_serials_and_maker_notes_go() {
        let input = fixture("heif_other/L_exif_xmp_iptc.heic");
        let (out, report) = strip_heif(&input);
        assert_eq!(out.len(), input.len());
        let fields: Vec<(&str, Category)> = report
            .removed
            .iter()
            .map(|r| (r.field.as_str(), r.category))
            .collect();
        assert!(fields.contains(&("XMP", Category::Other)), "{fields:?}");
        assert!(
            fields.contains(&("MakerNote", Category::Other)),
            "{fields:?}"
        );
        // The XMP (which held aux:SerialNumber 022070029137) is an empty packet now.
        assert!(!out.windows(12).any(|w| w == b"022070029137"));
        assert!(out.windows(EMPTY_XMP.len()).any(|w| w == EMPTY_XMP));
        #[cfg(feature = "heif")]
        {
            let before = curator_validate::still::decode_heif(&input).unwrap();
            let after = curator_validate::still::decode_heif(&out).unwrap();
            assert_eq!(before.as_bytes(), after.as_bytes());
        }
    }

    #[test]
    fn broken_heif_files_are_refused_with_the_reason() {
        let corrupted =
            crate::privacy::strip("image/heic", &fixture("heif_corrupted/corrupted.heic"))
                .unwrap_err()
                .to_string();
        assert!(corrupted.starts_with("damaged HEIF: "), "{corrupted}");
        let mut cut = fixture("heif_special/xiaomi.heic");
        // Cut inside the meta box: its boxes no longer add up.
        cut.truncate(600);
        let error = crate::privacy::strip("image/heic", &cut)
            .unwrap_err()
            .to_string();
        assert!(error.starts_with("damaged HEIF: "), "{error}");
    }

    #[test]
    fn damaged_inputs_never_panic() {
        let input = fixture("heif_other/L_exif_xmp_iptc.heic");
        let mut state = 7u64;
        for _ in 0..300 {
            let mut bytes = input[..1200.min(input.len())].to_vec();
            for _ in 0..4 {
                state = curator_schema::random::splitmix64(state);
                let at = (state as usize) % bytes.len();
                bytes[at] = (state >> 32) as u8;
            }
            let _ = crate::privacy::strip("image/heic", &bytes);
        }
    }
}
