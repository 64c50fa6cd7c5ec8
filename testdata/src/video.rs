//! Turning a generated `frames/` journey into a video journey, with the `ffmpeg` command.
//!
//! The frames keep their exact presentation times (the concat demuxer gives each image its own
//! duration, and `-fps_mode passthrough` keeps them), and the container's `creation_time` is set
//! to the journey's `start_unix_s`, whole seconds as phones write it.

use std::fmt::Write as _;
use std::fs;
use std::path::Path;
use std::process::Command;

use anyhow::{Context, Result, bail};

/// Replaces `dir/frames/` and `dir/frames.csv` by `dir/video.mp4` (H.264, `timescale` ticks per
/// second, B-frames so that the container has composition offsets and an edit list), and edits
/// `journey.toml` so that the start comes from the video's `creation_time`.
pub fn frames_folder_to_video(dir: &Path, timescale: u32) -> Result<()> {
    let csv = fs::read_to_string(dir.join("frames.csv")).context("reading frames.csv")?;
    let pts: Vec<f64> = csv
        .lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split(',')
                .nth(1)
                .and_then(|t| t.trim().parse().ok())
                .context("frames.csv row without a time")
        })
        .collect::<Result<_>>()?;
    if pts.len() < 2 {
        bail!("a video needs at least two frames");
    }
    let frames: Vec<String> = {
        let mut names: Vec<String> = fs::read_dir(dir.join("frames"))?
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    };
    if frames.len() != pts.len() {
        bail!("{} frame files for {} times", frames.len(), pts.len());
    }
    // The concat demuxer's `duration` of an image is the gap to the next one; the last frame
    // gets the previous gap.
    let mut list = String::from("ffconcat version 1.0\n");
    for (i, name) in frames.iter().enumerate() {
        let duration = if i + 1 < pts.len() {
            pts[i + 1] - pts[i]
        } else {
            pts[i] - pts[i - 1]
        };
        // Each image is its own one-frame input; a 90 kHz rate gives its timestamps a fine
        // enough time base that the concatenated times are not rounded to 1/25 s.
        let _ = writeln!(
            list,
            "file 'frames/{name}'\noption framerate 90000\nduration {duration:.9}"
        );
    }
    fs::write(dir.join("frames.ffconcat"), list)?;

    let manifest_path = dir.join("journey.toml");
    let manifest = fs::read_to_string(&manifest_path)?;
    let start: f64 = manifest
        .lines()
        .find_map(|l| l.strip_prefix("start_unix_s = "))
        .and_then(|v| v.trim().parse().ok())
        .context("journey.toml has no start_unix_s")?;
    let creation = unix_to_iso(start.floor() as i64);
    let output = Command::new("ffmpeg")
        .current_dir(dir)
        .args(["-nostdin", "-hide_banner", "-loglevel", "error", "-y"])
        .args(["-f", "concat", "-safe", "0", "-i", "frames.ffconcat"])
        .args(["-fps_mode", "passthrough", "-enc_time_base:v", "-1"])
        .args(["-c:v", "libx264", "-bf", "2", "-pix_fmt", "yuv420p"])
        .args(["-video_track_timescale", &timescale.to_string()])
        .args(["-metadata", &format!("creation_time={creation}")])
        .arg("video.mp4")
        .output()
        .context("running ffmpeg (apt-get install ffmpeg)")?;
    if !output.status.success() {
        bail!("ffmpeg failed: {}", String::from_utf8_lossy(&output.stderr));
    }
    fs::remove_file(dir.join("frames.ffconcat"))?;
    fs::remove_dir_all(dir.join("frames"))?;
    fs::remove_file(dir.join("frames.csv"))?;
    let manifest: String = manifest
        .lines()
        .filter(|l| !l.starts_with("start_unix_s"))
        .map(|l| format!("{l}\n"))
        .collect();
    fs::write(
        &manifest_path,
        format!("{manifest}creation_time_marks = \"start\"\n"),
    )?;
    Ok(())
}

fn unix_to_iso(seconds: i64) -> String {
    let days = seconds.div_euclid(86_400);
    let of_day = seconds.rem_euclid(86_400);
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        of_day / 3600,
        of_day % 3600 / 60,
        of_day % 60
    )
}

#[cfg(test)]
mod tests {
    #[test]
    fn iso_dates() {
        assert_eq!(super::unix_to_iso(0), "1970-01-01T00:00:00Z");
        assert_eq!(super::unix_to_iso(1_426_004_194), "2015-03-10T16:16:34Z");
    }
}
