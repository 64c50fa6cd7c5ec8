use std::process::{Command, Stdio};

use super::cdf::{CDF_HEIGHT, CDF_WIDTH};
use super::pr::{PR_HEIGHT, PR_LEGEND_ROW, PR_WIDTH, interpolated};
use super::*;
use crate::types::{ApFigures, ApRule, Band, PrCurve, RsmBands, RsmScores, ShortScores, cdf_grid};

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
        cdf_average: cdf.clone(),
        mean_abs_error_average_m: None,
        mean_abs_error_std_m: None,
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
        risk_coverage: None,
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
    let figures = ApFigures {
        rule: ApRule::Voc2010,
        map,
        map_min: aps.iter().copied().reduce(f64::min),
        map_max: aps.iter().copied().reduce(f64::max),
        ap: curves
            .iter()
            .map(|c| (c.product_id.clone(), Some(c.ap)))
            .collect(),
    };
    ShortScores {
        queries: 40,
        ap_rule: ApRule::Voc2010,
        map: figures.map,
        map_min: figures.map_min,
        map_max: figures.map_max,
        ap: figures.ap.clone(),
        voc2010: figures.clone(),
        voc07: ApFigures {
            rule: ApRule::Voc07,
            ..figures
        },
        top1_accuracy: None,
        one_vs_all_accuracy: Default::default(),
        one_vs_all_min: None,
        one_vs_all_max: None,
        one_vs_all_mean: None,
        top1_recall: Default::default(),
        top1_recall_min: None,
        top1_recall_max: None,
        top1_recall_mean: None,
        video_vote_accuracy: None,
        videos: 0,
        risk_coverage: None,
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
