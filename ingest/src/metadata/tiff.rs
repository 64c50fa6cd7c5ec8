//! TIFF: the whole file is a TIFF structure, so kamadak-exif reads it directly, and the image
//! size comes from IFD0's ImageWidth and ImageLength.

use std::io::{Read, Seek};

use curator_schema::MediaMetadata;
use exif::{In, Tag};

use super::source::Source;
use super::{exif as exif_fields, set_dimensions};

/// How much of a TIFF file is read. IFDs are normally at the start (or, for some writers, right
/// after the strips); a larger file is read only this far and offsets past it are reported as
/// damage by kamadak-exif.
const MAX_TIFF_READ: u64 = 64 * 1024 * 1024;

pub(super) fn describe<R: Read + Seek>(
    src: &mut Source<'_, R>,
    meta: &mut MediaMetadata,
) -> Result<(), String> {
    let count = src.len().min(MAX_TIFF_READ);
    if count < src.len() {
        meta.warnings.push(format!(
            "TIFF file is larger than {MAX_TIFF_READ} bytes; metadata read from the first {MAX_TIFF_READ} only"
        ));
    }
    let data = src.read_vec(0, count, MAX_TIFF_READ)?;
    let Some(parsed) = exif_fields::apply(data, meta) else {
        return Err("not a valid TIFF: its header and first directory cannot be read".to_owned());
    };
    let dimension = |tag| {
        parsed
            .get_field(tag, In::PRIMARY)
            .and_then(|f| f.value.get_uint(0))
    };
    match (dimension(Tag::ImageWidth), dimension(Tag::ImageLength)) {
        (Some(width), Some(height)) => set_dimensions(meta, "TIFF directory", width, height),
        _ => Err("not a valid TIFF: IFD0 has no ImageWidth and ImageLength".to_owned()),
    }
}
