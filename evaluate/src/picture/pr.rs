//! The SHORT precision/recall picture: the interpolated curves of the best and the worst
//! products by AP, their legend and the description in words.

use std::fmt::Write as _;

use curator_schema::svg::{escape, fixed};

use super::{
    AXIS, GRID, HEIGHT, Ids, LEFT, MUTED, PAD, TOP, clip_path, coord, fixed_or, frame, heading,
    open_svg, plural, x_axis_name, y_axis_name,
};
use crate::types::{ApRule, PrCurve, ShortScores};

/// The precision/recall plot area; the legend sits to its right.
pub(super) const PR_WIDTH: f64 = 360.0;
pub(super) const PR_HEIGHT: f64 = 330.0;
/// The plot area's bottom edge.
const BOTTOM: f64 = TOP + PR_HEIGHT;
const PR_LEGEND_X: f64 = LEFT + PR_WIDTH + 32.0;
pub(super) const PR_LEGEND_ROW: f64 = 20.0;

/// Colours of the best products' curves (solid) and of the worst products' (dashed), so that
/// the two groups differ by line style as well as by hue.
const BEST_COLOURS: [&str; 6] = [
    "#0b6e4f", "#1f5fbf", "#2a9d8f", "#5e3c99", "#0077bb", "#33691e",
];
const WORST_COLOURS: [&str; 6] = [
    "#c0392b", "#d55e00", "#ad1457", "#8d6e00", "#e67e22", "#6d4c41",
];

/// Precision/recall curves of the best and the worst `n` products by AP (from scores.curves),
/// each labelled with product id and AP; legend; axes 0..1.
///
/// Products rank by AP, ties by product id. When the two groups would overlap (`n` at least
/// half the number of curves) every curve is drawn once; an `n` of 0 is taken as 1. Each curve
/// is drawn as its interpolated precision (the best precision at any recall at least as high),
/// the curve the VOC rules read AP from; a curve that gains no recall is drawn as a dot.
pub fn pr_svg(title: &str, scores: &ShortScores, n: usize) -> String {
    let ranked = ranked(scores);
    let (best, worst) = best_and_worst(&ranked, n);
    let drawn = drawn_curves(best, worst);

    let rule = match scores.ap_rule {
        ApRule::Voc2010 => "VOC 2010+",
        ApRule::Voc07 => "VOC 2007 11-point",
    };
    let products = ranked.len();
    let headline = format!(
        "mAP {} over {products} {} (min {}, max {}), {rule} rule",
        fixed_or(scores.map, 2),
        plural(products, "product", "products"),
        fixed_or(scores.map_min, 2),
        fixed_or(scores.map_max, 2)
    );
    let desc = pr_desc(&ranked, &drawn, scores, rule);

    let legend_rows = 2 + drawn.len();
    let height = HEIGHT.max(TOP + 10.0 + legend_rows as f64 * PR_LEGEND_ROW + 24.0);
    let ids = Ids::new("short-pr", title);
    let mut svg = String::new();
    open_svg(&mut svg, height, &ids, title, &desc);
    heading(&mut svg, title, &headline);
    clip_path(&mut svg, &ids, PR_WIDTH, PR_HEIGHT);
    pr_axes(&mut svg, ranked.is_empty());
    pr_curves(&mut svg, &drawn, &ids);
    frame(&mut svg, LEFT, TOP, PR_WIDTH, PR_HEIGHT);
    pr_legend(&mut svg, &drawn);
    svg.push_str("</svg>\n");
    svg
}

fn x_of(r: f64) -> f64 {
    LEFT + PAD + r.clamp(0.0, 1.0) * (PR_WIDTH - 2.0 * PAD)
}

fn y_of(p: f64) -> f64 {
    TOP + PAD + (1.0 - p.clamp(0.0, 1.0)) * (PR_HEIGHT - 2.0 * PAD)
}

/// The curves by AP, best first, ties by product id.
fn ranked(scores: &ShortScores) -> Vec<&PrCurve> {
    let mut ranked: Vec<&PrCurve> = scores.curves.iter().collect();
    ranked.sort_by(|a, b| {
        rank_key(b.ap)
            .total_cmp(&rank_key(a.ap))
            .then_with(|| a.product_id.cmp(&b.product_id))
    });
    ranked
}

/// The best `n` and the worst `n` of the ranked curves, the worst only from those left over
/// after the best, so that no curve is in both; an `n` of 0 is taken as 1.
fn best_and_worst<'r, 'a>(
    ranked: &'r [&'a PrCurve],
    n: usize,
) -> (&'r [&'a PrCurve], &'r [&'a PrCurve]) {
    let n = n.max(1);
    let best_count = n.min(ranked.len());
    let worst_count = n.min(ranked.len() - best_count);
    (&ranked[..best_count], &ranked[ranked.len() - worst_count..])
}

/// What each drawn curve looks like, in legend order (best first), with the earlier curve it
/// would hide when the two draw the same: products with a perfect AP all do.
fn drawn_curves<'a>(best: &[&'a PrCurve], worst: &[&'a PrCurve]) -> Vec<Drawn<'a>> {
    let mut drawn: Vec<Drawn> = Vec::new();
    for (group, curves, colours, dash) in [
        (Group::Best, best, &BEST_COLOURS, "none"),
        (Group::Worst, worst, &WORST_COLOURS, "7 4"),
    ] {
        for (i, &curve) in curves.iter().enumerate() {
            let shape = shape_of(curve);
            let same_as = drawn
                .iter()
                .find(|d| d.shape != Shape::Nothing && d.shape == shape)
                .map(|d| d.curve.product_id.clone());
            drawn.push(Drawn {
                curve,
                group,
                colour: colours[i % colours.len()],
                dash,
                shape,
                same_as,
            });
        }
    }
    drawn
}

/// A curve's shape in the picture: the steps of its interpolated precision, else the one
/// point it has.
fn shape_of(curve: &PrCurve) -> Shape {
    let steps = interpolated(&curve.points);
    if let Some(&(_, first)) = steps.first() {
        let mut path = format!("M{},{}", coord(x_of(0.0)), coord(y_of(first)));
        for (k, (recall, precision)) in steps.iter().enumerate() {
            if k > 0 {
                let _ = write!(path, " V{}", coord(y_of(*precision)));
            }
            let _ = write!(path, " H{}", coord(x_of(*recall)));
        }
        Shape::Path(path)
    } else if let Some([r, p]) = finite_points(&curve.points).first() {
        // No recall gained at any threshold: nothing to draw but the point itself.
        Shape::Dot(coord(x_of(*r)), coord(y_of(*p)))
    } else {
        Shape::Nothing
    }
}

/// Grid and ticks every 0.2 on both axes, the axes' names, and a notice when there is no
/// curve at all.
fn pr_axes(svg: &mut String, no_curves: bool) {
    for k in 0..=5 {
        let value = f64::from(k) / 5.0;
        let (x, y) = (x_of(value), y_of(value));
        let _ = writeln!(
            svg,
            r##"<line x1="{}" x2="{}" y1="{y}" y2="{y}" stroke="{GRID}"/><text x="{}" y="{}" text-anchor="end">{label}</text>"##,
            coord(LEFT),
            coord(LEFT + PR_WIDTH),
            coord(LEFT - 8.0),
            coord(y + 4.0),
            y = coord(y),
            label = fixed(value, 1),
        );
        let _ = writeln!(
            svg,
            r##"<line x1="{x}" x2="{x}" y1="{}" y2="{}" stroke="{GRID}"/><line x1="{x}" x2="{x}" y1="{}" y2="{}" stroke="{AXIS}"/><text x="{x}" y="{}" text-anchor="middle">{label}</text>"##,
            coord(TOP),
            coord(BOTTOM),
            coord(BOTTOM),
            coord(BOTTOM + 5.0),
            coord(BOTTOM + 20.0),
            x = coord(x),
            label = fixed(value, 1),
        );
    }
    x_axis_name(svg, "recall", LEFT + PR_WIDTH / 2.0, BOTTOM);
    y_axis_name(svg, "precision (interpolated)", TOP + PR_HEIGHT / 2.0);
    if no_curves {
        let _ = writeln!(
            svg,
            r##"<text x="{}" y="{}" text-anchor="middle" fill="{MUTED}">no product has a positive query</text>"##,
            coord(LEFT + PR_WIDTH / 2.0),
            coord(TOP + PR_HEIGHT / 2.0)
        );
    }
}

/// The curves, each in its own group named by its product.
fn pr_curves(svg: &mut String, drawn: &[Drawn], ids: &Ids) {
    // The worst first, so that the best draw on top where they cross.
    for d in drawn.iter().rev() {
        let label = escape(&format!(
            "{} AP {} ({})",
            d.curve.product_id,
            fixed(d.curve.ap, 2),
            d.group.name()
        ));
        let _ = write!(
            svg,
            r##"<g class="curve" data-product="{}">"##,
            escape(&d.curve.product_id)
        );
        match &d.shape {
            Shape::Path(path) => {
                let _ = write!(
                    svg,
                    r##"<path d="{path}" fill="none" stroke="{}" stroke-width="2" stroke-dasharray="{}" stroke-linejoin="round" clip-path="url(#{})"><title>{label}</title></path>"##,
                    d.colour, d.dash, ids.clip
                );
            }
            Shape::Dot(x, y) => {
                let _ = write!(
                    svg,
                    r##"<circle cx="{x}" cy="{y}" r="4.5" fill="{}"><title>{label}</title></circle>"##,
                    d.colour
                );
            }
            Shape::Nothing => {}
        }
        svg.push_str("</g>\n");
    }
}

/// The legend right of the plot: a heading per group, then one row per product with its AP.
fn pr_legend(svg: &mut String, drawn: &[Drawn]) {
    let mut y = TOP + 10.0;
    let mut group = None;
    for d in drawn {
        if group != Some(d.group) {
            if group.is_some() {
                y += 6.0;
            }
            group = Some(d.group);
            let _ = writeln!(
                svg,
                r##"<text x="{}" y="{}" font-weight="bold">{} by AP</text>"##,
                coord(PR_LEGEND_X),
                coord(y + 4.0),
                d.group.name()
            );
            y += PR_LEGEND_ROW;
        }
        let sample = if matches!(d.shape, Shape::Dot(..)) {
            format!(
                r##"<circle cx="{}" cy="{}" r="4.5" fill="{}"/>"##,
                coord(PR_LEGEND_X + 14.0),
                coord(y),
                d.colour
            )
        } else {
            format!(
                r##"<line x1="{}" x2="{}" y1="{y}" y2="{y}" stroke="{}" stroke-width="2" stroke-dasharray="{}"/>"##,
                coord(PR_LEGEND_X),
                coord(PR_LEGEND_X + 28.0),
                d.colour,
                d.dash,
                y = coord(y),
            )
        };
        let hidden = match &d.same_as {
            Some(id) => format!(
                r##" <tspan font-size="11" fill="{MUTED}">(under {})</tspan>"##,
                escape(id)
            ),
            None => String::new(),
        };
        let _ = writeln!(
            svg,
            r##"<g class="legend">{sample}<text x="{}" y="{}">{}{hidden}</text></g>"##,
            coord(PR_LEGEND_X + 36.0),
            coord(y + 4.0),
            escape(&format!(
                "{} AP {}",
                d.curve.product_id,
                fixed(d.curve.ap, 2)
            ))
        );
        y += PR_LEGEND_ROW;
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Group {
    Best,
    Worst,
}

impl Group {
    fn name(self) -> &'static str {
        match self {
            Self::Best => "best",
            Self::Worst => "worst",
        }
    }
}

/// A curve as drawn, its coordinates already written out, so that equal shapes compare equal.
#[derive(Debug, PartialEq)]
enum Shape {
    Path(String),
    Dot(String, String),
    Nothing,
}

#[derive(Debug)]
struct Drawn<'a> {
    curve: &'a PrCurve,
    group: Group,
    colour: &'static str,
    dash: &'static str,
    shape: Shape,
    /// The product listed earlier whose curve draws the same, hiding this one.
    same_as: Option<String>,
}

/// The precision/recall picture's description in words.
fn pr_desc(ranked: &[&PrCurve], drawn: &[Drawn], scores: &ShortScores, rule: &str) -> String {
    let (Some(first), Some(last)) = (ranked.first(), ranked.last()) else {
        return format!(
            "Precision against recall, {rule} rule: no product has a positive query, so there is no curve."
        );
    };
    let in_group =
        |group: Group| -> Vec<&Drawn> { drawn.iter().filter(|d| d.group == group).collect() };
    let (best, worst) = (in_group(Group::Best), in_group(Group::Worst));
    let mut desc = format!(
        "Interpolated precision against recall for {} of {} {} by average precision, {rule} rule. ",
        if worst.is_empty() && best.len() == ranked.len() {
            format!("all {}", best.len())
        } else {
            format!("the {} best and the {} worst", best.len(), worst.len())
        },
        ranked.len(),
        plural(ranked.len(), "product", "products"),
    );
    if ranked.len() == 1 {
        let _ = write!(
            desc,
            "The only product, {}, has AP {}",
            first.product_id,
            fixed(first.ap, 2)
        );
    } else {
        let _ = write!(
            desc,
            "Best product {} AP {}; worst {} AP {}",
            first.product_id,
            fixed(first.ap, 2),
            last.product_id,
            fixed(last.ap, 2)
        );
    }
    let _ = write!(desc, "; mAP {}.", fixed_or(scores.map, 2));
    let list = |curves: &[&Drawn]| {
        curves
            .iter()
            .map(|d| format!("{} {}", d.curve.product_id, fixed(d.curve.ap, 2)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    if ranked.len() > 1 {
        let _ = write!(desc, " Drawn, best: {}", list(&best));
        if !worst.is_empty() {
            let _ = write!(desc, "; worst: {}", list(&worst));
        }
        desc.push('.');
    }
    // Curves that draw the same, grouped under the first of them.
    let mut hidden: Vec<(&str, Vec<&str>)> = Vec::new();
    for d in drawn {
        if let Some(under) = &d.same_as {
            match hidden.iter_mut().find(|(first, _)| first == under) {
                Some((_, ids)) => ids.push(&d.curve.product_id),
                None => hidden.push((under, vec![&d.curve.product_id])),
            }
        }
    }
    for (under, ids) in hidden {
        let _ = write!(
            desc,
            " {} {} the same curve as {under}.",
            ids.join(", "),
            if ids.len() == 1 { "draws" } else { "draw" }
        );
    }
    desc
}

/// A curve's points that are numbers, clamped to the unit square, in the order given.
fn finite_points(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    points
        .iter()
        .filter(|[r, p]| r.is_finite() && p.is_finite())
        .map(|[r, p]| [r.clamp(0.0, 1.0), p.clamp(0.0, 1.0)])
        .collect()
}

/// The interpolated precision of a curve as steps `(recall, precision)`: over the recall from
/// the previous step's to this one's, the precision is the best at any later threshold (SPEC
/// §6). Thresholds that gain no recall add no step, so the run of thresholds after full recall
/// leaves the picture alone; steps of equal height merge, so that curves that look the same
/// are written the same.
pub(super) fn interpolated(points: &[[f64; 2]]) -> Vec<(f64, f64)> {
    let points = finite_points(points);
    let mut best_after = vec![0.0; points.len()];
    let mut best = 0.0_f64;
    for (k, [_, p]) in points.iter().enumerate().rev() {
        best = best.max(*p);
        best_after[k] = best;
    }
    let mut steps = Vec::new();
    let mut recall = 0.0;
    for (k, [r, _]) in points.iter().enumerate() {
        if *r > recall {
            // A step at the height of the one before only lengthens it.
            match steps.last_mut() {
                Some((end, height)) if *height == best_after[k] => *end = *r,
                _ => steps.push((*r, best_after[k])),
            }
            recall = *r;
        }
    }
    steps
}

/// Sort key of an AP: one that is not a number ranks below every other.
fn rank_key(ap: f64) -> f64 {
    if ap.is_nan() { f64::NEG_INFINITY } else { ap }
}
