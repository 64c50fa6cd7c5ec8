//! The RSM side of a diff: journeys and frames, positions that moved, and the corridors whose
//! benchmark folds are no longer comparable.

use super::*;

/// What changed in one corridor, from which the benchmark folds follow.
#[derive(Debug, Default)]
pub(super) struct CorridorChange {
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
pub(super) struct MoveTally {
    gained: u64,
    lost: u64,
    /// (frame index, |Δposition|) of the moved frames, in index order.
    moved: Vec<(usize, f64)>,
}

pub(super) fn journey_fields(a: &ReleasedJourney, b: &ReleasedJourney) -> Vec<&'static str> {
    differing!(a, b;
        corridor,
        pass,
        device,
        volunteer,
        manifest_sha256,
        video_sha256,
        wheel_sha256,
        offset_s ~ PARAMETER_TOLERANCE,
        offset_source,
        drift_ppm ~ PARAMETER_TOLERANCE,
        scale ~ PARAMETER_TOLERANCE,
    )
}

pub(super) fn frame_fields(a: &ReleasedFrame, b: &ReleasedFrame) -> Vec<&'static str> {
    differing!(a, b;
        sha256,
        pts_s ~ PTS_TOLERANCE_S,
        position_m ~ POSITION_TOLERANCE_M,
        uncertainty_m ~ POSITION_TOLERANCE_M,
        status,
    )
}

pub(super) fn frames_by_index<'m>(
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

pub(super) fn diff_rsm(a: &Manifest, b: &Manifest, diff: &mut ReleaseDiff) {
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
    let (journeys_a, journeys_b) = by_id_in_both(
        (a, b),
        journeys_of,
        |j| j.record_id.as_str(),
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
                journeys.compared(&journey_fields(ja, jb), || id.to_owned());
                let names = (a.name.as_str(), b.name.as_str());
                if let Some(moves_of_journey) =
                    diff_journey(id, ja, jb, names, notes, &mut frames, &mut corridors)
                {
                    moves.push(moves_of_journey);
                }
            }
            (None, None) => unreachable!("pair_up yields keys of either side"),
        }
    }

    let corridor_lengths = surveyed_length_changes(a, b, &mut corridors);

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
    diff.benchmarks = rsm_benchmarks(a, b, &corridors);
}

/// A journey in both releases compared, frame by frame; `names` are the two releases' names.
/// Counts the changes against the journey's corridors (both, when it changed corridor) and
/// returns its moved positions, if any.
fn diff_journey(
    id: &str,
    ja: &ReleasedJourney,
    jb: &ReleasedJourney,
    names: (&str, &str),
    notes: &mut Vec<String>,
    frames: &mut Tally,
    corridors: &mut BTreeMap<String, CorridorChange>,
) -> Option<JourneyMoves> {
    // A journey that changed corridor counts against both.
    let mut touched: Vec<&str> = vec![&ja.corridor, &jb.corridor];
    touched.dedup();
    let mut change = CorridorChange::default();
    if journey_fields(ja, jb).contains(&"device") {
        change.devices_changed += 1;
    }
    let mut tally = MoveTally::default();
    let frames_a = frames_by_index(ja, names.0, notes);
    let frames_b = frames_by_index(jb, names.1, notes);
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
    journey_moves(id, ja, jb, &tally)
}

/// The surveyed corridor lengths that differ between the releases, also marked in `corridors`.
fn surveyed_length_changes(
    a: &Manifest,
    b: &Manifest,
    corridors: &mut BTreeMap<String, CorridorChange>,
) -> Vec<CorridorLengthChange> {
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
    corridor_lengths
}

pub(super) fn journey_moves(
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

pub(super) fn rsm_counts(journeys: &[ReleasedJourney]) -> Counts {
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

/// The fold names of an RSM benchmark per corridor, as the export lays them out.
pub(super) fn folds_by_corridor(
    manifest: &Manifest,
    benchmark: BenchmarkId,
) -> BTreeMap<String, BTreeSet<String>> {
    let mut by_corridor: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    // Both manifests are RSM releases here, so the layout cannot be refused.
    for fold in benchmarks::fold_layout(manifest, benchmark, 0).unwrap_or_default() {
        by_corridor
            .entry(fold.group.unwrap_or_default())
            .or_default()
            .insert(fold.name);
    }
    by_corridor
}

pub(super) fn rsm_benchmarks(
    a: &Manifest,
    b: &Manifest,
    corridors: &BTreeMap<String, CorridorChange>,
) -> BenchmarkChanges {
    let mut changes = BenchmarkChanges::default();
    let benchmarks = [
        affected_folds(
            BenchmarkId::RsmLoo,
            folds_by_corridor(a, BenchmarkId::RsmLoo),
            folds_by_corridor(b, BenchmarkId::RsmLoo),
            corridors,
            CorridorChange::touches_loo,
            false,
        ),
        affected_folds(
            BenchmarkId::RsmCrossDevice,
            folds_by_corridor(a, BenchmarkId::RsmCrossDevice),
            folds_by_corridor(b, BenchmarkId::RsmCrossDevice),
            corridors,
            CorridorChange::touches_cross_device,
            true,
        ),
        affected_folds(
            BenchmarkId::RsmCrossDeviceFolds,
            folds_by_corridor(a, BenchmarkId::RsmCrossDeviceFolds),
            folds_by_corridor(b, BenchmarkId::RsmCrossDeviceFolds),
            corridors,
            CorridorChange::touches_cross_device,
            true,
        ),
        affected_folds(
            BenchmarkId::RsmDbSize,
            folds_by_corridor(a, BenchmarkId::RsmDbSize),
            folds_by_corridor(b, BenchmarkId::RsmDbSize),
            corridors,
            CorridorChange::touches_loo,
            false,
        ),
        path_id_affected(a, b, corridors),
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

/// The folds of `rsm-path-id` that changed: every fold's database holds every corridor, so a
/// change to any corridor affects all of them.
fn path_id_affected(
    a: &Manifest,
    b: &Manifest,
    corridors: &BTreeMap<String, CorridorChange>,
) -> AffectedBenchmark {
    let names = |m: &Manifest| -> BTreeSet<String> {
        benchmarks::fold_layout(m, BenchmarkId::RsmPathId, 0)
            .unwrap_or_default()
            .into_iter()
            .map(|f| f.name)
            .collect()
    };
    let (in_a, in_b) = (names(a), names(b));
    let mut reasons: Vec<String> = corridors
        .iter()
        .filter(|(_, change)| change.touches_loo())
        .map(|(corridor, change)| format!("{corridor}: {}", change.reason(false)))
        .collect();
    let only_a = in_a.difference(&in_b).count() as u64;
    let only_b = in_b.difference(&in_a).count() as u64;
    if only_a > 0 {
        reasons.push(format!(
            "{} only in the older release",
            plural(only_a, "fold", "folds")
        ));
    }
    if only_b > 0 {
        reasons.push(format!(
            "{} only in the newer release",
            plural(only_b, "fold", "folds")
        ));
    }
    let all: Vec<String> = in_a.union(&in_b).cloned().collect();
    let (folds, fold_groups) = if reasons.is_empty() {
        (Vec::new(), Vec::new())
    } else {
        let group = FoldGroup {
            group: "every corridor".into(),
            affected: all.len(),
            total: all.len(),
        };
        (all, vec![group])
    };
    AffectedBenchmark {
        benchmark: BenchmarkId::RsmPathId.to_string(),
        folds,
        fold_groups,
        reasons,
    }
}

/// The folds of an RSM benchmark that changed. Every fold of a corridor uses the rest of the
/// corridor as its database, so a change anywhere in a corridor affects all of its folds, and
/// a fold in only one release means the corridor changed. No folds means comparable.
pub(super) fn affected_folds(
    benchmark: BenchmarkId,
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
        benchmark: benchmark.to_string(),
        folds,
        fold_groups: groups,
        reasons,
    }
}
