//! HEIF (HEIC, AVIF): ISO-BMFF boxes. The top level is walked with seeks (the `mdat` box holds
//! the pictures and is never read); the `meta` box is read into memory and parsed
//! (`curator_schema::heif`, which the privacy stripper shares) for the primary item, its size
//! (`ispe`) and the EXIF item's bytes.
//!
//! The image size is the primary item's `ispe`: for a grid image (most phones' HEIC) that is
//! the whole picture, not a tile, which is also what exiftool reports.

use std::io::{Read, Seek};

use curator_schema::MediaMetadata;
use curator_schema::heif::{Bytes, FourCc, Meta, parse_meta};

use super::source::Source;
use super::{MAX_METADATA_BLOCK, exif, fourcc, set_dimensions};

/// More top-level boxes than any image file has; a walk that gets here is lost in garbage.
const MAX_TOP_LEVEL_BOXES: u32 = 100_000;
pub(super) fn describe<R: Read + Seek>(
    src: &mut Source<'_, R>,
    meta: &mut MediaMetadata,
) -> Result<(), String> {
    // A damaged or cut-off box after `meta` (usually `mdat`) is an error, but only after the
    // metadata before it has been read: the caller gets both.
    let (meta_box, walk_error) = top_level_meta(src, meta)?;
    let Some(meta_box) = meta_box else {
        return Err(walk_error
            .unwrap_or_else(|| "not a valid HEIF: no meta box, so no primary image".to_owned()));
    };
    let parsed = parse_meta(&meta_box, &mut meta.warnings)?;
    match exif_item(src, &parsed, meta) {
        Ok(Some(exif_data)) => {
            exif::apply(exif_data, meta);
        }
        Ok(None) => {}
        Err(message) => meta
            .warnings
            .push(format!("HEIF EXIF item cannot be read: {message}")),
    }
    let size = primary_size(&parsed).and_then(|(width, height)| {
        set_dimensions(meta, "HEIF primary item (ispe)", width, height)
    });
    if let Some(message) = walk_error {
        return Err(message);
    }
    check_item_data(src.len(), &parsed)?;
    size
}

/// The primary item's `ispe` size.
fn primary_size(parsed: &Meta<'_>) -> Result<(u32, u32), String> {
    let Some(primary) = parsed.primary else {
        return Err("not a valid HEIF: no primary item (pitm box)".to_owned());
    };
    let size = parsed
        .associations
        .get(&primary)
        .into_iter()
        .flatten()
        .filter_map(|&index| parsed.properties.get(usize::from(index).checked_sub(1)?))
        .find(|(kind, _)| kind == b"ispe");
    let Some((_, ispe)) = size else {
        return Err(format!(
            "not a valid HEIF: the primary item {primary} has no image size (ispe property)"
        ));
    };
    let mut bytes = Bytes::new(ispe, "ispe");
    bytes.take(4)?; // version and flags
    Ok((bytes.u32()?, bytes.u32()?))
}

/// Walks the top-level boxes and returns the `meta` box's content, and the error that stopped
/// the walk if a box was damaged or ran past the end of the file.
fn top_level_meta<R: Read + Seek>(
    src: &mut Source<'_, R>,
    meta: &mut MediaMetadata,
) -> Result<(Option<Vec<u8>>, Option<String>), String> {
    let len = src.len();
    let mut pos: u64 = 0;
    let mut found: Option<Vec<u8>> = None;
    let mut count = 0u32;
    while len - pos >= 8 {
        count += 1;
        if count > MAX_TOP_LEVEL_BOXES {
            meta.warnings.push(format!(
                "more than {MAX_TOP_LEVEL_BOXES} top-level boxes before byte {pos}; stopped reading boxes"
            ));
            break;
        }
        let mut header = [0u8; 8];
        src.read_at(pos, &mut header)?;
        let size32 = u32::from_be_bytes([header[0], header[1], header[2], header[3]]);
        let kind: FourCc = [header[4], header[5], header[6], header[7]];
        let (header_len, size) = match size32 {
            0 => (8, len - pos),
            1 if len - pos >= 16 => {
                let mut large = [0u8; 8];
                src.read_at(pos + 8, &mut large)?;
                (16, u64::from_be_bytes(large))
            }
            1 => (16, u64::MAX),
            n => (8, u64::from(n)),
        };
        if size < header_len {
            let message = format!(
                "damaged HEIF: the {} box at byte {pos} declares {size} bytes, less than its header",
                fourcc(&kind)
            );
            return Ok((found, Some(message)));
        }
        if size > len - pos {
            let message = format!(
                "truncated HEIF: the {} box at byte {pos} declares {size} bytes but only {} remain",
                fourcc(&kind),
                len - pos
            );
            return Ok((found, Some(message)));
        }
        if &kind == b"meta" {
            if found.is_some() {
                meta.warnings
                    .push(format!("second meta box at byte {pos} ignored"));
            } else {
                let content = size - header_len;
                if content > MAX_METADATA_BLOCK {
                    return Err(format!(
                        "HEIF meta box at byte {pos} has {content} bytes, more than the {MAX_METADATA_BLOCK} allowed"
                    ));
                }
                found = Some(src.read_vec(pos + header_len, content, MAX_METADATA_BLOCK)?);
            }
        }
        pos += size;
    }
    Ok((found, None))
}

/// Every item stored in this file must lie inside it: a file cut short loses the pictures at its
/// end while the `meta` box at its start still looks whole.
fn check_item_data(len: u64, parsed: &Meta<'_>) -> Result<(), String> {
    for id in &parsed.item_order {
        let Some(location) = parsed.locations.get(id) else {
            continue;
        };
        if location.construction_method != 0 || location.data_reference_index != 0 {
            continue;
        }
        for &(offset, length) in &location.extents {
            let end = offset.saturating_add(length);
            if offset > len || end > len {
                let kind = parsed
                    .item_types
                    .get(id)
                    .map(|t| fourcc(t))
                    .unwrap_or_default();
                return Err(format!(
                    "truncated HEIF: item {id} ({kind}) has data at bytes {offset}..{end}, past the end of the file ({len} bytes)"
                ));
            }
        }
    }
    Ok(())
}

/// The EXIF item's TIFF bytes: the one that describes the primary item, else the first listed.
fn exif_item<R: Read + Seek>(
    src: &mut Source<'_, R>,
    parsed: &Meta<'_>,
    meta: &mut MediaMetadata,
) -> Result<Option<Vec<u8>>, String> {
    let exif_items: Vec<u32> = parsed
        .item_order
        .iter()
        .copied()
        .filter(|id| parsed.item_types.get(id) == Some(b"Exif"))
        .collect();
    let describes_primary = |id: &u32| {
        parsed
            .primary
            .is_some_and(|p| parsed.describes.get(id).is_some_and(|to| to.contains(&p)))
    };
    let Some(id) = exif_items
        .iter()
        .copied()
        .find(describes_primary)
        .or(exif_items.first().copied())
    else {
        return Ok(None);
    };
    let Some(location) = parsed.locations.get(&id) else {
        meta.warnings.push(format!(
            "HEIF EXIF item {id} has no location (iloc entry); ignored"
        ));
        return Ok(None);
    };
    let mut data = Vec::new();
    for &(offset, length) in &location.extents {
        let piece = match location.construction_method {
            0 if location.data_reference_index == 0 => {
                let length = if length == 0 {
                    src.len().saturating_sub(offset)
                } else {
                    length
                };
                if data.len() as u64 + length > MAX_METADATA_BLOCK {
                    meta.warnings.push(format!(
                        "HEIF EXIF item {id} has more than {MAX_METADATA_BLOCK} bytes; ignored"
                    ));
                    return Ok(None);
                }
                src.read_vec(offset, length, MAX_METADATA_BLOCK)?
            }
            1 => {
                let idat = parsed.idat.unwrap_or(&[]);
                let start = usize::try_from(offset).unwrap_or(usize::MAX);
                let end = if length == 0 {
                    Some(idat.len())
                } else {
                    usize::try_from(length)
                        .ok()
                        .and_then(|l| start.checked_add(l))
                };
                match end.and_then(|end| idat.get(start..end)) {
                    Some(piece) => piece.to_vec(),
                    None => {
                        meta.warnings.push(format!(
                            "HEIF EXIF item {id} points past the idat box; ignored"
                        ));
                        return Ok(None);
                    }
                }
            }
            method => {
                meta.warnings.push(format!(
                    "HEIF EXIF item {id} uses construction method {method} or another file; ignored"
                ));
                return Ok(None);
            }
        };
        data.extend_from_slice(&piece);
    }
    // The item starts with the offset from its fifth byte to the TIFF header.
    if data.len() < 4 {
        meta.warnings.push(format!(
            "HEIF EXIF item {id} has {} bytes, expected at least 4; ignored",
            data.len()
        ));
        return Ok(None);
    }
    let skip = u32::from_be_bytes([data[0], data[1], data[2], data[3]]) as usize;
    let Some(mut tiff) = data.get(4usize.saturating_add(skip)..) else {
        meta.warnings.push(format!(
            "HEIF EXIF item {id} says its TIFF header is {skip} bytes in, past its {} bytes; ignored",
            data.len()
        ));
        return Ok(None);
    };
    // Some writers point at the JPEG-style "Exif\0\0" prefix instead of the TIFF header.
    if tiff.starts_with(b"Exif\0\0") {
        tiff = &tiff[6..];
    }
    Ok(Some(tiff.to_vec()))
}
