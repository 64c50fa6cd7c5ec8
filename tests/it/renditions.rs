//! RSM exports at other renditions than the stored 208×117: frames decoded again from each
//! journey's stored video (the same frames, indices and positions), kept in the store's
//! renditions cache so that a second export decodes nothing, `native`, published figures
//! attached only to the rendition they were measured on, and the errors: a malformed size, a
//! size above the video's own, and a journey ingested as a frames folder.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

use curator_testdata::journey::{JourneySpec, write_journey_folder};
use serde_json::Value;

use crate::support::*;

fn has_ffmpeg() -> bool {
    let found = std::process::Command::new("ffmpeg")
        .arg("-version")
        .output()
        .is_ok();
    if !found {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must have ffmpeg installed"
        );
        eprintln!("skipping: ffmpeg is not installed (apt-get install ffmpeg)");
    }
    found
}

/// A generated journey of corridor C1 pass `pass`, filmed at `width`×`height`; as a video
/// unless `frames_folder`.
fn journey(root: &Path, pass: u32, width: u32, height: u32, frames_folder: bool) -> PathBuf {
    let spec = JourneySpec {
        seed: 40 + u64::from(pass),
        corridor: "C1".into(),
        pass,
        device: if pass % 2 == 1 { "nexus4" } else { "glass" }.into(),
        volunteer: format!("r{pass:02}"),
        corridor_length_m: 6.0,
        width,
        height,
        ..JourneySpec::default()
    };
    let folder = root.join(format!("journeys/C1-P{pass:02}"));
    write_journey_folder(&folder, &spec).unwrap();
    if !frames_folder {
        curator_testdata::video::frames_folder_to_video(&folder, 90_000).unwrap();
    }
    folder
}

/// Ingests, aligns and accepts the journeys in `folders`, then releases them as `version`.
fn release(store: &Path, folders: &[PathBuf], version: &str) {
    run_expecting(curator(store).args(["ingest", "journey"]).args(folders), 0);
    run_expecting(curator(store).args(["align", "all", "--json"]), 0);
    let list = run_expecting(curator(store).args(["review", "list", "--json"]), 0);
    for c in json_lines(&stdout(&list)) {
        if c["state"] == "pending" {
            let id = c["id"].as_i64().unwrap().to_string();
            run_expecting(
                curator(store).args(["review", "accept", &id, "--by", "mia"]),
                0,
            );
        }
    }
    run_expecting(
        curator(store).args([
            "release",
            "create",
            "--dataset",
            "rsm",
            "--version",
            version,
            "--notes",
            "renditions",
        ]),
        0,
    );
}

fn export(store: &Path, release: &str, out: &Path, rendition: Option<&str>) -> Value {
    let mut command = curator(store);
    command
        .args([
            "export",
            release,
            "--benchmark",
            "rsm-loo",
            "--json",
            "--out",
        ])
        .arg(out);
    if let Some(rendition) = rendition {
        command.args(["--rendition", rendition]);
    }
    json_of(&run_expecting(&mut command, 0))
}

/// Every file under `dir` with its bytes, by relative path.
fn tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    files_under(dir)
        .into_iter()
        .map(|p| {
            let relative = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
            (relative, fs::read(&p).unwrap())
        })
        .collect()
}

/// The frames of an export, by path under `files/frames/`, with their pixel size.
fn frame_sizes(export: &Path) -> BTreeMap<String, (u32, u32)> {
    let frames = export.join("files/frames");
    files_under(&frames)
        .into_iter()
        .map(|p| {
            let relative = p
                .strip_prefix(&frames)
                .unwrap()
                .to_string_lossy()
                .into_owned();
            (relative, image::image_dimensions(&p).unwrap())
        })
        .collect()
}

fn published_sources(export: &Path, key: &str) -> Vec<String> {
    read_json(&export.join("baselines.json"))[key]
        .as_array()
        .map(|entries| {
            entries
                .iter()
                .map(|e| e["source"].as_str().unwrap().to_owned())
                .collect()
        })
        .unwrap_or_default()
}

fn verify(export: &Path) {
    run_expecting(curator(Path::new("unused")).arg("verify").arg(export), 0);
}

fn cached_files(store: &Path) -> usize {
    files_under(&store.join("renditions")).len()
}

#[test]
fn exports_at_another_rendition_decode_the_stored_videos_once() {
    if !has_ffmpeg() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    let store = root.join("store");
    run_expecting(curator(&store).arg("init"), 0);
    let corridors = root.join("corridors.csv");
    fs::write(&corridors, "corridor,length_m\nC1,6.0\n").unwrap();
    run_expecting(
        curator(&store)
            .args(["ingest", "corridors"])
            .arg(&corridors),
        0,
    );
    let videos = [
        journey(root, 1, 1024, 576, false),
        journey(root, 2, 1280, 720, false),
    ];
    release(&store, &videos, "1.0.0");
    let exports = root.join("exports");

    // The stored 208×117 frames, and the same journeys at 1024×576 from their videos.
    let stored = exports.join("208");
    let summary = export(&store, "rsm-1.0.0", &stored, None);
    assert_eq!(summary["rendition"], "208x117");
    assert_eq!(summary["videos_decoded"], 0);
    let lsd = exports.join("1024");
    let summary = export(&store, "rsm-1.0.0", &lsd, Some("1024x576"));
    assert_eq!(summary["rendition"], "1024x576");
    assert_eq!(summary["videos_decoded"], 2, "{summary}");
    assert_eq!(summary["videos_cached"], 0);
    verify(&stored);
    verify(&lsd);

    // Same frames, indices and positions: the split tables are the same bytes, and so are the
    // frame paths; only the pictures differ in size.
    let tables = |export: &Path| -> BTreeMap<String, Vec<u8>> { tree(&export.join("splits")) };
    assert!(!tables(&stored).is_empty());
    assert_eq!(tables(&stored), tables(&lsd));
    let small = frame_sizes(&stored);
    let large = frame_sizes(&lsd);
    assert!(small.len() > 100, "{} frames", small.len());
    assert_eq!(
        small.keys().collect::<Vec<_>>(),
        large.keys().collect::<Vec<_>>()
    );
    assert!(small.values().all(|&size| size == (208, 117)));
    assert!(large.values().all(|&size| size == (1024, 576)));

    // The rendition is in benchmark.json (with every fold), the Croissant metadata and the
    // card; the published figures are those measured on it.
    let benchmark = read_json(&lsd.join("benchmark.json"));
    assert_eq!(benchmark["rendition"], "1024x576");
    assert!(
        benchmark["protocol"]
            .as_str()
            .unwrap()
            .contains("1920x1080 1280x720 1024x576 640x360 416x234 208x117")
    );
    for fold in benchmark["folds"].as_array().unwrap() {
        assert_eq!(fold["rendition"], "1024x576");
    }
    let metadata = fs::read_to_string(lsd.join("metadata.json")).unwrap();
    assert!(metadata.contains("at the 1024x576 rendition"));
    let card = fs::read_to_string(lsd.join("README.md")).unwrap();
    assert!(
        card.contains("frames are at the 1024x576 rendition"),
        "{card}"
    );
    let at_1024 = published_sources(&lsd, "published");
    let at_208 = published_sources(&stored, "published");
    assert!(at_1024.contains(&"§4.7 text".to_owned()), "{at_1024:?}");
    assert!(!at_1024.contains(&"Table 8".to_owned()), "{at_1024:?}");
    assert!(at_208.contains(&"Table 8".to_owned()), "{at_208:?}");
    assert!(!at_208.contains(&"§4.7 text".to_owned()), "{at_208:?}");
    assert!(published_sources(&stored, "other_renditions").contains(&"§4.7 text".to_owned()));

    // A second export at 1024×576 decodes nothing: the store's renditions cache has them.
    let cached = cached_files(&store);
    assert_eq!(cached, large.len() + 2, "the frames and an index per video");
    let again = exports.join("1024-again");
    let summary = export(&store, "rsm-1.0.0", &again, Some("1024x576"));
    assert_eq!(summary["videos_decoded"], 0, "{summary}");
    assert_eq!(summary["videos_cached"], 2);
    assert_eq!(cached_files(&store), cached);
    assert_eq!(tree(&lsd), tree(&again), "two exports at 1024x576 differ");

    // native: each video's own size. The 1024×576 video's frames are those already cached.
    let native = exports.join("native");
    let summary = export(&store, "rsm-1.0.0", &native, Some("native"));
    assert_eq!(summary["rendition"], "native");
    assert_eq!(summary["videos_decoded"], 1, "{summary}");
    assert_eq!(summary["videos_cached"], 1);
    assert_eq!(
        summary["rendition_sizes"],
        serde_json::json!(["1024x576", "1280x720"])
    );
    verify(&native);
    let p02 = frame_sizes(&native)
        .keys()
        .filter(|k| k.starts_with("C1-P02"))
        .count();
    let cached_after_native = cached_files(&store);
    assert_eq!(cached_after_native, cached + p02 + 1);
    for (path, size) in frame_sizes(&native) {
        let expected = if path.starts_with("C1-P01") {
            (1024, 576)
        } else {
            (1280, 720)
        };
        assert_eq!(size, expected, "{path}");
    }
    assert_eq!(tables(&native), tables(&stored));
    // Frames of two sizes share no published rendition: only figures of no stated size.
    for entry in read_json(&native.join("baselines.json"))["published"]
        .as_array()
        .unwrap()
    {
        assert!(entry["rendition"].is_null(), "{entry}");
    }

    // The store knows its renditions: check finds nothing wrong, hashing them too.
    run_expecting(curator(&store).args(["check", "--blobs"]), 0);

    // A malformed size is a usage error naming the flag; nothing is written.
    let bad = exports.join("bad");
    let output = run_expecting(
        curator(&store)
            .args(["export", "rsm-1.0.0", "--benchmark", "rsm-loo"])
            .args(["--rendition", "1024", "--out"])
            .arg(&bad),
        2,
    );
    let message = stderr(&output);
    assert!(message.contains("--rendition"), "{message}");
    assert!(message.contains("WxH"), "{message}");
    assert!(!bad.exists());

    // Larger than a journey's video: refused, naming the journey, rather than upscaled.
    let output = run_expecting(
        curator(&store)
            .args(["export", "rsm-1.0.0", "--benchmark", "rsm-loo"])
            .args(["--rendition", "1920x1080", "--out"])
            .arg(&bad),
        1,
    );
    let message = stderr(&output);
    assert!(
        message.contains("C1-P01: its video is 1024x576"),
        "{message}"
    );
    assert!(!bad.exists());

    // --views is SHORT's.
    let output = run_expecting(
        curator(&store)
            .args(["export", "rsm-1.0.0", "--benchmark", "rsm-loo"])
            .args(["--views", "original", "--out"])
            .arg(&bad),
        1,
    );
    assert!(stderr(&output).contains("--views applies to short benchmarks only"));

    // A journey ingested as a frames folder has only its 208×117 frames: an export of it at
    // 1024×576 is refused, naming it, and leaves nothing in the output folder.
    let frames_journey = journey(root, 3, 208, 117, true);
    release(&store, &[frames_journey], "1.1.0");
    let before: Vec<PathBuf> = fs::read_dir(&exports)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    let output = run_expecting(
        curator(&store)
            .args(["export", "rsm-1.1.0", "--benchmark", "rsm-loo"])
            .args(["--rendition", "1024x576", "--out"])
            .arg(&bad),
        1,
    );
    let message = stderr(&output);
    assert!(
        message.contains("C1-P03: ingested from a frames/ folder"),
        "{message}"
    );
    assert!(message.contains("208x117"), "{message}");
    assert!(!bad.exists());
    let after: Vec<PathBuf> = fs::read_dir(&exports)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(before.len(), after.len(), "nothing half-written beside it");
    assert_eq!(
        cached_files(&store),
        cached_after_native,
        "nothing was decoded"
    );
    // The default export of the new release still works.
    let summary = export(&store, "rsm-1.1.0", &exports.join("1.1.0"), None);
    assert_eq!(summary["rendition"], "208x117");

    // A damaged cached frame is found by check --blobs, and the repair drops that rendition
    // (a cache), which the next export makes again.
    let frame = files_under(&store.join("renditions"))
        .into_iter()
        .find(|p| p.to_string_lossy().contains("1024x576") && p.ends_with("000010.jpg"))
        .unwrap();
    let mut bytes = fs::read(&frame).unwrap();
    let last = bytes.len() - 3;
    bytes[last] ^= 0xFF;
    fs::write(&frame, &bytes).unwrap();
    run_expecting(curator(&store).arg("check"), 0);
    // An export reading it stops, naming the frame and what to do.
    let output = run_expecting(
        curator(&store)
            .args(["export", "rsm-1.0.0", "--benchmark", "rsm-loo"])
            .args(["--rendition", "1024x576", "--out"])
            .arg(&bad),
        1,
    );
    let message = stderr(&output);
    assert!(
        message.contains("/000010: its frame in the store's renditions"),
        "{message}"
    );
    assert!(
        message.contains("curator check --blobs --repair"),
        "{message}"
    );
    assert!(!bad.exists());
    let output = run_expecting(curator(&store).args(["check", "--blobs"]), 3);
    let text = stdout(&output);
    assert!(text.contains("bad rendition renditions/"), "{text}");
    assert!(text.contains("000010.jpg: expected SHA-256"), "{text}");
    run_expecting(curator(&store).args(["check", "--blobs", "--repair"]), 0);
    run_expecting(curator(&store).args(["check", "--blobs"]), 0);
    let remade = export(
        &store,
        "rsm-1.0.0",
        &exports.join("1024-remade"),
        Some("1024x576"),
    );
    assert_eq!(remade["videos_decoded"], 1, "{remade}");
    assert_eq!(remade["videos_cached"], 1);
    verify(&exports.join("1024-remade"));
}
