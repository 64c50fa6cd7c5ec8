//! The service's answers as `curator submit` reads them: which contents it lacks, and the
//! verdicts and findings of a contribution.

use curator_schema::Sha256;
use serde::Deserialize;

#[derive(Debug, Deserialize)]
pub(super) struct MissingAnswer {
    pub(super) missing: Vec<MissingBlob>,
}

#[derive(Debug, Deserialize)]
pub(super) struct MissingBlob {
    pub(super) sha256: Sha256,
    pub(super) upload: Option<String>,
}

/// The fields of the service's answer that the text output shows.
#[derive(Debug, Default, Deserialize)]
#[serde(default)]
pub(super) struct ContributionAnswer {
    pub(super) contribution: Option<Contribution>,
    pub(super) files: Vec<FileVerdict>,
    pub(super) accepted: u64,
    pub(super) duplicates: u64,
    pub(super) rejected: u64,
    pub(super) findings: Vec<Finding>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(default)]
pub(super) struct Contribution {
    pub(super) id: i64,
    pub(super) state: String,
}

#[derive(Debug, Default, Deserialize)]
#[serde(default)]
pub(super) struct FileVerdict {
    pub(super) path: String,
    pub(super) verdict: String,
    pub(super) reason: Option<String>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(default)]
pub(super) struct Finding {
    pub(super) code: String,
    pub(super) severity: String,
    pub(super) message: String,
    /// The submitted file it is about, when it is about one.
    pub(super) path: Option<String>,
}
