//! `curator evaluate` (score predictions against an export) and `curator baseline` (run a
//! reference method on a release's benchmark and keep its scores): parse, call
//! `curator_ops`, print.

use std::path::Path;
use std::process::ExitCode;

use anyhow::{Context, Result};
use curator_ops::baseline::{BaselineRequest, Method, compute_baseline};
use curator_ops::evaluate::{ApRule, Evaluation, Scores, ScoringRequest, pooled_picture};
use curator_schema::Access;

use crate::flags::evaluate::{BaselineArgs, EvaluateArgs};
use crate::output::{open, write_atomically};

/// `curator evaluate`.
pub fn run_evaluate(args: &EvaluateArgs) -> Result<ExitCode> {
    let request = ScoringRequest {
        export: &args.dir,
        predictions: &args.predictions,
        options: args.scoring.options()?,
    };
    let evaluation = curator_ops::evaluate::evaluate(&request)?;
    if let Some(dir) = &args.picture {
        write_pictures(dir, &evaluation)?;
    }
    if args.json {
        println!("{}", serde_json::to_string(&evaluation)?);
    } else {
        print_evaluation(&evaluation);
    }
    Ok(ExitCode::SUCCESS)
}

fn write_pictures(dir: &Path, evaluation: &Evaluation) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let picture = pooled_picture(evaluation);
    let path = dir.join(picture.file_name);
    write_atomically(&path, picture.svg.as_bytes())?;
    eprintln!("{} written to {}", picture.what, path.display());
    Ok(())
}

fn metres(v: Option<f64>) -> String {
    v.map_or_else(|| "-".into(), |v| format!("{v:.3}"))
}

fn share(v: Option<f64>) -> String {
    v.map_or_else(|| "-".into(), |v| format!("{:.2}", v * 100.0))
}

fn rule_name(rule: ApRule) -> &'static str {
    match rule {
        ApRule::Voc2010 => "VOC 2010+, every recall point",
        ApRule::Voc07 => "VOC 2007, 11 points",
    }
}

fn print_evaluation(e: &Evaluation) {
    println!(
        "{} on {}, scored with {}",
        e.benchmark, e.release, e.metrics
    );
    let rows = std::iter::once(("pooled".to_string(), &e.pooled))
        .chain(e.by.iter().map(|(k, v)| (format!("  {k}"), v)))
        .chain(
            e.by_device
                .iter()
                .map(|(k, v)| (format!("  device {k}"), v)),
        )
        .chain(
            e.by_database_passes
                .iter()
                .map(|(n, v)| (format!("  {n} database passes"), v)),
        )
        .chain(
            e.by_database_device
                .iter()
                .map(|(k, v)| (format!("  database {k}"), v)),
        )
        .chain(e.folds.iter().map(|(k, v)| (format!("fold {k}"), v)));
    match &e.pooled {
        Scores::Rsm(pooled) => {
            println!(
                "{:<28} {:>7} {:>6} {:>8} {:>8} {:>8} {:>8} {:>8} {:>7}",
                "", "queries", "fail", "mean m", "std m", "median", "max m", "P(≤1m)", "AUC %"
            );
            for (name, scores) in rows {
                let Scores::Rsm(s) = scores else { continue };
                let at_one = s
                    .cdf
                    .iter()
                    .find(|p| (p[0] - 1.0).abs() < 1e-9)
                    .map(|p| p[1]);
                println!(
                    "{:<28} {:>7} {:>6} {:>8} {:>8} {:>8} {:>8} {:>8} {:>7.2}",
                    name,
                    s.queries,
                    s.failures,
                    metres(s.mean_abs_error_m),
                    metres(s.std_abs_error_m),
                    metres(s.median_abs_error_m),
                    metres(s.max_abs_error_m),
                    at_one.map_or_else(|| "-".into(), |p| format!("{p:.3}")),
                    s.auc * 100.0
                );
            }
            println!("std m above: the per-query spread of |ε| (population form)");
            print_rsm_bootstrap(pooled);
            if let Some(rc) = &pooled.risk_coverage {
                print_risk_coverage(rc, "m");
            }
        }
        Scores::Short(pooled) => {
            println!(
                "{:<28} {:>7} {:>8} {:>7} {:>7} {:>7} {:>7} {:>7} {:>9} {:>7}   (%)",
                "",
                "queries",
                "mAP 10+",
                "min",
                "max",
                "mAP 07",
                "top-1",
                "1-vs-all",
                "recall",
                "video",
            );
            for (name, scores) in rows {
                let Scores::Short(s) = scores else { continue };
                println!(
                    "{:<28} {:>7} {:>8} {:>7} {:>7} {:>7} {:>7} {:>7} {:>9} {:>7}",
                    name,
                    s.queries,
                    share(s.voc2010.map),
                    share(s.voc2010.map_min),
                    share(s.voc2010.map_max),
                    share(s.voc07.map),
                    share(s.top1_accuracy),
                    share(s.one_vs_all_mean),
                    share(s.top1_recall_mean),
                    share(s.video_vote_accuracy)
                );
            }
            println!(
                "mAP 10+: {}; mAP 07: {}; 1-vs-all: balanced one-against-all accuracy over top-1 \
                 answers, mean over products; recall: top-1 recall, mean over products; \
                 `--ap` ({}) chooses the rule of `map` in --json and of the pictures",
                rule_name(ApRule::Voc2010),
                rule_name(ApRule::Voc07),
                rule_name(pooled.ap_rule),
            );
            println!(
                "per product, pooled (%): {:<10} {:>8} {:>7} {:>9} {:>7}",
                "product", "AP 10+", "AP 07", "1-vs-all", "recall"
            );
            for (product, ap) in &pooled.voc2010.ap {
                let of = |map: &std::collections::BTreeMap<String, Option<f64>>| {
                    share(map.get(product).copied().flatten())
                };
                println!(
                    "                         {:<10} {:>8} {:>7} {:>9} {:>7}",
                    product,
                    share(*ap),
                    of(&pooled.voc07.ap),
                    of(&pooled.one_vs_all_accuracy),
                    of(&pooled.top1_recall),
                );
            }
            if let Some(rc) = &pooled.risk_coverage {
                print_risk_coverage(rc, "");
            }
        }
    }
    print_protocol_figures(e);
    if e.queries_without_prediction > 0 {
        println!(
            "{} queries had no prediction: counted as failures (RSM) or scored −∞ for every product (SHORT)",
            e.queries_without_prediction
        );
    }
    if e.abstentions > 0 {
        println!(
            "{} abstentions: counted as failures (RSM) or as queries with no score (SHORT) in \
             every figure but risk–coverage",
            e.abstentions
        );
    }
}

/// The pooled bootstrap: bands, the spread of the mean and the CDF's averages over runs.
fn print_rsm_bootstrap(s: &curator_ops::evaluate::RsmScores) {
    let Some(b) = &s.bootstrap else { return };
    println!(
        "bootstrap ({} runs of {} queries, seed {}): AUC {:.2}–{:.2} %{}",
        b.runs,
        b.size,
        b.seed,
        b.auc.min * 100.0,
        b.auc.max * 100.0,
        b.mean_abs_error_m.map_or_else(String::new, |m| format!(
            ", mean |ε| {:.3}–{:.3} m",
            m.min, m.max
        ))
    );
    println!(
        "std of the mean |ε| over the bootstrap runs: {} m (average of the runs' means {} m); \
         Table 8's σε reads as this figure, not as the per-query std ({} m)",
        metres(b.mean_abs_error_std_m),
        metres(b.mean_abs_error_average_m),
        metres(s.std_abs_error_m),
    );
    println!(
        "{:>8} {:>8} {:>9} {:>8} {:>8}",
        "x m", "P full", "P average", "min", "max"
    );
    for (([x, full], [_, average]), [_, min, max]) in s.cdf.iter().zip(&b.cdf_average).zip(&b.cdf) {
        println!("{x:>8.2} {full:>8.3} {average:>9.3} {min:>8.3} {max:>8.3}");
    }
}

/// Risk–coverage of the pooled queries: the area, the points at 90 % and 80 % coverage and the
/// curve's first step to each tenth of coverage (the whole curve is in `--json`). `unit` is the risk's ("m" for RSM, "" for a rate).
fn print_risk_coverage(rc: &curator_ops::evaluate::RiskCoverage, unit: &str) {
    let risk = |r: f64| {
        if unit.is_empty() {
            format!("{:.2} %", r * 100.0)
        } else {
            format!("{r:.3} {unit}")
        }
    };
    let point = |p: &Option<curator_ops::evaluate::RiskPoint>| {
        p.map_or_else(
            || "not reached".to_owned(),
            |p| {
                format!(
                    "risk {} at coverage {:.2} % ({} queries{})",
                    risk(p.risk),
                    p.coverage * 100.0,
                    p.accepted,
                    p.accuracy.map_or_else(String::new, |a| format!(
                        ", top-1 accuracy {:.2} %",
                        a * 100.0
                    ))
                )
            },
        )
    };
    println!(
        "risk–coverage (risk: {}): {} abstained, {} without prediction, {} without confidence; \
         largest coverage {:.2} %",
        rc.risk,
        rc.abstained,
        rc.without_prediction,
        rc.without_confidence,
        rc.max_coverage * 100.0
    );
    println!(
        "  AURC {}",
        rc.aurc.map_or_else(
            || "-".to_owned(),
            |a| if unit.is_empty() {
                format!("{:.4}", a)
            } else {
                format!("{a:.4} {unit}")
            }
        )
    );
    println!("  at 90 % coverage: {}", point(&rc.at_90));
    println!("  at 80 % coverage: {}", point(&rc.at_80));
    let mut shown = 0;
    for tenth in 1..=10usize {
        if let Some(p) = rc
            .points
            .iter()
            .find(|p| p.accepted * 10 >= tenth * rc.queries)
            .filter(|p| p.accepted > shown)
        {
            shown = p.accepted;
            println!(
                "  first step to {:>3} % coverage: {}",
                tenth * 10,
                point(&Some(*p))
            );
        }
    }
}

/// `curator baseline`.
pub async fn run_baseline_command(
    store_path: &Path,
    args: &BaselineArgs,
    jobs: usize,
) -> Result<ExitCode> {
    let method = Method::parse(&args.method)
        .with_context(|| format!("--method {:?}: expected random or appearance", args.method))?;
    let request = BaselineRequest {
        release: &args.release,
        benchmark: args.benchmark,
        method,
        seed: args.seed,
        jobs,
    };
    let store = open(store_path, Access::Write).await?;
    let result = compute_baseline(&store, &request).await;
    store.close().await;
    let outcome = result?;
    if let Some(path) = &args.predictions_out {
        write_atomically(path, &outcome.predictions_csv)?;
    }
    let entry = &outcome.entry;
    if args.json {
        println!("{}", serde_json::to_string(entry)?);
    } else {
        println!(
            "{} baseline ({}):",
            method.as_str(),
            entry["parameters"]["method"]
                .as_str()
                .unwrap_or(method.as_str())
        );
        print_evaluation(&outcome.evaluation);
        println!(
            "stored with {}: `curator export {} --benchmark {}` lists it in baselines.json",
            args.release, args.release, args.benchmark
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// The figures of the benchmarks that have their own: path identification and voting.
fn print_protocol_figures(e: &Evaluation) {
    if let Some(path) = &e.path_identification {
        println!(
            "path identification: correct corridor {} % of {} queries ({} right, {} answered); \
             a wrong corridor counts as a failure in the figures above",
            share(path.pooled.correct_corridor_rate),
            path.pooled.queries,
            path.pooled.right,
            path.pooled.answered
        );
        for (corridor, rate) in &path.pooled.by_corridor {
            println!(
                "  {corridor:<26} {:>7} queries, correct corridor {} %",
                rate.queries,
                share(rate.rate)
            );
        }
        for (device, scores) in &path.by_device {
            println!(
                "  device {device:<19} {:>7} queries, correct corridor {} %",
                scores.queries,
                share(scores.correct_corridor_rate)
            );
        }
        let right = &path.position_when_right;
        println!(
            "position error when the corridor is right: {} queries, mean {} m, median {} m, \
             AUC {:.2} %",
            right.queries,
            metres(right.mean_abs_error_m),
            metres(right.median_abs_error_m),
            right.auc * 100.0
        );
    }
    if let Some(votes) = &e.vote {
        let pooled = &votes.pooled;
        println!(
            "sequential-frame voting: {} videos, {} frames; accuracy (%) over videos, per product \
             with the std across its videos:",
            pooled.videos, pooled.frames
        );
        let mut header = format!("  {:<10} {:>7}", "product", "single");
        for at in &pooled.by_frames {
            header.push_str(&format!(" {:>14}", format!("N={}", at.frames)));
        }
        println!("{header}");
        for (product, single) in &pooled.single_frame {
            let mut line = format!("  {product:<10} {:>7.1}", single * 100.0);
            for at in &pooled.by_frames {
                let cell = at.products.get(product).map_or_else(
                    || "-".to_owned(),
                    |p| format!("{:.1} ({:.1})", p.accuracy * 100.0, p.std * 100.0),
                );
                line.push_str(&format!(" {cell:>14}"));
            }
            println!("{line}");
        }
        let mut line = format!("  {:<10} {:>7}", "all videos", "");
        for at in &pooled.by_frames {
            line.push_str(&format!(" {:>14}", share(at.accuracy)));
        }
        println!("{line}");
    }
}
