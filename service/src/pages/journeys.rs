//! A journey's page: its facts, its alignment in numbers and as a plot (with the plot said in
//! words), and the alignment's findings. Maintainers see every journey, a volunteer only theirs.

use std::collections::BTreeMap;

use axum::extract::{Path, State};
use curator_ops::review::{self, JourneyView};
use curator_schema::{Role, StoredAlignment, StoredFinding, StoredFrame, StoredJourney, TokenInfo};
use curator_validate::journey_plot;
use maud::{Markup, html};

use super::layout::{self, Nav, counted};
use super::{PageError, PageResult, Viewer};
use crate::AppState;

/// The status of a frame that has a position.
const PLACED: &str = "ok";

/// The answer for a journey the viewer may not see: another volunteer's reads as unknown.
fn unknown(viewer: &TokenInfo, id: &str) -> PageError {
    PageError::not_found(viewer, format!("There is no journey {id}."))
}

fn title_of(journey: &StoredJourney) -> String {
    format!(
        "{} pass {} (journey {})",
        journey.fields.corridor, journey.fields.pass, journey.journey_id
    )
}

fn placed(alignment: &StoredAlignment) -> usize {
    alignment
        .frames
        .iter()
        .filter(|(_, status)| status == PLACED)
        .count()
}

/// What the plot shows, in words.
fn plot_alt(journey: &StoredJourney, alignment: &StoredAlignment) -> String {
    format!(
        "Alignment of {} pass {}: {} of {} frames placed, offset {:.2} s {}",
        journey.fields.corridor,
        journey.fields.pass,
        placed(alignment),
        alignment.frames.len(),
        alignment.offset_s,
        alignment.offset_source
    )
}

/// The stored wheel samples as the plot's `(t_unix_s, distance_m)` points, streamed from the
/// store.
async fn wheel_points(state: &AppState, journey_id: i64) -> Result<Vec<(f64, f64)>, PageError> {
    let mut points = Vec::new();
    state
        .curation()
        .reader()
        .wheel_samples(journey_id, |s| {
            points.push((s.t_unix_ns as f64 / 1e9, s.distance_m));
        })
        .await?;
    Ok(points)
}

/// A frame status in words.
fn status_words(status: &str) -> &str {
    match status {
        PLACED => "placed",
        "before-log" => "before the wheel log starts",
        "after-log" => "after the wheel log ends",
        "in-gap" => "in a gap of the wheel log",
        other => other,
    }
}

fn frame_range(first: Option<usize>, last: Option<usize>) -> String {
    match (first, last) {
        (Some(a), Some(b)) if a == b => format!("frame {a}"),
        (Some(a), Some(b)) => format!("frames {a}–{b}"),
        (Some(a), None) => format!("from frame {a}"),
        (None, Some(b)) => format!("up to frame {b}"),
        (None, None) => "whole journey".to_owned(),
    }
}

/// Frames shown per flagged span, at most.
const FRAMES_PER_SPAN: usize = 4;

/// A few frames of each finding's span (its first, its last and evenly between), for the
/// findings that name frames.
fn flagged_frames<'a>(
    journey: &'a StoredJourney,
    alignment: &'a StoredAlignment,
) -> Vec<(&'a StoredFinding, Vec<&'a StoredFrame>)> {
    alignment
        .findings
        .iter()
        .filter(|f| f.first_frame.is_some() || f.last_frame.is_some())
        .filter_map(|f| {
            let first = f.first_frame.unwrap_or(0);
            let last = f.last_frame.unwrap_or(usize::MAX);
            let span: Vec<&StoredFrame> = journey
                .frames
                .iter()
                .filter(|frame| (first..=last).contains(&frame.index))
                .collect();
            if span.is_empty() {
                return None;
            }
            let shown = span.len().min(FRAMES_PER_SPAN);
            let picked = (0..shown)
                .map(|i| {
                    span[if shown == 1 {
                        0
                    } else {
                        i * (span.len() - 1) / (shown - 1)
                    }]
                })
                .collect();
            Some((f, picked))
        })
        .collect()
}

/// A journey's alignment in numbers, as a plot (linked at full size), its findings and (for
/// maintainers, `frames`) the frames at the flagged spans: the journey page and the journey's
/// review show the same.
pub(super) fn alignment_section(
    journey: &StoredJourney,
    alignment: Option<&StoredAlignment>,
    frames: bool,
) -> Markup {
    let mut by_status: BTreeMap<&str, usize> = BTreeMap::new();
    for (_, status) in alignment.iter().flat_map(|a| &a.frames) {
        *by_status.entry(status.as_str()).or_default() += 1;
    }
    html! {
        h2 { "Alignment" }
        @match alignment {
            None => { p { "This journey has not been aligned yet." } }
            Some(alignment) => {
                p {
                    (placed(alignment)) " of " (alignment.frames.len()) " frames placed on the "
                    "wheel log. Offset " (format!("{:.3}", alignment.offset_s)) " s (phone "
                    "clock minus wheel clock), " (alignment.offset_source) ", confidence "
                    (format!("{:.2}", alignment.confidence)) "; drift "
                    (format!("{:.1}", alignment.drift_ppm)) " ppm; distance scale "
                    (format!("{:.3}", alignment.scale)) "."
                }
                table {
                    caption { "Frames by alignment status" }
                    thead {
                        tr { th scope="col" { "Status" } th scope="col" { "Frames" } }
                    }
                    tbody {
                        @for (status, n) in &by_status {
                            tr { th scope="row" { (status_words(status)) } td.num data-label="Frames" { (n) } }
                        }
                    }
                }
                figure {
                    a href={ "/journeys/" (journey.journey_id) "/plot.svg" } {
                        img.plot src={ "/journeys/" (journey.journey_id) "/plot.svg" }
                            width="960" height="580" alt=(plot_alt(journey, alignment));
                    }
                    figcaption {
                        "Wheel distance over wheel-clock time, each frame marked where it was "
                        "placed (green) or left without a position (red), the walking speed "
                        "below, and the spans findings flag shaded. Open it for the full size."
                    }
                }
                h3 { "Findings" }
                @if alignment.findings.is_empty() {
                    p { "The alignment checks found nothing." }
                } @else {
                    table {
                        caption { (alignment.findings.len()) " findings of the alignment" }
                        thead {
                            tr {
                                th scope="col" { "Severity" }
                                th scope="col" { "Code" }
                                th scope="col" { "Frames" }
                                th scope="col" { "Message" }
                            }
                        }
                        tbody {
                            @for f in &alignment.findings {
                                tr {
                                    td class=(f.severity) data-label="Severity" { (f.severity) }
                                    td data-label="Code" { code { (f.code) } }
                                    td data-label="Frames" { (frame_range(f.first_frame, f.last_frame)) }
                                    td data-label="Message" { (f.message) }
                                }
                            }
                        }
                    }
                    @let spans = flagged_frames(journey, alignment);
                    @if frames && !spans.is_empty() {
                        h3 { "Frames at the flagged spans" }
                        @for (f, picked) in &spans {
                            figure {
                                ul.tiles {
                                    @for frame in picked {
                                        li.tile {
                                            a href={ "/files/" (frame.sha256.to_hex()) } {
                                                img src={ "/thumbs/" (frame.sha256.to_hex()) } loading="lazy" width="160"
                                                    alt={ "frame " (frame.index) " at " (format!("{:.2}", frame.pts_s)) " s" };
                                            }
                                            p.hint { "frame " (frame.index) " · " (format!("{:.2}", frame.pts_s)) " s" }
                                        }
                                    }
                                }
                                figcaption {
                                    code { (f.code) } ", " (frame_range(f.first_frame, f.last_frame)) ": "
                                    (counted(picked.len(), "frame", "frames")) " of the span"
                                }
                            }
                        }
                    }
                }
            }
        }
    }
}

/// `GET /journeys`: every journey a maintainer may see (a volunteer: their own), with its
/// corridor, pass, device, alignment and findings.
pub(super) async fn list(Viewer(viewer): Viewer, State(state): State<AppState>) -> PageResult {
    let maintainer = viewer.role == Role::Maintainer;
    let journeys: Vec<_> = state
        .curation()
        .reader()
        .list_journeys()
        .await?
        .into_iter()
        .filter(|j| maintainer || j.volunteer == viewer.name)
        .collect();
    let body = html! {
        p { (counted(journeys.len(), "journey", "journeys")) @if !maintainer { " of yours" } "." }
        @if !journeys.is_empty() {
            ul.cards {
                @for j in &journeys {
                    li {
                        a href={ "/journeys/" (j.journey_id) } { strong { (j.corridor) " pass " (j.pass) } }
                        " · " (j.device) " · " (j.volunteer)
                        p {
                            (counted(j.frame_count, "frame", "frames")) "; "
                            @match (j.offset_s, &j.offset_source) {
                                (Some(offset), Some(source)) => { "aligned, offset " (format!("{offset:.2}")) " s (" (source) ")" }
                                _ => { strong { "not aligned yet" } }
                            }
                            "; " (counted(j.findings, "finding", "findings"))
                        }
                        @if maintainer {
                            @if let Some(c) = j.contribution_id {
                                p.hint { a href={ "/review/" (c) } { "Review contribution " (c) } }
                            }
                        }
                    }
                }
            }
        }
    };
    Ok(layout::ok(layout::page(
        Some(&viewer),
        Nav::Journeys,
        "Journeys",
        body,
    )))
}

/// `GET /journeys/{id}`.
pub(super) async fn page(
    Viewer(viewer): Viewer,
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> PageResult {
    let JourneyView {
        journey,
        alignment,
        contribution,
    } = review::journey_view(state.curation(), &(&viewer).into(), &id)
        .await?
        .ok_or_else(|| unknown(&viewer, &id))?;
    let maintainer = viewer.role == Role::Maintainer;
    let fields = &journey.fields;
    let wheel_span = journey.wheel.span();
    let body = html! {
        h2 { "Journey" }
        dl.facts {
            dt { "Corridor" } dd { (fields.corridor) }
            dt { "Pass" } dd { (fields.pass) }
            dt { "Device" } dd { (fields.device) }
            dt { "Volunteer" } dd { (fields.volunteer) }
            dt { "Consent" } dd { (fields.consent.as_deref().unwrap_or("none recorded")) }
            dt { "Frames" } dd { (journey.frames.len()) }
            dt { "Wheel samples" } dd {
                (journey.wheel.samples)
                @if let Some((seconds, metres)) = wheel_span {
                    " over " (format!("{seconds:.1}")) " s, " (format!("{metres:.2}")) " m"
                }
            }
            @if let Some(notes) = &fields.notes {
                dt { "Notes" } dd { (notes) }
            }
            @if let Some(c) = &contribution {
                dt { "Contribution" } dd {
                    @if maintainer {
                        a href={ "/review/" (c.contribution_id) } { (c.contribution_id) }
                    } @else {
                        (c.contribution_id)
                    }
                    ", " (c.state.as_str())
                    @if let Some(reason) = &c.reason { " (" (reason) ")" }
                }
            }
        }

        (alignment_section(&journey, alignment.as_ref(), maintainer))
    };
    Ok(layout::ok(layout::page(
        Some(&viewer),
        Nav::None,
        &title_of(&journey),
        body,
    )))
}

/// `GET /journeys/{id}/plot.svg`: the alignment plot.
pub(super) async fn plot(
    Viewer(viewer): Viewer,
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> PageResult {
    let (journey, alignment) = review::aligned_journey(state.curation(), &(&viewer).into(), &id)
        .await?
        .ok_or_else(|| unknown(&viewer, &id))?;
    let Some(alignment) = alignment else {
        return Err(PageError::not_found(
            &viewer,
            format!("Journey {id} has not been aligned yet, so it has no plot."),
        ));
    };
    let wheel = wheel_points(&state, journey.journey_id).await?;
    let title = title_of(&journey);
    let svg =
        tokio::task::spawn_blocking(move || journey_plot::render_svg(&title, &wheel, &alignment))
            .await
            .map_err(PageError::internal)?;
    Ok(layout::svg(svg))
}

#[cfg(test)]
mod tests {
    use curator_schema::{JourneyFields, Sha256, StoredPosition, WheelExtent};

    use super::*;

    fn journey(frames: usize) -> StoredJourney {
        StoredJourney {
            journey_id: 7,
            fields: JourneyFields {
                corridor: "C3".into(),
                pass: 2,
                device: "nexus4".into(),
                volunteer: "v07".into(),
                consent: None,
                notes: None,
                source_path: "C3-P02".into(),
                video_start_unix_ns: 0,
                start_rule: "creation-time-is-start".into(),
                start_uncertainty_s: 1.0,
                clock_offset_s: None,
                sync_events: "[]".into(),
            },
            manifest_sha256: Sha256::of_bytes(b"manifest"),
            video_sha256: None,
            wheel_sha256: Sha256::of_bytes(b"wheel"),
            wheel_metadata: Vec::new(),
            wheel: WheelExtent {
                samples: 0,
                first: None,
                last: None,
            },
            frames: (0..frames)
                .map(|index| StoredFrame {
                    index,
                    pts_s: index as f64 / 10.0,
                    sha256: Sha256::of_bytes(&index.to_le_bytes()),
                    motion_energy: None,
                })
                .collect(),
        }
    }

    fn finding(code: &str, first: Option<usize>, last: Option<usize>) -> StoredFinding {
        StoredFinding {
            code: code.into(),
            severity: "warning".into(),
            message: "m".into(),
            first_frame: first,
            last_frame: last,
        }
    }

    #[test]
    fn the_frames_of_each_flagged_span_are_shown_to_maintainers() {
        let journey = journey(100);
        let alignment = StoredAlignment {
            offset_s: 0.0,
            offset_source: "estimated".into(),
            drift_ppm: 0.0,
            confidence: 1.0,
            scale: 1.0,
            residuals_s: Vec::new(),
            frames: journey
                .frames
                .iter()
                .map(|f| {
                    let position = StoredPosition {
                        index: f.index,
                        t_wheel_unix_s: f.pts_s,
                        position_m: Some(f.pts_s),
                        uncertainty_m: None,
                    };
                    (position, PLACED.to_owned())
                })
                .collect(),
            findings: vec![
                finding("speed-implausible", Some(10), Some(19)),
                finding("frame-stalled", Some(42), Some(42)),
                finding("offset-uncertain", None, None),
            ],
        };
        let spans = flagged_frames(&journey, &alignment);
        let shown: Vec<(&str, Vec<usize>)> = spans
            .iter()
            .map(|(f, frames)| (f.code.as_str(), frames.iter().map(|f| f.index).collect()))
            .collect();
        assert_eq!(
            shown,
            [
                ("speed-implausible", vec![10, 13, 16, 19]),
                ("frame-stalled", vec![42])
            ],
            "the first, the last and evenly between; a finding of the whole journey has none"
        );

        let html = alignment_section(&journey, Some(&alignment), true).into_string();
        assert!(
            html.contains("<h3>Frames at the flagged spans</h3>"),
            "{html}"
        );
        let thumb = format!("src=\"/thumbs/{}\"", journey.frames[13].sha256.to_hex());
        assert!(html.contains(&thumb), "{html}");
        assert!(html.contains("alt=\"frame 13 at 1.30 s\""), "{html}");
        assert!(
            html.contains("frames 10–19: 4 frames of the span"),
            "{html}"
        );
        // A volunteer's page shows the findings, not the maintainers' previews.
        let html = alignment_section(&journey, Some(&alignment), false).into_string();
        assert!(!html.contains("/thumbs/"), "{html}");
        assert!(html.contains("speed-implausible"), "{html}");
    }
}
