//! Consent as data: versioned consent forms of each dataset (their Markdown kept whole, with its
//! SHA-256), the consent records of volunteers (which form, when, through which channel), and
//! withdrawals of consent. Forms and records are only ever added; a withdrawal is permanent and
//! deletes nothing: it only makes releases and exports leave the volunteer's records out.

use serde::Serialize;
use sqlx::Row;

use crate::sha256::Sha256;
use crate::store::{Store, StoreError};
use crate::vocabulary::Dataset;

/// A consent form as stored.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ConsentForm {
    pub form_id: i64,
    pub dataset: Dataset,
    /// `short-consent-v3`: unique across datasets.
    pub version: String,
    /// Of the form's bytes (its Markdown, UTF-8).
    pub sha256: Sha256,
    /// The form's Markdown.
    #[serde(skip)]
    pub body: String,
    pub added_by: String,
    pub added_unix_ns: i64,
}

/// How a consent was given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ConsentChannel {
    /// Accepted on the join page of an invitation.
    Invitation,
    /// Declared in `volunteer.toml` or a journey's `journey.toml`.
    Declared,
}

impl ConsentChannel {
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Invitation => "invitation",
            Self::Declared => "declared",
        }
    }

    fn parse(text: &str) -> Option<Self> {
        match text {
            "invitation" => Some(Self::Invitation),
            "declared" => Some(Self::Declared),
            _ => None,
        }
    }
}

/// One consent given by a volunteer.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ConsentRecord {
    pub consent_id: i64,
    pub volunteer: String,
    pub form_version: String,
    /// The form's SHA-256 when the store held the form at the time; `None` for a declared
    /// version the store has no form of.
    pub form_sha256: Option<Sha256>,
    pub channel: ConsentChannel,
    pub invitation_id: Option<i64>,
    /// `volunteer.toml` or `journey.toml`, for a declaration.
    pub declared_in: Option<String>,
    pub journey_id: Option<i64>,
    pub recorded_unix_ns: i64,
}

/// A withdrawal of consent.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Withdrawal {
    pub volunteer: String,
    pub withdrawn_unix_ns: i64,
    /// The volunteer themself, or the maintainer who recorded it on their request.
    pub recorded_by: String,
    pub reason: Option<String>,
}

/// What a withdrawal did.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct WithdrawOutcome {
    pub withdrawal: Withdrawal,
    /// The pending contributions it rejected.
    pub rejected: Vec<i64>,
}

/// The reason recorded on a pending contribution rejected by a withdrawal.
pub const WITHDRAWN_REASON: &str = "the volunteer withdrew their consent";

#[derive(Debug, thiserror::Error)]
pub enum ConsentError {
    #[error(
        "consent form version {version:?} exists already (for {dataset}): a form never \
         changes, add the new text under a new version"
    )]
    VersionTaken { version: String, dataset: String },
    #[error(
        "{0:?} is not a usable consent form version: use letters, digits, '-', '_' or '.', \
         1 to 64 of them"
    )]
    BadVersion(String),
    #[error("the consent form is empty: expected its text in Markdown")]
    EmptyForm,
    #[error("no volunteer {0:?} is known: no contribution, declaration or consent names them")]
    UnknownVolunteer(String),
    #[error("{volunteer:?} withdrew their consent already (recorded by {recorded_by})")]
    AlreadyWithdrawn {
        volunteer: String,
        recorded_by: String,
    },
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// Whether `version` can name a consent form.
pub fn valid_version(version: &str) -> bool {
    (1..=64).contains(&version.len())
        && version
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'-' | b'_' | b'.'))
}

fn form(row: &sqlx::sqlite::SqliteRow) -> Option<ConsentForm> {
    Some(ConsentForm {
        form_id: row.get("form_id"),
        dataset: Dataset::parse(row.get::<&str, _>("dataset"))?,
        version: row.get("version"),
        sha256: row.get::<&str, _>("sha256").parse().ok()?,
        body: row.get("body"),
        added_by: row.get("added_by"),
        added_unix_ns: row.get("added_unix_ns"),
    })
}

fn withdrawal(row: &sqlx::sqlite::SqliteRow) -> Withdrawal {
    Withdrawal {
        volunteer: row.get("volunteer"),
        withdrawn_unix_ns: row.get("withdrawn_unix_ns"),
        recorded_by: row.get("recorded_by"),
        reason: row.get("reason"),
    }
}

/// Records a declared consent inside a transaction, unless the volunteer's newest record
/// already says the same (the same `volunteer.toml` ingested again). The form's SHA-256 is
/// taken from the stored form of that version, if there is one.
pub(crate) async fn record_declared(
    tx: &mut sqlx::Transaction<'_, sqlx::Sqlite>,
    volunteer: &str,
    version: &str,
    declared_in: &str,
    journey_id: Option<i64>,
    now_unix_ns: i64,
) -> Result<(), sqlx::Error> {
    let version = version.trim();
    if version.is_empty() {
        return Ok(());
    }
    let newest: Option<(String, String, Option<String>, Option<i64>)> = sqlx::query_as(
        "SELECT form_version, channel, declared_in, journey_id FROM consent_records
         WHERE volunteer = ? ORDER BY consent_id DESC LIMIT 1",
    )
    .bind(volunteer)
    .fetch_optional(&mut **tx)
    .await?;
    if let Some((v, channel, declared, journey)) = newest
        && v == version
        && channel == "declared"
        && declared.as_deref() == Some(declared_in)
        && journey == journey_id
    {
        return Ok(());
    }
    sqlx::query(
        "INSERT INTO consent_records (volunteer, form_version, form_sha256, channel, declared_in,
                                      journey_id, recorded_unix_ns)
         VALUES (?, ?, (SELECT sha256 FROM consent_forms WHERE version = ?), 'declared', ?, ?, ?)",
    )
    .bind(volunteer)
    .bind(version)
    .bind(version)
    .bind(declared_in)
    .bind(journey_id)
    .bind(now_unix_ns)
    .execute(&mut **tx)
    .await?;
    Ok(())
}

/// Rejects, inside a transaction, the pending contributions of volunteers who withdrew their
/// consent (records stored for them later, by a maintainer's ingest, join a contribution that
/// no release will take): with [`WITHDRAWN_REASON`], and the decision in the history.
pub(crate) async fn reject_withdrawn_pending(
    tx: &mut sqlx::Transaction<'_, sqlx::Sqlite>,
    now_unix_ns: i64,
) -> Result<(), sqlx::Error> {
    const WITHDRAWN_PENDING: &str = "SELECT c.contribution_id FROM contributions c
         LEFT JOIN journeys j ON j.contribution_id = c.contribution_id
         WHERE c.state = 'pending'
           AND ((c.kind = 'queries' AND c.subject IN (SELECT volunteer FROM withdrawals))
                OR (c.kind = 'journey' AND j.volunteer IN (SELECT volunteer FROM withdrawals)))";
    sqlx::query(sqlx::AssertSqlSafe(format!(
        "INSERT INTO review_events (contribution_id, state, reason, decided_by, decided_unix_ns)
         SELECT contribution_id, 'rejected', ?, 'curator', ? FROM ({WITHDRAWN_PENDING})"
    )))
    .bind(WITHDRAWN_REASON)
    .bind(now_unix_ns)
    .execute(&mut **tx)
    .await?;
    sqlx::query(sqlx::AssertSqlSafe(format!(
        "UPDATE contributions SET state = 'rejected', reason = ?, decided_by = 'curator',
             decided_unix_ns = ?
         WHERE contribution_id IN ({WITHDRAWN_PENDING})"
    )))
    .bind(WITHDRAWN_REASON)
    .bind(now_unix_ns)
    .execute(&mut **tx)
    .await?;
    Ok(())
}

impl Store {
    /// Adds a consent form of `dataset` under `version`; a version is never reused.
    pub async fn add_consent_form(
        &self,
        dataset: Dataset,
        version: &str,
        body: &str,
        added_by: &str,
        now_unix_ns: i64,
    ) -> Result<ConsentForm, ConsentError> {
        if !valid_version(version) {
            return Err(ConsentError::BadVersion(version.chars().take(80).collect()));
        }
        if body.trim().is_empty() {
            return Err(ConsentError::EmptyForm);
        }
        if let Some(existing) = self.consent_form(version).await? {
            return Err(ConsentError::VersionTaken {
                version: version.into(),
                dataset: existing.dataset.as_str().into(),
            });
        }
        let sha256 = Sha256::of_bytes(body.as_bytes());
        let inserted = sqlx::query(
            "INSERT INTO consent_forms (dataset, version, sha256, body, added_by, added_unix_ns)
             VALUES (?, ?, ?, ?, ?, ?)",
        )
        .bind(dataset.as_str())
        .bind(version)
        .bind(sha256.to_hex())
        .bind(body)
        .bind(added_by)
        .bind(now_unix_ns)
        .execute(self.pool())
        .await;
        match inserted {
            Ok(_) => {}
            Err(sqlx::Error::Database(e)) if e.is_unique_violation() => {
                return Err(ConsentError::VersionTaken {
                    version: version.into(),
                    dataset: dataset.as_str().into(),
                });
            }
            Err(e) => return Err(self.database_error(e).into()),
        }
        self.consent_form(version).await?.ok_or_else(|| {
            self.inconsistent(format!("consent form {version} vanished"))
                .into()
        })
    }

    /// The consent form of that version.
    pub async fn consent_form(&self, version: &str) -> Result<Option<ConsentForm>, StoreError> {
        let row = sqlx::query(
            "SELECT form_id, dataset, version, sha256, body, added_by, added_unix_ns
             FROM consent_forms WHERE version = ?",
        )
        .bind(version)
        .fetch_optional(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        Ok(row.as_ref().and_then(form))
    }

    /// Every consent form, or those of one dataset, oldest first.
    pub async fn consent_forms(
        &self,
        dataset: Option<Dataset>,
    ) -> Result<Vec<ConsentForm>, StoreError> {
        let rows = sqlx::query(
            "SELECT form_id, dataset, version, sha256, body, added_by, added_unix_ns
             FROM consent_forms WHERE (?1 IS NULL OR dataset = ?1) ORDER BY form_id",
        )
        .bind(dataset.map(Dataset::as_str))
        .fetch_all(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        Ok(rows.iter().filter_map(form).collect())
    }

    /// The form a volunteer of `dataset` is asked to accept now: the one added last.
    pub async fn current_consent_form(
        &self,
        dataset: Dataset,
    ) -> Result<Option<ConsentForm>, StoreError> {
        Ok(self.consent_forms(Some(dataset)).await?.pop())
    }

    /// Consent records, all or one volunteer's, oldest first.
    pub async fn consent_records(
        &self,
        volunteer: Option<&str>,
    ) -> Result<Vec<ConsentRecord>, StoreError> {
        let rows = sqlx::query(
            "SELECT consent_id, volunteer, form_version, form_sha256, channel, invitation_id,
                    declared_in, journey_id, recorded_unix_ns
             FROM consent_records WHERE (?1 IS NULL OR volunteer = ?1) ORDER BY consent_id",
        )
        .bind(volunteer)
        .fetch_all(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        Ok(rows
            .iter()
            .filter_map(|row| {
                Some(ConsentRecord {
                    consent_id: row.get("consent_id"),
                    volunteer: row.get("volunteer"),
                    form_version: row.get("form_version"),
                    form_sha256: row
                        .get::<Option<&str>, _>("form_sha256")
                        .and_then(|s| s.parse().ok()),
                    channel: ConsentChannel::parse(row.get::<&str, _>("channel"))?,
                    invitation_id: row.get("invitation_id"),
                    declared_in: row.get("declared_in"),
                    journey_id: row.get("journey_id"),
                    recorded_unix_ns: row.get("recorded_unix_ns"),
                })
            })
            .collect())
    }

    /// Every withdrawal, by volunteer.
    pub async fn withdrawals(&self) -> Result<Vec<Withdrawal>, StoreError> {
        let rows = sqlx::query(
            "SELECT volunteer, withdrawn_unix_ns, recorded_by, reason FROM withdrawals
             ORDER BY volunteer",
        )
        .fetch_all(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        Ok(rows.iter().map(withdrawal).collect())
    }

    /// The volunteer's withdrawal, if they withdrew.
    pub async fn withdrawal(&self, volunteer: &str) -> Result<Option<Withdrawal>, StoreError> {
        let row = sqlx::query(
            "SELECT volunteer, withdrawn_unix_ns, recorded_by, reason FROM withdrawals
             WHERE volunteer = ?",
        )
        .bind(volunteer)
        .fetch_optional(self.pool())
        .await
        .map_err(|e| self.database_error(e))?;
        Ok(row.as_ref().map(withdrawal))
    }

    /// Records that `volunteer` withdrew their consent and, in the same transaction, rejects
    /// their pending contributions (queries under their name, journeys they walked) with
    /// [`WITHDRAWN_REASON`]. Nothing is deleted.
    pub async fn withdraw_consent(
        &self,
        volunteer: &str,
        recorded_by: &str,
        reason: Option<&str>,
        now_unix_ns: i64,
    ) -> Result<WithdrawOutcome, ConsentError> {
        let error = |e| self.database_error(e);
        let mut tx = self.pool().begin().await.map_err(error)?;
        let (known,): (i64,) = sqlx::query_as(
            "SELECT EXISTS (SELECT 1 FROM volunteers WHERE volunteer = ?1)
                 OR EXISTS (SELECT 1 FROM assets WHERE volunteer = ?1)
                 OR EXISTS (SELECT 1 FROM journeys WHERE volunteer = ?1)
                 OR EXISTS (SELECT 1 FROM consent_records WHERE volunteer = ?1)",
        )
        .bind(volunteer)
        .fetch_one(&mut *tx)
        .await
        .map_err(error)?;
        if known == 0 {
            return Err(ConsentError::UnknownVolunteer(volunteer.into()));
        }
        let existing: Option<(String,)> =
            sqlx::query_as("SELECT recorded_by FROM withdrawals WHERE volunteer = ?")
                .bind(volunteer)
                .fetch_optional(&mut *tx)
                .await
                .map_err(error)?;
        if let Some((recorded_by,)) = existing {
            return Err(ConsentError::AlreadyWithdrawn {
                volunteer: volunteer.into(),
                recorded_by,
            });
        }
        sqlx::query(
            "INSERT INTO withdrawals (volunteer, withdrawn_unix_ns, recorded_by, reason)
             VALUES (?, ?, ?, ?)",
        )
        .bind(volunteer)
        .bind(now_unix_ns)
        .bind(recorded_by)
        .bind(reason)
        .execute(&mut *tx)
        .await
        .map_err(error)?;
        let pending: Vec<(i64,)> = sqlx::query_as(
            "SELECT c.contribution_id FROM contributions c
             LEFT JOIN journeys j ON j.contribution_id = c.contribution_id
             WHERE c.state = 'pending'
               AND ((c.kind = 'queries' AND c.subject = ?1)
                    OR (c.kind = 'journey' AND j.volunteer = ?1))
             ORDER BY c.contribution_id",
        )
        .bind(volunteer)
        .fetch_all(&mut *tx)
        .await
        .map_err(error)?;
        let rejected: Vec<i64> = pending.into_iter().map(|(id,)| id).collect();
        for &id in &rejected {
            sqlx::query(
                "UPDATE contributions SET state = 'rejected', reason = ?, decided_by = ?,
                     decided_unix_ns = ?
                 WHERE contribution_id = ?",
            )
            .bind(WITHDRAWN_REASON)
            .bind(recorded_by)
            .bind(now_unix_ns)
            .bind(id)
            .execute(&mut *tx)
            .await
            .map_err(error)?;
            sqlx::query(
                "INSERT INTO review_events (contribution_id, state, reason, decided_by,
                                            decided_unix_ns)
                 VALUES (?, 'rejected', ?, ?, ?)",
            )
            .bind(id)
            .bind(WITHDRAWN_REASON)
            .bind(recorded_by)
            .bind(now_unix_ns)
            .execute(&mut *tx)
            .await
            .map_err(error)?;
        }
        tx.commit().await.map_err(error)?;
        Ok(WithdrawOutcome {
            withdrawal: Withdrawal {
                volunteer: volunteer.into(),
                withdrawn_unix_ns: now_unix_ns,
                recorded_by: recorded_by.into(),
                reason: reason.map(str::to_owned),
            },
            rejected,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::records::Volunteer;

    #[test]
    fn versions() {
        assert!(valid_version("short-consent-v3") && valid_version("2014.v2"));
        assert!(!valid_version("") && !valid_version("a b") && !valid_version("x/y"));
    }

    #[tokio::test]
    async fn forms_are_versioned_and_never_change() {
        let dir = tempfile::tempdir().unwrap();
        let (store, _) = Store::init(&dir.path().join("s")).await.unwrap();
        assert!(
            store
                .current_consent_form(Dataset::Short)
                .await
                .unwrap()
                .is_none()
        );
        let v1 = store
            .add_consent_form(Dataset::Short, "short-v1", "# One\n", "mia", 1)
            .await
            .unwrap();
        assert_eq!(v1.sha256, Sha256::of_bytes(b"# One\n"));
        store
            .add_consent_form(Dataset::Short, "short-v2", "# Two\n", "mia", 2)
            .await
            .unwrap();
        store
            .add_consent_form(Dataset::Rsm, "rsm-v1", "# RSM\n", "mia", 3)
            .await
            .unwrap();
        let current = store
            .current_consent_form(Dataset::Short)
            .await
            .unwrap()
            .unwrap();
        assert_eq!(current.version, "short-v2");
        assert_eq!(current.body, "# Two\n");
        assert!(matches!(
            store
                .add_consent_form(Dataset::Rsm, "short-v1", "other", "mia", 4)
                .await,
            Err(ConsentError::VersionTaken { dataset, .. }) if dataset == "short"
        ));
        assert!(matches!(
            store
                .add_consent_form(Dataset::Rsm, "a b", "x", "mia", 4)
                .await,
            Err(ConsentError::BadVersion(_))
        ));
        assert!(matches!(
            store
                .add_consent_form(Dataset::Rsm, "rsm-v2", " \n", "mia", 4)
                .await,
            Err(ConsentError::EmptyForm)
        ));
        // The triggers keep a stored form as it is.
        let changed = sqlx::query("UPDATE consent_forms SET body = 'x'")
            .execute(store.pool())
            .await;
        assert!(changed.is_err());
        store.close().await;
    }

    #[tokio::test]
    async fn declarations_become_records_and_a_withdrawal_rejects_what_waits() {
        let dir = tempfile::tempdir().unwrap();
        let (store, _) = Store::init(&dir.path().join("s")).await.unwrap();
        store
            .add_consent_form(Dataset::Short, "short-v1", "# One\n", "mia", 1)
            .await
            .unwrap();
        let declared = Volunteer {
            volunteer: "v01".into(),
            consent: Some("short-v1".into()),
            ..Default::default()
        };
        store.upsert_volunteer(&declared).await.unwrap();
        // The same declaration again is not a new consent.
        store.upsert_volunteer(&declared).await.unwrap();
        let records = store.consent_records(Some("v01")).await.unwrap();
        assert_eq!(records.len(), 1, "{records:?}");
        assert_eq!(records[0].channel, ConsentChannel::Declared);
        assert_eq!(records[0].declared_in.as_deref(), Some("volunteer.toml"));
        assert_eq!(records[0].form_sha256, Some(Sha256::of_bytes(b"# One\n")));
        // A declaration without a consent keeps the consent recorded before.
        store
            .upsert_volunteer(&Volunteer {
                volunteer: "v01".into(),
                ..Default::default()
            })
            .await
            .unwrap();
        assert_eq!(
            store
                .volunteer("v01")
                .await
                .unwrap()
                .unwrap()
                .consent
                .as_deref(),
            Some("short-v1")
        );

        sqlx::query(
            "INSERT INTO contributions (kind, subject, created_unix_ns) VALUES ('queries', 'v01', 5)",
        )
        .execute(store.pool())
        .await
        .unwrap();
        assert!(matches!(
            store.withdraw_consent("nobody", "mia", None, 9).await,
            Err(ConsentError::UnknownVolunteer(_))
        ));
        let outcome = store
            .withdraw_consent("v01", "v01", Some("moved away"), 10)
            .await
            .unwrap();
        assert_eq!(outcome.rejected.len(), 1);
        let contribution = store
            .contribution(outcome.rejected[0])
            .await
            .unwrap()
            .unwrap();
        assert_eq!(contribution.state, crate::ReviewState::Rejected);
        assert_eq!(contribution.reason.as_deref(), Some(WITHDRAWN_REASON));
        assert!(contribution.withdrawn && !contribution.consented());
        assert!(matches!(
            store.withdraw_consent("v01", "mia", None, 11).await,
            Err(ConsentError::AlreadyWithdrawn { .. })
        ));
        assert_eq!(store.withdrawals().await.unwrap().len(), 1);
        // The consent records stay: a withdrawal deletes nothing.
        assert_eq!(store.consent_records(Some("v01")).await.unwrap().len(), 1);
        assert!(
            sqlx::query("DELETE FROM withdrawals")
                .execute(store.pool())
                .await
                .is_err()
        );
        store.close().await;
    }

    #[tokio::test]
    async fn the_upgrade_turns_stored_declarations_into_consent_records() {
        use std::borrow::Cow;

        use sqlx::migrate::Migrator;

        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().join("s");
        let (store, _) = Store::init(&root).await.unwrap();
        store.close().await;
        // The same store as the previous schema left it, with declarations in it.
        for name in ["curator.db", "curator.db-wal", "curator.db-shm"] {
            let _ = std::fs::remove_file(root.join(name));
        }
        let options = sqlx::sqlite::SqliteConnectOptions::new()
            .filename(root.join("curator.db"))
            .create_if_missing(true);
        let pool = sqlx::SqlitePool::connect_with(options).await.unwrap();
        let previous = Migrator {
            migrations: Cow::Owned(
                crate::MIGRATOR
                    .iter()
                    .filter(|m| m.version < 8)
                    .cloned()
                    .collect(),
            ),
            ..Migrator::DEFAULT
        };
        previous.run(&pool).await.unwrap();
        let sha = "ab".repeat(32);
        for statement in [
            "INSERT INTO volunteers (volunteer, consent) VALUES ('v01', ' short-v1 '), ('v02', NULL)"
                .to_owned(),
            format!(
                "INSERT INTO blobs (sha256, bytes, first_stored_unix_ns) VALUES ('{sha}', 1, 5)"
            ),
            format!(
                "INSERT INTO journeys (content_key, corridor, pass, device, volunteer, consent,
                     source_path, manifest_sha256, wheel_sha256, video_start_unix_ns, start_rule,
                     start_uncertainty_s, frame_count, ingested_unix_ns)
                 VALUES ('{sha}', 'C1', 1, 'glass', 'w01', 'rsm-v2', 'C1-P01', '{sha}', '{sha}',
                         0, 'given', 0.0, 0, 77)"
            ),
        ] {
            sqlx::query(sqlx::AssertSqlSafe(statement))
                .execute(&pool)
                .await
                .unwrap();
        }
        pool.close().await;

        let (store, created) = Store::init(&root).await.unwrap();
        assert!(!created);
        let records = store.consent_records(None).await.unwrap();
        let seen: Vec<(&str, &str, Option<&str>, i64)> = records
            .iter()
            .map(|r| {
                (
                    r.volunteer.as_str(),
                    r.form_version.as_str(),
                    r.declared_in.as_deref(),
                    r.recorded_unix_ns,
                )
            })
            .collect();
        assert_eq!(
            seen,
            [
                ("v01", "short-v1", Some("volunteer.toml"), 0),
                ("w01", "rsm-v2", Some("journey.toml"), 77)
            ]
        );
        assert!(
            records
                .iter()
                .all(|r| r.channel == ConsentChannel::Declared)
        );
        assert_eq!(records[1].journey_id, Some(1));
        store.close().await;
    }
}
