//! Cleaning of an EXIF block (a TIFF structure), shared by JPEG's APP1 segment and PNG's eXIf
//! chunk.
//!
//! The block is read entry by entry with every offset checked against its length, and rebuilt
//! from the safe entries only, in the original byte order with each kept value copied as raw
//! bytes (nothing is decoded and re-encoded, so odd but harmless values survive as they were).
//! The rebuilt block has IFD0, the EXIF IFD and the Interop IFD; the GPS IFD, the thumbnail
//! (IFD1) and everything not on the safe list are left out and reported.

use super::{Category, PrivacyReport};

const IFD0: &str = "IFD0";
const EXIF_IFD: &str = "EXIF IFD";
const GPS_IFD: &str = "EXIF GPS IFD";
const INTEROP_IFD: &str = "EXIF Interop IFD";
const IFD1: &str = "IFD1";

const EXIF_POINTER: u16 = 0x8769;
const GPS_POINTER: u16 = 0x8825;
const INTEROP_POINTER: u16 = 0xa005;

/// What became of an EXIF block.
#[derive(Debug, PartialEq, Eq)]
pub(super) enum Cleaned {
    /// Nothing to remove: keep the block as it is.
    Unchanged,
    /// The block rebuilt from its safe entries.
    Rebuilt(Vec<u8>),
    /// Something was removed and nothing safe is left: drop the block.
    Empty,
    /// The header or IFD0 cannot be read, so nothing in the block can be vouched for: drop it.
    Unreadable,
}

/// Cleans the TIFF structure `tiff`, reporting each removed entry.
pub(super) fn clean(tiff: &[u8], report: &mut PrivacyReport) -> Cleaned {
    let Some(order) = ByteOrder::of(tiff) else {
        return Cleaned::Unreadable;
    };
    let reader = Reader { tiff, order };
    let Some(ifd0) = reader.u32_at(4).and_then(|offset| reader.ifd(offset)) else {
        return Cleaned::Unreadable;
    };

    let removed_before = report.removed.len();
    let mut main = Kept::default();
    let mut exif = Kept::default();
    let mut interop = Kept::default();
    for entry in &ifd0.entries {
        match entry.tag {
            EXIF_POINTER => match reader.pointed_ifd(entry) {
                Some(ifd) => {
                    for inner in &ifd.entries {
                        match inner.tag {
                            INTEROP_POINTER => match reader.pointed_ifd(inner) {
                                Some(ifd) => {
                                    for field in &ifd.entries {
                                        interop.offer(field, TagSet::Interop, INTEROP_IFD, report);
                                    }
                                }
                                None => report.push("InteropOffset", Category::Other, EXIF_IFD),
                            },
                            GPS_POINTER => remove_gps(&reader, inner, EXIF_IFD, report),
                            _ => exif.offer(inner, TagSet::Main, EXIF_IFD, report),
                        }
                    }
                }
                None => report.push("ExifOffset", Category::Other, IFD0),
            },
            GPS_POINTER => remove_gps(&reader, entry, IFD0, report),
            _ => main.offer(entry, TagSet::Main, IFD0, report),
        }
    }
    // The thumbnail is a second picture with no use in a release; only a readable IFD1 is
    // reported, a dangling link to one is simply not written again.
    if ifd0.next != 0
        && let Some(ifd1) = reader.ifd(ifd0.next)
        && !ifd1.entries.is_empty()
    {
        let thumbnail = ifd1.entries.iter().any(|e| e.tag == 0x0201);
        report.push(
            if thumbnail { "ThumbnailImage" } else { "IFD1" },
            Category::Other,
            IFD1,
        );
    }

    if report.removed.len() == removed_before {
        return Cleaned::Unchanged;
    }
    if main.entries.is_empty() && exif.entries.is_empty() && interop.entries.is_empty() {
        return Cleaned::Empty;
    }
    Cleaned::Rebuilt(write(order, main, exif, interop))
}

/// Reports the GPS entries behind a GPS IFD pointer, or the pointer itself when it leads to
/// nothing readable.
fn remove_gps(reader: &Reader, pointer: &Entry, location: &str, report: &mut PrivacyReport) {
    match reader.pointed_ifd(pointer) {
        Some(ifd) if !ifd.entries.is_empty() => {
            for entry in &ifd.entries {
                report.push(gps_tag_name(entry.tag), Category::Gps, GPS_IFD);
            }
        }
        _ => report.push("GPSInfo", Category::Gps, location),
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ByteOrder {
    Little,
    Big,
}

impl ByteOrder {
    fn of(tiff: &[u8]) -> Option<Self> {
        match tiff.get(..4)? {
            b"II\x2a\x00" => Some(Self::Little),
            b"MM\x00\x2a" => Some(Self::Big),
            _ => None,
        }
    }

    fn u16(self, bytes: [u8; 2]) -> u16 {
        match self {
            Self::Little => u16::from_le_bytes(bytes),
            Self::Big => u16::from_be_bytes(bytes),
        }
    }

    fn u32(self, bytes: [u8; 4]) -> u32 {
        match self {
            Self::Little => u32::from_le_bytes(bytes),
            Self::Big => u32::from_be_bytes(bytes),
        }
    }

    fn put_u16(self, out: &mut Vec<u8>, value: u16) {
        out.extend_from_slice(&match self {
            Self::Little => value.to_le_bytes(),
            Self::Big => value.to_be_bytes(),
        });
    }

    fn put_u32(self, out: &mut Vec<u8>, value: u32) {
        out.extend_from_slice(&match self {
            Self::Little => value.to_le_bytes(),
            Self::Big => value.to_be_bytes(),
        });
    }
}

/// One IFD entry as found. `value` is `None` when the type is unknown or the value lies
/// outside the block.
#[derive(Debug)]
struct Entry<'a> {
    tag: u16,
    kind: u16,
    count: u32,
    value: Option<&'a [u8]>,
}

#[derive(Debug)]
struct Ifd<'a> {
    entries: Vec<Entry<'a>>,
    next: u32,
}

struct Reader<'a> {
    tiff: &'a [u8],
    order: ByteOrder,
}

impl<'a> Reader<'a> {
    fn bytes<const N: usize>(&self, at: usize) -> Option<[u8; N]> {
        self.tiff.get(at..at.checked_add(N)?)?.try_into().ok()
    }

    fn u16_at(&self, at: usize) -> Option<u16> {
        Some(self.order.u16(self.bytes(at)?))
    }

    fn u32_at(&self, at: usize) -> Option<u32> {
        Some(self.order.u32(self.bytes(at)?))
    }

    /// The IFD at `offset`, or `None` when its entries do not all lie inside the block. An
    /// offset inside the 8-byte header is refused too: it is always a damaged pointer.
    fn ifd(&self, offset: u32) -> Option<Ifd<'a>> {
        let start = usize::try_from(offset).ok().filter(|&s| s >= 8)?;
        let count = usize::from(self.u16_at(start)?);
        let end = start.checked_add(2 + 12 * count)?;
        if end > self.tiff.len() {
            return None;
        }
        let entries = (0..count)
            .map(|i| self.entry(start + 2 + 12 * i))
            .collect::<Option<Vec<_>>>()?;
        // A missing next-IFD link (a block cut just after the entries) means "no next IFD".
        let next = self.u32_at(end).unwrap_or(0);
        Some(Ifd { entries, next })
    }

    fn entry(&self, at: usize) -> Option<Entry<'a>> {
        let tag = self.u16_at(at)?;
        let kind = self.u16_at(at + 2)?;
        let count = self.u32_at(at + 4)?;
        let value = type_size(kind).and_then(|size| {
            let len = usize::try_from(u64::from(count) * size).ok()?;
            let start = if len <= 4 {
                at + 8
            } else {
                usize::try_from(self.u32_at(at + 8)?).ok()?
            };
            self.tiff.get(start..start.checked_add(len)?)
        });
        Some(Entry {
            tag,
            kind,
            count,
            value,
        })
    }

    /// The IFD a pointer entry (type LONG or IFD, one value) leads to.
    fn pointed_ifd(&self, entry: &Entry) -> Option<Ifd<'a>> {
        if !matches!(entry.kind, 4 | 13) || entry.count != 1 {
            return None;
        }
        let offset = self.order.u32(entry.value?.try_into().ok()?);
        self.ifd(offset)
    }
}

/// Bytes per value of each TIFF field type.
fn type_size(kind: u16) -> Option<u64> {
    match kind {
        1 | 2 | 6 | 7 => Some(1),
        3 | 8 => Some(2),
        4 | 9 | 11 | 13 => Some(4),
        5 | 10 | 12 => Some(8),
        _ => None,
    }
}

#[derive(Debug, Clone, Copy)]
enum TagSet {
    /// IFD0 and the EXIF IFD. Their safe tags are allowed in either, since writers misplace
    /// them and a safe tag is safe anywhere.
    Main,
    Interop,
}

/// The entries kept for one output IFD.
#[derive(Debug, Default)]
struct Kept<'a> {
    entries: Vec<KeptEntry<'a>>,
}

#[derive(Debug)]
struct KeptEntry<'a> {
    tag: u16,
    kind: u16,
    count: u32,
    value: &'a [u8],
}

impl<'a> Kept<'a> {
    /// Keeps `entry` if it is safe, readable and not a repeat; reports it otherwise.
    fn offer(
        &mut self,
        entry: &Entry<'a>,
        set: TagSet,
        location: &str,
        report: &mut PrivacyReport,
    ) {
        let safe = match set {
            TagSet::Main => is_safe_main(entry.tag),
            TagSet::Interop => matches!(entry.tag, 0x0001 | 0x0002 | 0x1000..=0x1002),
        };
        let repeated = self.entries.iter().any(|kept| kept.tag == entry.tag);
        match entry.value {
            Some(value) if safe && !repeated => self.entries.push(KeptEntry {
                tag: entry.tag,
                kind: entry.kind,
                count: entry.count,
                value,
            }),
            _ => {
                let (name, category) = match set {
                    TagSet::Main => main_tag(entry.tag),
                    TagSet::Interop => (unknown_name(entry.tag), Category::Other),
                };
                report.push(name, category, location);
            }
        }
    }
}

/// The IFD0 and EXIF IFD tags released: what describes the capture (camera make and model,
/// exposure, time and time zone) and the picture (orientation, resolution, colour). Nothing
/// here can name a person or a device, or place the picture.
fn is_safe_main(tag: u16) -> bool {
    matches!(
        tag,
        0x0100..=0x0103 // ImageWidth, ImageHeight, BitsPerSample, Compression
            | 0x0106 // PhotometricInterpretation
            | 0x010f // Make
            | 0x0110 // Model
            | 0x0112 // Orientation
            | 0x0115 // SamplesPerPixel
            | 0x011a // XResolution
            | 0x011b // YResolution
            | 0x011c // PlanarConfiguration
            | 0x0128 // ResolutionUnit
            | 0x012d // TransferFunction
            | 0x0131 // Software
            | 0x0132 // ModifyDate
            | 0x013e // WhitePoint
            | 0x013f // PrimaryChromaticities
            | 0x0211..=0x0214 // YCbCrCoefficients, YCbCrSubSampling, YCbCrPositioning, ReferenceBlackWhite
            | 0x829a // ExposureTime
            | 0x829d // FNumber
            | 0x8822 // ExposureProgram
            | 0x8827 // ISO
            | 0x8830..=0x8835 // SensitivityType .. ISOSpeedLatitudezzz
            | 0x9000 // ExifVersion
            | 0x9003 // DateTimeOriginal
            | 0x9004 // CreateDate
            | 0x9010..=0x9012 // OffsetTime, OffsetTimeOriginal, OffsetTimeDigitized
            | 0x9101 // ComponentsConfiguration
            | 0x9102 // CompressedBitsPerPixel
            | 0x9201..=0x920a // ShutterSpeedValue .. FocalLength
            | 0x9214 // SubjectArea
            | 0x9290..=0x9292 // SubSecTime, SubSecTimeOriginal, SubSecTimeDigitized
            | 0xa000..=0xa003 // FlashpixVersion, ColorSpace, ExifImageWidth, ExifImageHeight
            | 0xa20e..=0xa210 // FocalPlaneXResolution, FocalPlaneYResolution, FocalPlaneResolutionUnit
            | 0xa215 // ExposureIndex
            | 0xa217 // SensingMethod
            | 0xa300..=0xa302 // FileSource, SceneType, CFAPattern
            | 0xa401..=0xa40a // CustomRendered .. Sharpness
            | 0xa40c // SubjectDistanceRange
            | 0xa432..=0xa434 // LensInfo, LensMake, LensModel
            | 0xa460..=0xa462 // CompositeImage, CompositeImageCount, CompositeImageExposureTimes
            | 0xa500 // Gamma
    )
}

/// exiftool's name and the category of an IFD0 or EXIF IFD tag that is removed.
fn main_tag(tag: u16) -> (String, Category) {
    let (name, category) = match tag {
        0x013b => ("Artist", Category::Owner),
        0x8298 => ("Copyright", Category::Owner),
        0x9c9d => ("XPAuthor", Category::Owner),
        // Called CameraOwnerName and BodySerialNumber in the EXIF standard.
        0xa430 => ("OwnerName", Category::Owner),
        0xa431 => ("SerialNumber", Category::Serial),
        0xa435 => ("LensSerialNumber", Category::Serial),
        0xc62f => ("CameraSerialNumber", Category::Serial),
        0xfde8 => ("OwnerName", Category::Owner),
        0xfde9 => ("SerialNumber", Category::Serial),
        GPS_POINTER => ("GPSInfo", Category::Gps),
        _ => match known_main_name(tag) {
            Some(name) => (name, Category::Other),
            None => return (unknown_name(tag), Category::Other),
        },
    };
    (name.to_owned(), category)
}

/// exiftool's names of the IFD0 and EXIF IFD tags, as far as this module reports them.
fn known_main_name(tag: u16) -> Option<&'static str> {
    Some(match tag {
        0x0100 => "ImageWidth",
        0x0101 => "ImageHeight",
        0x0102 => "BitsPerSample",
        0x0103 => "Compression",
        0x0106 => "PhotometricInterpretation",
        0x010d => "DocumentName",
        0x010e => "ImageDescription",
        0x010f => "Make",
        0x0110 => "Model",
        0x0111 => "StripOffsets",
        0x0112 => "Orientation",
        0x0115 => "SamplesPerPixel",
        0x0116 => "RowsPerStrip",
        0x0117 => "StripByteCounts",
        0x011a => "XResolution",
        0x011b => "YResolution",
        0x011c => "PlanarConfiguration",
        0x0128 => "ResolutionUnit",
        0x012d => "TransferFunction",
        0x0131 => "Software",
        0x0132 => "ModifyDate",
        0x013c => "HostComputer",
        0x013e => "WhitePoint",
        0x013f => "PrimaryChromaticities",
        0x014a => "SubIFD",
        0x0201 => "ThumbnailOffset",
        0x0202 => "ThumbnailLength",
        0x0211 => "YCbCrCoefficients",
        0x0212 => "YCbCrSubSampling",
        0x0213 => "YCbCrPositioning",
        0x0214 => "ReferenceBlackWhite",
        0x02bc => "ApplicationNotes",
        0x4746 => "Rating",
        0x4749 => "RatingPercent",
        0x829a => "ExposureTime",
        0x829d => "FNumber",
        0x83bb => "IPTC-NAA",
        0x8649 => "PhotoshopSettings",
        EXIF_POINTER => "ExifOffset",
        0x8773 => "ICC_Profile",
        0x8822 => "ExposureProgram",
        0x8824 => "SpectralSensitivity",
        0x8827 => "ISO",
        0x8828 => "Opto-ElectricConvFactor",
        0x8830 => "SensitivityType",
        0x8831 => "StandardOutputSensitivity",
        0x8832 => "RecommendedExposureIndex",
        0x8833 => "ISOSpeed",
        0x8834 => "ISOSpeedLatitudeyyy",
        0x8835 => "ISOSpeedLatitudezzz",
        0x9000 => "ExifVersion",
        0x9003 => "DateTimeOriginal",
        0x9004 => "CreateDate",
        0x9010 => "OffsetTime",
        0x9011 => "OffsetTimeOriginal",
        0x9012 => "OffsetTimeDigitized",
        0x9101 => "ComponentsConfiguration",
        0x9102 => "CompressedBitsPerPixel",
        0x9201 => "ShutterSpeedValue",
        0x9202 => "ApertureValue",
        0x9203 => "BrightnessValue",
        0x9204 => "ExposureCompensation",
        0x9205 => "MaxApertureValue",
        0x9206 => "SubjectDistance",
        0x9207 => "MeteringMode",
        0x9208 => "LightSource",
        0x9209 => "Flash",
        0x920a => "FocalLength",
        0x9214 => "SubjectArea",
        0x927c => "MakerNote",
        0x9286 => "UserComment",
        0x9290 => "SubSecTime",
        0x9291 => "SubSecTimeOriginal",
        0x9292 => "SubSecTimeDigitized",
        0x9400 => "AmbientTemperature",
        0x9401 => "Humidity",
        0x9402 => "Pressure",
        0x9403 => "WaterDepth",
        0x9404 => "Acceleration",
        0x9405 => "CameraElevationAngle",
        0x9c9b => "XPTitle",
        0x9c9c => "XPComment",
        0x9c9e => "XPKeywords",
        0x9c9f => "XPSubject",
        0xa000 => "FlashpixVersion",
        0xa001 => "ColorSpace",
        0xa002 => "ExifImageWidth",
        0xa003 => "ExifImageHeight",
        0xa004 => "RelatedSoundFile",
        INTEROP_POINTER => "InteropOffset",
        0xa20b => "FlashEnergy",
        0xa20e => "FocalPlaneXResolution",
        0xa20f => "FocalPlaneYResolution",
        0xa210 => "FocalPlaneResolutionUnit",
        0xa214 => "SubjectLocation",
        0xa215 => "ExposureIndex",
        0xa217 => "SensingMethod",
        0xa300 => "FileSource",
        0xa301 => "SceneType",
        0xa302 => "CFAPattern",
        0xa401 => "CustomRendered",
        0xa402 => "ExposureMode",
        0xa403 => "WhiteBalance",
        0xa404 => "DigitalZoomRatio",
        0xa405 => "FocalLengthIn35mmFormat",
        0xa406 => "SceneCaptureType",
        0xa407 => "GainControl",
        0xa408 => "Contrast",
        0xa409 => "Saturation",
        0xa40a => "Sharpness",
        0xa40b => "DeviceSettingDescription",
        0xa40c => "SubjectDistanceRange",
        0xa420 => "ImageUniqueID",
        0xa432 => "LensInfo",
        0xa433 => "LensMake",
        0xa434 => "LensModel",
        0xa460 => "CompositeImage",
        0xa461 => "CompositeImageCount",
        0xa462 => "CompositeImageExposureTimes",
        0xa500 => "Gamma",
        0xc4a5 => "PrintIM",
        0xea1c => "Padding",
        0xea1d => "OffsetSchema",
        _ => return None,
    })
}

/// exiftool's name for a tag it does not know (as `exiftool -u` prints it).
fn unknown_name(tag: u16) -> String {
    format!("Exif_0x{tag:04x}")
}

fn gps_tag_name(tag: u16) -> String {
    const NAMES: [&str; 32] = [
        "GPSVersionID",
        "GPSLatitudeRef",
        "GPSLatitude",
        "GPSLongitudeRef",
        "GPSLongitude",
        "GPSAltitudeRef",
        "GPSAltitude",
        "GPSTimeStamp",
        "GPSSatellites",
        "GPSStatus",
        "GPSMeasureMode",
        "GPSDOP",
        "GPSSpeedRef",
        "GPSSpeed",
        "GPSTrackRef",
        "GPSTrack",
        "GPSImgDirectionRef",
        "GPSImgDirection",
        "GPSMapDatum",
        "GPSDestLatitudeRef",
        "GPSDestLatitude",
        "GPSDestLongitudeRef",
        "GPSDestLongitude",
        "GPSDestBearingRef",
        "GPSDestBearing",
        "GPSDestDistanceRef",
        "GPSDestDistance",
        "GPSProcessingMethod",
        "GPSAreaInformation",
        "GPSDateStamp",
        "GPSDifferential",
        "GPSHPositioningError",
    ];
    match NAMES.get(usize::from(tag)) {
        Some(name) => (*name).to_owned(),
        None => format!("GPS_0x{tag:04x}"),
    }
}

/// Writes a TIFF block with IFD0 at offset 8, then the EXIF IFD, then the Interop IFD, each
/// followed by its values (placed at even offsets, as TIFF asks), and no IFD1.
fn write(order: ByteOrder, main: Kept, exif: Kept, interop: Kept) -> Vec<u8> {
    let mut ifd0 = main.entries.iter().map(Out::Raw).collect::<Vec<_>>();
    let mut exif_ifd = exif.entries.iter().map(Out::Raw).collect::<Vec<_>>();
    let interop_ifd = interop.entries.iter().map(Out::Raw).collect::<Vec<_>>();

    // Pointers are 4-byte values stored in their entry, so each IFD's size is known before
    // the offsets the pointers will hold.
    let has_interop = !interop_ifd.is_empty();
    let has_exif = !exif_ifd.is_empty() || has_interop;
    let ifd0_size = ifd_size(&ifd0) + if has_exif { 12 } else { 0 };
    let exif_offset = 8 + ifd0_size;
    let exif_size = ifd_size(&exif_ifd) + if has_interop { 12 } else { 0 };
    let interop_offset = exif_offset + exif_size;
    if has_exif {
        ifd0.push(Out::Pointer(EXIF_POINTER, exif_offset));
    }
    if has_interop {
        exif_ifd.push(Out::Pointer(INTEROP_POINTER, interop_offset));
    }

    let mut out = Vec::with_capacity(interop_offset as usize + ifd_size(&interop_ifd) as usize);
    out.extend_from_slice(match order {
        ByteOrder::Little => b"II\x2a\x00",
        ByteOrder::Big => b"MM\x00\x2a",
    });
    order.put_u32(&mut out, 8);
    write_ifd(order, &mut out, ifd0);
    if has_exif {
        debug_assert_eq!(out.len(), exif_offset as usize);
        write_ifd(order, &mut out, exif_ifd);
    }
    if has_interop {
        debug_assert_eq!(out.len(), interop_offset as usize);
        write_ifd(order, &mut out, interop_ifd);
    }
    out
}

#[derive(Debug)]
enum Out<'a, 'b> {
    Raw(&'b KeptEntry<'a>),
    Pointer(u16, u32),
}

impl Out<'_, '_> {
    fn tag(&self) -> u16 {
        match self {
            Out::Raw(entry) => entry.tag,
            Out::Pointer(tag, _) => *tag,
        }
    }

    /// Bytes of value data stored after the IFD (values of up to 4 bytes sit in the entry).
    fn outside_len(&self) -> u32 {
        match self {
            Out::Raw(entry) if entry.value.len() > 4 => even(entry.value.len() as u32),
            _ => 0,
        }
    }
}

fn even(len: u32) -> u32 {
    len + (len & 1)
}

/// The bytes an IFD takes with its values: count, entries, next-IFD link, values.
fn ifd_size(entries: &[Out]) -> u32 {
    2 + 12 * entries.len() as u32 + 4 + entries.iter().map(Out::outside_len).sum::<u32>()
}

fn write_ifd(order: ByteOrder, out: &mut Vec<u8>, mut entries: Vec<Out>) {
    // TIFF wants entries in ascending tag order.
    entries.sort_by_key(Out::tag);
    let start = out.len() as u32;
    let mut data_offset = start + 2 + 12 * entries.len() as u32 + 4;
    let mut data = Vec::new();
    order.put_u16(out, entries.len() as u16);
    for entry in &entries {
        match entry {
            Out::Raw(kept) => {
                order.put_u16(out, kept.tag);
                order.put_u16(out, kept.kind);
                order.put_u32(out, kept.count);
                if kept.value.len() <= 4 {
                    let mut inline = [0u8; 4];
                    inline[..kept.value.len()].copy_from_slice(kept.value);
                    out.extend_from_slice(&inline);
                } else {
                    order.put_u32(out, data_offset);
                    data.extend_from_slice(kept.value);
                    if kept.value.len() % 2 == 1 {
                        data.push(0);
                    }
                    data_offset += entry.outside_len();
                }
            }
            Out::Pointer(tag, offset) => {
                order.put_u16(out, *tag);
                order.put_u16(out, 4);
                order.put_u32(out, 1);
                order.put_u32(out, *offset);
            }
        }
    }
    order.put_u32(out, 0);
    out.extend_from_slice(&data);
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// Tag, type, count and value bytes of an entry to write.
    type TestEntry = (u16, u16, u32, Vec<u8>);

    /// A little TIFF builder for tests: entries are (tag, type, count, value bytes), values
    /// of more than 4 bytes are placed after the IFD.
    pub(in crate::privacy) fn build(big_endian: bool, ifds: &[Vec<TestEntry>]) -> Vec<u8> {
        // IFDs are laid out one after the other; entries whose type is 4 and whose tag is a
        // pointer get the offset of the IFD with the index given in their value's first byte.
        let order = if big_endian {
            ByteOrder::Big
        } else {
            ByteOrder::Little
        };
        let sizes: Vec<u32> = ifds
            .iter()
            .map(|ifd| {
                2 + 12 * ifd.len() as u32
                    + 4
                    + ifd
                        .iter()
                        .map(|e| {
                            if e.3.len() > 4 {
                                even(e.3.len() as u32)
                            } else {
                                0
                            }
                        })
                        .sum::<u32>()
            })
            .collect();
        let offsets: Vec<u32> = sizes
            .iter()
            .scan(8u32, |at, size| {
                let this = *at;
                *at += size;
                Some(this)
            })
            .collect();
        let mut out = Vec::new();
        out.extend_from_slice(if big_endian {
            b"MM\x00\x2a"
        } else {
            b"II\x2a\x00"
        });
        order.put_u32(&mut out, 8);
        for (i, ifd) in ifds.iter().enumerate() {
            let mut data_offset = offsets[i] + 2 + 12 * ifd.len() as u32 + 4;
            let mut data = Vec::new();
            order.put_u16(&mut out, ifd.len() as u16);
            for (tag, kind, count, value) in ifd {
                order.put_u16(&mut out, *tag);
                order.put_u16(&mut out, *kind);
                order.put_u32(&mut out, *count);
                if *kind == 4 && matches!(*tag, EXIF_POINTER | GPS_POINTER | INTEROP_POINTER) {
                    order.put_u32(&mut out, offsets[usize::from(value[0])]);
                } else if value.len() <= 4 {
                    let mut inline = [0u8; 4];
                    inline[..value.len()].copy_from_slice(value);
                    out.extend_from_slice(&inline);
                } else {
                    order.put_u32(&mut out, data_offset);
                    data.extend_from_slice(value);
                    if value.len() % 2 == 1 {
                        data.push(0);
                    }
                    data_offset += even(value.len() as u32);
                }
            }
            order.put_u32(&mut out, 0);
            out.extend_from_slice(&data);
        }
        out
    }

    fn ascii(text: &str) -> (u32, Vec<u8>) {
        let mut bytes = text.as_bytes().to_vec();
        bytes.push(0);
        (bytes.len() as u32, bytes)
    }

    /// IFD0 with Make, Artist and pointers; an EXIF IFD with DateTimeOriginal, a serial and a
    /// maker note; a GPS IFD with a latitude.
    pub(in crate::privacy) fn sample(big_endian: bool) -> Vec<u8> {
        let (make_len, make) = ascii("Acme");
        let (artist_len, artist) = ascii("Jane Doe");
        let (date_len, date) = ascii("2024:05:06 07:08:09");
        let (serial_len, serial) = ascii("SN123456789");
        let orientation = if big_endian { vec![0, 6] } else { vec![6, 0] };
        build(
            big_endian,
            &[
                vec![
                    (0x010f, 2, make_len, make),
                    (0x0112, 3, 1, orientation),
                    (0x013b, 2, artist_len, artist),
                    (EXIF_POINTER, 4, 1, vec![1]),
                    (GPS_POINTER, 4, 1, vec![2]),
                ],
                vec![
                    (0x9003, 2, date_len, date),
                    (0x927c, 7, 6, b"Nikon\0".to_vec()),
                    (0xa431, 2, serial_len, serial),
                ],
                vec![(0x0001, 2, 2, b"N\0".to_vec()), (0x0002, 5, 3, vec![1; 24])],
            ],
        )
    }

    #[test]
    fn gps_serial_owner_and_maker_note_go_and_safe_tags_stay() {
        for big_endian in [false, true] {
            let mut report = PrivacyReport::default();
            let Cleaned::Rebuilt(out) = clean(&sample(big_endian), &mut report) else {
                panic!("expected a rebuilt block");
            };
            let fields: Vec<_> = report
                .removed
                .iter()
                .map(|r| (r.field.as_str(), r.category, r.location.as_str()))
                .collect();
            assert_eq!(
                fields,
                [
                    ("Artist", Category::Owner, IFD0),
                    ("MakerNote", Category::Other, EXIF_IFD),
                    ("SerialNumber", Category::Serial, EXIF_IFD),
                    ("GPSLatitudeRef", Category::Gps, GPS_IFD),
                    ("GPSLatitude", Category::Gps, GPS_IFD),
                ]
            );
            let exif = exif::Reader::new()
                .read_raw(out.clone())
                .expect("rebuilt block parses");
            let get = |tag| {
                exif.get_field(tag, exif::In::PRIMARY)
                    .map(|f| f.display_value().to_string())
            };
            assert_eq!(get(exif::Tag::Make).as_deref(), Some("\"Acme\""));
            assert_eq!(
                exif.get_field(exif::Tag::Orientation, exif::In::PRIMARY)
                    .and_then(|f| f.value.get_uint(0)),
                Some(6)
            );
            assert_eq!(
                get(exif::Tag::DateTimeOriginal).as_deref(),
                Some("2024-05-06 07:08:09")
            );
            // kamadak-exif lists no pointer fields: Make, Orientation and DateTimeOriginal.
            assert_eq!(exif.fields().count(), 3);
            assert_eq!(out.len() % 2, 0);
            // The block is clean now, so a second pass leaves it alone.
            let mut again = PrivacyReport::default();
            assert_eq!(clean(&out, &mut again), Cleaned::Unchanged);
            assert!(again.removed.is_empty());
        }
    }

    #[test]
    fn a_block_of_safe_tags_is_unchanged() {
        let (make_len, make) = ascii("Acme");
        let tiff = build(true, &[vec![(0x010f, 2, make_len, make)]]);
        let mut report = PrivacyReport::default();
        assert_eq!(clean(&tiff, &mut report), Cleaned::Unchanged);
    }

    #[test]
    fn a_block_with_only_unsafe_tags_is_empty() {
        let (len, artist) = ascii("Jane Doe");
        let tiff = build(false, &[vec![(0x013b, 2, len, artist)]]);
        let mut report = PrivacyReport::default();
        assert_eq!(clean(&tiff, &mut report), Cleaned::Empty);
        assert_eq!(report.removed[0].category, Category::Owner);
    }

    #[test]
    fn damaged_blocks_never_panic() {
        let good = sample(true);
        let mut report = PrivacyReport::default();
        assert_eq!(
            clean(b"MM\x00\x2a\x00\x00", &mut report),
            Cleaned::Unreadable
        );
        assert_eq!(
            clean(b"XX\x00\x2a\x00\x00\x00\x08", &mut report),
            Cleaned::Unreadable
        );
        // Every truncation and every single-byte corruption of a real block.
        for len in 0..good.len() {
            let _ = clean(&good[..len], &mut PrivacyReport::default());
        }
        for at in 0..good.len() {
            for value in [0x00, 0x01, 0x7f, 0x80, 0xff] {
                let mut bad = good.clone();
                bad[at] = value;
                let mut report = PrivacyReport::default();
                if let Cleaned::Rebuilt(out) = clean(&bad, &mut report) {
                    // Whatever survived must be clean and stable.
                    let mut again = PrivacyReport::default();
                    let second = clean(&out, &mut again);
                    assert!(
                        second == Cleaned::Unchanged,
                        "byte {at} = {value:#x}: second pass removed {:?}",
                        again.removed
                    );
                }
            }
        }
    }

    #[test]
    fn a_bad_gps_pointer_is_reported_as_gps() {
        let tiff = build(false, &[vec![(GPS_POINTER, 2, 4, b"abc\0".to_vec())]]);
        let mut report = PrivacyReport::default();
        assert_eq!(clean(&tiff, &mut report), Cleaned::Empty);
        assert_eq!(report.removed[0].field, "GPSInfo");
        assert_eq!(report.removed[0].category, Category::Gps);
    }
}
