//! The tus header parsers of `curator serve` (`Upload-Length`, `Upload-Metadata` and its
//! `sha256`, `Upload-Offset`, `Upload-Checksum`). The input is split at newlines into the four
//! header values, which go through an HTTP header map as a request's would; the metadata text is
//! also parsed directly, as any UTF-8. Nothing may panic, and metadata that parses must parse
//! again to the same pairs once written back.

#![no_main]

use std::collections::HashMap;

use base64::Engine;
use base64::engine::general_purpose::STANDARD as BASE64;
use curator_service::uploads::{
    declared_sha256, parse_checksum, parse_metadata, parse_upload_length, parse_upload_offset,
};
use http::{HeaderMap, HeaderName, HeaderValue};
use libfuzzer_sys::fuzz_target;

const HEADERS: [&str; 4] = [
    "upload-length",
    "upload-metadata",
    "upload-offset",
    "upload-checksum",
];

fuzz_target!(|data: &[u8]| {
    let mut headers = HeaderMap::new();
    for (name, value) in HEADERS.iter().zip(data.split(|&b| b == b'\n')) {
        if let Ok(value) = HeaderValue::from_bytes(value) {
            headers.insert(HeaderName::from_static(name), value);
        }
    }
    let _ = parse_upload_length(&headers);
    let _ = parse_upload_offset(&headers);
    let _ = parse_checksum(&headers);
    if let Some(text) = headers.get("upload-metadata").and_then(|v| v.to_str().ok())
        && let Ok(metadata) = parse_metadata(text)
    {
        let _ = declared_sha256(&metadata);
    }
    if let Ok(text) = std::str::from_utf8(data)
        && let Ok(metadata) = parse_metadata(text)
    {
        assert_eq!(parse_metadata(&written(&metadata)).ok(), Some(metadata));
    }
});

/// The pairs as a client would send them.
fn written(metadata: &HashMap<String, String>) -> String {
    let mut pairs: Vec<String> = metadata
        .iter()
        .map(|(key, value)| match value.as_str() {
            "" => key.clone(),
            value => format!("{key} {}", BASE64.encode(value)),
        })
        .collect();
    pairs.sort();
    pairs.join(",")
}
