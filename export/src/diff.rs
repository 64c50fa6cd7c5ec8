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

use serde::Serialize;

use crate::description::Dataset;
use crate::manifest::{
    Manifest, ReleasedFrame, ReleasedJourney, ReleasedProduct, ReleasedQuery, ReleasedVideoFrame,
    ReleasedView, parse_version,
};

/// Longest list of record ids kept per kind and list (added, removed, changed); the counts
/// are always complete.
pub const LIST_CAP: usize = 1000;

/// A position differing by less than this is the same position.
pub const POSITION_TOLERANCE_M: f64 = 1e-6;

/// Presentation times differing by less than this are the same time.
const PTS_TOLERANCE_S: f64 = 1e-9;

/// Offsets, drifts and scales differing by less than this are the same.
const PARAMETER_TOLERANCE: f64 = 1e-9;

/// The SHORT query groups in the order SPEC §2 lists them.
const SHORT_GROUPS: [&str; 4] = ["ST-SG", "VF-SG", "ST-BF", "VF-BF"];

/// The SHORT product releases in publication order.
const SHORT_RELEASES: [&str; 2] = ["SHORT-30", "SHORT-100"];

/// Camera elevations of the model-view grid (cm), e1 to e3.
const ELEVATIONS_CM: [u16; 3] = [17, 47, 68];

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
        notes: lineage_notes(a, b),
    };
    match a.dataset {
        Dataset::Rsm => diff_rsm(a, b, &mut diff),
        Dataset::Short => diff_short(a, b, &mut diff),
    }
    diff.notes.extend(settings_notes(a, b));
    Ok(diff)
}

// ---------------------------------------------------------------------------------------------
// Shared helpers

/// Builds a [`RecordChanges`] while records are compared in id order.
struct Tally {
    changes: RecordChanges,
    cap: usize,
}

impl Tally {
    fn new(cap: usize) -> Self {
        Self {
            changes: RecordChanges::default(),
            cap,
        }
    }

    fn added(&mut self, id: impl FnOnce() -> String) {
        self.changes.added += 1;
        push_capped(
            &mut self.changes.added_ids,
            id,
            self.cap,
            &mut self.changes.truncated,
        );
    }

    fn removed(&mut self, id: impl FnOnce() -> String) {
        self.changes.removed += 1;
        push_capped(
            &mut self.changes.removed_ids,
            id,
            self.cap,
            &mut self.changes.truncated,
        );
    }

    /// Records a record present in both releases; `fields` are those that differ.
    fn compared(&mut self, fields: &[&str], id: impl FnOnce() -> String) {
        if fields.is_empty() {
            self.changes.unchanged += 1;
            return;
        }
        self.changes.changed += 1;
        for field in fields {
            *self
                .changes
                .changed_fields
                .entry((*field).to_owned())
                .or_default() += 1;
        }
        push_capped(
            &mut self.changes.changed_ids,
            id,
            self.cap,
            &mut self.changes.truncated,
        );
    }

    fn finish(self) -> RecordChanges {
        self.changes
    }
}

/// Ids are built only when kept, so 90,000 unchanged frames cost no strings.
fn push_capped(
    list: &mut Vec<String>,
    id: impl FnOnce() -> String,
    cap: usize,
    truncated: &mut bool,
) {
    if list.len() < cap {
        list.push(id());
    } else {
        *truncated = true;
    }
}

fn differs(a: f64, b: f64, tolerance: f64) -> bool {
    (a - b).abs() > tolerance
}

fn option_differs(a: Option<f64>, b: Option<f64>, tolerance: f64) -> bool {
    match (a, b) {
        (Some(a), Some(b)) => differs(a, b, tolerance),
        (None, None) => false,
        _ => true,
    }
}

fn micrometres(metres: f64) -> f64 {
    (metres * 1e6).round() / 1e6
}

/// Records by id, the first of each id kept; a repeated id is noted, since a manifest should
/// never hold one.
fn by_id<'m, T>(
    items: &'m [T],
    id: fn(&T) -> &str,
    release: &str,
    kind: &str,
    notes: &mut Vec<String>,
) -> BTreeMap<&'m str, &'m T> {
    let mut map = BTreeMap::new();
    let mut repeated = BTreeSet::new();
    for item in items {
        match map.entry(id(item)) {
            Entry::Vacant(entry) => {
                entry.insert(item);
            }
            Entry::Occupied(_) => {
                repeated.insert(id(item));
            }
        }
    }
    if let Some(first) = repeated.first() {
        notes.push(format!(
            "{release} holds {} {kind} ids more than once (first: {first}); the first record of \
             each is compared",
            repeated.len()
        ));
    }
    map
}

/// Every key of either map with the record on each side, in key order.
fn pair_up<'m, K: Ord + Copy, T>(
    a: &BTreeMap<K, &'m T>,
    b: &BTreeMap<K, &'m T>,
) -> Vec<(K, Option<&'m T>, Option<&'m T>)> {
    let keys: BTreeSet<K> = a.keys().chain(b.keys()).copied().collect();
    keys.into_iter()
        .map(|key| (key, a.get(&key).copied(), b.get(&key).copied()))
        .collect()
}

/// Sorts count rows by their hidden order key and turns them into rows of both releases.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
struct CountKey {
    section: u8,
    rank: u8,
    subject: String,
    measure: u8,
    label: String,
}

impl CountKey {
    fn new(section: u8, rank: u8, subject: &str, measure: u8, label: String) -> Self {
        Self {
            section,
            rank,
            subject: subject.to_owned(),
            measure,
            label,
        }
    }
}

type Counts = BTreeMap<CountKey, u64>;

fn count_rows(a: &Counts, b: &Counts) -> Vec<CountRow> {
    let keys: BTreeSet<&CountKey> = a.keys().chain(b.keys()).collect();
    keys.into_iter()
        .map(|key| {
            let a = a.get(key).copied().unwrap_or(0);
            let b = b.get(key).copied().unwrap_or(0);
            CountRow {
                key: key.label.clone(),
                a,
                b,
                delta: i64::try_from(b).unwrap_or(i64::MAX) - i64::try_from(a).unwrap_or(i64::MAX),
            }
        })
        .collect()
}

fn plural(n: u64, singular: &str, plural: &str) -> String {
    if n == 1 {
        format!("{n} {singular}")
    } else {
        format!("{n} {plural}")
    }
}

fn lineage_notes(a: &Manifest, b: &Manifest) -> Vec<String> {
    let mut notes = Vec::new();
    if a.name == b.name {
        if a == b {
            notes.push(format!("both sides are the same release, {}", a.name));
        } else {
            notes.push(format!(
                "both sides are named {} but their manifests differ",
                a.name
            ));
        }
        return notes;
    }
    match &b.parent {
        Some(parent) if parent.name == a.name => {
            notes.push(format!("{} names {} as its parent", b.name, a.name));
        }
        Some(parent) => notes.push(format!(
            "{} names {} as its parent, not {}: whether it descends from {} cannot be told from \
             the manifests alone",
            b.name, parent.name, a.name, a.name
        )),
        None => notes.push(format!(
            "{} has no parent release: whether it descends from {} cannot be told from the \
             manifests alone",
            b.name, a.name
        )),
    }
    if a.parent
        .as_ref()
        .is_some_and(|parent| parent.name == b.name)
    {
        notes.push(format!(
            "{} names {} as its parent: the newer release is on the left",
            a.name, b.name
        ));
    } else if let (Some(va), Some(vb)) = (parse_version(&a.version), parse_version(&b.version))
        && vb < va
    {
        notes.push(format!(
            "{} ({}) has a lower version than {} ({}): the newer release is on the left",
            b.name, b.version, a.name, a.version
        ));
    }
    notes
}

/// Differences of the validation settings, the dhash threshold named on its own since it
/// decides which pictures count as duplicates.
fn settings_notes(a: &Manifest, b: &Manifest) -> Vec<String> {
    let mut notes = Vec::new();
    let mut flat_a = BTreeMap::new();
    let mut flat_b = BTreeMap::new();
    flatten("", &a.validation.settings, &mut flat_a);
    flatten("", &b.validation.settings, &mut flat_b);
    let is_dhash = |key: &str| key == "dhash_threshold" || key.ends_with(".dhash_threshold");

    let dhash_of = |manifest: &Manifest, flat: &BTreeMap<String, String>| {
        manifest
            .short
            .as_ref()
            .map(|short| short.dhash_threshold.to_string())
            .or_else(|| {
                flat.iter()
                    .find(|(key, _)| is_dhash(key))
                    .map(|(_, value)| value.clone())
            })
    };
    let (dhash_a, dhash_b) = (dhash_of(a, &flat_a), dhash_of(b, &flat_b));
    if dhash_a != dhash_b {
        let show = |value: &Option<String>| value.clone().unwrap_or_else(|| "none".to_owned());
        notes.push(format!(
            "the dhash threshold differs: {} in {}, {} in {}; duplicate findings were made with \
             different settings",
            show(&dhash_a),
            a.name,
            show(&dhash_b),
            b.name
        ));
    }

    let keys: BTreeSet<&String> = flat_a.keys().chain(flat_b.keys()).collect();
    let changed: Vec<String> = keys
        .into_iter()
        .filter(|key| !is_dhash(key) && flat_a.get(*key) != flat_b.get(*key))
        .map(|key| {
            let show = |flat: &BTreeMap<String, String>| {
                flat.get(key).cloned().unwrap_or_else(|| "unset".to_owned())
            };
            format!("{key} {} → {}", show(&flat_a), show(&flat_b))
        })
        .collect();
    if !changed.is_empty() {
        notes.push(format!(
            "validation settings differ: {}",
            changed.join(", ")
        ));
    }
    notes
}

fn flatten(prefix: &str, value: &serde_json::Value, out: &mut BTreeMap<String, String>) {
    match value {
        serde_json::Value::Object(map) if !map.is_empty() => {
            for (key, value) in map {
                let path = if prefix.is_empty() {
                    key.clone()
                } else {
                    format!("{prefix}.{key}")
                };
                flatten(&path, value, out);
            }
        }
        serde_json::Value::Null if prefix.is_empty() => {}
        other => {
            let key = if prefix.is_empty() {
                "settings"
            } else {
                prefix
            };
            out.insert(key.to_owned(), other.to_string());
        }
    }
}

// ---------------------------------------------------------------------------------------------
// RSM

/// What changed in one corridor, from which the benchmark folds follow.
#[derive(Debug, Default)]
struct CorridorChange {
    journeys_added: u64,
    journeys_removed: u64,
    devices_changed: u64,
    frames_added: u64,
    frames_removed: u64,
    frames_changed: u64,
    frames_moved: u64,
    length: Option<(Option<f64>, Option<f64>)>,
}

impl CorridorChange {
    /// Whether the leave-one-out folds of the corridor change.
    fn touches_loo(&self) -> bool {
        self.journeys_added
            + self.journeys_removed
            + self.frames_added
            + self.frames_removed
            + self.frames_changed
            > 0
            || self.length.is_some()
    }

    /// Whether the cross-device folds change: relabelling a journey's device moves it between
    /// database and query.
    fn touches_cross_device(&self) -> bool {
        self.touches_loo() || self.devices_changed > 0
    }

    fn reason(&self, cross_device: bool) -> String {
        let mut parts = Vec::new();
        if self.journeys_added > 0 {
            parts.push(format!(
                "{} added",
                plural(self.journeys_added, "journey", "journeys")
            ));
        }
        if self.journeys_removed > 0 {
            parts.push(format!(
                "{} removed",
                plural(self.journeys_removed, "journey", "journeys")
            ));
        }
        if cross_device && self.devices_changed > 0 {
            parts.push(format!(
                "device of {} changed",
                plural(self.devices_changed, "journey", "journeys")
            ));
        }
        if self.frames_added > 0 {
            parts.push(format!(
                "{} added",
                plural(self.frames_added, "frame", "frames")
            ));
        }
        if self.frames_removed > 0 {
            parts.push(format!(
                "{} removed",
                plural(self.frames_removed, "frame", "frames")
            ));
        }
        if self.frames_changed > 0 {
            parts.push(format!(
                "{} changed ({} moved)",
                plural(self.frames_changed, "frame", "frames"),
                self.frames_moved
            ));
        }
        if let Some((from, to)) = self.length {
            let show = |length: Option<f64>| length.map_or("none".to_owned(), |m| format!("{m} m"));
            parts.push(format!(
                "surveyed length {} → {} (AUC normalisation)",
                show(from),
                show(to)
            ));
        }
        parts.join(", ")
    }
}

/// Position changes of one journey while its frames are compared.
#[derive(Debug, Default)]
struct MoveTally {
    gained: u64,
    lost: u64,
    /// (frame index, |Δposition|) of the moved frames, in index order.
    moved: Vec<(usize, f64)>,
}

fn journey_fields(a: &ReleasedJourney, b: &ReleasedJourney) -> Vec<&'static str> {
    let mut fields = Vec::new();
    if a.corridor != b.corridor {
        fields.push("corridor");
    }
    if a.pass != b.pass {
        fields.push("pass");
    }
    if a.device != b.device {
        fields.push("device");
    }
    if a.volunteer != b.volunteer {
        fields.push("volunteer");
    }
    if a.manifest_sha256 != b.manifest_sha256 {
        fields.push("manifest_sha256");
    }
    if a.video_sha256 != b.video_sha256 {
        fields.push("video_sha256");
    }
    if a.wheel_sha256 != b.wheel_sha256 {
        fields.push("wheel_sha256");
    }
    if differs(a.offset_s, b.offset_s, PARAMETER_TOLERANCE) {
        fields.push("offset_s");
    }
    if a.offset_source != b.offset_source {
        fields.push("offset_source");
    }
    if differs(a.drift_ppm, b.drift_ppm, PARAMETER_TOLERANCE) {
        fields.push("drift_ppm");
    }
    if differs(a.scale, b.scale, PARAMETER_TOLERANCE) {
        fields.push("scale");
    }
    fields
}

fn frame_fields(a: &ReleasedFrame, b: &ReleasedFrame) -> Vec<&'static str> {
    let mut fields = Vec::new();
    if a.sha256 != b.sha256 {
        fields.push("sha256");
    }
    if differs(a.pts_s, b.pts_s, PTS_TOLERANCE_S) {
        fields.push("pts_s");
    }
    if option_differs(a.position_m, b.position_m, POSITION_TOLERANCE_M) {
        fields.push("position_m");
    }
    if option_differs(a.uncertainty_m, b.uncertainty_m, POSITION_TOLERANCE_M) {
        fields.push("uncertainty_m");
    }
    if a.status != b.status {
        fields.push("status");
    }
    fields
}

fn frames_by_index<'m>(
    journey: &'m ReleasedJourney,
    release: &str,
    notes: &mut Vec<String>,
) -> BTreeMap<usize, &'m ReleasedFrame> {
    let mut map = BTreeMap::new();
    for frame in &journey.frames {
        map.entry(frame.index).or_insert(frame);
    }
    if map.len() < journey.frames.len() {
        notes.push(format!(
            "journey {} in {release} holds {} frames sharing an index; the first of each is \
             compared",
            journey.record_id,
            journey.frames.len() - map.len()
        ));
    }
    map
}

fn diff_rsm(a: &Manifest, b: &Manifest, diff: &mut ReleaseDiff) {
    fn journeys_of(manifest: &Manifest) -> &[ReleasedJourney] {
        manifest
            .rsm
            .as_ref()
            .map_or(&[], |rsm| rsm.journeys.as_slice())
    }
    for manifest in [a, b] {
        if manifest.rsm.is_none() {
            diff.notes
                .push(format!("{} holds no RSM section", manifest.name));
        }
    }
    let notes = &mut diff.notes;
    let journeys_a = by_id(
        journeys_of(a),
        |j| j.record_id.as_str(),
        &a.name,
        "journey",
        notes,
    );
    let journeys_b = by_id(
        journeys_of(b),
        |j| j.record_id.as_str(),
        &b.name,
        "journey",
        notes,
    );

    let mut journeys = Tally::new(LIST_CAP);
    let mut frames = Tally::new(LIST_CAP);
    let mut corridors: BTreeMap<String, CorridorChange> = BTreeMap::new();
    let mut moves = Vec::new();

    for (id, ja, jb) in pair_up(&journeys_a, &journeys_b) {
        match (ja, jb) {
            (None, Some(jb)) => {
                journeys.added(|| id.to_owned());
                let change = corridors.entry(jb.corridor.clone()).or_default();
                change.journeys_added += 1;
                for frame in &jb.frames {
                    frames.added(|| jb.frame_record_id(frame));
                    change.frames_added += 1;
                }
            }
            (Some(ja), None) => {
                journeys.removed(|| id.to_owned());
                let change = corridors.entry(ja.corridor.clone()).or_default();
                change.journeys_removed += 1;
                for frame in &ja.frames {
                    frames.removed(|| ja.frame_record_id(frame));
                    change.frames_removed += 1;
                }
            }
            (Some(ja), Some(jb)) => {
                let fields = journey_fields(ja, jb);
                journeys.compared(&fields, || id.to_owned());
                // A journey that changed corridor counts against both.
                let mut touched: Vec<&str> = vec![&ja.corridor, &jb.corridor];
                touched.dedup();
                let mut change = CorridorChange::default();
                if fields.contains(&"device") {
                    change.devices_changed += 1;
                }
                let mut tally = MoveTally::default();
                let frames_a = frames_by_index(ja, &a.name, notes);
                let frames_b = frames_by_index(jb, &b.name, notes);
                for (_, fa, fb) in pair_up(&frames_a, &frames_b) {
                    match (fa, fb) {
                        (None, Some(fb)) => {
                            frames.added(|| jb.frame_record_id(fb));
                            change.frames_added += 1;
                        }
                        (Some(fa), None) => {
                            frames.removed(|| ja.frame_record_id(fa));
                            change.frames_removed += 1;
                        }
                        (Some(fa), Some(fb)) => {
                            let fields = frame_fields(fa, fb);
                            if !fields.is_empty() {
                                change.frames_changed += 1;
                            }
                            frames.compared(&fields, || jb.frame_record_id(fb));
                            match (fa.position_m, fb.position_m) {
                                (Some(pa), Some(pb)) => {
                                    let moved = (pb - pa).abs();
                                    if moved > POSITION_TOLERANCE_M {
                                        tally.moved.push((fb.index, moved));
                                        change.frames_moved += 1;
                                    }
                                }
                                (None, Some(_)) => tally.gained += 1,
                                (Some(_), None) => tally.lost += 1,
                                (None, None) => {}
                            }
                        }
                        (None, None) => unreachable!("pair_up yields keys of either side"),
                    }
                }
                for corridor in touched {
                    let entry = corridors.entry(corridor.to_owned()).or_default();
                    entry.devices_changed += change.devices_changed;
                    entry.frames_added += change.frames_added;
                    entry.frames_removed += change.frames_removed;
                    entry.frames_changed += change.frames_changed;
                    entry.frames_moved += change.frames_moved;
                }
                if let Some(moves_of_journey) = journey_moves(id, ja, jb, &tally) {
                    moves.push(moves_of_journey);
                }
            }
            (None, None) => unreachable!("pair_up yields keys of either side"),
        }
    }

    // Surveyed lengths.
    let lengths_of = |manifest: &Manifest| -> BTreeMap<String, f64> {
        manifest.rsm.as_ref().map_or_else(BTreeMap::new, |rsm| {
            rsm.corridors
                .iter()
                .map(|c| (c.corridor.clone(), c.length_m))
                .collect()
        })
    };
    let (lengths_a, lengths_b) = (lengths_of(a), lengths_of(b));
    let mut corridor_lengths = Vec::new();
    let names: BTreeSet<&String> = lengths_a.keys().chain(lengths_b.keys()).collect();
    for corridor in names {
        let (from, to) = (
            lengths_a.get(corridor).copied(),
            lengths_b.get(corridor).copied(),
        );
        if option_differs(from, to, POSITION_TOLERANCE_M) {
            corridors.entry(corridor.clone()).or_default().length = Some((from, to));
            corridor_lengths.push(CorridorLengthChange {
                corridor: corridor.clone(),
                from_m: from,
                to_m: to,
            });
        }
    }

    moves.sort_by(|x: &JourneyMoves, y: &JourneyMoves| {
        y.max_change_m
            .total_cmp(&x.max_change_m)
            .then_with(|| x.journey.cmp(&y.journey))
    });
    let largest_change = moves.first().and_then(|m| {
        m.max_change_frame.map(|frame| LargestChange {
            journey: m.journey.clone(),
            frame,
            change_m: m.max_change_m,
        })
    });

    diff.records
        .insert("journeys".to_owned(), journeys.finish());
    diff.records.insert("frames".to_owned(), frames.finish());
    diff.ground_truth = GroundTruthChanges {
        journeys: moves,
        largest_change,
        corridor_lengths,
        label_changes: Vec::new(),
    };
    diff.counts = count_rows(&rsm_counts(journeys_of(a)), &rsm_counts(journeys_of(b)));
    diff.benchmarks = rsm_benchmarks(journeys_of(a), journeys_of(b), &corridors);
}

fn journey_moves(
    id: &str,
    a: &ReleasedJourney,
    b: &ReleasedJourney,
    tally: &MoveTally,
) -> Option<JourneyMoves> {
    if tally.moved.is_empty() && tally.gained == 0 && tally.lost == 0 {
        return None;
    }
    let max = tally.moved.iter().map(|(_, d)| *d).fold(0.0_f64, f64::max);
    // Frames moved by the same amount differ in the last bits of their difference; the first
    // frame within a nanometre of the maximum is where it happens.
    let max_change_frame = tally
        .moved
        .iter()
        .find(|(_, d)| *d >= max - 1e-9)
        .map(|(index, _)| *index);
    let mean = if tally.moved.is_empty() {
        0.0
    } else {
        tally.moved.iter().map(|(_, d)| d).sum::<f64>() / tally.moved.len() as f64
    };
    Some(JourneyMoves {
        journey: id.to_owned(),
        frames_moved: tally.moved.len() as u64,
        frames_gained_position: tally.gained,
        frames_lost_position: tally.lost,
        max_change_m: micrometres(max),
        max_change_frame,
        mean_change_m: micrometres(mean),
        offset_s: Change {
            from: a.offset_s,
            to: b.offset_s,
        },
        offset_source: Change {
            from: a.offset_source.clone(),
            to: b.offset_source.clone(),
        },
        scale: Change {
            from: a.scale,
            to: b.scale,
        },
    })
}

fn rsm_counts(journeys: &[ReleasedJourney]) -> Counts {
    let mut counts = Counts::new();
    let mut add = |key: CountKey, n: u64| *counts.entry(key).or_default() += n;
    for journey in journeys {
        let frames = journey.frames.len() as u64;
        let positioned = journey
            .frames
            .iter()
            .filter(|f| f.position_m.is_some())
            .count() as u64;
        add(CountKey::new(0, 0, "", 0, "journeys".to_owned()), 1);
        add(CountKey::new(0, 0, "", 1, "frames".to_owned()), frames);
        add(
            CountKey::new(0, 0, "", 2, "frames with a position".to_owned()),
            positioned,
        );
        let corridor = &journey.corridor;
        add(
            CountKey::new(1, 0, corridor, 0, format!("corridor {corridor} journeys")),
            1,
        );
        add(
            CountKey::new(1, 0, corridor, 1, format!("corridor {corridor} frames")),
            frames,
        );
        let device = &journey.device;
        add(
            CountKey::new(2, 0, device, 0, format!("device {device} journeys")),
            1,
        );
        add(
            CountKey::new(2, 0, device, 1, format!("device {device} frames")),
            frames,
        );
    }
    counts
}

/// Leave-one-journey-out folds per corridor: one per journey.
fn loo_folds(journeys: &[ReleasedJourney]) -> BTreeMap<String, BTreeSet<String>> {
    let mut folds: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for journey in journeys {
        folds
            .entry(journey.corridor.clone())
            .or_default()
            .insert(journey.record_id.clone());
    }
    folds
}

/// Cross-device folds per corridor: one per ordered pair of the corridor's devices.
fn cross_device_folds(journeys: &[ReleasedJourney]) -> BTreeMap<String, BTreeSet<String>> {
    let mut devices: BTreeMap<&str, BTreeSet<&str>> = BTreeMap::new();
    for journey in journeys {
        devices
            .entry(&journey.corridor)
            .or_default()
            .insert(&journey.device);
    }
    let mut folds: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (corridor, devices) in devices {
        for database in &devices {
            for query in &devices {
                if database != query {
                    folds
                        .entry(corridor.to_owned())
                        .or_default()
                        .insert(format!("{corridor}-db-{database}-query-{query}"));
                }
            }
        }
    }
    folds
}

fn rsm_benchmarks(
    a: &[ReleasedJourney],
    b: &[ReleasedJourney],
    corridors: &BTreeMap<String, CorridorChange>,
) -> BenchmarkChanges {
    let mut changes = BenchmarkChanges::default();
    let benchmarks = [
        affected_folds(
            "rsm-loo",
            loo_folds(a),
            loo_folds(b),
            corridors,
            CorridorChange::touches_loo,
            false,
        ),
        affected_folds(
            "rsm-cross-device",
            cross_device_folds(a),
            cross_device_folds(b),
            corridors,
            CorridorChange::touches_cross_device,
            true,
        ),
    ];
    for benchmark in benchmarks {
        if benchmark.folds.is_empty() {
            changes.comparable.push(benchmark.benchmark);
        } else {
            changes.not_comparable.push(benchmark);
        }
    }
    changes
}

/// The folds of an RSM benchmark that changed. Every fold of a corridor uses the rest of the
/// corridor as its database, so a change anywhere in a corridor affects all of its folds, and
/// a fold in only one release means the corridor changed. No folds means comparable.
fn affected_folds(
    benchmark: &str,
    folds_a: BTreeMap<String, BTreeSet<String>>,
    folds_b: BTreeMap<String, BTreeSet<String>>,
    corridors: &BTreeMap<String, CorridorChange>,
    touches: fn(&CorridorChange) -> bool,
    cross_device: bool,
) -> AffectedBenchmark {
    let names: BTreeSet<&String> = folds_a.keys().chain(folds_b.keys()).collect();
    let empty = BTreeSet::new();
    let mut folds = Vec::new();
    let mut groups = Vec::new();
    let mut reasons = Vec::new();
    for corridor in names {
        let in_a = folds_a.get(corridor).unwrap_or(&empty);
        let in_b = folds_b.get(corridor).unwrap_or(&empty);
        let all: BTreeSet<&String> = in_a.union(in_b).collect();
        let change = corridors.get(corridor.as_str());
        let changed = change.is_some_and(touches);
        let only_a = in_a.difference(in_b).count() as u64;
        let only_b = in_b.difference(in_a).count() as u64;
        if !changed && only_a + only_b == 0 {
            continue;
        }
        let mut parts = Vec::new();
        if let Some(change) = change.filter(|c| touches(c)) {
            parts.push(change.reason(cross_device));
        }
        if only_a > 0 {
            parts.push(format!(
                "{} only in the older release",
                plural(only_a, "fold", "folds")
            ));
        }
        if only_b > 0 {
            parts.push(format!(
                "{} only in the newer release",
                plural(only_b, "fold", "folds")
            ));
        }
        let reason = format!("{corridor}: {}", parts.join(", "));
        reasons.push(reason);
        groups.push(FoldGroup {
            group: corridor.clone(),
            affected: all.len(),
            total: all.len(),
        });
        folds.extend(all.into_iter().cloned());
    }
    folds.sort();
    AffectedBenchmark {
        benchmark: benchmark.to_owned(),
        folds,
        fold_groups: groups,
        reasons,
    }
}

// ---------------------------------------------------------------------------------------------
// SHORT

/// Added, removed and changed records feeding one benchmark input.
#[derive(Debug, Default, Clone, Copy)]
struct Touched {
    added: u64,
    removed: u64,
    changed: u64,
}

impl Touched {
    fn any(self) -> bool {
        self.added + self.removed + self.changed > 0
    }

    fn describe(self, what: &str) -> String {
        let mut parts = Vec::new();
        for (n, verb) in [
            (self.added, "added"),
            (self.removed, "removed"),
            (self.changed, "changed"),
        ] {
            if n > 0 {
                parts.push(format!("{n} {verb}"));
            }
        }
        format!("{what}: {}", parts.join(", "))
    }
}

/// What the SHORT benchmarks read that changed.
#[derive(Debug, Default)]
struct ShortImpact {
    /// Per group: queries of SHORT-30 products (the short30 test sets).
    queries_short30: BTreeMap<String, Touched>,
    /// Per group: all queries (the short100 test sets).
    queries_all: BTreeMap<String, Touched>,
    queries_total: Touched,
    views_short30: Touched,
    views_all: Touched,
    /// SHORT-30 products only in the older, only in the newer release.
    short30_products: (Vec<String>, Vec<String>),
    all_products: (Vec<String>, Vec<String>),
}

fn cell_name(elevation_cm: u16, rotation_deg: u16) -> String {
    let elevation = ELEVATIONS_CM
        .iter()
        .position(|&e| e == elevation_cm)
        .map_or_else(|| format!("{elevation_cm}cm"), |i| format!("e{}", i + 1));
    let rotation = if rotation_deg.is_multiple_of(30) {
        format!("r{:02}", rotation_deg / 30)
    } else {
        format!("{rotation_deg}deg")
    };
    format!("{elevation}_{rotation}")
}

fn product_fields(a: &ReleasedProduct, b: &ReleasedProduct) -> Vec<&'static str> {
    let mut fields = Vec::new();
    if a.name != b.name {
        fields.push("name");
    }
    if a.first_release != b.first_release {
        fields.push("first_release");
    }
    fields
}

fn view_fields(a: &ReleasedView, b: &ReleasedView) -> Vec<&'static str> {
    let mut fields = Vec::new();
    if a.sha256 != b.sha256 {
        fields.push("sha256");
    }
    if a.mask_sha256 != b.mask_sha256 {
        fields.push("mask_sha256");
    }
    if a.product_id != b.product_id {
        fields.push("product_id");
    }
    if a.elevation_cm != b.elevation_cm {
        fields.push("elevation_cm");
    }
    if a.rotation_deg != b.rotation_deg {
        fields.push("rotation_deg");
    }
    fields
}

fn query_fields(a: &ReleasedQuery, b: &ReleasedQuery) -> Vec<&'static str> {
    let mut fields = Vec::new();
    if a.sha256 != b.sha256 {
        fields.push("sha256");
    }
    if a.product_id != b.product_id {
        fields.push("product_id");
    }
    if a.group != b.group {
        fields.push("group");
    }
    if a.condition != b.condition {
        fields.push("condition");
    }
    if a.volunteer != b.volunteer {
        fields.push("volunteer");
    }
    if a.device_make != b.device_make || a.device_model != b.device_model {
        fields.push("device");
    }
    if a.frames.len() != b.frames.len()
        || a.frames
            .iter()
            .zip(&b.frames)
            .any(|(fa, fb)| fa.index != fb.index || !video_frame_fields(fa, fb).is_empty())
    {
        fields.push("frames");
    }
    fields
}

fn video_frame_fields(a: &ReleasedVideoFrame, b: &ReleasedVideoFrame) -> Vec<&'static str> {
    let mut fields = Vec::new();
    if a.sha256 != b.sha256 {
        fields.push("sha256");
    }
    if differs(a.pts_s, b.pts_s, PTS_TOLERANCE_S) {
        fields.push("pts_s");
    }
    fields
}

fn video_frames_by_index(query: &ReleasedQuery) -> BTreeMap<usize, &ReleasedVideoFrame> {
    let mut map = BTreeMap::new();
    for frame in &query.frames {
        map.entry(frame.index).or_insert(frame);
    }
    map
}

fn diff_short(a: &Manifest, b: &Manifest, diff: &mut ReleaseDiff) {
    for manifest in [a, b] {
        if manifest.short.is_none() {
            diff.notes
                .push(format!("{} holds no SHORT section", manifest.name));
        }
    }
    fn products_of(m: &Manifest) -> &[ReleasedProduct] {
        m.short.as_ref().map_or(&[], |s| s.products.as_slice())
    }
    fn views_of(m: &Manifest) -> &[ReleasedView] {
        m.short.as_ref().map_or(&[], |s| s.views.as_slice())
    }
    fn queries_of(m: &Manifest) -> &[ReleasedQuery] {
        m.short.as_ref().map_or(&[], |s| s.queries.as_slice())
    }
    let notes = &mut diff.notes;

    let products_a = by_id(
        products_of(a),
        |p| p.product_id.as_str(),
        &a.name,
        "product",
        notes,
    );
    let products_b = by_id(
        products_of(b),
        |p| p.product_id.as_str(),
        &b.name,
        "product",
        notes,
    );
    let short30 = |products: &BTreeMap<&str, &ReleasedProduct>| -> BTreeSet<String> {
        products
            .values()
            .filter(|p| p.first_release == "SHORT-30")
            .map(|p| p.product_id.clone())
            .collect()
    };
    let (short30_a, short30_b) = (short30(&products_a), short30(&products_b));

    let mut labels = Vec::new();
    let mut impact = ShortImpact::default();

    let mut products = Tally::new(LIST_CAP);
    for (id, pa, pb) in pair_up(&products_a, &products_b) {
        match (pa, pb) {
            (None, Some(_)) => products.added(|| id.to_owned()),
            (Some(_), None) => products.removed(|| id.to_owned()),
            (Some(pa), Some(pb)) => {
                products.compared(&product_fields(pa, pb), || id.to_owned());
                if pa.first_release != pb.first_release {
                    labels.push(LabelChange {
                        record_id: id.to_owned(),
                        field: "first_release".to_owned(),
                        from: pa.first_release.clone(),
                        to: pb.first_release.clone(),
                    });
                }
            }
            (None, None) => unreachable!("pair_up yields keys of either side"),
        }
    }
    impact.short30_products = (
        short30_a.difference(&short30_b).cloned().collect(),
        short30_b.difference(&short30_a).cloned().collect(),
    );
    let ids = |m: &BTreeMap<&str, &ReleasedProduct>| -> BTreeSet<String> {
        m.keys().map(|k| (*k).to_owned()).collect()
    };
    let (all_a, all_b) = (ids(&products_a), ids(&products_b));
    impact.all_products = (
        all_a.difference(&all_b).cloned().collect(),
        all_b.difference(&all_a).cloned().collect(),
    );

    let views_a = by_id(
        views_of(a),
        |v| v.record_id.as_str(),
        &a.name,
        "view",
        notes,
    );
    let views_b = by_id(
        views_of(b),
        |v| v.record_id.as_str(),
        &b.name,
        "view",
        notes,
    );
    let mut views = Tally::new(LIST_CAP);
    for (id, va, vb) in pair_up(&views_a, &views_b) {
        let in_short30 = va.is_some_and(|v| short30_a.contains(&v.product_id))
            || vb.is_some_and(|v| short30_b.contains(&v.product_id));
        let touched = match (va, vb) {
            (None, Some(_)) => {
                views.added(|| id.to_owned());
                Touched {
                    added: 1,
                    ..Touched::default()
                }
            }
            (Some(_), None) => {
                views.removed(|| id.to_owned());
                Touched {
                    removed: 1,
                    ..Touched::default()
                }
            }
            (Some(va), Some(vb)) => {
                let fields = view_fields(va, vb);
                views.compared(&fields, || id.to_owned());
                if va.product_id != vb.product_id {
                    labels.push(LabelChange {
                        record_id: id.to_owned(),
                        field: "product_id".to_owned(),
                        from: va.product_id.clone(),
                        to: vb.product_id.clone(),
                    });
                }
                let (cell_a, cell_b) = (
                    cell_name(va.elevation_cm, va.rotation_deg),
                    cell_name(vb.elevation_cm, vb.rotation_deg),
                );
                if cell_a != cell_b {
                    labels.push(LabelChange {
                        record_id: id.to_owned(),
                        field: "cell".to_owned(),
                        from: cell_a,
                        to: cell_b,
                    });
                }
                Touched {
                    changed: u64::from(!fields.is_empty()),
                    ..Touched::default()
                }
            }
            (None, None) => unreachable!("pair_up yields keys of either side"),
        };
        add_touched(&mut impact.views_all, touched);
        if in_short30 {
            add_touched(&mut impact.views_short30, touched);
        }
    }

    let queries_a = by_id(
        queries_of(a),
        |q| q.record_id.as_str(),
        &a.name,
        "query",
        notes,
    );
    let queries_b = by_id(
        queries_of(b),
        |q| q.record_id.as_str(),
        &b.name,
        "query",
        notes,
    );
    let mut queries = Tally::new(LIST_CAP);
    let mut video_frames = Tally::new(LIST_CAP);
    for (id, qa, qb) in pair_up(&queries_a, &queries_b) {
        let touched = match (qa, qb) {
            (None, Some(qb)) => {
                queries.added(|| id.to_owned());
                for frame in &qb.frames {
                    video_frames.added(|| qb.frame_record_id(frame));
                }
                Touched {
                    added: 1,
                    ..Touched::default()
                }
            }
            (Some(qa), None) => {
                queries.removed(|| id.to_owned());
                for frame in &qa.frames {
                    video_frames.removed(|| qa.frame_record_id(frame));
                }
                Touched {
                    removed: 1,
                    ..Touched::default()
                }
            }
            (Some(qa), Some(qb)) => {
                let fields = query_fields(qa, qb);
                queries.compared(&fields, || id.to_owned());
                for (field, from, to) in [
                    ("product_id", &qa.product_id, &qb.product_id),
                    ("group", &qa.group, &qb.group),
                ] {
                    if from != to {
                        labels.push(LabelChange {
                            record_id: id.to_owned(),
                            field: field.to_owned(),
                            from: from.clone(),
                            to: to.clone(),
                        });
                    }
                }
                let (frames_a, frames_b) = (video_frames_by_index(qa), video_frames_by_index(qb));
                for (_, fa, fb) in pair_up(&frames_a, &frames_b) {
                    match (fa, fb) {
                        (None, Some(fb)) => video_frames.added(|| qb.frame_record_id(fb)),
                        (Some(fa), None) => video_frames.removed(|| qa.frame_record_id(fa)),
                        (Some(fa), Some(fb)) => video_frames
                            .compared(&video_frame_fields(fa, fb), || qb.frame_record_id(fb)),
                        (None, None) => unreachable!("pair_up yields keys of either side"),
                    }
                }
                Touched {
                    changed: u64::from(!fields.is_empty()),
                    ..Touched::default()
                }
            }
            (None, None) => unreachable!("pair_up yields keys of either side"),
        };
        if !touched.any() {
            continue;
        }
        add_touched(&mut impact.queries_total, touched);
        // A query belongs to the test set of its group on each side, and to the short30 one
        // when its product is a SHORT-30 product on that side.
        let mut groups_all = BTreeSet::new();
        let mut groups_short30 = BTreeSet::new();
        for (query, short30) in [(qa, &short30_a), (qb, &short30_b)] {
            if let Some(query) = query {
                groups_all.insert(query.group.clone());
                if short30.contains(&query.product_id) {
                    groups_short30.insert(query.group.clone());
                }
            }
        }
        for group in groups_all {
            add_touched(impact.queries_all.entry(group).or_default(), touched);
        }
        for group in groups_short30 {
            add_touched(impact.queries_short30.entry(group).or_default(), touched);
        }
    }
    labels.sort();

    diff.records
        .insert("products".to_owned(), products.finish());
    diff.records.insert("views".to_owned(), views.finish());
    diff.records.insert("queries".to_owned(), queries.finish());
    diff.records
        .insert("video_frames".to_owned(), video_frames.finish());
    diff.ground_truth.label_changes = labels;
    diff.counts = count_rows(
        &short_counts(products_of(a), views_of(a), queries_of(a)),
        &short_counts(products_of(b), views_of(b), queries_of(b)),
    );
    let mut groups: BTreeSet<&str> = BTreeSet::new();
    for query in queries_of(a).iter().chain(queries_of(b)) {
        groups.insert(&query.group);
    }
    diff.benchmarks = short_benchmarks(&impact, &groups);
}

fn add_touched(total: &mut Touched, more: Touched) {
    total.added += more.added;
    total.removed += more.removed;
    total.changed += more.changed;
}

/// The standard groups first, in SPEC order, then any other group in name order.
fn group_rank(group: &str) -> u8 {
    SHORT_GROUPS
        .iter()
        .position(|g| *g == group)
        .map_or(u8::MAX, |i| i as u8)
}

fn release_rank(release: &str) -> u8 {
    SHORT_RELEASES
        .iter()
        .position(|r| *r == release)
        .map_or(u8::MAX, |i| i as u8)
}

fn short_counts(
    products: &[ReleasedProduct],
    views: &[ReleasedView],
    queries: &[ReleasedQuery],
) -> Counts {
    let mut counts = Counts::new();
    let release_of: BTreeMap<&str, &str> = products
        .iter()
        .map(|p| (p.product_id.as_str(), p.first_release.as_str()))
        .collect();
    let mut add = |key: CountKey, n: u64| *counts.entry(key).or_default() += n;
    // Rows that every report shows, even at zero.
    for release in SHORT_RELEASES {
        let rank = release_rank(release);
        add(
            CountKey::new(1, rank, release, 0, format!("{release} products")),
            0,
        );
        add(
            CountKey::new(1, rank, release, 1, format!("{release} views")),
            0,
        );
        add(
            CountKey::new(1, rank, release, 2, format!("{release} covered products")),
            0,
        );
    }
    for group in SHORT_GROUPS {
        add(
            CountKey::new(
                2,
                group_rank(group),
                group,
                0,
                format!("group {group} images"),
            ),
            0,
        );
        if group.starts_with("VF") {
            add(
                CountKey::new(
                    2,
                    group_rank(group),
                    group,
                    1,
                    format!("group {group} videos"),
                ),
                0,
            );
        }
    }

    let mut cells: BTreeMap<&str, BTreeSet<(u16, u16)>> = BTreeMap::new();
    for product in products {
        cells.entry(&product.product_id).or_default();
    }
    for view in views {
        let grid = cells.entry(&view.product_id).or_default();
        if ELEVATIONS_CM.contains(&view.elevation_cm)
            && view.rotation_deg.is_multiple_of(30)
            && view.rotation_deg < 360
        {
            grid.insert((view.elevation_cm, view.rotation_deg));
        }
    }
    let release = |product: &str| -> String {
        release_of
            .get(product)
            .map_or_else(|| "uncatalogued".to_owned(), |r| (*r).to_owned())
    };
    for (product, grid) in &cells {
        let release = release(product);
        let rank = release_rank(&release);
        let covered = u64::from(grid.len() == GRID_CELLS);
        add(CountKey::new(0, 0, "", 0, "products".to_owned()), 1);
        add(
            CountKey::new(0, 0, "", 2, "covered products (36 views)".to_owned()),
            covered,
        );
        add(
            CountKey::new(1, rank, &release, 0, format!("{release} products")),
            1,
        );
        add(
            CountKey::new(1, rank, &release, 2, format!("{release} covered products")),
            covered,
        );
    }
    for view in views {
        let release = release(&view.product_id);
        add(CountKey::new(0, 0, "", 1, "views".to_owned()), 1);
        add(
            CountKey::new(
                1,
                release_rank(&release),
                &release,
                1,
                format!("{release} views"),
            ),
            1,
        );
    }
    for query in queries {
        let group = &query.group;
        let rank = group_rank(group);
        let images = if query.is_video() {
            query.frames.len() as u64
        } else {
            1
        };
        add(CountKey::new(0, 0, "", 3, "query files".to_owned()), 1);
        add(
            CountKey::new(0, 0, "", 4, "query images".to_owned()),
            images,
        );
        add(
            CountKey::new(2, rank, group, 0, format!("group {group} images")),
            images,
        );
        if query.is_video() {
            add(
                CountKey::new(2, rank, group, 1, format!("group {group} videos")),
                1,
            );
        }
    }
    counts
}

fn short_benchmarks(impact: &ShortImpact, groups: &BTreeSet<&str>) -> BenchmarkChanges {
    let mut changes = BenchmarkChanges::default();
    let mut ordered: Vec<&str> = SHORT_GROUPS.to_vec();
    let mut others: Vec<&str> = groups
        .iter()
        .copied()
        .filter(|g| !SHORT_GROUPS.contains(g))
        .collect();
    others.sort();
    ordered.extend(others);

    let product_reason = |what: &str, (removed, added): &(Vec<String>, Vec<String>)| {
        let mut parts = Vec::new();
        if !added.is_empty() {
            parts.push(format!("{} added", added.join(" ")));
        }
        if !removed.is_empty() {
            parts.push(format!("{} removed", removed.join(" ")));
        }
        (!parts.is_empty()).then(|| format!("{what}: {}", parts.join(", ")))
    };

    for (prefix, queries, views, view_label, products, product_label) in [
        (
            "short30",
            &impact.queries_short30,
            impact.views_short30,
            "views of SHORT-30 products",
            &impact.short30_products,
            "SHORT-30 products",
        ),
        (
            "short100",
            &impact.queries_all,
            impact.views_all,
            "views",
            &impact.all_products,
            "products",
        ),
    ] {
        for group in &ordered {
            let benchmark = format!("{prefix}-{}", group.to_lowercase());
            let mut reasons = Vec::new();
            if let Some(touched) = queries.get(*group).filter(|t| t.any()) {
                reasons.push(touched.describe(&format!("{group} queries")));
            }
            if views.any() {
                reasons.push(views.describe(view_label));
            }
            reasons.extend(product_reason(product_label, products));
            if reasons.is_empty() {
                changes.comparable.push(benchmark);
            } else {
                changes.not_comparable.push(AffectedBenchmark {
                    benchmark,
                    folds: vec![(*group).to_owned()],
                    fold_groups: Vec::new(),
                    reasons,
                });
            }
        }
    }

    let benchmark = "short-by-volunteer".to_owned();
    if impact.queries_total.any() {
        changes.not_comparable.push(AffectedBenchmark {
            benchmark,
            folds: Vec::new(),
            fold_groups: Vec::new(),
            reasons: vec![impact.queries_total.describe("queries")],
        });
    } else {
        changes.comparable.push(benchmark);
    }
    changes
}

// ---------------------------------------------------------------------------------------------
// Text report

/// The human report: header, record changes, ground truth, counts, benchmarks.
pub fn render_text(d: &ReleaseDiff) -> String {
    let mut out = String::new();
    // Writing to a String cannot fail.
    let _ = write_report(d, &mut out);
    out
}

fn write_report(d: &ReleaseDiff, out: &mut String) -> std::fmt::Result {
    writeln!(
        out,
        "{} release diff: {} → {}",
        d.dataset.title(),
        d.from,
        d.to
    )?;
    for note in &d.notes {
        writeln!(out, "note: {note}")?;
    }

    writeln!(out)?;
    let kinds: &[&str] = match d.dataset {
        Dataset::Rsm => &["journeys", "frames"],
        Dataset::Short => &["products", "views", "queries", "video_frames"],
    };
    let width = kinds.iter().map(|k| k.len()).max().unwrap_or(0).max(7);
    writeln!(
        out,
        "{:<width$}  {:>8}  {:>8}  {:>8}  {:>10}",
        "records", "added", "removed", "changed", "unchanged"
    )?;
    for kind in kinds {
        let Some(changes) = d.records.get(*kind) else {
            continue;
        };
        writeln!(
            out,
            "{kind:<width$}  {:>8}  {:>8}  {:>8}  {:>10}",
            changes.added, changes.removed, changes.changed, changes.unchanged
        )?;
    }
    for kind in kinds {
        let Some(changes) = d.records.get(*kind) else {
            continue;
        };
        for (verb, ids, count) in [
            ("added", &changes.added_ids, changes.added),
            ("removed", &changes.removed_ids, changes.removed),
            ("changed", &changes.changed_ids, changes.changed),
        ] {
            if count > 0 {
                writeln!(out, "  {kind} {verb}: {}", id_list(ids, count))?;
            }
        }
        if !changes.changed_fields.is_empty() {
            let fields: Vec<String> = changes
                .changed_fields
                .iter()
                .map(|(field, n)| format!("{field} {n}"))
                .collect();
            writeln!(out, "  {kind} changed fields: {}", fields.join(", "))?;
        }
    }

    writeln!(out)?;
    write_ground_truth(d, out)?;

    writeln!(out)?;
    let width = d
        .counts
        .iter()
        .map(|row| row.key.chars().count())
        .max()
        .unwrap_or(0)
        .max(6);
    writeln!(
        out,
        "{:<width$}  {:>8}  {:>8}  {:>8}",
        "counts", "A", "B", "delta"
    )?;
    for row in &d.counts {
        let delta = if row.delta > 0 {
            format!("+{}", row.delta)
        } else {
            row.delta.to_string()
        };
        writeln!(
            out,
            "{:<width$}  {:>8}  {:>8}  {:>8}",
            row.key, row.a, row.b, delta
        )?;
    }

    writeln!(out)?;
    if d.benchmarks.not_comparable.is_empty() {
        writeln!(out, "benchmarks: all comparable")?;
    } else {
        writeln!(out, "benchmarks no longer comparable:")?;
        for benchmark in &d.benchmarks.not_comparable {
            writeln!(
                out,
                "  {}: {}",
                benchmark.benchmark,
                fold_summary(benchmark)
            )?;
            for reason in &benchmark.reasons {
                writeln!(out, "    {reason}")?;
            }
        }
    }
    if !d.benchmarks.comparable.is_empty() {
        writeln!(out, "comparable: {}", d.benchmarks.comparable.join(", "))?;
    }
    Ok(())
}

fn write_ground_truth(d: &ReleaseDiff, out: &mut String) -> std::fmt::Result {
    let gt = &d.ground_truth;
    match d.dataset {
        Dataset::Rsm => {
            if gt.journeys.is_empty() {
                writeln!(
                    out,
                    "ground truth: no frame moved, gained or lost a position"
                )?;
            } else {
                let n = gt.journeys.len() as u64;
                write!(
                    out,
                    "ground truth: {} with changed positions",
                    plural(n, "journey", "journeys")
                )?;
                if let Some(largest) = &gt.largest_change {
                    write!(
                        out,
                        "; largest change {:.3} m ({} frame {})",
                        largest.change_m, largest.journey, largest.frame
                    )?;
                }
                writeln!(out)?;
                let width = gt
                    .journeys
                    .iter()
                    .map(|j| j.journey.len())
                    .max()
                    .unwrap_or(0)
                    .max(7);
                writeln!(
                    out,
                    "  {:<width$}  {:>6}  {:>6}  {:>6}  {:>8}  {:>6}  {:>8}  alignment",
                    "journey", "moved", "gained", "lost", "max (m)", "frame", "mean (m)"
                )?;
                for journey in gt.journeys.iter().take(TEXT_TOP_JOURNEYS) {
                    let frame = journey
                        .max_change_frame
                        .map_or_else(|| "-".to_owned(), |f| f.to_string());
                    writeln!(
                        out,
                        "  {:<width$}  {:>6}  {:>6}  {:>6}  {:>8.3}  {:>6}  {:>8.3}  {}",
                        journey.journey,
                        journey.frames_moved,
                        journey.frames_gained_position,
                        journey.frames_lost_position,
                        journey.max_change_m,
                        frame,
                        journey.mean_change_m,
                        alignment_summary(journey)
                    )?;
                }
                if gt.journeys.len() > TEXT_TOP_JOURNEYS {
                    writeln!(
                        out,
                        "  ... and {} more",
                        gt.journeys.len() - TEXT_TOP_JOURNEYS
                    )?;
                }
            }
            for change in &gt.corridor_lengths {
                let show =
                    |length: Option<f64>| length.map_or("none".to_owned(), |m| format!("{m} m"));
                writeln!(
                    out,
                    "  corridor {} surveyed length: {} → {}",
                    change.corridor,
                    show(change.from_m),
                    show(change.to_m)
                )?;
            }
        }
        Dataset::Short => {
            if gt.label_changes.is_empty() {
                writeln!(out, "ground truth: no label changed")?;
            } else {
                writeln!(
                    out,
                    "ground truth: {}",
                    plural(
                        gt.label_changes.len() as u64,
                        "label change",
                        "label changes"
                    )
                )?;
                for change in gt.label_changes.iter().take(TEXT_IDS * 2) {
                    writeln!(
                        out,
                        "  {} {}: {} → {}",
                        change.record_id, change.field, change.from, change.to
                    )?;
                }
                if gt.label_changes.len() > TEXT_IDS * 2 {
                    writeln!(
                        out,
                        "  ... and {} more",
                        gt.label_changes.len() - TEXT_IDS * 2
                    )?;
                }
            }
        }
    }
    Ok(())
}

fn alignment_summary(journey: &JourneyMoves) -> String {
    let mut parts = Vec::new();
    if differs(
        journey.offset_s.from,
        journey.offset_s.to,
        PARAMETER_TOLERANCE,
    ) {
        parts.push(format!(
            "offset {:.3} s → {:.3} s",
            journey.offset_s.from, journey.offset_s.to
        ));
    }
    if journey.offset_source.from != journey.offset_source.to {
        parts.push(format!(
            "source {} → {}",
            journey.offset_source.from, journey.offset_source.to
        ));
    }
    if differs(journey.scale.from, journey.scale.to, PARAMETER_TOLERANCE) {
        parts.push(format!(
            "scale {:.4} → {:.4}",
            journey.scale.from, journey.scale.to
        ));
    }
    if parts.is_empty() {
        format!(
            "unchanged (offset {:.3} s, {}, scale {:.4})",
            journey.offset_s.to, journey.offset_source.to, journey.scale.to
        )
    } else {
        parts.join(", ")
    }
}

fn id_list(ids: &[String], count: u64) -> String {
    let shown: Vec<&str> = ids.iter().take(TEXT_IDS).map(String::as_str).collect();
    let more = count.saturating_sub(shown.len() as u64);
    if more == 0 {
        shown.join(" ")
    } else {
        format!("{} ... and {more} more", shown.join(" "))
    }
}

/// `C3 (all 10 folds)`, `ST-SG`, `all folds`.
fn fold_summary(benchmark: &AffectedBenchmark) -> String {
    if benchmark.folds.is_empty() {
        return "all folds".to_owned();
    }
    if benchmark.fold_groups.is_empty() {
        return benchmark.folds.join(", ");
    }
    let parts: Vec<String> = benchmark
        .fold_groups
        .iter()
        .map(|group| {
            if group.affected == group.total {
                if group.total == 1 {
                    format!("{} (its only fold)", group.group)
                } else {
                    format!("{} (all {} folds)", group.group, group.total)
                }
            } else {
                format!(
                    "{} ({} of {} folds)",
                    group.group, group.affected, group.total
                )
            }
        })
        .collect();
    parts.join(", ")
}

#[cfg(test)]
mod tests {
    use curator_schema::Sha256;
    use serde_json::json;

    use super::*;
    use crate::manifest::{
        Corridor, MANIFEST_FORMAT, ParentRef, RsmRelease, ShortRelease, ValidationSummary,
        journey_record_id,
    };

    fn sha(text: &str) -> Sha256 {
        Sha256::of_bytes(text.as_bytes())
    }

    fn manifest(dataset: Dataset, version: &str, settings: serde_json::Value) -> Manifest {
        Manifest {
            format: MANIFEST_FORMAT.to_owned(),
            dataset,
            version: version.to_owned(),
            name: format!("{}-{version}", dataset.as_str()),
            parent: None,
            created: "2026-01-01T00:00:00Z".to_owned(),
            created_by: "maintainer".to_owned(),
            tool_version: "0.1.0".to_owned(),
            notes: String::new(),
            license: None,
            citation: None,
            validation: ValidationSummary {
                settings,
                allowed: Vec::new(),
                counts: Vec::new(),
                findings: Vec::new(),
            },
            contributions: Vec::new(),
            left_out: Vec::new(),
            rsm: None,
            short: None,
            privacy: Vec::new(),
        }
    }

    /// The next release of `parent`: same records, a higher version naming it as parent.
    fn next(parent: &Manifest, version: &str) -> Manifest {
        let mut child = parent.clone();
        child.version = version.to_owned();
        child.name = format!("{}-{version}", parent.dataset.as_str());
        child.parent = Some(ParentRef {
            name: parent.name.clone(),
            manifest_sha256: Sha256::of_bytes(&parent.to_bytes()),
        });
        child
    }

    /// 20 frames, the last one past the end of the wheel log and so without a position.
    fn journey(corridor: &str, pass: u32, device: &str) -> ReleasedJourney {
        let record_id = journey_record_id(corridor, pass);
        let frames = (0..20)
            .map(|index| {
                let positioned = index < 19;
                ReleasedFrame {
                    index,
                    pts_s: index as f64 / 30.0,
                    sha256: sha(&format!("{record_id}/{index}")),
                    position_m: positioned.then_some(0.1 + index as f64 * 0.37),
                    uncertainty_m: positioned.then_some(0.1),
                    status: if positioned { "ok" } else { "after-wheel-log" }.to_owned(),
                }
            })
            .collect();
        ReleasedJourney {
            record_id: record_id.clone(),
            contribution_id: i64::from(pass),
            corridor: corridor.to_owned(),
            pass,
            device: device.to_owned(),
            volunteer: "walker".to_owned(),
            consent: Some("consent-1".to_owned()),
            manifest_sha256: sha(&format!("{record_id} journey.toml")),
            video_sha256: Some(sha(&format!("{record_id} video"))),
            wheel_sha256: sha(&format!("{record_id} wheel")),
            offset_s: 1.25,
            offset_source: "given".to_owned(),
            drift_ppm: 0.0,
            scale: 1.0,
            frames,
        }
    }

    /// Corridors C1 and C2, passes 1 to 3 each (nexus4, glass, nexus4), 20 frames a pass.
    fn rsm_release() -> Manifest {
        let mut release = manifest(Dataset::Rsm, "1.0.0", json!({}));
        let mut journeys = Vec::new();
        for corridor in ["C1", "C2"] {
            for (pass, device) in [(1, "nexus4"), (2, "glass"), (3, "nexus4")] {
                journeys.push(journey(corridor, pass, device));
            }
        }
        release.rsm = Some(RsmRelease {
            corridors: vec![
                Corridor {
                    corridor: "C1".to_owned(),
                    length_m: 57.9,
                },
                Corridor {
                    corridor: "C2".to_owned(),
                    length_m: 31.0,
                },
            ],
            journeys,
        });
        release
    }

    fn journey_mut<'m>(release: &'m mut Manifest, id: &str) -> &'m mut ReleasedJourney {
        release
            .rsm
            .as_mut()
            .unwrap()
            .journeys
            .iter_mut()
            .find(|j| j.record_id == id)
            .unwrap()
    }

    fn view(product: &str, elevation: usize, rotation: u16) -> ReleasedView {
        let record_id = format!("{product}_e{}_r{rotation:02}", elevation + 1);
        ReleasedView {
            contribution_id: 1,
            product_id: product.to_owned(),
            elevation_cm: ELEVATIONS_CM[elevation],
            rotation_deg: rotation * 30,
            sha256: sha(&record_id),
            media_type: "image/jpeg".to_owned(),
            width: Some(986),
            height: Some(653),
            mask_sha256: Some(sha(&format!("{record_id} mask"))),
            record_id,
        }
    }

    fn query(record_id: &str, product: &str, group: &str, frames: usize) -> ReleasedQuery {
        let volunteer = record_id.split('/').next().unwrap();
        ReleasedQuery {
            record_id: record_id.to_owned(),
            contribution_id: 2,
            product_id: product.to_owned(),
            group: group.to_owned(),
            volunteer: volunteer.to_owned(),
            condition: if group.ends_with("SG") {
                "sighted"
            } else {
                "blindfolded"
            }
            .to_owned(),
            device_make: Some("LGE".to_owned()),
            device_model: Some("Nexus 4".to_owned()),
            sha256: sha(record_id),
            media_type: "image/jpeg".to_owned(),
            width: Some(1280),
            height: Some(720),
            frames: (0..frames)
                .map(|index| ReleasedVideoFrame {
                    index,
                    pts_s: index as f64 / 30.0,
                    sha256: sha(&format!("{record_id}#{index}")),
                })
                .collect(),
        }
    }

    const VIDEO_SG: &str = "v01/sighted/prd001/VID_0001.mp4";
    const STILL_BF: &str = "v02/blindfolded/prd002/IMG_0002.jpg";

    /// prd001 (SHORT-30, all 36 views), prd002 (SHORT-30, 4 views), prd031 (SHORT-100, 3
    /// views); a still and a video in each of ST-SG/VF-SG (prd001) and ST-BF/VF-BF (prd002).
    fn short_release() -> Manifest {
        let mut release = manifest(
            Dataset::Short,
            "1.0.0",
            json!({"short": {"dhash_threshold": 6, "min_stills": 5}}),
        );
        let product = |id: &str, first_release: &str| ReleasedProduct {
            product_id: id.to_owned(),
            name: format!("product {id}"),
            first_release: first_release.to_owned(),
        };
        let mut views = Vec::new();
        for elevation in 0..3 {
            for rotation in 0..12 {
                views.push(view("prd001", elevation, rotation));
            }
        }
        views.extend((0..4).map(|rotation| view("prd002", 0, rotation)));
        views.extend((0..3).map(|rotation| view("prd031", 1, rotation)));
        views.sort_by(|x, y| x.record_id.cmp(&y.record_id));
        release.short = Some(ShortRelease {
            products: vec![
                product("prd001", "SHORT-30"),
                product("prd002", "SHORT-30"),
                product("prd031", "SHORT-100"),
            ],
            views,
            queries: vec![
                query("v01/sighted/prd001/IMG_0001.jpg", "prd001", "ST-SG", 0),
                query(VIDEO_SG, "prd001", "VF-SG", 5),
                query(STILL_BF, "prd002", "ST-BF", 0),
                query("v02/blindfolded/prd002/VID_0002.mp4", "prd002", "VF-BF", 3),
            ],
            dhash_threshold: 6,
        });
        release
    }

    fn short_mut(release: &mut Manifest) -> &mut ShortRelease {
        release.short.as_mut().unwrap()
    }

    fn names(benchmarks: &[AffectedBenchmark]) -> Vec<&str> {
        benchmarks.iter().map(|b| b.benchmark.as_str()).collect()
    }

    fn benchmark<'d>(d: &'d ReleaseDiff, name: &str) -> &'d AffectedBenchmark {
        d.benchmarks
            .not_comparable
            .iter()
            .find(|b| b.benchmark == name)
            .unwrap_or_else(|| panic!("{name} should be affected"))
    }

    fn row<'d>(d: &'d ReleaseDiff, key: &str) -> &'d CountRow {
        d.counts
            .iter()
            .find(|r| r.key == key)
            .unwrap_or_else(|| panic!("no count row {key}"))
    }

    fn assert_no_changes(d: &ReleaseDiff) {
        for (kind, changes) in &d.records {
            assert_eq!(
                (changes.added, changes.removed, changes.changed),
                (0, 0, 0),
                "{kind}"
            );
            assert!(changes.changed_fields.is_empty(), "{kind}");
            assert!(!changes.truncated, "{kind}");
        }
        assert_eq!(d.ground_truth, GroundTruthChanges::default());
        assert!(d.benchmarks.not_comparable.is_empty());
        assert!(d.counts.iter().all(|r| r.delta == 0 && r.a == r.b));
    }

    #[test]
    fn identical_rsm_releases_have_no_changes() {
        let a = rsm_release();
        let b = next(&a, "1.1.0");
        let d = diff(&a, &b).unwrap();
        assert_no_changes(&d);
        assert_eq!(d.records["journeys"].unchanged, 6);
        assert_eq!(d.records["frames"].unchanged, 120);
        assert_eq!(d.benchmarks.comparable, ["rsm-loo", "rsm-cross-device"]);
        assert_eq!(d.notes, ["rsm-1.1.0 names rsm-1.0.0 as its parent"]);
        assert_eq!(row(&d, "corridor C1 frames").b, 60);
        assert_eq!(row(&d, "device glass journeys").b, 2);
        assert_eq!(row(&d, "frames with a position").b, 114);
        let text = render_text(&d);
        assert!(
            text.starts_with("RSM release diff: rsm-1.0.0 → rsm-1.1.0\n"),
            "{text}"
        );
        assert!(text.contains("benchmarks: all comparable"), "{text}");
    }

    #[test]
    fn identical_short_releases_have_no_changes() {
        let a = short_release();
        let b = next(&a, "1.1.0");
        let d = diff(&a, &b).unwrap();
        assert_no_changes(&d);
        assert_eq!(d.records["views"].unchanged, 43);
        assert_eq!(d.records["queries"].unchanged, 4);
        assert_eq!(d.records["video_frames"].unchanged, 8);
        assert_eq!(d.benchmarks.comparable.len(), 9);
        assert_eq!(d.benchmarks.comparable[0], "short30-st-sg");
        assert_eq!(d.benchmarks.comparable[8], "short-by-volunteer");
        assert_eq!(row(&d, "covered products (36 views)").a, 1);
        assert_eq!(row(&d, "SHORT-30 views").a, 40);
        assert_eq!(row(&d, "SHORT-100 views").a, 3);
        assert_eq!(row(&d, "group VF-SG images").a, 5);
        assert_eq!(row(&d, "group VF-SG videos").a, 1);
        assert_eq!(row(&d, "group ST-BF images").a, 1);
        assert_eq!(row(&d, "query images").a, 10);
    }

    #[test]
    fn moved_positions_are_ground_truth_changes_of_their_corridor() {
        let a = rsm_release();
        let mut b = next(&a, "1.1.0");
        for frame in &mut journey_mut(&mut b, "C1-P02").frames[5..10] {
            *frame.position_m.as_mut().unwrap() += 0.75;
        }
        let d = diff(&a, &b).unwrap();

        let gt = &d.ground_truth;
        assert_eq!(gt.journeys.len(), 1);
        let moves = &gt.journeys[0];
        assert_eq!(moves.journey, "C1-P02");
        assert_eq!(moves.frames_moved, 5);
        assert_eq!(moves.max_change_m, 0.75);
        assert_eq!(moves.max_change_frame, Some(5));
        assert_eq!(moves.mean_change_m, 0.75);
        assert_eq!(
            (moves.frames_gained_position, moves.frames_lost_position),
            (0, 0)
        );
        assert_eq!(moves.offset_source.to, "given");
        assert_eq!(
            gt.largest_change,
            Some(LargestChange {
                journey: "C1-P02".to_owned(),
                frame: 5,
                change_m: 0.75
            })
        );

        let frames = &d.records["frames"];
        assert_eq!((frames.changed, frames.unchanged), (5, 115));
        assert_eq!(
            frames.changed_fields,
            BTreeMap::from([("position_m".to_owned(), 5)])
        );
        assert_eq!(frames.changed_ids[0], "C1-P02/000005");
        assert_eq!(d.records["journeys"].changed, 0);

        let loo = benchmark(&d, "rsm-loo");
        assert_eq!(loo.folds, ["C1-P01", "C1-P02", "C1-P03"]);
        assert_eq!(
            loo.fold_groups,
            [FoldGroup {
                group: "C1".to_owned(),
                affected: 3,
                total: 3
            }]
        );
        assert_eq!(loo.reasons, ["C1: 5 frames changed (5 moved)"]);
        let cross = benchmark(&d, "rsm-cross-device");
        assert_eq!(
            cross.folds,
            ["C1-db-glass-query-nexus4", "C1-db-nexus4-query-glass"]
        );
        assert!(d.benchmarks.comparable.is_empty());

        let text = render_text(&d);
        assert!(text.contains("rsm-loo: C1 (all 3 folds)"), "{text}");
        assert!(
            text.contains("rsm-cross-device: C1 (all 2 folds)"),
            "{text}"
        );
        assert!(
            text.contains("largest change 0.750 m (C1-P02 frame 5)"),
            "{text}"
        );
        assert!(!text.contains("C2-P0"), "{text}");
    }

    #[test]
    fn journeys_are_sorted_by_largest_change_and_gains_are_counted() {
        let a = rsm_release();
        let mut b = next(&a, "1.1.0");
        journey_mut(&mut b, "C1-P01").frames[2].position_m = Some(0.1 + 2.0 * 0.37 + 0.2);
        let late = journey_mut(&mut b, "C2-P03");
        late.frames[3].position_m = Some(0.1 + 3.0 * 0.37 - 1.5);
        late.frames[19].position_m = Some(7.2);
        late.frames[19].status = "ok".to_owned();
        late.offset_s = 1.5;
        late.offset_source = "sync".to_owned();
        let d = diff(&a, &b).unwrap();

        let journeys: Vec<&str> = d
            .ground_truth
            .journeys
            .iter()
            .map(|j| j.journey.as_str())
            .collect();
        assert_eq!(journeys, ["C2-P03", "C1-P01"]);
        let late = &d.ground_truth.journeys[0];
        assert_eq!(late.max_change_m, 1.5);
        assert_eq!(late.frames_gained_position, 1);
        assert_eq!(
            late.offset_s,
            Change {
                from: 1.25,
                to: 1.5
            }
        );
        assert_eq!(d.records["journeys"].changed_ids, ["C2-P03"]);
        assert_eq!(
            d.records["frames"].changed_fields,
            BTreeMap::from([("position_m".to_owned(), 3), ("status".to_owned(), 1)])
        );
        assert_eq!(
            d.ground_truth.largest_change.as_ref().unwrap().journey,
            "C2-P03"
        );
        let text = render_text(&d);
        assert!(
            text.contains("offset 1.250 s → 1.500 s, source given → sync"),
            "{text}"
        );
    }

    #[test]
    fn an_added_journey_affects_every_fold_of_its_corridor() {
        let a = rsm_release();
        let mut b = next(&a, "1.1.0");
        b.rsm
            .as_mut()
            .unwrap()
            .journeys
            .push(journey("C2", 4, "glass"));
        let d = diff(&a, &b).unwrap();

        assert_eq!(d.records["journeys"].added_ids, ["C2-P04"]);
        let frames = &d.records["frames"];
        assert_eq!((frames.added, frames.unchanged), (20, 120));
        assert_eq!(frames.added_ids[0], "C2-P04/000000");
        assert!(d.ground_truth.journeys.is_empty());

        let journeys = row(&d, "corridor C2 journeys");
        assert_eq!((journeys.a, journeys.b, journeys.delta), (3, 4, 1));
        assert_eq!(row(&d, "corridor C2 frames").delta, 20);
        assert_eq!(row(&d, "corridor C1 frames").delta, 0);
        assert_eq!(row(&d, "device glass journeys").delta, 1);
        assert_eq!(row(&d, "journeys").b, 7);

        let loo = benchmark(&d, "rsm-loo");
        assert_eq!(loo.folds, ["C2-P01", "C2-P02", "C2-P03", "C2-P04"]);
        assert_eq!(
            loo.reasons,
            ["C2: 1 journey added, 20 frames added, 1 fold only in the newer release"]
        );
        let cross = benchmark(&d, "rsm-cross-device");
        assert_eq!(
            cross.folds,
            ["C2-db-glass-query-nexus4", "C2-db-nexus4-query-glass"]
        );
        assert!(render_text(&d).contains("rsm-loo: C2 (all 4 folds)"));
    }

    #[test]
    fn a_surveyed_length_change_affects_the_whole_corridor() {
        let a = rsm_release();
        let mut b = next(&a, "1.1.0");
        b.rsm.as_mut().unwrap().corridors[0].length_m = 58.2;
        let d = diff(&a, &b).unwrap();
        assert_eq!(
            d.ground_truth.corridor_lengths,
            [CorridorLengthChange {
                corridor: "C1".to_owned(),
                from_m: Some(57.9),
                to_m: Some(58.2)
            }]
        );
        assert_eq!(
            benchmark(&d, "rsm-loo").folds,
            ["C1-P01", "C1-P02", "C1-P03"]
        );
        assert_eq!(benchmark(&d, "rsm-cross-device").fold_groups[0].group, "C1");
        assert!(d.records.values().all(|c| c.changed == 0));
    }

    #[test]
    fn a_device_relabel_affects_cross_device_folds_only() {
        let a = rsm_release();
        let mut b = next(&a, "1.1.0");
        journey_mut(&mut b, "C2-P03").device = "glass".to_owned();
        let d = diff(&a, &b).unwrap();
        assert_eq!(d.records["journeys"].changed_ids, ["C2-P03"]);
        assert_eq!(names(&d.benchmarks.not_comparable), ["rsm-cross-device"]);
        assert_eq!(d.benchmarks.comparable, ["rsm-loo"]);
        let cross = benchmark(&d, "rsm-cross-device");
        assert_eq!(cross.reasons, ["C2: device of 1 journey changed"]);
        assert_eq!(row(&d, "device glass journeys").delta, 1);
        assert_eq!(row(&d, "device nexus4 frames").delta, -20);
    }

    #[test]
    fn releases_of_different_datasets_are_refused() {
        let rsm = rsm_release();
        let short = short_release();
        let error = diff(&rsm, &short).unwrap_err();
        assert_eq!(
            error.to_string(),
            "rsm-1.0.0 is an RSM release and short-1.0.0 a SHORT one: diff compares releases \
             of one dataset"
        );
        assert_eq!(
            diff(&short, &rsm).unwrap_err().to_string(),
            "short-1.0.0 is a SHORT release and rsm-1.0.0 an RSM one: diff compares releases \
             of one dataset"
        );
    }

    #[test]
    fn lineage_is_noted() {
        let a = rsm_release();
        let b = next(&a, "1.1.0");
        let reversed = diff(&b, &a).unwrap();
        assert!(
            reversed.notes.contains(
                &"rsm-1.1.0 names rsm-1.0.0 as its parent: the newer release is on the left"
                    .to_owned()
            ),
            "{:?}",
            reversed.notes
        );
        let c = next(&b, "1.2.0");
        let skipped = diff(&a, &c).unwrap();
        assert_eq!(
            skipped.notes,
            [
                "rsm-1.2.0 names rsm-1.1.0 as its parent, not rsm-1.0.0: whether it descends \
              from rsm-1.0.0 cannot be told from the manifests alone"
            ]
        );
        assert_eq!(
            diff(&a, &a).unwrap().notes,
            ["both sides are the same release, rsm-1.0.0"]
        );
    }

    #[test]
    fn a_relabelled_query_affects_its_group_and_the_volunteer_benchmark() {
        let a = short_release();
        let mut b = next(&a, "1.1.0");
        let still = short_mut(&mut b)
            .queries
            .iter_mut()
            .find(|q| q.record_id == STILL_BF)
            .unwrap();
        still.product_id = "prd001".to_owned();
        let d = diff(&a, &b).unwrap();

        assert_eq!(
            d.ground_truth.label_changes,
            [LabelChange {
                record_id: STILL_BF.to_owned(),
                field: "product_id".to_owned(),
                from: "prd002".to_owned(),
                to: "prd001".to_owned(),
            }]
        );
        assert_eq!(d.records["queries"].changed_ids, [STILL_BF]);
        assert_eq!(
            names(&d.benchmarks.not_comparable),
            ["short30-st-bf", "short100-st-bf", "short-by-volunteer"]
        );
        assert_eq!(benchmark(&d, "short30-st-bf").folds, ["ST-BF"]);
        assert_eq!(
            benchmark(&d, "short30-st-bf").reasons,
            ["ST-BF queries: 1 changed"]
        );
        assert!(benchmark(&d, "short-by-volunteer").folds.is_empty());
        assert_eq!(
            d.benchmarks.comparable,
            [
                "short30-st-sg",
                "short30-vf-sg",
                "short30-vf-bf",
                "short100-st-sg",
                "short100-vf-sg",
                "short100-vf-bf"
            ]
        );
        let text = render_text(&d);
        assert!(
            text.contains(&format!("{STILL_BF} product_id: prd002 → prd001")),
            "{text}"
        );
        assert!(text.contains("short-by-volunteer: all folds"), "{text}");
    }

    #[test]
    fn a_changed_short100_view_affects_short100_only() {
        let a = short_release();
        let mut b = next(&a, "1.1.0");
        let view = short_mut(&mut b)
            .views
            .iter_mut()
            .find(|v| v.record_id == "prd031_e2_r01")
            .unwrap();
        view.sha256 = sha("a better photo");
        let d = diff(&a, &b).unwrap();

        assert_eq!(d.records["views"].changed_ids, ["prd031_e2_r01"]);
        assert_eq!(
            d.records["views"].changed_fields,
            BTreeMap::from([("sha256".to_owned(), 1)])
        );
        assert!(d.ground_truth.label_changes.is_empty());
        assert_eq!(
            names(&d.benchmarks.not_comparable),
            [
                "short100-st-sg",
                "short100-vf-sg",
                "short100-st-bf",
                "short100-vf-bf"
            ]
        );
        assert_eq!(
            benchmark(&d, "short100-vf-bf").reasons,
            ["views: 1 changed"]
        );
        assert_eq!(
            d.benchmarks.comparable,
            [
                "short30-st-sg",
                "short30-vf-sg",
                "short30-st-bf",
                "short30-vf-bf",
                "short-by-volunteer"
            ]
        );
    }

    #[test]
    fn video_frames_are_matched_by_index() {
        let a = short_release();
        let mut b = next(&a, "1.1.0");
        let video = short_mut(&mut b)
            .queries
            .iter_mut()
            .find(|q| q.record_id == VIDEO_SG)
            .unwrap();
        video.frames[2].sha256 = sha("re-extracted");
        video.frames.push(ReleasedVideoFrame {
            index: 5,
            pts_s: 5.0 / 30.0,
            sha256: sha("one more"),
        });
        let d = diff(&a, &b).unwrap();

        let frames = &d.records["video_frames"];
        assert_eq!((frames.added, frames.changed, frames.unchanged), (1, 1, 7));
        assert_eq!(frames.added_ids, [format!("{VIDEO_SG}#000005")]);
        assert_eq!(frames.changed_ids, [format!("{VIDEO_SG}#000002")]);
        assert_eq!(
            d.records["queries"].changed_fields,
            BTreeMap::from([("frames".to_owned(), 1)])
        );
        let images = row(&d, "group VF-SG images");
        assert_eq!((images.a, images.b, images.delta), (5, 6, 1));
        assert_eq!(
            names(&d.benchmarks.not_comparable),
            ["short30-vf-sg", "short100-vf-sg", "short-by-volunteer"]
        );
    }

    #[test]
    fn a_product_moved_into_short30_affects_every_short30_benchmark() {
        let a = short_release();
        let mut b = next(&a, "1.1.0");
        short_mut(&mut b).products[2].first_release = "SHORT-30".to_owned();
        short_mut(&mut b).dhash_threshold = 8;
        b.validation.settings = json!({"short": {"dhash_threshold": 8, "min_stills": 4}});
        let d = diff(&a, &b).unwrap();

        assert_eq!(
            d.ground_truth.label_changes,
            [LabelChange {
                record_id: "prd031".to_owned(),
                field: "first_release".to_owned(),
                from: "SHORT-100".to_owned(),
                to: "SHORT-30".to_owned(),
            }]
        );
        assert_eq!(
            names(&d.benchmarks.not_comparable),
            [
                "short30-st-sg",
                "short30-vf-sg",
                "short30-st-bf",
                "short30-vf-bf"
            ]
        );
        assert_eq!(
            benchmark(&d, "short30-st-sg").reasons,
            ["SHORT-30 products: prd031 added"]
        );
        let short30 = row(&d, "SHORT-30 products");
        assert_eq!((short30.a, short30.b), (2, 3));
        assert_eq!(row(&d, "SHORT-100 views").b, 0);
        assert!(
            d.notes.contains(
                &"the dhash threshold differs: 6 in short-1.0.0, 8 in short-1.1.0; duplicate \
              findings were made with different settings"
                    .to_owned()
            )
        );
        assert!(
            d.notes
                .contains(&"validation settings differ: short.min_stills 5 → 4".to_owned())
        );
    }

    #[test]
    fn id_lists_stop_at_the_cap() {
        let mut tally = Tally::new(2);
        for id in ["a", "b", "c"] {
            tally.added(|| id.to_owned());
        }
        tally.compared(&[], || unreachable!("unchanged records need no id"));
        let changes = tally.finish();
        assert_eq!(changes.added, 3);
        assert_eq!(changes.added_ids, ["a", "b"]);
        assert!(changes.truncated);
        assert_eq!(changes.unchanged, 1);
    }

    #[test]
    fn json_has_one_object_with_the_documented_fields() {
        let a = rsm_release();
        let d = diff(&a, &next(&a, "1.1.0")).unwrap();
        let value = serde_json::to_value(&d).unwrap();
        let keys: BTreeSet<&str> = value
            .as_object()
            .unwrap()
            .keys()
            .map(String::as_str)
            .collect();
        assert_eq!(
            keys,
            BTreeSet::from([
                "benchmarks",
                "counts",
                "dataset",
                "from",
                "ground_truth",
                "notes",
                "records",
                "to"
            ])
        );
        assert_eq!(value["dataset"], "rsm");
        assert_eq!(value["records"]["frames"]["unchanged"], 120);
        assert_eq!(
            value["counts"][0],
            json!({"key": "journeys", "a": 6, "b": 6, "delta": 0})
        );
    }
}
