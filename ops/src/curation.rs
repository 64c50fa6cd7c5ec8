//! The store as a long-running curation service holds it: the writing store and a read-only
//! pool over it, the upload store, the locks that keep one ingest (and one export build) at a
//! time, and the SHORT checks, kept up to date as submissions add records. The use cases of
//! [`crate::submission`], [`crate::download`] and [`crate::review`] run against it; the
//! service wraps it with its configuration and hands it to its handlers.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use std::collections::HashMap;

use curator_schema::{Access, AssetRecord, BlobAnalysis, Sha256, Store, StoreError};
use curator_validate::short::ShortConfig;
use curator_validate::short::checks::ShortState;

use crate::review::ShortSnapshot;
use crate::uploads::{UploadLimits, Uploads};

/// Who asks: the token's name (which contributions are recorded under) and whether it is a
/// maintainer's.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Caller {
    pub name: String,
    pub maintainer: bool,
}

impl From<&curator_schema::TokenInfo> for Caller {
    fn from(token: &curator_schema::TokenInfo) -> Self {
        Self {
            name: token.name.clone(),
            maintainer: token.role == curator_schema::Role::Maintainer,
        }
    }
}

/// The store, its uploads and the locks of one running service.
#[derive(Debug)]
pub struct Curation {
    store: Store,
    reader: Store,
    uploads: Arc<Uploads>,
    short_config: ShortConfig,
    /// Contributions are ingested one at a time: the store has one writer.
    ingest: tokio::sync::Mutex<()>,
    /// Exports for download are built one at a time (each only once).
    exports: tokio::sync::Mutex<()>,
    /// Bumped whenever records are added. The service is the store's only writer while it
    /// runs, so an unchanged generation means unchanged records.
    generation: AtomicU64,
    /// The SHORT checks, kept up to date as records are added, with the generation they
    /// saw. Held only while the checks take in new records (and while they are read).
    short: tokio::sync::Mutex<Option<(u64, ShortState)>>,
    /// The whole report built from them for the pages, with the checks' revision.
    short_view: std::sync::Mutex<Option<(u64, Arc<ShortSnapshot>)>>,
}

impl Curation {
    /// Opens the store at `root` for writing (holding its lock) and for reading, and its
    /// uploads folder. The SHORT checks run with `short_config` of the store's own settings.
    pub async fn open(
        root: &Path,
        limits: UploadLimits,
        short_config: impl FnOnce(ShortConfig) -> ShortConfig,
    ) -> Result<Self, StoreError> {
        let store = Store::open(root, Access::Write).await?;
        let short_config = short_config(ShortConfig::of_store(&store).await?);
        let reader = Store::open(root, Access::Read).await?;
        let uploads = Uploads::open(root, limits).map_err(|source| StoreError::Io {
            action: "opening the uploads folder of",
            path: root.to_path_buf(),
            source,
        })?;
        Ok(Self {
            store,
            reader,
            uploads: Arc::new(uploads),
            short_config,
            ingest: tokio::sync::Mutex::new(()),
            exports: tokio::sync::Mutex::new(()),
            generation: AtomicU64::new(0),
            short: tokio::sync::Mutex::new(None),
            short_view: std::sync::Mutex::new(None),
        })
    }

    /// The writing store.
    pub fn store(&self) -> &Store {
        &self.store
    }

    /// The read-only pool over the same store.
    pub fn reader(&self) -> &Store {
        &self.reader
    }

    pub fn uploads(&self) -> &Arc<Uploads> {
        &self.uploads
    }

    /// The settings of the SHORT checks.
    pub fn short_config(&self) -> &ShortConfig {
        &self.short_config
    }

    /// Held while the store is written (an ingest, a decision, a release).
    pub async fn ingest_guard(&self) -> tokio::sync::MutexGuard<'_, ()> {
        self.ingest.lock().await
    }

    /// Held while an export is built for download.
    pub(crate) async fn export_guard(&self) -> tokio::sync::MutexGuard<'_, ()> {
        self.exports.lock().await
    }

    /// Records were added: the next look at the SHORT checks brings them up to date.
    pub fn records_changed(&self) {
        self.generation.fetch_add(1, Ordering::SeqCst);
    }

    /// Reads the SHORT checks, brought up to date with the records added since the last
    /// look: only the new records, their analyses and what they touch are read and checked
    /// (see [`ShortState`]), so the cost follows the change, not the store. The first look
    /// checks the whole store, as `validate short` does. Two submissions at once both find
    /// their records: each looks after its records are stored, and a look takes in every
    /// record stored by then.
    pub async fn short_checks<T>(
        &self,
        read: impl FnOnce(&ShortState) -> T,
    ) -> Result<T, StoreError> {
        let mut cached = self.short.lock().await;
        let generation = self.generation.load(Ordering::SeqCst);
        // On an error the kept checks stay as they were: nothing was added to them yet.
        let change = match cached.as_ref() {
            Some((seen, _)) if *seen == generation => ShortChange::None,
            kept => self.short_change(kept.map(|(_, state)| state)).await?,
        };
        match (change, cached.as_mut()) {
            (ShortChange::Rebuilt(state), _) => *cached = Some((generation, *state)),
            (ShortChange::Added(added), Some((seen, state))) => {
                state.add(added.records, added.changed, added.analyses);
                *seen = generation;
            }
            (_, Some((seen, _))) => *seen = generation,
            (_, None) => unreachable!("without kept checks the change is a rebuild"),
        }
        let (_, state) = cached.as_ref().expect("set above");
        Ok(read(state))
    }

    /// The SHORT checks over the whole store (what `validate short` reports), with the
    /// catalogue's model views and masks: for the pages, rebuilt from the kept checks only
    /// when these changed.
    pub async fn short_snapshot(&self) -> Result<Arc<ShortSnapshot>, StoreError> {
        self.short_checks(|state| {
            let mut view = self.short_view.lock().unwrap_or_else(|e| e.into_inner());
            if let Some((revision, snapshot)) = view.as_ref()
                && *revision == state.revision()
            {
                return Arc::clone(snapshot);
            }
            let snapshot = Arc::new(ShortSnapshot {
                report: state.report(),
                models: state.models(),
            });
            *view = Some((state.revision(), Arc::clone(&snapshot)));
            snapshot
        })
        .await
    }

    /// What changed since `state` was brought up to date: the new records (analysed first)
    /// and the changed ones, or a state built anew when there was none or the catalogue
    /// changed.
    async fn short_change(&self, state: Option<&ShortState>) -> Result<ShortChange, StoreError> {
        use curator_validate::short;
        let jobs = std::thread::available_parallelism().map_or(2, std::num::NonZero::get);
        let reader = self.reader();
        let mut products: Vec<_> = reader.products().await?.into_values().collect();
        products.sort_by_key(|p| p.product_id);
        let Some(state) = state.filter(|s| s.has_catalogue(&products)) else {
            {
                let _guard = self.ingest_guard().await;
                short::analyse_new(self.store(), jobs).await?;
            }
            let inventory = short::inventory(reader).await?;
            let analyses = reader.analyses().await?;
            let config = self.short_config.clone();
            let state = tokio::task::spawn_blocking(move || {
                ShortState::build(&inventory, &analyses, &config)
            })
            .await
            .map_err(|error| StoreError::Io {
                action: "checking the SHORT records of",
                path: self.store().root().to_path_buf(),
                source: std::io::Error::other(error),
            })?;
            return Ok(ShortChange::Rebuilt(Box::new(state)));
        };
        let records = reader.assets_after(state.last_asset_id()).await?;
        let mut changed = Vec::new();
        for asset_id in state.unsettled() {
            changed.extend(reader.asset(asset_id).await?);
        }
        if records.is_empty() && changed.is_empty() {
            return Ok(ShortChange::None);
        }
        let mut shas: Vec<Sha256> = records
            .iter()
            .map(|r| r.sha256)
            .filter(|sha| !state.has_analysis(sha))
            .collect();
        shas.sort_unstable();
        shas.dedup();
        if !shas.is_empty() {
            let _guard = self.ingest_guard().await;
            short::analyse_new_among(self.store(), &shas, jobs).await?;
        }
        let analyses = reader.analyses_of(&shas).await?;
        Ok(ShortChange::Added(Added {
            records,
            changed,
            analyses,
        }))
    }
}

/// What a look at the SHORT checks found changed.
enum ShortChange {
    None,
    /// New checks, of the whole store.
    Rebuilt(Box<ShortState>),
    Added(Added),
}

/// Records added to the store (and earlier ones changed) since the checks last looked.
struct Added {
    records: Vec<AssetRecord>,
    changed: Vec<AssetRecord>,
    analyses: HashMap<Sha256, BlobAnalysis>,
}
