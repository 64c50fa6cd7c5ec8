//! PNG: the size from IHDR, EXIF from an eXIf chunk, and a walk over every chunk header to the
//! IEND chunk, seeking past the data, so that a file cut short is noticed without inflating it.

use std::io::{Read, Seek};

use curator_schema::MediaMetadata;

use super::source::Source;
use super::{MAX_METADATA_BLOCK, exif, fourcc, set_dimensions};

/// The PNG specification caps chunk lengths at 2^31 - 1.
const MAX_CHUNK: u64 = 0x7FFF_FFFF;

pub(super) fn describe<R: Read + Seek>(
    src: &mut Source<'_, R>,
    meta: &mut MediaMetadata,
) -> Result<(), String> {
    let len = src.len();
    let mut pos: u64 = 8;
    let mut first = true;
    let mut seen_idat = false;
    let mut exif_data: Option<Vec<u8>> = None;
    // Each chunk takes at least 12 bytes, so the walk ends after len / 12 chunks.
    let result = loop {
        if len - pos < 8 {
            break Err(format!(
                "truncated PNG: the file ends at byte {len} before the IEND chunk"
            ));
        }
        let mut header = [0u8; 8];
        src.read_at(pos, &mut header)?;
        let length = u64::from(u32::from_be_bytes([
            header[0], header[1], header[2], header[3],
        ]));
        let kind: [u8; 4] = [header[4], header[5], header[6], header[7]];
        if !kind.iter().all(u8::is_ascii_alphabetic) {
            break Err(format!(
                "damaged PNG: the chunk at byte {pos} has type \"{}\", expected four ASCII letters",
                fourcc(&kind)
            ));
        }
        if length > MAX_CHUNK {
            break Err(format!(
                "damaged PNG: the {} chunk at byte {pos} declares {length} bytes, more than the 2^31-1 allowed",
                fourcc(&kind)
            ));
        }
        let data_at = pos + 8;
        // Data plus the 4-byte CRC.
        if len - data_at < length + 4 {
            break Err(format!(
                "truncated PNG: the {} chunk at byte {pos} declares {length} bytes but only {} remain",
                fourcc(&kind),
                (len - data_at).saturating_sub(4)
            ));
        }
        if first {
            if &kind != b"IHDR" || length < 8 {
                break Err(format!(
                    "not a valid PNG: the first chunk is {} of {length} bytes, expected IHDR of 13",
                    fourcc(&kind)
                ));
            }
            let mut size = [0u8; 8];
            src.read_at(data_at, &mut size)?;
            let width = u32::from_be_bytes([size[0], size[1], size[2], size[3]]);
            let height = u32::from_be_bytes([size[4], size[5], size[6], size[7]]);
            if let Err(message) = set_dimensions(meta, "PNG header (IHDR)", width, height) {
                break Err(message);
            }
            first = false;
        }
        match &kind {
            b"IDAT" => seen_idat = true,
            b"eXIf" if exif_data.is_some() => {
                meta.warnings
                    .push(format!("second eXIf chunk at byte {pos} ignored"));
            }
            b"eXIf" if length > MAX_METADATA_BLOCK => {
                meta.warnings.push(format!(
                    "eXIf chunk at byte {pos} has {length} bytes, more than the {MAX_METADATA_BLOCK} read; ignored"
                ));
            }
            b"eXIf" => {
                let mut data = src.read_vec(data_at, length, MAX_METADATA_BLOCK)?;
                // Some writers keep the JPEG APP1 prefix; the PNG extension says TIFF header.
                if data.starts_with(b"Exif\0\0") {
                    data.drain(..6);
                }
                exif_data = Some(data);
            }
            b"IEND" => break Ok(()),
            _ => {}
        }
        pos = data_at + length + 4;
    };
    if let Some(data) = exif_data {
        exif::apply(data, meta);
    }
    result?;
    if !seen_idat {
        return Err("not a valid PNG: no image data (IDAT chunk) before IEND".to_owned());
    }
    Ok(())
}
