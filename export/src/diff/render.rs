//! The text report of a diff (`curator release diff` without `--json`).

use super::*;

/// The human report: header, record changes, ground truth, counts, benchmarks.
pub fn render_text(d: &ReleaseDiff) -> String {
    let mut out = String::new();
    // Writing to a String cannot fail.
    let _ = write_report(d, &mut out);
    out
}

pub(super) fn write_report(d: &ReleaseDiff, out: &mut String) -> std::fmt::Result {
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
    if !d.withdrawn.is_empty() {
        writeln!(
            out,
            "withdrawn: {} record(s) left out because their volunteers withdrew their consent: {}",
            d.withdrawn.len(),
            id_list(&d.withdrawn, d.withdrawn.len() as u64)
        )?;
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

pub(super) fn write_ground_truth(d: &ReleaseDiff, out: &mut String) -> std::fmt::Result {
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

pub(super) fn alignment_summary(journey: &JourneyMoves) -> String {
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

pub(super) fn id_list(ids: &[String], count: u64) -> String {
    let shown: Vec<&str> = ids.iter().take(TEXT_IDS).map(String::as_str).collect();
    let more = count.saturating_sub(shown.len() as u64);
    if more == 0 {
        shown.join(" ")
    } else {
        format!("{} ... and {more} more", shown.join(" "))
    }
}

/// `C3 (all 10 folds)`, `ST-SG`, `all folds`.
pub(super) fn fold_summary(benchmark: &AffectedBenchmark) -> String {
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
