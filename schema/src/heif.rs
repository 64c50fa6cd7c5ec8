//! The `meta` box of a HEIF file (HEIC, AVIF): the primary item (`pitm`), the items' types
//! (`iinf`/`infe`, with a `mime` item's content type), their locations (`iloc`), their
//! properties (`iprp`/`ipco`/`ipma`) and references (`iref`), and `idat`. Every read is
//! bounds-checked and every count capped, so hostile bytes give an error, never a panic.
//!
//! Shared by the metadata reader (`curator-ingest`, which reads the size and the EXIF item) and
//! the privacy stripper (`curator-export`, which rewrites the EXIF and XMP items in place): what
//! the reader finds is what the stripper cleans.

use std::collections::HashMap;

/// Extents over all items; a grid of 1,000 tiles has 1,000. An `iloc` with zero-sized fields
/// could otherwise declare billions of extents in a few bytes.
const MAX_EXTENTS: usize = 100_000;

/// A box or item type.
pub type FourCc = [u8; 4];

/// A four-character code as text, unprintable bytes as `\xNN`.
pub fn fourcc(code: &[u8]) -> String {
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

/// Whether `bytes` start like an ISO-BMFF image whose pixels libheif reads: an `ftyp` box
/// naming a HEIF brand (HEVC, AVIF or the generic MIAF/HEIF brands) as its major brand or
/// among its compatible ones. Videos (MP4, QuickTime) name none of them.
pub fn is_heif(bytes: &[u8]) -> bool {
    const BRANDS: [&[u8; 4]; 9] = [
        b"heic", b"heix", b"heim", b"heis", b"mif1", b"mif2", b"miaf", b"avif", b"avis",
    ];
    let Some(header) = bytes.get(..8) else {
        return false;
    };
    if &header[4..8] != b"ftyp" {
        return false;
    }
    let size = u32::from_be_bytes([header[0], header[1], header[2], header[3]]) as usize;
    let Some(ftyp) = bytes.get(8..size.max(8)) else {
        return false;
    };
    // Major brand, minor version, then compatible brands.
    let major = ftyp.get(..4);
    let compatible = ftyp.get(8..).unwrap_or_default().chunks_exact(4);
    major
        .into_iter()
        .chain(compatible)
        .any(|brand| BRANDS.iter().any(|b| b.as_slice() == brand))
}

/// Why [`decode_rgb8`] gives no pixels.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum HeifDecodeError {
    /// The primary image is larger than the caller allows.
    TooLarge { width: u32, height: u32 },
    /// libheif cannot read the file or decode its pixels; its message, lower-case.
    Decode(String),
}

/// The primary image of a HEIF file decoded by the system libheif (the `libheif` feature),
/// upright (libheif applies the `irot`/`imir`/`clap` transforms), as 8-bit interleaved RGB:
/// `(width, height, pixels)`. An image wider or taller than `max_side`, or needing more than
/// `max_bytes`, is refused before any pixel is decoded. The one HEIF decoder: the SHORT checks,
/// the previews and the export renditions (through `curator-validate`) and the appearance
/// baseline (`curator-evaluate`) all decode here.
#[cfg(feature = "libheif")]
pub fn decode_rgb8(
    bytes: &[u8],
    max_side: u32,
    max_bytes: u64,
) -> Result<(u32, u32, Vec<u8>), HeifDecodeError> {
    use libheif_rs::{ColorSpace, HeifContext, LibHeif, RgbChroma};
    use std::sync::OnceLock;

    // libheif's own initialisation is counted; one handle for the process keeps it loaded.
    static LIBHEIF: OnceLock<LibHeif> = OnceLock::new();
    let lib = LIBHEIF.get_or_init(LibHeif::new);
    let heif_error = |e: libheif_rs::HeifError| HeifDecodeError::Decode(lower_first(&e.message));
    let context = HeifContext::read_from_bytes(bytes).map_err(heif_error)?;
    let handle = context.primary_image_handle().map_err(heif_error)?;
    let (width, height) = (handle.width(), handle.height());
    if width > max_side || height > max_side || u64::from(width) * u64::from(height) * 3 > max_bytes
    {
        return Err(HeifDecodeError::TooLarge { width, height });
    }
    let decoded = lib
        .decode(&handle, ColorSpace::Rgb(RgbChroma::Rgb), None)
        .map_err(heif_error)?;
    let short =
        || HeifDecodeError::Decode("libheif gave a pixel plane shorter than its size".into());
    let Some(plane) = decoded.planes().interleaved else {
        return Err(HeifDecodeError::Decode(
            "libheif gave no RGB pixel plane".into(),
        ));
    };
    if plane.storage_bits_per_pixel != 24 {
        return Err(HeifDecodeError::Decode(format!(
            "libheif gave {} bits a pixel, expected 24 (8-bit RGB)",
            plane.storage_bits_per_pixel
        )));
    }
    let row = plane.width as usize * 3;
    let mut pixels = Vec::with_capacity(row * plane.height as usize);
    for y in 0..plane.height as usize {
        let start = y * plane.stride;
        pixels.extend_from_slice(plane.data.get(start..start + row).ok_or_else(short)?);
    }
    Ok((plane.width, plane.height, pixels))
}

/// libheif's messages start with a capital and may end with a period or a line break; ours
/// do neither.
#[cfg(feature = "libheif")]
fn lower_first(message: &str) -> String {
    let message = message.trim().trim_end_matches('.');
    let mut chars = message.chars();
    match chars.next() {
        Some(first) => first.to_lowercase().chain(chars).collect(),
        None => String::new(),
    }
}

/// A reader over a box's bytes whose every read is bounds-checked.
#[derive(Debug)]
pub struct Bytes<'a> {
    data: &'a [u8],
    pos: usize,
    what: &'static str,
}

impl<'a> Bytes<'a> {
    pub fn new(data: &'a [u8], what: &'static str) -> Self {
        Bytes { data, pos: 0, what }
    }

    pub fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        if self.data.len() - self.pos < n {
            return Err(format!("damaged HEIF: the {} box ends early", self.what));
        }
        let slice = &self.data[self.pos..self.pos + n];
        self.pos += n;
        Ok(slice)
    }

    pub fn rest(&self) -> &'a [u8] {
        &self.data[self.pos..]
    }

    pub fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }

    pub fn u16(&mut self) -> Result<u16, String> {
        let b = self.take(2)?;
        Ok(u16::from_be_bytes([b[0], b[1]]))
    }

    pub fn u32(&mut self) -> Result<u32, String> {
        let b = self.take(4)?;
        Ok(u32::from_be_bytes([b[0], b[1], b[2], b[3]]))
    }

    pub fn fourcc(&mut self) -> Result<FourCc, String> {
        let b = self.take(4)?;
        Ok([b[0], b[1], b[2], b[3]])
    }

    /// An unsigned integer of 0, 4 or 8 bytes, as `iloc` sizes its fields.
    pub fn uint(&mut self, size: u8) -> Result<u64, String> {
        let b = self.take(usize::from(size))?;
        Ok(b.iter().fold(0u64, |n, &byte| (n << 8) | u64::from(byte)))
    }

    /// An item id: 16 bits in version 0 boxes, 32 bits after.
    pub fn item_id(&mut self, wide: bool) -> Result<u32, String> {
        if wide {
            self.u32()
        } else {
            self.u16().map(u32::from)
        }
    }
}

/// The child boxes packed in `data`, as (type, content).
pub fn child_boxes<'a>(data: &'a [u8], parent: &str) -> Result<Vec<(FourCc, &'a [u8])>, String> {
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
pub struct Location {
    /// 0: offsets in the file; 1: offsets in the `idat` box; 2: other items.
    pub construction_method: u16,
    /// 0: this file.
    pub data_reference_index: u16,
    /// (offset, length) pairs; base offset already added. Length 0 means "to the end".
    pub extents: Vec<(u64, u64)>,
}

/// What the `meta` box says, borrowing from its bytes.
#[derive(Debug, Default)]
pub struct Meta<'a> {
    pub primary: Option<u32>,
    pub item_types: HashMap<u32, FourCc>,
    /// The content type of each `mime` item (`application/rdf+xml` for XMP).
    pub content_types: HashMap<u32, String>,
    /// Item ids in the order `iinf` lists them, so that "the first EXIF item" is well defined.
    pub item_order: Vec<u32>,
    pub locations: HashMap<u32, Location>,
    pub properties: Vec<(FourCc, &'a [u8])>,
    pub associations: HashMap<u32, Vec<u16>>,
    /// `cdsc` references: item (such as EXIF) → the items it describes.
    pub describes: HashMap<u32, Vec<u32>>,
    /// The `idat` box's content, and where it starts in `meta_box` as given to [`parse_meta`].
    pub idat: Option<&'a [u8]>,
    pub idat_offset: Option<usize>,
}

/// Parses the content of a `meta` box (after its 8-byte header). `warnings` gets what was odd
/// but survivable.
pub fn parse_meta<'a>(meta_box: &'a [u8], warnings: &mut Vec<String>) -> Result<Meta<'a>, String> {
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
                    warnings.push(format!(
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
            b"idat" => {
                parsed.idat = Some(body);
                parsed.idat_offset = Some(body.as_ptr() as usize - meta_box.as_ptr() as usize);
            }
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
        if &item_type == b"mime" {
            // item_name, then content_type: both NUL-terminated strings.
            let rest = e.rest();
            let mut strings = rest.split(|&b| b == 0);
            strings.next();
            if let Some(content_type) = strings.next() {
                parsed
                    .content_types
                    .insert(id, String::from_utf8_lossy(content_type).into_owned());
            }
        }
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
