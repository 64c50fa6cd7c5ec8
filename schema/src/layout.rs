//! The folders of a store that hold files beside the database and the blobs: the uploads that
//! have not become blobs yet (`uploads/`), the export tars built for download
//! (`exports-cache/`), the previews of stored pictures for the pages (`thumbnails/`) and the
//! RSM frames decoded again from a stored video at another size (`renditions/`). The blob folder and its staging folder are [`crate::BlobStore`]'s.
//!
//! Only the names and the path builders live here; what goes into each folder is decided by
//! the code that writes it.

use std::path::{Path, PathBuf};

/// Resumable uploads, one folder per upload.
pub const UPLOADS_DIR: &str = "uploads";

/// Export tars kept for the next download (releases never change).
pub const EXPORTS_CACHE_DIR: &str = "exports-cache";

/// Small previews of stored pictures, made once per blob (blobs never change).
pub const THUMBNAILS_DIR: &str = "thumbnails";

/// RSM frames at renditions other than the stored 208×117, decoded once per video blob and
/// size: `renditions/<video sha256>/<WxH>/` holds `frames.json` (every frame's index,
/// presentation time and SHA-256) and the frames `000000.jpg`…; a folder under its name is
/// always complete (built in `renditions/.partial-…`, synced, renamed into place).
pub const RENDITIONS_DIR: &str = "renditions";

/// The name of a rendition folder's index.
pub const RENDITION_INDEX: &str = "frames.json";

/// The prefix of a rendition folder still being built (a leftover when its run was killed).
pub const RENDITION_PARTIAL_PREFIX: &str = ".partial-";

/// The renditions folder of the store at `root`.
pub fn renditions_dir(root: &Path) -> PathBuf {
    root.join(RENDITIONS_DIR)
}

/// The folder of the frames of video `video_sha256` (hex) at `size` (`1024x576`).
pub fn rendition_dir(root: &Path, video_sha256: &str, size: &str) -> PathBuf {
    renditions_dir(root).join(video_sha256).join(size)
}

/// The uploads folder of the store at `root`.
pub fn uploads_dir(root: &Path) -> PathBuf {
    root.join(UPLOADS_DIR)
}

/// The folder of the upload `id` inside the uploads folder `uploads`.
pub fn upload_dir(uploads: &Path, id: &str) -> PathBuf {
    uploads.join(id)
}

/// The bytes of the upload `id` received so far.
pub fn upload_data(uploads: &Path, id: &str) -> PathBuf {
    upload_dir(uploads, id).join("data")
}

/// What is known of the upload `id`, written once at its creation.
pub fn upload_info(uploads: &Path, id: &str) -> PathBuf {
    upload_dir(uploads, id).join("info.json")
}

/// The mark of a complete upload `id`: its content's SHA-256.
pub fn upload_sha256(uploads: &Path, id: &str) -> PathBuf {
    upload_dir(uploads, id).join("sha256")
}

/// The export tars of the store at `root`.
pub fn exports_cache_dir(root: &Path) -> PathBuf {
    root.join(EXPORTS_CACHE_DIR)
}

/// The tar of the export folder `folder` (`<release>-<benchmark>`) in the cache at `root`.
pub fn export_tar(root: &Path, folder: &str) -> PathBuf {
    exports_cache_dir(root).join(format!("{folder}.tar"))
}

/// The preview named `name` (a content hash, or two joined, and a version) in the store at
/// `root`, in a subfolder per its first two characters.
pub fn thumbnail(root: &Path, name: &str) -> PathBuf {
    let shard = name.get(..2).unwrap_or("00");
    root.join(THUMBNAILS_DIR)
        .join(shard)
        .join(format!("{name}.jpg"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_inside_the_store() {
        let root = Path::new("/store");
        let uploads = uploads_dir(root);
        assert_eq!(uploads, Path::new("/store/uploads"));
        assert_eq!(
            upload_data(&uploads, "ab"),
            Path::new("/store/uploads/ab/data")
        );
        assert_eq!(
            upload_info(&uploads, "ab"),
            Path::new("/store/uploads/ab/info.json")
        );
        assert_eq!(
            upload_sha256(&uploads, "ab"),
            Path::new("/store/uploads/ab/sha256")
        );
        assert_eq!(
            export_tar(root, "rsm-1.0.0-rsm-cross-device"),
            Path::new("/store/exports-cache/rsm-1.0.0-rsm-cross-device.tar")
        );
        assert_eq!(
            rendition_dir(root, "ab12", "1024x576"),
            Path::new("/store/renditions/ab12/1024x576")
        );
    }
}
