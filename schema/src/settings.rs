//! Settings kept in the store (table `settings`): a JSON document per name, written and read
//! by the crate that owns the setting, so that every command and the service that open the
//! same store work with the same values unless told otherwise.

use sqlx::Row;

use crate::records::now_unix_ns;
use crate::store::{Store, StoreError};

/// A setting as stored.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StoredSetting {
    pub name: String,
    /// The setting's value, a JSON document.
    pub value_json: String,
    pub changed_unix_ns: i64,
}

impl Store {
    /// The setting called `name`, if one was stored.
    pub async fn setting(&self, name: &str) -> Result<Option<StoredSetting>, StoreError> {
        let row =
            sqlx::query("SELECT name, value_json, changed_unix_ns FROM settings WHERE name = ?")
                .bind(name)
                .fetch_optional(self.pool())
                .await
                .map_err(|e| self.database_error(e))?;
        Ok(row.map(|row| StoredSetting {
            name: row.get("name"),
            value_json: row.get("value_json"),
            changed_unix_ns: row.get("changed_unix_ns"),
        }))
    }

    /// Stores `value_json` (a JSON document) as the setting `name`, replacing what was there.
    pub async fn set_setting(&self, name: &str, value_json: &str) -> Result<(), StoreError> {
        sqlx::query(
            "INSERT INTO settings (name, value_json, changed_unix_ns) VALUES (?, ?, ?)
             ON CONFLICT (name) DO UPDATE SET value_json = excluded.value_json,
                                              changed_unix_ns = excluded.changed_unix_ns",
        )
        .bind(name)
        .bind(value_json)
        .bind(now_unix_ns())
        .execute(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        Ok(())
    }

    /// Removes the setting `name`, so that its defaults apply again; true when there was one.
    pub async fn clear_setting(&self, name: &str) -> Result<bool, StoreError> {
        let done = sqlx::query("DELETE FROM settings WHERE name = ?")
            .bind(name)
            .execute(self.pool())
            .await
            .map_err(|e| self.database_error(e))?;
        Ok(done.rows_affected() > 0)
    }
}

#[cfg(test)]
mod tests {
    use crate::{Access, Store};

    #[tokio::test]
    async fn a_setting_is_kept_replaced_and_cleared() {
        let dir = tempfile::tempdir().unwrap();
        let (store, _) = Store::init(dir.path()).await.unwrap();
        assert_eq!(store.setting("short_checks").await.unwrap(), None);
        store
            .set_setting("short_checks", r#"{"view_sizes":[[99,65]]}"#)
            .await
            .unwrap();
        store
            .set_setting("short_checks", r#"{"min_stills":3}"#)
            .await
            .unwrap();
        store.close().await;
        let store = Store::open(dir.path(), Access::Read).await.unwrap();
        let kept = store.setting("short_checks").await.unwrap().unwrap();
        assert_eq!(kept.value_json, r#"{"min_stills":3}"#);
        store.close().await;
        let store = Store::open(dir.path(), Access::Write).await.unwrap();
        assert!(
            store.set_setting("short_checks", "not json").await.is_err(),
            "the table holds JSON documents only"
        );
        assert!(store.clear_setting("short_checks").await.unwrap());
        assert!(!store.clear_setting("short_checks").await.unwrap());
        assert_eq!(store.setting("short_checks").await.unwrap(), None);
    }
}
