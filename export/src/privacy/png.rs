//! PNG: a walk over the chunks. The eXIf chunk is rebuilt with the safe EXIF tags; every text
//! chunk is dropped (tEXt, zTXt and iTXt hold XMP, author and copyright fields, and ImageMagick
//! hides whole EXIF blocks in them as "Raw profile" text). Critical chunks (the header, the
//! palette, the image data) and the standard ancillary chunks that describe the picture
//! (colour, gamma, transparency, resolution, animation) are copied as they are; any other
//! ancillary chunk (C2PA manifests, editors' private chunks, the old zxIf EXIF) is dropped, as
//! PNG allows a decoder to ignore it anyway.

use super::tiff::{self, Cleaned};
use super::{Category, PrivacyError, PrivacyReport, classify_name};

const SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];
/// The largest chunk length PNG allows (2^31 - 1).
const MAX_CHUNK: usize = 0x7fff_ffff;

/// Ancillary chunks released: colour space and gamma, transparency, background, histogram,
/// resolution and offsets, modification time, and the APNG animation chunks (whose `fdAT`
/// holds the frames' image data). Apple's `iDOT` says how to decode in parallel.
const SAFE_ANCILLARY: [&[u8; 4]; 22] = [
    b"bKGD", b"cHRM", b"cICP", b"cLLI", b"gAMA", b"hIST", b"iCCP", b"mDCV", b"pHYs", b"sBIT",
    b"sPLT", b"sRGB", b"tIME", b"tRNS", b"acTL", b"fcTL", b"fdAT", b"oFFs", b"pCAL", b"sCAL",
    b"sTER", b"iDOT",
];

fn damaged(detail: String) -> PrivacyError {
    PrivacyError::Damaged {
        format: "PNG",
        detail,
    }
}

pub(super) fn strip(
    input: &[u8],
    report: &mut PrivacyReport,
) -> Result<Option<Vec<u8>>, PrivacyError> {
    if input.get(..8) != Some(&SIGNATURE[..]) {
        return Err(damaged("the PNG signature is missing".to_owned()));
    }
    let len = input.len();
    let mut out = Vec::new();
    let mut cursor = 0;
    let mut changed = false;
    let mut end_of_image = None;
    let mut pos = SIGNATURE.len();
    while pos < len {
        let Some(header) = input.get(pos..pos + 8) else {
            return Err(damaged(format!(
                "the file ends inside a chunk header at byte {pos}"
            )));
        };
        let length = u32::from_be_bytes([header[0], header[1], header[2], header[3]]) as usize;
        let kind: [u8; 4] = [header[4], header[5], header[6], header[7]];
        let name = String::from_utf8_lossy(&kind).into_owned();
        if length > MAX_CHUNK {
            return Err(damaged(format!(
                "chunk {name} at byte {pos} declares {length} bytes, more than PNG allows"
            )));
        }
        let end = pos + 12 + length;
        if end > len {
            return Err(damaged(format!(
                "chunk {name} at byte {pos} declares {length} bytes but only {} remain",
                len - pos - 8
            )));
        }
        let data = &input[pos + 8..pos + 8 + length];
        let replacement = match &kind {
            b"eXIf" => match tiff::clean(data, report) {
                Cleaned::Unchanged => None,
                Cleaned::Rebuilt(tiff) => Some(chunk(b"eXIf", &tiff)),
                Cleaned::Empty => Some(Vec::new()),
                Cleaned::Unreadable => {
                    report.push("EXIF", Category::Other, "eXIf");
                    Some(Vec::new())
                }
            },
            b"tEXt" | b"zTXt" | b"iTXt" => {
                let keyword = keyword(data);
                let category = classify_name(&keyword);
                report.push(keyword, category, name);
                Some(Vec::new())
            }
            // Bit 5 of the first letter clear: a critical chunk, which a decoder must read.
            kind if kind[0].is_ascii_uppercase() || SAFE_ANCILLARY.contains(&kind) => None,
            b"caBX" => {
                report.push("C2PA", Category::Other, name);
                Some(Vec::new())
            }
            b"zxIf" => {
                report.push("EXIF", Category::Other, name);
                Some(Vec::new())
            }
            _ => {
                report.push(name, Category::Other, "ancillary chunk");
                Some(Vec::new())
            }
        };
        if let Some(bytes) = replacement {
            out.extend_from_slice(&input[cursor..pos]);
            out.extend_from_slice(&bytes);
            cursor = end;
            changed = true;
        }
        pos = end;
        if &kind == b"IEND" {
            end_of_image = Some(end);
            break;
        }
    }
    // Anything after IEND is no part of the picture; zero padding holds nothing and stays.
    let mut end = len;
    if let Some(iend) = end_of_image
        && input[iend..].iter().any(|&b| b != 0)
    {
        report.push("Trailer", Category::Other, "after IEND");
        end = iend;
        changed = true;
    }
    if !changed {
        return Ok(None);
    }
    out.extend_from_slice(&input[cursor..end]);
    Ok(Some(out))
}

/// A text chunk's keyword (Latin-1, up to the first zero byte).
fn keyword(data: &[u8]) -> String {
    let end = data
        .iter()
        .take(80)
        .position(|&b| b == 0)
        .unwrap_or(data.len().min(79));
    match &data[..end] {
        [] => "(no keyword)".to_owned(),
        bytes => bytes.iter().map(|&b| char::from(b)).collect(),
    }
}

fn chunk(kind: &[u8; 4], data: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(12 + data.len());
    out.extend_from_slice(&(data.len() as u32).to_be_bytes());
    out.extend_from_slice(kind);
    out.extend_from_slice(data);
    out.extend_from_slice(&crc32(&out[4..]).to_be_bytes());
    out
}

/// The CRC-32 PNG uses (ISO 3309, reflected, polynomial 0xEDB88320), over type and data.
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &byte in bytes {
        crc ^= u32::from(byte);
        for _ in 0..8 {
            crc = (crc >> 1) ^ (0xedb8_8320 & (crc & 1).wrapping_neg());
        }
    }
    !crc
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    #[test]
    fn crc_matches_the_png_specification() {
        // The CRC of an IEND chunk, as every PNG file ends with it.
        assert_eq!(crc32(b"IEND"), 0xae42_6082);
    }

    /// A 3×2 RGB PNG made by the `image` crate, with `extra` chunks inserted after IHDR.
    pub(in crate::privacy) fn png_with(extra: &[(&[u8; 4], Vec<u8>)]) -> Vec<u8> {
        let pixels: Vec<u8> = (0..18).map(|i| (i * 14) as u8).collect();
        let mut plain = Vec::new();
        image::codecs::png::PngEncoder::new(&mut plain)
            .write_image(&pixels, 3, 2, image::ExtendedColorType::Rgb8)
            .expect("encodes");
        let ihdr_end = 8 + 12 + 13;
        let mut out = plain[..ihdr_end].to_vec();
        for (kind, data) in extra {
            out.extend_from_slice(&chunk(kind, data));
        }
        out.extend_from_slice(&plain[ihdr_end..]);
        out
    }

    use image::ImageEncoder;

    #[test]
    fn text_chunks_go_exif_is_rebuilt_and_pixels_stay() {
        let input = png_with(&[
            (b"tEXt", b"Author\0Jane Doe".to_vec()),
            (b"iTXt", b"XML:com.adobe.xmp\0\0\0\0\0<x:xmpmeta/>".to_vec()),
            (b"zTXt", b"Comment\0\0x".to_vec()),
            (b"eXIf", tiff::tests::sample(false)),
            (b"pHYs", vec![0, 0, 0x0b, 0x13, 0, 0, 0x0b, 0x13, 1]),
            (b"mkBF", b"an editor's private data".to_vec()),
            (b"caBX", b"jumbf".to_vec()),
        ]);
        let mut report = PrivacyReport::default();
        let out = strip(&input, &mut report).unwrap().expect("changed");
        let fields: Vec<_> = report
            .removed
            .iter()
            .map(|r| (r.field.as_str(), r.category, r.location.as_str()))
            .collect();
        assert_eq!(
            fields,
            [
                ("Author", Category::Owner, "tEXt"),
                ("XML:com.adobe.xmp", Category::Other, "iTXt"),
                ("Comment", Category::Other, "zTXt"),
                ("Artist", Category::Owner, "IFD0"),
                ("MakerNote", Category::Other, "EXIF IFD"),
                ("SerialNumber", Category::Serial, "EXIF IFD"),
                ("GPSLatitudeRef", Category::Gps, "EXIF GPS IFD"),
                ("GPSLatitude", Category::Gps, "EXIF GPS IFD"),
                ("mkBF", Category::Other, "ancillary chunk"),
                ("C2PA", Category::Other, "caBX"),
            ]
        );
        let before = image::load_from_memory(&input).unwrap();
        let after = image::load_from_memory(&out).unwrap();
        assert_eq!(before.as_bytes(), after.as_bytes());
        assert!(out.windows(4).any(|w| w == b"pHYs"));
        assert!(out.windows(4).any(|w| w == b"IHDR") && out.windows(4).any(|w| w == b"IDAT"));
        let idat = |png: &[u8]| {
            png.windows(4)
                .position(|w| w == b"IDAT")
                .map(|at| png[at - 4..].to_vec())
        };
        assert_eq!(
            idat(&input),
            idat(&out),
            "image data and what follows are unchanged"
        );
        assert!(
            !out.windows(4)
                .any(|w| w == b"tEXt" || w == b"iTXt" || w == b"zTXt")
        );
        let mut again = PrivacyReport::default();
        assert_eq!(strip(&out, &mut again).unwrap(), None);
    }

    #[test]
    fn a_clean_png_is_left_alone() {
        let input = png_with(&[]);
        let mut report = PrivacyReport::default();
        assert_eq!(strip(&input, &mut report).unwrap(), None);
        let mut padded = input.clone();
        padded.extend_from_slice(&[0; 16]);
        assert_eq!(strip(&padded, &mut report).unwrap(), None);
        let mut trailer = input;
        trailer.extend_from_slice(b"hidden");
        let out = strip(&trailer, &mut report).unwrap().unwrap();
        assert_eq!(out.len(), trailer.len() - 6);
    }

    #[test]
    fn damaged_files_are_errors_not_panics() {
        let input = png_with(&[(b"tEXt", b"Author\0Jane Doe".to_vec())]);
        for len in 0..input.len() {
            let mut report = PrivacyReport::default();
            if let Ok(Some(out)) = strip(&input[..len], &mut report) {
                assert!(!out.windows(4).any(|w| w == b"tEXt"));
            }
        }
        let mut huge = input[..8].to_vec();
        huge.extend_from_slice(&[0xff, 0xff, 0xff, 0xff]);
        huge.extend_from_slice(b"IDAT");
        let error = strip(&huge, &mut PrivacyReport::default()).unwrap_err();
        assert!(
            error
                .to_string()
                .starts_with("damaged PNG: chunk IDAT at byte 8"),
            "{error}"
        );
        assert!(strip(b"GIF89a", &mut PrivacyReport::default()).is_err());
    }
}
