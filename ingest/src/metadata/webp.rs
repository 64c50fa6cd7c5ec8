//! WebP: the RIFF chunks, the size from VP8X (the canvas) or from the VP8/VP8L bitstream
//! header, and EXIF from the EXIF chunk.

use std::io::{Read, Seek};

use curator_schema::MediaMetadata;

use super::source::Source;
use super::{MAX_METADATA_BLOCK, exif, fourcc, set_dimensions};

pub(super) fn describe<R: Read + Seek>(
    src: &mut Source<'_, R>,
    meta: &mut MediaMetadata,
) -> Result<(), String> {
    let len = src.len();
    let mut riff = [0u8; 4];
    src.read_at(4, &mut riff)?;
    let declared_end = 8 + u64::from(u32::from_le_bytes(riff));
    // A file cut short is an error, but the chunks that are there are still read first.
    let truncated = (declared_end > len).then(|| {
        format!("truncated WebP: the RIFF header declares {declared_end} bytes, the file has {len}")
    });
    let riff_end = declared_end.min(len);
    let mut canvas: Option<(u32, u32)> = None;
    let mut bitstream: Option<(u32, u32)> = None;
    let mut has_image = false;
    let mut exif_data: Option<Vec<u8>> = None;
    let mut pos: u64 = 12;
    // Each chunk takes at least 8 bytes, so the walk ends after riff_end / 8 chunks.
    let result = loop {
        // A RIFF header may declare fewer bytes than its own 12: nothing to walk then.
        if riff_end.saturating_sub(pos) < 8 {
            break Ok(());
        }
        let mut header = [0u8; 8];
        src.read_at(pos, &mut header)?;
        let kind: [u8; 4] = [header[0], header[1], header[2], header[3]];
        let size = u64::from(u32::from_le_bytes([
            header[4], header[5], header[6], header[7],
        ]));
        let data_at = pos + 8;
        if riff_end - data_at < size {
            break Err(format!(
                "truncated WebP: the {} chunk at byte {pos} declares {size} bytes but only {} remain",
                fourcc(&kind),
                riff_end - data_at
            ));
        }
        match &kind {
            b"VP8X" if size >= 10 => {
                let mut data = [0u8; 10];
                src.read_at(data_at, &mut data)?;
                let width = 1 + u32::from_le_bytes([data[4], data[5], data[6], 0]);
                let height = 1 + u32::from_le_bytes([data[7], data[8], data[9], 0]);
                canvas = Some((width, height));
            }
            b"VP8 " if size >= 10 => {
                has_image = true;
                let mut data = [0u8; 10];
                src.read_at(data_at, &mut data)?;
                // A key frame (bit 0 clear) carries the start code 9D 01 2A and the size.
                if data[0] & 1 == 0 && data[3..6] == [0x9D, 0x01, 0x2A] {
                    let width = u32::from(u16::from_le_bytes([data[6], data[7]]) & 0x3FFF);
                    let height = u32::from(u16::from_le_bytes([data[8], data[9]]) & 0x3FFF);
                    bitstream.get_or_insert((width, height));
                } else {
                    meta.warnings.push(format!(
                        "VP8 chunk at byte {pos} does not start with a key frame header"
                    ));
                }
            }
            b"VP8L" if size >= 5 => {
                has_image = true;
                let mut data = [0u8; 5];
                src.read_at(data_at, &mut data)?;
                if data[0] == 0x2F {
                    let bits = u32::from_le_bytes([data[1], data[2], data[3], data[4]]);
                    bitstream.get_or_insert(((bits & 0x3FFF) + 1, ((bits >> 14) & 0x3FFF) + 1));
                } else {
                    meta.warnings.push(format!(
                        "VP8L chunk at byte {pos} has signature {:02x}, expected 2f",
                        data[0]
                    ));
                }
            }
            b"ANMF" => has_image = true,
            b"EXIF" if size > MAX_METADATA_BLOCK => {
                meta.warnings.push(format!(
                    "EXIF chunk at byte {pos} has {size} bytes, more than the {MAX_METADATA_BLOCK} read; ignored"
                ));
            }
            b"EXIF" if exif_data.is_none() => {
                let mut data = src.read_vec(data_at, size, MAX_METADATA_BLOCK)?;
                // Some writers keep the JPEG APP1 prefix; the WebP container says TIFF header.
                if data.starts_with(b"Exif\0\0") {
                    data.drain(..6);
                }
                exif_data = Some(data);
            }
            _ => {}
        }
        // Chunks are padded to an even size.
        pos = (data_at + size + (size & 1)).min(riff_end);
    };
    if let Some(data) = exif_data {
        exif::apply(data, meta);
    }
    // The canvas is the displayed size; a still without VP8X has only the bitstream's.
    let size = match canvas.or(bitstream) {
        Some((width, height)) => set_dimensions(meta, "WebP header", width, height),
        None => Err("not a valid WebP: no readable image size".to_owned()),
    };
    result?;
    if let Some(message) = truncated {
        return Err(message);
    }
    if !has_image {
        return Err("not a valid WebP: no image data (VP8, VP8L or ANMF chunk)".to_owned());
    }
    size
}
