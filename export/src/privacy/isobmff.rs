//! MP4, QuickTime and 3GP (ISO base media files): metadata boxes are blanked in place.
//!
//! Sample tables address the media data by absolute file offsets (`stco`, `co64`), so no box
//! may move or change size. A box to remove keeps its size, has its type rewritten to `free`
//! and its payload zeroed: readers skip it as padding, and its text is gone. The output is the
//! input with some bytes changed, of the same length.
//!
//! The walk follows a fixed shape (file → `moov` → `trak` → `udta` → `meta` → `ilst`, and
//! `trak` → `mdia` → `minf` → `stbl` → `stsd`), so it never recurses; every box size is checked
//! against its container before use (64-bit sizes, and size 0 meaning "to the end").

use std::ops::Range;

use super::{Category, PrivacyError, PrivacyReport, classify_name};

/// The cleaned file and the byte ranges of the boxes that were blanked (each a whole box,
/// header included; only the type and the payload change inside it).
#[derive(Debug)]
pub(super) struct Patched {
    pub bytes: Vec<u8>,
    pub blanked: Vec<Range<usize>>,
}

/// User-data boxes released: make, model, software, encoder and date. The `meta` box inside
/// `udta` is walked, not kept whole.
const SAFE_USER_DATA: [&[u8; 4]; 6] = [
    b"\xa9mak", b"\xa9mod", b"\xa9swr", b"\xa9too", b"\xa9day", b"tsel",
];

/// Top-level boxes kept as they are: file type, media data, fragments and their indexes.
/// Any other top-level box that holds no media data is blanked.
const TOP_LEVEL_KEPT: [&[u8; 4]; 12] = [
    b"ftyp", b"mdat", b"wide", b"pdin", b"moof", b"mfra", b"styp", b"sidx", b"ssix", b"prft",
    b"emsg", b"pnot",
];

/// Children of `moov` kept as they are (besides `trak`, which is walked): the movie header,
/// fragment defaults, object descriptors, protection and display settings.
const MOVIE_KEPT: [&[u8; 4]; 8] = [
    b"mvhd", b"mvex", b"iods", b"pssh", b"ipmc", b"ctab", b"clip", b"rmra",
];

/// Children of `trak` kept as they are: the track header, edits, media, references, aperture
/// and layout settings.
const TRACK_KEPT: [&[u8; 4]; 13] = [
    b"tkhd", b"edts", b"mdia", b"tref", b"tapt", b"trgr", b"load", b"imap", b"matt", b"clip",
    b"txas", b"prfl", b"kmat",
];

/// Metadata items (QuickTime keys, or iTunes-style four-character item types) released.
const SAFE_ITEMS: [&str; 13] = [
    "com.apple.quicktime.make",
    "com.apple.quicktime.model",
    "com.apple.quicktime.software",
    "com.apple.quicktime.creationdate",
    "com.android.version",
    "com.android.manufacturer",
    "com.android.model",
    "com.android.capture.fps",
    "©mak",
    "©mod",
    "©swr",
    "©too",
    "©day",
];

/// The UUID under which XMP is stored in ISO base media files.
const XMP_UUID: [u8; 16] = [
    0xbe, 0x7a, 0xcf, 0xcb, 0x97, 0xa9, 0x42, 0xe8, 0x9c, 0x71, 0x99, 0x94, 0x91, 0xe3, 0xaf, 0xac,
];

#[derive(Debug, Clone, Copy)]
pub(super) struct BoxRef {
    pub(super) start: usize,
    pub(super) body: usize,
    pub(super) end: usize,
    pub(super) kind: [u8; 4],
}

impl BoxRef {
    pub(super) fn is(&self, kind: &[u8; 4]) -> bool {
        &self.kind == kind
    }
}

fn damaged(detail: String) -> PrivacyError {
    PrivacyError::Damaged {
        format: "video",
        detail,
    }
}

/// The boxes inside `range`. Fewer than 8 bytes left cannot hold a box header: QuickTime ends
/// user data with 4 zero bytes and some writers pad, so they are ignored. At the top level a
/// cut-off `mdat` (the usual shape of a truncated recording) is taken to end with the file.
/// Size 0 ("to the end of the file") is accepted at the top level only.
pub(super) fn children(
    input: &[u8],
    range: Range<usize>,
    top_level: bool,
) -> Result<Vec<BoxRef>, String> {
    let mut boxes = Vec::new();
    let mut pos = range.start;
    while range.end - pos >= 8 {
        let kind = [
            input[pos + 4],
            input[pos + 5],
            input[pos + 6],
            input[pos + 7],
        ];
        let size32 =
            u32::from_be_bytes([input[pos], input[pos + 1], input[pos + 2], input[pos + 3]]);
        let left = range.end - pos;
        let (size, header) = match size32 {
            // "To the end of the file" is only meaningful for the last top-level box; inside
            // a container it would hide the boxes after it from the walk.
            0 if top_level => (left as u64, 8),
            0 => {
                return Err(format!(
                    "box {} at byte {pos} declares size 0 inside a container",
                    fourcc(kind)
                ));
            }
            1 => {
                let Some(bytes) = input.get(pos + 8..pos + 16).filter(|_| left >= 16) else {
                    return Err(format!(
                        "box {} at byte {pos} is cut off in its 64-bit size",
                        fourcc(kind)
                    ));
                };
                (u64::from_be_bytes(bytes.try_into().expect("8 bytes")), 16)
            }
            n => (u64::from(n), 8),
        };
        if size < header as u64 {
            return Err(format!(
                "box {} at byte {pos} declares {size} bytes, less than its {header}-byte header",
                fourcc(kind)
            ));
        }
        let size = match usize::try_from(size) {
            Ok(size) if size <= left => size,
            _ if top_level && &kind == b"mdat" => left,
            _ => {
                return Err(format!(
                    "box {} at byte {pos} declares {size} bytes but only {left} remain in its container",
                    fourcc(kind)
                ));
            }
        };
        boxes.push(BoxRef {
            start: pos,
            body: pos + header,
            end: pos + size,
            kind,
        });
        pos += size;
    }
    Ok(boxes)
}

/// A four-character code as people write it (`©xyz`): bytes are read as Latin-1, and the
/// unprintable ones written as `\xNN`.
pub(super) fn fourcc(kind: [u8; 4]) -> String {
    let mut out = String::new();
    for b in kind {
        match b {
            0x20..=0x7e | 0xa0..=0xff => out.push(char::from(b)),
            _ => out.push_str(&format!("\\x{b:02x}")),
        }
    }
    out
}

struct Walk<'a> {
    input: &'a [u8],
    report: &'a mut PrivacyReport,
    blank: Vec<BoxRef>,
    /// Every chunk offset of every track: media data that must not be zeroed even if a
    /// writer put it inside a `free` box.
    chunk_offsets: Vec<u64>,
}

pub(super) fn strip(
    input: &[u8],
    report: &mut PrivacyReport,
) -> Result<Option<Patched>, PrivacyError> {
    let top = children(input, 0..input.len(), true).map_err(damaged)?;
    if !top.iter().any(|b| b.is(b"moov")) {
        return Err(damaged(
            "no moov box: not a playable MP4, QuickTime or 3GP file".to_owned(),
        ));
    }
    let mut walk = Walk {
        input,
        report,
        blank: Vec::new(),
        chunk_offsets: Vec::new(),
    };
    // The tracks are checked first: a refused file needs no walk, and the chunk offsets tell
    // which top-level boxes hold media data.
    for moov in top.iter().filter(|b| b.is(b"moov")) {
        walk.check_tracks(*moov)?;
    }
    for b in top {
        match &b.kind {
            b"moov" => walk.moov(b)?,
            b"meta" => walk.meta(b, ""),
            b"udta" => walk.user_data(b, ""),
            b"uuid" => walk.remove(b, uuid_name(input, b), Category::Other, "top level"),
            kind if TOP_LEVEL_KEPT.contains(&kind) => {}
            _ if walk.holds_media(b) => {}
            // Stale bytes in top-level padding are often an old `moov`, metadata included.
            b"free" | b"skip" => walk.padding(b, "top level"),
            _ => walk.remove(b, fourcc(b.kind), Category::Other, "top level"),
        }
    }
    if walk.blank.is_empty() {
        return Ok(None);
    }
    let mut blanked = walk.blank;
    blanked.sort_by_key(|b| b.start);
    let mut bytes = input.to_vec();
    for b in &blanked {
        bytes[b.start + 4..b.start + 8].copy_from_slice(b"free");
        bytes[b.body..b.end].fill(0);
    }
    Ok(Some(Patched {
        bytes,
        blanked: blanked.iter().map(|b| b.start..b.end).collect(),
    }))
}

impl Walk<'_> {
    fn remove(&mut self, b: BoxRef, field: String, category: Category, location: &str) {
        self.report.push(field, category, location);
        self.blank.push(b);
    }

    /// A `free` or `skip` box holds nothing by definition; non-zero bytes in one are left-overs
    /// of an earlier edit and are zeroed.
    fn padding(&mut self, b: BoxRef, location: &str) {
        if self.input[b.body..b.end].iter().any(|&x| x != 0) {
            self.remove(b, fourcc(b.kind), Category::Other, location);
        }
    }

    /// Whether a chunk of some track starts inside `b`.
    fn holds_media(&self, b: BoxRef) -> bool {
        let range = b.start as u64..b.end as u64;
        self.chunk_offsets
            .iter()
            .any(|offset| range.contains(offset))
    }

    fn check_tracks(&mut self, moov: BoxRef) -> Result<(), PrivacyError> {
        let boxes = children(self.input, moov.body..moov.end, false)
            .map_err(|e| damaged(format!("moov: {e}")))?;
        if boxes.iter().any(|b| b.is(b"cmov")) {
            return Err(damaged(
                "the movie header is compressed (cmov), so its metadata cannot be inspected"
                    .to_owned(),
            ));
        }
        for (index, trak) in boxes.iter().filter(|b| b.is(b"trak")).enumerate() {
            self.check_track_media(*trak, index + 1)?;
        }
        Ok(())
    }

    fn moov(&mut self, moov: BoxRef) -> Result<(), PrivacyError> {
        let boxes = children(self.input, moov.body..moov.end, false)
            .map_err(|e| damaged(format!("moov: {e}")))?;
        let mut track = 0;
        for b in boxes {
            match &b.kind {
                b"udta" => self.user_data(b, "moov"),
                b"meta" => self.meta(b, "moov"),
                b"trak" => {
                    track += 1;
                    self.track(b, track)?;
                }
                b"uuid" => self.remove(b, uuid_name(self.input, b), Category::Other, "moov"),
                b"free" | b"skip" => self.padding(b, "moov"),
                kind if MOVIE_KEPT.contains(&kind) => {}
                _ => self.remove(b, fourcc(b.kind), Category::Other, "moov"),
            }
        }
        Ok(())
    }

    fn track(&mut self, trak: BoxRef, index: usize) -> Result<(), PrivacyError> {
        let path = format!("moov/trak[{index}]");
        let boxes = children(self.input, trak.body..trak.end, false)
            .map_err(|e| damaged(format!("{path}: {e}")))?;
        for b in boxes {
            match &b.kind {
                b"udta" => self.user_data(b, &path),
                b"meta" => self.meta(b, &path),
                b"uuid" => self.remove(b, uuid_name(self.input, b), Category::Other, &path),
                b"free" | b"skip" => self.padding(b, &path),
                kind if TRACK_KEPT.contains(&kind) => {}
                _ => self.remove(b, fourcc(b.kind), Category::Other, &path),
            }
        }
        Ok(())
    }

    /// Refuses a track whose samples are positions, and notes the track's chunk offsets.
    fn check_track_media(&mut self, trak: BoxRef, index: usize) -> Result<(), PrivacyError> {
        let path = format!("moov/trak[{index}]");
        let Some(stbl) = self.descend(trak, &[b"mdia", b"minf", b"stbl"], &path)? else {
            return Ok(());
        };
        let tables = children(self.input, stbl.body..stbl.end, false)
            .map_err(|e| damaged(format!("{path}/mdia/minf/stbl: {e}")))?;
        for table in tables {
            match &table.kind {
                b"stsd" => self.check_sample_entries(table, index, &path)?,
                b"stco" => self.read_chunk_offsets(table, 4),
                b"co64" => self.read_chunk_offsets(table, 8),
                _ => {}
            }
        }
        Ok(())
    }

    /// The box reached from `from` through the first child of each type in `route`, if all
    /// are there.
    fn descend(
        &self,
        from: BoxRef,
        route: &[&[u8; 4]],
        path: &str,
    ) -> Result<Option<BoxRef>, PrivacyError> {
        let mut at = from;
        for kind in route {
            let boxes = children(self.input, at.body..at.end, false)
                .map_err(|e| damaged(format!("{path}: {e}")))?;
            match boxes.into_iter().find(|b| b.is(kind)) {
                Some(b) => at = b,
                None => return Ok(None),
            }
        }
        Ok(Some(at))
    }

    fn check_sample_entries(
        &self,
        stsd: BoxRef,
        index: usize,
        path: &str,
    ) -> Result<(), PrivacyError> {
        // stsd: version and flags, entry count, then the entries as boxes.
        let first = (stsd.body + 8).min(stsd.end);
        let entries = children(self.input, first..stsd.end, false)
            .map_err(|e| damaged(format!("{path}/mdia/minf/stbl/stsd: {e}")))?;
        for entry in entries {
            let what = match &entry.kind {
                b"gpmd" => "GPS data",
                b"camm" => "camera motion and GPS data",
                b"mebx"
                    if contains_ignoring_case(&self.input[entry.body..entry.end], b"location") =>
                {
                    "location metadata"
                }
                _ => continue,
            };
            return Err(PrivacyError::TimedMetadata {
                track: index,
                entry: fourcc(entry.kind),
                what,
            });
        }
        Ok(())
    }

    fn read_chunk_offsets(&mut self, table: BoxRef, width: usize) {
        let body = &self.input[table.body..table.end];
        let Some(count) = body.get(4..8) else { return };
        let count = u32::from_be_bytes(count.try_into().expect("4 bytes")) as usize;
        let offsets = body
            .get(8..)
            .unwrap_or_default()
            .chunks_exact(width)
            .take(count);
        self.chunk_offsets.extend(offsets.map(|o| match width {
            4 => u64::from(u32::from_be_bytes(o.try_into().expect("4 bytes"))),
            _ => u64::from_be_bytes(o.try_into().expect("8 bytes")),
        }));
    }

    fn user_data(&mut self, udta: BoxRef, parent: &str) {
        let path = if parent.is_empty() {
            "udta".to_owned()
        } else {
            format!("{parent}/udta")
        };
        let Ok(boxes) = children(self.input, udta.body..udta.end, false) else {
            // What cannot be walked cannot be vouched for.
            let location = if parent.is_empty() {
                "top level"
            } else {
                parent
            };
            self.remove(udta, "udta".to_owned(), Category::Other, location);
            return;
        };
        for b in boxes {
            match &b.kind {
                b"meta" => self.meta(b, &path),
                b"free" | b"skip" => self.padding(b, &path),
                kind if SAFE_USER_DATA.contains(&kind) => {}
                b"XMP_" => self.remove(b, "XMP".to_owned(), Category::Other, &path),
                b"uuid" => self.remove(b, uuid_name(self.input, b), Category::Other, &path),
                // GoPro's camera serial (hash) and lens serial.
                b"CAME" | b"LENS" => self.remove(b, fourcc(b.kind), Category::Serial, &path),
                _ => {
                    let field = fourcc(b.kind);
                    let category = classify_name(&field);
                    self.remove(b, field, category, &path);
                }
            }
        }
    }

    /// A `meta` box: QuickTime's (children right after the header) or ISO's (a full box, with
    /// 4 bytes of version and flags first). Its `hdlr` and `keys` stay; its items are judged.
    fn meta(&mut self, meta: BoxRef, parent: &str) {
        let path = if parent.is_empty() {
            "meta".to_owned()
        } else {
            format!("{parent}/meta")
        };
        let quicktime = self.input.get(meta.body + 4..meta.body + 8) == Some(b"hdlr");
        let first = if quicktime {
            meta.body
        } else {
            (meta.body + 4).min(meta.end)
        };
        let Ok(boxes) = children(self.input, first..meta.end, false) else {
            let location = if parent.is_empty() {
                "top level"
            } else {
                parent
            };
            self.remove(meta, "meta".to_owned(), Category::Other, location);
            return;
        };
        let keys = boxes
            .iter()
            .find(|b| b.is(b"keys"))
            .map(|b| parse_keys(&self.input[b.body..b.end]));
        for b in boxes {
            match &b.kind {
                b"hdlr" | b"keys" => {}
                b"ilst" => self.items(b, keys.as_ref(), &path),
                b"free" | b"skip" => self.padding(b, &path),
                b"uuid" => self.remove(b, uuid_name(self.input, b), Category::Other, &path),
                b"xml " | b"XMP_" => self.remove(b, "XMP".to_owned(), Category::Other, &path),
                _ => {
                    let field = fourcc(b.kind);
                    let category = classify_name(&field);
                    self.remove(b, field, category, &path);
                }
            }
        }
    }

    /// The items of an `ilst`. With a `keys` box, an item's type is the 1-based index of its
    /// key; without one it is a four-character code.
    fn items(&mut self, ilst: BoxRef, keys: Option<&Option<Vec<String>>>, meta_path: &str) {
        let path = format!("{meta_path}/ilst");
        let Ok(boxes) = children(self.input, ilst.body..ilst.end, false) else {
            self.remove(ilst, "ilst".to_owned(), Category::Other, meta_path);
            return;
        };
        for b in boxes {
            if b.is(b"free") || b.is(b"skip") {
                self.padding(b, &path);
                continue;
            }
            let name = match keys {
                Some(keys) => {
                    let index = u32::from_be_bytes(b.kind) as usize;
                    let key = keys.as_ref().and_then(|k| k.get(index.wrapping_sub(1)));
                    match key {
                        Some(key) => key.clone(),
                        None => format!("key #{index}"),
                    }
                }
                None => fourcc(b.kind),
            };
            if !SAFE_ITEMS.contains(&name.as_str()) {
                let category = classify_name(&name);
                self.remove(b, name, category, &path);
            }
        }
    }
}

/// The key names of a QuickTime `keys` box (version and flags, count, then entries of size,
/// namespace and name), or `None` if it is damaged, in which case no item can be named and
/// none is kept.
fn parse_keys(body: &[u8]) -> Option<Vec<String>> {
    let count = u32::from_be_bytes(body.get(4..8)?.try_into().ok()?) as usize;
    let mut pos = 8;
    let mut keys = Vec::new();
    for _ in 0..count {
        let size = u32::from_be_bytes(body.get(pos..pos + 4)?.try_into().ok()?) as usize;
        if size < 8 {
            return None;
        }
        let name = body.get(pos + 8..pos.checked_add(size)?)?;
        keys.push(String::from_utf8_lossy(name).into_owned());
        pos += size;
    }
    Some(keys)
}

fn uuid_name(input: &[u8], b: BoxRef) -> String {
    match input
        .get(b.body..b.body + 16)
        .filter(|_| b.body + 16 <= b.end)
    {
        Some(uuid) if uuid == XMP_UUID => "XMP".to_owned(),
        Some(uuid) => format!(
            "uuid {}",
            uuid.iter().map(|x| format!("{x:02x}")).collect::<String>()
        ),
        None => "uuid".to_owned(),
    }
}

fn contains_ignoring_case(haystack: &[u8], needle: &[u8]) -> bool {
    haystack
        .windows(needle.len())
        .any(|w| w.eq_ignore_ascii_case(needle))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn boxed(kind: &[u8; 4], body: &[u8]) -> Vec<u8> {
        let mut out = ((body.len() + 8) as u32).to_be_bytes().to_vec();
        out.extend_from_slice(kind);
        out.extend_from_slice(body);
        out
    }

    fn concat(parts: &[Vec<u8>]) -> Vec<u8> {
        parts.concat()
    }

    fn item(index: u32, text: &str) -> Vec<u8> {
        let mut data = vec![0, 0, 0, 1, 0, 0, 0, 0];
        data.extend_from_slice(text.as_bytes());
        boxed(&index.to_be_bytes(), &boxed(b"data", &data))
    }

    fn keys(names: &[&str]) -> Vec<u8> {
        let mut body = vec![0, 0, 0, 0];
        body.extend_from_slice(&(names.len() as u32).to_be_bytes());
        for name in names {
            body.extend_from_slice(&((name.len() + 8) as u32).to_be_bytes());
            body.extend_from_slice(b"mdta");
            body.extend_from_slice(name.as_bytes());
        }
        boxed(b"keys", &body)
    }

    /// A small file: ftyp, mdat, then a moov with user data and QuickTime keys.
    fn sample() -> Vec<u8> {
        let udta = boxed(
            b"udta",
            &concat(&[
                boxed(b"\xa9xyz", b"\x00\x12\x15\xc7+51.4169-000.0806/"),
                boxed(b"\xa9mak", b"\x00\x05\x15\xc7Acme!"),
                boxed(b"auth", b"\x00\x00\x00\x00\x15\xc7Jane"),
                vec![0, 0, 0, 0],
            ]),
        );
        let meta = boxed(
            b"meta",
            &concat(&[
                boxed(b"hdlr", &[0; 25]),
                keys(&[
                    "com.apple.quicktime.location.ISO6709",
                    "com.apple.quicktime.model",
                ]),
                boxed(
                    b"ilst",
                    &concat(&[item(1, "+32.0929+034.8620/"), item(2, "Phone 6")]),
                ),
            ]),
        );
        let moov = boxed(b"moov", &concat(&[boxed(b"mvhd", &[0; 100]), udta, meta]));
        concat(&[
            boxed(b"ftyp", b"isom\0\0\0\0isom"),
            boxed(b"mdat", b"media bytes"),
            moov,
        ])
    }

    #[test]
    fn metadata_boxes_become_zeroed_free_boxes_of_the_same_size() {
        let input = sample();
        let mut report = PrivacyReport::default();
        let patched = strip(&input, &mut report).unwrap().expect("changed");
        let fields: Vec<_> = report
            .removed
            .iter()
            .map(|r| (r.field.as_str(), r.category, r.location.as_str()))
            .collect();
        assert_eq!(
            fields,
            [
                ("©xyz", Category::Gps, "moov/udta"),
                ("auth", Category::Owner, "moov/udta"),
                (
                    "com.apple.quicktime.location.ISO6709",
                    Category::Gps,
                    "moov/meta/ilst"
                ),
            ]
        );
        let out = &patched.bytes;
        assert_eq!(out.len(), input.len());
        let text = |bytes: &[u8], needle: &str| {
            bytes.windows(needle.len()).any(|w| w == needle.as_bytes())
        };
        for gone in ["+51.4169", "+32.0929", "Jane"] {
            assert!(text(&input, gone) && !text(out, gone), "{gone}");
        }
        for kept in [
            "Acme!",
            "Phone 6",
            "media bytes",
            "com.apple.quicktime.model",
        ] {
            assert!(text(out, kept), "{kept}");
        }
        // Only bytes inside the blanked boxes changed.
        for (at, (a, b)) in input.iter().zip(out).enumerate() {
            if a != b {
                assert!(
                    patched.blanked.iter().any(|r| r.contains(&at)),
                    "byte {at} changed"
                );
            }
        }
        assert_eq!(patched.blanked.len(), report.removed.len());
        let mut again = PrivacyReport::default();
        assert!(
            strip(out, &mut again).unwrap().is_none(),
            "{:?}",
            again.removed
        );
    }

    #[test]
    fn a_clean_file_is_left_alone() {
        let moov = boxed(b"moov", &boxed(b"mvhd", &[0; 100]));
        let input = concat(&[
            boxed(b"ftyp", b"mp42\0\0\0\0"),
            moov,
            boxed(b"free", &[0; 16]),
        ]);
        assert!(
            strip(&input, &mut PrivacyReport::default())
                .unwrap()
                .is_none()
        );
    }

    #[test]
    fn a_timed_location_track_is_refused() {
        let entry = boxed(
            b"mebx",
            &concat(&[
                vec![0; 8],
                boxed(b"keys", b"mdtacom.apple.quicktime.location.ISO6709"),
            ]),
        );
        let mut stsd_body = vec![0, 0, 0, 0, 0, 0, 0, 1];
        stsd_body.extend_from_slice(&entry);
        let stbl = boxed(b"stbl", &boxed(b"stsd", &stsd_body));
        let trak = boxed(b"trak", &boxed(b"mdia", &boxed(b"minf", &stbl)));
        let input = concat(&[boxed(b"ftyp", b"qt  \0\0\0\0"), boxed(b"moov", &trak)]);
        let error = strip(&input, &mut PrivacyReport::default()).unwrap_err();
        assert!(matches!(
            error,
            PrivacyError::TimedMetadata { track: 1, .. }
        ));
        assert_eq!(
            error.to_string(),
            "track 1 carries timed location metadata in `mebx` samples inside the media data, \
             which cannot be removed without rewriting the media"
        );
    }

    #[test]
    fn damaged_boxes_are_errors_or_blanked_never_panics() {
        let input = sample();
        for len in 0..input.len() {
            let _ = strip(&input[..len], &mut PrivacyReport::default());
        }
        for at in 0..input.len() {
            for value in [0x00, 0x01, 0x07, 0x80, 0xff] {
                let mut bad = input.clone();
                bad[at] = value;
                let mut report = PrivacyReport::default();
                if let Ok(patched) = strip(&bad, &mut report) {
                    let out = patched.map_or(bad.clone(), |p| p.bytes);
                    assert_eq!(out.len(), bad.len());
                    for gone in ["+51.4169", "+32.0929"] {
                        let still = out.windows(gone.len()).any(|w| w == gone.as_bytes());
                        assert!(!still, "byte {at} = {value:#x}: {gone} kept");
                    }
                }
            }
        }
        let error = strip(b"\0\0\0\x10ftypisom", &mut PrivacyReport::default()).unwrap_err();
        assert!(
            error
                .to_string()
                .contains("declares 16 bytes but only 12 remain"),
            "{error}"
        );
    }
}
