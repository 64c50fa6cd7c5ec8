//! Tests of the video module: per-frame times against `ffprobe -show_frames` on the third-party
//! phone videos and on videos generated here with ffmpeg (B-frames, variable frame rate, edit
//! lists, HEVC at timescale 600, MOV), container metadata, frame extraction, and damaged input.
//!
//! Without ffmpeg/ffprobe the tests that need them print why and pass, except under CI (the `CI`
//! variable set), where a missing tool is a failure.

use std::io::Cursor;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use serde_json::Value;

use super::timeline::{Edit, Samples, presentation_ticks};
use super::*;

const FIXTURES: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../tests/fixtures/third-party/drewnoakes-metadata-extractor-images/"
);

const FIXTURE_VIDEOS: [&str; 4] = [
    "mov/with-gps.mov",
    "mp4/with-gps.mp4",
    "mp4/ftyp3gp5.mp4",
    "3gp/sample.3gp",
];

fn fixture(name: &str) -> PathBuf {
    Path::new(FIXTURES).join(name)
}

/// Whether ffmpeg and ffprobe run. ffmpeg may be being installed while the tests start, so a
/// missing tool is retried for a few seconds before giving up.
fn tools_available() -> bool {
    for attempt in 0..5 {
        let ok = ["ffmpeg", "ffprobe"].iter().all(|tool| {
            Command::new(tool)
                .arg("-version")
                .output()
                .is_ok_and(|o| o.status.success())
        });
        if ok {
            return true;
        }
        if attempt < 4 {
            std::thread::sleep(Duration::from_secs(2));
        }
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "ffmpeg and ffprobe are required under CI: apt-get install ffmpeg"
    );
    eprintln!("skipping: ffmpeg/ffprobe not found (apt-get install ffmpeg)");
    false
}

/// What ffprobe says about the first video stream and its frames.
#[derive(Debug)]
struct Probe {
    /// `pts_time` (or `best_effort_timestamp_time` when pts is missing), seconds.
    frames_s: Vec<f64>,
    /// `pts` (or `best_effort_timestamp`), stream time base ticks.
    frames_ticks: Vec<i64>,
    time_base: String,
    duration_s: Option<f64>,
    codec_tag: String,
    width: u32,
    height: u32,
    creation_time: Option<String>,
}

fn ffprobe(path: &Path) -> Probe {
    let output = Command::new("ffprobe")
        .args(["-v", "error", "-select_streams", "v:0", "-show_frames"])
        .args([
            "-show_entries",
            "frame=pts,pts_time,best_effort_timestamp,best_effort_timestamp_time:\
             stream=time_base,duration,codec_tag_string,width,height:format_tags=creation_time",
            "-of",
            "json",
        ])
        .arg(path)
        .output()
        .expect("ffprobe runs");
    assert!(
        output.status.success(),
        "ffprobe failed on {}",
        path.display()
    );
    let json: Value = serde_json::from_slice(&output.stdout).expect("ffprobe writes JSON");
    let field = |frame: &Value, a: &str, b: &str| -> Option<String> {
        frame
            .get(a)
            .or_else(|| frame.get(b))
            .and_then(Value::as_str)
            .map(str::to_owned)
            .or_else(|| frame.get(a).or_else(|| frame.get(b)).map(|v| v.to_string()))
    };
    let mut frames_s = Vec::new();
    let mut frames_ticks = Vec::new();
    for frame in json["frames"].as_array().expect("frames array") {
        let time = field(frame, "pts_time", "best_effort_timestamp_time").expect("a frame time");
        frames_s.push(time.parse::<f64>().expect("a decimal frame time"));
        let ticks = frame
            .get("pts")
            .or_else(|| frame.get("best_effort_timestamp"))
            .and_then(Value::as_i64)
            .expect("a frame pts");
        frames_ticks.push(ticks);
    }
    let stream = &json["streams"][0];
    Probe {
        frames_s,
        frames_ticks,
        time_base: stream["time_base"].as_str().unwrap_or_default().to_owned(),
        duration_s: stream["duration"].as_str().and_then(|d| d.parse().ok()),
        codec_tag: stream["codec_tag_string"]
            .as_str()
            .unwrap_or_default()
            .to_owned(),
        width: stream["width"].as_u64().unwrap_or_default() as u32,
        height: stream["height"].as_u64().unwrap_or_default() as u32,
        creation_time: json["format"]["tags"]["creation_time"]
            .as_str()
            .map(str::to_owned),
    }
}

/// Checks our frame times against ffprobe's, frame for frame; returns (frames, max |Δ| s).
fn assert_matches_ffprobe(path: &Path) -> (VideoInfo, f64) {
    let info = read_video_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let probe = ffprobe(path);
    assert_eq!(
        info.frames_pts_s.len(),
        probe.frames_s.len(),
        "{}: frame count, ours {:?} vs ffprobe {:?}",
        path.display(),
        info.frames_pts_ticks,
        probe.frames_ticks
    );
    assert_eq!(info.frame_count, info.frames_pts_s.len());
    assert_eq!(
        probe.time_base,
        format!("1/{}", info.timescale),
        "{}",
        path.display()
    );
    assert_eq!(
        info.frames_pts_ticks,
        probe.frames_ticks,
        "{}: frame ticks (edit list {:?})",
        path.display(),
        info.edit_list
    );
    let mut max = 0.0f64;
    for (i, (ours, theirs)) in info.frames_pts_s.iter().zip(&probe.frames_s).enumerate() {
        let diff = (ours - theirs).abs();
        assert!(
            diff <= 1e-6,
            "{}: frame {i} at {ours} s, ffprobe says {theirs} s",
            path.display()
        );
        max = max.max(diff);
    }
    assert_eq!(info.codec.as_deref(), Some(probe.codec_tag.as_str()));
    assert_eq!(
        (info.width, info.height),
        (Some(probe.width), Some(probe.height))
    );
    if let Some(duration) = probe.duration_s {
        assert!(
            (info.duration_s - duration).abs() <= 1e-6,
            "{}: duration {} s, ffprobe says {duration} s",
            path.display(),
            info.duration_s
        );
    }
    eprintln!(
        "{}: {} frames ({} samples), max |ours - ffprobe| = {max:e} s, edit list {:?}",
        path.file_name().unwrap_or_default().to_string_lossy(),
        info.frame_count,
        info.sample_count,
        info.edit_list
    );
    (info, max)
}

/// Unix seconds of an ffprobe `creation_time` like `2019-07-24T08:25:57.000000Z`.
fn unix_seconds(iso: &str) -> i64 {
    let field = |range: std::ops::Range<usize>| iso[range].parse::<i64>().expect("a number");
    let (y, m, d) = (field(0..4), field(5..7), field(8..10));
    let (hh, mm, ss) = (field(11..13), field(14..16), field(17..19));
    // Days from civil (Howard Hinnant's algorithm).
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let doy = (153 * (m + if m > 2 { -3 } else { 9 }) + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    let days = era * 146_097 + doe - 719_468;
    days * 86_400 + hh * 3600 + mm * 60 + ss
}

#[test]
fn fixture_frame_times_match_ffprobe() {
    if !tools_available() {
        return;
    }
    for name in FIXTURE_VIDEOS {
        let path = fixture(name);
        let (info, _) = assert_matches_ffprobe(&path);
        let probe = ffprobe(&path);
        let created = probe.creation_time.as_deref().map(unix_seconds);
        assert_eq!(info.creation_time_unix_s, created, "{name}: creation time");
    }
}

#[test]
fn fixture_metadata() {
    let mov = read_video_path(&fixture("mov/with-gps.mov")).expect("the mov reads");
    assert_eq!(mov.rotation_deg, Some(90));
    assert_eq!(mov.make.as_deref(), Some("Apple"));
    assert_eq!(mov.model.as_deref(), Some("iPhone 6"));
    assert_eq!(mov.software.as_deref(), Some("12.3"));
    assert_eq!(
        mov.local_creation.as_deref(),
        Some("2019-07-24T11:25:40+0300")
    );
    assert_eq!(mov.location, Some((32.0929, 34.862, Some(28.516))));
    assert_eq!(
        mov.creation_time_unix_s,
        Some(unix_seconds("2019-07-24T08:25:57"))
    );
    assert_eq!(mov.codec.as_deref(), Some("avc1"));
    assert_eq!((mov.width, mov.height), (Some(568), Some(320)));
    assert_eq!(mov.timescale, 600);
    assert_eq!(mov.frame_count, 120);

    let android = read_video_path(&fixture("mp4/with-gps.mp4")).expect("the mp4 reads");
    assert_eq!(android.software.as_deref(), Some("6.0.1"));
    assert_eq!(android.location, Some((51.4169, -0.0806, None)));
    assert_eq!(android.rotation_deg, Some(0));
    assert_eq!(android.frame_count, 3);
    assert_eq!(
        android.creation_time_unix_s,
        Some(unix_seconds("2017-02-22T08:20:28"))
    );

    let zero = read_video_path(&fixture("mp4/ftyp3gp5.mp4")).expect("the 3gp5 mp4 reads");
    assert_eq!(zero.rotation_deg, Some(90));
    assert_eq!(zero.location, None);
    assert!(
        zero.warnings.iter().any(|w| w.contains("null island")),
        "{:?}",
        zero.warnings
    );
    assert_eq!(zero.make, None);

    let old = read_video_path(&fixture("3gp/sample.3gp")).expect("the 3gp reads");
    assert_eq!(old.codec.as_deref(), Some("mp4v"));
    assert_eq!((old.width, old.height), (Some(176), Some(144)));
    assert_eq!(
        old.creation_time_unix_s,
        Some(unix_seconds("2005-10-28T17:36:40"))
    );
    assert_eq!(old.frame_count, 74);
    // Constant 15 fps at timescale 600: every gap is 40 ticks.
    assert!(old.frames_pts_ticks.windows(2).all(|w| w[1] - w[0] == 40));
}

/// Runs ffmpeg to make `name` in `dir`; `None` when this ffmpeg lacks an encoder it needs.
fn generate(dir: &Path, name: &str, args: &[&str]) -> Option<PathBuf> {
    let out = dir.join(name);
    let output = Command::new("ffmpeg")
        .args(["-nostdin", "-hide_banner", "-loglevel", "error", "-y"])
        .args(args)
        .arg(&out)
        .output()
        .expect("ffmpeg runs");
    if !output.status.success() {
        let stderr = String::from_utf8_lossy(&output.stderr);
        if stderr.contains("Unknown encoder") || stderr.contains("not found") {
            eprintln!("skipping {name}: {stderr}");
            return None;
        }
        panic!("ffmpeg could not make {name}: {stderr}");
    }
    Some(out)
}

/// Uneven gaps between frames: 30 fps nominal, each frame moved by up to 12 ms. The time base
/// is set fine enough (and the encoder's too, below) that the unevenness is not rounded away.
const VFR_FILTER: &str = "settb=1/90000,setpts='(N/30+0.012*sin(N*1.7))/TB'";

const TESTSRC: [&str; 4] = ["-f", "lavfi", "-i", "testsrc=size=320x240:rate=30"];

/// Makes the generated test videos; each is (name, path).
fn generated_videos(dir: &Path) -> Vec<(&'static str, PathBuf)> {
    let mut videos = Vec::new();
    let mut add = |label: &'static str, name: &str, args: Vec<&str>| {
        if let Some(path) = generate(dir, name, &args) {
            videos.push((label, path));
        }
    };
    let x264 = [
        "-c:v",
        "libx264",
        "-preset",
        "ultrafast",
        "-pix_fmt",
        "yuv420p",
    ];
    let with = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut args = TESTSRC.to_vec();
        args.extend_from_slice(extra);
        args
    };
    // B-frames: composition offsets, and the mp4 muxer's edit list that starts at the first
    // frame's offset.
    add(
        "h264 B-frames",
        "bframes.mp4",
        with(&[
            "-frames:v",
            "60",
            "-c:v",
            "libx264",
            "-preset",
            "medium",
            "-bf",
            "2",
            "-g",
            "12",
            "-pix_fmt",
            "yuv420p",
        ]),
    );
    // Variable frame rate: uneven gaps between frames.
    add(
        "h264 VFR",
        "vfr.mp4",
        with(&[
            "-frames:v",
            "90",
            "-vf",
            VFR_FILTER,
            "-fps_mode",
            "vfr",
            "-enc_time_base:v",
            "1:90000",
            "-c:v",
            "libx264",
            "-bf",
            "2",
            "-pix_fmt",
            "yuv420p",
            "-video_track_timescale",
            "90000",
        ]),
    );
    // A start offset: an empty edit before the frames.
    let mut offset = with(&["-frames:v", "30", "-output_ts_offset", "0.5"]);
    offset.extend_from_slice(&x264);
    add("empty edit (output_ts_offset 0.5)", "offset.mp4", offset);
    // HEVC at timescale 600.
    add(
        "HEVC ts 600",
        "hevc600.mp4",
        with(&[
            "-frames:v",
            "45",
            "-c:v",
            "libx265",
            "-x265-params",
            "log-level=error",
            "-pix_fmt",
            "yuv420p",
            "-tag:v",
            "hvc1",
            "-video_track_timescale",
            "600",
        ]),
    );
    // MOV with B-frames.
    add(
        "MOV h264 B-frames",
        "bframes.mov",
        with(&[
            "-frames:v",
            "40",
            "-c:v",
            "libx264",
            "-bf",
            "3",
            "-pix_fmt",
            "yuv420p",
        ]),
    );
    // MPEG-4 Part 2 with B-frames.
    add(
        "mpeg4 B-frames",
        "mpeg4.mp4",
        with(&["-frames:v", "40", "-c:v", "mpeg4", "-bf", "2", "-q:v", "5"]),
    );
    // Negative composition offsets (ctts version 1).
    add(
        "negative ctts",
        "negcts.mp4",
        with(&[
            "-frames:v",
            "40",
            "-c:v",
            "libx264",
            "-bf",
            "2",
            "-pix_fmt",
            "yuv420p",
            "-movflags",
            "+negative_cts_offsets",
        ]),
    );
    // Cuts with stream copy starting inside a GOP: the edit list starts after a key frame, so
    // the frames before the cut are decoded and dropped.
    let source = dir.join("bframes.mp4");
    if source.exists() {
        let source = source.to_string_lossy().into_owned();
        for (label, name, at) in [
            ("cut mid-GOP at 0.7 s", "cut07.mp4", "0.7"),
            ("cut mid-GOP at 1.05 s", "cut105.mov", "1.05"),
        ] {
            if let Some(path) = generate(
                dir,
                name,
                &[
                    "-ss",
                    at,
                    "-i",
                    &source,
                    "-c",
                    "copy",
                    "-avoid_negative_ts",
                    "disabled",
                ],
            ) {
                videos.push((label, path));
            }
        }
    }
    videos
}

#[test]
fn generated_frame_times_match_ffprobe() {
    if !tools_available() {
        return;
    }
    let dir = tempfile::tempdir().expect("a temporary folder");
    let videos = generated_videos(dir.path());
    assert!(
        videos.len() >= 6,
        "only {} videos were generated",
        videos.len()
    );
    let mut saw_ctts_edit = false;
    let mut saw_empty_edit = false;
    let mut saw_dropped = false;
    for (label, path) in &videos {
        eprint!("{label}: ");
        let (info, _) = assert_matches_ffprobe(path);
        saw_ctts_edit |= info.edit_list.iter().any(|&(t, _)| t > 0);
        saw_empty_edit |= info.edit_list.iter().any(|&(t, _)| t == -1);
        saw_dropped |= info.sample_count > info.frame_count;
        if label.contains("VFR") {
            let gaps: Vec<i64> = info
                .frames_pts_ticks
                .windows(2)
                .map(|w| w[1] - w[0])
                .collect();
            assert!(
                gaps.iter().any(|&g| g != gaps[0]),
                "the VFR video has even gaps: {gaps:?}"
            );
        }
        if label.contains("HEVC") {
            assert_eq!(info.timescale, 600);
            assert_eq!(info.codec.as_deref(), Some("hvc1"));
        }
    }
    assert!(
        saw_ctts_edit,
        "no generated video had an edit with a media time"
    );
    assert!(saw_empty_edit, "no generated video had an empty edit");
    assert!(
        saw_dropped,
        "no generated video had frames left out by its edit list"
    );
}

/// Rewrites the first entry of the first `elst` in `data` (version 0): duration in movie ticks
/// and media time in track ticks.
fn patch_first_edit(data: &mut [u8], duration: u32, media_time: i32) {
    let at = data
        .windows(4)
        .position(|w| w == b"elst")
        .expect("an elst box");
    assert_eq!(data[at + 4], 0, "elst version 0");
    let entry = at + 12;
    data[entry..entry + 4].copy_from_slice(&duration.to_be_bytes());
    data[entry + 4..entry + 8].copy_from_slice(&media_time.to_be_bytes());
}

#[test]
fn patched_edit_lists_match_ffprobe() {
    if !tools_available() {
        return;
    }
    let dir = tempfile::tempdir().expect("a temporary folder");
    let source = generate(
        dir.path(),
        "source.mp4",
        &[
            "-f",
            "lavfi",
            "-i",
            "testsrc=size=320x240:rate=30",
            "-frames:v",
            "60",
            "-c:v",
            "libx264",
            "-bf",
            "2",
            "-g",
            "12",
            "-pix_fmt",
            "yuv420p",
            "-video_track_timescale",
            "15360",
        ],
    )
    .expect("libx264 is available");
    let original = std::fs::read(&source).expect("the source reads");
    // At 15360 ticks a second and 30 fps a frame is 512 ticks; the muxer's edit starts at
    // 1024 (two frames of B-frame delay) and lasts 2000 ms.
    let cases: [(&str, u32, i32); 6] = [
        ("edit starting between two frames", 2000, 1024 + 700),
        ("edit starting before the first frame is composed", 2000, 0),
        ("edit starting mid-GOP", 2000, 1024 + 512 * 17 + 100),
        ("edit ending early", 900, 1024),
        ("edit ending between frames, mid-GOP", 1234, 1024 + 512 * 3),
        ("edit starting after the last frame", 2000, 512 * 100),
    ];
    for (label, duration, media_time) in cases {
        let mut data = original.clone();
        patch_first_edit(&mut data, duration, media_time);
        let path = dir
            .path()
            .join(format!("patched-{media_time}-{duration}.mp4"));
        std::fs::write(&path, &data).expect("write");
        eprint!("{label}: ");
        assert_matches_ffprobe(&path);
    }
}

fn assert_jpeg_frames(frames: &[ExtractedFrame], info: &VideoInfo) {
    assert_eq!(frames.len(), info.frame_count);
    for (i, frame) in frames.iter().enumerate() {
        assert_eq!(frame.index, i);
        assert_eq!(frame.pts_s, info.frames_pts_s[i]);
        let meta = crate::metadata::describe_path(&frame.path);
        assert_eq!(
            meta.media_type.as_deref(),
            Some("image/jpeg"),
            "{:?}",
            frame.path
        );
        assert_eq!(
            (meta.width, meta.height),
            (Some(208), Some(117)),
            "{:?}",
            frame.path
        );
    }
}

#[test]
fn extraction_matches_the_container_frames() {
    if !tools_available() {
        return;
    }
    let dir = tempfile::tempdir().expect("a temporary folder");

    let mov = fixture("mov/with-gps.mov");
    let out = dir.path().join("mov");
    std::fs::create_dir(&out).expect("a folder");
    let frames = extract_frames(&mov, &out, 208, 117).expect("frames extract");
    let info = read_video_path(&mov).expect("the mov reads");
    assert_jpeg_frames(&frames, &info);
    // Only the frames are left in the folder.
    assert_eq!(
        std::fs::read_dir(&out).expect("listing").count(),
        frames.len()
    );
    // A second run refuses to overwrite, and leaves the first run's frames alone.
    let again = extract_frames(&mov, &out, 208, 117);
    assert!(matches!(again, Err(VideoError::Decoder(_))), "{again:?}");
    assert_eq!(
        std::fs::read_dir(&out).expect("listing").count(),
        frames.len()
    );

    let vfr = generate(
        dir.path(),
        "vfr.mp4",
        &[
            "-f",
            "lavfi",
            "-i",
            "testsrc=size=320x240:rate=30",
            "-frames:v",
            "50",
            "-vf",
            VFR_FILTER,
            "-fps_mode",
            "vfr",
            "-enc_time_base:v",
            "1:90000",
            "-c:v",
            "libx264",
            "-bf",
            "2",
            "-pix_fmt",
            "yuv420p",
        ],
    )
    .expect("libx264 is available");
    let out = dir.path().join("vfr");
    std::fs::create_dir(&out).expect("a folder");
    let frames = extract_frames(&vfr, &out, 208, 117).expect("frames extract");
    let info = read_video_path(&vfr).expect("the VFR video reads");
    assert_eq!(frames.len(), 50);
    assert_jpeg_frames(&frames, &info);

    // A cut inside a GOP: the frames before the cut are decoded but not shown, by ffmpeg as by
    // the sample tables.
    let cut = generate(
        dir.path(),
        "cut.mp4",
        &["-ss", "0.7", "-i", &vfr.to_string_lossy(), "-c", "copy"],
    )
    .expect("the cut is made");
    let out = dir.path().join("cut");
    std::fs::create_dir(&out).expect("a folder");
    let info = read_video_path(&cut).expect("the cut reads");
    let frames = extract_frames(&cut, &out, 208, 117).expect("frames extract");
    assert!(info.sample_count > info.frame_count, "{info:?}");
    assert_jpeg_frames(&frames, &info);

    // An edit starting between frames and ending early, mid-GOP: frames are left out at both
    // ends, by ffmpeg as by the sample tables.
    let vfr_info = read_video_path(&vfr).expect("the VFR video reads");
    let mut data = std::fs::read(&vfr).expect("the VFR video reads");
    let media_time = i32::try_from(vfr_info.edit_list[0].0).expect("a small media time");
    patch_first_edit(&mut data, 900, media_time + 4000);
    let trimmed = dir.path().join("trimmed.mp4");
    std::fs::write(&trimmed, &data).expect("write");
    let info = read_video_path(&trimmed).expect("the trimmed video reads");
    assert!(info.frame_count < 30 && info.frame_count > 20, "{info:?}");
    let out = dir.path().join("trimmed");
    std::fs::create_dir(&out).expect("a folder");
    let frames = extract_frames(&trimmed, &out, 208, 117).expect("frames extract");
    assert_jpeg_frames(&frames, &info);
}

#[test]
fn extraction_errors_leave_nothing_behind() {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let mov = fixture("mov/with-gps.mov");
    let missing = extract::run_with(
        Path::new("ffmpeg-that-is-not-installed"),
        &mov,
        dir.path(),
        208,
        117,
    );
    let message = missing.expect_err("no such program").to_string();
    assert!(message.contains("is not installed"), "{message}");
    assert_eq!(std::fs::read_dir(dir.path()).expect("listing").count(), 0);

    let not_video = dir.path().join("not-a-video.mp4");
    std::fs::write(&not_video, b"\0\0\0\x10ftypisom\0\0\0\0 and nothing else").expect("write");
    let out = dir.path().join("out");
    std::fs::create_dir(&out).expect("a folder");
    assert!(extract_frames(&not_video, &out, 208, 117).is_err());
    assert_eq!(std::fs::read_dir(&out).expect("listing").count(), 0);
}

/// A deterministic xorshift64 generator for the damage tests.
struct XorShift(u64);

impl XorShift {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

#[test]
fn damaged_videos_never_panic() {
    let mut rng = XorShift(0x5eed_cafe_f00d_d00d);
    let mut cases = 0;
    let (mut read, mut refused) = (0, 0);
    for name in FIXTURE_VIDEOS {
        let original = std::fs::read(fixture(name)).expect("the fixture reads");
        let moov = original
            .windows(4)
            .position(|w| w == b"moov")
            .expect("a moov")
            .saturating_sub(4);
        // Truncations, most of them inside the moov.
        for _ in 0..150 {
            let cut = if rng.below(4) == 0 {
                rng.below(original.len())
            } else {
                moov + rng.below(original.len() - moov)
            };
            let data = &original[..cut];
            let _ = read_video(&mut Cursor::new(data), data.len() as u64);
            cases += 1;
        }
        // Byte mutations in the moov (the mdat is never read, so damage there is invisible):
        // random bytes, and the values that break sizes and counts most often.
        let mut data = original.clone();
        for _ in 0..1000 {
            let mutations = 1 + rng.below(8);
            let mut touched = Vec::new();
            for _ in 0..mutations {
                let at = moov + rng.below(data.len() - moov);
                // Whole big-endian words too: sizes and counts are 32-bit fields.
                let bytes: Vec<u8> = match rng.below(8) {
                    0 => vec![0],
                    1 => vec![0xff],
                    2 => vec![1],
                    3 => vec![0x7f],
                    4 => vec![0xff; 4],
                    5 => vec![0, 0, 0, 0],
                    6 => vec![0x00, 0x0f, 0xff, 0xff],
                    _ => vec![rng.next() as u8],
                };
                for (k, value) in bytes.into_iter().enumerate() {
                    if let Some(slot) = data.get_mut(at + k) {
                        touched.push((at + k, *slot));
                        *slot = value;
                    }
                }
            }
            match read_video(&mut Cursor::new(&data), data.len() as u64) {
                Ok(_) => read += 1,
                Err(_) => refused += 1,
            }
            cases += 1;
            for (at, byte) in touched.into_iter().rev() {
                data[at] = byte;
            }
        }
    }
    assert!(cases >= 4000, "{cases} cases");
    // Both outcomes occur, so the mutations reach the sample tables rather than all failing at
    // the first header.
    assert!(
        read > 100 && refused > 100,
        "{read} read, {refused} refused"
    );
    eprintln!("{cases} damaged cases: {read} mutated files read, {refused} refused");
}

#[test]
fn malformed_top_levels_are_errors() {
    let cases: [(&str, Vec<u8>, &str); 5] = [
        ("empty", Vec::new(), "no moov"),
        ("zero-size box", b"\0\0\0\0moov".to_vec(), "moov"),
        (
            "size past the end",
            b"\0\0\x10\0moov\0\0\0\0".to_vec(),
            "truncated moov",
        ),
        (
            "size below header",
            b"\0\0\0\x04free\0\0\0\0".to_vec(),
            "less than its 8-byte header",
        ),
        ("no video track", b"\0\0\0\x08moov".to_vec(), "mvhd"),
    ];
    for (label, data, expected) in cases {
        let error = read_video(&mut Cursor::new(&data), data.len() as u64)
            .expect_err(label)
            .to_string();
        assert!(error.contains(expected), "{label}: {error}");
    }
}

#[test]
fn iso6709_points() {
    use super::metadata::parse_iso6709;
    assert_eq!(
        parse_iso6709("+51.5007-000.1290/"),
        Some((51.5007, -0.129, None))
    );
    assert_eq!(
        parse_iso6709("+32.0929+034.8620+028.516/"),
        Some((32.0929, 34.862, Some(28.516)))
    );
    assert_eq!(parse_iso6709("+00.0000+000.0000/"), Some((0.0, 0.0, None)));
    // Degrees and minutes, and degrees, minutes and seconds.
    assert_eq!(
        parse_iso6709("+4030-07358/"),
        Some((40.5, -73.0 - 58.0 / 60.0, None))
    );
    let (lat, lon, _) = parse_iso6709("+403000-0735800CRSWGS_84/").expect("DMS reads");
    assert!((lat - 40.5).abs() < 1e-9 && (lon + 73.0 + 58.0 / 60.0).abs() < 1e-9);
    for bad in [
        "",
        "/",
        "51.5/",
        "+95.0+000.0/",
        "+51.5",
        "+51.5+1.0+2.0+3.0/",
        "+5a.0+001.0/",
    ] {
        assert_eq!(parse_iso6709(bad), None, "{bad:?}");
    }
}

fn samples(deltas: &[i64], ctts: &[i64], keys: &[usize]) -> Samples {
    let mut dts = Vec::new();
    let mut t = 0;
    for d in deltas {
        dts.push(t);
        t += d;
    }
    let n = dts.len();
    let mut keyframe = vec![false; n];
    for &k in keys {
        keyframe[k] = true;
    }
    Samples {
        dts,
        ctts: ctts.to_vec(),
        keyframe,
        has_ctts: !ctts.is_empty(),
        end_dts: t,
    }
}

#[test]
fn edit_list_rules() {
    let mut warnings = Vec::new();
    // No edit list: composition times as they are.
    let s = samples(&[10; 4], &[], &[0]);
    assert_eq!(
        presentation_ticks(&s, &[], 1000, 1000, &mut warnings).0,
        [0, 10, 20, 30]
    );

    // An edit starting between frames keeps the frames at or after its media time and puts the
    // first of them at 0, as FFmpeg does (not at media_time's remainder).
    let edit = [Edit {
        media_time: 15,
        duration: 1000,
    }];
    assert_eq!(
        presentation_ticks(&s, &edit, 1000, 1000, &mut warnings).0,
        [0, 10]
    );

    // An empty edit (movie timescale 100, track 1000) delays everything by its duration.
    let edits = [
        Edit {
            media_time: -1,
            duration: 5,
        },
        Edit {
            media_time: 0,
            duration: 4,
        },
    ];
    let (ticks, duration) = presentation_ticks(&s, &edits, 100, 1000, &mut warnings);
    assert_eq!(ticks, [50, 60, 70, 80]);
    assert_eq!(duration, Some(90));

    // B-frames: I P B B with offsets; the edit starts at the first frame's composition time.
    let s = samples(&[10; 4], &[20, 40, 10, 10], &[0]);
    let edit = [Edit {
        media_time: 20,
        duration: 40,
    }];
    assert_eq!(
        presentation_ticks(&s, &edit, 1000, 1000, &mut warnings).0,
        [0, 10, 20, 30]
    );

    // An edit that ends early leaves out the frames after its end.
    let s = samples(&[10; 6], &[], &[0, 3]);
    let edit = [Edit {
        media_time: 0,
        duration: 25,
    }];
    assert_eq!(
        presentation_ticks(&s, &edit, 1000, 1000, &mut warnings).0,
        [0, 10, 20]
    );
}

/// Run by `a_killed_extraction_takes_its_ffmpeg_with_it` in a process of its own: extracts
/// with an "ffmpeg" that only records its process id and sleeps.
#[test]
#[ignore = "a helper process of a_killed_extraction_takes_its_ffmpeg_with_it"]
fn helper_extracts_with_a_sleeping_ffmpeg() {
    let Some(dir) = std::env::var_os("CURATOR_TEST_CHILD_DIR").map(PathBuf::from) else {
        return;
    };
    let _ = extract::run_with(
        &dir.join("ffmpeg"),
        &fixture("mov/with-gps.mov"),
        &dir.join("out"),
        208,
        117,
    );
}

/// Whether a process runs (a zombie waiting for its reaper does not).
fn running(pid: &str) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|stat| {
        stat.rsplit(')')
            .next()
            .is_some_and(|rest| !rest.trim_start().starts_with('Z'))
    })
}

#[test]
fn a_killed_extraction_takes_its_ffmpeg_with_it() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().expect("a temporary folder");
    let script = dir.path().join("ffmpeg");
    let pid_file = dir.path().join("pid");
    std::fs::write(
        &script,
        format!(
            "#!/bin/sh\necho $$ > '{0}.tmp' && mv '{0}.tmp' '{0}'\nexec sleep 120\n",
            pid_file.display()
        ),
    )
    .expect("the script");
    std::fs::set_permissions(&script, std::fs::Permissions::from_mode(0o755)).expect("chmod");
    std::fs::create_dir(dir.path().join("out")).expect("a folder");
    let mut helper = Command::new(std::env::current_exe().expect("the test binary"))
        .args([
            "--exact",
            "video::tests::helper_extracts_with_a_sleeping_ffmpeg",
            "--ignored",
            "--test-threads",
            "1",
        ])
        .env("CURATOR_TEST_CHILD_DIR", dir.path())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("the helper starts");
    // Generous bounds: they only stop a broken build from hanging, they time nothing.
    let mut pid = None;
    for _ in 0..600 {
        if let Ok(text) = std::fs::read_to_string(&pid_file) {
            pid = Some(text.trim().to_owned());
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let pid = pid.expect("the fake ffmpeg started");
    assert!(
        running(&pid),
        "ffmpeg {pid} runs while the extraction waits on it"
    );
    helper.kill().expect("SIGKILL to the helper");
    helper.wait().expect("the helper is reaped");
    let mut gone = false;
    for _ in 0..600 {
        if !running(&pid) {
            gone = true;
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    assert!(gone, "ffmpeg {pid} outlived the process that started it");
}
