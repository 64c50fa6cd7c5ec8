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

fn print_evaluation(e: &Evaluation) {
    println!(
        "{} on {}, scored with {}",
        e.benchmark, e.release, e.metrics
    );
    let rows = std::iter::once(("pooled".to_string(), &e.pooled))
        .chain(e.by.iter().map(|(k, v)| (format!("  {k}"), v)))
        .chain(e.folds.iter().map(|(k, v)| (format!("fold {k}"), v)));
    match &e.pooled {
        Scores::Rsm(_) => {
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
            if let Scores::Rsm(s) = &e.pooled
                && let Some(b) = &s.bootstrap
            {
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
            }
        }
        Scores::Short(pooled) => {
            println!(
                "{:<28} {:>7} {:>7} {:>7} {:>7} {:>7} {:>9} {:>7}   (%, AP {})",
                "",
                "queries",
                "mAP",
                "min",
                "max",
                "top-1",
                "1-vs-all",
                "video",
                match pooled.ap_rule {
                    ApRule::Voc2010 => "VOC 2010+, every recall point",
                    ApRule::Voc07 => "VOC 2007, 11 points",
                }
            );
            for (name, scores) in rows {
                let Scores::Short(s) = scores else { continue };
                println!(
                    "{:<28} {:>7} {:>7} {:>7} {:>7} {:>7} {:>9} {:>7}",
                    name,
                    s.queries,
                    share(s.map),
                    share(s.map_min),
                    share(s.map_max),
                    share(s.top1_accuracy),
                    share(s.one_vs_all_mean),
                    share(s.video_vote_accuracy)
                );
            }
        }
    }
    if e.queries_without_prediction > 0 {
        println!(
            "{} queries had no prediction: counted as failures (RSM) or scored −∞ for every product (SHORT)",
            e.queries_without_prediction
        );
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
