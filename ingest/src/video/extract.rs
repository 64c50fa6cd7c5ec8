//! Frame extraction through the `ffmpeg` command line tool (Debian's ffmpeg 5.1).
//!
//! The command, for `video.mp4` at 208×117:
//!
//! ```text
//! ffmpeg -nostdin -hide_banner -loglevel error -noautorotate -i video.mp4 -map 0:v:0 \
//!        -vf scale=208:117,setsar=1 -fps_mode passthrough -copyts -enc_time_base:v -1 \
//!        -q:v 2 -f image2 -frame_pts 1 <staging>/%d.jpg
//! ```
//!
//! - `-fps_mode passthrough` passes every decoded frame through once: no frame is dropped or
//!   duplicated to reach a nominal rate (RSM's phones record at a variable rate).
//! - `-copyts -enc_time_base:v -1 -frame_pts 1` keep each frame's timestamp in the track's own
//!   timescale and name the file by it, so every file is matched to its exact presentation time
//!   from [`read_video`](super::read_video), not to a position in a list.
//! - `-noautorotate`: frames stay as coded. RSM's published frames are 208×117, the 16:9 coded
//!   raster downsampled; a portrait rotation flag would otherwise turn the picture upright and
//!   then squash it into a landscape 208×117. The rotation is recorded in
//!   [`VideoInfo::rotation_deg`](super::VideoInfo) for whoever displays the frames.
//! - `-q:v 2` is near-lossless JPEG; `setsar=1` keeps square pixels in the output.
//!
//! Frames the edit list leaves out are decoded but dropped by FFmpeg, exactly as ffprobe drops
//! them, so the files match `read_video`'s frames one to one; any other difference is an error.
//! Two limits follow from naming files by timestamp: the image2 muxer formats the number as a
//! 32-bit int, so a timestamp past 2^31 ticks (6.6 hours at 90 kHz) cannot be matched, and two
//! frames at the same timestamp (an edit list that shows a frame twice) would share a name;
//! both end in the frame-count or timestamp error, never in mismatched frames.

use std::collections::BTreeSet;
use std::fs;
use std::io::ErrorKind;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};

use super::{ExtractedFrame, VideoError, read_video_path};

/// Decodes every frame of `video` to a `width`×`height` JPEG in `out_dir`, named `000000.jpg`,
/// `000001.jpg`, ... by presentation order.
///
/// Writes into `out_dir` only, and on error removes everything it wrote there. Refuses to
/// overwrite files already in `out_dir`.
pub fn extract_frames(
    video: &Path,
    out_dir: &Path,
    width: u32,
    height: u32,
) -> Result<Vec<ExtractedFrame>, VideoError> {
    run_with(Path::new("ffmpeg"), video, out_dir, width, height)
}

/// [`extract_frames`] with the ffmpeg program named (tests use a missing one).
pub(super) fn run_with(
    program: &Path,
    video: &Path,
    out_dir: &Path,
    width: u32,
    height: u32,
) -> Result<Vec<ExtractedFrame>, VideoError> {
    if width == 0 || height == 0 {
        return Err(VideoError::Decoder(format!(
            "frame size {width}x{height}: expected a width and height above 0"
        )));
    }
    let info = read_video_path(video)?;
    let targets: Vec<PathBuf> = (0..info.frame_count)
        .map(|i| out_dir.join(frame_name(i)))
        .collect();
    if let Some(existing) = targets.iter().find(|p| p.exists()) {
        return Err(VideoError::Decoder(format!(
            "{}: expected no frame file there yet, found one (extraction does not overwrite)",
            existing.display()
        )));
    }
    // The process id and a counter keep two extractions into one folder apart.
    let run = RUNS.fetch_add(1, Ordering::Relaxed);
    let staging = out_dir.join(format!(".curator-frames-{}-{run}", std::process::id()));
    // A staging folder of this name was left by a crashed process that had our id: reuse it.
    if staging.exists() {
        fs::remove_dir_all(&staging)?;
    }
    fs::create_dir_all(&staging)?;
    let mut guard = Cleanup {
        staging: staging.clone(),
        written: Vec::new(),
    };

    run_ffmpeg(program, video, &staging, width, height)?;
    let decoded = decoded_frames(&staging)?;
    if decoded.len() != info.frame_count {
        return Err(VideoError::Decoder(format!(
            "{}: expected {} frames from the container's sample tables, ffmpeg decoded {}",
            video.display(),
            info.frame_count,
            decoded.len()
        )));
    }
    let mut frames = Vec::with_capacity(decoded.len());
    for (index, ((ticks, file), &expected)) in
        decoded.into_iter().zip(&info.frames_pts_ticks).enumerate()
    {
        if ticks != expected {
            return Err(VideoError::Decoder(format!(
                "{}: frame {index} expected at {expected} ticks (1/{} s), ffmpeg gave {ticks}",
                video.display(),
                info.timescale
            )));
        }
        let target = targets[index].clone();
        fs::rename(&file, &target)?;
        guard.written.push(target.clone());
        frames.push(ExtractedFrame {
            index,
            pts_s: info.frames_pts_s[index],
            path: target,
        });
    }
    guard.written.clear();
    Ok(frames)
}

static RUNS: AtomicUsize = AtomicUsize::new(0);

fn frame_name(index: usize) -> String {
    format!("{index:06}.jpg")
}

/// Removes the staging folder always, and the frames moved out of it unless disarmed (by
/// clearing `written`).
struct Cleanup {
    staging: PathBuf,
    written: Vec<PathBuf>,
}

impl Drop for Cleanup {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.staging);
        for path in &self.written {
            let _ = fs::remove_file(path);
        }
    }
}

/// Ties a child process's life to this one: the child gets its own process group (a Ctrl-C
/// at the terminal reaches curator, which decides), and on Linux the kernel kills it the moment
/// the thread that started it is gone, so a killed curator leaves no ffmpeg writing frames
/// into the store's staging folder behind the next writer's back.
#[allow(unsafe_code)]
fn die_with_parent(command: &mut Command) {
    use std::os::unix::process::CommandExt;
    command.process_group(0);
    #[cfg(target_os = "linux")]
    {
        let parent = rustix::process::getpid();
        // SAFETY: the closure runs in the forked child before exec. It allocates nothing and
        // makes only the prctl and getppid system calls, which are async-signal-safe.
        unsafe {
            command.pre_exec(move || {
                use rustix::process::{Signal, getppid, set_parent_process_death_signal};
                set_parent_process_death_signal(Some(Signal::KILL))?;
                // The parent may have died between the fork and the prctl: then nobody is
                // left to kill the child, and it must not start.
                if getppid() != Some(parent) {
                    return Err(std::io::Error::other("the parent process is gone"));
                }
                Ok(())
            });
        }
    }
}

fn run_ffmpeg(
    program: &Path,
    video: &Path,
    staging: &Path,
    width: u32,
    height: u32,
) -> Result<(), VideoError> {
    let mut command = Command::new(program);
    die_with_parent(&mut command);
    let output = command
        .args([
            "-nostdin",
            "-hide_banner",
            "-loglevel",
            "error",
            "-noautorotate",
            "-i",
        ])
        .arg(video)
        .args(["-map", "0:v:0", "-vf"])
        .arg(format!("scale={width}:{height},setsar=1"))
        .args([
            "-fps_mode",
            "passthrough",
            "-copyts",
            "-enc_time_base:v",
            "-1",
            "-q:v",
            "2",
            "-f",
            "image2",
            "-frame_pts",
            "1",
        ])
        .arg(staging.join("%d.jpg"))
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .output();
    let output = match output {
        Ok(output) => output,
        Err(e) if e.kind() == ErrorKind::NotFound => {
            return Err(VideoError::Decoder(
                "ffmpeg is not installed: expected `ffmpeg` on PATH (apt-get install ffmpeg)"
                    .to_owned(),
            ));
        }
        Err(e) => {
            return Err(VideoError::Decoder(format!("cannot run ffmpeg: {e}")));
        }
    };
    if !output.status.success() {
        let stderr = String::from_utf8_lossy(&output.stderr);
        let tail: Vec<&str> = stderr.lines().rev().take(5).collect();
        let tail: Vec<&str> = tail.into_iter().rev().collect();
        return Err(VideoError::Decoder(format!(
            "ffmpeg failed on {} ({}): {}",
            video.display(),
            output.status,
            tail.join("; ")
        )));
    }
    Ok(())
}

/// The files ffmpeg wrote, as (pts in track ticks, path), in presentation order.
fn decoded_frames(staging: &Path) -> Result<Vec<(i64, PathBuf)>, VideoError> {
    let mut frames = BTreeSet::new();
    for entry in fs::read_dir(staging)? {
        let path = entry?.path();
        let ticks = path
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(|n| n.strip_suffix(".jpg"))
            .and_then(|n| n.parse::<i64>().ok())
            .ok_or_else(|| {
                VideoError::Decoder(format!(
                    "{}: expected ffmpeg to name frames `<pts>.jpg`, found this",
                    path.display()
                ))
            })?;
        frames.insert((ticks, path));
    }
    Ok(frames.into_iter().collect())
}
