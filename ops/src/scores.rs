//! The computed-baseline record: a reference method run on an export folder, scored with the
//! pinned metrics, written as the `computed` entry of `baselines.json`, and kept in the store
//! so that the next export of the same release and benchmark reuses it. Shared by
//! [`crate::export`] (which computes what the store lacks) and [`crate::baseline`].

use curator_evaluate::EvaluateError;
use curator_evaluate::export_dir::ExportSet;
use curator_evaluate::run::{BaselineRun, Evaluation, Method, Options, evaluate, run_baseline};
use curator_schema::{BaselineResult, BenchmarkId, Store, StoreError};

/// The version of curator that computed a score, recorded beside it.
pub(crate) const TOOL_VERSION: &str = env!("CARGO_PKG_VERSION");

/// A reference method that could not be run or scored.
#[derive(Debug, thiserror::Error)]
pub enum ScoresError {
    #[error("running the {method} baseline on {benchmark}")]
    Run {
        method: &'static str,
        benchmark: String,
        source: EvaluateError,
    },
    #[error("scoring the {method} baseline")]
    Score {
        method: &'static str,
        source: EvaluateError,
    },
}

/// Runs `method` on every fold of the export and scores its predictions with the default
/// (pinned) options.
pub(crate) fn run_and_score(
    set: &ExportSet,
    method: Method,
    seed: u64,
    jobs: usize,
) -> Result<(BaselineRun, Evaluation), ScoresError> {
    let run = run_baseline(set, method, seed, jobs).map_err(|source| ScoresError::Run {
        method: method.as_str(),
        benchmark: set.benchmark.clone(),
        source,
    })?;
    let evaluation = evaluate(set, &run.predictions, Options::default()).map_err(|source| {
        ScoresError::Score {
            method: method.as_str(),
            source,
        }
    })?;
    Ok((run, evaluation))
}

/// The `computed` entry of `baselines.json`: the method, its parameters, the release and its
/// date, the tool version, and the scores.
pub(crate) fn entry_json(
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
        "tool_version": TOOL_VERSION,
        "benchmark": set.benchmark,
        "scores": evaluation,
    })
}

/// Runs and scores `method` (its own draws seeded with 0) and gives its `computed` entry.
pub(crate) fn baseline_entry(
    set: &ExportSet,
    method: Method,
    release_date: &str,
    jobs: usize,
) -> Result<serde_json::Value, ScoresError> {
    let (run, evaluation) = run_and_score(set, method, 0, jobs)?;
    Ok(entry_json(
        set,
        method,
        &run.parameters,
        release_date,
        &evaluation,
    ))
}

/// Where a computed entry is kept: the release, the benchmark and the seed its splits
/// depend on.
#[derive(Debug, Clone, Copy)]
pub(crate) struct EntryKey {
    pub release_id: i64,
    pub benchmark: BenchmarkId,
    pub split_seed: u64,
}

/// Keeps (or replaces) the entry of `method` under `key`.
pub(crate) async fn save_entry(
    store: &Store,
    key: EntryKey,
    method: &str,
    entry: &serde_json::Value,
) -> Result<(), StoreError> {
    store
        .save_baseline(&BaselineResult {
            release_id: key.release_id,
            benchmark: key.benchmark.to_string(),
            split_seed: key.split_seed,
            method: method.to_string(),
            tool_version: TOOL_VERSION.to_string(),
            entry: entry.to_string(),
        })
        .await
}
