//! Recognising a file's format from its first bytes.
//!
//! The extension is never consulted: contributors rename files, and phones save HEIC under
//! `.jpg`. ISO-BMFF files (MP4, MOV, 3GP, HEIF) are told apart by the `ftyp` box's major brand,
//! as exiftool does, so that both tools name the same media type.

use std::io::{Read, Seek};

use super::hex_bytes;
use super::source::Source;

/// What the first bytes say the file is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Format {
    Jpeg,
    Png,
    WebP,
    Gif,
    Tiff,
    BigTiff,
    /// An ISO-BMFF image (HEIC, HEIF, AVIF) with its media type.
    Heif {
        media_type: &'static str,
    },
    Video(&'static str),
    Audio(&'static str),
}

impl Format {
    pub(super) fn media_type(self) -> Option<&'static str> {
        Some(match self {
            Format::Jpeg => "image/jpeg",
            Format::Png => "image/png",
            Format::WebP => "image/webp",
            Format::Gif => "image/gif",
            Format::Tiff | Format::BigTiff => "image/tiff",
            Format::Heif { media_type } | Format::Video(media_type) | Format::Audio(media_type) => {
                media_type
            }
        })
    }
}

/// How many leading bytes the sniffer looks at; enough for an `ftyp` box with a dozen brands.
const HEAD: u64 = 64;

pub(super) fn sniff<R: Read + Seek>(src: &mut Source<'_, R>) -> Result<Format, String> {
    let mut head = vec![0u8; src.len().min(HEAD) as usize];
    src.read_at(0, &mut head)?;
    let head = &head[..];
    if head.starts_with(&[0xFF, 0xD8, 0xFF]) {
        return Ok(Format::Jpeg);
    }
    if head.starts_with(b"\x89PNG\r\n\x1a\n") {
        return Ok(Format::Png);
    }
    if head.len() >= 12 && &head[0..4] == b"RIFF" && &head[8..12] == b"WEBP" {
        return Ok(Format::WebP);
    }
    if head.starts_with(b"GIF87a") || head.starts_with(b"GIF89a") {
        return Ok(Format::Gif);
    }
    if head.starts_with(b"II*\0") || head.starts_with(b"MM\0*") {
        return Ok(Format::Tiff);
    }
    if head.starts_with(b"II+\0") || head.starts_with(b"MM\0+") {
        return Ok(Format::BigTiff);
    }
    if head.len() >= 8 {
        let size = u32::from_be_bytes([head[0], head[1], head[2], head[3]]);
        let kind = &head[4..8];
        if kind == b"ftyp" {
            return ftyp_format(src, size);
        }
        // QuickTime files written before the `ftyp` box existed start straight with one of the
        // movie's top-level atoms. A plausible atom size (0 = to the end, 1 = 64-bit size, or
        // at least a header) keeps random data that happens to spell "free" from matching.
        let plausible = size == 0 || size == 1 || (size >= 8 && u64::from(size) <= src.len());
        if plausible
            && matches!(
                kind,
                b"moov" | b"mdat" | b"wide" | b"free" | b"skip" | b"pnot"
            )
        {
            return Ok(Format::Video("video/quicktime"));
        }
    }
    Err(format!(
        "not an image: unrecognised content (first bytes {})",
        hex_bytes(head, 16)
    ))
}

/// Maps the `ftyp` box to a format by its major brand, falling back to the compatible brands
/// and then to MP4, which is exiftool's order of precedence.
fn ftyp_format<R: Read + Seek>(src: &mut Source<'_, R>, size: u32) -> Result<Format, String> {
    if size < 12 || u64::from(size) > src.len() {
        return Err(format!(
            "not a valid ISO media file: the ftyp box declares {size} bytes, expected 12 to {}",
            src.len()
        ));
    }
    // The brands are all we need; 256 bytes hold 60 of them.
    let mut body = vec![0u8; (size - 8).min(256) as usize];
    src.read_at(8, &mut body)?;
    let major: [u8; 4] = [body[0], body[1], body[2], body[3]];
    if let Some(format) = brand_format(&major) {
        return Ok(format);
    }
    let compatible = body.get(8..).unwrap_or(&[]);
    for brand in compatible.chunks_exact(4) {
        match brand {
            b"mp41" | b"mp42" | b"avc1" | b"isom" => return Ok(Format::Video("video/mp4")),
            b"qt  " => return Ok(Format::Video("video/quicktime")),
            b"heic" | b"heix" => {
                return Ok(Format::Heif {
                    media_type: "image/heic",
                });
            }
            b"mif1" => {
                return Ok(Format::Heif {
                    media_type: "image/heif",
                });
            }
            b"avif" => {
                return Ok(Format::Heif {
                    media_type: "image/avif",
                });
            }
            _ => {}
        }
    }
    // exiftool treats every other ISO media file as MP4; so do we.
    Ok(Format::Video("video/mp4"))
}

/// The format named by a major brand, per ISO/IEC 14496-12, 23008-12 Annex C, 3GPP TS 26.244
/// and exiftool's brand table.
fn brand_format(brand: &[u8; 4]) -> Option<Format> {
    let video = |t| Some(Format::Video(t));
    match brand {
        b"qt  " | b"mqt " => video("video/quicktime"),
        b"isom" | b"iso2" | b"iso3" | b"iso4" | b"iso5" | b"iso6" | b"iso7" | b"iso8" | b"iso9"
        | b"mp41" | b"mp42" | b"mp71" | b"avc1" | b"dash" | b"mmp4" | b"MSNV" | b"F4V "
        | b"F4P " | b"NDSC" | b"NDSH" | b"NDSM" | b"NDSP" | b"NDSS" | b"NDXC" | b"NDXH"
        | b"NDXM" | b"NDXP" | b"NDXS" => video("video/mp4"),
        b"M4V " | b"M4VH" | b"M4VP" => video("video/x-m4v"),
        b"M4A " | b"M4B " | b"M4P " | b"F4A " | b"F4B " => Some(Format::Audio("audio/mp4")),
        // Annex C of ISO/IEC 23008-12 gives image/heic to heix as well (exiftool says
        // image/heif for it; no fixture has it).
        b"heic" | b"heix" | b"heim" | b"heis" => Some(Format::Heif {
            media_type: "image/heic",
        }),
        b"hevc" | b"hevx" | b"hevm" | b"hevs" => Some(Format::Heif {
            media_type: "image/heic-sequence",
        }),
        b"mif1" | b"mif2" | b"miaf" => Some(Format::Heif {
            media_type: "image/heif",
        }),
        b"msf1" => Some(Format::Heif {
            media_type: "image/heif-sequence",
        }),
        b"avif" | b"avis" => Some(Format::Heif {
            media_type: "image/avif",
        }),
        [b'3', b'g', b'2', _] | b"KDDI" => video("video/3gpp2"),
        [
            b'3',
            b'g',
            b'p' | b'e' | b'g' | b's' | b'r' | b'h' | b'm' | b't',
            _,
        ] => video("video/3gpp"),
        _ => None,
    }
}
