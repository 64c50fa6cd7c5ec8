//! RSM frames at a rendition other than the stored 208×117, decoded again from a journey's
//! stored video with the same machinery as at ingest ([`crate::video::extract_frames`]: every
//! frame once, named by its exact timestamp), and kept in the store so that the next export
//! at that size decodes nothing.
//!
//! The cache is keyed by content: `renditions/<video sha256>/<WxH>/` holds the frames
//! `000000.jpg`… and `frames.json`, which lists each frame's index, presentation time and
//! SHA-256. A video blob never changes, so neither do its renditions. A folder under its name
//! is complete: it is built in `renditions/.partial-<pid>-…`, synced, and renamed into place;
//! the half-built folder of a killed run is removed by the next run (or `curator check
//! --repair`). Readers check every frame against the index's SHA-256 as they read it.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use curator_schema::{BlobStore, Rendition, Sha256, layout};
use serde::{Deserialize, Serialize};

use crate::inspect::open_regular;
use crate::video::{self, VideoError};

/// The `format` of `frames.json`.
const INDEX_FORMAT: &str = "curator-rendition/1";

/// Why the frames of a video at a rendition could not be had.
#[derive(Debug, thiserror::Error)]
pub enum RenditionError {
    #[error("the stored video {video} is missing from the blob folder ({path}): run curator check")]
    MissingVideo { video: Sha256, path: PathBuf },
    #[error("the stored video {video}: {source}")]
    Video { video: Sha256, source: VideoError },
    #[error("the stored video {video} does not say its frame size")]
    UnknownSize { video: Sha256 },
    #[error("{path}: {message}")]
    Cache { path: PathBuf, message: String },
    #[error("{action} {path}: {source}")]
    Io {
        action: &'static str,
        path: PathBuf,
        source: io::Error,
    },
}

fn io_error(action: &'static str, path: &Path) -> impl FnOnce(io::Error) -> RenditionError {
    let path = path.to_path_buf();
    move |source| RenditionError::Io {
        action,
        path,
        source,
    }
}

/// One frame of a rendition, as `frames.json` lists it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RenditionFrame {
    /// Index in presentation order, as the stored 208×117 frames are numbered.
    pub index: usize,
    /// Presentation time, seconds, from the container's sample tables.
    pub pts_s: f64,
    pub sha256: Sha256,
    pub bytes: u64,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Index {
    format: String,
    video_sha256: Sha256,
    size: String,
    frames: Vec<RenditionFrame>,
}

/// The frames of one video at one size, in the store's cache.
#[derive(Debug, Clone)]
pub struct Rendered {
    pub size: Rendition,
    pub dir: PathBuf,
    /// In index order, 0, 1, 2, …
    pub frames: Vec<RenditionFrame>,
    /// Whether this call decoded the video (`false`: the cache had them).
    pub decoded: bool,
}

impl Rendered {
    /// The file of frame `index`.
    pub fn frame_path(&self, index: usize) -> PathBuf {
        self.dir.join(frame_name(index))
    }
}

fn frame_name(index: usize) -> String {
    format!("{index:06}.jpg")
}

/// The coded size of the stored video `video`: what `native` means for its journey.
pub fn video_size(blobs: &BlobStore, video: &Sha256) -> Result<Rendition, RenditionError> {
    let path = stored_video(blobs, video)?;
    let info = video::read_video_path(&path).map_err(|source| RenditionError::Video {
        video: *video,
        source,
    })?;
    match (info.width, info.height) {
        (Some(w), Some(h)) if w > 0 && h > 0 => Ok(Rendition::new(w, h)),
        _ => Err(RenditionError::UnknownSize { video: *video }),
    }
}

fn stored_video(blobs: &BlobStore, video: &Sha256) -> Result<PathBuf, RenditionError> {
    let path = blobs.path_for(video);
    if path.is_file() {
        Ok(path)
    } else {
        Err(RenditionError::MissingVideo {
            video: *video,
            path,
        })
    }
}

/// The cached frames of `video` at `size` in the store at `root`, if they were made before.
pub fn cached(
    root: &Path,
    video: &Sha256,
    size: Rendition,
) -> Result<Option<Rendered>, RenditionError> {
    let dir = layout::rendition_dir(root, &video.to_string(), &size.to_string());
    let index_path = dir.join(layout::RENDITION_INDEX);
    let text = match fs::read(&index_path) {
        Ok(text) => text,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(io_error("reading", &index_path)(e)),
    };
    let frames = read_index(&index_path, &text, video, size)?;
    Ok(Some(Rendered {
        size,
        dir,
        frames,
        decoded: false,
    }))
}

/// Reads `frames.json` and checks that it is the index of `video` at `size`, frames numbered
/// from 0 without a gap.
pub fn read_index(
    path: &Path,
    text: &[u8],
    video: &Sha256,
    size: Rendition,
) -> Result<Vec<RenditionFrame>, RenditionError> {
    let bad = |message: String| RenditionError::Cache {
        path: path.to_path_buf(),
        message,
    };
    let index: Index =
        serde_json::from_slice(text).map_err(|e| bad(format!("not a rendition index: {e}")))?;
    if index.format != INDEX_FORMAT {
        return Err(bad(format!(
            "expected format {INDEX_FORMAT:?}, found {:?}",
            index.format
        )));
    }
    if index.video_sha256 != *video || index.size != size.to_string() {
        return Err(bad(format!(
            "expected the frames of {video} at {size}, found those of {} at {}",
            index.video_sha256, index.size
        )));
    }
    if let Some((i, frame)) = index
        .frames
        .iter()
        .enumerate()
        .find(|(i, frame)| frame.index != *i)
    {
        return Err(bad(format!(
            "entry {i}: expected frame {i}, found {}",
            frame.index
        )));
    }
    Ok(index.frames)
}

/// The frames of the stored video `video` at `size`: from the cache, or decoded now (every
/// frame, in presentation order, each matched to its timestamp) and kept in the cache.
pub fn render(
    root: &Path,
    blobs: &BlobStore,
    video: &Sha256,
    size: Rendition,
) -> Result<Rendered, RenditionError> {
    if let Some(found) = cached(root, video, size)? {
        return Ok(found);
    }
    let source = stored_video(blobs, video)?;
    let renditions = layout::renditions_dir(root);
    fs::create_dir_all(&renditions).map_err(io_error("creating", &renditions))?;
    remove_stale_partials(&renditions);
    let building = tempfile::Builder::new()
        .prefix(&format!(
            "{}{}-",
            layout::RENDITION_PARTIAL_PREFIX,
            std::process::id()
        ))
        .tempdir_in(&renditions)
        .map_err(io_error("creating a folder in", &renditions))?;
    tracing::info!(%video, %size, "decoding the frames of a stored video");
    let extracted = video::extract_frames(&source, building.path(), size.width_px, size.height_px)
        .map_err(|source| RenditionError::Video {
            video: *video,
            source,
        })?;
    let mut frames = Vec::with_capacity(extracted.len());
    for frame in &extracted {
        let file = open_regular(&frame.path).map_err(io_error("reading", &frame.path))?;
        let (sha256, bytes) = Sha256::of_reader(file).map_err(io_error("reading", &frame.path))?;
        frames.push(RenditionFrame {
            index: frame.index,
            pts_s: frame.pts_s,
            sha256,
            bytes,
        });
    }
    let index = Index {
        format: INDEX_FORMAT.into(),
        video_sha256: *video,
        size: size.to_string(),
        frames,
    };
    let mut text = serde_json::to_vec_pretty(&index).expect("the index serialises");
    text.push(b'\n');
    let index_path = building.path().join(layout::RENDITION_INDEX);
    fs::write(&index_path, &text).map_err(io_error("writing", &index_path))?;
    let written = extracted
        .iter()
        .map(|f| f.path.as_path())
        .chain(std::iter::once(index_path.as_path()));
    curator_schema::durable::sync_filesystem(building.path(), written)
        .map_err(io_error("syncing", building.path()))?;

    let dir = layout::rendition_dir(root, &video.to_string(), &size.to_string());
    let parent = dir.parent().expect("a rendition folder has a parent");
    fs::create_dir_all(parent).map_err(io_error("creating", parent))?;
    match curator_schema::durable::rename_into_place(building.path(), &dir) {
        Ok(()) => {}
        // Another export made the same frames meanwhile: theirs are as good as ours.
        Err(_) if dir.join(layout::RENDITION_INDEX).is_file() => {
            if let Some(found) = cached(root, video, size)? {
                return Ok(found);
            }
        }
        Err(e) => return Err(io_error("moving into place", &dir)(e)),
    }
    curator_schema::durable::sync_folder(&renditions).map_err(io_error("syncing", &renditions))?;
    Ok(Rendered {
        size,
        dir,
        frames: index.frames,
        decoded: true,
    })
}

/// Removes the half-built rendition folders in `renditions` whose process is gone.
fn remove_stale_partials(renditions: &Path) {
    for path in stale_partials(renditions) {
        if let Err(error) = fs::remove_dir_all(&path) {
            tracing::warn!(folder = %path.display(), %error, "cannot remove a half-built rendition");
        }
    }
}

/// The half-built rendition folders in `renditions` whose process is gone (a killed run's).
pub fn stale_partials(renditions: &Path) -> Vec<PathBuf> {
    let Ok(entries) = fs::read_dir(renditions) else {
        return Vec::new();
    };
    let mut stale = Vec::new();
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(rest) = name
            .to_str()
            .and_then(|n| n.strip_prefix(layout::RENDITION_PARTIAL_PREFIX))
        else {
            continue;
        };
        let Some(pid) = rest.split('-').next().and_then(|p| p.parse::<u32>().ok()) else {
            continue;
        };
        if !Path::new(&format!("/proc/{pid}")).exists() {
            stale.push(entry.path());
        }
    }
    stale.sort();
    stale
}

/// A complete rendition folder of the store: the frames of `video` at `size`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StoredRendition {
    pub video: Sha256,
    pub size: Rendition,
    pub dir: PathBuf,
}

/// Every rendition folder of the store at `root`, in path order, for `curator check`: each
/// one named by a video hash and a size, or (`Err`) a path that is neither.
pub fn stored_renditions(root: &Path) -> io::Result<Vec<Result<StoredRendition, PathBuf>>> {
    let renditions = layout::renditions_dir(root);
    let mut out = Vec::new();
    let entries = match fs::read_dir(&renditions) {
        Ok(entries) => entries,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(out),
        Err(e) => return Err(e),
    };
    for entry in entries {
        let entry = entry?;
        let name = entry.file_name();
        let name = name.to_string_lossy();
        if name.starts_with(layout::RENDITION_PARTIAL_PREFIX) {
            continue;
        }
        let video = match name.parse::<Sha256>() {
            Ok(video) if entry.path().is_dir() => video,
            _ => {
                out.push(Err(entry.path()));
                continue;
            }
        };
        for sized in fs::read_dir(entry.path())? {
            let sized = sized?;
            match sized.file_name().to_string_lossy().parse::<Rendition>() {
                Ok(size) if sized.path().is_dir() => out.push(Ok(StoredRendition {
                    video,
                    size,
                    dir: sized.path(),
                })),
                _ => out.push(Err(sized.path())),
            }
        }
    }
    out.sort_by(|a, b| {
        let path = |r: &Result<StoredRendition, PathBuf>| match r {
            Ok(stored) => stored.dir.clone(),
            Err(path) => path.clone(),
        };
        path(a).cmp(&path(b))
    });
    Ok(out)
}

/// Checks a complete rendition folder: its index reads, and (with `hash`) every frame hashes
/// to the index's SHA-256. Returns what is wrong, if anything.
pub fn check_rendition(dir: &Path, video: &Sha256, size: Rendition, hash: bool) -> Option<String> {
    let index_path = dir.join(layout::RENDITION_INDEX);
    let text = match fs::read(&index_path) {
        Ok(text) => text,
        Err(e) => return Some(format!("{}: cannot read: {e}", index_path.display())),
    };
    let frames = match read_index(&index_path, &text, video, size) {
        Ok(frames) => frames,
        Err(e) => return Some(e.to_string()),
    };
    for frame in &frames {
        let path = dir.join(frame_name(frame.index));
        if !path.is_file() {
            return Some(format!("{}: missing", path.display()));
        }
        if hash {
            let found = fs::File::open(&path).and_then(Sha256::of_reader);
            match found {
                Ok((sha, _)) if sha == frame.sha256 => {}
                Ok((sha, _)) => {
                    return Some(format!(
                        "{}: expected SHA-256 {}, found {sha}",
                        path.display(),
                        frame.sha256
                    ));
                }
                Err(e) => return Some(format!("{}: cannot read: {e}", path.display())),
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn index(video: Sha256, size: &str, indices: &[usize]) -> Vec<u8> {
        serde_json::to_vec(&Index {
            format: INDEX_FORMAT.into(),
            video_sha256: video,
            size: size.into(),
            frames: indices
                .iter()
                .map(|&index| RenditionFrame {
                    index,
                    pts_s: index as f64 / 30.0,
                    sha256: Sha256::of_bytes(&[index as u8]),
                    bytes: 1,
                })
                .collect(),
        })
        .unwrap()
    }

    #[test]
    fn an_index_is_of_its_video_and_size_with_every_frame() {
        let video = Sha256::of_bytes(b"video");
        let other = Sha256::of_bytes(b"other");
        let size = Rendition::new(1024, 576);
        let path = Path::new("frames.json");
        let read = |text: &[u8]| read_index(path, text, &video, size).map_err(|e| e.to_string());
        assert_eq!(
            read(&index(video, "1024x576", &[0, 1, 2])).unwrap().len(),
            3
        );
        assert!(
            read(&index(other, "1024x576", &[0]))
                .unwrap_err()
                .contains("expected the frames of")
        );
        assert!(read(&index(video, "640x360", &[0])).is_err());
        assert_eq!(
            read(&index(video, "1024x576", &[0, 2])).unwrap_err(),
            "frames.json: entry 1: expected frame 1, found 2"
        );
        assert!(read(b"{}").unwrap_err().contains("not a rendition index"));
    }

    #[test]
    fn a_cached_rendition_is_read_and_checked_against_its_hashes() {
        let root = tempfile::tempdir().unwrap();
        let video = Sha256::of_bytes(b"video");
        let size = Rendition::new(416, 234);
        assert!(cached(root.path(), &video, size).unwrap().is_none());
        let dir = layout::rendition_dir(root.path(), &video.to_string(), &size.to_string());
        fs::create_dir_all(&dir).unwrap();
        for i in 0..2u8 {
            fs::write(dir.join(frame_name(usize::from(i))), [i]).unwrap();
        }
        fs::write(
            dir.join(layout::RENDITION_INDEX),
            index(video, "416x234", &[0, 1]),
        )
        .unwrap();
        let found = cached(root.path(), &video, size).unwrap().unwrap();
        assert!(!found.decoded);
        assert_eq!(found.frame_path(1), dir.join("000001.jpg"));
        assert_eq!(check_rendition(&dir, &video, size, true), None);
        fs::write(dir.join("000001.jpg"), [9]).unwrap();
        assert!(check_rendition(&dir, &video, size, false).is_none());
        let problem = check_rendition(&dir, &video, size, true).unwrap();
        assert!(
            problem.contains("000001.jpg: expected SHA-256"),
            "{problem}"
        );
        let listed = stored_renditions(root.path()).unwrap();
        assert_eq!(listed.len(), 1);
        assert_eq!(listed[0].as_ref().unwrap().size, size);
        // A killed run's half-built folder is a leftover; a live one is not.
        let renditions = layout::renditions_dir(root.path());
        let gone = renditions.join(".partial-4000000000-x");
        let live = renditions.join(format!(".partial-{}-y", std::process::id()));
        fs::create_dir_all(&gone).unwrap();
        fs::create_dir_all(&live).unwrap();
        assert_eq!(stale_partials(&renditions), vec![gone]);
        assert_eq!(stored_renditions(root.path()).unwrap().len(), 1);
    }
}
