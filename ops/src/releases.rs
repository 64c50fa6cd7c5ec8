//! The read models of the releases pages: every release, one release with what it holds and
//! the benchmarks it can be exported as (with the reference baselines the store keeps for
//! them), and the difference between two releases.

use curator_export::benchmarks::{self, Benchmark};
use curator_export::diff::{DiffError, ReleaseDiff};
use curator_export::manifest::Manifest;
use curator_export::prepare::{PrepareError, find_release};
use curator_schema::{ReleaseRow, Store, StoreError};

/// The seed of the splits a release page lists baselines for: the one `export` uses unless
/// told otherwise.
const DEFAULT_SPLIT_SEED: u64 = 0;

/// Every release, newest first.
pub async fn list(store: &Store) -> Result<Vec<ReleaseRow>, StoreError> {
    let mut releases = store.releases().await?;
    releases.sort_by_key(|r| std::cmp::Reverse(r.created_unix_ns));
    Ok(releases)
}

/// One release as its page shows it.
#[derive(Debug, Clone)]
pub struct ReleaseView {
    pub row: ReleaseRow,
    pub manifest: Manifest,
    /// The benchmarks of its dataset, in `curator benchmarks` order.
    pub benchmarks: Vec<BenchmarkView>,
    /// The other releases of the same dataset, newest first, to compare it with.
    pub siblings: Vec<String>,
    /// Its records whose volunteers withdrew their consent since: its exports leave them out.
    pub withdrawn: Vec<String>,
}

/// A benchmark a release can be exported as, with the baselines computed on it so far.
#[derive(Debug, Clone)]
pub struct BenchmarkView {
    pub benchmark: Benchmark,
    pub baselines: Vec<BaselineFigures>,
}

/// A reference method's headline scores on a benchmark of a release.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BaselineFigures {
    pub method: String,
    pub tool_version: String,
    /// `median |ε| 0.42 m, AUC 91.3 %` or `mAP 66.7 %, top-1 50.0 %`.
    pub headline: String,
}

/// Release `name` with its benchmarks and stored baselines.
pub async fn show(store: &Store, name: &str) -> Result<ReleaseView, PrepareError> {
    let (row, manifest) = find_release(store, name).await?;
    let mut views = Vec::new();
    for benchmark in benchmarks::benchmarks()
        .into_iter()
        .filter(|b| b.dataset.as_str() == row.dataset)
    {
        let stored = store
            .baselines(row.release_id, &benchmark.name(), DEFAULT_SPLIT_SEED)
            .await?;
        let baselines = stored
            .into_iter()
            .map(|b| {
                let entry: serde_json::Value =
                    serde_json::from_str(&b.entry).unwrap_or(serde_json::Value::Null);
                BaselineFigures {
                    headline: headline(&entry["scores"]["pooled"]),
                    method: b.method,
                    tool_version: b.tool_version,
                }
            })
            .collect();
        views.push(BenchmarkView {
            benchmark,
            baselines,
        });
    }
    let siblings = list(store)
        .await?
        .into_iter()
        .filter(|r| r.dataset == row.dataset && r.name != row.name)
        .map(|r| r.name)
        .collect();
    let withdrawn = crate::consent::withdrawn_records(store, &manifest).await?;
    Ok(ReleaseView {
        row,
        manifest,
        benchmarks: views,
        siblings,
        withdrawn,
    })
}

/// The headline figures of pooled scores: RSM's median absolute error and AUC, SHORT's mAP
/// and top-1 accuracy.
pub fn headline(pooled: &serde_json::Value) -> String {
    let figure = |key: &str| pooled[key].as_f64();
    let percent =
        |key: &str| figure(key).map_or_else(|| "-".into(), |v| format!("{:.1} %", v * 100.0));
    if figure("auc").is_some() {
        format!(
            "median |ε| {} m, AUC {}",
            figure("median_abs_error_m").map_or_else(|| "-".into(), |m| format!("{m:.2}")),
            percent("auc")
        )
    } else {
        format!("mAP {}, top-1 {}", percent("map"), percent("top1_accuracy"))
    }
}

/// Why two releases could not be compared.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    #[error(transparent)]
    Release(#[from] PrepareError),
    #[error(transparent)]
    Diff(#[from] DiffError),
}

/// What changed from release `from` to release `to`.
pub async fn compare(store: &Store, from: &str, to: &str) -> Result<ReleaseDiff, CompareError> {
    let (_, a) = find_release(store, from).await?;
    let (_, b) = find_release(store, to).await?;
    Ok(curator_export::diff::diff(&a, &b)?)
}
