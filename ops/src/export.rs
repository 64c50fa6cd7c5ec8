//! Exporting one benchmark of a release to a folder, with or without computing the reference
//! baselines on it. Scores the store already has for the release and benchmark are always
//! listed in `baselines.json`; freshly computed ones are stored so that the next export reuses
//! them. Used by `curator export`, `curator baseline` (on a scratch export) and the demo.

use std::path::Path;
use std::sync::Mutex;

use curator_evaluate::export_dir::load_export;
use curator_evaluate::run::Method;
use curator_export::prepare::{PrepareError, PreparedExport, prepare_export};
use curator_export::write::BaselineFailure;
use curator_export::write::{ExportOptions, ExportSummary, write_export};
use curator_schema::{Access, BenchmarkId, Store, StoreError};

use crate::scores::{self, EntryKey};

/// Why an export was not made.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error(transparent)]
    Prepare(#[from] PrepareError),
    #[error(transparent)]
    Write(#[from] curator_export::write::ExportError),
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// What to export, and how.
#[derive(Debug, Clone)]
pub struct ExportRequest<'a> {
    /// The release's name, like `short-1.0.0`.
    pub release: &'a str,
    pub benchmark: BenchmarkId,
    /// The folder to create; it must not exist.
    pub out: &'a Path,
    /// Seed of seeded splits.
    pub seed: u64,
    /// Hard-link the files that need no change instead of copying them.
    pub link: bool,
    /// Compute the reference baselines that the store has no scores of for this release and
    /// benchmark (stored ones are always included).
    pub with_baselines: bool,
    /// Keep the records of volunteers who withdrew their consent (maintainers' audits).
    pub include_withdrawn: bool,
    pub jobs: usize,
}

impl ExportRequest<'_> {
    /// How the store must be opened: computing baselines stores their scores, so it needs
    /// the writer's lock; a plain export only reads.
    pub fn access(&self) -> Access {
        if self.with_baselines {
            Access::Write
        } else {
            Access::Read
        }
    }
}

/// A finished export.
#[derive(Debug, Clone)]
pub struct ExportOutcome {
    pub summary: ExportSummary,
    /// The `computed` entries of its `baselines.json`, sorted by method.
    pub computed: Vec<serde_json::Value>,
    /// How many published figures its `baselines.json` lists beside them.
    pub published: usize,
    /// The release's row id and creation date (from its manifest).
    pub release_id: i64,
    pub release_date: String,
    /// The seed the splits depend on (0 unless the benchmark's splits are seeded).
    pub split_seed: u64,
    /// Records of the release whose volunteers withdrew their consent since: left out of the
    /// export unless `withdrawn_included`.
    pub withdrawn: Vec<String>,
    pub withdrawn_included: bool,
}

/// The reference methods a full set of computed baselines holds.
const REFERENCE_METHODS: [Method; 2] = [Method::Random, Method::Appearance];

/// Makes one export. With `with_baselines`, the reference methods the store has no scores of
/// are run on the export being built, and their scores are stored after it is in place.
pub async fn export(
    store: &Store,
    request: &ExportRequest<'_>,
) -> Result<ExportOutcome, ExportError> {
    let prepared = prepare_export(
        store,
        request.release,
        request.benchmark,
        request.seed,
        request.include_withdrawn,
    )
    .await?;
    let PreparedExport {
        row,
        manifest,
        split_seed,
        stored,
        ..
    } = &prepared;
    let missing: Vec<Method> = if request.with_baselines {
        REFERENCE_METHODS
            .into_iter()
            .filter(|m| !stored.iter().any(|(method, _)| method == m.as_str()))
            .collect()
    } else {
        Vec::new()
    };
    let options = ExportOptions {
        out: request.out.to_path_buf(),
        jobs: request.jobs,
        link: request.link,
        seed: request.seed,
    };
    let release_date = manifest.created.clone();
    let jobs = request.jobs;
    let fresh = Mutex::new(Vec::<(String, serde_json::Value)>::new());
    let all = Mutex::new(Vec::<serde_json::Value>::new());
    let computed = |root: &Path| -> Result<Vec<serde_json::Value>, BaselineFailure> {
        let mut entries = stored.clone();
        if !missing.is_empty() {
            let set = load_export(root)?;
            for &method in &missing {
                tracing::info!(method = method.as_str(), "computing a baseline");
                let entry = scores::baseline_entry(&set, method, &release_date, jobs)?;
                fresh
                    .lock()
                    .expect("no panic while holding it")
                    .push((method.as_str().to_string(), entry.clone()));
                entries.push((method.as_str().to_string(), entry));
            }
        }
        entries.sort_by(|a, b| a.0.cmp(&b.0));
        let entries: Vec<serde_json::Value> = entries.into_iter().map(|(_, e)| e).collect();
        *all.lock().expect("no panic while holding it") = entries.clone();
        Ok(entries)
    };
    let summary = tokio::task::block_in_place(|| {
        write_export(
            store.blobs(),
            manifest,
            row.manifest_sha256,
            &prepared.benchmark,
            &prepared.folds,
            &options,
            &computed,
        )
    })?;
    let key = EntryKey {
        release_id: row.release_id,
        benchmark: request.benchmark,
        split_seed: *split_seed,
    };
    for (method, entry) in fresh.into_inner().expect("no panic while holding it") {
        scores::save_entry(store, key, &method, &entry).await?;
    }
    Ok(ExportOutcome {
        summary,
        computed: all.into_inner().expect("no panic while holding it"),
        published: curator_export::published::published_figure_count(request.benchmark),
        release_id: row.release_id,
        release_date,
        split_seed: *split_seed,
        withdrawn: prepared.withdrawn.clone(),
        withdrawn_included: prepared.withdrawn_included,
    })
}
