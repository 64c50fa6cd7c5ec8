//! The stable finding codes of `validate short`, their severity and what each means, so that
//! `curator validate --explain CODE` and the README can document every code from one table.

use super::Severity;

/// Every finding code: (code, severity, explanation).
pub const FINDING_CODES: &[(&str, Severity, &str)] = &[
    (
        "view-missing",
        Severity::Error,
        "No model view claims this cell of the product's 3 x 12 grid (elevation and rotation), \
         so the product cannot supply TS1 nor any subset that needs the cell.",
    ),
    (
        "view-duplicate-cell",
        Severity::Error,
        "Two or more files (views, or masks) claim the same cell of a product's grid. All of them \
         are kept in the store; a maintainer must decide which one belongs there.",
    ),
    (
        "view-bad-cell",
        Severity::Error,
        "A model view or mask names no valid cell: its elevation is not 17, 47 or 68 cm, or its \
         rotation is not one of 0..330 degrees in steps of 30.",
    ),
    (
        "view-product-unknown",
        Severity::Error,
        "A model view or mask belongs to a product that is not in the catalogue.",
    ),
    (
        "view-wrong-size",
        Severity::Error,
        "The view's pixel size is not one of the accepted sizes (by default the full size \
         4928x3264 or the rendition 986x653).",
    ),
    (
        "view-camera-mismatch",
        Severity::Warning,
        "The view's camera make and model differ from the one most of the product's views were \
         taken with, so it probably comes from another session or rig.",
    ),
    (
        "view-orientation",
        Severity::Warning,
        "The view carries an EXIF orientation other than 1 (normal), so viewers and decoders may \
         rotate it unlike its siblings.",
    ),
    (
        "view-unreadable",
        Severity::Error,
        "The view's pixels could not be decoded completely (corrupt or truncated file).",
    ),
    (
        "view-not-analysed",
        Severity::Warning,
        "The view has no pixel analysis yet, so its readability, size and duplicates could not \
         be checked; run the analysis and validate again.",
    ),
    (
        "mask-missing",
        Severity::Error,
        "The cell has a view but no object mask.",
    ),
    (
        "mask-size-mismatch",
        Severity::Error,
        "The mask's pixel size differs from its view's, so it cannot be laid over the view.",
    ),
    (
        "mask-not-binary",
        Severity::Error,
        "The mask holds grey levels other than the accepted ones (by default only 0 and 255).",
    ),
    (
        "mask-empty",
        Severity::Error,
        "The mask has no object pixel at all (a blank mask).",
    ),
    (
        "mask-full",
        Severity::Error,
        "The mask's object touches all four edges of the frame, so it does not separate the \
         object from the background.",
    ),
    (
        "mask-unreadable",
        Severity::Error,
        "The mask's pixels could not be decoded completely (corrupt or truncated file).",
    ),
    (
        "mask-not-analysed",
        Severity::Warning,
        "The mask has no pixel analysis yet, so it could not be checked; run the analysis and \
         validate again.",
    ),
    (
        "mask-without-view",
        Severity::Warning,
        "A mask claims a cell that has no model view.",
    ),
    (
        "duplicate-exact",
        Severity::Error,
        "The same bytes are stored under two records: two cells of a product, two products, or a \
         model view and a query still, which would leak training data into a test.",
    ),
    (
        "duplicate-perceptual",
        Severity::Error,
        "Two pictures are the same picture re-encoded or resized: their difference hashes are \
         within the configured Hamming distance. Checked within and between products' views and \
         between model views and query stills.",
    ),
    (
        "query-product-unknown",
        Severity::Error,
        "A query names a product that is not in the catalogue.",
    ),
    (
        "query-product-not-short30",
        Severity::Error,
        "A query names a product outside SHORT-30; the published queries cover SHORT-30 only.",
    ),
    (
        "query-group-mismatch",
        Severity::Error,
        "A query's group does not match its file: a still that is not an image, a video that is \
         not a video, or a group name that does not follow from its kind and session.",
    ),
    (
        "query-phone-unknown",
        Severity::Warning,
        "Neither the file's metadata nor the volunteer's declaration gives the phone's make and \
         model.",
    ),
    (
        "query-resolution-out-of-range",
        Severity::Warning,
        "The query's pixel size is outside the published range of query resolutions (by default \
         320x240 to 3264x2448, either orientation).",
    ),
    (
        "query-too-few-stills",
        Severity::Warning,
        "A volunteer took fewer than the requested number of stills (five by default) of a product \
         in a session.",
    ),
    (
        "query-video-frames-pending",
        Severity::Warning,
        "A query video's frames have not been extracted yet, so it contributes no VF queries.",
    ),
    (
        "query-unreadable",
        Severity::Error,
        "A query file could not be read or decoded.",
    ),
];

/// The severity and explanation of a finding code, `None` for an unknown code.
pub fn explain(code: &str) -> Option<(Severity, &'static str)> {
    FINDING_CODES
        .iter()
        .find(|(c, _, _)| *c == code)
        .map(|&(_, severity, text)| (severity, text))
}

/// The severity of a code from the table; codes used by the checks are all in it (a test
/// keeps it so), and an unknown one is treated as an error rather than hidden.
pub(crate) fn severity(code: &str) -> Severity {
    explain(code).map_or(Severity::Error, |(s, _)| s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_are_unique_kebab_case_and_explained() {
        let mut seen = std::collections::HashSet::new();
        for (code, _, text) in FINDING_CODES {
            assert!(seen.insert(*code), "{code} twice");
            assert!(
                code.bytes()
                    .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'-'),
                "{code}"
            );
            assert!(!text.is_empty());
        }
        assert_eq!(explain("mask-empty").map(|e| e.0), Some(Severity::Error));
        assert!(explain("no-such-code").is_none());
    }
}
