//! Sign-in sessions of the pages. Signing in with a token opens a session: a random id of 32
//! bytes from the system's randomness that the browser keeps in its cookie, so the token itself
//! never travels with every request. The store keeps only the id's SHA-256. A session ends when
//! it is signed out, when its token is revoked, when it has been idle longer than the idle
//! expiry, or at its absolute expiry, whichever comes first.
//!
//! Times are passed in (`now_unix_ns`) rather than read here, so that a caller decides what
//! the clock is and tests can move it.

use std::time::Duration;

use sqlx::Row;

use crate::sha256::Sha256;
use crate::store::{Store, StoreError};
use crate::tokens::{TokenError, TokenInfo, constant_time_eq, info, random_hex};

/// How long a session lives: idle at most `idle`, and never longer than `max` after it opened.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SessionLifetime {
    idle_ns: i64,
    max_ns: i64,
}

impl SessionLifetime {
    pub fn new(idle: Duration, max: Duration) -> Self {
        let ns = |d: Duration| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX);
        Self {
            idle_ns: ns(idle),
            max_ns: ns(max),
        }
    }

    /// The absolute lifetime in nanoseconds.
    pub(crate) fn max_ns(self) -> i64 {
        self.max_ns
    }
}

/// A session's last-seen time is written at most this often, so that reading pages does not
/// mean a write per request.
const TOUCH_INTERVAL_NS: i64 = 60_000_000_000;

/// A live session.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Session {
    pub session_id: i64,
    /// The token the session was opened with, which it acts as.
    pub token: TokenInfo,
    pub last_seen_unix_ns: i64,
}

impl Session {
    /// Whether its last-seen time is old enough to be written again at `now_unix_ns`.
    pub fn needs_touch(&self, now_unix_ns: i64) -> bool {
        now_unix_ns.saturating_sub(self.last_seen_unix_ns) >= TOUCH_INTERVAL_NS
    }
}

/// A session as stored, live or not: never its id, only the id's hash.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SessionRow {
    pub session_id: i64,
    pub session_sha256: Sha256,
    pub token_name: String,
    pub created_unix_ns: i64,
    pub last_seen_unix_ns: i64,
    pub expires_unix_ns: i64,
    pub revoked_unix_ns: Option<i64>,
}

/// The hash of a presented session id, if it has the form of one (64 lower-case hex digits):
/// anything else cannot be a session and is not looked up.
fn presented_hash(presented: &str) -> Option<String> {
    let well_formed = presented.len() == 64
        && presented
            .bytes()
            .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b));
    well_formed.then(|| Sha256::of_bytes(presented.as_bytes()).to_hex())
}

impl Store {
    /// Opens a session for the live token `token_id` at `now_unix_ns` and returns its id, the
    /// only time it can be read; `None` when the token is unknown or revoked. Sessions past
    /// their absolute expiry are removed on the way.
    pub async fn create_session(
        &self,
        token_id: i64,
        now_unix_ns: i64,
        lifetime: SessionLifetime,
    ) -> Result<Option<String>, TokenError> {
        let error = |e| self.database_error(e);
        let id = random_hex()?;
        let hash = Sha256::of_bytes(id.as_bytes()).to_hex();
        let mut transaction = self.pool().begin().await.map_err(error)?;
        sqlx::query("DELETE FROM sessions WHERE expires_unix_ns <= ?")
            .bind(now_unix_ns)
            .execute(&mut *transaction)
            .await
            .map_err(error)?;
        let inserted = sqlx::query(
            "INSERT INTO sessions (session_sha256, token_id, created_unix_ns, last_seen_unix_ns,
                                   expires_unix_ns)
             SELECT ?, token_id, ?, ?, ? FROM tokens
             WHERE token_id = ? AND revoked_unix_ns IS NULL",
        )
        .bind(&hash)
        .bind(now_unix_ns)
        .bind(now_unix_ns)
        .bind(now_unix_ns.saturating_add(lifetime.max_ns))
        .bind(token_id)
        .execute(&mut *transaction)
        .await
        .map_err(error)?;
        transaction.commit().await.map_err(error)?;
        Ok((inserted.rows_affected() == 1).then_some(id))
    }

    /// The live session whose id is `presented` at `now_unix_ns`, with its live token. The
    /// lifetime is applied as it is now, so a shortened setting also ends older sessions.
    pub async fn session(
        &self,
        presented: &str,
        now_unix_ns: i64,
        lifetime: SessionLifetime,
    ) -> Result<Option<Session>, StoreError> {
        let Some(hash) = presented_hash(presented) else {
            return Ok(None);
        };
        let row = sqlx::query(
            "SELECT s.session_id, s.session_sha256, s.last_seen_unix_ns,
                    t.token_id, t.name, t.role, t.created_unix_ns, t.revoked_unix_ns
             FROM sessions s JOIN tokens t ON t.token_id = s.token_id
             WHERE s.session_sha256 = ? AND s.revoked_unix_ns IS NULL
               AND t.revoked_unix_ns IS NULL
               AND s.expires_unix_ns > ? AND s.created_unix_ns > ?
               AND s.last_seen_unix_ns > ?",
        )
        .bind(&hash)
        .bind(now_unix_ns)
        .bind(now_unix_ns.saturating_sub(lifetime.max_ns))
        .bind(now_unix_ns.saturating_sub(lifetime.idle_ns))
        .fetch_optional(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        Ok(row.and_then(|row| {
            let stored: String = row.get("session_sha256");
            if !constant_time_eq(stored.as_bytes(), hash.as_bytes()) {
                return None;
            }
            Some(Session {
                session_id: row.get("session_id"),
                last_seen_unix_ns: row.get("last_seen_unix_ns"),
                token: info(&row)?,
            })
        }))
    }

    /// Records that a session was used at `now_unix_ns` (never moving its time back).
    pub async fn touch_session(&self, session_id: i64, now_unix_ns: i64) -> Result<(), StoreError> {
        sqlx::query(
            "UPDATE sessions SET last_seen_unix_ns = ?
             WHERE session_id = ? AND last_seen_unix_ns < ?",
        )
        .bind(now_unix_ns)
        .bind(session_id)
        .bind(now_unix_ns)
        .execute(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        Ok(())
    }

    /// Ends the session whose id is `presented` (signing out); whether there was one.
    pub async fn revoke_session(
        &self,
        presented: &str,
        now_unix_ns: i64,
    ) -> Result<bool, StoreError> {
        let Some(hash) = presented_hash(presented) else {
            return Ok(false);
        };
        let updated = sqlx::query(
            "UPDATE sessions SET revoked_unix_ns = COALESCE(revoked_unix_ns, ?)
             WHERE session_sha256 = ?",
        )
        .bind(now_unix_ns)
        .bind(&hash)
        .execute(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        Ok(updated.rows_affected() > 0)
    }

    /// Every stored session, ended ones included, oldest first.
    pub async fn sessions(&self) -> Result<Vec<SessionRow>, StoreError> {
        let rows = sqlx::query(
            "SELECT s.session_id, s.session_sha256, t.name, s.created_unix_ns,
                    s.last_seen_unix_ns, s.expires_unix_ns, s.revoked_unix_ns
             FROM sessions s JOIN tokens t ON t.token_id = s.token_id
             ORDER BY s.session_id",
        )
        .fetch_all(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        rows.iter()
            .map(|row| {
                let hash: String = row.get("session_sha256");
                Ok(SessionRow {
                    session_id: row.get("session_id"),
                    session_sha256: hash.parse().map_err(|_| {
                        self.inconsistent(format!("a session row has the hash {hash:?}"))
                    })?,
                    token_name: row.get("name"),
                    created_unix_ns: row.get("created_unix_ns"),
                    last_seen_unix_ns: row.get("last_seen_unix_ns"),
                    expires_unix_ns: row.get("expires_unix_ns"),
                    revoked_unix_ns: row.get("revoked_unix_ns"),
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tokens::Role;

    const HOUR_NS: i64 = 3_600_000_000_000;

    fn lifetime() -> SessionLifetime {
        SessionLifetime::new(
            Duration::from_secs(12 * 3600),
            Duration::from_secs(30 * 24 * 3600),
        )
    }

    #[tokio::test]
    async fn sessions_expire_idle_and_absolutely_and_end_with_their_token() {
        let dir = tempfile::tempdir().unwrap();
        let (store, _) = Store::init(&dir.path().join("s")).await.unwrap();
        let (_, mia) = store.create_token("mia", Role::Maintainer).await.unwrap();
        let life = lifetime();
        let t0 = 1_700_000_000_000_000_000;

        let id = store
            .create_session(mia.token_id, t0, life)
            .await
            .unwrap()
            .unwrap();
        assert_eq!(id.len(), 64);
        let session = store.session(&id, t0 + 1, life).await.unwrap().unwrap();
        assert_eq!(session.token.name, "mia");
        // Kept alive by use: touched every 11 hours, it outlives the 12-hour idle expiry...
        assert!(!session.needs_touch(t0 + 59_000_000_000));
        let mut now = t0;
        for _ in 0..4 {
            now += 11 * HOUR_NS;
            let session = store.session(&id, now, life).await.unwrap().unwrap();
            assert!(session.needs_touch(now));
            store.touch_session(session.session_id, now).await.unwrap();
        }
        // ...but not 12 hours of silence.
        assert!(
            store
                .session(&id, now + 12 * HOUR_NS, life)
                .await
                .unwrap()
                .is_none()
        );

        // Used every 11 hours, it still ends 30 days after it opened.
        let id = store
            .create_session(mia.token_id, t0, life)
            .await
            .unwrap()
            .unwrap();
        let mut now = t0;
        while now + 11 * HOUR_NS < t0 + 30 * 24 * HOUR_NS {
            now += 11 * HOUR_NS;
            let session = store.session(&id, now, life).await.unwrap().unwrap();
            store.touch_session(session.session_id, now).await.unwrap();
        }
        let last = t0 + 30 * 24 * HOUR_NS - 1;
        assert!(store.session(&id, last, life).await.unwrap().is_some());
        assert!(store.session(&id, last + 1, life).await.unwrap().is_none());

        // Signed out, or its token revoked: over at once.
        let out = store
            .create_session(mia.token_id, t0, life)
            .await
            .unwrap()
            .unwrap();
        let kept = store
            .create_session(mia.token_id, t0, life)
            .await
            .unwrap()
            .unwrap();
        assert!(store.revoke_session(&out, t0 + 2).await.unwrap());
        assert!(store.session(&out, t0 + 3, life).await.unwrap().is_none());
        assert!(store.session(&kept, t0 + 3, life).await.unwrap().is_some());
        store.revoke_token("mia").await.unwrap();
        assert!(store.session(&kept, t0 + 4, life).await.unwrap().is_none());
        assert!(
            store
                .sessions()
                .await
                .unwrap()
                .iter()
                .all(|s| s.revoked_unix_ns.is_some()),
            "revoking the token revoked its sessions"
        );
        assert!(
            store
                .create_session(mia.token_id, t0 + 5, life)
                .await
                .unwrap()
                .is_none(),
            "a revoked token opens no session"
        );

        // Not the form of an id, or a token in its place: nothing is looked up.
        for presented in ["", "cur_00", &"A".repeat(64), &format!("{kept}0")] {
            assert!(store.session(presented, t0, life).await.unwrap().is_none());
        }
        store.close().await;
    }

    #[tokio::test]
    async fn only_the_hash_of_a_session_id_is_stored() {
        let dir = tempfile::tempdir().unwrap();
        let (store, _) = Store::init(&dir.path().join("s")).await.unwrap();
        let (_, v07) = store.create_token("v07", Role::Volunteer).await.unwrap();
        let t0 = 1_700_000_000_000_000_000;
        let id = store
            .create_session(v07.token_id, t0, lifetime())
            .await
            .unwrap()
            .unwrap();
        let rows = store.sessions().await.unwrap();
        assert_eq!(rows.len(), 1);
        assert_eq!(rows[0].session_sha256, Sha256::of_bytes(id.as_bytes()));
        assert_eq!(rows[0].token_name, "v07");
        assert_eq!(rows[0].expires_unix_ns, t0 + 30 * 24 * HOUR_NS);
        let db = std::fs::read(dir.path().join("s/curator.db")).unwrap();
        let wal = std::fs::read(dir.path().join("s/curator.db-wal")).unwrap_or_default();
        let needle = id.as_bytes();
        assert!(!db.windows(needle.len()).any(|w| w == needle));
        assert!(!wal.windows(needle.len()).any(|w| w == needle));
        store.close().await;
    }
}
