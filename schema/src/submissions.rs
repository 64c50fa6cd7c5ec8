//! What became of each file sent to the service (tables `submissions`, `submission_files`,
//! `submission_contributions`): the verdicts the service answered, kept so that a reviewer and
//! the volunteer see the files that were rejected or found to be duplicates, which become no
//! record.

use sqlx::Row;

use crate::records::{ROWS_PER_STATEMENT, now_unix_ns};
use crate::review::ContributionKind;
use crate::sha256::Sha256;
use crate::store::{Store, StoreError};

/// One file of a submission and its verdict.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SubmittedFile {
    /// The path the client gave, inside the folder it submitted.
    pub path: String,
    pub sha256: Sha256,
    /// `accepted`, `duplicate`, `rejected` or `ignored`.
    pub verdict: String,
    /// Why, for every verdict but `accepted`.
    pub reason: Option<String>,
}

/// A submission to record.
#[derive(Debug, Clone)]
pub struct NewSubmission<'a> {
    pub submitter: &'a str,
    pub kind: ContributionKind,
    /// The contributions its stored files joined.
    pub contributions: &'a [i64],
    pub files: &'a [SubmittedFile],
}

/// A recorded submission.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SubmissionRow {
    pub submission_id: i64,
    pub submitter: String,
    pub kind: ContributionKind,
    pub created_unix_ns: i64,
    pub contributions: Vec<i64>,
    pub files: Vec<SubmittedFile>,
}

const VERDICTS: [&str; 4] = ["accepted", "duplicate", "rejected", "ignored"];

impl Store {
    /// Records a submission and its files' verdicts in one transaction; gives its id.
    pub async fn record_submission(&self, s: &NewSubmission<'_>) -> Result<i64, StoreError> {
        if let Some(bad) = s
            .files
            .iter()
            .find(|f| !VERDICTS.contains(&f.verdict.as_str()))
        {
            return Err(self.inconsistent(format!(
                "a submitted file's verdict must be one of {VERDICTS:?}, not {:?}",
                bad.verdict
            )));
        }
        let error = |e| self.database_error(e);
        let mut tx = self.pool().begin().await.map_err(error)?;
        let id: i64 = sqlx::query(
            "INSERT INTO submissions (submitter, kind, created_unix_ns) VALUES (?, ?, ?)
             RETURNING submission_id",
        )
        .bind(s.submitter)
        .bind(s.kind.as_str())
        .bind(now_unix_ns())
        .fetch_one(&mut *tx)
        .await
        .map_err(error)?
        .get(0);
        for contribution in s.contributions {
            sqlx::query(
                "INSERT OR IGNORE INTO submission_contributions (submission_id, contribution_id)
                 VALUES (?, ?)",
            )
            .bind(id)
            .bind(contribution)
            .execute(&mut *tx)
            .await
            .map_err(error)?;
        }
        for chunk in s.files.chunks(ROWS_PER_STATEMENT) {
            let mut query = sqlx::QueryBuilder::<sqlx::Sqlite>::new(
                "INSERT INTO submission_files (submission_id, path, sha256, verdict, reason) ",
            );
            query.push_values(chunk, |mut row, f| {
                row.push_bind(id)
                    .push_bind(&f.path)
                    .push_bind(f.sha256.to_hex())
                    .push_bind(&f.verdict)
                    .push_bind(&f.reason);
            });
            query.build().execute(&mut *tx).await.map_err(error)?;
        }
        tx.commit().await.map_err(error)?;
        Ok(id)
    }

    /// The submissions whose stored files joined contribution `id`, oldest first.
    pub async fn submissions_of(
        &self,
        contribution: i64,
    ) -> Result<Vec<SubmissionRow>, StoreError> {
        self.submissions_where(SubmissionKey::Contribution(contribution))
            .await
    }

    /// The submissions sent under `submitter`'s name, oldest first: those whose every file was
    /// rejected (and so joined no contribution) included.
    pub async fn submissions_by(&self, submitter: &str) -> Result<Vec<SubmissionRow>, StoreError> {
        self.submissions_where(SubmissionKey::Submitter(submitter))
            .await
    }

    async fn submissions_where(
        &self,
        key: SubmissionKey<'_>,
    ) -> Result<Vec<SubmissionRow>, StoreError> {
        let error = |e| self.database_error(e);
        let condition = match key {
            SubmissionKey::Contribution(_) => {
                "s.submission_id IN (SELECT submission_id FROM submission_contributions
                                     WHERE contribution_id = ?)"
            }
            SubmissionKey::Submitter(_) => "s.submitter = ?",
        };
        // One of the two fixed conditions above; the values are bound.
        let sql = sqlx::AssertSqlSafe(format!(
            "SELECT s.submission_id, s.submitter, s.kind, s.created_unix_ns,
                    (SELECT group_concat(contribution_id) FROM submission_contributions c
                     WHERE c.submission_id = s.submission_id)
             FROM submissions s WHERE {condition} ORDER BY s.submission_id"
        ));
        let query = sqlx::query(sql);
        let query = match key {
            SubmissionKey::Contribution(id) => query.bind(id),
            SubmissionKey::Submitter(name) => query.bind(name),
        };
        let rows = query.fetch_all(self.pool()).await.map_err(error)?;
        let mut out = Vec::with_capacity(rows.len());
        for row in rows {
            let submission_id: i64 = row.get(0);
            let kind: String = row.get(2);
            let kind = ContributionKind::parse(&kind)
                .ok_or_else(|| self.inconsistent(format!("submission kind {kind:?}")))?;
            let contributions = row
                .get::<Option<String>, _>(4)
                .unwrap_or_default()
                .split(',')
                .filter_map(|id| id.parse().ok())
                .collect();
            let files = sqlx::query(
                "SELECT path, sha256, verdict, reason FROM submission_files
                 WHERE submission_id = ? ORDER BY rowid",
            )
            .bind(submission_id)
            .fetch_all(self.pool())
            .await
            .map_err(error)?
            .into_iter()
            .map(|f| {
                let sha: String = f.get(1);
                Ok(SubmittedFile {
                    path: f.get(0),
                    sha256: sha
                        .parse()
                        .map_err(|_| self.inconsistent(format!("submitted file sha256 {sha:?}")))?,
                    verdict: f.get(2),
                    reason: f.get(3),
                })
            })
            .collect::<Result<_, StoreError>>()?;
            out.push(SubmissionRow {
                submission_id,
                submitter: row.get(1),
                kind,
                created_unix_ns: row.get(3),
                contributions,
                files,
            });
        }
        Ok(out)
    }
}

enum SubmissionKey<'a> {
    Contribution(i64),
    Submitter(&'a str),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn verdicts_are_kept_per_submission_and_found_by_contribution_and_submitter() {
        let dir = tempfile::tempdir().unwrap();
        let (store, _) = Store::init(dir.path()).await.unwrap();
        sqlx::query(
            "INSERT INTO contributions (kind, subject, created_unix_ns) VALUES ('queries', 'v01', 1)",
        )
        .execute(store.pool())
        .await
        .unwrap();
        let sha = |b: u8| Sha256::of_bytes(&[b]);
        let files = [
            SubmittedFile {
                path: "v01/sighted/prd001/a.jpg".into(),
                sha256: sha(1),
                verdict: "accepted".into(),
                reason: None,
            },
            SubmittedFile {
                path: "v01/sighted/prd001/b.jpg".into(),
                sha256: sha(2),
                verdict: "rejected".into(),
                reason: Some("truncated JPEG".into()),
            },
        ];
        let first = store
            .record_submission(&NewSubmission {
                submitter: "v01",
                kind: ContributionKind::Queries,
                contributions: &[1],
                files: &files,
            })
            .await
            .unwrap();
        // Everything rejected: no contribution, still the volunteer's.
        store
            .record_submission(&NewSubmission {
                submitter: "v01",
                kind: ContributionKind::Queries,
                contributions: &[],
                files: &files[1..],
            })
            .await
            .unwrap();
        let of = store.submissions_of(1).await.unwrap();
        assert_eq!(of.len(), 1);
        assert_eq!(of[0].submission_id, first);
        assert_eq!(of[0].contributions, [1]);
        assert_eq!(of[0].files, files);
        let by = store.submissions_by("v01").await.unwrap();
        assert_eq!(by.len(), 2);
        assert!(by[1].contributions.is_empty());
        assert!(store.submissions_by("v02").await.unwrap().is_empty());
        let bad = [SubmittedFile {
            verdict: "kept".into(),
            ..files[0].clone()
        }];
        let refused = store
            .record_submission(&NewSubmission {
                submitter: "v01",
                kind: ContributionKind::Queries,
                contributions: &[],
                files: &bad,
            })
            .await;
        assert!(refused.is_err());
    }
}
