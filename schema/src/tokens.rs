//! Access tokens for the curation service. A token is 32 random bytes shown once, as
//! `cur_<64 hex>`; the store keeps only its SHA-256, so a copy of the database grants nothing.
//! A presented token is checked by hashing it and comparing hashes in constant time.

use serde::Serialize;
use sqlx::Row;

use crate::records::now_unix_ns;
use crate::sha256::Sha256;
use crate::store::{Store, StoreError};

/// What a token may do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// Sends contributions and sees only their own.
    Volunteer,
    /// Reviews, releases, and sees everything.
    Maintainer,
}

impl Role {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Volunteer => "volunteer",
            Self::Maintainer => "maintainer",
        }
    }

    pub fn parse(text: &str) -> Option<Self> {
        match text {
            "volunteer" => Some(Self::Volunteer),
            "maintainer" => Some(Self::Maintainer),
            _ => None,
        }
    }
}

/// A token as listed: never the token itself.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct TokenInfo {
    pub token_id: i64,
    /// For a volunteer, the pseudonym their contributions are recorded under.
    pub name: String,
    pub role: Role,
    pub created_unix_ns: i64,
    pub revoked_unix_ns: Option<i64>,
}

#[derive(Debug, thiserror::Error)]
pub enum TokenError {
    #[error("a token named {0:?} exists already: names are unique (revoke it, or choose another)")]
    NameTaken(String),
    #[error("no token named {0:?}: `curator token list` shows them")]
    NotFound(String),
    #[error("{0:?} is not a usable name: use letters, digits, '-', '_' or '.', 1 to 64 of them")]
    BadName(String),
    #[error("the system's random source failed: {0}")]
    Random(String),
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// The prefix of every token, so that a leaked one is recognisable in logs and scanners.
pub const TOKEN_PREFIX: &str = "cur_";

/// Equal-length byte strings compared without an early exit.
pub fn constant_time_eq(a: &[u8], b: &[u8]) -> bool {
    if a.len() != b.len() {
        return false;
    }
    a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// 32 bytes of the system's randomness as 64 lower-case hex digits: the secret part of a token
/// and a session id.
pub(crate) fn random_hex() -> Result<String, TokenError> {
    let mut secret = [0u8; 32];
    getrandom::fill(&mut secret).map_err(|e| TokenError::Random(e.to_string()))?;
    Ok(secret.iter().map(|b| format!("{b:02x}")).collect())
}

pub(crate) fn valid_name(name: &str) -> bool {
    (1..=64).contains(&name.len())
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'-' | b'_' | b'.'))
}

pub(crate) fn info(row: &sqlx::sqlite::SqliteRow) -> Option<TokenInfo> {
    Some(TokenInfo {
        token_id: row.get("token_id"),
        name: row.get("name"),
        role: Role::parse(row.get::<&str, _>("role"))?,
        created_unix_ns: row.get("created_unix_ns"),
        revoked_unix_ns: row.get("revoked_unix_ns"),
    })
}

impl Store {
    /// Makes a token and returns it with its record; the token cannot be read back later.
    pub async fn create_token(
        &self,
        name: &str,
        role: Role,
    ) -> Result<(String, TokenInfo), TokenError> {
        if !valid_name(name) {
            return Err(TokenError::BadName(name.into()));
        }
        let token = format!("{TOKEN_PREFIX}{}", random_hex()?);
        let hash = Sha256::of_bytes(token.as_bytes()).to_hex();
        let result = sqlx::query(
            "INSERT INTO tokens (name, role, token_sha256, created_unix_ns) VALUES (?, ?, ?, ?)",
        )
        .bind(name)
        .bind(role.as_str())
        .bind(&hash)
        .bind(now_unix_ns())
        .execute(self.pool())
        .await;
        match result {
            Ok(_) => {}
            Err(sqlx::Error::Database(e)) if e.is_unique_violation() => {
                return Err(TokenError::NameTaken(name.into()));
            }
            Err(e) => return Err(self.database_error(e).into()),
        }
        let info = self
            .tokens()
            .await?
            .into_iter()
            .find(|t| t.name == name)
            .ok_or_else(|| TokenError::NotFound(name.into()))?;
        Ok((token, info))
    }

    /// Every token, revoked ones included, in creation order.
    pub async fn tokens(&self) -> Result<Vec<TokenInfo>, StoreError> {
        let rows = sqlx::query(
            "SELECT token_id, name, role, created_unix_ns, revoked_unix_ns FROM tokens
             ORDER BY token_id",
        )
        .fetch_all(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        Ok(rows.iter().filter_map(info).collect())
    }

    /// Revokes a token by name, and every sign-in session opened with it; a revoked token
    /// never authenticates again.
    pub async fn revoke_token(&self, name: &str) -> Result<TokenInfo, TokenError> {
        let error = |e| self.database_error(e);
        let now = now_unix_ns();
        let mut transaction = self.pool().begin().await.map_err(error)?;
        let updated = sqlx::query(
            "UPDATE tokens SET revoked_unix_ns = COALESCE(revoked_unix_ns, ?) WHERE name = ?",
        )
        .bind(now)
        .bind(name)
        .execute(&mut *transaction)
        .await
        .map_err(error)?;
        if updated.rows_affected() == 0 {
            return Err(TokenError::NotFound(name.into()));
        }
        sqlx::query(
            "UPDATE sessions SET revoked_unix_ns = COALESCE(revoked_unix_ns, ?)
             WHERE token_id = (SELECT token_id FROM tokens WHERE name = ?)",
        )
        .bind(now)
        .bind(name)
        .execute(&mut *transaction)
        .await
        .map_err(error)?;
        transaction.commit().await.map_err(error)?;
        self.tokens()
            .await?
            .into_iter()
            .find(|t| t.name == name)
            .ok_or_else(|| TokenError::NotFound(name.into()))
    }

    /// Gives the live token `token_id` a new secret and returns it, the only time it can be
    /// read: the token keeps its name, role and sessions, and its earlier secret stops
    /// working. `None` when the token is unknown or revoked.
    pub async fn reissue_token(&self, token_id: i64) -> Result<Option<String>, TokenError> {
        let token = format!("{TOKEN_PREFIX}{}", random_hex()?);
        let hash = Sha256::of_bytes(token.as_bytes()).to_hex();
        let updated = sqlx::query(
            "UPDATE tokens SET token_sha256 = ? WHERE token_id = ? AND revoked_unix_ns IS NULL",
        )
        .bind(&hash)
        .bind(token_id)
        .execute(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        Ok((updated.rows_affected() == 1).then_some(token))
    }

    /// The live token that `presented` is, if any. The stored hash is compared in constant
    /// time with the presented token's.
    pub async fn authenticate(&self, presented: &str) -> Result<Option<TokenInfo>, StoreError> {
        if !presented.starts_with(TOKEN_PREFIX) || presented.len() > 256 {
            return Ok(None);
        }
        let hash = Sha256::of_bytes(presented.as_bytes()).to_hex();
        let row = sqlx::query(
            "SELECT token_id, name, role, created_unix_ns, revoked_unix_ns, token_sha256
             FROM tokens WHERE token_sha256 = ? AND revoked_unix_ns IS NULL",
        )
        .bind(&hash)
        .fetch_optional(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        Ok(row.and_then(|row| {
            let stored: String = row.get("token_sha256");
            constant_time_eq(stored.as_bytes(), hash.as_bytes())
                .then(|| info(&row))
                .flatten()
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_time_comparison() {
        assert!(constant_time_eq(b"abc", b"abc"));
        assert!(!constant_time_eq(b"abc", b"abd"));
        assert!(!constant_time_eq(b"abc", b"abcd"));
        assert!(constant_time_eq(b"", b""));
    }

    #[test]
    fn names() {
        assert!(valid_name("v07") && valid_name("mia.maintainer") && valid_name("a-b_c"));
        assert!(!valid_name("") && !valid_name("a b") && !valid_name("x/y"));
        assert!(!valid_name(&"x".repeat(65)));
    }

    #[tokio::test]
    async fn tokens_are_stored_as_hashes_and_revocation_sticks() {
        let dir = tempfile::tempdir().unwrap();
        let (store, _) = Store::init(&dir.path().join("s")).await.unwrap();
        let (token, info) = store.create_token("v07", Role::Volunteer).await.unwrap();
        assert!(token.starts_with(TOKEN_PREFIX) && token.len() == 68);
        assert_eq!(info.role, Role::Volunteer);
        let found = store.authenticate(&token).await.unwrap().unwrap();
        assert_eq!(found.name, "v07");
        assert!(store.authenticate("cur_00").await.unwrap().is_none());
        assert!(matches!(
            store.create_token("v07", Role::Maintainer).await,
            Err(TokenError::NameTaken(_))
        ));
        // The database holds no token, only its hash.
        let db = std::fs::read(dir.path().join("s/curator.db")).unwrap();
        let wal = std::fs::read(dir.path().join("s/curator.db-wal")).unwrap_or_default();
        let needle = token.as_bytes();
        assert!(!db.windows(needle.len()).any(|w| w == needle));
        assert!(!wal.windows(needle.len()).any(|w| w == needle));
        let reissued = store.reissue_token(info.token_id).await.unwrap().unwrap();
        assert!(store.authenticate(&token).await.unwrap().is_none());
        let found = store.authenticate(&reissued).await.unwrap().unwrap();
        assert_eq!(found.token_id, info.token_id);
        store.revoke_token("v07").await.unwrap();
        assert!(store.authenticate(&reissued).await.unwrap().is_none());
        assert!(store.reissue_token(info.token_id).await.unwrap().is_none());
        assert!(matches!(
            store.revoke_token("nobody").await,
            Err(TokenError::NotFound(_))
        ));
        store.close().await;
    }
}
