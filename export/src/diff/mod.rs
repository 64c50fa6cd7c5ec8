//! `curator release diff`: what changed between two releases of one dataset, read from their
//! manifests alone.
//!
//! Records are matched by record id (journeys, frames, views, query files, video frames), so a
//! record that keeps its id but not its content is *changed*, not removed and added. From the
//! record changes follow the ground-truth changes (frames whose position moved, relabelled
//! queries and views), the count tables, and which benchmark folds can no longer be compared
//! between the two releases. Everything is kept in id order so the same two manifests always
//! give the same report.

use std::collections::btree_map::Entry;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;

use curator_schema::{BenchmarkId, Elevation, FirstRelease, QueryGroup};
use serde::Serialize;

use crate::benchmarks;
use crate::description::Dataset;
use crate::manifest::{
    Manifest, ReleasedFrame, ReleasedJourney, ReleasedProduct, ReleasedQuery, ReleasedVideoFrame,
    ReleasedView, parse_version,
};
use matcher::*;
use notes::*;
pub use render::render_text;
use rsm::*;
use short::*;

/// Longest list of record ids kept per kind and list (added, removed, changed); the counts
/// are always complete.
pub const LIST_CAP: usize = 1000;

/// A position differing by less than this is the same position.
pub const POSITION_TOLERANCE_M: f64 = 1e-6;

/// Presentation times differing by less than this are the same time.
const PTS_TOLERANCE_S: f64 = 1e-9;

/// Offsets, drifts and scales differing by less than this are the same.
const PARAMETER_TOLERANCE: f64 = 1e-9;

/// Model views of a covered product: 3 elevations × 12 rotations.
const GRID_CELLS: usize = 36;

/// Journeys listed in the text report's ground-truth table.
const TEXT_TOP_JOURNEYS: usize = 10;

/// Record ids listed per list in the text report.
const TEXT_IDS: usize = 10;

/// Why two manifests cannot be diffed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DiffError {
    #[error(
        "{from} is {} release and {to} {} one: diff compares releases of one dataset",
        with_article(*from_dataset),
        with_article(*to_dataset)
    )]
    DifferentDatasets {
        from: String,
        from_dataset: Dataset,
        to: String,
        to_dataset: Dataset,
    },
}

/// `an RSM`, `a SHORT`.
fn with_article(dataset: Dataset) -> String {
    match dataset {
        Dataset::Rsm => format!("an {}", dataset.title()),
        Dataset::Short => format!("a {}", dataset.title()),
    }
}

/// What changed from release `from` (older, left) to release `to` (newer, right).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReleaseDiff {
    pub from: String,
    pub to: String,
    pub dataset: Dataset,
    /// Per record kind: `journeys`, `frames` (RSM); `products`, `views`, `queries`,
    /// `video_frames` (SHORT).
    pub records: BTreeMap<String, RecordChanges>,
    pub ground_truth: GroundTruthChanges,
    /// Count rows in report order: totals, then per corridor and device (RSM) or per product
    /// release and query group (SHORT).
    pub counts: Vec<CountRow>,
    pub benchmarks: BenchmarkChanges,
    /// Records of `from` (journeys and query files) left out of `to` because their
    /// volunteers withdrew their consent, in id order. They count as removed too.
    pub withdrawn: Vec<String>,
    pub notes: Vec<String>,
}

/// Records of one kind, matched by record id.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct RecordChanges {
    pub added: u64,
    pub removed: u64,
    /// Same record id, different content or labels.
    pub changed: u64,
    pub unchanged: u64,
    /// Per field, how many changed records differ in it (a record may count under several).
    pub changed_fields: BTreeMap<String, u64>,
    /// At most [`LIST_CAP`] ids each, in id order.
    pub added_ids: Vec<String>,
    pub removed_ids: Vec<String>,
    pub changed_ids: Vec<String>,
    /// Whether an id list stops at [`LIST_CAP`] before its count.
    pub truncated: bool,
}

/// Ground truth that changed: positions (RSM) and labels (SHORT).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct GroundTruthChanges {
    /// RSM: journeys in both releases with a frame that moved, gained or lost its position,
    /// largest change first.
    pub journeys: Vec<JourneyMoves>,
    /// RSM: the largest position change of any frame.
    pub largest_change: Option<LargestChange>,
    /// RSM: corridors whose surveyed length changed, appeared or disappeared.
    pub corridor_lengths: Vec<CorridorLengthChange>,
    /// SHORT: relabelled records, in record id then field order.
    pub label_changes: Vec<LabelChange>,
}

/// How the positions of one journey's frames changed. Distances are rounded to the
/// micrometre.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JourneyMoves {
    /// `C3-P04`.
    pub journey: String,
    /// Frames in both releases with a position in both, differing by more than
    /// [`POSITION_TOLERANCE_M`].
    pub frames_moved: u64,
    /// Frames without a position in `from` and with one in `to`.
    pub frames_gained_position: u64,
    /// Frames with a position in `from` and without one in `to`.
    pub frames_lost_position: u64,
    /// The largest |Δposition|, 0 when no frame moved.
    pub max_change_m: f64,
    /// The first frame index where `max_change_m` is reached.
    pub max_change_frame: Option<usize>,
    /// Mean |Δposition| over the moved frames, 0 when none moved.
    pub mean_change_m: f64,
    pub offset_s: Change<f64>,
    pub offset_source: Change<String>,
    pub scale: Change<f64>,
}

/// A value in the older and the newer release.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Change<T> {
    pub from: T,
    pub to: T,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LargestChange {
    pub journey: String,
    pub frame: usize,
    pub change_m: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CorridorLengthChange {
    pub corridor: String,
    pub from_m: Option<f64>,
    pub to_m: Option<f64>,
}

/// One relabelled field of a SHORT record: a query's `product_id` or `group`, a view's
/// `product_id` or `cell` (`e2_r03`), a product's `first_release`.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Serialize)]
pub struct LabelChange {
    pub record_id: String,
    pub field: String,
    pub from: String,
    pub to: String,
}

/// One count in both releases.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct CountRow {
    /// `corridor C3 frames`, `group VF-SG images`, `SHORT-30 covered products`, ...
    pub key: String,
    pub a: u64,
    pub b: u64,
    /// `b - a`.
    pub delta: i64,
}

#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct BenchmarkChanges {
    /// Benchmarks with at least one fold whose results cannot be compared across the releases.
    pub not_comparable: Vec<AffectedBenchmark>,
    /// Benchmarks whose every fold has the same inputs and ground truth in both releases.
    pub comparable: Vec<String>,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct AffectedBenchmark {
    /// `rsm-loo`, `short30-st-sg`, ...
    pub benchmark: String,
    /// The affected folds in name order; empty means every fold.
    pub folds: Vec<String>,
    /// RSM: per corridor, how many of its folds (in either release) are affected.
    pub fold_groups: Vec<FoldGroup>,
    pub reasons: Vec<String>,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct FoldGroup {
    /// The corridor: `C3`.
    pub group: String,
    pub affected: usize,
    pub total: usize,
}

/// Compares release `a` (older) with release `b` (newer) of the same dataset.
pub fn diff(a: &Manifest, b: &Manifest) -> Result<ReleaseDiff, DiffError> {
    if a.dataset != b.dataset {
        return Err(DiffError::DifferentDatasets {
            from: a.name.clone(),
            from_dataset: a.dataset,
            to: b.name.clone(),
            to_dataset: b.dataset,
        });
    }
    let mut diff = ReleaseDiff {
        from: a.name.clone(),
        to: b.name.clone(),
        dataset: a.dataset,
        records: BTreeMap::new(),
        ground_truth: GroundTruthChanges::default(),
        counts: Vec::new(),
        benchmarks: BenchmarkChanges::default(),
        withdrawn: withdrawn_between(a, b),
        notes: lineage_notes(a, b),
    };
    match a.dataset {
        Dataset::Rsm => diff_rsm(a, b, &mut diff),
        Dataset::Short => diff_short(a, b, &mut diff),
    }
    diff.notes.extend(settings_notes(a, b));
    Ok(diff)
}

/// The records of `a` missing from `b` whose volunteers `b` names as withdrawn.
fn withdrawn_between(a: &Manifest, b: &Manifest) -> Vec<String> {
    let volunteers: BTreeSet<String> = b.withdrawn.iter().cloned().collect();
    let kept: BTreeSet<String> = b.records_of(&volunteers).into_iter().collect();
    let mut ids: Vec<String> = a
        .records_of(&volunteers)
        .into_iter()
        .filter(|id| !kept.contains(id))
        .collect();
    ids.sort();
    ids
}

mod matcher;
mod notes;
mod render;
mod rsm;
mod short;
#[cfg(test)]
mod tests;
