//! Container metadata phones write: QuickTime `meta`/`keys`/`ilst` (iPhone: make, model,
//! software, local creation date, ISO 6709 location; Android: `com.android.version`), iTunes-style
//! `ilst` items, and the classic `udta` text atoms (`©xyz`, `©mak`, `©mod`, `©swr`).
//!
//! All of it is optional: a damaged metadata box becomes a warning, never a failed video.

use super::VideoInfo;
use super::boxes::{Bytes, boxes, fourcc};

/// Reads the `udta` and `meta` boxes among `moov`'s children into `info`.
pub(super) fn read_movie_metadata(moov: &[u8], info: &mut VideoInfo) {
    // Keys take precedence over udta atoms (they come from the same camera, but the keys are
    // the richer, newer form), so they are read first and udta only fills gaps.
    for b in boxes(moov) {
        let Ok(b) = b else { break };
        if &b.kind == b"meta" {
            read_meta(b.body, info);
        }
    }
    for b in boxes(moov) {
        let Ok(b) = b else { break };
        if &b.kind == b"udta" {
            read_udta(b.body, info);
        }
    }
}

fn read_udta(udta: &[u8], info: &mut VideoInfo) {
    for b in boxes(udta) {
        let b = match b {
            Ok(b) => b,
            Err(e) => {
                info.warnings.push(format!("udta box: {e}"));
                break;
            }
        };
        match &b.kind {
            b"meta" => read_meta(b.body, info),
            b"\xa9xyz" => {
                if let Some(text) = udta_text(b.body) {
                    set_location(info, &text);
                }
            }
            b"\xa9mak" => fill(&mut info.make, udta_text(b.body)),
            b"\xa9mod" => fill(&mut info.model, udta_text(b.body)),
            b"\xa9swr" => fill(&mut info.software, udta_text(b.body)),
            _ => {}
        }
    }
}

fn fill(slot: &mut Option<String>, value: Option<String>) {
    if slot.is_none() {
        *slot = value.filter(|v| !v.is_empty());
    }
}

/// A QuickTime international text atom: u16 length, u16 language, then the text. 3GPP writers
/// sometimes put the text straight in the body; that is accepted too.
fn udta_text(body: &[u8]) -> Option<String> {
    if body.len() >= 4 {
        let len = usize::from(u16::from_be_bytes([body[0], body[1]]));
        if len > 0 && 4 + len <= body.len() {
            return Some(clean_text(&body[4..4 + len]));
        }
    }
    let text = clean_text(body);
    (!text.is_empty()).then_some(text)
}

fn clean_text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes)
        .trim_matches(|c: char| c == '\0' || c.is_whitespace())
        .to_owned()
}

/// A `meta` box: a full box in ISO files, a plain container in QuickTime files; told apart by
/// whether its body starts with a child box header (`hdlr`) or with 4 bytes of version/flags.
fn read_meta(meta: &[u8], info: &mut VideoInfo) {
    let body = if meta.get(4..8) == Some(b"hdlr") {
        meta
    } else {
        meta.get(4..).unwrap_or_default()
    };
    let mut keys: Vec<String> = Vec::new();
    let mut ilst = None;
    for b in boxes(body) {
        let b = match b {
            Ok(b) => b,
            Err(e) => {
                info.warnings.push(format!("meta box: {e}"));
                break;
            }
        };
        match &b.kind {
            b"keys" => match read_keys(b.body) {
                Ok(k) => keys = k,
                Err(e) => info.warnings.push(format!("meta box: {e}")),
            },
            b"ilst" => ilst = Some(b.body),
            _ => {}
        }
    }
    let Some(ilst) = ilst else { return };
    for item in boxes(ilst) {
        let item = match item {
            Ok(item) => item,
            Err(e) => {
                info.warnings.push(format!("ilst box: {e}"));
                break;
            }
        };
        // With `keys`, an item's type is the 1-based index of its key; otherwise it is an
        // iTunes-style four-character name.
        let index = u32::from_be_bytes(item.kind) as usize;
        let name = match index.checked_sub(1).and_then(|i| keys.get(i)) {
            Some(key) => key.clone(),
            None => fourcc(item.kind),
        };
        let Some(value) = item_text(item.body) else {
            continue;
        };
        match name.as_str() {
            "com.apple.quicktime.make" | "©mak" => fill(&mut info.make, Some(value)),
            "com.apple.quicktime.model" | "©mod" => fill(&mut info.model, Some(value)),
            "com.apple.quicktime.software" | "com.android.version" | "©swr" | "©too" => {
                fill(&mut info.software, Some(value))
            }
            "com.apple.quicktime.creationdate" => fill(&mut info.local_creation, Some(value)),
            "com.apple.quicktime.location.ISO6709" | "©xyz" => set_location(info, &value),
            _ => {}
        }
    }
}

/// A `keys` box: version/flags, count, then (size, namespace, name) entries.
fn read_keys(body: &[u8]) -> Result<Vec<String>, super::VideoError> {
    let mut b = Bytes::new(body, "keys");
    b.skip(4)?;
    let n = b.u32()?;
    // Each entry takes at least its 8-byte header.
    let n = b.entries(n, 8)?;
    let mut keys = Vec::with_capacity(n);
    for _ in 0..n {
        let size = b.u32()? as usize;
        b.skip(4)?; // namespace, `mdta`
        let name = b.take(size.saturating_sub(8))?;
        keys.push(String::from_utf8_lossy(name).into_owned());
    }
    Ok(keys)
}

/// The text of an `ilst` item's `data` child (type 1, UTF-8; type 2, UTF-16 is rare and
/// skipped), or `None` for other types.
fn item_text(item: &[u8]) -> Option<String> {
    for b in boxes(item) {
        let b = b.ok()?;
        if &b.kind == b"data" {
            let mut r = Bytes::new(b.body, "data");
            let kind = r.u32().ok()? & 0x00ff_ffff;
            r.skip(4).ok()?; // locale
            if kind == 1 {
                let text = clean_text(r.rest());
                return (!text.is_empty()).then_some(text);
            }
            return None;
        }
    }
    None
}

fn set_location(info: &mut VideoInfo, text: &str) {
    if info.location.is_some() {
        return;
    }
    match parse_iso6709(text) {
        Some((lat, lon, _)) if lat == 0.0 && lon == 0.0 => info
            .warnings
            .push("GPS position is 0,0 (null island), treated as unknown".to_owned()),
        Some(location) => info.location = Some(location),
        None => info.warnings.push(format!(
            "location `{text}`: expected ISO 6709 like `+51.5007-000.1290/`, could not read it"
        )),
    }
}

/// Parses an ISO 6709 point: latitude (±DD, ±DDMM or ±DDMMSS, each with optional decimals),
/// longitude (±DDD, ±DDDMM, ±DDDMMSS), an optional altitude in metres, then an optional `CRS`
/// and the closing `/`.
pub(super) fn parse_iso6709(text: &str) -> Option<(f64, f64, Option<f64>)> {
    let text = text.trim();
    let text = text.strip_suffix('/').unwrap_or(text);
    let text = match text.find("CRS") {
        Some(i) => &text[..i],
        None => text,
    };
    let mut parts = Vec::new();
    let mut start = None;
    for (i, c) in text.char_indices() {
        if c == '+' || c == '-' {
            if let Some(s) = start {
                parts.push(&text[s..i]);
            }
            start = Some(i);
        } else if !(c.is_ascii_digit() || c == '.') || start.is_none() {
            return None;
        }
    }
    parts.push(&text[start?..]);
    if parts.len() < 2 || parts.len() > 3 {
        return None;
    }
    let lat = angle(parts[0], 2)?;
    let lon = angle(parts[1], 3)?;
    if lat.abs() > 90.0 || lon.abs() > 180.0 {
        return None;
    }
    let alt = match parts.get(2) {
        Some(p) => Some(p.parse::<f64>().ok().filter(|a| a.is_finite())?),
        None => None,
    };
    Some((lat, lon, alt))
}

/// One signed ISO 6709 angle with `degree_digits` digits of whole degrees.
fn angle(part: &str, degree_digits: usize) -> Option<f64> {
    let (sign, digits) = part.split_at(1);
    let sign = if sign == "-" { -1.0 } else { 1.0 };
    let whole_len = digits.find('.').unwrap_or(digits.len());
    let (whole, fraction) = digits.split_at(whole_len);
    if fraction.len() == 1 || whole.is_empty() {
        return None;
    }
    let fraction: f64 = if fraction.is_empty() {
        0.0
    } else {
        format!("0{fraction}").parse().ok()?
    };
    let number = |s: &str| s.parse::<f64>().ok();
    let value = if whole.len() == degree_digits {
        number(whole)? + fraction
    } else if whole.len() == degree_digits + 2 {
        let (d, m) = whole.split_at(degree_digits);
        number(d)? + (number(m)? + fraction) / 60.0
    } else if whole.len() == degree_digits + 4 {
        let (d, rest) = whole.split_at(degree_digits);
        let (m, s) = rest.split_at(2);
        number(d)? + number(m)? / 60.0 + (number(s)? + fraction) / 3600.0
    } else {
        return None;
    };
    Some(sign * value)
}
