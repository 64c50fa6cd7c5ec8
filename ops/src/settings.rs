//! The settings a store keeps for every command and the service that open it (`curator
//! settings`): today the SHORT checks' (view sizes, mask levels, thresholds).

use curator_schema::{Store, StoreError};
use curator_validate::short::{self, ShortConfig};

/// The settings in force on a store and where they come from.
#[derive(Debug, Clone, PartialEq)]
pub struct InForce {
    pub short_checks: ShortConfig,
    /// When the store's own were last changed; `None` when it keeps none (the defaults).
    pub changed_unix_ns: Option<i64>,
}

/// What is in force on `store`: its own settings, else the defaults.
pub async fn in_force(store: &Store) -> Result<InForce, StoreError> {
    let kept = store.setting(short::SETTING).await?;
    Ok(InForce {
        short_checks: ShortConfig::of_store(store).await?,
        changed_unix_ns: kept.map(|k| k.changed_unix_ns),
    })
}

/// Keeps `short_checks` in `store`, and returns what is in force then.
pub async fn keep(store: &Store, short_checks: &ShortConfig) -> Result<InForce, StoreError> {
    short_checks.save_to(store).await?;
    in_force(store).await
}

/// Forgets the store's settings; true when it kept any.
pub async fn reset(store: &Store) -> Result<bool, StoreError> {
    store.clear_setting(short::SETTING).await
}
