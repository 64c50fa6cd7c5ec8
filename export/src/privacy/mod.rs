//! Removes what SPEC §8 forbids in a released file (GPS positions, device serial numbers and
//! owner names, in EXIF or container metadata) and records what was removed. The picture and
//! sound stay byte-for-byte what the contributor sent: only metadata is touched.
//!
//! The rules are a whitelist, not a blacklist: a tag or box is kept only when it is known to
//! carry nothing personal, because vendors put serials and positions in places no list of
//! "bad" names would foresee (maker notes, XMP, vendor boxes).
//!
//! - JPEG (`jpeg.rs`): the EXIF APP1 segment is rebuilt with the safe tags only (`tiff.rs`
//!   holds the list); XMP, Photoshop/IPTC, comments, vendor APPn segments and anything after
//!   the end-of-image marker (a second picture or a motion-photo video, which carry their own
//!   metadata) are dropped. JFIF, ICC, Adobe and every segment the decoder needs are kept, and
//!   the entropy-coded data is copied untouched.
//! - PNG (`png.rs`): the eXIf chunk is rebuilt like a JPEG's EXIF; every text chunk (tEXt,
//!   zTXt, iTXt, which hold XMP and free-form author fields) and the C2PA chunk are dropped.
//! - HEIC, HEIF and AVIF stills (`heif.rs`): in place, as ISO-BMFF must be (`iloc` gives every
//!   item's bytes by absolute offset). The `Exif` item's TIFF block is cleaned by the JPEG
//!   rules and written over the old one, the rest of the item zeroed; XMP items become an
//!   empty packet padded with spaces, other `mime` and `uri ` items zeros; `udes` properties
//!   lose their strings. Picture items are never touched, so the pixels decode the same.
//! - MP4, QuickTime and 3GP (`isobmff.rs`): no box is moved or resized, so the chunk offsets
//!   in `stco`/`co64` stay valid and the file keeps its length. A box to remove is renamed
//!   `free` and its payload zeroed. User data and metadata items are whitelisted (make, model,
//!   software, dates); every other `udta` box and `ilst` item goes, and so do `uuid` and XMP
//!   boxes and any box at the top level or in `moov` or `trak` that is not part of the movie's
//!   structure. A timed metadata track that carries positions (GoPro `gpmd`, `camm`, Apple
//!   `mebx` with location keys) lives inside the media data and cannot be removed in place:
//!   such a file is refused rather than released with its track.
//!
//! Damaged input: a structure that cannot be walked (a JPEG segment or PNG chunk that runs past
//! the end of the file, a broken `moov`) is an error; damaged metadata inside a sound structure
//! (an EXIF block whose header or IFD0 cannot be read, a `udta` whose boxes do not add up) is
//! removed whole. Either way nothing unread is released.
//!
//! A maker note is reported as [`Category::Other`]: it is removed because nobody can say what
//! it holds (it often holds the body serial number and sometimes the owner's name), not
//! because it was read and found to hold a serial.

mod heif;
mod isobmff;
mod jpeg;
mod png;
mod tiff;

#[cfg(test)]
mod tests;

/// Why a field was removed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Category {
    /// A position: GPS tags, ISO 6709 locations, 3GPP `loci`.
    Gps,
    /// A device or lens serial number.
    Serial,
    /// The owner's, author's or artist's name, or a copyright line (which usually names one).
    Owner,
    /// Anything else that is not on the safe list: maker notes, XMP, comments, thumbnails,
    /// unreadable metadata. It may hold any of the above; it was not parsed to find out.
    Other,
}

/// One field (tag, segment, chunk or box) taken out of a file.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Removed {
    /// exiftool-style tag name: "GPSLatitude", "SerialNumber", "OwnerName", "MakerNote",
    /// "XMP", "©xyz", "com.apple.quicktime.location.ISO6709", ...
    pub field: String,
    pub category: Category,
    /// Where it was: "EXIF GPS IFD", "EXIF IFD", "IFD0", "XMP (APP1)", "moov/udta",
    /// "moov/meta/ilst", ...
    pub location: String,
}

/// What was removed from one file, in the order it was met in the file (so the same input
/// always gives the same report).
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct PrivacyReport {
    pub removed: Vec<Removed>,
}

impl PrivacyReport {
    fn push(&mut self, field: impl Into<String>, category: Category, location: impl Into<String>) {
        self.removed.push(Removed {
            field: field.into(),
            category,
            location: location.into(),
        });
    }
}

/// Why a file cannot be released. The messages say what was wrong; the caller names the file.
#[derive(Debug, thiserror::Error)]
pub enum PrivacyError {
    #[error(
        "media type `{0}` is not supported for release (expected image/jpeg, image/png, \
         image/heic, image/heif, image/avif, video/mp4, video/quicktime or video/3gpp)"
    )]
    UnsupportedType(String),
    /// The file's structure cannot be walked, so what it holds cannot be vouched for.
    #[error("damaged {format}: {detail}")]
    Damaged {
        format: &'static str,
        detail: String,
    },
    /// A track whose samples are metadata that must not be released (positions). They live in
    /// the media data, between the picture and sound samples, and cannot be blanked in place.
    #[error(
        "track {track} carries timed {what} in `{entry}` samples inside the media data, which \
         cannot be removed without rewriting the media"
    )]
    TimedMetadata {
        /// 1-based position of the `trak` box in `moov`.
        track: usize,
        /// The sample entry type, such as `gpmd` or `mebx`.
        entry: String,
        what: &'static str,
    },
    /// The EXIF kept would not fit in one JPEG APP1 segment.
    #[error("the cleaned EXIF block is {0} bytes, more than a JPEG APP1 segment can hold (65527)")]
    ExifTooLarge(usize),
}

/// Reads `input` (the whole file) and returns the cleaned bytes and the report. When nothing
/// needs removing, returns `None` for the bytes (the caller then copies or links the original).
/// The same input always gives the same output.
pub fn strip(
    media_type: &str,
    input: &[u8],
) -> Result<(Option<Vec<u8>>, PrivacyReport), PrivacyError> {
    let mut report = PrivacyReport::default();
    let output = match media_type {
        "image/jpeg" => jpeg::strip(input, &mut report)?,
        "image/png" => png::strip(input, &mut report)?,
        "image/heic" | "image/heif" | "image/avif" => heif::strip(input, &mut report)?,
        "video/mp4" | "video/quicktime" | "video/3gpp" => {
            isobmff::strip(input, &mut report)?.map(|patched| {
                // One box blanked for each field reported.
                debug_assert_eq!(patched.blanked.len(), report.removed.len());
                patched.bytes
            })
        }
        other => return Err(PrivacyError::UnsupportedType(other.to_owned())),
    };
    debug_assert_eq!(output.is_some(), !report.removed.is_empty());
    Ok((output, report))
}

/// The category of a free-form metadata name (a PNG text keyword, a QuickTime key or a
/// user-data box type), from the words it contains.
fn classify_name(name: &str) -> Category {
    let lower = name.to_ascii_lowercase();
    let has = |words: &[&str]| words.iter().any(|w| lower.contains(w));
    if has(&["gps", "location", "xyz", "loci", "latitude", "longitude"]) {
        Category::Gps
    } else if has(&["serial"]) {
        Category::Serial
    } else if has(&[
        "owner",
        "author",
        "artist",
        "copyright",
        "creator",
        "cprt",
        "©cpy",
    ]) || matches!(name, "auth" | "perf" | "©prf" | "©aut" | "©ART")
    {
        Category::Owner
    } else {
        Category::Other
    }
}

#[cfg(test)]
mod classify_tests {
    use super::*;

    #[test]
    fn names_are_classified_by_their_words() {
        assert_eq!(
            classify_name("com.apple.quicktime.location.ISO6709"),
            Category::Gps
        );
        assert_eq!(classify_name("©xyz"), Category::Gps);
        assert_eq!(classify_name("loci"), Category::Gps);
        assert_eq!(classify_name("CameraSerialNumber"), Category::Serial);
        assert_eq!(classify_name("Author"), Category::Owner);
        assert_eq!(classify_name("auth"), Category::Owner);
        assert_eq!(classify_name("com.apple.quicktime.artist"), Category::Owner);
        assert_eq!(classify_name("XML:com.adobe.xmp"), Category::Other);
    }

    #[test]
    fn an_unknown_media_type_is_refused() {
        let error = strip("image/webp", b"").unwrap_err();
        assert!(matches!(error, PrivacyError::UnsupportedType(_)));
        assert!(
            error
                .to_string()
                .contains("`image/webp` is not supported for release")
        );
    }
}
