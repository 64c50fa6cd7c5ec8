//! The alignment plot of a journey, as SVG: the wheel's distance over wheel-clock time with every
//! frame's aligned time marked (green placed, red without a position), the walking speed below,
//! and the spans that findings flag shaded. Plain SVG text, so that the command line writes it
//! to a file and the service can inline it in a page.

use std::fmt::Write as _;

use curator_schema::StoredAlignment;
use curator_schema::svg::escape;

const WIDTH: f64 = 960.0;
const HEIGHT: f64 = 580.0;
const LEFT: f64 = 70.0;
const RIGHT: f64 = 20.0;
const TOP: f64 = 40.0;
/// Height of the distance panel and of the speed panel.
const DISTANCE_PANEL: f64 = 300.0;
const SPEED_TOP: f64 = TOP + DISTANCE_PANEL + 60.0;
const SPEED_PANEL: f64 = 120.0;
/// Walking speed above which SPEC §5 flags a journey, m/s.
const SPEED_LIMIT: f64 = 2.5;

/// Renders the plot. `wheel` holds the log's `(t_unix_s, distance_m)` samples in time order.
pub fn render_svg(title: &str, wheel: &[(f64, f64)], alignment: &StoredAlignment) -> String {
    let frame_times: Vec<f64> = alignment
        .frames
        .iter()
        .map(|(p, _)| p.t_wheel_unix_s)
        .collect();
    let speeds = speed_series(wheel, 0.5);
    let scale = Scale::new(wheel, alignment, &frame_times, &speeds);

    let mut svg = String::new();
    heading(&mut svg, title, alignment);
    // Flagged spans first, so that the curves draw over them.
    flagged_spans(&mut svg, &scale, alignment, &frame_times);
    panels(&mut svg);
    distance_grid(&mut svg, &scale);
    speed_axis(&mut svg, &scale);
    time_axis(&mut svg, &scale);
    curves(&mut svg, &scale, wheel, alignment, &speeds);
    legend(&mut svg);
    svg.push_str("</svg>\n");
    svg
}

/// The ranges the plot spans and the mapping from data to picture coordinates.
struct Scale {
    /// First and last wheel-clock time, Unix seconds.
    t0: f64,
    t1: f64,
    /// Smallest and largest distance, metres.
    d_min: f64,
    d_max: f64,
    /// Largest speed either way, m/s.
    v_max: f64,
}

/// Width of the two panels.
const PLOT_WIDTH: f64 = WIDTH - LEFT - RIGHT;

impl Scale {
    fn new(
        wheel: &[(f64, f64)],
        alignment: &StoredAlignment,
        frame_times: &[f64],
        speeds: &[(f64, f64)],
    ) -> Self {
        let all_times = wheel
            .iter()
            .map(|(t, _)| *t)
            .chain(frame_times.iter().copied());
        let (mut t0, mut t1) = all_times.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), t| {
            (lo.min(t), hi.max(t))
        });
        if !t0.is_finite() || !t1.is_finite() {
            t0 = 0.0;
            t1 = 1.0;
        }
        if t1 - t0 < 1e-6 {
            t1 = t0 + 1.0;
        }
        let d_max = wheel
            .iter()
            .map(|(_, d)| *d)
            .chain(alignment.frames.iter().filter_map(|(p, _)| p.position_m))
            .fold(1.0_f64, f64::max);
        let d_min = wheel.iter().map(|(_, d)| *d).fold(0.0_f64, f64::min);
        let v_max = speeds
            .iter()
            .map(|(_, v)| v.abs())
            .fold(SPEED_LIMIT * 1.2, f64::max);
        Self {
            t0,
            t1,
            d_min,
            d_max,
            v_max,
        }
    }

    fn x(&self, t: f64) -> f64 {
        LEFT + (t - self.t0) / (self.t1 - self.t0) * PLOT_WIDTH
    }

    fn y_distance(&self, d: f64) -> f64 {
        TOP + DISTANCE_PANEL - (d - self.d_min) / (self.d_max - self.d_min) * DISTANCE_PANEL
    }

    fn y_speed(&self, v: f64) -> f64 {
        SPEED_TOP + SPEED_PANEL / 2.0 - v / self.v_max * (SPEED_PANEL / 2.0)
    }
}

/// The document's opening, its title and the headline with the alignment's figures.
fn heading(svg: &mut String, title: &str, alignment: &StoredAlignment) {
    let _ = writeln!(
        svg,
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" viewBox="0 0 {WIDTH} {HEIGHT}" font-family="sans-serif" font-size="12">"##
    );
    let _ = writeln!(svg, r##"<title>{}</title>"##, escape(title));
    let _ = writeln!(
        svg,
        r##"<rect width="100%" height="100%" fill="#ffffff"/>"##
    );
    let _ = writeln!(
        svg,
        r##"<text x="{LEFT}" y="22" font-size="15" font-weight="bold">{} — offset {:.3} s ({}), drift {:.1} ppm, scale {:.4}</text>"##,
        escape(title),
        alignment.offset_s,
        escape(&alignment.offset_source),
        alignment.drift_ppm,
        alignment.scale
    );
}

/// A shaded span over both panels for each finding that names its frames.
fn flagged_spans(
    svg: &mut String,
    scale: &Scale,
    alignment: &StoredAlignment,
    frame_times: &[f64],
) {
    for finding in &alignment.findings {
        let (Some(first), Some(last)) = (finding.first_frame, finding.last_frame) else {
            continue;
        };
        let (Some(start), Some(end)) = (frame_times.get(first), frame_times.get(last)) else {
            continue;
        };
        let colour = if finding.severity == "error" {
            "#f4b4b4"
        } else {
            "#f7e2a6"
        };
        let _ = writeln!(
            svg,
            r##"<rect x="{:.1}" y="{TOP}" width="{:.1}" height="{:.1}" fill="{colour}" opacity="0.7"><title>{}: {}</title></rect>"##,
            scale.x(*start),
            (scale.x(*end) - scale.x(*start)).max(2.0),
            SPEED_TOP + SPEED_PANEL - TOP,
            escape(&finding.code),
            escape(&finding.message)
        );
    }
}

/// The frames of the two panels and their names.
fn panels(svg: &mut String) {
    for (top, height, label) in [
        (TOP, DISTANCE_PANEL, "distance (m)"),
        (SPEED_TOP, SPEED_PANEL, "speed (m/s)"),
    ] {
        let _ = writeln!(
            svg,
            r##"<rect x="{LEFT}" y="{top}" width="{PLOT_WIDTH}" height="{height}" fill="none" stroke="#444"/>"##
        );
        let _ = writeln!(
            svg,
            r##"<text x="14" y="{:.1}" transform="rotate(-90 14 {:.1})" text-anchor="middle">{label}</text>"##,
            top + height / 2.0,
            top + height / 2.0
        );
    }
}

/// Distance grid at a round step: 1, 2 or 5 times a power of ten, at most six lines.
fn distance_grid(svg: &mut String, scale: &Scale) {
    let (d_min, d_max) = (scale.d_min, scale.d_max);
    let span = d_max - d_min;
    let step_m = [0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0]
        .into_iter()
        .find(|step| span / step <= 6.0)
        .unwrap_or(1000.0);
    let mut d = (d_min / step_m).ceil() * step_m;
    while d <= d_max + 1e-9 {
        let label = if step_m < 1.0 {
            format!("{d:.1}")
        } else {
            format!("{d:.0}")
        };
        let _ = writeln!(
            svg,
            r##"<line x1="{LEFT}" x2="{:.1}" y1="{:.1}" y2="{:.1}" stroke="#ddd"/><text x="{:.1}" y="{:.1}" text-anchor="end">{label}</text>"##,
            LEFT + PLOT_WIDTH,
            scale.y_distance(d),
            scale.y_distance(d),
            LEFT - 6.0,
            scale.y_distance(d) + 4.0
        );
        d += step_m;
    }
}

/// Speed labels: zero, the limit, and the panel's ends unless they would crowd the limit; and
/// the limit's line.
fn speed_axis(svg: &mut String, scale: &Scale) {
    let v_max = scale.v_max;
    let mut speed_labels = vec![-v_max, 0.0, SPEED_LIMIT];
    if v_max - SPEED_LIMIT > 0.8 {
        speed_labels.push(v_max);
    }
    for v in speed_labels {
        let _ = writeln!(
            svg,
            r##"<text x="{:.1}" y="{:.1}" text-anchor="end">{v:.1}</text>"##,
            LEFT - 6.0,
            scale.y_speed(v) + 4.0
        );
    }
    let _ = writeln!(
        svg,
        r##"<line x1="{LEFT}" x2="{:.1}" y1="{:.1}" y2="{:.1}" stroke="#c00" stroke-dasharray="4 3"><title>2.5 m/s</title></line>"##,
        LEFT + PLOT_WIDTH,
        scale.y_speed(SPEED_LIMIT),
        scale.y_speed(SPEED_LIMIT)
    );
}

/// Time ticks under the speed panel, in seconds from the first time, and the axis's name.
fn time_axis(svg: &mut String, scale: &Scale) {
    let t0 = scale.t0;
    let seconds = scale.t1 - t0;
    let step = [1.0, 2.0, 5.0, 10.0, 20.0, 30.0, 60.0, 120.0, 300.0]
        .into_iter()
        .find(|s| seconds / s <= 12.0)
        .unwrap_or(600.0);
    let mut tick = 0.0;
    while tick <= seconds + 1e-9 {
        let tx = scale.x(t0 + tick);
        let _ = writeln!(
            svg,
            r##"<line x1="{tx:.1}" x2="{tx:.1}" y1="{:.1}" y2="{:.1}" stroke="#444"/><text x="{tx:.1}" y="{:.1}" text-anchor="middle">{tick:.0}</text>"##,
            SPEED_TOP + SPEED_PANEL,
            SPEED_TOP + SPEED_PANEL + 5.0,
            SPEED_TOP + SPEED_PANEL + 18.0
        );
        tick += step;
    }
    let _ = writeln!(
        svg,
        r##"<text x="{:.1}" y="{:.1}" text-anchor="middle">seconds on the wheel clock from {t0:.3} (Unix)</text>"##,
        LEFT + PLOT_WIDTH / 2.0,
        HEIGHT - 10.0
    );
}

/// The wheel log, the frames on it and the speed.
fn curves(
    svg: &mut String,
    scale: &Scale,
    wheel: &[(f64, f64)],
    alignment: &StoredAlignment,
    speeds: &[(f64, f64)],
) {
    let points = polyline(
        wheel
            .iter()
            .map(|(t, d)| (scale.x(*t), scale.y_distance(*d))),
    );
    let _ = writeln!(
        svg,
        r##"<polyline points="{points}" fill="none" stroke="#1f5fbf" stroke-width="1.5"><title>wheel log</title></polyline>"##
    );
    // Frames: a dot on the curve when placed, a red mark on the axis when not.
    for (position, status) in &alignment.frames {
        match position.position_m {
            Some(d) if status == "ok" => {
                let _ = writeln!(
                    svg,
                    r##"<circle cx="{:.1}" cy="{:.1}" r="1.2" fill="#2a9d3a"/>"##,
                    scale.x(position.t_wheel_unix_s),
                    scale.y_distance(d)
                );
            }
            _ => {
                let _ = writeln!(
                    svg,
                    r##"<line x1="{0:.1}" x2="{0:.1}" y1="{1:.1}" y2="{2:.1}" stroke="#d62828"><title>frame {3}: {4}</title></line>"##,
                    scale.x(position.t_wheel_unix_s),
                    TOP + DISTANCE_PANEL - 10.0,
                    TOP + DISTANCE_PANEL,
                    position.index,
                    escape(status)
                );
            }
        }
    }
    let points = polyline(speeds.iter().map(|(t, v)| (scale.x(*t), scale.y_speed(*v))));
    let _ = writeln!(
        svg,
        r##"<polyline points="{points}" fill="none" stroke="#7a3db8" stroke-width="1.2"><title>speed</title></polyline>"##
    );
}

/// The legend between the two panels.
fn legend(svg: &mut String) {
    let legend_y = TOP + DISTANCE_PANEL + 30.0;
    let _ = writeln!(
        svg,
        r##"<g transform="translate({LEFT} {legend_y})"><line x1="0" x2="20" y1="0" y2="0" stroke="#1f5fbf" stroke-width="2"/><text x="26" y="4">wheel distance</text><circle cx="150" cy="0" r="3" fill="#2a9d3a"/><text x="158" y="4">frame with a position</text><line x1="320" x2="320" y1="-6" y2="6" stroke="#d62828" stroke-width="2"/><text x="328" y="4">frame without (before/after the log, in a gap)</text><rect x="640" y="-6" width="14" height="12" fill="#f7e2a6"/><text x="660" y="4">flagged span</text></g>"##
    );
}

/// Speed from the distance samples, each sample against the one `window_s` earlier, which keeps
/// per-tick logs (a step of one tick at a time) from looking like spikes.
/// A polyline's `points`, to a tenth of a pixel, leaving out a point that lands where the one
/// before it did: a long wheel log (a million rows, hours standing still) has far more samples
/// than the picture has pixels, and repeating a point draws nothing.
fn polyline(points: impl Iterator<Item = (f64, f64)>) -> String {
    let mut text = String::new();
    let mut last = String::new();
    let mut point = String::new();
    for (x, y) in points {
        point.clear();
        let _ = write!(point, "{x:.1},{y:.1} ");
        if point != last {
            text.push_str(&point);
            std::mem::swap(&mut point, &mut last);
        }
    }
    text
}

fn speed_series(wheel: &[(f64, f64)], window_s: f64) -> Vec<(f64, f64)> {
    let mut speeds = Vec::new();
    let mut start = 0;
    for (i, &(t, d)) in wheel.iter().enumerate() {
        while start < i && t - wheel[start].0 > window_s {
            start += 1;
        }
        let (t_prev, d_prev) = wheel[start.saturating_sub(1).min(i)];
        if t - t_prev > 1e-9 {
            speeds.push((t, (d - d_prev) / (t - t_prev)));
        }
    }
    speeds
}

#[cfg(test)]
mod tests {
    use super::*;
    use curator_schema::{StoredFinding, StoredPosition};

    #[test]
    fn plot_marks_frames_spans_and_escapes_text() {
        let wheel: Vec<(f64, f64)> = (0..=100)
            .map(|i| (100.0 + f64::from(i) * 0.1, f64::from(i) * 0.12))
            .collect();
        let frames = (0..30)
            .map(|i| {
                let t = 99.5 + f64::from(i) * 0.4;
                let placed = (100.0..=110.0).contains(&t);
                (
                    StoredPosition {
                        index: i as usize,
                        t_wheel_unix_s: t,
                        position_m: placed.then_some((t - 100.0) * 1.2),
                        uncertainty_m: placed.then_some(0.1),
                    },
                    if placed {
                        "ok"
                    } else if t < 100.0 {
                        "before-log"
                    } else {
                        "after-log"
                    }
                    .to_string(),
                )
            })
            .collect();
        let alignment = StoredAlignment {
            offset_s: 2.5,
            offset_source: "given".into(),
            drift_ppm: 0.0,
            confidence: 1.0,
            scale: 1.0,
            residuals_s: vec![],
            frames,
            findings: vec![StoredFinding {
                code: "too-fast".into(),
                severity: "warning".into(),
                message: "speed <3 m/s> & more".into(),
                first_frame: Some(5),
                last_frame: Some(9),
            }],
        };
        let svg = render_svg("C3 <test>", &wheel, &alignment);
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains("C3 &lt;test&gt;"));
        assert!(svg.contains("speed &lt;3 m/s&gt; &amp; more"));
        assert_eq!(
            svg.matches(r##"r="1.2" fill="#2a9d3a"/>"##).count(),
            25,
            "placed frames are dots"
        );
        assert_eq!(
            svg.matches("before-log").count() + svg.matches("after-log").count(),
            5
        );
        assert!(svg.contains("too-fast"));
    }

    #[test]
    fn a_million_samples_draw_no_more_points_than_the_picture_has_room_for() {
        // Five hours at 50 Hz, standing still but for one walk of 60 m in the middle.
        let wheel: Vec<(f64, f64)> = (0..1_000_000)
            .map(|i| {
                let t = f64::from(i) * 0.02;
                let d = ((t - 9_000.0) * 1.2).clamp(0.0, 60.0);
                (t, d)
            })
            .collect();
        let alignment = StoredAlignment {
            offset_s: 0.0,
            offset_source: "given".into(),
            drift_ppm: 0.0,
            confidence: 1.0,
            scale: 1.0,
            residuals_s: vec![],
            frames: vec![],
            findings: vec![],
        };
        let svg = render_svg("long log", &wheel, &alignment);
        let wheel_points = svg
            .lines()
            .find(|l| l.contains("<title>wheel log</title>"))
            .unwrap()
            .matches(',')
            .count();
        assert!(
            wheel_points < 20_000,
            "{wheel_points} points for a curve {PLOT_WIDTH} px wide"
        );
        assert!(svg.len() < 1_000_000, "{} bytes", svg.len());
    }
}
