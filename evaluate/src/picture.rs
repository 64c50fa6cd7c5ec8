//! Pictures of the scores, as SVG: the RSM error CDF with its bootstrap band, and the SHORT
//! precision/recall curves of the best and the worst products. Plain SVG text built without a
//! drawing library, so that the command line writes it to a file and the service can inline it
//! in a page.
//!
//! Every picture announces itself to a screen reader (`role="img"`, labelled by its `<title>`
//! and a `<desc>` that states the key numbers in words), and the same input always gives the
//! same bytes: numbers are written with fixed decimals, and a number that is not finite is
//! written as words ("n/a") or left out of the drawing, never as `NaN`.

use std::fmt::Write as _;

use curator_schema::svg::{escape, fixed};

use crate::types::{ApRule, PrCurve, RsmScores, ShortScores};

const WIDTH: f64 = 720.0;
const HEIGHT: f64 = 480.0;
const LEFT: f64 = 72.0;
const TOP: f64 = 72.0;
/// Room between a plot's frame and its data, so that a curve along 0 or 1 stays clear of the
/// frame.
const PAD: f64 = 8.0;

/// The CDF's plot area; the rows below it hold the tick labels, the axis name and the legend.
const CDF_WIDTH: f64 = WIDTH - LEFT - 28.0;
const CDF_HEIGHT: f64 = 290.0;

/// The precision/recall plot area; the legend sits to its right.
const PR_WIDTH: f64 = 360.0;
const PR_HEIGHT: f64 = 330.0;
const PR_LEGEND_X: f64 = LEFT + PR_WIDTH + 32.0;
const PR_LEGEND_ROW: f64 = 20.0;
/// Width of a legend's sample (line, dot or swatch) and the gap to its text.
const SAMPLE: f64 = 30.0;
/// A generous average advance of a character at the pictures' 13 px font, for laying out
/// legends without measuring text.
const CHAR_WIDTH: f64 = 7.6;

const CURVE: &str = "#1f5fbf";
const BAND: &str = "#8fb3e8";
const GUIDE: &str = "#666666";
const GRID: &str = "#e3e3e3";
const AXIS: &str = "#444444";
const MUTED: &str = "#444444";

/// Colours of the best products' curves (solid) and of the worst products' (dashed), so that
/// the two groups differ by line style as well as by hue.
const BEST_COLOURS: [&str; 6] = [
    "#0b6e4f", "#1f5fbf", "#2a9d8f", "#5e3c99", "#0077bb", "#33691e",
];
const WORST_COLOURS: [&str; 6] = [
    "#c0392b", "#d55e00", "#ad1457", "#8d6e00", "#e67e22", "#6d4c41",
];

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
    let x_of = |x: f64| LEFT + PAD + x.clamp(0.0, max_x) / max_x * (CDF_WIDTH - 2.0 * PAD);
    let y_of = |p: f64| TOP + PAD + (1.0 - p.clamp(0.0, 1.0)) * (CDF_HEIGHT - 2.0 * PAD);
    let bottom = TOP + CDF_HEIGHT;
    let right = LEFT + CDF_WIDTH;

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

    let headline = format!(
        "{queries} {}, {failures} {} · median {} · P(|ε| ≤ 1 m) = {} · AUC {}",
        plural(queries, "query", "queries"),
        plural(failures, "failure", "failures"),
        metres(median),
        fixed_or(p_at_1m, 2),
        fixed(scores.auc, 3)
    );
    let desc = cdf_desc(
        queries,
        failures,
        scores,
        median,
        p_at_1m,
        &grid_points,
        max_x,
    );

    let ids = Ids::new("rsm-cdf", title);
    let mut svg = String::new();
    heading(&mut svg, title, &headline);
    clip_path(&mut svg, &ids, CDF_WIDTH, CDF_HEIGHT);

    // Grid and ticks: probability every 0.2, metres at a round step.
    let mut p = 0;
    while p <= 10 {
        let value = f64::from(p) / 10.0;
        let y = y_of(value);
        let _ = writeln!(
            svg,
            r##"<line x1="{}" x2="{}" y1="{y}" y2="{y}" stroke="{GRID}"/><text x="{}" y="{}" text-anchor="end">{}</text>"##,
            coord(LEFT),
            coord(right),
            coord(LEFT - 8.0),
            coord(y + 4.0),
            fixed(value, 1),
            y = coord(y),
        );
        p += 2;
    }
    let (step, decimals) = tick_step(max_x);
    let mut k = 0_u32;
    loop {
        let value = f64::from(k) * step;
        if value > max_x * (1.0 + 1e-9) {
            break;
        }
        let x = x_of(value);
        let _ = writeln!(
            svg,
            r##"<line x1="{x}" x2="{x}" y1="{}" y2="{}" stroke="{GRID}"/><line x1="{x}" x2="{x}" y1="{}" y2="{}" stroke="{AXIS}"/><text x="{x}" y="{}" text-anchor="middle">{}</text>"##,
            coord(TOP),
            coord(bottom),
            coord(bottom),
            coord(bottom + 5.0),
            coord(bottom + 20.0),
            fixed(value, decimals),
            x = coord(x),
        );
        k += 1;
    }
    let _ = writeln!(
        svg,
        r##"<text x="{}" y="{}" text-anchor="middle">absolute error |ε| (m)</text>"##,
        coord(LEFT + CDF_WIDTH / 2.0),
        coord(bottom + 42.0)
    );
    y_axis_name(&mut svg, "P(|ε| ≤ x)", TOP + CDF_HEIGHT / 2.0);

    // The band first, so that the curve and the points draw over it.
    if let Some(bands) = bands
        && !band_points.is_empty()
    {
        let mut points = String::new();
        for [x, _, hi] in &band_points {
            let _ = write!(points, "{},{} ", coord(x_of(*x)), coord(y_of(*hi)));
        }
        for [x, lo, _] in band_points.iter().rev() {
            let _ = write!(points, "{},{} ", coord(x_of(*x)), coord(y_of(*lo)));
        }
        let _ = writeln!(
            svg,
            r##"<polygon points="{}" fill="{BAND}" fill-opacity="0.45" stroke="{BAND}" stroke-width="1"><title>bootstrap min to max over {} runs of {} queries</title></polygon>"##,
            points.trim_end(),
            bands.runs,
            bands.size
        );
        // Whiskers keep a band of a single grid x, or a very thin one, visible.
        for [x, lo, hi] in &band_points {
            let _ = writeln!(
                svg,
                r##"<line x1="{x}" x2="{x}" y1="{}" y2="{}" stroke="{CURVE}" stroke-opacity="0.5" stroke-width="1"/>"##,
                coord(y_of(*lo)),
                coord(y_of(*hi)),
                x = coord(x_of(*x)),
            );
        }
    }

    // Guides: where the failures leave the curve's top, and the median.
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
        let y = y_of(ceiling);
        // The curve climbs from the left, so the label sits at the left end: above the line
        // where there is room under the frame, else below it. Above the line nothing but the
        // band can reach, so there the label moves clear of the median's line if it fits.
        let above = ceiling <= 0.9;
        let label_y = if above { y - 6.0 } else { y + 16.0 };
        let label = format!(
            "{failures} {}: the curve tops out at {}",
            plural(failures, "failure", "failures"),
            fixed(ceiling, 2)
        );
        let label_width = label.chars().count() as f64 * CHAR_WIDTH;
        let mut label_x = LEFT + PAD + 4.0;
        if let Some(median_x) = median.filter(|m| above && *m <= max_x).map(x_of) {
            let crosses = (label_x - 4.0..=label_x + label_width).contains(&median_x);
            if crosses && median_x + 6.0 + label_width <= right - 4.0 {
                label_x = median_x + 6.0;
            }
        }
        let _ = writeln!(
            svg,
            r##"<line x1="{}" x2="{}" y1="{y}" y2="{y}" stroke="{GUIDE}" stroke-dasharray="2 3"/><text x="{}" y="{}" fill="{MUTED}">{}</text>"##,
            coord(LEFT),
            coord(right),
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
    let median_drawn = median.filter(|m| *m <= max_x);
    if let Some(m) = median_drawn {
        let x = x_of(m);
        // Below the curve, right of the line, is empty: the curve is above half its top there.
        let (label_x, anchor) = if x > right - 120.0 {
            (x - 5.0, "end")
        } else {
            (x + 5.0, "start")
        };
        let _ = writeln!(
            svg,
            r##"<line x1="{x}" x2="{x}" y1="{}" y2="{}" stroke="{GUIDE}" stroke-dasharray="6 4"/><text x="{}" y="{}" text-anchor="{anchor}" fill="{MUTED}">median {}</text>"##,
            coord(TOP),
            coord(bottom),
            coord(label_x),
            coord(bottom - PAD - 6.0),
            metres(Some(m)),
            x = coord(x),
        );
    }

    // The step curve: up by 1/n at each error, flat to the end of the axis. Steps that fall on
    // the same tenth of a pixel merge, which keeps the path short for many thousand queries.
    if queries > 0 && failures < queries {
        let mut corners: Vec<(String, String)> = Vec::new();
        let mut count = 0_usize;
        for (i, e) in errors.iter().enumerate() {
            count += 1;
            if *e > max_x {
                break;
            }
            if errors.get(i + 1) == Some(e) {
                continue;
            }
            let x = coord(x_of(*e));
            let y = coord(y_of(count as f64 / queries as f64));
            match corners.last_mut() {
                Some(last) if last.0 == x => last.1 = y,
                _ => corners.push((x, y)),
            }
        }
        let mut path = format!("M{},{}", coord(x_of(0.0)), coord(y_of(0.0)));
        for (x, y) in &corners {
            let _ = write!(path, " H{x} V{y}");
        }
        let _ = write!(path, " H{}", coord(x_of(max_x)));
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
    for [x, p] in &grid_points {
        let _ = writeln!(
            svg,
            r##"<circle cx="{}" cy="{}" r="3.5" fill="#ffffff" stroke="{CURVE}" stroke-width="1.5"><title>{}</title></circle>"##,
            coord(x_of(*x)),
            coord(y_of(*p)),
            escape(&format!("P(|ε| ≤ {} m) = {}", fixed(*x, 2), fixed(*p, 2)))
        );
    }
    frame(&mut svg, LEFT, TOP, CDF_WIDTH, CDF_HEIGHT);

    // Legend, under the axis name; the picture grows if it needs more than two rows.
    let mut entries = vec![
        (
            format!(r##"<line x1="0" x2="24" y1="0" y2="0" stroke="{CURVE}" stroke-width="2"/>"##),
            "P(|ε| ≤ x), all queries".to_owned(),
        ),
        (
            format!(
                r##"<circle cx="12" cy="0" r="3.5" fill="#ffffff" stroke="{CURVE}" stroke-width="1.5"/>"##
            ),
            "the scores at the grid x".to_owned(),
        ),
    ];
    entries.push(match bands {
        Some(b) => (
            format!(
                r##"<rect x="0" y="-6" width="24" height="12" fill="{BAND}" fill-opacity="0.45" stroke="{BAND}"/>"##
            ),
            format!("bootstrap band ({} runs of {})", b.runs, b.size),
        ),
        None => (String::new(), "no bootstrap band".to_owned()),
    });
    if median_drawn.is_some() {
        entries.push((
            format!(
                r##"<line x1="0" x2="24" y1="0" y2="0" stroke="{GUIDE}" stroke-dasharray="6 4"/>"##
            ),
            "median, queries with an estimate".to_owned(),
        ));
    }
    let legend = flow_legend(&entries, LEFT, bottom + 70.0, WIDTH - 20.0);
    let height = HEIGHT.max(legend.bottom + 18.0);
    svg.push_str(&legend.svg);
    svg.push_str("</svg>\n");
    let mut document = String::with_capacity(svg.len() + desc.len() + 512);
    open_svg(&mut document, height, &ids, title, &desc);
    document.push_str(&svg);
    document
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

/// Precision/recall curves of the best and the worst `n` products by AP (from scores.curves),
/// each labelled with product id and AP; legend; axes 0..1.
///
/// Products rank by AP, ties by product id. When the two groups would overlap (`n` at least
/// half the number of curves) every curve is drawn once; an `n` of 0 is taken as 1. Each curve
/// is drawn as its interpolated precision (the best precision at any recall at least as high),
/// the curve the VOC rules read AP from; a curve that gains no recall is drawn as a dot.
pub fn pr_svg(title: &str, scores: &ShortScores, n: usize) -> String {
    let n = n.max(1);
    let mut ranked: Vec<&PrCurve> = scores.curves.iter().collect();
    ranked.sort_by(|a, b| {
        rank_key(b.ap)
            .total_cmp(&rank_key(a.ap))
            .then_with(|| a.product_id.cmp(&b.product_id))
    });
    let best_count = n.min(ranked.len());
    let worst_count = n.min(ranked.len() - best_count);
    let best = &ranked[..best_count];
    let worst = &ranked[ranked.len() - worst_count..];

    let x_of = |r: f64| LEFT + PAD + r.clamp(0.0, 1.0) * (PR_WIDTH - 2.0 * PAD);
    let y_of = |p: f64| TOP + PAD + (1.0 - p.clamp(0.0, 1.0)) * (PR_HEIGHT - 2.0 * PAD);
    let bottom = TOP + PR_HEIGHT;

    // What each drawn curve looks like, in legend order (best first), with the earlier curve
    // it would hide when the two draw the same: products with a perfect AP all do.
    let mut drawn: Vec<Drawn> = Vec::new();
    for (group, curves, colours, dash) in [
        (Group::Best, best, &BEST_COLOURS, "none"),
        (Group::Worst, worst, &WORST_COLOURS, "7 4"),
    ] {
        for (i, curve) in curves.iter().enumerate() {
            let steps = interpolated(&curve.points);
            let shape = if let Some(&(_, first)) = steps.first() {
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
            };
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
            coord(bottom),
            coord(bottom),
            coord(bottom + 5.0),
            coord(bottom + 20.0),
            x = coord(x),
            label = fixed(value, 1),
        );
    }
    let _ = writeln!(
        svg,
        r##"<text x="{}" y="{}" text-anchor="middle">recall</text>"##,
        coord(LEFT + PR_WIDTH / 2.0),
        coord(bottom + 42.0)
    );
    y_axis_name(&mut svg, "precision (interpolated)", TOP + PR_HEIGHT / 2.0);
    if ranked.is_empty() {
        let _ = writeln!(
            svg,
            r##"<text x="{}" y="{}" text-anchor="middle" fill="{MUTED}">no product has a positive query</text>"##,
            coord(LEFT + PR_WIDTH / 2.0),
            coord(TOP + PR_HEIGHT / 2.0)
        );
    }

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
    frame(&mut svg, LEFT, TOP, PR_WIDTH, PR_HEIGHT);

    // Legend: a heading per group, then one row per product with its AP.
    let mut y = TOP + 10.0;
    let mut group = None;
    for d in &drawn {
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
    svg.push_str("</svg>\n");
    svg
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
fn interpolated(points: &[[f64; 2]]) -> Vec<(f64, f64)> {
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

/// Sort key of an AP: one that is not a number ranks below every other.
fn rank_key(ap: f64) -> f64 {
    if ap.is_nan() { f64::NEG_INFINITY } else { ap }
}

/// Ids of a picture's title, description and clip path. They carry a hash of the title, so
/// that several pictures inlined in one page do not share ids.
struct Ids {
    title: String,
    desc: String,
    clip: String,
}

impl Ids {
    fn new(kind: &str, title: &str) -> Self {
        // FNV-1a: stable across runs and platforms, unlike the standard library's hasher.
        let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
        for byte in title.bytes() {
            hash ^= u64::from(byte);
            hash = hash.wrapping_mul(0x0100_0000_01b3);
        }
        let stem = format!("{kind}-{:08x}", hash >> 32);
        Self {
            title: format!("{stem}-title"),
            desc: format!("{stem}-desc"),
            clip: format!("{stem}-plot"),
        }
    }
}

fn open_svg(svg: &mut String, height: f64, ids: &Ids, title: &str, desc: &str) {
    let _ = writeln!(
        svg,
        r##"<svg xmlns="http://www.w3.org/2000/svg" version="1.1" width="{w}" height="{h}" viewBox="0 0 {w} {h}" role="img" aria-labelledby="{} {}" font-family="sans-serif" font-size="13" fill="#222222">"##,
        ids.title,
        ids.desc,
        w = coord0(WIDTH),
        h = coord0(height),
    );
    let _ = writeln!(
        svg,
        r##"<title id="{}">{}</title>"##,
        ids.title,
        escape(title)
    );
    let _ = writeln!(svg, r##"<desc id="{}">{}</desc>"##, ids.desc, escape(desc));
    let _ = writeln!(
        svg,
        r##"<rect width="100%" height="100%" fill="#ffffff"/>"##
    );
}

fn heading(svg: &mut String, title: &str, headline: &str) {
    let _ = writeln!(
        svg,
        r##"<text x="{}" y="28" font-size="17" font-weight="bold">{}</text>"##,
        coord(LEFT),
        escape(title)
    );
    let _ = writeln!(
        svg,
        r##"<text x="{}" y="50" fill="{MUTED}">{}</text>"##,
        coord(LEFT),
        escape(headline)
    );
}

fn clip_path(svg: &mut String, ids: &Ids, width: f64, height: f64) {
    // A little slack so that a line on the frame keeps its full stroke width.
    let _ = writeln!(
        svg,
        r##"<defs><clipPath id="{}"><rect x="{}" y="{}" width="{}" height="{}"/></clipPath></defs>"##,
        ids.clip,
        coord(LEFT - 2.0),
        coord(TOP - 2.0),
        coord(width + 4.0),
        coord(height + 4.0)
    );
}

fn frame(svg: &mut String, x: f64, y: f64, width: f64, height: f64) {
    let _ = writeln!(
        svg,
        r##"<rect x="{}" y="{}" width="{}" height="{}" fill="none" stroke="{AXIS}"/>"##,
        coord(x),
        coord(y),
        coord(width),
        coord(height)
    );
}

fn y_axis_name(svg: &mut String, name: &str, middle: f64) {
    let _ = writeln!(
        svg,
        r##"<text x="22" y="{m}" transform="rotate(-90 22 {m})" text-anchor="middle">{}</text>"##,
        escape(name),
        m = coord(middle),
    );
}

/// A round tick step for an axis from 0 to `max` (1, 2, 2.5 or 5 times a power of ten, at most
/// ten steps), and the decimals its labels need.
fn tick_step(max: f64) -> (f64, usize) {
    for exponent in -3..=9 {
        for mantissa in [1.0, 2.0, 2.5, 5.0] {
            let step = mantissa * 10_f64.powi(exponent);
            if max / step <= 10.0 + 1e-9 {
                let decimals = (0..4)
                    .find(|d| {
                        let scaled = step * 10_f64.powi(*d);
                        (scaled - scaled.round()).abs() < 1e-6
                    })
                    .unwrap_or(4) as usize;
                return (step, decimals);
            }
        }
    }
    (max / 10.0, 0)
}

fn plural<'a>(count: usize, one: &'a str, many: &'a str) -> &'a str {
    if count == 1 { one } else { many }
}

fn fixed_or(value: Option<f64>, decimals: usize) -> String {
    value.map_or_else(|| "n/a".to_owned(), |v| fixed(v, decimals))
}

fn metres(value: Option<f64>) -> String {
    match value.filter(|v| v.is_finite()) {
        Some(v) => format!("{} m", fixed(v, 2)),
        None => "n/a".to_owned(),
    }
}

/// A coordinate, to a tenth of a pixel.
fn coord(value: f64) -> String {
    curator_schema::svg::coord(value, 1)
}

fn coord0(value: f64) -> String {
    curator_schema::svg::coord(value, 0)
}

#[cfg(test)]
mod tests {
    use std::process::{Command, Stdio};

    use super::*;
    use crate::types::{Band, RsmBands, cdf_grid};

    /// Checks that `svg` is one well-formed element tree: tags balance, attributes are quoted,
    /// and text holds no bare `<` or `&` outside an entity.
    fn check_xml(svg: &str) -> Result<(), String> {
        let mut stack: Vec<String> = Vec::new();
        let mut roots = 0;
        let mut rest = svg;
        while !rest.is_empty() {
            if let Some(after) = rest.strip_prefix('<') {
                let end = tag_end(after).ok_or("unterminated tag")?;
                let tag = &after[..end];
                rest = &after[end + 1..];
                if let Some(name) = tag.strip_prefix('/') {
                    let open = stack.pop().ok_or(format!("</{name}> closes nothing"))?;
                    if open != name.trim() {
                        return Err(format!("<{open}> closed by </{name}>"));
                    }
                    continue;
                }
                let self_closing = tag.ends_with('/');
                let body = tag.trim_end_matches('/');
                let name = body.split_whitespace().next().ok_or("empty tag")?;
                if !name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == ':')
                {
                    return Err(format!("bad tag name {name:?}"));
                }
                check_attributes(&body[name.len()..])?;
                if stack.is_empty() {
                    roots += 1;
                }
                if !self_closing {
                    stack.push(name.to_owned());
                }
            } else {
                let end = rest.find('<').unwrap_or(rest.len());
                let text = &rest[..end];
                if stack.is_empty() && !text.trim().is_empty() {
                    return Err(format!("text outside the root: {text:?}"));
                }
                check_entities(text)?;
                rest = &rest[end..];
            }
        }
        match (stack.is_empty(), roots) {
            (true, 1) => Ok(()),
            (false, _) => Err(format!("unclosed {stack:?}")),
            (_, roots) => Err(format!("{roots} root elements")),
        }
    }

    /// Where a tag's `>` is, outside quoted attribute values.
    fn tag_end(tag: &str) -> Option<usize> {
        let mut quote = None;
        for (i, c) in tag.char_indices() {
            match (quote, c) {
                (None, '"' | '\'') => quote = Some(c),
                (Some(q), c) if c == q => quote = None,
                (None, '>') => return Some(i),
                (None, '<') => return None,
                _ => {}
            }
        }
        None
    }

    fn check_attributes(mut attributes: &str) -> Result<(), String> {
        let mut names = Vec::new();
        loop {
            attributes = attributes.trim_start();
            if attributes.is_empty() {
                return Ok(());
            }
            let (name, value) = attributes
                .split_once("=\"")
                .ok_or(format!("attribute without a quoted value: {attributes:?}"))?;
            if name.is_empty() || name.contains(char::is_whitespace) || names.contains(&name) {
                return Err(format!("bad or repeated attribute name {name:?}"));
            }
            names.push(name);
            let end = value.find('"').ok_or("unterminated attribute value")?;
            if value[..end].contains('<') {
                return Err(format!("< in attribute {name}"));
            }
            check_entities(&value[..end])?;
            attributes = &value[end + 1..];
        }
    }

    fn check_entities(text: &str) -> Result<(), String> {
        for (i, _) in text.match_indices('&') {
            let entity = &text[i..];
            if !["&amp;", "&lt;", "&gt;", "&quot;", "&apos;"]
                .iter()
                .any(|e| entity.starts_with(e))
            {
                return Err(format!("bare & in {text:?}"));
            }
        }
        Ok(())
    }

    /// Renders with rsvg-convert where it is installed, and checks a PNG comes out.
    fn check_renders(svg: &str) {
        let Ok(mut child) = Command::new("rsvg-convert")
            .args(["--format", "png"])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
        else {
            eprintln!("rsvg-convert is not installed; skipping the render check");
            return;
        };
        use std::io::Write as _;
        let mut stdin = child.stdin.take().expect("piped stdin");
        stdin.write_all(svg.as_bytes()).expect("feed rsvg-convert");
        drop(stdin);
        let output = child.wait_with_output().expect("run rsvg-convert");
        assert!(
            output.status.success(),
            "rsvg-convert failed: {}",
            String::from_utf8_lossy(&output.stderr)
        );
        assert!(output.stdout.starts_with(b"\x89PNG\r\n\x1a\n"));
    }

    fn check_picture(svg: &str) {
        if let Err(problem) = check_xml(svg) {
            panic!("not well-formed: {problem}\n{svg}");
        }
        for word in ["NaN", "inf"] {
            assert!(!svg.contains(word), "{word} in\n{svg}");
        }
        assert!(svg.starts_with(r#"<svg xmlns="http://www.w3.org/2000/svg" version="1.1""#));
        assert!(svg.contains(r#"role="img""#));
        check_renders(svg);
    }

    /// The text of the one `<desc>`.
    fn desc(svg: &str) -> &str {
        let start = svg
            .find("<desc")
            .and_then(|i| svg[i..].find('>').map(|j| i + j + 1));
        let start = start.expect("a desc");
        &svg[start..start + svg[start..].find("</desc>").expect("desc closes")]
    }

    /// Scores over `errors` as the RSM scorer reports them, with a band of ± `spread` around
    /// each CDF point when `spread` is given.
    fn rsm_scores(errors: &[Option<f64>], spread: Option<f64>) -> RsmScores {
        let n = errors.len();
        let mut finite: Vec<f64> = errors.iter().flatten().copied().collect();
        finite.sort_by(f64::total_cmp);
        let estimates = finite.len();
        let mean = (estimates > 0).then(|| finite.iter().sum::<f64>() / estimates as f64);
        let median = (estimates > 0).then(|| {
            let middle = estimates / 2;
            if estimates.is_multiple_of(2) {
                (finite[middle - 1] + finite[middle]) / 2.0
            } else {
                finite[middle]
            }
        });
        let cdf: Vec<[f64; 2]> = cdf_grid()
            .into_iter()
            .map(|x| {
                let within = finite.iter().filter(|e| **e <= x).count();
                [
                    x,
                    if n == 0 {
                        0.0
                    } else {
                        within as f64 / n as f64
                    },
                ]
            })
            .collect();
        let length_m = 20.0;
        let auc = if n == 0 {
            0.0
        } else {
            finite
                .iter()
                .map(|e| (1.0 - e / length_m).max(0.0))
                .sum::<f64>()
                / n as f64
        };
        let bootstrap = spread.filter(|_| n > 0).map(|s| RsmBands {
            runs: 1000,
            size: 10_000,
            seed: 7,
            mean_abs_error_m: None,
            std_abs_error_m: None,
            median_abs_error_m: None,
            max_abs_error_m: None,
            cdf: cdf
                .iter()
                .map(|[x, p]| [*x, (p - s).max(0.0), (p + s).min(1.0)])
                .collect(),
            auc: Band {
                min: auc - s / 10.0,
                max: auc + s / 10.0,
            },
        });
        RsmScores {
            queries: n,
            failures: n - estimates,
            mean_abs_error_m: mean,
            std_abs_error_m: None,
            median_abs_error_m: median,
            max_abs_error_m: finite.last().copied(),
            cdf,
            auc,
            bootstrap,
        }
    }

    fn curve(product: &str, ap: f64, points: &[[f64; 2]]) -> PrCurve {
        PrCurve {
            product_id: product.to_owned(),
            ap,
            points: points.to_vec(),
        }
    }

    fn short_scores(curves: Vec<PrCurve>) -> ShortScores {
        let aps: Vec<f64> = curves.iter().map(|c| c.ap).collect();
        let map = (!aps.is_empty()).then(|| aps.iter().sum::<f64>() / aps.len() as f64);
        ShortScores {
            queries: 40,
            ap_rule: ApRule::Voc2010,
            map,
            map_min: aps.iter().copied().reduce(f64::min),
            map_max: aps.iter().copied().reduce(f64::max),
            ap: curves
                .iter()
                .map(|c| (c.product_id.clone(), Some(c.ap)))
                .collect(),
            top1_accuracy: None,
            one_vs_all_accuracy: Default::default(),
            one_vs_all_min: None,
            one_vs_all_max: None,
            one_vs_all_mean: None,
            video_vote_accuracy: None,
            videos: 0,
            curves,
        }
    }

    /// Products prd001..prd00k with falling AP, each a three-point curve.
    fn falling_curves(k: usize) -> Vec<PrCurve> {
        (1..=k)
            .map(|i| {
                let ap = 1.0 - i as f64 / (k as f64 + 1.0);
                curve(
                    &format!("prd{i:03}"),
                    ap,
                    &[[0.2, 1.0], [0.6, ap], [1.0, ap / 2.0]],
                )
            })
            .collect()
    }

    fn sample_errors() -> Vec<Option<f64>> {
        let mut errors: Vec<Option<f64>> = (0..40).map(|i| Some(f64::from(i) * 0.07)).collect();
        errors.extend([None, None, Some(7.5), Some(0.35)]);
        errors
    }

    #[test]
    fn cdf_is_well_formed_and_states_its_numbers() {
        let errors = sample_errors();
        let scores = rsm_scores(&errors, Some(0.05));
        let svg = cdf_svg("RSM — fold C3", &errors, &scores, 2.5);
        check_picture(&svg);
        let text = desc(&svg);
        assert!(
            text.contains("over 44 queries, 2 of them failures"),
            "{text}"
        );
        let median = scores.median_abs_error_m.unwrap();
        assert!(
            text.contains(&format!("Median error {median:.2} m")),
            "{text}"
        );
        let p1 = scores.cdf[3][1];
        assert!(text.contains(&format!("P(|ε| ≤ 1 m) = {p1:.2}")), "{text}");
        assert!(text.contains(&format!("AUC {:.3}", scores.auc)), "{text}");
        assert!(
            text.contains("Bootstrap over 1000 runs of 10000 queries"),
            "{text}"
        );
        assert!(
            text.contains(&format!(
                "P(|ε| ≤ 1 m) from {:.2} to {:.2}",
                p1 - 0.05,
                p1 + 0.05
            )),
            "{text}"
        );
        assert!(text.contains("at x = 0.25, 0.50, 0.75"), "{text}");
        // Title and description are what the picture is announced by.
        assert!(svg.contains(r#"<title id="rsm-cdf-"#));
        let labelled = svg.split("aria-labelledby=\"").nth(1).unwrap();
        let labelled = &labelled[..labelled.find('"').unwrap()];
        for id in labelled.split(' ') {
            assert!(
                svg.contains(&format!(r#"id="{id}""#)),
                "{id} is not in the picture"
            );
        }
        // Ten grid points, one band, and the failures' ceiling at 42/44.
        assert_eq!(svg.matches(r##"r="3.5" fill="#ffffff""##).count(), 10 + 1);
        assert_eq!(svg.matches("<polygon").count(), 1);
        assert!(svg.contains("2 failures: the curve tops out at 0.95"));
        assert!(svg.contains(">median "));
        for tick in [">0.00<", ">1.25<", ">2.50<", ">0.0<", ">1.0<"] {
            assert!(svg.contains(tick), "tick {tick}");
        }
    }

    #[test]
    fn cdf_steps_once_per_distinct_error_and_stops_below_one() {
        let errors = [Some(0.5), Some(0.5), Some(1.0), Some(3.0), None];
        let scores = rsm_scores(&errors, None);
        let svg = cdf_svg("RSM pooled", &errors, &scores, 2.0);
        check_picture(&svg);
        let path = svg.split("<path d=\"").nth(1).unwrap();
        let path = &path[..path.find('"').unwrap()];
        let x = |e: f64| coord(LEFT + PAD + e / 2.0 * (CDF_WIDTH - 2.0 * PAD));
        let y = |p: f64| coord(TOP + PAD + (1.0 - p) * (CDF_HEIGHT - 2.0 * PAD));
        // Two errors at 0.5 m step together; 3 m is past the axis; the failure never counts.
        assert_eq!(
            path,
            format!(
                "M{},{} H{} V{} H{} V{} H{}",
                x(0.0),
                y(0.0),
                x(0.5),
                y(0.4),
                x(1.0),
                y(0.6),
                x(2.0)
            )
        );
        // Grid points past the axis are left out.
        assert_eq!(svg.matches("<circle").count(), 8 + 1);
    }

    #[test]
    fn cdf_is_deterministic() {
        let errors = sample_errors();
        let scores = rsm_scores(&errors, Some(0.03));
        let first = cdf_svg("RSM pooled", &errors, &scores, 2.5);
        let second = cdf_svg("RSM pooled", &errors.clone(), &scores.clone(), 2.5);
        assert_eq!(first, second);
        // Ids follow the title, so two pictures on one page do not clash.
        let other = cdf_svg("RSM fold C1", &errors, &scores, 2.5);
        let id = |svg: &str| svg.split("<title id=\"").nth(1).unwrap()[..20].to_owned();
        assert_ne!(id(&first), id(&other));
    }

    #[test]
    fn cdf_escapes_the_title() {
        let errors = [Some(0.1)];
        let scores = rsm_scores(&errors, None);
        let svg = cdf_svg("RSM <fold> & \"C3\"\u{7}", &errors, &scores, 2.5);
        check_picture(&svg);
        assert!(svg.contains("RSM &lt;fold&gt; &amp; &quot;C3&quot;</title>"));
        assert!(!svg.contains("<fold>"));
        assert!(!svg.contains('\u{7}'));
    }

    #[test]
    fn cdf_without_queries() {
        let scores = rsm_scores(&[], Some(0.1));
        assert!(scores.bootstrap.is_none());
        let svg = cdf_svg("RSM pooled", &[], &scores, 2.5);
        check_picture(&svg);
        assert!(svg.contains(">no queries<"));
        assert!(!svg.contains("<path"));
        assert!(desc(&svg).contains("no queries, so there is no curve"));
    }

    #[test]
    fn cdf_of_failures_only() {
        let errors = [None, None, None];
        let scores = rsm_scores(&errors, Some(0.0));
        let svg = cdf_svg("RSM fold C2", &errors, &scores, 2.5);
        check_picture(&svg);
        assert!(svg.contains("all 3 queries failed"));
        assert!(!svg.contains("<path"));
        assert!(!svg.contains(">median"), "no median line, nor its legend");
        let text = desc(&svg);
        assert!(
            text.contains("No query has an estimate, so there is no median"),
            "{text}"
        );
        assert!(text.contains("P(|ε| ≤ 1 m) = 0.00, AUC 0.000"), "{text}");
    }

    #[test]
    fn cdf_without_bootstrap_and_with_bad_numbers() {
        let errors = [Some(0.2), Some(f64::NAN), Some(f64::INFINITY), Some(0.9)];
        let mut scores = rsm_scores(&[Some(0.2), Some(0.9), None, None], None);
        scores.auc = f64::NAN;
        scores.cdf.push([f64::NAN, 0.5]);
        let svg = cdf_svg("RSM pooled", &errors, &scores, f64::NAN);
        check_picture(&svg);
        assert!(!svg.contains("<polygon"));
        assert!(svg.contains("no bootstrap band"));
        let text = desc(&svg);
        assert!(text.contains("No bootstrap band."), "{text}");
        assert!(text.contains("AUC n/a"), "{text}");
        // The errors that are not numbers count as failures.
        assert!(
            text.contains("over 4 queries, 2 of them failures"),
            "{text}"
        );
    }

    #[test]
    fn cdf_band_of_one_grid_point_shows() {
        let errors = [Some(0.1), Some(0.2)];
        let scores = rsm_scores(&errors, Some(0.1));
        let svg = cdf_svg("RSM pooled", &errors, &scores, 0.3);
        check_picture(&svg);
        assert_eq!(svg.matches("<polygon").count(), 1);
        assert!(
            svg.contains(r#"stroke-opacity="0.5""#),
            "a whisker marks it"
        );
        assert!(svg.contains(">0.30<") || svg.contains(">0.3<"));
    }

    #[test]
    fn pr_draws_the_best_and_the_worst() {
        let mut curves = falling_curves(10);
        curves[3] = curve("prd004", 0.91, &[[0.5, 1.0], [1.0, 0.8]]);
        curves[0].ap = 0.85;
        curves[9] = curve("prd017", 0.12, &[[0.1, 0.3], [1.0, 0.1]]);
        let scores = short_scores(curves);
        let svg = pr_svg("SHORT-30 & <video>, pooled", &scores, 3);
        check_picture(&svg);
        assert!(svg.contains("SHORT-30 &amp; &lt;video&gt;, pooled"));
        let text = desc(&svg);
        assert!(
            text.contains("the 3 best and the 3 worst of 10 products"),
            "{text}"
        );
        assert!(
            text.contains("Best product prd004 AP 0.91; worst prd017 AP 0.12"),
            "{text}"
        );
        assert!(
            text.contains(&format!("mAP {:.2}", scores.map.unwrap())),
            "{text}"
        );
        assert_eq!(svg.matches(r#"<g class="curve""#).count(), 6);
        assert_eq!(svg.matches(r#"<g class="legend""#).count(), 6);
        assert!(svg.contains(">best by AP<") && svg.contains(">worst by AP<"));
        assert!(svg.contains(">prd004 AP 0.91<"));
        assert!(svg.contains(">prd017 AP 0.12<"));
        // prd005 is in the middle and not drawn.
        assert!(!svg.contains(r#"data-product="prd005""#));
        for tick in [
            ">0.0<",
            ">0.2<",
            ">1.0<",
            ">recall<",
            ">precision (interpolated)<",
        ] {
            assert!(svg.contains(tick), "{tick}");
        }
        assert_eq!(svg, pr_svg("SHORT-30 & <video>, pooled", &scores, 3));
    }

    #[test]
    fn pr_names_the_curves_another_hides() {
        let perfect = [[0.5, 1.0], [1.0, 1.0], [1.0, 0.5]];
        let scores = short_scores(vec![
            curve("prd003", 1.0, &perfect),
            curve("prd001", 1.0, &perfect),
            curve("prd002", 1.0, &[[1.0, 1.0]]),
            curve("prd004", 0.5, &[[0.5, 0.5], [1.0, 0.5]]),
        ]);
        let svg = pr_svg("SHORT pooled", &scores, 3);
        check_picture(&svg);
        // prd001 draws last, on top; the same steps of the others lie under it.
        assert!(svg.contains(">prd002 AP 1.00 <tspan"));
        assert_eq!(svg.matches("(under prd001)").count(), 2);
        assert!(svg.contains(">prd004 AP 0.50</text>"));
        let last_curve = svg.rfind(r#"<g class="curve""#).unwrap();
        assert!(svg[last_curve..].starts_with(r#"<g class="curve" data-product="prd001">"#));
        let text = desc(&svg);
        assert!(
            text.contains("prd002, prd003 draw the same curve as prd001."),
            "{text}"
        );
    }

    #[test]
    fn pr_with_n_beyond_the_curves_draws_each_once() {
        let scores = short_scores(falling_curves(3));
        let svg = pr_svg("SHORT pooled", &scores, 10);
        check_picture(&svg);
        assert_eq!(svg.matches(r#"<g class="curve""#).count(), 3);
        assert!(!svg.contains(">worst by AP<"));
        assert!(desc(&svg).contains("all 3 of 3 products"));
        // Ties by AP go by product id.
        let tied = short_scores(vec![
            curve("prd002", 0.5, &[[1.0, 0.5]]),
            curve("prd001", 0.5, &[[1.0, 0.5]]),
        ]);
        let svg = pr_svg("SHORT pooled", &tied, 1);
        assert!(desc(&svg).contains("Best product prd001 AP 0.50; worst prd002 AP 0.50"));
    }

    #[test]
    fn pr_single_point_curves_and_bad_points() {
        let scores = short_scores(vec![
            curve("prd001", 1.0, &[[1.0, 1.0]]),
            curve("prd002", 0.25, &[[0.5, 0.5], [f64::NAN, 0.2]]),
            curve("prd003", 0.0, &[[0.0, 0.0]]),
            curve("prd004", f64::NAN, &[]),
        ]);
        let svg = pr_svg("SHORT pooled", &scores, 0);
        check_picture(&svg);
        let x = |r: f64| coord(LEFT + PAD + r * (PR_WIDTH - 2.0 * PAD));
        let y = |p: f64| coord(TOP + PAD + (1.0 - p) * (PR_HEIGHT - 2.0 * PAD));
        // One threshold that finds every positive: precision 1 from recall 0 to 1.
        assert!(svg.contains(&format!(
            r#"<g class="curve" data-product="prd001"><path d="M{},{} H{}""#,
            x(0.0),
            y(1.0),
            x(1.0)
        )));
        assert!(svg.contains(r#"<g class="curve" data-product="prd004"></g>"#));
        assert!(
            !svg.contains(r#"data-product="prd002""#),
            "n = 0 draws one of each"
        );
        let text = desc(&svg);
        assert!(
            text.contains("Best product prd001 AP 1.00; worst prd004 AP n/a"),
            "{text}"
        );
        // A single point that gains no recall is a dot.
        let svg = pr_svg("SHORT pooled", &scores, 2);
        check_picture(&svg);
        assert!(svg.contains(&format!(
            r#"<g class="curve" data-product="prd003"><circle cx="{}" cy="{}""#,
            x(0.0),
            y(0.0)
        )));
    }

    #[test]
    fn interpolated_precision_takes_the_best_later_precision() {
        // Precision after each threshold: 1, 0.5, 0.67, then 0.5 after full recall.
        let points = [[0.5, 1.0], [0.5, 0.5], [1.0, 2.0 / 3.0], [1.0, 0.5]];
        assert_eq!(interpolated(&points), vec![(0.5, 1.0), (1.0, 2.0 / 3.0)]);
        let dip = [[0.25, 0.5], [0.5, 0.4], [0.75, 0.6], [1.0, 0.2]];
        assert_eq!(interpolated(&dip), vec![(0.75, 0.6), (1.0, 0.2)]);
        assert!(interpolated(&[[0.0, 1.0]]).is_empty());
        assert!(interpolated(&[[f64::NAN, 1.0]]).is_empty());
    }

    #[test]
    fn pr_with_one_curve_and_with_none() {
        let one = short_scores(vec![curve("prd009", 0.4, &[[0.0, 1.0], [1.0, 0.4]])]);
        let svg = pr_svg("SHORT pooled", &one, 5);
        check_picture(&svg);
        assert!(desc(&svg).contains("The only product, prd009, has AP 0.40"));

        let none = short_scores(Vec::new());
        let svg = pr_svg("SHORT pooled", &none, 5);
        check_picture(&svg);
        assert!(svg.contains("no product has a positive query"));
        assert!(desc(&svg).contains("no product has a positive query"));
        assert!(svg.contains("mAP n/a over 0 products"));
    }

    #[test]
    fn pr_grows_for_a_long_legend() {
        let scores = short_scores(falling_curves(40));
        let svg = pr_svg("SHORT pooled", &scores, 15);
        check_picture(&svg);
        let height = TOP + 10.0 + 32.0 * PR_LEGEND_ROW + 24.0;
        assert!(svg.contains(&format!(r#"viewBox="0 0 720 {height:.0}""#)));
        assert_eq!(svg.matches(r#"<g class="legend""#).count(), 30);
    }

    #[test]
    fn ticks_are_round() {
        assert_eq!(tick_step(2.5), (0.25, 2));
        assert_eq!(tick_step(1.0), (0.1, 1));
        assert_eq!(tick_step(5.0), (0.5, 1));
        assert_eq!(tick_step(12.0), (2.0, 0));
        assert_eq!(tick_step(0.3), (0.05, 2));
        assert_eq!(fixed(-0.0001, 2), "0.00");
        assert_eq!(fixed(f64::NAN, 2), "n/a");
    }
}
