//! What an export folder holds, as the writers of its documents (`metadata.json`, `README.md`,
//! `baselines.json`) need to know it. Built by the exporter after every file is written, so
//! sizes and hashes are those of the bytes in the folder.

use std::collections::BTreeMap;

pub use curator_schema::Dataset;
use curator_schema::{BenchmarkId, Rendition, Sha256, ViewRendition};
use serde::Serialize;

/// The type of a CSV column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ColumnType {
    Text,
    Integer,
    Float,
    Boolean,
}

/// One column of the split tables (every table of an export has the same columns).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Column {
    pub name: &'static str,
    pub data_type: ColumnType,
    pub description: &'static str,
}

/// A file of the export, path relative to the export folder with `/` separators.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ExportFile {
    pub path: String,
    pub sha256: Sha256,
    pub bytes: u64,
    /// IANA media type: `image/jpeg`, `image/png`, `video/mp4`, `video/quicktime`, `text/csv`.
    pub media_type: String,
}

/// One split table, `splits/<fold>/<role>.csv`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct SplitTable {
    /// `C3-P04` (RSM), `ST-SG` (SHORT), ...
    pub fold: String,
    /// `query`, `database` (RSM); `train`, `validation`, `test` (SHORT).
    pub role: String,
    pub file: ExportFile,
    /// Data rows (the header not counted).
    pub rows: usize,
}

/// The size of an export's pictures (SPEC §7, "Renditions"): RSM frames, SHORT model views.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ExportRendition {
    /// As asked: `208x117`, `1024x576`, `native` (RSM frames); `986x653`, `original` (SHORT
    /// model views).
    pub asked: String,
    /// The sizes of the pictures it holds: one, or for `native` each journey video's own.
    pub sizes: Vec<Rendition>,
}

impl ExportRendition {
    /// What an export holds when no rendition is asked for: RSM frames at the stored 208×117,
    /// SHORT model views at 986×653.
    pub fn default_for(dataset: Dataset) -> Self {
        match dataset {
            Dataset::Rsm => Self::of_size(Rendition::new(208, 117)),
            Dataset::Short => Self::of_views(ViewRendition::Published),
        }
    }

    /// Pictures of one size, asked for by that size.
    pub fn of_size(size: Rendition) -> Self {
        Self {
            asked: size.to_string(),
            sizes: vec![size],
        }
    }

    /// SHORT model views as `--views` asks for them.
    pub fn of_views(views: ViewRendition) -> Self {
        Self {
            asked: views.to_string(),
            sizes: vec![views.size()],
        }
    }

    /// The one size of every picture, if they share one.
    pub fn single(&self) -> Option<Rendition> {
        match self.sizes[..] {
            [size] => Some(size),
            _ => None,
        }
    }
}

impl std::fmt::Display for ExportRendition {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let sizes: Vec<String> = self.sizes.iter().map(ToString::to_string).collect();
        if self.sizes.len() == 1 && sizes[0] == self.asked {
            f.write_str(&self.asked)
        } else {
            write!(f, "{} ({})", self.asked, sizes.join(", "))
        }
    }
}

/// Everything the documents of an export say about it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExportDescription {
    pub dataset: Dataset,
    /// `rsm-1.0.0`.
    pub release: String,
    /// `1.0.0`.
    pub version: String,
    /// The parent release's name, if any.
    pub parent: Option<String>,
    /// When the release was created, RFC 3339 UTC (`2026-12-12T08:00:00Z`): the only date an
    /// export carries, so the same release exports the same bytes on any day.
    pub release_date: String,
    /// SHA-256 of the release manifest (the release's identity).
    pub manifest_sha256: Sha256,
    /// The curator version that created the release.
    pub tool_version: String,
    /// The maintainers' release notes.
    pub notes: String,
    /// Licence text or SPDX identifier given at release time, if any.
    pub license: Option<String>,
    /// How to cite, as given at release time, if any.
    pub citation: Option<String>,
    /// Benchmark name, `rsm-loo`, `short30-st-sg`, ...
    pub benchmark: BenchmarkId,
    /// One paragraph: what the benchmark's splits are and the protocol they follow.
    pub protocol: String,
    /// The columns every split table has.
    pub columns: Vec<Column>,
    pub tables: Vec<SplitTable>,
    /// Every file under `files/`, in path order.
    pub files: Vec<ExportFile>,
    /// Counts for the card: `corridor C3` → frames, `group ST-SG` → queries, `products`,
    /// `volunteers`, `journeys`, ...
    pub counts: BTreeMap<String, u64>,
    /// The consent form versions the released contributions were given under.
    pub consent_forms: Vec<String>,
    /// The size of its pictures.
    pub rendition: ExportRendition,
}
