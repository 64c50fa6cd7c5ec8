//! Computing and storing a reference baseline on a release's benchmark (`curator baseline`):
//! the method runs on an export of the benchmark, as a researcher's code would, and its scores
//! are kept in the store beside the release, so that its exports list them in
//! `baselines.json`.

use curator_evaluate::export_dir::load_export;
use curator_evaluate::predictions::write_predictions;
use curator_schema::{BenchmarkId, Store, StoreError};

use crate::export::{ExportError, ExportRequest, export};
use crate::scores::{self, EntryKey, ScoresError};

pub use curator_evaluate::run::{Evaluation, Method};

/// Why a baseline was not computed or stored.
#[derive(Debug, thiserror::Error)]
pub enum BaselineError {
    #[error("creating a scratch folder in {}", path.display())]
    Scratch {
        path: std::path::PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Export(#[from] ExportError),
    #[error(transparent)]
    Load(#[from] curator_evaluate::EvaluateError),
    #[error(transparent)]
    Scores(#[from] ScoresError),
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// Run `method` on every fold of the benchmark of a release.
#[derive(Debug, Clone)]
pub struct BaselineRequest<'a> {
    pub release: &'a str,
    pub benchmark: BenchmarkId,
    pub method: Method,
    /// Seed of seeded splits; the method's own draws are always seeded with 0 and the fold's
    /// name, so that its published scores never move.
    pub seed: u64,
    pub jobs: usize,
}

/// A computed and stored baseline.
#[derive(Debug, Clone)]
pub struct BaselineOutcome {
    pub evaluation: Evaluation,
    /// The `computed` entry now stored for the release and benchmark.
    pub entry: serde_json::Value,
    /// The method's predictions as the CSV `curator evaluate` reads.
    pub predictions_csv: Vec<u8>,
}

/// Runs and scores the method on a scratch export of the benchmark, then stores its entry.
pub async fn compute_baseline(
    store: &Store,
    request: &BaselineRequest<'_>,
) -> Result<BaselineOutcome, BaselineError> {
    // The scratch export is hard-linked from the store and removed after the run; it lives in
    // the store's staging folder, which the next writer clears should this run be killed.
    let staging = store.blobs().tmp_dir();
    let scratch = tempfile::Builder::new()
        .prefix("baseline-")
        .tempdir_in(staging)
        .map_err(|source| BaselineError::Scratch {
            path: staging.to_path_buf(),
            source,
        })?;
    let out = scratch.path().join("export");
    let exported = export(
        store,
        &ExportRequest {
            release: request.release,
            benchmark: request.benchmark,
            out: &out,
            seed: request.seed,
            link: true,
            with_baselines: false,
            include_withdrawn: false,
            jobs: request.jobs,
            rendition: None,
            views: None,
            stills: None,
            ts3_elevation_cm: None,
        },
    )
    .await?;
    let set = load_export(&out)?;
    let method = request.method;
    let (run, evaluation) =
        tokio::task::block_in_place(|| scores::run_and_score(&set, method, 0, request.jobs))?;
    let entry = scores::entry_json(
        &set,
        method,
        &run.parameters,
        &exported.release_date,
        &evaluation,
    );
    let key = EntryKey {
        release_id: exported.release_id,
        benchmark: request.benchmark,
        split_seed: exported.split_seed,
    };
    scores::save_entry(store, key, method.as_str(), &entry).await?;
    Ok(BaselineOutcome {
        evaluation,
        entry,
        predictions_csv: write_predictions(&run.predictions),
    })
}
