//! The store: a folder holding `curator.db` (SQLite) and the blob folder.
//!
//! Every command that opens a store checks its schema version against the migrations compiled
//! into this binary. Writers take an exclusive lock on `curator.lock` for as long as they run,
//! which is also what makes it safe for them to clear the staging folder left by a killed run.

use std::fs::{self, File, TryLockError};
use std::io;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::Duration;

use sqlx::sqlite::{
    SqliteConnectOptions, SqliteJournalMode, SqlitePool, SqlitePoolOptions, SqliteSynchronous,
};

use crate::blobs::BlobStore;
use crate::sha256::Sha256;

/// The migrations of `migrations/`, compiled in.
pub static MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("../migrations");

/// The file name of the database inside a store.
pub const DATABASE_FILE: &str = "curator.db";
const LOCK_FILE: &str = "curator.lock";

/// Whether a command only reads the store or may change it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    /// No lock; the schema must be exactly the one this binary knows.
    Read,
    /// Holds the writer lock; an older schema is upgraded in place.
    Write,
    /// No lock, but writes: only what every other process reads afresh from the database on
    /// each use and keeps no copy of (tokens and the sessions they end, invitations, consent
    /// forms), so that `curator token`, `invite` and `consent add` work beside a running
    /// service, whose writes SQLite serialises with them. The schema must be exactly the one
    /// this binary knows.
    Accounts,
}

#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("no curator store at {path}: run `curator init` to create one (or pass --store)")]
    NotAStore { path: PathBuf },
    #[error(
        "store at {path} has schema version {found}, newer than this curator understands ({supported}): use a newer curator"
    )]
    SchemaTooNew {
        path: PathBuf,
        found: i64,
        supported: i64,
    },
    #[error(
        "store at {path} has schema version {found}, older than this curator's {supported}: run `curator init` to upgrade it"
    )]
    SchemaTooOld {
        path: PathBuf,
        found: i64,
        supported: i64,
    },
    #[error(
        "store at {path} is in use by another curator process that is writing to it (an ingest, a release, or `curator serve`, which writes for as long as it runs: send changes through its API, or stop it first)"
    )]
    Locked { path: PathBuf },
    #[error("{action} {path}: {source}")]
    Io {
        action: &'static str,
        path: PathBuf,
        source: io::Error,
    },
    #[error("database {path}: {source}")]
    Database { path: PathBuf, source: sqlx::Error },
    #[error("upgrading the schema of {path}: {source}")]
    Migrate {
        path: PathBuf,
        source: sqlx::migrate::MigrateError,
    },
    #[error("database {path}: {what}")]
    Inconsistent { path: PathBuf, what: String },
    #[error(
        "database {path} is empty (0 bytes): the store is damaged; restore it from a backup \
         (the files in blobs/ are untouched)"
    )]
    EmptyDatabase { path: PathBuf },
    #[error(
        "{path} holds stored files in blobs/ but no database {DATABASE_FILE}: refusing to \
         create an empty store beside them; restore the database from a backup, or move the \
         folder away to start anew"
    )]
    BlobsWithoutDatabase { path: PathBuf },
    #[error(
        "{path}-wal is missing, but {path}-shm records {frames} committed page(s) in it not yet \
         copied into the database: opening would silently drop the last writes; put the -wal \
         file back (from where it went, or a backup), or to accept the loss delete {path}-shm \
         too and run `curator check`"
    )]
    LostWal { path: PathBuf, frames: u32 },
}

/// How often, and how far apart, a busy writer lock is asked again before it is reported.
const LOCK_ATTEMPTS: u32 = 20;
const LOCK_RETRY: Duration = Duration::from_millis(50);

/// SQLite treats a 0-byte file as a new, empty database: opened for reading it fails with a
/// misleading "readonly database", opened for writing it would silently become an empty store
/// beside every blob. Nothing curator writes is ever 0 bytes, so such a file is damage.
fn refuse_empty_database(path: &Path) -> Result<(), StoreError> {
    match fs::metadata(path) {
        Ok(meta) if meta.is_file() && meta.len() == 0 => Err(StoreError::EmptyDatabase {
            path: path.to_path_buf(),
        }),
        _ => Ok(()),
    }
}

/// SQLite keeps committed writes in `curator.db-wal` until a checkpoint copies them into the
/// database, and removes both the `-wal` and the `-shm` index when the last connection closes
/// cleanly. After a kill both stay; if the `-wal` is then deleted (by hand, or a copy that
/// left it out), SQLite opens the database without those writes and says nothing. The index
/// tells: its header's `mxFrame` (offset 16) counts the frames in the log, and the checkpoint
/// record's `nBackfill` (offset 96) those already copied back; more of the first means
/// committed writes are missing. Both are in the machine's byte order (SQLite's `wal.c`).
fn refuse_lost_wal(database: &Path) -> Result<(), StoreError> {
    let with_suffix = |suffix: &str| {
        let mut name = database.as_os_str().to_owned();
        name.push(suffix);
        PathBuf::from(name)
    };
    if with_suffix("-wal").exists() {
        return Ok(());
    }
    let Ok(index) = fs::read(with_suffix("-shm")) else {
        return Ok(());
    };
    let word = |offset: usize| {
        index
            .get(offset..offset + 4)
            .map(|b| u32::from_ne_bytes([b[0], b[1], b[2], b[3]]))
    };
    let initialised = index.get(12).is_some_and(|&b| b == 1);
    match (word(16), word(96)) {
        (Some(frames), Some(backfilled)) if initialised && frames > backfilled => {
            Err(StoreError::LostWal {
                path: database.to_path_buf(),
                frames: frames - backfilled,
            })
        }
        _ => Ok(()),
    }
}

/// An open store.
#[derive(Debug)]
pub struct Store {
    root: PathBuf,
    pool: SqlitePool,
    blobs: BlobStore,
    _lock: Option<File>,
}

impl Store {
    /// Creates a store at `root`, or upgrades the schema of an existing one. Returns the store
    /// and whether it was newly created.
    pub async fn init(root: &Path) -> Result<(Self, bool), StoreError> {
        fs::create_dir_all(root).map_err(|source| StoreError::Io {
            action: "creating the store folder",
            path: root.to_path_buf(),
            source,
        })?;
        let database = root.join(DATABASE_FILE);
        let created = !database.exists();
        if created && BlobStore::new(root).holds_any_blob() {
            return Err(StoreError::BlobsWithoutDatabase {
                path: root.to_path_buf(),
            });
        }
        refuse_empty_database(&database)?;
        refuse_lost_wal(&database)?;
        let store = Self::connect(root, Access::Write, true).await?;
        Ok((store, created))
    }

    /// Opens an existing store.
    pub async fn open(root: &Path, access: Access) -> Result<Self, StoreError> {
        if !root.join(DATABASE_FILE).is_file() {
            return Err(StoreError::NotAStore {
                path: root.to_path_buf(),
            });
        }
        refuse_empty_database(&root.join(DATABASE_FILE))?;
        refuse_lost_wal(&root.join(DATABASE_FILE))?;
        Self::connect(root, access, false).await
    }

    async fn connect(root: &Path, access: Access, create: bool) -> Result<Self, StoreError> {
        let io_error = |action, path: &Path| {
            let path = path.to_path_buf();
            move |source| StoreError::Io {
                action,
                path,
                source,
            }
        };
        let lock = match access {
            Access::Read | Access::Accounts => None,
            Access::Write => {
                let lock_path = root.join(LOCK_FILE);
                let file = File::options()
                    .create(true)
                    .truncate(false)
                    .write(true)
                    .open(&lock_path)
                    .map_err(io_error("opening the lock file", &lock_path))?;
                // A child process forked by another thread of this process holds a copy of
                // every open file until it execs, the lock's included, for a moment: a lock
                // that is busy is asked again for a second before it counts as another
                // writer's.
                let mut attempts = 0;
                loop {
                    match file.try_lock() {
                        Ok(()) => break Some(file),
                        Err(TryLockError::WouldBlock) if attempts < LOCK_ATTEMPTS => {
                            attempts += 1;
                            tokio::time::sleep(LOCK_RETRY).await;
                        }
                        Err(TryLockError::WouldBlock) => {
                            return Err(StoreError::Locked {
                                path: root.to_path_buf(),
                            });
                        }
                        Err(TryLockError::Error(source)) => {
                            return Err(StoreError::Io {
                                action: "locking",
                                path: lock_path,
                                source,
                            });
                        }
                    }
                }
            }
        };
        let database_path = root.join(DATABASE_FILE);
        let database_error = |source| StoreError::Database {
            path: database_path.clone(),
            source,
        };
        // WAL lets readers (`list`, the service) run beside one writer. `synchronous = FULL`
        // because a committed row promises its blob and its facts survive a power cut; writers
        // commit in batches, so the extra sync per commit costs little.
        let options = SqliteConnectOptions::from_str("sqlite:")
            .map_err(database_error)?
            .filename(&database_path)
            .create_if_missing(create)
            .journal_mode(SqliteJournalMode::Wal)
            .synchronous(SqliteSynchronous::Full)
            .foreign_keys(true)
            .busy_timeout(Duration::from_secs(10))
            .read_only(access == Access::Read);
        let pool = SqlitePoolOptions::new()
            .max_connections(if access == Access::Read { 4 } else { 1 })
            .connect_with(options)
            .await
            .map_err(database_error)?;

        let blobs = BlobStore::new(root);
        let store = Self {
            root: root.to_path_buf(),
            pool,
            blobs,
            _lock: lock,
        };
        store.check_schema(access, create).await?;
        if access == Access::Write {
            store
                .blobs
                .create_dirs()
                .map_err(io_error("creating the blob folders in", root))?;
            let removed = store
                .blobs
                .clean_staging()
                .map_err(io_error("cleaning the staging folder of", root))?;
            if removed > 0 {
                tracing::info!(
                    removed,
                    "removed files left in staging by an unfinished run"
                );
            }
        }
        Ok(store)
    }

    async fn check_schema(&self, access: Access, create: bool) -> Result<(), StoreError> {
        let supported = Self::supported_schema_version();
        let found = self.schema_version().await?;
        if found > supported {
            return Err(StoreError::SchemaTooNew {
                path: self.root.clone(),
                found,
                supported,
            });
        }
        if found == 0 && !create {
            return Err(StoreError::NotAStore {
                path: self.root.clone(),
            });
        }
        if found < supported {
            if access != Access::Write {
                return Err(StoreError::SchemaTooOld {
                    path: self.root.clone(),
                    found,
                    supported,
                });
            }
            MIGRATOR
                .run(&self.pool)
                .await
                .map_err(|source| StoreError::Migrate {
                    path: self.root.clone(),
                    source,
                })?;
            if found > 0 {
                tracing::info!(from = found, to = supported, "upgraded the store schema");
            }
        }
        Ok(())
    }

    /// The newest schema version this binary knows.
    pub fn supported_schema_version() -> i64 {
        MIGRATOR.iter().map(|m| m.version).max().unwrap_or(0)
    }

    /// The schema version recorded in the database (0 for an empty database).
    pub async fn schema_version(&self) -> Result<i64, StoreError> {
        let has_table: Option<(String,)> = sqlx::query_as(
            "SELECT name FROM sqlite_master WHERE type = 'table' AND name = '_sqlx_migrations'",
        )
        .fetch_optional(&self.pool)
        .await
        .map_err(|source| self.database_error(source))?;
        if has_table.is_none() {
            return Ok(0);
        }
        let (version,): (Option<i64>,) =
            sqlx::query_as("SELECT MAX(version) FROM _sqlx_migrations WHERE success = 1")
                .fetch_one(&self.pool)
                .await
                .map_err(|source| self.database_error(source))?;
        Ok(version.unwrap_or(0))
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    pub fn blobs(&self) -> &BlobStore {
        &self.blobs
    }

    pub fn pool(&self) -> &SqlitePool {
        &self.pool
    }

    pub(crate) fn database_error(&self, source: sqlx::Error) -> StoreError {
        StoreError::Database {
            path: self.root.join(DATABASE_FILE),
            source,
        }
    }

    /// What SQLite's own checks find wrong with the database: `PRAGMA integrity_check` (pages,
    /// indexes) and `PRAGMA foreign_key_check` (rows pointing at rows that are gone). Empty
    /// when the database is sound.
    pub async fn database_problems(&self) -> Result<Vec<String>, StoreError> {
        let error = |e| self.database_error(e);
        let integrity: Vec<(String,)> = sqlx::query_as("PRAGMA integrity_check")
            .fetch_all(self.pool())
            .await
            .map_err(error)?;
        let mut problems: Vec<String> = integrity
            .into_iter()
            .map(|(line,)| line)
            .filter(|line| line != "ok")
            .collect();
        let foreign: Vec<(String, Option<i64>, String, i64)> =
            sqlx::query_as("PRAGMA foreign_key_check")
                .fetch_all(self.pool())
                .await
                .map_err(error)?;
        for (table, row, parent, _) in foreign {
            problems.push(format!(
                "table {table} row {} points at a missing row of {parent}",
                row.map_or_else(|| "?".to_owned(), |r| r.to_string())
            ));
        }
        Ok(problems)
    }

    /// Every blob the database knows, with its recorded size, in hash order.
    pub async fn blob_rows(&self) -> Result<Vec<(Sha256, u64)>, StoreError> {
        let rows: Vec<(String, i64)> =
            sqlx::query_as("SELECT sha256, bytes FROM blobs ORDER BY sha256")
                .fetch_all(self.pool())
                .await
                .map_err(|e| self.database_error(e))?;
        rows.into_iter()
            .map(|(sha, bytes)| {
                let sha = sha
                    .parse()
                    .map_err(|_| self.inconsistent(format!("a blob row has the hash {sha:?}")))?;
                Ok((sha, u64::try_from(bytes).unwrap_or(0)))
            })
            .collect()
    }

    /// Whether a writer (a command or `curator serve`) holds the store at `root` right now.
    pub fn writer_running(root: &Path) -> bool {
        let Ok(file) = File::options().write(true).open(root.join(LOCK_FILE)) else {
            return false;
        };
        match file.try_lock() {
            Ok(()) => {
                let _ = file.unlock();
                false
            }
            Err(_) => true,
        }
    }

    /// A row that breaks a rule the schema's own writers keep (a value outside its set).
    pub(crate) fn inconsistent(&self, what: String) -> StoreError {
        StoreError::Inconsistent {
            path: self.root.join(DATABASE_FILE),
            what,
        }
    }

    /// Closes the database cleanly (checkpointing the WAL).
    pub async fn close(self) {
        self.pool.close().await;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn runtime() -> tokio::runtime::Runtime {
        tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap()
    }

    #[test]
    fn an_emptied_database_or_a_lost_one_beside_blobs_is_refused() {
        runtime().block_on(async {
            let dir = tempfile::tempdir().unwrap();
            let root = dir.path().join("store");
            let (store, _) = Store::init(&root).await.unwrap();
            let staged = store.blobs().stage_bytes(b"a stored file").unwrap();
            store.blobs().publish(vec![staged]).unwrap();
            store.close().await;

            let database = root.join(DATABASE_FILE);
            std::fs::write(&database, b"").unwrap();
            for access in [Access::Read, Access::Write] {
                let error = Store::open(&root, access).await.unwrap_err();
                assert!(matches!(error, StoreError::EmptyDatabase { .. }), "{error}");
                assert!(error.to_string().contains("is empty (0 bytes)"), "{error}");
            }
            let error = Store::init(&root).await.unwrap_err();
            assert!(matches!(error, StoreError::EmptyDatabase { .. }), "{error}");
            assert_eq!(std::fs::metadata(&database).unwrap().len(), 0);

            std::fs::remove_file(&database).unwrap();
            let error = Store::init(&root).await.unwrap_err();
            assert!(
                matches!(error, StoreError::BlobsWithoutDatabase { .. }),
                "{error}"
            );
            assert!(!database.exists(), "nothing was created");
        });
    }

    #[test]
    fn init_creates_and_open_checks_the_schema() {
        runtime().block_on(async {
            let dir = tempfile::tempdir().unwrap();
            let root = dir.path().join("store");
            let missing = Store::open(&root, Access::Read).await.unwrap_err();
            assert!(matches!(missing, StoreError::NotAStore { .. }), "{missing}");
            assert!(missing.to_string().contains("run `curator init`"));

            let (store, created) = Store::init(&root).await.unwrap();
            assert!(created);
            assert_eq!(store.schema_version().await.unwrap(), Store::supported_schema_version());
            assert!(root.join("blobs/sha256").is_dir() && root.join("tmp").is_dir());
            // A second writer is refused while the first holds the lock.
            let locked = Store::open(&root, Access::Write).await.unwrap_err();
            assert!(matches!(locked, StoreError::Locked { .. }), "{locked}");
            // Readers do not need the lock.
            Store::open(&root, Access::Read).await.unwrap().close().await;

            // A store written by a newer curator is refused, not misread.
            sqlx::query(
                "INSERT INTO _sqlx_migrations (version, description, success, checksum, execution_time)
                 VALUES (9999, 'from the future', 1, x'00', 0)",
            )
            .execute(store.pool())
            .await
            .unwrap();
            store.close().await;
            for access in [Access::Read, Access::Write] {
                let error = Store::open(&root, access).await.unwrap_err();
                assert!(
                    matches!(error, StoreError::SchemaTooNew { found: 9999, .. }),
                    "{error}"
                );
            }
        });
    }

    #[test]
    fn a_writer_clears_staging_left_by_a_killed_run() {
        runtime().block_on(async {
            let dir = tempfile::tempdir().unwrap();
            let (store, _) = Store::init(dir.path()).await.unwrap();
            std::fs::write(dir.path().join("tmp/stage-leftover"), b"partial").unwrap();
            store.close().await;
            let reader = Store::open(dir.path(), Access::Read).await.unwrap();
            assert!(
                dir.path().join("tmp/stage-leftover").exists(),
                "readers leave staging alone"
            );
            reader.close().await;
            let writer = Store::open(dir.path(), Access::Write).await.unwrap();
            assert!(!dir.path().join("tmp/stage-leftover").exists());
            writer.close().await;
        });
    }

    /// The files of a store as a kill would leave them: copied while its writer is open.
    fn snapshot_of_open_store(root: &Path, into: &Path, with_wal: bool) {
        std::fs::create_dir_all(into).unwrap();
        for entry in std::fs::read_dir(root).unwrap() {
            let entry = entry.unwrap();
            let name = entry.file_name().into_string().unwrap();
            if entry.file_type().unwrap().is_file() && (with_wal || !name.ends_with("-wal")) {
                std::fs::copy(entry.path(), into.join(&name)).unwrap();
            }
        }
    }

    #[test]
    fn a_deleted_wal_with_committed_writes_in_it_is_named_not_dropped() {
        runtime().block_on(async {
            let dir = tempfile::tempdir().unwrap();
            let root = dir.path().join("store");
            let (store, _) = Store::init(&root).await.unwrap();
            // Closing checkpoints the schema into the database file.
            store.close().await;
            let store = Store::open(&root, Access::Write).await.unwrap();
            // Small writes stay in the log until the next automatic checkpoint.
            store
                .upsert_corridors(&[("C1".to_owned(), 52.0), ("C2".to_owned(), 38.5)])
                .await
                .unwrap();
            assert!(root.join("curator.db-wal").exists());
            let killed = dir.path().join("killed");
            snapshot_of_open_store(&root, &killed, true);
            let lost = dir.path().join("lost");
            snapshot_of_open_store(&root, &lost, false);
            store.close().await;

            // With its log a killed store opens with every committed write.
            let reopened = Store::open(&killed, Access::Read).await.unwrap();
            assert_eq!(reopened.corridors().await.unwrap().len(), 2);
            reopened.close().await;

            for access in [Access::Read, Access::Write] {
                let error = Store::open(&lost, access).await.unwrap_err();
                assert!(matches!(error, StoreError::LostWal { .. }), "{error}");
                let text = error.to_string();
                assert!(text.contains("curator.db-wal is missing"), "{text}");
                assert!(text.contains("delete"), "{text}");
            }
            assert!(matches!(
                Store::init(&lost).await.unwrap_err(),
                StoreError::LostWal { .. }
            ));
            // Deleting the index as well is the explicit way to accept the loss.
            std::fs::remove_file(lost.join("curator.db-shm")).unwrap();
            let accepted = Store::open(&lost, Access::Read).await.unwrap();
            assert!(
                accepted.corridors().await.unwrap().is_empty(),
                "the writes are gone"
            );
            accepted.close().await;

            // A cleanly closed store leaves neither file, and opens as always.
            assert!(!root.join("curator.db-wal").exists());
            assert!(!root.join("curator.db-shm").exists());
            Store::open(&root, Access::Write)
                .await
                .unwrap()
                .close()
                .await;
        });
    }
}
