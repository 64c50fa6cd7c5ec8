//! The RSM error CDF picture: the step curve over the queries' absolute errors, its bootstrap
//! band, the guides for the failures and the median, the legend and the description in words.

use std::fmt::Write as _;

use curator_schema::svg::{escape, fixed};

use super::{
    AXIS, GRID, HEIGHT, Ids, LEFT, MUTED, PAD, TOP, WIDTH, clip_path, coord, fixed_or, frame,
    heading, metres, open_svg, plural, tick_step, x_axis_name, y_axis_name,
};
use crate::types::{RsmBands, RsmScores};

/// The CDF's plot area; the rows below it hold the tick labels, the axis name and the legend.
pub(super) const CDF_WIDTH: f64 = WIDTH - LEFT - 28.0;
pub(super) const CDF_HEIGHT: f64 = 290.0;
/// The plot area's bottom and right edges.
const BOTTOM: f64 = TOP + CDF_HEIGHT;
const RIGHT: f64 = LEFT + CDF_WIDTH;
/// Width of a legend's sample (line, dot or swatch) and the gap to its text.
const SAMPLE: f64 = 30.0;
/// A generous average advance of a character at the pictures' 13 px font, for laying out
/// legends without measuring text.
const CHAR_WIDTH: f64 = 7.6;

const CURVE: &str = "#1f5fbf";
const BAND: &str = "#8fb3e8";
const GUIDE: &str = "#666666";

/// The RSM error CDF, P(|ε| ≤ x) for x from 0 to max_x metres, as a step curve over the
/// queries' absolute errors (failures never reach the curve's top), with the bootstrap band
/// (min/max at each grid x of scores.bootstrap, drawn as a shaded band) and the grid points
/// of scores.cdf marked; title names the benchmark and fold ("pooled" or fold name).
///
/// `abs_errors` holds one entry per query, `None` for a failure; an error that is not finite
/// counts as a failure too. A `max_x_m` that is not a positive finite number is taken as the
/// end of the CDF grid, 2.5 m.
pub fn cdf_svg(
    title: &str,
    abs_errors: &[Option<f64>],
    scores: &RsmScores,
    max_x_m: f64,
) -> String {
    let cdf = Cdf::new(abs_errors, scores, max_x_m);
    let headline = format!(
        "{} {}, {} {} · median {} · P(|ε| ≤ 1 m) = {} · AUC {}",
        cdf.queries,
        plural(cdf.queries, "query", "queries"),
        cdf.failures,
        plural(cdf.failures, "failure", "failures"),
        metres(cdf.median),
        fixed_or(cdf.p_at_1m, 2),
        fixed(scores.auc, 3)
    );
    let desc = cdf_desc(
        cdf.queries,
        cdf.failures,
        scores,
        cdf.median,
        cdf.p_at_1m,
        &cdf.grid_points,
        cdf.max_x,
    );

    let ids = Ids::new("rsm-cdf", title);
    let mut svg = String::new();
    heading(&mut svg, title, &headline);
    clip_path(&mut svg, &ids, CDF_WIDTH, CDF_HEIGHT);
    cdf.axes(&mut svg);
    // The band first, so that the curve and the points draw over it.
    cdf.band(&mut svg);
    cdf.failure_guide(&mut svg);
    let median_drawn = cdf.median_guide(&mut svg);
    cdf.curve(&mut svg, &ids);
    cdf.grid_marks(&mut svg);
    frame(&mut svg, LEFT, TOP, CDF_WIDTH, CDF_HEIGHT);

    // Legend, under the axis name; the picture grows if it needs more than two rows.
    let entries = cdf.legend_entries(median_drawn.is_some());
    let legend = flow_legend(&entries, LEFT, BOTTOM + 70.0, WIDTH - 20.0);
    let height = HEIGHT.max(legend.bottom + 18.0);
    svg.push_str(&legend.svg);
    svg.push_str("</svg>\n");
    let mut document = String::with_capacity(svg.len() + desc.len() + 512);
    open_svg(&mut document, height, &ids, title, &desc);
    document.push_str(&svg);
    document
}

/// What the CDF picture draws, worked out once from its inputs, so that each part of the
/// drawing reads the same figures.
struct Cdf<'a> {
    /// The end of the x axis, metres.
    max_x: f64,
    /// The finite absolute errors, in ascending order.
    errors: Vec<f64>,
    queries: usize,
    failures: usize,
    /// P(|ε| ≤ 1 m), from the scores where they have it.
    p_at_1m: Option<f64>,
    /// The median error, when it is a number.
    median: Option<f64>,
    bands: Option<&'a RsmBands>,
    /// The band's `[x, min, max]` that are numbers and lie on the axis.
    band_points: Vec<[f64; 3]>,
    /// The scores' `[x, p]` that are numbers and lie on the axis.
    grid_points: Vec<[f64; 2]>,
}

impl<'a> Cdf<'a> {
    fn new(abs_errors: &[Option<f64>], scores: &'a RsmScores, max_x_m: f64) -> Self {
        let max_x = if max_x_m.is_finite() && max_x_m > 0.0 {
            max_x_m
        } else {
            2.5
        };
        let mut errors: Vec<f64> = abs_errors
            .iter()
            .flatten()
            .filter(|e| e.is_finite())
            .map(|e| e.abs())
            .collect();
        errors.sort_by(f64::total_cmp);
        let queries = abs_errors.len();
        let failures = queries - errors.len();

        // The figures the picture states, from the scores where they have them.
        let p_at_1m = scores
            .cdf
            .iter()
            .find(|[x, _]| (x - 1.0).abs() < 1e-9)
            .map(|[_, p]| *p)
            .or_else(|| {
                (queries > 0)
                    .then(|| errors.iter().filter(|e| **e <= 1.0).count() as f64 / queries as f64)
            });
        let median = scores.median_abs_error_m.filter(|m| m.is_finite());
        let bands = scores.bootstrap.as_ref();
        let band_points: Vec<[f64; 3]> = bands
            .map(|b| {
                b.cdf
                    .iter()
                    .filter(|[x, lo, hi]| {
                        x.is_finite() && lo.is_finite() && hi.is_finite() && *x <= max_x + 1e-9
                    })
                    .copied()
                    .collect()
            })
            .unwrap_or_default();
        let grid_points: Vec<[f64; 2]> = scores
            .cdf
            .iter()
            .filter(|[x, p]| x.is_finite() && p.is_finite() && *x >= 0.0 && *x <= max_x + 1e-9)
            .copied()
            .collect();
        Self {
            max_x,
            errors,
            queries,
            failures,
            p_at_1m,
            median,
            bands,
            band_points,
            grid_points,
        }
    }

    fn x_of(&self, x: f64) -> f64 {
        LEFT + PAD + x.clamp(0.0, self.max_x) / self.max_x * (CDF_WIDTH - 2.0 * PAD)
    }

    fn y_of(&self, p: f64) -> f64 {
        TOP + PAD + (1.0 - p.clamp(0.0, 1.0)) * (CDF_HEIGHT - 2.0 * PAD)
    }

    /// Grid and ticks: probability every 0.2, metres at a round step; and the axes' names.
    fn axes(&self, svg: &mut String) {
        let mut p = 0;
        while p <= 10 {
            let value = f64::from(p) / 10.0;
            let y = self.y_of(value);
            let _ = writeln!(
                svg,
                r##"<line x1="{}" x2="{}" y1="{y}" y2="{y}" stroke="{GRID}"/><text x="{}" y="{}" text-anchor="end">{}</text>"##,
                coord(LEFT),
                coord(RIGHT),
                coord(LEFT - 8.0),
                coord(y + 4.0),
                fixed(value, 1),
                y = coord(y),
            );
            p += 2;
        }
        let (step, decimals) = tick_step(self.max_x);
        let mut k = 0_u32;
        loop {
            let value = f64::from(k) * step;
            if value > self.max_x * (1.0 + 1e-9) {
                break;
            }
            let x = self.x_of(value);
            let _ = writeln!(
                svg,
                r##"<line x1="{x}" x2="{x}" y1="{}" y2="{}" stroke="{GRID}"/><line x1="{x}" x2="{x}" y1="{}" y2="{}" stroke="{AXIS}"/><text x="{x}" y="{}" text-anchor="middle">{}</text>"##,
                coord(TOP),
                coord(BOTTOM),
                coord(BOTTOM),
                coord(BOTTOM + 5.0),
                coord(BOTTOM + 20.0),
                fixed(value, decimals),
                x = coord(x),
            );
            k += 1;
        }
        x_axis_name(
            svg,
            "absolute error |ε| (m)",
            LEFT + CDF_WIDTH / 2.0,
            BOTTOM,
        );
        y_axis_name(svg, "P(|ε| ≤ x)", TOP + CDF_HEIGHT / 2.0);
    }

    /// The bootstrap band as a shaded polygon from its maxima back along its minima.
    fn band(&self, svg: &mut String) {
        let Some(bands) = self.bands else {
            return;
        };
        if self.band_points.is_empty() {
            return;
        }
        let mut points = String::new();
        for [x, _, hi] in &self.band_points {
            let _ = write!(
                points,
                "{},{} ",
                coord(self.x_of(*x)),
                coord(self.y_of(*hi))
            );
        }
        for [x, lo, _] in self.band_points.iter().rev() {
            let _ = write!(
                points,
                "{},{} ",
                coord(self.x_of(*x)),
                coord(self.y_of(*lo))
            );
        }
        let _ = writeln!(
            svg,
            r##"<polygon points="{}" fill="{BAND}" fill-opacity="0.45" stroke="{BAND}" stroke-width="1"><title>bootstrap min to max over {} runs of {} queries</title></polygon>"##,
            points.trim_end(),
            bands.runs,
            bands.size
        );
        // Whiskers keep a band of a single grid x, or a very thin one, visible.
        for [x, lo, hi] in &self.band_points {
            let _ = writeln!(
                svg,
                r##"<line x1="{x}" x2="{x}" y1="{}" y2="{}" stroke="{CURVE}" stroke-opacity="0.5" stroke-width="1"/>"##,
                coord(self.y_of(*lo)),
                coord(self.y_of(*hi)),
                x = coord(self.x_of(*x)),
            );
        }
    }

    /// Where the failures leave the curve's top, or a notice in the plot's middle when there
    /// is no curve at all.
    fn failure_guide(&self, svg: &mut String) {
        let (queries, failures) = (self.queries, self.failures);
        if queries > 0 && failures == queries {
            let _ = writeln!(
                svg,
                r##"<text x="{}" y="{}" text-anchor="middle" fill="{MUTED}">{}</text>"##,
                coord(LEFT + CDF_WIDTH / 2.0),
                coord(TOP + CDF_HEIGHT / 2.0),
                escape(&format!(
                    "all {queries} {} failed: no query has an estimate",
                    plural(queries, "query", "queries")
                ))
            );
        } else if failures > 0 {
            let ceiling = (queries - failures) as f64 / queries as f64;
            let y = self.y_of(ceiling);
            // The curve climbs from the left, so the label sits at the left end: above the
            // line where there is room under the frame, else below it. Above the line nothing
            // but the band can reach, so there the label moves clear of the median's line if
            // it fits.
            let above = ceiling <= 0.9;
            let label_y = if above { y - 6.0 } else { y + 16.0 };
            let label = format!(
                "{failures} {}: the curve tops out at {}",
                plural(failures, "failure", "failures"),
                fixed(ceiling, 2)
            );
            let label_width = label.chars().count() as f64 * CHAR_WIDTH;
            let mut label_x = LEFT + PAD + 4.0;
            if let Some(median_x) = self
                .median
                .filter(|m| above && *m <= self.max_x)
                .map(|m| self.x_of(m))
            {
                let crosses = (label_x - 4.0..=label_x + label_width).contains(&median_x);
                if crosses && median_x + 6.0 + label_width <= RIGHT - 4.0 {
                    label_x = median_x + 6.0;
                }
            }
            let _ = writeln!(
                svg,
                r##"<line x1="{}" x2="{}" y1="{y}" y2="{y}" stroke="{GUIDE}" stroke-dasharray="2 3"/><text x="{}" y="{}" fill="{MUTED}">{}</text>"##,
                coord(LEFT),
                coord(RIGHT),
                coord(label_x),
                coord(label_y),
                escape(&label),
                y = coord(y),
            );
        }
        if queries == 0 {
            let _ = writeln!(
                svg,
                r##"<text x="{}" y="{}" text-anchor="middle" fill="{MUTED}">no queries</text>"##,
                coord(LEFT + CDF_WIDTH / 2.0),
                coord(TOP + CDF_HEIGHT / 2.0)
            );
        }
    }

    /// The median's line, when the median lies on the axis; returns the median drawn.
    fn median_guide(&self, svg: &mut String) -> Option<f64> {
        let median_drawn = self.median.filter(|m| *m <= self.max_x);
        if let Some(m) = median_drawn {
            let x = self.x_of(m);
            // Below the curve, right of the line, is empty: the curve is above half its top
            // there.
            let (label_x, anchor) = if x > RIGHT - 120.0 {
                (x - 5.0, "end")
            } else {
                (x + 5.0, "start")
            };
            let _ = writeln!(
                svg,
                r##"<line x1="{x}" x2="{x}" y1="{}" y2="{}" stroke="{GUIDE}" stroke-dasharray="6 4"/><text x="{}" y="{}" text-anchor="{anchor}" fill="{MUTED}">median {}</text>"##,
                coord(TOP),
                coord(BOTTOM),
                coord(label_x),
                coord(BOTTOM - PAD - 6.0),
                metres(Some(m)),
                x = coord(x),
            );
        }
        median_drawn
    }

    /// The step curve: up by 1/n at each error, flat to the end of the axis. Steps that fall
    /// on the same tenth of a pixel merge, which keeps the path short for many thousand
    /// queries.
    fn curve(&self, svg: &mut String, ids: &Ids) {
        let queries = self.queries;
        if queries == 0 || self.failures >= queries {
            return;
        }
        let mut corners: Vec<(String, String)> = Vec::new();
        let mut count = 0_usize;
        for (i, e) in self.errors.iter().enumerate() {
            count += 1;
            if *e > self.max_x {
                break;
            }
            if self.errors.get(i + 1) == Some(e) {
                continue;
            }
            let x = coord(self.x_of(*e));
            let y = coord(self.y_of(count as f64 / queries as f64));
            match corners.last_mut() {
                Some(last) if last.0 == x => last.1 = y,
                _ => corners.push((x, y)),
            }
        }
        let mut path = format!("M{},{}", coord(self.x_of(0.0)), coord(self.y_of(0.0)));
        for (x, y) in &corners {
            let _ = write!(path, " H{x} V{y}");
        }
        let _ = write!(path, " H{}", coord(self.x_of(self.max_x)));
        let _ = writeln!(
            svg,
            r##"<path d="{path}" fill="none" stroke="{CURVE}" stroke-width="2" stroke-linejoin="round" clip-path="url(#{})"><title>{}</title></path>"##,
            ids.clip,
            escape(&format!(
                "P(|ε| ≤ x) over {queries} {}",
                plural(queries, "query", "queries")
            ))
        );
    }

    /// A dot at each grid point of the scores, naming its figure.
    fn grid_marks(&self, svg: &mut String) {
        for [x, p] in &self.grid_points {
            let _ = writeln!(
                svg,
                r##"<circle cx="{}" cy="{}" r="3.5" fill="#ffffff" stroke="{CURVE}" stroke-width="1.5"><title>{}</title></circle>"##,
                coord(self.x_of(*x)),
                coord(self.y_of(*p)),
                escape(&format!("P(|ε| ≤ {} m) = {}", fixed(*x, 2), fixed(*p, 2)))
            );
        }
    }

    /// The legend's samples and texts, in the order they are laid out.
    fn legend_entries(&self, median_drawn: bool) -> Vec<(String, String)> {
        let mut entries = vec![
            (
                format!(
                    r##"<line x1="0" x2="24" y1="0" y2="0" stroke="{CURVE}" stroke-width="2"/>"##
                ),
                "P(|ε| ≤ x), all queries".to_owned(),
            ),
            (
                format!(
                    r##"<circle cx="12" cy="0" r="3.5" fill="#ffffff" stroke="{CURVE}" stroke-width="1.5"/>"##
                ),
                "the scores at the grid x".to_owned(),
            ),
        ];
        entries.push(match self.bands {
            Some(b) => (
                format!(
                    r##"<rect x="0" y="-6" width="24" height="12" fill="{BAND}" fill-opacity="0.45" stroke="{BAND}"/>"##
                ),
                format!("bootstrap band ({} runs of {})", b.runs, b.size),
            ),
            None => (String::new(), "no bootstrap band".to_owned()),
        });
        if median_drawn {
            entries.push((
                format!(
                    r##"<line x1="0" x2="24" y1="0" y2="0" stroke="{GUIDE}" stroke-dasharray="6 4"/>"##
                ),
                "median, queries with an estimate".to_owned(),
            ));
        }
        entries
    }
}

/// The CDF picture's description in words.
fn cdf_desc(
    queries: usize,
    failures: usize,
    scores: &RsmScores,
    median: Option<f64>,
    p_at_1m: Option<f64>,
    grid_points: &[[f64; 2]],
    max_x: f64,
) -> String {
    if queries == 0 {
        return format!(
            "Cumulative distribution of the absolute localisation error from 0 to {} m: no queries, so there is no curve.",
            fixed(max_x, 2)
        );
    }
    let mut desc = format!(
        "Cumulative distribution of the absolute localisation error from 0 to {} m over {queries} {}, {failures} of them {} (never within any distance). ",
        fixed(max_x, 2),
        plural(queries, "query", "queries"),
        plural(failures, "a failure", "failures"),
    );
    if median.is_some() {
        let mean = scores.mean_abs_error_m.filter(|m| m.is_finite());
        let max = scores.max_abs_error_m.filter(|m| m.is_finite());
        let _ = write!(
            desc,
            "Median error {}, mean {}, max {}, ",
            metres(median),
            metres(mean),
            metres(max)
        );
    } else {
        desc.push_str("No query has an estimate, so there is no median; ");
    }
    let _ = write!(
        desc,
        "P(|ε| ≤ 1 m) = {}, AUC {}.",
        fixed_or(p_at_1m, 2),
        fixed(scores.auc, 3)
    );
    if let Some(b) = &scores.bootstrap {
        let _ = write!(
            desc,
            " Bootstrap over {} runs of {} queries: AUC from {} to {}",
            b.runs,
            b.size,
            fixed(b.auc.min, 3),
            fixed(b.auc.max, 3)
        );
        if let Some([_, lo, hi]) = b.cdf.iter().find(|[x, _, _]| (x - 1.0).abs() < 1e-9) {
            let _ = write!(
                desc,
                ", P(|ε| ≤ 1 m) from {} to {}",
                fixed(*lo, 2),
                fixed(*hi, 2)
            );
        }
        desc.push('.');
    } else {
        desc.push_str(" No bootstrap band.");
    }
    if !grid_points.is_empty() {
        let xs: Vec<String> = grid_points.iter().map(|[x, _]| fixed(*x, 2)).collect();
        let ps: Vec<String> = grid_points.iter().map(|[_, p]| fixed(*p, 2)).collect();
        let _ = write!(
            desc,
            " P(|ε| ≤ x) at x = {} m: {}.",
            xs.join(", "),
            ps.join(", ")
        );
    }
    desc
}

/// A legend laid out in rows: each entry a sample drawn about the origin (24 px wide) and its
/// text, wrapped before `right`.
struct Legend {
    svg: String,
    bottom: f64,
}

fn flow_legend(entries: &[(String, String)], left: f64, top: f64, right: f64) -> Legend {
    let mut svg = String::new();
    let (mut x, mut y) = (left, top);
    for (sample, text) in entries {
        let width = SAMPLE + text.chars().count() as f64 * CHAR_WIDTH;
        if x > left && x + width > right {
            x = left;
            y += 22.0;
        }
        let _ = writeln!(
            svg,
            r##"<g class="legend" transform="translate({} {})">{sample}<text x="{SAMPLE}" y="4">{}</text></g>"##,
            coord(x),
            coord(y),
            escape(text)
        );
        x += width + 24.0;
    }
    Legend { svg, bottom: y }
}
