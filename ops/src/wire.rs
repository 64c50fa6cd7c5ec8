//! The request and response bodies of the JSON API under `/api/v1/`, shared by the service
//! (which serialises them) and `curator submit` (which reads them): a renamed field is a
//! compile error on both sides at once, not a silent zero on one.
//!
//! Everything a client reads refuses unknown fields, and a field the service always sends is
//! required even when it may be `null` ([`required`]): a missing or renamed field is an error
//! on the client. Only the fields the service leaves out when empty (`reason` of a verdict,
//! `journey` of a contribution) may be absent. Request bodies, which the service reads, keep
//! the defaults the API documents (an empty decision, no allowed findings).

use curator_schema::Sha256;
use serde::{Deserialize, Deserializer, Serialize};

/// Reads an `Option` whose field must be present (as `null` or a value): serde lets a missing
/// `Option` field read as `None` unless it has its own deserialiser.
pub fn required<'de, D, T>(deserializer: D) -> Result<Option<T>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    Option::deserialize(deserializer)
}

/// Every error answer: `{"error": {"code", "message"}}`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ErrorBody {
    pub error: ErrorDetail,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ErrorDetail {
    /// Stable and kebab-case (`blob-missing`).
    pub code: String,
    pub message: String,
}

/// `GET /api/v1/me`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Me {
    pub name: String,
    /// `volunteer` or `maintainer`.
    pub role: String,
}

/// `POST /api/v1/invitations`: the dataset, and optionally the uses (default 1) and how long
/// it stays open (`7d`, `12h`, `30m`; default 7 days).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NewInvitation {
    pub dataset: String,
    #[serde(default)]
    pub uses: Option<u64>,
    #[serde(default)]
    pub expires: Option<String>,
}

/// An invitation as listed: never its code.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Invitation {
    pub invitation_id: i64,
    pub dataset: String,
    pub max_uses: u32,
    pub uses: u32,
    /// `open`, `expired`, `used-up` or `revoked`.
    pub state: String,
    pub created_by: String,
    pub created_unix_ns: i64,
    pub expires_unix_ns: i64,
    #[serde(deserialize_with = "required")]
    pub revoked_unix_ns: Option<i64>,
}

impl Invitation {
    /// The invitation as listed at `now_unix_ns`.
    pub fn at(invitation: &curator_schema::Invitation, now_unix_ns: i64) -> Self {
        Self {
            invitation_id: invitation.invitation_id,
            dataset: invitation.dataset.as_str().to_owned(),
            max_uses: invitation.max_uses,
            uses: invitation.uses,
            state: invitation.state(now_unix_ns).as_str().to_owned(),
            created_by: invitation.created_by.clone(),
            created_unix_ns: invitation.created_unix_ns,
            expires_unix_ns: invitation.expires_unix_ns,
            revoked_unix_ns: invitation.revoked_unix_ns,
        }
    }
}

/// The answer to `POST /api/v1/invitations`: the invitation and its link's path
/// (`/join/<code>`), shown this once.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CreatedInvitation {
    pub invitation: Invitation,
    pub link: String,
}

/// `GET /api/v1/invitations`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Invitations {
    pub invitations: Vec<Invitation>,
}

/// `POST /api/v1/consent-forms`: a consent form's version and Markdown.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NewConsentForm {
    pub dataset: String,
    pub version: String,
    pub body: String,
}

/// A consent form as listed (without its text).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConsentForm {
    pub dataset: String,
    pub version: String,
    pub sha256: String,
    pub added_by: String,
    pub added_unix_ns: i64,
}

impl From<&curator_schema::ConsentForm> for ConsentForm {
    fn from(form: &curator_schema::ConsentForm) -> Self {
        Self {
            dataset: form.dataset.as_str().to_owned(),
            version: form.version.clone(),
            sha256: form.sha256.to_hex(),
            added_by: form.added_by.clone(),
            added_unix_ns: form.added_unix_ns,
        }
    }
}

/// `GET /api/v1/consent-forms`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConsentForms {
    pub forms: Vec<ConsentForm>,
}

/// `POST /api/v1/tokens`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NewToken {
    pub name: String,
    pub role: String,
}

/// The answer to `POST /api/v1/tokens`: the token, shown this once.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CreatedToken {
    pub token: String,
    pub name: String,
    pub role: String,
}

/// A token as listed: never the token itself.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Token {
    pub token_id: i64,
    pub name: String,
    pub role: String,
    pub created_unix_ns: i64,
    #[serde(deserialize_with = "required")]
    pub revoked_unix_ns: Option<i64>,
}

impl From<&curator_schema::TokenInfo> for Token {
    fn from(info: &curator_schema::TokenInfo) -> Self {
        Self {
            token_id: info.token_id,
            name: info.name.clone(),
            role: info.role.as_str().to_string(),
            created_unix_ns: info.created_unix_ns,
            revoked_unix_ns: info.revoked_unix_ns,
        }
    }
}

/// `GET /api/v1/tokens`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tokens {
    pub tokens: Vec<Token>,
}

/// `DELETE /api/v1/tokens/{name}`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RevokedToken {
    pub token: Token,
}

/// `POST /api/v1/blobs/missing`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissingRequest {
    /// Hex SHA-256s; checked one by one so that the answer names the bad one.
    pub sha256: Vec<String>,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissingAnswer {
    pub missing: Vec<MissingBlob>,
}

/// A content the server lacks, with the caller's unfinished upload of it to resume, if any.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissingBlob {
    pub sha256: Sha256,
    /// The upload's address (`/api/v1/uploads/<id>`).
    #[serde(deserialize_with = "required")]
    pub upload: Option<String>,
    #[serde(deserialize_with = "required")]
    pub offset: Option<u64>,
}

/// `POST /api/v1/contributions`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SubmissionBody {
    /// `journey`, `queries` or `model_views`.
    pub kind: String,
    pub files: Vec<SubmittedFile>,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SubmittedFile {
    /// Relative to the folder submitted, `/`-separated.
    pub path: String,
    pub sha256: String,
}

/// What became of one submitted file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    Accepted,
    Duplicate,
    Rejected,
    Ignored,
}

impl Verdict {
    /// The word the answer and the store use.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Accepted => "accepted",
            Self::Duplicate => "duplicate",
            Self::Rejected => "rejected",
            Self::Ignored => "ignored",
        }
    }
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FileVerdict {
    pub path: String,
    pub sha256: Sha256,
    pub verdict: Verdict,
    /// Why, for every verdict but `accepted`; left out when there is none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// A finding of the checks run on a submission: a SHORT check, the alignment of a journey, or
/// a notice that the journey could not be aligned yet.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Finding {
    Short(ShortFinding),
    Alignment(AlignmentFinding),
    Notice(Notice),
}

impl Finding {
    pub fn code(&self) -> &str {
        match self {
            Self::Short(f) => &f.code,
            Self::Alignment(f) => &f.code,
            Self::Notice(f) => &f.code,
        }
    }

    /// `error` or `warning`.
    pub fn severity(&self) -> &str {
        match self {
            Self::Short(f) => &f.severity,
            Self::Alignment(f) => &f.severity,
            Self::Notice(f) => &f.severity,
        }
    }

    pub fn message(&self) -> &str {
        match self {
            Self::Short(f) => &f.message,
            Self::Alignment(f) => &f.message,
            Self::Notice(f) => &f.message,
        }
    }

    /// The submitted file it is about, when it is about one.
    pub fn path(&self) -> Option<&str> {
        match self {
            Self::Short(f) => f.path.as_deref(),
            Self::Alignment(_) | Self::Notice(_) => None,
        }
    }
}

/// A finding of `validate short`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShortFinding {
    pub code: String,
    pub severity: String,
    #[serde(deserialize_with = "required")]
    pub product_id: Option<String>,
    #[serde(deserialize_with = "required")]
    pub elevation_cm: Option<u16>,
    #[serde(deserialize_with = "required")]
    pub rotation_deg: Option<u16>,
    #[serde(deserialize_with = "required")]
    pub path: Option<String>,
    pub message: String,
}

impl From<&curator_validate::short::Finding> for ShortFinding {
    fn from(f: &curator_validate::short::Finding) -> Self {
        Self {
            code: f.code.to_string(),
            severity: f.severity.as_str().to_string(),
            product_id: f.product_id.clone(),
            elevation_cm: f.elevation_cm,
            rotation_deg: f.rotation_deg,
            path: f.path.clone(),
            message: f.message.clone(),
        }
    }
}

/// A finding of a journey's alignment, over a span of its frames.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AlignmentFinding {
    pub code: String,
    pub severity: String,
    pub message: String,
    #[serde(deserialize_with = "required")]
    pub first_frame: Option<usize>,
    #[serde(deserialize_with = "required")]
    pub last_frame: Option<usize>,
}

impl From<&curator_schema::StoredFinding> for AlignmentFinding {
    fn from(f: &curator_schema::StoredFinding) -> Self {
        Self {
            code: f.code.clone(),
            severity: f.severity.clone(),
            message: f.message.clone(),
            first_frame: f.first_frame,
            last_frame: f.last_frame,
        }
    }
}

/// A finding about the submission as a whole.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Notice {
    pub code: String,
    pub severity: String,
    pub message: String,
}

/// The answer to `POST /api/v1/contributions`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SubmissionAnswer {
    /// The first of `contributions`, `null` when nothing new was stored.
    #[serde(deserialize_with = "required")]
    pub contribution: Option<Contribution>,
    pub contributions: Vec<Contribution>,
    pub files: Vec<FileVerdict>,
    pub accepted: usize,
    pub duplicates: usize,
    pub rejected: usize,
    pub ignored: usize,
    pub findings: Vec<Finding>,
}

/// One contribution.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Contribution {
    pub id: i64,
    /// `journey`, `queries` or `model_views`.
    pub kind: String,
    /// The volunteer, product id or journey id it is of.
    pub subject: String,
    /// `pending`, `accepted` or `rejected`.
    pub state: String,
    #[serde(deserialize_with = "required")]
    pub volunteer: Option<String>,
    #[serde(deserialize_with = "required")]
    pub consent: Option<String>,
    pub consent_required: bool,
    #[serde(deserialize_with = "required")]
    pub reason: Option<String>,
    #[serde(deserialize_with = "required")]
    pub decided_by: Option<String>,
    #[serde(deserialize_with = "required")]
    pub decided_unix_ns: Option<i64>,
    pub created_unix_ns: i64,
    #[serde(deserialize_with = "required")]
    pub corridor: Option<String>,
    #[serde(deserialize_with = "required")]
    pub pass: Option<u32>,
    #[serde(deserialize_with = "required")]
    pub device: Option<String>,
    pub counts: curator_schema::ContributionCounts,
    pub summary: String,
}

impl From<&curator_schema::Contribution> for Contribution {
    fn from(c: &curator_schema::Contribution) -> Self {
        Self {
            id: c.contribution_id,
            kind: c.kind.as_str().to_string(),
            subject: c.subject.clone(),
            state: c.state.as_str().to_string(),
            volunteer: c.volunteer.clone(),
            consent: c.consent.clone(),
            consent_required: c.consent_required,
            reason: c.reason.clone(),
            decided_by: c.decided_by.clone(),
            decided_unix_ns: c.decided_unix_ns,
            created_unix_ns: c.created_unix_ns,
            corridor: c.corridor.clone(),
            pass: c.pass,
            device: c.device.clone(),
            counts: c.counts.clone(),
            summary: c.summary.clone(),
        }
    }
}

/// Contributions in wire form, in the order given.
pub fn contributions(all: &[curator_schema::Contribution]) -> Vec<Contribution> {
    all.iter().map(Contribution::from).collect()
}

/// `GET /api/v1/contributions`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Contributions {
    pub contributions: Vec<Contribution>,
}

/// `GET /api/v1/contributions/{id}`, and the answer to a decision.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContributionAnswer {
    pub contribution: Contribution,
    /// For a journey: its alignment, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub journey: Option<JourneyAlignment>,
}

/// A submitted journey's alignment as the contribution shows it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JourneyAlignment {
    pub id: i64,
    pub aligned: bool,
    #[serde(deserialize_with = "required")]
    pub offset_s: Option<f64>,
    #[serde(deserialize_with = "required")]
    pub offset_source: Option<String>,
    pub findings: Vec<AlignmentFinding>,
}

/// `POST /api/v1/contributions/{id}/accept` and `.../reject`; the body may be empty.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Decision {
    #[serde(default)]
    pub reason: Option<String>,
    /// Paths of the contribution's files to accept it without (`accept` only).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub leave_out: Vec<String>,
}

/// A release as stored.
pub type Release = curator_schema::ReleaseRow;

/// `GET /api/v1/releases`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Releases {
    pub releases: Vec<Release>,
}

/// `GET /api/v1/releases/{name}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReleaseAnswer {
    pub release: Release,
    /// RFC 3339.
    pub created: String,
    pub tool_version: String,
    /// How many contributions it holds.
    pub contributions: usize,
    /// The benchmarks it can be exported as.
    pub benchmarks: Vec<String>,
    /// Its records whose volunteers withdrew their consent since: downloads leave them out.
    pub withdrawn: Vec<String>,
}

/// `POST /api/v1/releases`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NewRelease {
    pub dataset: String,
    pub version: String,
    pub notes: String,
    pub license: Option<String>,
    pub citation: Option<String>,
    /// Finding codes allowed to remain in the release.
    #[serde(default)]
    pub allow_findings: Vec<String>,
}

/// The answer to `POST /api/v1/releases`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CreatedRelease {
    pub release: Release,
    /// Allowed codes that matched no finding (likely typos).
    pub unused_allowances: Vec<String>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_or_renamed_field_is_an_error() {
        let full = r#"{"sha256":"ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad","upload":null,"offset":null}"#;
        let blob: MissingBlob = serde_json::from_str(full).unwrap();
        assert_eq!(blob.upload, None);
        let missing = r#"{"sha256":"ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad","upload":null}"#;
        assert!(serde_json::from_str::<MissingBlob>(missing).is_err());
        let renamed = r#"{"sha256":"ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad","upload":null,"offset_bytes":null}"#;
        assert!(serde_json::from_str::<MissingBlob>(renamed).is_err());
        assert!(serde_json::from_str::<Me>(r#"{"name":"v01"}"#).is_err());
    }

    #[test]
    fn findings_read_back_as_the_kind_they_were() {
        let findings = vec![
            Finding::Short(ShortFinding {
                code: "view-blurred".into(),
                severity: "warning".into(),
                product_id: Some("H0001".into()),
                elevation_cm: Some(40),
                rotation_deg: None,
                path: Some("H0001/40/0.jpg".into()),
                message: "blurred".into(),
            }),
            Finding::Alignment(AlignmentFinding {
                code: "wheel-gap".into(),
                severity: "error".into(),
                message: "a gap".into(),
                first_frame: Some(3),
                last_frame: None,
            }),
            Finding::Notice(Notice {
                code: "not-aligned".into(),
                severity: "warning".into(),
                message: "later".into(),
            }),
        ];
        let text = serde_json::to_string(&findings).unwrap();
        let back: Vec<Finding> = serde_json::from_str(&text).unwrap();
        assert_eq!(back, findings);
        assert_eq!(back[0].path(), Some("H0001/40/0.jpg"));
        assert_eq!(back[2].code(), "not-aligned");
    }

    #[test]
    fn verdicts_are_lower_case_words_and_a_missing_reason_is_none() {
        let text = r#"{"path":"a.jpg","sha256":"ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad","verdict":"accepted"}"#;
        let verdict: FileVerdict = serde_json::from_str(text).unwrap();
        assert_eq!(verdict.verdict, Verdict::Accepted);
        assert_eq!(verdict.reason, None);
        assert_eq!(serde_json::to_string(&verdict).unwrap(), text);
        assert!(serde_json::from_str::<FileVerdict>(&text.replace("accepted", "taken")).is_err());
    }
}
