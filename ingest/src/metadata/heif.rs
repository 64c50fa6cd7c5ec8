//! HEIF (HEIC, AVIF): ISO-BMFF boxes. The top level is walked with seeks (the `mdat` box holds
//! the pictures and is never read); the `meta` box is read into memory and parsed for the
//! primary item (`pitm`), its properties (`iprp`/`ipco`/`ipma`) including its size (`ispe`), the
//! items' types (`iinf`/`infe`) and locations (`iloc`), and the EXIF item's bytes.
//!
//! The image size is the primary item's `ispe`: for a grid image (most phones' HEIC) that is
//! the whole picture, not a tile, which is also what exiftool reports.

use std::collections::HashMap;
use std::io::{Read, Seek};

use curator_schema::MediaMetadata;

use super::source::Source;
use super::{MAX_METADATA_BLOCK, exif, fourcc, set_dimensions};

/// More top-level boxes than any image file has; a walk that gets here is lost in garbage.
const MAX_TOP_LEVEL_BOXES: u32 = 100_000;
/// Extents over all items; a grid of 1,000 tiles has 1,000. An `iloc` with zero-sized fields
/// could otherwise declare billions of extents in a few bytes.
const MAX_EXTENTS: usize = 100_000;

type FourCc = [u8; 4];

/// A reader over a box's bytes whose every read is bounds-checked.
struct Bytes<'a> {
    data: &'a [u8],
    pos: usize,
    what: &'static str,
}

impl<'a> Bytes<'a> {
    fn new(data: &'a [u8], what: &'static str) -> Self {
        Bytes { data, pos: 0, what }
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        if self.data.len() - self.pos < n {
            return Err(format!("damaged HEIF: the {} box ends early", self.what));
        }
        let slice = &self.data[self.pos..self.pos + n];
        self.pos += n;
        Ok(slice)
    }

    fn rest(&self) -> &'a [u8] {
        &self.data[self.pos..]
    }

    fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }

    fn u16(&mut self) -> Result<u16, String> {
        let b = self.take(2)?;
        Ok(u16::from_be_bytes([b[0], b[1]]))
    }

    fn u32(&mut self) -> Result<u32, String> {
        let b = self.take(4)?;
        Ok(u32::from_be_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn fourcc(&mut self) -> Result<FourCc, String> {
        let b = self.take(4)?;
        Ok([b[0], b[1], b[2], b[3]])
    }

    /// An unsigned integer of 0, 4 or 8 bytes, as `iloc` sizes its fields.
    fn uint(&mut self, size: u8) -> Result<u64, String> {
        let b = self.take(usize::from(size))?;
        Ok(b.iter().fold(0u64, |n, &byte| (n << 8) | u64::from(byte)))
    }

    /// An item id: 16 bits in version 0 boxes, 32 bits after.
    fn item_id(&mut self, wide: bool) -> Result<u32, String> {
        if wide {
            self.u32()
        } else {
            self.u16().map(u32::from)
        }
    }
}

/// The child boxes packed in `data`, as (type, content).
fn child_boxes<'a>(data: &'a [u8], parent: &str) -> Result<Vec<(FourCc, &'a [u8])>, String> {
    let mut boxes = Vec::new();
    let mut pos = 0usize;
    while data.len() - pos >= 8 {
        let size32 = u32::from_be_bytes([data[pos], data[pos + 1], data[pos + 2], data[pos + 3]]);
        let kind: FourCc = [data[pos + 4], data[pos + 5], data[pos + 6], data[pos + 7]];
        let available = data.len() - pos;
        let (header, size) = match size32 {
            0 => (8, available as u64),
            1 if available >= 16 => {
                let mut large = [0u8; 8];
                large.copy_from_slice(&data[pos + 8..pos + 16]);
                (16, u64::from_be_bytes(large))
            }
            1 => {
                return Err(format!(
                    "damaged HEIF: the {} box inside {parent} ends early",
                    fourcc(&kind)
                ));
            }
            n => (8, u64::from(n)),
        };
        if size < header || size > available as u64 {
            return Err(format!(
                "damaged HEIF: the {} box inside {parent} declares {size} bytes, {available} available",
                fourcc(&kind)
            ));
        }
        let size = size as usize;
        boxes.push((kind, &data[pos + header as usize..pos + size]));
        pos += size;
    }
    Ok(boxes)
}

/// Where an item's bytes are.
#[derive(Debug)]
struct Location {
    construction_method: u16,
    data_reference_index: u16,
    /// (offset, length) pairs; base offset already added. Length 0 means "to the end".
    extents: Vec<(u64, u64)>,
}

#[derive(Debug, Default)]
struct Meta<'a> {
    primary: Option<u32>,
    item_types: HashMap<u32, FourCc>,
    /// Item ids in the order `iinf` lists them, so that "the first EXIF item" is well defined.
    item_order: Vec<u32>,
    locations: HashMap<u32, Location>,
    properties: Vec<(FourCc, &'a [u8])>,
    associations: HashMap<u32, Vec<u16>>,
    /// `cdsc` references: item (such as EXIF) → the items it describes.
    describes: HashMap<u32, Vec<u32>>,
    idat: Option<&'a [u8]>,
}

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
    let parsed = parse_meta(&meta_box, meta)?;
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

fn parse_meta<'a>(meta_box: &'a [u8], meta: &mut MediaMetadata) -> Result<Meta<'a>, String> {
    let mut parsed = Meta::default();
    let mut bytes = Bytes::new(meta_box, "meta");
    bytes.take(4)?; // version and flags: meta is a full box in HEIF
    for (kind, body) in child_boxes(bytes.rest(), "meta")? {
        match &kind {
            b"hdlr" => {
                let mut b = Bytes::new(body, "hdlr");
                b.take(8)?; // version, flags, pre_defined
                let handler = b.fourcc()?;
                if &handler != b"pict" {
                    meta.warnings.push(format!(
                        "HEIF meta handler is \"{}\", expected \"pict\"",
                        fourcc(&handler)
                    ));
                }
            }
            b"pitm" => {
                let mut b = Bytes::new(body, "pitm");
                let version = b.u8()?;
                b.take(3)?;
                parsed.primary = Some(b.item_id(version != 0)?);
            }
            b"iinf" => parse_iinf(body, &mut parsed)?,
            b"iloc" => parse_iloc(body, &mut parsed)?,
            b"iprp" => {
                for (kind, body) in child_boxes(body, "iprp")? {
                    match &kind {
                        b"ipco" => parsed.properties = child_boxes(body, "ipco")?,
                        b"ipma" => parse_ipma(body, &mut parsed)?,
                        _ => {}
                    }
                }
            }
            b"iref" => parse_iref(body, &mut parsed)?,
            b"idat" => parsed.idat = Some(body),
            _ => {}
        }
    }
    Ok(parsed)
}

fn parse_iinf(body: &[u8], parsed: &mut Meta<'_>) -> Result<(), String> {
    let mut b = Bytes::new(body, "iinf");
    let version = b.u8()?;
    b.take(3)?;
    // The entry count is redundant with the boxes that follow; the boxes are what is read.
    b.take(if version == 0 { 2 } else { 4 })?;
    for (kind, entry) in child_boxes(b.rest(), "iinf")? {
        if &kind != b"infe" {
            continue;
        }
        let mut e = Bytes::new(entry, "infe");
        let version = e.u8()?;
        e.take(3)?;
        // Versions 0 and 1 predate item types; HEIF requires version 2 or 3.
        if version < 2 {
            continue;
        }
        let id = e.item_id(version >= 3)?;
        e.take(2)?; // protection index
        let item_type = e.fourcc()?;
        parsed.item_types.insert(id, item_type);
        parsed.item_order.push(id);
    }
    Ok(())
}

fn parse_iloc(body: &[u8], parsed: &mut Meta<'_>) -> Result<(), String> {
    let mut b = Bytes::new(body, "iloc");
    let version = b.u8()?;
    b.take(3)?;
    let sizes = b.u8()?;
    let (offset_size, length_size) = (sizes >> 4, sizes & 0x0F);
    let sizes = b.u8()?;
    let base_offset_size = sizes >> 4;
    let index_size = if version >= 1 { sizes & 0x0F } else { 0 };
    for (name, size) in [
        ("offset", offset_size),
        ("length", length_size),
        ("base offset", base_offset_size),
        ("index", index_size),
    ] {
        if !matches!(size, 0 | 4 | 8) {
            return Err(format!(
                "damaged HEIF: iloc {name} size is {size}, expected 0, 4 or 8"
            ));
        }
    }
    let item_count = if version < 2 {
        u32::from(b.u16()?)
    } else {
        b.u32()?
    };
    let mut total_extents = 0usize;
    for _ in 0..item_count {
        let id = b.item_id(version >= 2)?;
        let construction_method = if version >= 1 { b.u16()? & 0x0F } else { 0 };
        let data_reference_index = b.u16()?;
        let base = b.uint(base_offset_size)?;
        let extent_count = b.u16()?;
        total_extents += usize::from(extent_count);
        if total_extents > MAX_EXTENTS {
            return Err(format!(
                "damaged HEIF: iloc declares more than {MAX_EXTENTS} extents"
            ));
        }
        let mut extents = Vec::new();
        for _ in 0..extent_count {
            if index_size > 0 {
                b.uint(index_size)?;
            }
            let offset = b.uint(offset_size)?;
            let length = b.uint(length_size)?;
            let Some(absolute) = base.checked_add(offset) else {
                return Err(format!(
                    "damaged HEIF: item {id} has an extent offset past 2^64"
                ));
            };
            extents.push((absolute, length));
        }
        parsed.locations.insert(
            id,
            Location {
                construction_method,
                data_reference_index,
                extents,
            },
        );
    }
    Ok(())
}

fn parse_ipma(body: &[u8], parsed: &mut Meta<'_>) -> Result<(), String> {
    let mut b = Bytes::new(body, "ipma");
    let version = b.u8()?;
    let flags = b.take(3)?;
    let wide_index = flags[2] & 1 == 1;
    let entry_count = b.u32()?;
    for _ in 0..entry_count {
        let id = b.item_id(version >= 1)?;
        let count = b.u8()?;
        let entry = parsed.associations.entry(id).or_default();
        for _ in 0..count {
            // The top bit marks an essential property; the rest is the 1-based index.
            let index = if wide_index {
                b.u16()? & 0x7FFF
            } else {
                u16::from(b.u8()? & 0x7F)
            };
            entry.push(index);
        }
    }
    Ok(())
}

fn parse_iref(body: &[u8], parsed: &mut Meta<'_>) -> Result<(), String> {
    let mut b = Bytes::new(body, "iref");
    let version = b.u8()?;
    b.take(3)?;
    for (kind, reference) in child_boxes(b.rest(), "iref")? {
        if &kind != b"cdsc" {
            continue;
        }
        let mut r = Bytes::new(reference, "cdsc");
        let from = r.item_id(version != 0)?;
        let count = r.u16()?;
        for _ in 0..count {
            let to = r.item_id(version != 0)?;
            parsed.describes.entry(from).or_default().push(to);
        }
    }
    Ok(())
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
