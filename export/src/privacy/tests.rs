//! The privacy rules on the real files in `tests/fixtures/third-party`, judged by exiftool
//! (nothing forbidden left, the dataset's fields kept) and by decoders (the pixels and media
//! packets unchanged).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value as Json;

use super::*;

const FIXTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/fixtures/third-party");
const VIDEOS: &str = "drewnoakes-metadata-extractor-images";

fn jpeg_fixtures() -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for entry in std::fs::read_dir(dir).expect("fixture folder") {
            let path = entry.expect("entry").path();
            if path.is_dir() {
                walk(&path, out);
            } else if path
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("jpg"))
            {
                out.push(path);
            }
        }
    }
    let mut files = Vec::new();
    walk(Path::new(FIXTURES), &mut files);
    files.sort();
    assert!(files.len() > 40, "fixtures missing: {}", files.len());
    files
}

fn name(path: &Path) -> String {
    path.strip_prefix(FIXTURES)
        .unwrap_or(path)
        .display()
        .to_string()
}

/// Runs a reference tool, or returns `None` (skipping the check) when it is not installed,
/// except in CI, where it must be.
fn run(program: &str, args: &[&str], files: &[PathBuf]) -> Option<std::process::Output> {
    match Command::new(program).args(args).args(files).output() {
        Ok(output) => Some(output),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            assert!(
                std::env::var_os("CI").is_none(),
                "{program} is not on PATH; CI must install it"
            );
            eprintln!("skipping the {program} checks: {program} is not on PATH");
            None
        }
        Err(e) => panic!("cannot run {program}: {e}"),
    }
}

/// exiftool's records (`-a -G1`, every duplicate and group) keyed by file.
fn exiftool(
    args: &[&str],
    files: &[PathBuf],
) -> Option<BTreeMap<PathBuf, serde_json::Map<String, Json>>> {
    let mut all = vec!["-j", "-a", "-G1", "-n"];
    all.extend_from_slice(args);
    let output = run("exiftool", &all, files)?;
    // exiftool exits 1 when a file has an error, but still prints every record.
    let records: Vec<Json> = serde_json::from_slice(&output.stdout).unwrap_or_else(|e| {
        panic!(
            "exiftool printed no JSON ({e}); stderr: {}",
            String::from_utf8_lossy(&output.stderr)
        )
    });
    Some(
        records
            .into_iter()
            .map(|record| {
                let Json::Object(map) = record else {
                    panic!("not an object")
                };
                (
                    PathBuf::from(map["SourceFile"].as_str().expect("SourceFile")),
                    map,
                )
            })
            .collect(),
    )
}

/// The exiftool tags (`Group:Name`) that SPEC §8 forbids in a released file.
fn forbidden_tags(record: &serde_json::Map<String, Json>) -> Vec<String> {
    record
        .keys()
        .filter(|key| {
            let lower = key.to_ascii_lowercase();
            let (group, tag) = lower.split_once(':').unwrap_or(("", &lower));
            // An ICC profile describes colours; its creator and copyright name the profile's
            // maker (Apple, HP), not a person.
            if group.starts_with("icc") {
                return false;
            }
            group.contains("gps")
                || tag.contains("gps")
                || tag.contains("location")
                || tag.contains("serial")
                || tag.contains("owner")
                || tag.contains("artist")
                || tag.contains("author")
                || tag.contains("creator")
                || tag.contains("by-line")
                || tag.contains("copyright")
        })
        .cloned()
        .collect()
}

/// The position of the first scan (its SOS marker), found by walking the segments.
fn first_scan(jpeg: &[u8]) -> Option<usize> {
    let mut pos = 2;
    while pos + 4 <= jpeg.len() {
        if jpeg[pos] != 0xff || jpeg[pos + 1] == 0xff {
            pos += 1;
            continue;
        }
        match jpeg[pos + 1] {
            0xda => return Some(pos),
            0xd9 => return None,
            0x00 | 0x01 | 0xd0..=0xd8 => pos += 2,
            _ => pos += 2 + usize::from(u16::from_be_bytes([jpeg[pos + 2], jpeg[pos + 3]])),
        }
    }
    None
}

/// What a test keeps of one stripped fixture.
struct Stripped {
    input: PathBuf,
    /// The file that would be released: the cleaned bytes, or the original when nothing was
    /// removed.
    released: PathBuf,
    bytes: Option<Vec<u8>>,
    report: PrivacyReport,
}

/// The damaged files that are refused, and why: none of them has a picture to release.
const REFUSED: [(&str, &str); 4] = [
    (
        "ianare-exif-py/tests/resources/heic/heic_hdlr_box.jpg",
        "expected the start-of-image marker FF D8, found 00 00 00 18",
    ),
    (
        "image-rs-jpeg-decoder/tests/crashtest/images/empty.jpg",
        "found an empty file",
    ),
    (
        "image-rs-jpeg-decoder/tests/crashtest/images/imagetestsuite/imagetestsuite_754664a1_huge_dims.jpg",
        "SOF10 at byte 2 declares 452 bytes but only 353 remain",
    ),
    (
        "image-rs-jpeg-decoder/tests/crashtest/images/missing-sof.jpg",
        "APP14 at byte 2 declares 12336 bytes",
    ),
];

#[test]
fn fixture_jpegs_lose_gps_serials_and_owners_and_keep_their_pixels() {
    let out_dir = tempfile::tempdir().expect("temp dir");
    let mut stripped = Vec::new();
    let mut refused = Vec::new();
    for (index, path) in jpeg_fixtures().into_iter().enumerate() {
        let input = std::fs::read(&path).expect("fixture");
        let result = strip("image/jpeg", &input);
        // Same input, same bytes and the same report.
        let again = strip("image/jpeg", &input);
        match (result, again) {
            (Ok((bytes, report)), Ok(second)) => {
                assert_eq!(
                    (&bytes, &report),
                    (&second.0, &second.1),
                    "{}: not deterministic",
                    name(&path)
                );
                let released = match &bytes {
                    Some(bytes) => {
                        let released = out_dir.path().join(format!("{index:02}.jpg"));
                        std::fs::write(&released, bytes).expect("write");
                        // A released file has nothing left to remove.
                        let (third, rest) =
                            strip("image/jpeg", bytes).expect("cleaned file strips");
                        assert!(
                            third.is_none(),
                            "{}: second pass removed {:?}",
                            name(&path),
                            rest.removed
                        );
                        released
                    }
                    None => path.clone(),
                };
                stripped.push(Stripped {
                    input: path,
                    released,
                    bytes,
                    report,
                });
            }
            (Err(error), Err(_)) => {
                assert!(
                    matches!(error, PrivacyError::Damaged { format: "JPEG", .. }),
                    "{error}"
                );
                refused.push((name(&path), error.to_string()));
            }
            (first, second) => panic!("{}: {first:?} then {second:?}", name(&path)),
        }
    }
    assert_eq!(refused.len(), REFUSED.len(), "refused: {refused:#?}");
    for ((file, error), (expected_file, expected_error)) in refused.iter().zip(REFUSED) {
        assert_eq!(file, expected_file);
        assert!(error.contains(expected_error), "{file}: {error}");
    }

    // A file with nothing to remove is released as it is.
    let untouched: Vec<_> = stripped
        .iter()
        .filter(|s| s.bytes.is_none())
        .map(|s| name(&s.input))
        .collect();
    for expected in [
        "ianare-exif-samples/jpg/orientation/landscape_2.jpg",
        "image-rs-jpeg-decoder/tests/crashtest/images/max_size.jpg",
        "python-pillow-Pillow/Tests/images/truncated_jpeg.jpg",
        "python-pillow-Pillow/Tests/images/orientation_rectangle.jpg",
    ] {
        assert!(
            untouched.iter().any(|u| u == expected),
            "{expected} was changed; untouched: {untouched:#?}"
        );
    }

    // Pixels: the decoded pictures are identical, and so is every byte from the first scan on
    // (up to the end-of-image marker when a trailer was removed).
    for s in &stripped {
        let Some(out) = &s.bytes else { continue };
        let input = std::fs::read(&s.input).expect("fixture");
        let (scan_in, scan_out) = (first_scan(&input), first_scan(out));
        assert_eq!(scan_in.is_some(), scan_out.is_some(), "{}", name(&s.input));
        if let (Some(a), Some(b)) = (scan_in, scan_out) {
            let trailer_gone = s.report.removed.iter().any(|r| r.field == "Trailer");
            let tail = &out[b..];
            assert_eq!(
                &input[a..a + tail.len()],
                tail,
                "{}: scan data changed",
                name(&s.input)
            );
            assert_eq!(
                input.len() - a == tail.len(),
                !trailer_gone,
                "{}",
                name(&s.input)
            );
        }
        let decode = |bytes: &[u8]| {
            image::load_from_memory_with_format(bytes, image::ImageFormat::Jpeg)
                .map(|i| i.into_bytes())
        };
        match (decode(&input), decode(out)) {
            (Ok(a), Ok(b)) => assert!(a == b, "{}: pixels differ", name(&s.input)),
            (Err(_), Err(_)) => {}
            (a, b) => panic!(
                "{}: decodes {} before and {} after",
                name(&s.input),
                a.is_ok(),
                b.is_ok()
            ),
        }
        // A rebuilt EXIF block parses without complaint.
        if let Ok(exif) = exif::Reader::new().read_from_container(&mut std::io::Cursor::new(out)) {
            assert!(
                exif.get_field(exif::Tag::GPSLatitude, exif::In::PRIMARY)
                    .is_none()
            );
        }
    }

    // exiftool finds no position, serial or owner in any released file, and the fields the
    // dataset reads survive wherever the EXIF block could be read at all.
    let released: Vec<PathBuf> = stripped.iter().map(|s| s.released.clone()).collect();
    let inputs: Vec<PathBuf> = stripped.iter().map(|s| s.input.clone()).collect();
    let (Some(after), Some(before)) = (exiftool(&[], &released), exiftool(&[], &inputs)) else {
        return;
    };
    let mut had_gps = 0;
    for s in &stripped {
        let after = &after[&s.released];
        let before = &before[&s.input];
        let forbidden = forbidden_tags(after);
        assert!(
            forbidden.is_empty(),
            "{}: exiftool still finds {forbidden:?}",
            name(&s.input)
        );
        if before
            .keys()
            .any(|k| k.to_ascii_lowercase().contains("gps"))
        {
            had_gps += 1;
            assert!(
                s.report.removed.iter().any(|r| r.category == Category::Gps),
                "{}: GPS removed but not reported as such: {:?}",
                name(&s.input),
                s.report.removed
            );
        }
        let exif_dropped = s.report.removed.iter().any(|r| r.field == "EXIF");
        for tag in [
            "IFD0:Make",
            "IFD0:Model",
            "IFD0:Orientation",
            "ExifIFD:DateTimeOriginal",
            "ExifIFD:OffsetTimeOriginal",
            "ExifIFD:SubSecTimeOriginal",
        ] {
            if let Some(value) = before.get(tag)
                && !exif_dropped
            {
                assert_eq!(after.get(tag), Some(value), "{}: {tag}", name(&s.input));
            }
        }
    }
    // HTC_Desire, Issue_308, Samsung_GT-I9000, Canon_40D, DSCN0010, HMD_Nokia_8.3_5G,
    // 67-0_length_string, 87_OSError, tower and the three mapillary files.
    assert_eq!(had_gps, 12, "fixtures whose GPS exiftool reads");
}

#[test]
fn damaged_fixture_jpegs_are_cleaned_without_their_gps() {
    // Each of these has EXIF damaged in its own way; each must come out clean.
    let cases = [
        ("python-pillow-Pillow/Tests/images/invalid-exif.jpg", "EXIF"),
        (
            "python-pillow-Pillow/Tests/images/truncated_exif_dpi.jpg",
            "EXIF",
        ),
        (
            "python-pillow-Pillow/Tests/images/hopper_bad_exif.jpg",
            "EXIF",
        ),
        ("ianare-exif-samples/jpg/tests/45-gps_ifd.jpg", "GPSInfo"),
        (
            "python-pillow-Pillow/Tests/images/multiple_exif.jpg",
            "EXIF",
        ),
        (
            "python-pillow-Pillow/Tests/images/empty_gps_ifd.jpg",
            "GPSInfo",
        ),
        (
            "python-pillow-Pillow/Tests/images/exif_gps_typeerror.jpg",
            "GPSInfo",
        ),
        ("ianare-exif-samples/jpg/invalid/image00971.jpg", "XMP"),
    ];
    for (file, field) in cases {
        let input = std::fs::read(Path::new(FIXTURES).join(file)).expect("fixture");
        let (out, report) = strip("image/jpeg", &input).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert!(out.is_some(), "{file}");
        assert!(
            report.removed.iter().any(|r| r.field == field),
            "{file}: {:?}",
            report.removed
        );
    }
}

#[test]
fn a_phone_photo_report_names_what_went() {
    let input = std::fs::read(Path::new(FIXTURES).join("ianare-exif-samples/jpg/gps/DSCN0010.jpg"))
        .unwrap();
    let (_, report) = strip("image/jpeg", &input).unwrap();
    let has = |field: &str, category, location: &str| {
        report
            .removed
            .iter()
            .any(|r| r.field == field && r.category == category && r.location == location)
    };
    assert!(has("GPSLatitude", Category::Gps, "EXIF GPS IFD"));
    assert!(has("GPSLongitude", Category::Gps, "EXIF GPS IFD"));
    assert!(has("MakerNote", Category::Other, "EXIF IFD"));
    assert!(has("ThumbnailImage", Category::Other, "IFD1"));
    assert!(has("XMP", Category::Other, "XMP (APP1)"));
    let json = serde_json::to_value(&report).unwrap();
    assert_eq!(
        json["removed"][0]["category"].as_str(),
        Some(
            format!("{:?}", report.removed[0].category)
                .to_lowercase()
                .as_str()
        )
    );
}

/// The videos: every one is a fixture with something to remove except `sample.3gp`.
const VIDEO_CASES: [(&str, &str, &[&str]); 4] = [
    (
        "mov/with-gps.mov",
        "video/quicktime",
        &["com.apple.quicktime.location.ISO6709"],
    ),
    ("mp4/with-gps.mp4", "video/mp4", &["©xyz"]),
    ("mp4/ftyp3gp5.mp4", "video/3gpp", &["©xyz"]),
    ("3gp/sample.3gp", "video/3gpp", &[]),
];

/// Starts a reference tool with its output captured, or returns `None` (skipping the check)
/// when it is not installed, except in CI, where it must be.
fn start(program: &str, args: &[&str]) -> Option<std::process::Child> {
    let child = Command::new(program)
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn();
    match child {
        Ok(child) => Some(child),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            assert!(
                std::env::var_os("CI").is_none(),
                "{program} is not on PATH; CI must install it"
            );
            eprintln!("skipping the {program} checks: {program} is not on PATH");
            None
        }
        Err(e) => panic!("cannot run {program}: {e}"),
    }
}

/// What ffmpeg makes of a video, in one run started in the background: `-f framemd5` of
/// every stream's packets copied (the compressed bytes and their times), `-f framemd5` of the
/// first decoded video frames (which would change if a codec setting in the sample tables
/// did), and the container and stream tags (`-f ffmetadata`). Written to `dir`.
fn start_media_checks(path: &Path, dir: &Path) -> Option<std::process::Child> {
    std::fs::create_dir_all(dir).expect("check folder");
    let out = |name: &str| dir.join(name).to_str().expect("utf-8 path").to_owned();
    let (packets, decoded, tags) = (out("packets"), out("decoded"), out("tags"));
    let args = [
        "-v",
        "error",
        "-y",
        "-i",
        path.to_str().expect("utf-8 path"),
        "-map",
        "0",
        "-c",
        "copy",
        "-f",
        "framemd5",
        &packets,
        "-map",
        "0:v",
        "-frames:v",
        "5",
        "-f",
        "framemd5",
        &decoded,
        "-map",
        "0:v",
        "-c",
        "copy",
        "-frames:v",
        "1",
        "-f",
        "ffmetadata",
        &tags,
    ];
    start("ffmpeg", &args)
}

/// The three outputs of [`start_media_checks`], once it has finished.
fn media_checks(child: std::process::Child, dir: &Path) -> [String; 3] {
    let output = child.wait_with_output().expect("ffmpeg runs");
    assert!(
        output.status.success(),
        "ffmpeg: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    ["packets", "decoded", "tags"]
        .map(|name| std::fs::read_to_string(dir.join(name)).expect("ffmpeg output"))
}

#[test]
fn fixture_videos_lose_their_positions_in_place() {
    let out_dir = tempfile::tempdir().expect("temp dir");
    let mut released = Vec::new();
    for (file, media_type, expected) in VIDEO_CASES {
        let path = Path::new(FIXTURES).join(VIDEOS).join(file);
        let input = std::fs::read(&path).expect("fixture");
        let (bytes, report) = strip(media_type, &input).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert_eq!(
            strip(media_type, &input).unwrap(),
            (bytes.clone(), report.clone()),
            "{file}"
        );
        let mut detail = PrivacyReport::default();
        let patched = isobmff::strip(&input, &mut detail).unwrap();
        assert_eq!(detail, report);
        for field in expected {
            assert!(
                report
                    .removed
                    .iter()
                    .any(|r| r.field == *field && r.category == Category::Gps),
                "{file}: {:?}",
                report.removed
            );
        }
        let Some(patched) = patched else {
            assert!(
                expected.is_empty() && bytes.is_none(),
                "{file}: nothing removed"
            );
            released.push((path.clone(), path));
            continue;
        };
        let out = bytes.expect("bytes");
        assert_eq!(out, patched.bytes);
        // Same length, and changed only inside the boxes blanked, one per report entry.
        assert_eq!(out.len(), input.len(), "{file}");
        assert_eq!(patched.blanked.len(), report.removed.len(), "{file}");
        for (at, (a, b)) in input.iter().zip(&out).enumerate() {
            if a != b {
                assert!(
                    patched.blanked.iter().any(|r| r.contains(&at)),
                    "{file}: byte {at} changed"
                );
            }
        }
        let (again, rest) = strip(media_type, &out).unwrap();
        assert!(
            again.is_none(),
            "{file}: second pass removed {:?}",
            rest.removed
        );
        let cleaned = out_dir.path().join(file.replace('/', "_"));
        std::fs::write(&cleaned, &out).expect("write");
        released.push((path, cleaned));
    }

    // All ffmpeg runs at once: they are the slow part of this test.
    let changed: Vec<_> = released
        .iter()
        .filter(|(original, cleaned)| original != cleaned)
        .collect();
    let mut jobs = Vec::new();
    for (index, (original, cleaned)) in changed.iter().enumerate() {
        let dirs = [0, 1].map(|side| out_dir.path().join(format!("checks-{index}-{side}")));
        match (
            start_media_checks(original, &dirs[0]),
            start_media_checks(cleaned, &dirs[1]),
        ) {
            (Some(before), Some(after)) => jobs.push((original, before, after, dirs)),
            _ => break,
        }
    }
    for (original, before, after, [dir_before, dir_after]) in jobs {
        let name = original.display();
        let [packets, decoded, _] = media_checks(before, &dir_before);
        let [packets_after, decoded_after, tags] = media_checks(after, &dir_after);
        assert!(packets == packets_after, "{name}: packets differ");
        assert!(decoded == decoded_after, "{name}: decoded frames differ");
        assert!(
            decoded.lines().any(|l| !l.starts_with('#')),
            "{name}: no frame decoded"
        );
        assert!(
            !tags.to_lowercase().contains("location"),
            "{name}: ffmpeg still finds {tags}"
        );
    }

    let files: Vec<PathBuf> = released
        .iter()
        .map(|(_, cleaned)| cleaned.clone())
        .collect();
    let originals: Vec<PathBuf> = released
        .iter()
        .map(|(original, _)| original.clone())
        .collect();
    let (Some(after), Some(before)) = (exiftool(&["-ee"], &files), exiftool(&["-ee"], &originals))
    else {
        return;
    };
    for (original, cleaned) in &released {
        let after = &after[cleaned];
        let forbidden = forbidden_tags(after);
        assert!(
            forbidden.is_empty(),
            "{}: exiftool still finds {forbidden:?}",
            original.display()
        );
        // What the dataset reads from a video stays: make, model, software, local time.
        for tag in [
            "Keys:Make",
            "Keys:Model",
            "Keys:Software",
            "Keys:CreationDate",
            "Keys:AndroidVersion",
            "QuickTime:CreateDate",
        ] {
            if let Some(value) = before[original].get(tag) {
                assert_eq!(after.get(tag), Some(value), "{}: {tag}", original.display());
            }
        }
    }
}

#[test]
fn a_png_with_exif_and_text_is_clean_for_exiftool() {
    let input = png::tests::png_with(&[
        (b"tEXt", b"Author\0Jane Doe".to_vec()),
        (b"tEXt", b"Copyright\0Jane Doe 2024".to_vec()),
        (b"eXIf", tiff::tests::sample(true)),
    ]);
    let (out, report) = strip("image/png", &input).unwrap();
    assert_eq!(report.removed.len(), 7, "{:?}", report.removed);
    let dir = tempfile::tempdir().expect("temp dir");
    let (before, after) = (dir.path().join("in.png"), dir.path().join("out.png"));
    std::fs::write(&before, &input).unwrap();
    std::fs::write(&after, out.expect("changed")).unwrap();
    let Some(records) = exiftool(&[], &[before.clone(), after.clone()]) else {
        return;
    };
    let forbidden_before = forbidden_tags(&records[&before]);
    for tag in [
        "GPS:GPSLatitude",
        "IFD0:Artist",
        "ExifIFD:SerialNumber",
        "PNG:Author",
    ] {
        assert!(
            forbidden_before.iter().any(|t| t == tag),
            "{tag} not in {forbidden_before:?}"
        );
    }
    assert_eq!(forbidden_tags(&records[&after]), Vec::<String>::new());
    for tag in ["IFD0:Make", "IFD0:Orientation", "ExifIFD:DateTimeOriginal"] {
        assert_eq!(records[&after].get(tag), records[&before].get(tag), "{tag}");
        assert!(records[&after].contains_key(tag), "{tag}");
    }
    let warnings: Vec<_> = records[&after]
        .keys()
        .filter(|k| k.contains("Warning"))
        .collect();
    assert!(warnings.is_empty(), "{:?}", records[&after]);
}

/// Found by the `privacy_strip` fuzz target: a stray byte after the Photoshop segment, which
/// goes, ended up right after SOI, and the stripped file no longer read as a JPEG.
#[test]
fn stray_bytes_behind_a_removed_segment_go_with_it() {
    let input = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/stray-byte-after-app13.jpg"
    ))
    .unwrap();
    let (out, report) = strip("image/jpeg", &input).unwrap();
    let out = out.expect("metadata was removed");
    assert!(!report.removed.is_empty());
    assert_eq!(
        &out[..3],
        &[0xff, 0xd8, 0xff],
        "a marker follows SOI: {:02x?}",
        &out[..8]
    );
    let decoded = |bytes: &[u8]| image::load_from_memory(bytes).map(|i| i.into_rgb8().into_raw());
    if let Ok(original) = decoded(&input) {
        assert_eq!(decoded(&out).expect("the stripped file decodes"), original);
    }
    let (again, _) = strip("image/jpeg", &out).unwrap();
    assert!(again.is_none(), "stripping again removes nothing");
}

/// The primary picture of `jpeg` as the shared rule sees it: its first scan's entropy-coded data
/// and how it ends.
fn primary(jpeg: &[u8]) -> (usize, curator_schema::jpeg::PrimaryEnd) {
    let scan = first_scan(jpeg).expect("a scan");
    let data_start = scan + 2 + usize::from(u16::from_be_bytes([jpeg[scan + 2], jpeg[scan + 3]]));
    (
        data_start,
        curator_schema::jpeg::primary_end(jpeg, data_start as u64),
    )
}

/// Found by the `privacy_strip` fuzz target: 27 bytes of scan data for a 480x640 picture, its
/// end-of-image marker, then 4,976 more bytes ending with another one. The trailer goes from the
/// first marker on, which is where the metadata reader ends the picture too (and refuses it as
/// truncated, so such a file is never stored); the released picture is the same picture.
#[test]
fn a_trailer_goes_where_the_metadata_reader_ends_the_picture() {
    let input = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/short-scan-then-trailer.jpg"
    ))
    .unwrap();
    let (out, report) = strip("image/jpeg", &input).unwrap();
    let out = out.expect("metadata and the trailer were removed");
    assert!(
        report
            .removed
            .iter()
            .any(|r| r.field == "Trailer" && r.location == "after EOI"),
        "{report:?}"
    );
    let (start_in, end_in) = primary(&input);
    let (start_out, end_out) = primary(&out);
    assert_eq!(
        end_in.boundary(input.len() as u64) as usize,
        input.len() - 4976
    );
    assert_eq!(end_out.boundary(out.len() as u64) as usize, out.len());
    let scan = |end| match end {
        curator_schema::jpeg::PrimaryEnd::Eoi { at, scan_bytes } => (at, scan_bytes),
        other => panic!("expected an end-of-image marker, found {other:?}"),
    };
    let ((eoi_in, bytes_in), (eoi_out, bytes_out)) = (scan(end_in), scan(end_out));
    assert_eq!((bytes_in, bytes_out), (27, 27));
    assert_eq!(
        input[start_in..eoi_in as usize + 2],
        out[start_out..eoi_out as usize + 2]
    );
    let (again, _) = strip("image/jpeg", &out).unwrap();
    assert!(again.is_none(), "stripping again removes nothing");
}

/// A second picture after a real phone photo (as phones append MPF previews and depth maps)
/// goes with the MPF index, and the photo is released as it would be on its own. Cut short
/// inside its scan, with the second picture right after the cut, the photo is refused, as the
/// metadata reader refuses it.
#[test]
fn a_second_picture_after_a_phone_photo_goes() {
    let read = |relative: &str| std::fs::read(Path::new(FIXTURES).join(relative)).unwrap();
    let phone = read("ianare-exif-samples/jpg/tests/67-0_length_string.jpg");
    let preview = read("ianare-exif-samples/jpg/Canon_40D.jpg");
    // The MPF index right after SOI, as phones write it.
    let mut indexed = phone[..2].to_vec();
    indexed.extend_from_slice(b"\xff\xe2\x00\x0cMPF\0II*\0\x08\0");
    indexed.extend_from_slice(&phone[2..]);
    let (alone, alone_report) = strip("image/jpeg", &phone).unwrap();
    let alone = alone.expect("the photo has a position");
    let mut both = indexed.clone();
    both.extend_from_slice(&preview);
    let (out, report) = strip("image/jpeg", &both).unwrap();
    assert_eq!(out.as_deref(), Some(&alone[..]));
    let fields: Vec<_> = report.removed.iter().map(|r| r.field.as_str()).collect();
    let mut expected: Vec<_> = alone_report
        .removed
        .iter()
        .map(|r| r.field.as_str())
        .collect();
    expected.insert(0, "MPF");
    expected.push("Trailer");
    assert_eq!(fields, expected);

    let cut = phone.len() / 2;
    let mut cut_short = phone[..cut].to_vec();
    cut_short.extend_from_slice(&preview);
    let error = strip("image/jpeg", &cut_short).unwrap_err().to_string();
    assert!(
        error.starts_with("damaged JPEG: the scan data that starts at byte ")
            && error.ends_with(&format!(
                " is cut short by SOI at byte {cut}, a marker that cannot follow scan data"
            )),
        "{error}"
    );
}

/// Found by the `privacy_strip` fuzz target: a photo's scan followed by a comment, an EXIF
/// segment and a second frame header with its tables, scan and end-of-image marker (another
/// seed's). Decoders show the first scan; the stripper used to drop everything from the frame
/// header on, and the released file no longer decoded. The picture is cut short there, so it
/// is refused, as the metadata reader refuses it.
#[test]
fn a_frame_header_after_the_scan_is_refused() {
    let input = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/frame-header-after-scan.jpg"
    ))
    .unwrap();
    let error = strip("image/jpeg", &input).unwrap_err();
    assert_eq!(
        error.to_string(),
        "damaged JPEG: the scan data that starts at byte 1228 is cut short by SOF0 at byte 3010, a marker that cannot follow scan data"
    );
}

/// Found by the `privacy_strip` fuzz target, twice: a picture cut to its first 64 KiB, so with
/// no end-of-image marker, whose scan data runs into a segment (an APP10 after a fill byte; an
/// APP4) followed by stray bytes. Without the marker, what a decoder makes of the bytes after
/// the segment is its own (the image crate decoded other pixels once the segment and the bytes
/// behind it went), so no cut after the scan data can keep the promise of the same pixels: the
/// picture is refused, as the metadata reader refuses it as truncated (such a file is never
/// stored). A picture with no marker and nothing to remove after its scan is still released.
#[test]
fn a_picture_without_its_end_of_image_marker_is_refused() {
    for (fixture, scan) in [
        ("fill-byte-before-app10.jpg", None),
        ("scan-into-app4-no-eoi.jpg", Some(689)),
    ] {
        let input = std::fs::read(
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("tests/fixtures")
                .join(fixture),
        )
        .unwrap();
        let (start, end) = primary(&input);
        assert_eq!(
            end,
            curator_schema::jpeg::PrimaryEnd::EndOfFile,
            "{fixture}"
        );
        if let Some(scan) = scan {
            assert_eq!(start, scan, "{fixture}");
        }
        let error = strip("image/jpeg", &input).unwrap_err().to_string();
        assert_eq!(
            error,
            format!(
                "damaged JPEG: the file ends inside the picture: no end-of-image marker (FF D9) \
                 after the scan data that starts at byte {start}, so metadata after it cannot be \
                 removed without changing what decoders show"
            ),
            "{fixture}"
        );
    }
}

/// Found by the `privacy_strip` fuzz target in CI: a 99x65 picture whose first scan (111 bytes
/// of data) is followed by XMP segments with stray bytes between them, then its end-of-image
/// marker. The image crate reads the stray bytes on as scan data, so the picture it decodes
/// changed once the segments went with the bytes behind them: refused.
#[test]
fn segments_with_stray_bytes_after_the_scan_are_refused() {
    let input = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/xmp-with-stray-bytes-after-scan.jpg"
    ))
    .unwrap();
    let (start, end) = primary(&input);
    assert_eq!(start, 1329);
    assert!(
        matches!(
            end,
            curator_schema::jpeg::PrimaryEnd::Eoi {
                scan_bytes: 111,
                ..
            }
        ),
        "{end:?}"
    );
    let error = strip("image/jpeg", &input).unwrap_err().to_string();
    assert!(
        error.starts_with("damaged JPEG: stray bytes at byte ")
            && error.ends_with(
                " follow a segment after the scan data: decoders read them as part of the \
                 picture, so the segment cannot be removed without changing what they show"
            ),
        "{error}"
    );
}
