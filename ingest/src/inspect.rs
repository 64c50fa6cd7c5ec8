//! `curator inspect`: hash and describe files in parallel, reported in the order given.

use std::collections::BTreeMap;
use std::fs::{self, File};
use std::io::{self, Cursor, Read};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use curator_schema::{Hasher, MediaMetadata, Sha256};
use serde::Serialize;

use crate::metadata;

/// Files up to this size are read into memory once, then hashed and described from memory;
/// larger ones are streamed through the hasher and described with seeks.
pub const IN_MEMORY_LIMIT: u64 = 16 * 1024 * 1024;

/// What `curator inspect` reports for one file.
#[derive(Debug, Clone, Serialize)]
pub struct InspectReport {
    pub path: PathBuf,
    pub sha256: Option<Sha256>,
    pub bytes: Option<u64>,
    #[serde(flatten)]
    pub metadata: MediaMetadata,
    /// For a video: what its container says (absent for stills).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub video: Option<VideoReport>,
}

/// The container facts of a video, as `inspect` prints them.
#[derive(Debug, Clone, Serialize)]
pub struct VideoReport {
    pub codec: Option<String>,
    pub timescale: u32,
    pub frame_count: usize,
    pub duration_s: f64,
    /// `creation_time` of the container, UTC, whole seconds (phones differ on whether it marks
    /// the start or the end of the recording).
    pub creation_time: Option<String>,
    pub rotation_deg: Option<u16>,
    pub software: Option<String>,
    /// Every frame's presentation time, with `--frames`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frames_pts_s: Option<Vec<f64>>,
}

/// What `inspect` adds beyond the always-present fields.
#[derive(Debug, Clone, Copy, Default)]
pub struct InspectOptions {
    /// List every video frame's presentation time.
    pub frames: bool,
}

/// Fills the still-image fields a video also has (size, camera, place, time) from its
/// container, and returns the video's own facts.
fn describe_video<R: Read + std::io::Seek>(
    reader: &mut R,
    len: u64,
    metadata: &mut MediaMetadata,
    options: InspectOptions,
) -> Option<VideoReport> {
    let info = match crate::video::read_video(reader, len) {
        Ok(info) => info,
        Err(error) => {
            metadata.error = Some(error.to_string());
            return None;
        }
    };
    metadata.width = info.width;
    metadata.height = info.height;
    metadata.camera_make = info.make.clone();
    metadata.camera_model = info.model.clone();
    if let Some((lat, lon, alt)) = info.location {
        metadata.gps_latitude = Some(lat);
        metadata.gps_longitude = Some(lon);
        metadata.gps_altitude_m = alt;
    }
    // The phone's local creation date, when the container has one, is the capture time as
    // for a still; otherwise the container's creation_time (UTC, whole seconds) is all there is.
    if let Some((local, offset)) = info.local_creation.as_deref().and_then(split_local_time) {
        metadata.captured_at_utc = metadata::local_to_utc(&local, &offset);
        metadata.captured_at = Some(local);
        metadata.captured_at_offset = Some(offset);
    } else if let Some(created) = info.creation_time_unix_s {
        metadata.captured_at_utc = Some(metadata::format_unix_utc(created));
    }
    metadata.warnings.extend(info.warnings.iter().cloned());
    Some(VideoReport {
        codec: info.codec,
        timescale: info.timescale,
        frame_count: info.frame_count,
        duration_s: info.duration_s,
        creation_time: info.creation_time_unix_s.map(metadata::format_unix_utc),
        rotation_deg: info.rotation_deg,
        software: info.software,
        frames_pts_s: options.frames.then_some(info.frames_pts_s),
    })
}

/// Splits a phone's local creation date (`2019-06-11T17:53:13+0300`) into the local time and
/// the `+03:00` offset; anything else is left alone.
fn split_local_time(text: &str) -> Option<(String, String)> {
    let text = text.trim();
    if text.len() < 24 || !text.is_char_boundary(19) {
        return None;
    }
    let (local, offset) = text.split_at(19);
    let offset = offset.replace(':', "");
    let valid = local.as_bytes().get(10) == Some(&b'T')
        && offset.len() == 5
        && matches!(offset.as_bytes()[0], b'+' | b'-')
        && offset[1..].bytes().all(|b| b.is_ascii_digit());
    valid.then(|| {
        (
            local.to_string(),
            format!("{}:{}", &offset[..3], &offset[3..]),
        )
    })
}

/// A file's bytes, hash and metadata, read with a single pass over its content.
#[derive(Debug)]
pub struct ReadFile {
    pub sha256: Sha256,
    pub bytes: u64,
    pub metadata: MediaMetadata,
    /// The content, when it was small enough to hold in memory.
    pub content: Option<Vec<u8>>,
}

/// Opens `path` for reading only if it is a regular file. Opening a FIFO blocks until a
/// writer appears and a character device may never end, so anything else is refused before it
/// is opened.
pub fn open_regular(path: &Path) -> io::Result<File> {
    let kind = fs::metadata(path)?.file_type();
    if !kind.is_file() {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{} is not a regular file", not_regular_kind(kind)),
        ));
    }
    File::open(path)
}

/// [`fs::read`] of a regular file only (see [`open_regular`]).
pub fn read_regular(path: &Path) -> io::Result<Vec<u8>> {
    let mut bytes = Vec::new();
    open_regular(path)?.read_to_end(&mut bytes)?;
    Ok(bytes)
}

/// What a non-regular file is, in the words of a message.
pub fn not_regular_kind(kind: fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if kind.is_dir() {
        "a folder"
    } else if kind.is_fifo() {
        "a named pipe (FIFO)"
    } else if kind.is_socket() {
        "a socket"
    } else if kind.is_char_device() || kind.is_block_device() {
        "a device"
    } else {
        "not a file"
    }
}

/// Reads, hashes and describes one file.
pub fn read_and_describe(path: &Path) -> io::Result<ReadFile> {
    let mut file = open_regular(path)?;
    let len = file.metadata()?.len();
    if len <= IN_MEMORY_LIMIT {
        let mut content = Vec::with_capacity(usize::try_from(len).unwrap_or(0));
        file.read_to_end(&mut content)?;
        let sha256 = Sha256::of_bytes(&content);
        let bytes = content.len() as u64;
        let metadata = metadata::describe(&mut Cursor::new(&content[..]), bytes);
        return Ok(ReadFile {
            sha256,
            bytes,
            metadata,
            content: Some(content),
        });
    }
    let mut hasher = Hasher::new();
    let mut buffer = vec![0u8; 1024 * 1024];
    loop {
        let n = match file.read(&mut buffer) {
            Ok(0) => break,
            Ok(n) => n,
            Err(error) if error.kind() == io::ErrorKind::Interrupted => continue,
            Err(error) => return Err(error),
        };
        hasher.update(&buffer[..n]);
    }
    let (sha256, bytes) = hasher.finish();
    let metadata = metadata::describe(&mut file, bytes);
    Ok(ReadFile {
        sha256,
        bytes,
        metadata,
        content: None,
    })
}

/// Inspects one file; an unreadable file yields a report with `error` set.
pub fn inspect_file(path: &Path, options: InspectOptions) -> InspectReport {
    if path.is_dir() {
        return InspectReport {
            path: path.to_path_buf(),
            sha256: None,
            bytes: None,
            metadata: MediaMetadata {
                error: Some(
                    "is a folder, not a file (inspect --recursive descends into folders)".into(),
                ),
                ..MediaMetadata::default()
            },
            video: None,
        };
    }
    match read_and_describe(path) {
        Ok(mut read) => {
            let video = if read.metadata.is_video() {
                match &read.content {
                    Some(content) => describe_video(
                        &mut Cursor::new(&content[..]),
                        read.bytes,
                        &mut read.metadata,
                        options,
                    ),
                    None => match open_regular(path) {
                        Ok(mut file) => {
                            describe_video(&mut file, read.bytes, &mut read.metadata, options)
                        }
                        Err(error) => {
                            read.metadata.error = Some(format!("cannot read the file: {error}"));
                            None
                        }
                    },
                }
            } else {
                None
            };
            InspectReport {
                path: path.to_path_buf(),
                sha256: Some(read.sha256),
                bytes: Some(read.bytes),
                metadata: read.metadata,
                video,
            }
        }
        Err(error) => InspectReport {
            path: path.to_path_buf(),
            sha256: None,
            bytes: None,
            metadata: MediaMetadata {
                error: Some(format!("cannot read the file: {error}")),
                ..MediaMetadata::default()
            },
            video: None,
        },
    }
}

/// Inspects `paths` on `jobs` threads and hands each report to `emit` in the order of `paths`.
pub fn inspect_files(
    paths: &[PathBuf],
    jobs: usize,
    options: InspectOptions,
    mut emit: impl FnMut(InspectReport),
) {
    let jobs = jobs.clamp(1, paths.len().max(1));
    let next = AtomicUsize::new(0);
    // A bounded channel keeps memory flat however many files are named: workers wait when the
    // printer falls behind.
    let (sender, receiver) = crossbeam_channel::bounded::<(usize, InspectReport)>(jobs * 16);
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            let sender = sender.clone();
            let next = &next;
            scope.spawn(move || {
                loop {
                    let index = next.fetch_add(1, Ordering::Relaxed);
                    let Some(path) = paths.get(index) else { break };
                    if sender.send((index, inspect_file(path, options))).is_err() {
                        break;
                    }
                }
            });
        }
        drop(sender);
        let mut waiting = BTreeMap::new();
        let mut expected = 0;
        for (index, report) in receiver {
            waiting.insert(index, report);
            while let Some(report) = waiting.remove(&expected) {
                emit(report);
                expected += 1;
            }
        }
    });
}
