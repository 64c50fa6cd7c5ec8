//! The store as a long-running curation service holds it: the writing store and a read-only
//! pool over it, the upload store, the locks that keep one ingest (and one export build) at a
//! time, and the last SHORT checks. The use cases of [`crate::submission`],
//! [`crate::download`] and [`crate::review`] run against it; the service wraps it with its
//! configuration and hands it to its handlers.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use curator_schema::{Access, Store, StoreError};
use curator_validate::short::ShortConfig;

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
    /// The last SHORT checks, with the generation they saw.
    short: tokio::sync::Mutex<Option<(u64, Arc<ShortSnapshot>)>>,
}

impl Curation {
    /// Opens the store at `root` for writing (holding its lock) and for reading, and its
    /// uploads folder.
    pub async fn open(
        root: &Path,
        limits: UploadLimits,
        short_config: ShortConfig,
    ) -> Result<Self, StoreError> {
        let store = Store::open(root, Access::Write).await?;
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

    /// Records were added: the next SHORT snapshot is computed anew.
    pub fn records_changed(&self) {
        self.generation.fetch_add(1, Ordering::SeqCst);
    }

    /// The SHORT checks over the whole store (what `validate short` reports), computed again
    /// only when records were added since the last time: the analysis of new blobs runs through
    /// the writing store under the ingest lock, the checks on a blocking thread.
    pub async fn short_snapshot(&self) -> Result<Arc<ShortSnapshot>, StoreError> {
        use curator_validate::short;
        let mut cached = self.short.lock().await;
        let generation = self.generation.load(Ordering::SeqCst);
        if let Some((seen, snapshot)) = cached.as_ref()
            && *seen == generation
        {
            return Ok(Arc::clone(snapshot));
        }
        let jobs = std::thread::available_parallelism().map_or(2, std::num::NonZero::get);
        {
            let _guard = self.ingest_guard().await;
            short::analyse_new(self.store(), jobs).await?;
        }
        let inventory = short::inventory(self.reader()).await?;
        let analyses = self.reader().analyses().await?;
        let config = self.short_config.clone();
        let snapshot = tokio::task::spawn_blocking(move || ShortSnapshot {
            report: short::checks::check_short(&inventory, &analyses, &config),
            inventory,
        })
        .await
        .map_err(|error| StoreError::Io {
            action: "checking the SHORT records of",
            path: self.store().root().to_path_buf(),
            source: std::io::Error::other(error),
        })?;
        let snapshot = Arc::new(snapshot);
        *cached = Some((generation, Arc::clone(&snapshot)));
        Ok(snapshot)
    }
}
