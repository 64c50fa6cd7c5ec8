//! `curator evaluate` (score predictions against an export) and `curator baseline` (run a
//! reference method on a release's benchmark and keep its scores).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::Args;
use curator_evaluate::export_dir::{ExportSet, load_export};
use curator_evaluate::predictions::{read_predictions, write_predictions};
use curator_evaluate::run::{Evaluation, Method, Options, Scores, evaluate, run_baseline};
use curator_evaluate::{ApRule, Bootstrap};
use curator_schema::Access;

#[derive(Debug, Args)]
pub struct EvaluateArgs {
    /// An export folder (`curator export`): it says which benchmark and release it is.
    dir: PathBuf,
    /// The method's predictions: RSM `record_id,position_m` or `record_id,matched_record_id`;
    /// SHORT `record_id,product_id,score` (optionally with a `fold` column).
    #[arg(long)]
    predictions: PathBuf,
    #[command(flatten)]
    scoring: ScoringArgs,
    /// Write the pictures here: the error CDF with its bootstrap band (RSM), precision/recall
    /// curves of the best and worst products (SHORT), as SVG.
    #[arg(long)]
    picture: Option<PathBuf>,
    /// Print one JSON object: benchmark, pooled, folds, by (corridor or group).
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Clone, Args)]
pub struct ScoringArgs {
    /// SHORT: the AP rule, voc2010 (every recall point, the default) or voc07 (11 points).
    #[arg(long, default_value = "voc2010")]
    ap: String,
    /// RSM: bootstrap runs and queries per run, RUNS,SIZE (0,0 turns it off).
    #[arg(long, default_value = "1000,10000")]
    bootstrap: String,
    /// RSM: the bootstrap's seed.
    #[arg(long, default_value_t = Bootstrap::default().seed)]
    bootstrap_seed: u64,
}

impl ScoringArgs {
    fn options(&self) -> Result<Options> {
        let rule = match self.ap.as_str() {
            "voc2010" => ApRule::Voc2010,
            "voc07" => ApRule::Voc07,
            other => bail!("--ap {other:?}: expected voc2010 or voc07"),
        };
        let (runs, size) = self.bootstrap.split_once(',').with_context(|| {
            format!(
                "--bootstrap {:?}: expected RUNS,SIZE like 1000,10000",
                self.bootstrap
            )
        })?;
        let parse = |v: &str| {
            v.trim().parse::<usize>().with_context(|| {
                format!(
                    "--bootstrap {:?}: {v:?} is not a whole number",
                    self.bootstrap
                )
            })
        };
        Ok(Options {
            rule,
            bootstrap: Bootstrap {
                runs: parse(runs)?,
                size: parse(size)?,
                seed: self.bootstrap_seed,
            },
        })
    }
}

#[derive(Debug, Args)]
pub struct BaselineArgs {
    /// The release, like rsm-1.0.0.
    release: String,
    /// The benchmark (see `curator benchmarks`).
    #[arg(long)]
    benchmark: String,
    /// random (a random database frame or product, seeded: the published sanity check) or
    /// appearance (gradient-orientation histograms for RSM, colour and gradient histograms for
    /// SHORT, compared with χ²).
    #[arg(long)]
    method: String,
    /// Seed of seeded splits (short-by-volunteer). The random method's own draws are always
    /// seeded with 0 and the fold's name, so that its published scores never move.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Also write the method's predictions here (CSV, as `curator evaluate` reads them).
    #[arg(long)]
    predictions_out: Option<PathBuf>,
    /// Print the scores as one JSON object.
    #[arg(long)]
    json: bool,
}

/// The `computed` entry of baselines.json: the method, its parameters, the release and its
/// date, the tool version, and the scores.
pub fn baseline_entry(
    set: &ExportSet,
    method: Method,
    release_date: &str,
    jobs: usize,
) -> Result<serde_json::Value> {
    let (run, evaluation) = run_and_score(set, method, 0, jobs)?;
    Ok(entry_json(
        set,
        method,
        &run.parameters,
        release_date,
        &evaluation,
    ))
}

fn run_and_score(
    set: &ExportSet,
    method: Method,
    seed: u64,
    jobs: usize,
) -> Result<(curator_evaluate::run::BaselineRun, Evaluation)> {
    let run = run_baseline(set, method, seed, jobs).with_context(|| {
        format!(
            "running the {} baseline on {}",
            method.as_str(),
            set.benchmark
        )
    })?;
    let evaluation = evaluate(set, &run.predictions, Options::default())
        .with_context(|| format!("scoring the {} baseline", method.as_str()))?;
    Ok((run, evaluation))
}

fn entry_json(
    set: &ExportSet,
    method: Method,
    parameters: &serde_json::Value,
    release_date: &str,
    evaluation: &Evaluation,
) -> serde_json::Value {
    serde_json::json!({
        "kind": "computed",
        "method": method.as_str(),
        "parameters": parameters,
        "release": set.release,
        "release_date": release_date,
        "manifest_sha256": set.manifest_sha256,
        "tool_version": env!("CARGO_PKG_VERSION"),
        "benchmark": set.benchmark,
        "scores": evaluation,
    })
}

/// `curator evaluate`.
pub fn run_evaluate(args: &EvaluateArgs) -> Result<ExitCode> {
    let options = args.scoring.options()?;
    let set = load_export(&args.dir)?;
    let predictions = read_predictions(&args.predictions, &set.dataset)?;
    let evaluation = evaluate(&set, &predictions, options)
        .with_context(|| format!("scoring {}", args.predictions.display()))?;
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
    let title = format!("{} on {}", evaluation.benchmark, evaluation.release);
    match &evaluation.pooled {
        Scores::Rsm(scores) => {
            let path = dir.join("cdf.svg");
            let svg = curator_evaluate::picture::cdf_svg(
                &format!("{title}: error CDF, pooled"),
                &evaluation.abs_errors,
                scores,
                2.5,
            );
            crate::write_atomically(&path, svg.as_bytes())?;
            eprintln!("error CDF written to {}", path.display());
        }
        Scores::Short(scores) => {
            let path = dir.join("pr.svg");
            let svg = curator_evaluate::picture::pr_svg(
                &format!("{title}: precision/recall, pooled"),
                scores,
                3,
            );
            crate::write_atomically(&path, svg.as_bytes())?;
            eprintln!("precision/recall curves written to {}", path.display());
        }
    }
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
    let store = crate::open(store_path, Access::Write).await?;
    let result = baseline_in_store(&store, args, method, jobs).await;
    store.close().await;
    let (evaluation, entry) = result?;
    if args.json {
        println!("{}", serde_json::to_string(&entry)?);
    } else {
        println!(
            "{} baseline ({}):",
            method.as_str(),
            entry["parameters"]["method"]
                .as_str()
                .unwrap_or(method.as_str())
        );
        print_evaluation(&evaluation);
        println!(
            "stored with {}: `curator export {} --benchmark {}` lists it in baselines.json",
            args.release, args.release, args.benchmark
        );
    }
    Ok(ExitCode::SUCCESS)
}

async fn baseline_in_store(
    store: &curator_schema::Store,
    args: &BaselineArgs,
    method: Method,
    jobs: usize,
) -> Result<(Evaluation, serde_json::Value)> {
    // The method runs on an export of the benchmark, as a researcher's would: one made for
    // the run, hard-linked from the store, and removed after it (in the store's staging
    // folder, which the next writer clears should this run be killed).
    let staging = store.blobs().tmp_dir();
    let scratch = tempfile::Builder::new()
        .prefix("baseline-")
        .tempdir_in(staging)
        .with_context(|| format!("creating a scratch folder in {}", staging.display()))?;
    let out = scratch.path().join("export");
    let request = crate::release::ExportRequest {
        release: &args.release,
        benchmark: &args.benchmark,
        out: &out,
        seed: args.seed,
        link: true,
        with_baselines: false,
        jobs,
    };
    crate::release::export_with(store, &request).await?;
    let set = load_export(&out)?;
    let (run, evaluation) = tokio::task::block_in_place(|| run_and_score(&set, method, 0, jobs))?;
    if let Some(path) = &args.predictions_out {
        crate::write_atomically(path, &write_predictions(&run.predictions))?;
    }
    let releases = store.releases().await?;
    let row = releases
        .iter()
        .find(|r| r.name == args.release)
        .context("the release vanished")?;
    let manifest =
        curator_export::release::read_manifest(store, row).map_err(anyhow::Error::msg)?;
    let entry = entry_json(
        &set,
        method,
        &run.parameters,
        &manifest.created,
        &evaluation,
    );
    store
        .save_baseline(&curator_schema::BaselineResult {
            release_id: row.release_id,
            benchmark: args.benchmark.clone(),
            split_seed: if args.benchmark == "short-by-volunteer" {
                args.seed
            } else {
                0
            },
            method: method.as_str().into(),
            tool_version: env!("CARGO_PKG_VERSION").into(),
            entry: serde_json::to_string(&entry)?,
        })
        .await?;
    Ok((evaluation, entry))
}
