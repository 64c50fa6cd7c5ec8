//! Everything an export needs before its files are written: the release (by name) and its
//! manifest, the benchmark's folds checked for duplicates across sides, and the baseline scores
//! the store already has for them. Shared by `curator export` and the service's downloads.

use std::collections::BTreeSet;

use curator_schema::{BenchmarkId, ReleaseRow, Store, StoreError};

use crate::benchmarks::{self, Benchmark, BenchmarkError, Fold, FoldParameters};
use crate::manifest::Manifest;
use crate::release::StoredManifestError;

/// An export ready to be written.
#[derive(Debug, Clone)]
pub struct PreparedExport {
    pub row: ReleaseRow,
    pub manifest: Manifest,
    pub benchmark: Benchmark,
    pub folds: Vec<Fold>,
    /// The parameter the splits depend on, under which their baselines are kept: the seed of
    /// a seeded benchmark (`short-by-volunteer`, `rsm-db-size`), TS3's elevation in cm for
    /// the `short30-<group>-ts3` benchmarks at another elevation than 47 cm, 0 for the others.
    pub split_seed: u64,
    /// Stored baseline entries as `(method, entry)`, sorted by method.
    pub stored: Vec<(String, serde_json::Value)>,
    /// Record ids of the release whose volunteers withdrew their consent since: left out of
    /// `manifest` unless `withdrawn_included`.
    pub withdrawn: Vec<String>,
    pub withdrawn_included: bool,
}

/// Why an export cannot be prepared.
#[derive(Debug, thiserror::Error)]
pub enum PrepareError {
    #[error("no release {name:?}: the store has no releases yet")]
    NoReleases { name: String },
    #[error("no release {name:?}; the releases are: {known}")]
    NoRelease { name: String, known: String },
    #[error(transparent)]
    Manifest(#[from] StoredManifestError),
    #[error(transparent)]
    Benchmark(#[from] BenchmarkError),
    #[error("the stored {method} baseline of {release} is not JSON: {source}")]
    Baseline {
        method: String,
        release: String,
        source: serde_json::Error,
    },
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// The release called `name` (`rsm-1.0.0`) and its manifest, checked against its hash.
pub async fn find_release(
    store: &Store,
    name: &str,
) -> Result<(ReleaseRow, Manifest), PrepareError> {
    let releases = store.releases().await?;
    let Some(row) = releases.iter().find(|r| r.name == name).cloned() else {
        if releases.is_empty() {
            return Err(PrepareError::NoReleases { name: name.into() });
        }
        return Err(PrepareError::NoRelease {
            name: name.into(),
            known: releases
                .iter()
                .map(|r| r.name.as_str())
                .collect::<Vec<_>>()
                .join(", "),
        });
    };
    let manifest = crate::release::read_manifest(store, &row)?;
    Ok((row, manifest))
}

/// Prepares the export of `benchmark` from the release `release`. The records of volunteers
/// who withdrew their consent are left out (and the export's notes say so), unless
/// `include_withdrawn` (the maintainers' own audits).
pub async fn prepare_export(
    store: &Store,
    release: &str,
    benchmark: BenchmarkId,
    parameters: FoldParameters,
    include_withdrawn: bool,
) -> Result<PreparedExport, PrepareError> {
    let (row, released) = find_release(store, release).await?;
    let volunteers: BTreeSet<String> = store
        .withdrawals()
        .await?
        .into_iter()
        .map(|w| w.volunteer)
        .collect();
    let (manifest, withdrawn) = if include_withdrawn {
        let withdrawn = released.records_of(&volunteers);
        (released, withdrawn)
    } else {
        let (mut kept, withdrawn) = released.without_volunteers(&volunteers);
        if !withdrawn.is_empty() {
            let note = format!(
                "{} record(s) of this release are left out of this export: their volunteers \
                 withdrew their consent after the release was made.",
                withdrawn.len()
            );
            kept.notes = if kept.notes.trim().is_empty() {
                note
            } else {
                format!("{}\n\n{note}", kept.notes)
            };
        }
        (kept, withdrawn)
    };
    let folds = benchmarks::folds_with(&manifest, benchmark, parameters)?;
    let analyses = if manifest.short.is_some() {
        store.analyses().await?
    } else {
        Default::default()
    };
    benchmarks::check_duplicates_across(&manifest, benchmark, &folds, &analyses)?;
    let info = Benchmark::of(benchmark);
    let split_seed = split_key(benchmark, parameters);
    let mut stored = Vec::new();
    for result in store
        .baselines(row.release_id, &benchmark.to_string(), split_seed)
        .await?
    {
        let entry =
            serde_json::from_str(&result.entry).map_err(|source| PrepareError::Baseline {
                method: result.method.clone(),
                release: row.name.clone(),
                source,
            })?;
        stored.push((result.method, entry));
    }
    stored.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(PreparedExport {
        row,
        manifest,
        benchmark: info,
        folds,
        split_seed,
        stored,
        withdrawn,
        withdrawn_included: include_withdrawn,
    })
}

/// The parameter `benchmark`'s splits depend on, under which its baselines are kept (see
/// [`PreparedExport::split_seed`]): TS3 at its default elevation is kept under 0, as every
/// unseeded benchmark, so that the releases pages find its baselines.
pub fn split_key(benchmark: BenchmarkId, parameters: FoldParameters) -> u64 {
    match benchmark {
        BenchmarkId::ShortSubset {
            subset: curator_schema::TrainingSubset::Ts3,
            ..
        } if parameters.ts3_elevation_cm != curator_schema::DEFAULT_TS3_ELEVATION_CM => {
            u64::from(parameters.ts3_elevation_cm)
        }
        b if b.is_seeded() => parameters.seed,
        _ => 0,
    }
}
