//! Flags of `evaluate` and `baseline`, and the scoring options they parse to.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use curator_ops::evaluate::{ApRule, Bootstrap, Options};
use curator_schema::BenchmarkId;

#[derive(Debug, Args)]
pub struct EvaluateArgs {
    /// An export folder (`curator export`): it says which benchmark and release it is.
    pub dir: PathBuf,
    /// The method's predictions: RSM `record_id,position_m` or `record_id,matched_record_id`;
    /// SHORT `record_id,product_id,score` (optionally with a `fold` column, and with
    /// `confidence` and `abstain` columns for risk–coverage).
    #[arg(long)]
    pub predictions: PathBuf,
    #[command(flatten)]
    pub scoring: ScoringArgs,
    /// Write the pictures here: the error CDF with its bootstrap band (RSM), precision/recall
    /// curves of the best and worst products (SHORT), as SVG.
    #[arg(long)]
    pub picture: Option<PathBuf>,
    /// Print one JSON object: benchmark, pooled, folds, by (corridor or group), by_device.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Clone, Args)]
pub struct ScoringArgs {
    /// SHORT: the AP rule of `map`, `ap` and the pictures, voc2010 (every recall point, the
    /// default) or voc07 (11 points); both rules are always reported too.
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
    pub fn options(&self) -> Result<Options> {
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
    pub release: String,
    /// The benchmark (see `curator benchmarks`).
    #[arg(long)]
    pub benchmark: BenchmarkId,
    /// random (a random database frame or product, seeded: the published sanity check) or
    /// appearance (gradient-orientation histograms for RSM, colour and gradient histograms for
    /// SHORT, compared with χ²).
    #[arg(long)]
    pub method: String,
    /// Seed of seeded splits (short-by-volunteer). The random method's own draws are always
    /// seeded with 0 and the fold's name, so that its published scores never move.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Also write the method's predictions here (CSV, as `curator evaluate` reads them).
    #[arg(long)]
    pub predictions_out: Option<PathBuf>,
    /// Print the scores as one JSON object.
    #[arg(long)]
    pub json: bool,
}
