//! A small EXIF writer: just enough TIFF to put the tags the ingest reads into a JPEG APP1.
//!
//! It is hand-written rather than borrowed so that the bytes are fully under our control: tests
//! of the reader need files whose every offset is known, and a library writer would decide for
//! us which tags, types and orders to use.

/// The EXIF fields the generators can set; `None` leaves a tag out.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Exif {
    pub make: Option<String>,
    pub model: Option<String>,
    /// Local capture time as EXIF writes it, `YYYY:MM:DD HH:MM:SS`.
    pub datetime_original: Option<String>,
    /// Fraction of a second as decimal digits, for example `"042"`.
    pub subsec_original: Option<String>,
    /// Offset of the local time from UTC, for example `"+01:00"`.
    pub offset_time_original: Option<String>,
    /// EXIF orientation, 1 to 8.
    pub orientation: Option<u16>,
    /// Signed latitude and longitude in degrees, and altitude in metres (negative below sea level).
    pub gps: Option<(f64, f64, Option<f64>)>,
}

// TIFF field types used here.
const BYTE: u16 = 1;
const ASCII: u16 = 2;
const SHORT: u16 = 3;
const LONG: u16 = 4;
const RATIONAL: u16 = 5;
const UNDEFINED: u16 = 7;

/// Where the TIFF header ends and IFD0 starts, counted from the TIFF header.
const IFD0_OFFSET: u32 = 8;

/// One IFD entry with its value already encoded little-endian.
struct Entry {
    tag: u16,
    field_type: u16,
    count: u32,
    value: Vec<u8>,
}

impl Entry {
    fn ascii(tag: u16, text: &str) -> Entry {
        // The count includes the terminating NUL, as TIFF 6.0 requires.
        let mut value = text.as_bytes().to_vec();
        value.push(0);
        Entry {
            tag,
            field_type: ASCII,
            count: value.len() as u32,
            value,
        }
    }

    fn short(tag: u16, value: u16) -> Entry {
        Entry {
            tag,
            field_type: SHORT,
            count: 1,
            value: value.to_le_bytes().to_vec(),
        }
    }

    fn long(tag: u16, value: u32) -> Entry {
        Entry {
            tag,
            field_type: LONG,
            count: 1,
            value: value.to_le_bytes().to_vec(),
        }
    }

    fn bytes(tag: u16, field_type: u16, value: &[u8]) -> Entry {
        Entry {
            tag,
            field_type,
            count: value.len() as u32,
            value: value.to_vec(),
        }
    }

    fn rationals(tag: u16, values: &[(u32, u32)]) -> Entry {
        let mut value = Vec::with_capacity(values.len() * 8);
        for (numerator, denominator) in values {
            value.extend_from_slice(&numerator.to_le_bytes());
            value.extend_from_slice(&denominator.to_le_bytes());
        }
        Entry {
            tag,
            field_type: RATIONAL,
            count: values.len() as u32,
            value,
        }
    }

    /// Bytes this entry needs outside the IFD: nothing when the value fits in the 4-byte field.
    fn data_len(&self) -> usize {
        if self.value.len() <= 4 {
            0
        } else {
            even(self.value.len())
        }
    }
}

/// Values outside the IFD start on a word boundary, so every block is padded to an even length.
fn even(len: usize) -> usize {
    len + (len & 1)
}

/// Size of an IFD with its out-of-line values: count, entries, next-IFD offset, data.
fn ifd_len(entries: &[Entry]) -> usize {
    2 + 12 * entries.len() + 4 + entries.iter().map(Entry::data_len).sum::<usize>()
}

/// Appends an IFD at `tiff.len()`, which is its offset from the TIFF header, then its data.
fn write_ifd(tiff: &mut Vec<u8>, entries: &mut [Entry]) {
    // Readers may binary-search the entries, so TIFF requires ascending tag order.
    entries.sort_by_key(|entry| entry.tag);
    let start = tiff.len();
    let mut data_offset = start + 2 + 12 * entries.len() + 4;
    let mut data = Vec::new();
    tiff.extend_from_slice(&(entries.len() as u16).to_le_bytes());
    for entry in entries.iter() {
        tiff.extend_from_slice(&entry.tag.to_le_bytes());
        tiff.extend_from_slice(&entry.field_type.to_le_bytes());
        tiff.extend_from_slice(&entry.count.to_le_bytes());
        if entry.value.len() <= 4 {
            // Inline values are left-justified in the field and padded with zeros.
            let mut field = [0u8; 4];
            field[..entry.value.len()].copy_from_slice(&entry.value);
            tiff.extend_from_slice(&field);
        } else {
            tiff.extend_from_slice(&(data_offset as u32).to_le_bytes());
            data.extend_from_slice(&entry.value);
            if entry.value.len() % 2 == 1 {
                data.push(0);
            }
            data_offset += entry.data_len();
        }
    }
    // No IFD1 (thumbnail): the next-IFD offset is zero.
    tiff.extend_from_slice(&0u32.to_le_bytes());
    tiff.extend_from_slice(&data);
    debug_assert_eq!(tiff.len() - start, ifd_len(entries));
}

/// Degrees as three rationals (degrees, minutes, seconds to 1/10,000 s, about 3 mm).
fn dms(degrees: f64) -> [(u32, u32); 3] {
    let total = (degrees.abs() * 3600.0 * 10_000.0).round() as u64;
    let whole_degrees = total / 36_000_000;
    let minutes = total / 600_000 % 60;
    let seconds = total % 600_000;
    [
        (whole_degrees as u32, 1),
        (minutes as u32, 1),
        (seconds as u32, 10_000),
    ]
}

fn gps_entries(latitude: f64, longitude: f64, altitude_m: Option<f64>) -> Vec<Entry> {
    let mut entries = vec![
        Entry::bytes(0x0000, BYTE, &[2, 3, 0, 0]),
        Entry::ascii(0x0001, if latitude < 0.0 { "S" } else { "N" }),
        Entry::rationals(0x0002, &dms(latitude)),
        Entry::ascii(0x0003, if longitude < 0.0 { "W" } else { "E" }),
        Entry::rationals(0x0004, &dms(longitude)),
    ];
    if let Some(altitude_m) = altitude_m {
        // GPSAltitude is unsigned; the reference byte says whether it is below sea level.
        let below = u8::from(altitude_m < 0.0);
        entries.push(Entry::bytes(0x0005, BYTE, &[below]));
        let millimetres = (altitude_m.abs() * 1000.0).round() as u32;
        entries.push(Entry::rationals(0x0006, &[(millimetres, 1000)]));
    }
    entries
}

/// The TIFF structure (header and IFDs) that follows `Exif\0\0` in an APP1 segment.
pub fn exif_tiff(exif: &Exif) -> Vec<u8> {
    let mut exif_ifd = Vec::new();
    if let Some(text) = &exif.datetime_original {
        exif_ifd.push(Entry::ascii(0x9003, text));
    }
    if let Some(text) = &exif.offset_time_original {
        exif_ifd.push(Entry::ascii(0x9011, text));
    }
    if let Some(text) = &exif.subsec_original {
        exif_ifd.push(Entry::ascii(0x9291, text));
    }
    if !exif_ifd.is_empty() {
        // OffsetTime* tags arrived in EXIF 2.31, so claim a version that has them.
        exif_ifd.push(Entry::bytes(0x9000, UNDEFINED, b"0232"));
    }
    let mut gps_ifd = match exif.gps {
        Some((latitude, longitude, altitude_m)) => gps_entries(latitude, longitude, altitude_m),
        None => Vec::new(),
    };

    let mut ifd0 = Vec::new();
    if let Some(text) = &exif.make {
        ifd0.push(Entry::ascii(0x010F, text));
    }
    if let Some(text) = &exif.model {
        ifd0.push(Entry::ascii(0x0110, text));
    }
    if let Some(orientation) = exif.orientation {
        ifd0.push(Entry::short(0x0112, orientation));
    }
    // The pointers' values depend on IFD0's size, which the pointers themselves are part of:
    // add them with placeholders, measure, then fill them in.
    let has_exif = !exif_ifd.is_empty();
    let has_gps = !gps_ifd.is_empty();
    if has_exif {
        ifd0.push(Entry::long(0x8769, 0));
    }
    if has_gps {
        ifd0.push(Entry::long(0x8825, 0));
    }
    let exif_offset = IFD0_OFFSET as usize + ifd_len(&ifd0);
    let gps_offset = exif_offset + if has_exif { ifd_len(&exif_ifd) } else { 0 };
    for entry in &mut ifd0 {
        match entry.tag {
            0x8769 => entry.value = (exif_offset as u32).to_le_bytes().to_vec(),
            0x8825 => entry.value = (gps_offset as u32).to_le_bytes().to_vec(),
            _ => {}
        }
    }

    let mut tiff = Vec::with_capacity(gps_offset + ifd_len(&gps_ifd));
    tiff.extend_from_slice(b"II");
    tiff.extend_from_slice(&42u16.to_le_bytes());
    tiff.extend_from_slice(&IFD0_OFFSET.to_le_bytes());
    write_ifd(&mut tiff, &mut ifd0);
    if has_exif {
        debug_assert_eq!(tiff.len(), exif_offset);
        write_ifd(&mut tiff, &mut exif_ifd);
    }
    if has_gps {
        debug_assert_eq!(tiff.len(), gps_offset);
        write_ifd(&mut tiff, &mut gps_ifd);
    }
    tiff
}

/// A complete JPEG APP1 segment: marker `FFE1`, big-endian length, `Exif\0\0`, then the TIFF.
///
/// # Panics
///
/// If the strings are so long that the segment exceeds the 65,535 bytes a JPEG segment can hold.
pub fn exif_app1(exif: &Exif) -> Vec<u8> {
    let tiff = exif_tiff(exif);
    // The length counts itself and the payload but not the marker.
    let length = 2 + 6 + tiff.len();
    let length = u16::try_from(length).expect("exif segment longer than 65535 bytes");
    let mut segment = Vec::with_capacity(2 + length as usize);
    segment.extend_from_slice(&[0xFF, 0xE1]);
    segment.extend_from_slice(&length.to_be_bytes());
    segment.extend_from_slice(b"Exif\0\0");
    segment.extend_from_slice(&tiff);
    segment
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A minimal TIFF reader for the tests: (tag, type, count, value bytes) of one IFD.
    fn read_ifd(tiff: &[u8], offset: usize) -> Vec<(u16, u16, u32, Vec<u8>)> {
        let u16_at = |at: usize| u16::from_le_bytes([tiff[at], tiff[at + 1]]);
        let u32_at = |at: usize| u32::from_le_bytes(tiff[at..at + 4].try_into().unwrap());
        let count = u16_at(offset) as usize;
        (0..count)
            .map(|index| {
                let at = offset + 2 + 12 * index;
                let (tag, field_type, count) = (u16_at(at), u16_at(at + 2), u32_at(at + 4));
                let unit = match field_type {
                    SHORT => 2,
                    LONG => 4,
                    RATIONAL => 8,
                    _ => 1,
                };
                let len = unit * count as usize;
                let value = if len <= 4 {
                    tiff[at + 8..at + 8 + len].to_vec()
                } else {
                    let start = u32_at(at + 8) as usize;
                    assert_eq!(start % 2, 0, "tag {tag:#06x} value is not word-aligned");
                    tiff[start..start + len].to_vec()
                };
                (tag, field_type, count, value)
            })
            .collect()
    }

    fn find(entries: &[(u16, u16, u32, Vec<u8>)], tag: u16) -> &(u16, u16, u32, Vec<u8>) {
        entries
            .iter()
            .find(|entry| entry.0 == tag)
            .unwrap_or_else(|| panic!("no tag {tag:#06x}"))
    }

    #[test]
    fn internal_reader_sees_every_tag_at_its_offset() {
        let exif = Exif {
            make: Some("Apple".into()),
            model: Some("iPhone 5".into()),
            datetime_original: Some("2013:07:01 10:11:12".into()),
            subsec_original: Some("042".into()),
            offset_time_original: Some("+01:00".into()),
            orientation: Some(6),
            gps: Some((51.5, -0.25, Some(-3.5))),
        };
        let segment = exif_app1(&exif);
        assert_eq!(&segment[..2], &[0xFF, 0xE1]);
        assert_eq!(
            u16::from_be_bytes([segment[2], segment[3]]) as usize,
            segment.len() - 2
        );
        assert_eq!(&segment[4..10], b"Exif\0\0");
        let tiff = &segment[10..];
        assert_eq!(&tiff[..8], b"II\x2a\0\x08\0\0\0");

        let ifd0 = read_ifd(tiff, 8);
        let tags: Vec<u16> = ifd0.iter().map(|entry| entry.0).collect();
        assert_eq!(tags, [0x010F, 0x0110, 0x0112, 0x8769, 0x8825]);
        // "Apple\0" is six bytes, so it lives outside the entry; the count includes the NUL.
        assert_eq!(find(&ifd0, 0x010F).2, 6);
        assert_eq!(find(&ifd0, 0x010F).3, b"Apple\0");
        assert_eq!(find(&ifd0, 0x0112).3, 6u16.to_le_bytes());

        let pointer = |tag| u32::from_le_bytes(find(&ifd0, tag).3[..4].try_into().unwrap());
        let exif_ifd = read_ifd(tiff, pointer(0x8769) as usize);
        assert_eq!(find(&exif_ifd, 0x9003).3, b"2013:07:01 10:11:12\0");
        assert_eq!(find(&exif_ifd, 0x9291).3, b"042\0");
        assert_eq!(find(&exif_ifd, 0x9011).3, b"+01:00\0");

        let gps = read_ifd(tiff, pointer(0x8825) as usize);
        // "N\0" fits inline; the reader must find it in the entry itself.
        assert_eq!(find(&gps, 0x0001).3, b"N\0");
        assert_eq!(find(&gps, 0x0003).3, b"W\0");
        assert_eq!(find(&gps, 0x0005).3, [1]);
        let rationals = |bytes: &[u8]| -> Vec<f64> {
            bytes
                .chunks(8)
                .map(|pair| {
                    let numerator = u32::from_le_bytes(pair[..4].try_into().unwrap());
                    let denominator = u32::from_le_bytes(pair[4..].try_into().unwrap());
                    f64::from(numerator) / f64::from(denominator)
                })
                .collect()
        };
        assert_eq!(rationals(&find(&gps, 0x0002).3), [51.0, 30.0, 0.0]);
        assert_eq!(rationals(&find(&gps, 0x0004).3), [0.0, 15.0, 0.0]);
        assert_eq!(rationals(&find(&gps, 0x0006).3), [3.5]);
    }

    #[test]
    fn empty_exif_is_a_header_and_an_empty_ifd() {
        let tiff = exif_tiff(&Exif::default());
        assert_eq!(tiff, b"II\x2a\0\x08\0\0\0\0\0\0\0\0\0");
    }

    #[test]
    fn dms_carries_rounding_into_minutes_and_degrees() {
        // 59.99999999' must not come out as 60 minutes.
        assert_eq!(dms(10.999_999_999_9), [(11, 1), (0, 1), (0, 10_000)]);
        assert_eq!(dms(-0.5), [(0, 1), (30, 1), (0, 10_000)]);
    }
}
