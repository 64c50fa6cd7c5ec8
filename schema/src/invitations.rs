//! Invitations to join a dataset as a volunteer, and enrolment through one. An invitation's
//! code is 32 random bytes shown once (in its link, `/join/<code>`); the store keeps only the
//! code's SHA-256. An invitation can be used a limited number of times before it expires, and
//! can be revoked.
//!
//! Enrolment is one transaction: the volunteer, their consent record, the invitation's use, a
//! volunteer token (whose secret nobody sees: the volunteer asks for a usable one later) and a
//! sign-in session. Either all of it is stored or none of it.

use serde::Serialize;
use sqlx::Row;

use crate::sessions::SessionLifetime;
use crate::sha256::Sha256;
use crate::short::Condition;
use crate::store::{Store, StoreError};
use crate::tokens::{TOKEN_PREFIX, TokenError, TokenInfo, constant_time_eq, random_hex};
use crate::vocabulary::Dataset;

/// An invitation as stored: never its code.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Invitation {
    pub invitation_id: i64,
    pub dataset: Dataset,
    pub max_uses: u32,
    pub uses: u32,
    pub created_by: String,
    pub created_unix_ns: i64,
    pub expires_unix_ns: i64,
    pub revoked_unix_ns: Option<i64>,
}

/// Whether an invitation can still be used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum InvitationState {
    Open,
    Expired,
    UsedUp,
    Revoked,
}

impl InvitationState {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Open => "open",
            Self::Expired => "expired",
            Self::UsedUp => "used-up",
            Self::Revoked => "revoked",
        }
    }
}

impl Invitation {
    /// Its state at `now_unix_ns`: revoked first, then used up, then expired.
    pub fn state(&self, now_unix_ns: i64) -> InvitationState {
        if self.revoked_unix_ns.is_some() {
            InvitationState::Revoked
        } else if self.uses >= self.max_uses {
            InvitationState::UsedUp
        } else if now_unix_ns >= self.expires_unix_ns {
            InvitationState::Expired
        } else {
            InvitationState::Open
        }
    }
}

/// What a volunteer gives the join page.
#[derive(Debug, Clone)]
pub struct Enrolment<'a> {
    /// The code from the link.
    pub code: &'a str,
    pub now_unix_ns: i64,
    pub pseudonym: &'a str,
    pub email: Option<&'a str>,
    pub phone_make: Option<&'a str>,
    pub phone_model: Option<&'a str>,
    pub condition: Option<Condition>,
    /// The SHA-256 of the consent form the volunteer was shown and accepted.
    pub form_sha256: Sha256,
    pub lifetime: SessionLifetime,
}

/// A volunteer enrolled and signed in.
#[derive(Debug, Clone)]
pub struct Enrolled {
    pub token: TokenInfo,
    /// The new session's id, for the cookie: the only time it can be read.
    pub session_id: String,
    pub form_version: String,
    pub invitation_id: i64,
}

#[derive(Debug, thiserror::Error)]
pub enum InvitationError {
    #[error("no invitation has this code: check that the whole link was copied")]
    Unknown,
    #[error("this invitation is {}: ask the maintainer for a new one", .0.as_str())]
    NotOpen(InvitationState),
    #[error("no invitation {0}: `curator invite list` shows them")]
    NotFound(i64),
    #[error("there is no consent form for {0} yet: a maintainer must add one first")]
    NoConsentForm(Dataset),
    #[error(
        "the consent form changed to {current} while the page was open: read the current form \
         and accept it again"
    )]
    FormChanged { current: String },
    #[error("the pseudonym {0:?} is taken: choose another")]
    PseudonymTaken(String),
    #[error(transparent)]
    Token(#[from] TokenError),
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// The hash of a presented invitation code, if it has the form of one (64 lower-case hex
/// digits).
fn presented_hash(code: &str) -> Option<String> {
    let well_formed = code.len() == 64
        && code
            .bytes()
            .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b));
    well_formed.then(|| Sha256::of_bytes(code.as_bytes()).to_hex())
}

fn invitation(row: &sqlx::sqlite::SqliteRow) -> Option<Invitation> {
    let count = |column| u32::try_from(row.get::<i64, _>(column)).unwrap_or(0);
    Some(Invitation {
        invitation_id: row.get("invitation_id"),
        dataset: Dataset::parse(row.get::<&str, _>("dataset"))?,
        max_uses: count("max_uses"),
        uses: count("uses"),
        created_by: row.get("created_by"),
        created_unix_ns: row.get("created_unix_ns"),
        expires_unix_ns: row.get("expires_unix_ns"),
        revoked_unix_ns: row.get("revoked_unix_ns"),
    })
}

const COLUMNS: &str = "invitation_id, code_sha256, dataset, max_uses, uses, created_by, \
                       created_unix_ns, expires_unix_ns, revoked_unix_ns";

/// Whether a volunteer, a token or a record already goes by the name `?1`.
const PSEUDONYM_TAKEN: &str = "SELECT EXISTS (SELECT 1 FROM volunteers WHERE volunteer = ?1)
     OR EXISTS (SELECT 1 FROM tokens WHERE name = ?1)
     OR EXISTS (SELECT 1 FROM assets WHERE volunteer = ?1)
     OR EXISTS (SELECT 1 FROM journeys WHERE volunteer = ?1)";

impl Store {
    /// Makes an invitation and returns its code with its record; the code cannot be read
    /// back later.
    pub async fn create_invitation(
        &self,
        dataset: Dataset,
        max_uses: u32,
        expires_unix_ns: i64,
        created_by: &str,
        now_unix_ns: i64,
    ) -> Result<(String, Invitation), InvitationError> {
        let code = random_hex()?;
        let hash = Sha256::of_bytes(code.as_bytes()).to_hex();
        let id = sqlx::query(
            "INSERT INTO invitations (code_sha256, dataset, max_uses, created_by, created_unix_ns,
                                      expires_unix_ns)
             VALUES (?, ?, ?, ?, ?, ?)",
        )
        .bind(&hash)
        .bind(dataset.as_str())
        .bind(i64::from(max_uses.max(1)))
        .bind(created_by)
        .bind(now_unix_ns)
        .bind(expires_unix_ns)
        .execute(self.pool())
        .await
        .map_err(|e| self.database_error(e))?
        .last_insert_rowid();
        let invitation = self
            .invitation(id)
            .await?
            .ok_or(InvitationError::NotFound(id))?;
        Ok((code, invitation))
    }

    /// One invitation by id.
    pub async fn invitation(&self, id: i64) -> Result<Option<Invitation>, StoreError> {
        let row = sqlx::query(sqlx::AssertSqlSafe(format!(
            "SELECT {COLUMNS} FROM invitations WHERE invitation_id = ?"
        )))
        .bind(id)
        .fetch_optional(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        Ok(row.as_ref().and_then(invitation))
    }

    /// Every invitation, oldest first.
    pub async fn invitations(&self) -> Result<Vec<Invitation>, StoreError> {
        let rows = sqlx::query(sqlx::AssertSqlSafe(format!(
            "SELECT {COLUMNS} FROM invitations ORDER BY invitation_id"
        )))
        .fetch_all(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        Ok(rows.iter().filter_map(invitation).collect())
    }

    /// The invitation whose code is `code`, whatever its state. The stored hash is compared in
    /// constant time with the presented code's.
    pub async fn invitation_by_code(&self, code: &str) -> Result<Option<Invitation>, StoreError> {
        let Some(hash) = presented_hash(code) else {
            return Ok(None);
        };
        let row = sqlx::query(sqlx::AssertSqlSafe(format!(
            "SELECT {COLUMNS} FROM invitations WHERE code_sha256 = ?"
        )))
        .bind(&hash)
        .fetch_optional(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        Ok(row.and_then(|row| {
            let stored: String = row.get("code_sha256");
            constant_time_eq(stored.as_bytes(), hash.as_bytes())
                .then(|| invitation(&row))
                .flatten()
        }))
    }

    /// Revokes an invitation: its link admits no one from then on.
    pub async fn revoke_invitation(
        &self,
        id: i64,
        now_unix_ns: i64,
    ) -> Result<Invitation, InvitationError> {
        sqlx::query(
            "UPDATE invitations SET revoked_unix_ns = COALESCE(revoked_unix_ns, ?)
             WHERE invitation_id = ?",
        )
        .bind(now_unix_ns)
        .bind(id)
        .execute(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        self.invitation(id)
            .await?
            .ok_or(InvitationError::NotFound(id))
    }

    /// Whether a volunteer or a token already goes by `name`.
    pub async fn pseudonym_taken(&self, name: &str) -> Result<bool, StoreError> {
        let (taken,): (i64,) = sqlx::query_as(PSEUDONYM_TAKEN)
            .bind(name)
            .fetch_one(self.pool())
            .await
            .map_err(|e| self.database_error(e))?;
        Ok(taken != 0)
    }

    /// Enrols a volunteer through an invitation, all in one transaction: the invitation must
    /// be open, the consent form shown must still be the dataset's current one, and the
    /// pseudonym free. Stores the volunteer, their consent record, the invitation's use, a
    /// volunteer token named by the pseudonym and a session for it.
    pub async fn enrol(&self, enrolment: &Enrolment<'_>) -> Result<Enrolled, InvitationError> {
        let error = |e| self.database_error(e);
        let Some(hash) = presented_hash(enrolment.code) else {
            return Err(InvitationError::Unknown);
        };
        let now = enrolment.now_unix_ns;
        let mut tx = self.pool().begin().await.map_err(error)?;
        let row = sqlx::query(sqlx::AssertSqlSafe(format!(
            "SELECT {COLUMNS} FROM invitations WHERE code_sha256 = ?"
        )))
        .bind(&hash)
        .fetch_optional(&mut *tx)
        .await
        .map_err(error)?;
        let Some(invitation) = row.as_ref().and_then(invitation) else {
            return Err(InvitationError::Unknown);
        };
        let state = invitation.state(now);
        if state != InvitationState::Open {
            return Err(InvitationError::NotOpen(state));
        }
        let form: Option<(String, String)> = sqlx::query_as(
            "SELECT version, sha256 FROM consent_forms WHERE dataset = ?
             ORDER BY form_id DESC LIMIT 1",
        )
        .bind(invitation.dataset.as_str())
        .fetch_optional(&mut *tx)
        .await
        .map_err(error)?;
        let Some((version, form_sha256)) = form else {
            return Err(InvitationError::NoConsentForm(invitation.dataset));
        };
        if form_sha256 != enrolment.form_sha256.to_hex() {
            return Err(InvitationError::FormChanged { current: version });
        }
        let name = enrolment.pseudonym;
        let (taken,): (i64,) = sqlx::query_as(PSEUDONYM_TAKEN)
            .bind(name)
            .fetch_one(&mut *tx)
            .await
            .map_err(error)?;
        if taken != 0 {
            return Err(InvitationError::PseudonymTaken(name.into()));
        }
        if !crate::tokens::valid_name(name) {
            return Err(TokenError::BadName(name.into()).into());
        }
        sqlx::query(
            "INSERT INTO volunteers (volunteer, consent, phone_make, phone_model, email, condition,
                                     dataset, invitation_id)
             VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
        )
        .bind(name)
        .bind(&version)
        .bind(enrolment.phone_make)
        .bind(enrolment.phone_model)
        .bind(enrolment.email)
        .bind(enrolment.condition.map(Condition::as_str))
        .bind(invitation.dataset.as_str())
        .bind(invitation.invitation_id)
        .execute(&mut *tx)
        .await
        .map_err(error)?;
        sqlx::query(
            "INSERT INTO consent_records (volunteer, form_version, form_sha256, channel,
                                          invitation_id, recorded_unix_ns)
             VALUES (?, ?, ?, 'invitation', ?, ?)",
        )
        .bind(name)
        .bind(&version)
        .bind(&form_sha256)
        .bind(invitation.invitation_id)
        .bind(now)
        .execute(&mut *tx)
        .await
        .map_err(error)?;
        let used = sqlx::query(
            "UPDATE invitations SET uses = uses + 1
             WHERE invitation_id = ? AND uses < max_uses AND revoked_unix_ns IS NULL",
        )
        .bind(invitation.invitation_id)
        .execute(&mut *tx)
        .await
        .map_err(error)?;
        if used.rows_affected() != 1 {
            return Err(InvitationError::NotOpen(InvitationState::UsedUp));
        }
        // The token's secret is dropped here: the session acts for it, and the volunteer
        // replaces it with one they can read (`reissue_token`) when they want one.
        let secret = format!("{TOKEN_PREFIX}{}", random_hex()?);
        let token_id = sqlx::query(
            "INSERT INTO tokens (name, role, token_sha256, created_unix_ns)
             VALUES (?, 'volunteer', ?, ?)",
        )
        .bind(name)
        .bind(Sha256::of_bytes(secret.as_bytes()).to_hex())
        .bind(now)
        .execute(&mut *tx)
        .await
        .map_err(error)?
        .last_insert_rowid();
        let session_id = random_hex()?;
        sqlx::query(
            "INSERT INTO sessions (session_sha256, token_id, created_unix_ns, last_seen_unix_ns,
                                   expires_unix_ns)
             VALUES (?, ?, ?, ?, ?)",
        )
        .bind(Sha256::of_bytes(session_id.as_bytes()).to_hex())
        .bind(token_id)
        .bind(now)
        .bind(now)
        .bind(now.saturating_add(enrolment.lifetime.max_ns()))
        .execute(&mut *tx)
        .await
        .map_err(error)?;
        tx.commit().await.map_err(error)?;
        let token = self
            .tokens()
            .await?
            .into_iter()
            .find(|t| t.token_id == token_id)
            .ok_or_else(|| TokenError::NotFound(name.into()))?;
        Ok(Enrolled {
            token,
            session_id,
            form_version: version,
            invitation_id: invitation.invitation_id,
        })
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use super::*;

    const HOUR_NS: i64 = 3_600_000_000_000;

    fn enrolment<'a>(code: &'a str, name: &'a str, form: Sha256, now: i64) -> Enrolment<'a> {
        Enrolment {
            code,
            now_unix_ns: now,
            pseudonym: name,
            email: None,
            phone_make: Some("Apple"),
            phone_model: Some("iPhone 12"),
            condition: Some(Condition::Blindfolded),
            form_sha256: form,
            lifetime: SessionLifetime::new(Duration::from_secs(3600), Duration::from_secs(86400)),
        }
    }

    #[tokio::test]
    async fn an_invitation_admits_its_uses_then_no_one() {
        let dir = tempfile::tempdir().unwrap();
        let (store, _) = Store::init(&dir.path().join("s")).await.unwrap();
        let (code, invitation) = store
            .create_invitation(Dataset::Short, 2, 10 * HOUR_NS, "mia", HOUR_NS)
            .await
            .unwrap();
        assert_eq!(code.len(), 64);
        assert_eq!(invitation.state(HOUR_NS), InvitationState::Open);
        assert_eq!(invitation.state(10 * HOUR_NS), InvitationState::Expired);
        let found = store.invitation_by_code(&code).await.unwrap().unwrap();
        assert_eq!(found.invitation_id, invitation.invitation_id);
        assert!(store.invitation_by_code("00").await.unwrap().is_none());

        let any = Sha256::of_bytes(b"none");
        assert!(matches!(
            store
                .enrol(&enrolment(&code, "amber-otter", any, 2 * HOUR_NS))
                .await,
            Err(InvitationError::NoConsentForm(Dataset::Short))
        ));
        let form = store
            .add_consent_form(Dataset::Short, "short-v1", "# Form\n", "mia", 2 * HOUR_NS)
            .await
            .unwrap();
        assert!(matches!(
            store
                .enrol(&enrolment(&code, "amber-otter", any, 2 * HOUR_NS))
                .await,
            Err(InvitationError::FormChanged { current }) if current == "short-v1"
        ));
        let enrolled = store
            .enrol(&enrolment(&code, "amber-otter", form.sha256, 2 * HOUR_NS))
            .await
            .unwrap();
        assert_eq!(enrolled.token.name, "amber-otter");
        assert_eq!(enrolled.form_version, "short-v1");
        let lifetime = SessionLifetime::new(Duration::from_secs(3600), Duration::from_secs(86400));
        let session = store
            .session(&enrolled.session_id, 2 * HOUR_NS + 1, lifetime)
            .await
            .unwrap()
            .unwrap();
        assert_eq!(session.token.name, "amber-otter");
        let volunteer = store.volunteer("amber-otter").await.unwrap().unwrap();
        assert_eq!(volunteer.consent.as_deref(), Some("short-v1"));
        let records = store.consent_records(Some("amber-otter")).await.unwrap();
        assert_eq!(records.len(), 1);
        assert_eq!(records[0].invitation_id, Some(invitation.invitation_id));
        assert_eq!(records[0].form_sha256, Some(form.sha256));

        assert!(matches!(
            store
                .enrol(&enrolment(&code, "amber-otter", form.sha256, 2 * HOUR_NS))
                .await,
            Err(InvitationError::PseudonymTaken(_))
        ));
        assert!(matches!(
            store
                .enrol(&enrolment(&code, "no spaces", form.sha256, 2 * HOUR_NS))
                .await,
            Err(InvitationError::Token(TokenError::BadName(_)))
        ));
        store
            .enrol(&enrolment(&code, "brisk-heron", form.sha256, 2 * HOUR_NS))
            .await
            .unwrap();
        assert!(matches!(
            store
                .enrol(&enrolment(&code, "calm-wren", form.sha256, 2 * HOUR_NS))
                .await,
            Err(InvitationError::NotOpen(InvitationState::UsedUp))
        ));
        assert!(store.volunteer("calm-wren").await.unwrap().is_none());

        let (other, second) = store
            .create_invitation(Dataset::Short, 5, 10 * HOUR_NS, "mia", HOUR_NS)
            .await
            .unwrap();
        assert!(matches!(
            store
                .enrol(&enrolment(&other, "calm-wren", form.sha256, 11 * HOUR_NS))
                .await,
            Err(InvitationError::NotOpen(InvitationState::Expired))
        ));
        store
            .revoke_invitation(second.invitation_id, 3 * HOUR_NS)
            .await
            .unwrap();
        assert!(matches!(
            store
                .enrol(&enrolment(&other, "calm-wren", form.sha256, 3 * HOUR_NS))
                .await,
            Err(InvitationError::NotOpen(InvitationState::Revoked))
        ));
        assert!(matches!(
            store
                .enrol(&enrolment(
                    &"0".repeat(64),
                    "calm-wren",
                    form.sha256,
                    3 * HOUR_NS
                ))
                .await,
            Err(InvitationError::Unknown)
        ));
        assert!(store.volunteer("calm-wren").await.unwrap().is_none());
        // The database holds no code, only its hash.
        let db = std::fs::read(dir.path().join("s/curator.db")).unwrap();
        let wal = std::fs::read(dir.path().join("s/curator.db-wal")).unwrap_or_default();
        for bytes in [db, wal] {
            assert!(!bytes.windows(code.len()).any(|w| w == code.as_bytes()));
        }
        store.close().await;
    }
}
