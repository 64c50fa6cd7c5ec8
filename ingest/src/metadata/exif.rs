//! Turning an EXIF block (TIFF-structured bytes) into the fields curator keeps.
//!
//! Parsing is kamadak-exif's, with `continue_on_error` so that a damaged block still yields the
//! fields that were intact. Interpretation is ours and deliberately strict: a value of the wrong
//! type, out of range, or not text is dropped with a warning instead of being passed on, because
//! a wrong capture time or position is worse than a missing one. The field choices follow
//! exiftool (`-n`): IFD0 Make/Model/Orientation, DateTimeOriginal with SubSecTimeOriginal and
//! OffsetTimeOriginal, and the GPS IFD's position and altitude.

use curator_schema::MediaMetadata;
use exif::{Exif, In, Reader, Tag, Value};

/// Parses `tiff` (a TIFF header and IFDs, without any `Exif\0\0` prefix) and fills the EXIF
/// fields of `meta`. Returns the parsed block so that TIFF files can read their image size from
/// it; `None` if nothing could be parsed (a warning says why).
pub(super) fn apply(tiff: Vec<u8>, meta: &mut MediaMetadata) -> Option<Exif> {
    if tiff.is_empty() {
        meta.warnings.push("exif block is empty".to_owned());
        return None;
    }
    let exif = match Reader::new().continue_on_error(true).read_raw(tiff) {
        Ok(exif) => exif,
        Err(exif::Error::PartialResult(partial)) => {
            let (exif, errors) = partial.into_inner();
            // kamadak-exif objects to an Exif, GPS or Interop IFD that links to a next IFD, but
            // only after it has read all of its entries; exiftool ignores the link. Nothing is
            // lost, so it is no damage worth a warning.
            let problems: Vec<String> = errors
                .iter()
                .filter(|e| !matches!(e, exif::Error::InvalidFormat("Unexpected next IFD")))
                .map(|e| lower_first(&e.to_string()))
                .collect();
            if !problems.is_empty() {
                meta.warnings.push(format!(
                    "exif block is damaged ({}), kept the {} fields that could be read",
                    problems.join("; "),
                    exif.fields().len()
                ));
            }
            exif
        }
        Err(e) => {
            meta.warnings.push(format!(
                "exif block cannot be read: {}",
                lower_first(&e.to_string())
            ));
            return None;
        }
    };
    let warnings = &mut meta.warnings;
    meta.orientation = orientation(&exif, warnings);
    meta.camera_make = text(&exif, Tag::Make, warnings);
    meta.camera_model = text(&exif, Tag::Model, warnings);
    capture_time(&exif, meta);
    gps(&exif, meta);
    Some(exif)
}

/// A field of the primary image (IFD0 and the Exif and GPS IFDs hanging from it); IFD1 describes
/// the thumbnail and is ignored.
fn field(exif: &Exif, tag: Tag) -> Option<&Value> {
    exif.get_field(tag, In::PRIMARY).map(|f| &f.value)
}

fn orientation(exif: &Exif, warnings: &mut Vec<String>) -> Option<u16> {
    let value = field(exif, Tag::Orientation)?;
    match value.get_uint(0) {
        Some(v @ 1..=8) => Some(v as u16),
        Some(v) => {
            warnings.push(format!("exif Orientation is {v}, expected 1 to 8; ignored"));
            None
        }
        None => {
            warnings.push(format!(
                "exif Orientation has type {}, expected SHORT; ignored",
                type_name(value)
            ));
            None
        }
    }
}

/// An ASCII field as text: up to the first NUL, trailing spaces trimmed, empty as unknown, and
/// refused (with a warning) if it is not valid UTF-8 or holds control characters, which is what
/// a corrupt block produces.
fn text(exif: &Exif, tag: Tag, warnings: &mut Vec<String>) -> Option<String> {
    let value = field(exif, tag)?;
    let bytes = ascii_first(tag, value, warnings)?;
    let trimmed = trim_end(bytes);
    if trimmed.is_empty() {
        return None;
    }
    match std::str::from_utf8(trimmed) {
        Ok(s) if !s.chars().any(char::is_control) => Some(s.to_owned()),
        _ => {
            warnings.push(format!(
                "exif {tag} is not text (bytes {}); ignored",
                super::hex_bytes(trimmed, 16)
            ));
            None
        }
    }
}

/// The first string of an ASCII field (kamadak-exif splits at NULs, as exiftool stops at the
/// first one); a field of another type gives a warning.
fn ascii_first<'a>(tag: Tag, value: &'a Value, warnings: &mut Vec<String>) -> Option<&'a [u8]> {
    match value {
        Value::Ascii(parts) => parts.first().map(Vec::as_slice),
        other => {
            warnings.push(format!(
                "exif {tag} has type {}, expected ASCII; ignored",
                type_name(other)
            ));
            None
        }
    }
}

fn trim_end(bytes: &[u8]) -> &[u8] {
    let end = bytes
        .iter()
        .rposition(|&b| b != b' ' && b != 0)
        .map_or(0, |i| i + 1);
    &bytes[..end]
}

fn trim(bytes: &[u8]) -> &[u8] {
    let trimmed = trim_end(bytes);
    let start = trimmed
        .iter()
        .position(|&b| b != b' ')
        .unwrap_or(trimmed.len());
    &trimmed[start..]
}

/// Shows a field's bytes in a message, escaping anything that is not printable.
fn shown(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).escape_debug().to_string()
}

/// A local wall-clock time as EXIF writes it, with the sub-second digits kept as written.
#[derive(Debug, Clone, PartialEq, Eq)]
struct LocalTime {
    year: i64,
    month: u32,
    day: u32,
    hour: u32,
    minute: u32,
    second: u32,
    fraction: Option<String>,
}

impl LocalTime {
    fn format(&self) -> String {
        let mut text = format!(
            "{:04}-{:02}-{:02}T{:02}:{:02}:{:02}",
            self.year, self.month, self.day, self.hour, self.minute, self.second
        );
        if let Some(fraction) = &self.fraction {
            text.push('.');
            text.push_str(fraction);
        }
        text
    }
}

fn capture_time(exif: &Exif, meta: &mut MediaMetadata) {
    let warnings = &mut meta.warnings;
    // DateTimeOriginal only, as exiftool: DateTime is the last edit and DateTimeDigitized the
    // scan of a film photo, neither is when the photo was taken.
    let Some(value) = field(exif, Tag::DateTimeOriginal) else {
        return;
    };
    let Some(bytes) = ascii_first(Tag::DateTimeOriginal, value, warnings) else {
        return;
    };
    let mut local = match parse_datetime(bytes) {
        Ok(local) => local,
        Err(message) => {
            warnings.push(message);
            return;
        }
    };
    if let Some(subsec) = subsec(exif, warnings) {
        match &local.fraction {
            // Some Android phones write "17:46:33.847" into DateTimeOriginal itself; those
            // digits are the sub-seconds, and a second opinion from SubSecTimeOriginal is noted.
            Some(inline) if *inline != subsec => warnings.push(format!(
                "exif DateTimeOriginal has sub-seconds .{inline} but SubSecTimeOriginal is {subsec}; kept .{inline}"
            )),
            Some(_) => {}
            None => local.fraction = Some(subsec),
        }
    }
    meta.captured_at = Some(local.format());
    let Some(offset_minutes) = offset(exif, meta) else {
        return;
    };
    match utc(&local, offset_minutes) {
        Some(utc) => meta.captured_at_utc = Some(utc),
        None => meta.warnings.push(format!(
            "capture time {} with offset {} falls outside the years 0000 to 9999; no UTC time",
            local.format(),
            meta.captured_at_offset.as_deref().unwrap_or("")
        )),
    }
}

/// Parses `YYYY:MM:DD HH:MM:SS` with an optional `.digits` fraction (a non-standard form some
/// phones write). Dashes in the date and a `T` separator are accepted because some editors write
/// them. Blank and all-zero values mean "unknown" and give a warning, not a time.
fn parse_datetime(bytes: &[u8]) -> Result<LocalTime, String> {
    let text = trim(bytes);
    if text.iter().all(|&b| b == b' ' || b == b':') {
        return Err("exif DateTimeOriginal is blank, treated as unknown".to_owned());
    }
    let wrong = || {
        format!(
            "exif DateTimeOriginal is \"{}\", expected YYYY:MM:DD HH:MM:SS; ignored",
            shown(text)
        )
    };
    if text.len() < 19 {
        return Err(wrong());
    }
    let (main, rest) = text.split_at(19);
    let separators_ok = matches!(main[4], b':' | b'-')
        && main[7] == main[4]
        && matches!(main[10], b' ' | b'T')
        && main[13] == b':'
        && main[16] == b':';
    let digit_positions = [0, 1, 2, 3, 5, 6, 8, 9, 11, 12, 14, 15, 17, 18];
    if !separators_ok || !digit_positions.iter().all(|&i| main[i].is_ascii_digit()) {
        return Err(wrong());
    }
    let number = |range: std::ops::Range<usize>| {
        main[range]
            .iter()
            .fold(0u32, |n, &b| n * 10 + u32::from(b - b'0'))
    };
    let fraction = match rest {
        [] => None,
        [b'.', digits @ ..]
            if !digits.is_empty() && digits.len() <= 9 && digits.iter().all(u8::is_ascii_digit) =>
        {
            Some(String::from_utf8_lossy(digits).into_owned())
        }
        _ => return Err(wrong()),
    };
    let local = LocalTime {
        year: i64::from(number(0..4)),
        month: number(5..7),
        day: number(8..10),
        hour: number(11..13),
        minute: number(14..16),
        second: number(17..19),
        fraction,
    };
    if local.year == 0 && local.month == 0 && local.day == 0 {
        return Err(format!(
            "exif DateTimeOriginal is \"{}\", an unset clock; treated as unknown",
            shown(text)
        ));
    }
    let valid = (1..=12).contains(&local.month)
        && local.day >= 1
        && local.day <= days_in_month(local.year, local.month)
        && local.hour <= 23
        && local.minute <= 59
        && local.second <= 59;
    if !valid {
        return Err(format!(
            "exif DateTimeOriginal is \"{}\", which is not a valid date and time; ignored",
            shown(text)
        ));
    }
    Ok(local)
}

/// SubSecTimeOriginal's digits as written ("00" stays "00": they are a decimal fraction).
fn subsec(exif: &Exif, warnings: &mut Vec<String>) -> Option<String> {
    let value = field(exif, Tag::SubSecTimeOriginal)?;
    let digits = trim(ascii_first(Tag::SubSecTimeOriginal, value, warnings)?);
    if digits.is_empty() {
        return None;
    }
    if digits.len() > 9 || !digits.iter().all(u8::is_ascii_digit) {
        warnings.push(format!(
            "exif SubSecTimeOriginal is \"{}\", expected 1 to 9 digits; ignored",
            shown(digits)
        ));
        return None;
    }
    Some(String::from_utf8_lossy(digits).into_owned())
}

/// OffsetTimeOriginal (`+03:00`) as minutes east of UTC; also sets `captured_at_offset`.
fn offset(exif: &Exif, meta: &mut MediaMetadata) -> Option<i64> {
    let value = field(exif, Tag::OffsetTimeOriginal)?;
    let text = trim(ascii_first(
        Tag::OffsetTimeOriginal,
        value,
        &mut meta.warnings,
    )?);
    if text.iter().all(|&b| b == b' ' || b == b':') {
        meta.warnings
            .push("exif OffsetTimeOriginal is blank, treated as unknown".to_owned());
        return None;
    }
    let parsed = match text {
        [sign @ (b'+' | b'-'), h1, h2, b':', m1, m2]
            if [h1, h2, m1, m2].iter().all(|b| b.is_ascii_digit()) =>
        {
            let hours = i64::from((h1 - b'0') * 10 + (h2 - b'0'));
            let minutes = i64::from((m1 - b'0') * 10 + (m2 - b'0'));
            // Real offsets run from -12:00 to +14:00; 18 hours is ISO 8601's limit.
            (hours <= 18 && minutes <= 59).then(|| {
                let total = hours * 60 + minutes;
                if *sign == b'-' { -total } else { total }
            })
        }
        _ => None,
    };
    match parsed {
        Some(minutes) => {
            meta.captured_at_offset = Some(String::from_utf8_lossy(text).into_owned());
            Some(minutes)
        }
        None => {
            meta.warnings.push(format!(
                "exif OffsetTimeOriginal is \"{}\", expected +HH:MM or -HH:MM; ignored",
                shown(text)
            ));
            None
        }
    }
}

/// The UTC instant of a local time `offset_minutes` east of UTC, formatted with `Z`; `None` if
/// it leaves the four-digit years.
fn utc(local: &LocalTime, offset_minutes: i64) -> Option<String> {
    let seconds = days_from_civil(local.year, local.month, local.day) * 86_400
        + i64::from(local.hour * 3600 + local.minute * 60 + local.second)
        - offset_minutes * 60;
    let days = seconds.div_euclid(86_400);
    let of_day = seconds.rem_euclid(86_400);
    let (year, month, day) = civil_from_days(days);
    if !(0..=9999).contains(&year) {
        return None;
    }
    let shifted = LocalTime {
        year,
        month,
        day,
        hour: (of_day / 3600) as u32,
        minute: (of_day % 3600 / 60) as u32,
        second: (of_day % 60) as u32,
        fraction: local.fraction.clone(),
    };
    Some(shifted.format() + "Z")
}

fn is_leap(year: i64) -> bool {
    (year % 4 == 0 && year % 100 != 0) || year % 400 == 0
}

fn days_in_month(year: i64, month: u32) -> u32 {
    match month {
        1 | 3 | 5 | 7 | 8 | 10 | 12 => 31,
        4 | 6 | 9 | 11 => 30,
        2 if is_leap(year) => 29,
        2 => 28,
        _ => 0,
    }
}

/// Days since 1970-01-01 of a proleptic Gregorian date (Howard Hinnant's `days_from_civil`).
pub(crate) fn days_from_civil(year: i64, month: u32, day: u32) -> i64 {
    let y = if month <= 2 { year - 1 } else { year };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let m = i64::from(month);
    let doy = (153 * (if m > 2 { m - 3 } else { m + 9 }) + 2) / 5 + i64::from(day) - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// The inverse of [`days_from_civil`].
pub(crate) fn civil_from_days(days: i64) -> (i64, u32, u32) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let month = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let year = yoe + era * 400 + i64::from(month <= 2);
    (year, month, day)
}

fn gps(exif: &Exif, meta: &mut MediaMetadata) {
    let latitude = coordinate(
        exif,
        Tag::GPSLatitude,
        Tag::GPSLatitudeRef,
        (b'N', b'S'),
        90.0,
    );
    let longitude = coordinate(
        exif,
        Tag::GPSLongitude,
        Tag::GPSLongitudeRef,
        (b'E', b'W'),
        180.0,
    );
    match (latitude, longitude) {
        (Ok(Some(lat)), Ok(Some(lon))) => {
            // Phones without a fix write zeros; 0,0 is in the Gulf of Guinea and no volunteer
            // photographs groceries there. The altitude of such a non-fix is dropped with it.
            if lat == 0.0 && lon == 0.0 {
                meta.warnings
                    .push("GPS position is 0,0 (null island), treated as unknown".to_owned());
                return;
            }
            meta.gps_latitude = Some(lat);
            meta.gps_longitude = Some(lon);
        }
        (Ok(None), Ok(None)) => {}
        (Ok(Some(_)), Ok(None)) => meta
            .warnings
            .push("GPS has a latitude but no longitude; position ignored".to_owned()),
        (Ok(None), Ok(Some(_))) => meta
            .warnings
            .push("GPS has a longitude but no latitude; position ignored".to_owned()),
        (lat, lon) => {
            // A position is useless with one half missing, so one bad half drops both.
            meta.warnings.extend(lat.err());
            meta.warnings.extend(lon.err());
            meta.warnings.push("GPS position ignored".to_owned());
        }
    }
    match altitude(exif) {
        Ok(altitude) => meta.gps_altitude_m = altitude,
        Err(message) => meta.warnings.push(message),
    }
}

/// One coordinate in signed decimal degrees from its (degrees, minutes, seconds) rationals and
/// its hemisphere reference. Minutes and seconds may be fractional ("degrees and decimal
/// minutes" is common on Android); a zero denominator, a missing reference or an out-of-range
/// value is an error, never a guess.
fn coordinate(
    exif: &Exif,
    tag: Tag,
    ref_tag: Tag,
    (positive, negative): (u8, u8),
    max_degrees: f64,
) -> Result<Option<f64>, String> {
    let Some(value) = field(exif, tag) else {
        return Ok(None);
    };
    let Some(parts) = rationals(value) else {
        return Err(format!(
            "exif {tag} has type {}, expected RATIONAL",
            type_name(value)
        ));
    };
    let listed = || {
        parts
            .iter()
            .map(|(n, d)| format!("{n}/{d}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    if parts.is_empty() || parts.len() > 3 {
        return Err(format!(
            "exif {tag} has {} values ({}), expected degrees, minutes and seconds",
            parts.len(),
            listed()
        ));
    }
    if parts.iter().any(|&(_, d)| d == 0) {
        return Err(format!("exif {tag} has a zero denominator ({})", listed()));
    }
    // The sign belongs in the reference; a negative part would contradict it.
    if parts.iter().any(|&(n, d)| n < 0 || d < 0) {
        return Err(format!(
            "exif {tag} has a negative part ({}), expected unsigned values and a hemisphere reference",
            listed()
        ));
    }
    let part = |i: usize| parts.get(i).map_or(0.0, |&(n, d)| n as f64 / d as f64);
    let (degrees, minutes, seconds) = (part(0), part(1), part(2));
    if minutes >= 60.0 || seconds >= 60.0 {
        return Err(format!(
            "exif {tag} is {}, expected minutes and seconds below 60",
            listed()
        ));
    }
    let magnitude = degrees + minutes / 60.0 + seconds / 3600.0;
    if magnitude > max_degrees {
        return Err(format!(
            "exif {tag} is {magnitude}°, expected at most {max_degrees}°"
        ));
    }
    let Some(ref_value) = field(exif, ref_tag) else {
        return Err(format!(
            "exif {tag} has no {ref_tag}, so its hemisphere is unknown"
        ));
    };
    let hemisphere = match ref_value {
        Value::Ascii(parts) => parts.first().map(|p| trim(p).to_ascii_uppercase()),
        _ => None,
    };
    match hemisphere.as_deref() {
        Some([b]) if *b == positive => Ok(Some(magnitude)),
        Some([b]) if *b == negative => Ok(Some(-magnitude)),
        _ => Err(format!(
            "exif {ref_tag} is {}, expected \"{}\" or \"{}\"",
            describe_value(ref_value),
            char::from(positive),
            char::from(negative)
        )),
    }
}

/// GPSAltitude in metres, negative when GPSAltitudeRef is 1 (below sea level). A missing
/// reference means above sea level, the EXIF default.
fn altitude(exif: &Exif) -> Result<Option<f64>, String> {
    let Some(value) = field(exif, Tag::GPSAltitude) else {
        return Ok(None);
    };
    let Some(parts) = rationals(value) else {
        return Err(format!(
            "exif GPSAltitude has type {}, expected RATIONAL; ignored",
            type_name(value)
        ));
    };
    let Some(&(num, denom)) = parts.first() else {
        return Err("exif GPSAltitude has no value; ignored".to_owned());
    };
    if denom == 0 {
        return Err(format!(
            "exif GPSAltitude has a zero denominator ({num}/{denom}); ignored"
        ));
    }
    if num < 0 || denom < 0 {
        return Err(format!(
            "exif GPSAltitude is negative ({num}/{denom}), expected an unsigned value and GPSAltitudeRef; ignored"
        ));
    }
    let metres = num as f64 / denom as f64;
    let below = match field(exif, Tag::GPSAltitudeRef) {
        None => false,
        Some(ref_value) => match ref_value.get_uint(0) {
            Some(0) => false,
            Some(1) => true,
            _ => {
                return Err(format!(
                    "exif GPSAltitudeRef is {}, expected 0 (above sea level) or 1 (below); altitude ignored",
                    describe_value(ref_value)
                ));
            }
        },
    };
    // Higher than any balloon a phone rides: a wrapped or garbage value.
    if metres > 100_000.0 {
        return Err(format!(
            "exif GPSAltitude is {metres} m, expected at most 100 km; ignored"
        ));
    }
    Ok(Some(if below { -metres } else { metres }))
}

/// Unsigned or signed rationals as (numerator, denominator). EXIF says RATIONAL for the GPS
/// tags, but some phones (the Nokia 8.3 among them) write SRATIONAL; exiftool reads both.
fn rationals(value: &Value) -> Option<Vec<(i64, i64)>> {
    match value {
        Value::Rational(v) => Some(
            v.iter()
                .map(|r| (i64::from(r.num), i64::from(r.denom)))
                .collect(),
        ),
        Value::SRational(v) => Some(
            v.iter()
                .map(|r| (i64::from(r.num), i64::from(r.denom)))
                .collect(),
        ),
        _ => None,
    }
}

/// A value for messages: its text if ASCII, else its type and first number.
fn describe_value(value: &Value) -> String {
    match value {
        Value::Ascii(parts) => match parts.first() {
            Some(p) => format!("\"{}\"", shown(p)),
            None => "empty".to_owned(),
        },
        other => match other.get_uint(0) {
            Some(n) => format!("{n}"),
            None => format!("of type {}", type_name(other)),
        },
    }
}

fn type_name(value: &Value) -> &'static str {
    match value {
        Value::Byte(_) => "BYTE",
        Value::Ascii(_) => "ASCII",
        Value::Short(_) => "SHORT",
        Value::Long(_) => "LONG",
        Value::Rational(_) => "RATIONAL",
        Value::SByte(_) => "SBYTE",
        Value::Undefined(..) => "UNDEFINED",
        Value::SShort(_) => "SSHORT",
        Value::SLong(_) => "SLONG",
        Value::SRational(_) => "SRATIONAL",
        Value::Float(_) => "FLOAT",
        Value::Double(_) => "DOUBLE",
        Value::Unknown(..) => "unknown",
    }
}

/// kamadak-exif's messages start upper-case; ours are embedded mid-sentence.
fn lower_first(text: &str) -> String {
    let mut chars = text.chars();
    match chars.next() {
        Some(first) => first.to_lowercase().chain(chars).collect(),
        None => String::new(),
    }
}

#[cfg(test)]
mod unit {
    use super::*;

    #[test]
    fn civil_days_round_trip() {
        for days in [-800_000, -1, 0, 1, 10_957, 19_000, 2_932_896] {
            let (y, m, d) = civil_from_days(days);
            assert_eq!(days_from_civil(y, m, d), days);
        }
        assert_eq!(days_from_civil(1970, 1, 1), 0);
        assert_eq!(days_from_civil(2000, 3, 1), 11_017);
    }

    #[test]
    fn utc_crosses_midnight_and_years() {
        let local = parse_datetime(b"2022:01:01 01:30:00.5").unwrap();
        assert_eq!(utc(&local, 180).unwrap(), "2021-12-31T22:30:00.5Z");
        let local = parse_datetime(b"2020:02:28 23:00:00").unwrap();
        assert_eq!(utc(&local, -90).unwrap(), "2020-02-29T00:30:00Z");
    }

    #[test]
    fn datetime_forms() {
        assert_eq!(
            parse_datetime(b"2018:06:26 17:46:33.847").unwrap().format(),
            "2018-06-26T17:46:33.847"
        );
        assert_eq!(
            parse_datetime(b"2018-06-26T17:46:33").unwrap().format(),
            "2018-06-26T17:46:33"
        );
        assert!(
            parse_datetime(b"0000:00:00 00:00:00")
                .unwrap_err()
                .contains("unset")
        );
        assert!(
            parse_datetime(b"    :  :     :  :  ")
                .unwrap_err()
                .contains("blank")
        );
        assert!(
            parse_datetime(b"2019:02:29 10:00:00")
                .unwrap_err()
                .contains("not a valid")
        );
        assert!(parse_datetime(b"2019:02:20 10:00:00+02:00").is_err());
        assert!(parse_datetime(b"2019:02:20").is_err());
    }
}
