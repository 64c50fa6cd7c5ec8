//! The release manifest: every record of a release with its labels and blob hashes, frozen.
//!
//! A manifest is stored as a JSON blob in the store, so its SHA-256 is the release's identity.
//! Exports and diffs read only the manifest and the blobs it names, never the live tables, so
//! re-aligning a journey or reviewing again later cannot change what a release holds.

use curator_schema::{Condition, FirstRelease, QueryGroup, Sha256};
use std::collections::BTreeSet;

use serde::{Deserialize, Serialize};

use crate::description::Dataset;

/// Why bytes are not a manifest this curator can read.
#[derive(Debug, thiserror::Error)]
pub enum ManifestError {
    #[error("not a release manifest: {source}")]
    NotAManifest { source: serde_json::Error },
    /// A manifest written by a newer curator, whose fields this one may misread.
    #[error("expected manifest format {MANIFEST_FORMAT}, found {found:?}: use a newer curator")]
    Format { found: String },
}

/// The `format` of manifests this curator writes and reads.
pub const MANIFEST_FORMAT: &str = "curator-release-manifest/1";

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub format: String,
    pub dataset: Dataset,
    pub version: String,
    /// `rsm-1.0.0`.
    pub name: String,
    pub parent: Option<ParentRef>,
    /// RFC 3339 UTC: when the release was created.
    pub created: String,
    pub created_by: String,
    pub tool_version: String,
    pub notes: String,
    pub license: Option<String>,
    pub citation: Option<String>,
    pub validation: ValidationSummary,
    /// The contributions in the release, in id order.
    pub contributions: Vec<ReleasedContribution>,
    /// Accepted contributions that were left out, and why (no recorded consent, or consent
    /// withdrawn).
    pub left_out: Vec<LeftOut>,
    /// The volunteers of this dataset who had withdrawn their consent when the release was
    /// made: none of their records is in it. (Absent from manifests made before withdrawal
    /// existed.)
    #[serde(default)]
    pub withdrawn: Vec<String>,
    pub rsm: Option<RsmRelease>,
    pub short: Option<ShortRelease>,
    /// What release exports strip from each published file (SPEC §8), by blob.
    pub privacy: Vec<PrivacyEntry>,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ParentRef {
    pub name: String,
    pub manifest_sha256: Sha256,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ValidationSummary {
    /// The validation settings that the findings come from.
    pub settings: serde_json::Value,
    /// Error codes the maintainer allowed with `--allow-findings`.
    pub allowed: Vec<String>,
    /// Findings per code.
    pub counts: Vec<CodeCount>,
    pub findings: Vec<ReleasedFinding>,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct CodeCount {
    pub code: String,
    pub severity: String,
    pub count: u64,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ReleasedFinding {
    pub code: String,
    /// `error` or `warning` (`info` for journey notes).
    pub severity: String,
    /// What it is about: a record id, a product id or a journey.
    pub subject: String,
    pub message: String,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ReleasedContribution {
    pub id: i64,
    pub kind: String,
    pub subject: String,
    pub volunteer: Option<String>,
    pub consent: Option<String>,
    /// The SHA-256 of that consent form, when the store holds it.
    #[serde(default)]
    pub consent_sha256: Option<Sha256>,
    pub decided_by: String,
    pub reason: Option<String>,
    /// The files the acceptance left out: none of them is in the release.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub left_out_files: Vec<String>,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct LeftOut {
    pub id: i64,
    pub kind: String,
    pub subject: String,
    pub reason: String,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RemovedField {
    pub field: String,
    /// `gps`, `serial`, `owner` or `other`.
    pub category: String,
    pub location: String,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct PrivacyEntry {
    pub sha256: Sha256,
    pub removed: Vec<RemovedField>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Corridor {
    pub corridor: String,
    pub length_m: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RsmRelease {
    /// Surveyed lengths of the corridors that have one.
    pub corridors: Vec<Corridor>,
    /// In corridor, then pass order.
    pub journeys: Vec<ReleasedJourney>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReleasedJourney {
    /// `C3-P04`.
    pub record_id: String,
    pub contribution_id: i64,
    pub corridor: String,
    pub pass: u32,
    pub device: String,
    pub volunteer: String,
    pub consent: Option<String>,
    pub manifest_sha256: Sha256,
    pub video_sha256: Option<Sha256>,
    pub wheel_sha256: Sha256,
    pub offset_s: f64,
    pub offset_source: String,
    pub drift_ppm: f64,
    pub scale: f64,
    pub frames: Vec<ReleasedFrame>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReleasedFrame {
    pub index: usize,
    pub pts_s: f64,
    /// The 208×117 JPEG rendition.
    pub sha256: Sha256,
    pub position_m: Option<f64>,
    pub uncertainty_m: Option<f64>,
    /// `ok`, or why the frame has no position.
    pub status: String,
}

impl ReleasedJourney {
    /// A frame's record id: `C3-P04/000123`.
    pub fn frame_record_id(&self, frame: &ReleasedFrame) -> String {
        format!("{}/{:06}", self.record_id, frame.index)
    }
}

/// `C3-P04`: a journey's record id.
pub fn journey_record_id(corridor: &str, pass: u32) -> String {
    format!("{corridor}-P{pass:02}")
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShortRelease {
    pub products: Vec<ReleasedProduct>,
    /// In record id order.
    pub views: Vec<ReleasedView>,
    /// In record id order.
    pub queries: Vec<ReleasedQuery>,
    /// Hamming distance of difference hashes within which two pictures count as the same.
    pub dhash_threshold: u32,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ReleasedProduct {
    pub product_id: String,
    pub name: String,
    /// `SHORT-30` or `SHORT-100`.
    pub first_release: FirstRelease,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ReleasedView {
    /// `prd001_e1_r00`.
    pub record_id: String,
    pub contribution_id: i64,
    pub product_id: String,
    pub elevation_cm: u16,
    pub rotation_deg: u16,
    pub sha256: Sha256,
    pub media_type: String,
    pub width: Option<u32>,
    pub height: Option<u32>,
    pub mask_sha256: Option<Sha256>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReleasedQuery {
    /// The file's path under the queries folder: `v01/sighted/prd001/IMG_0001.jpg`.
    pub record_id: String,
    pub contribution_id: i64,
    pub product_id: String,
    /// `ST-SG`, `VF-SG`, `ST-BF` or `VF-BF`.
    pub group: QueryGroup,
    pub volunteer: String,
    /// The consent form version the volunteer gave their consent under.
    #[serde(default)]
    pub consent: Option<String>,
    pub condition: Condition,
    pub device_make: Option<String>,
    pub device_model: Option<String>,
    pub sha256: Sha256,
    pub media_type: String,
    pub width: Option<u32>,
    pub height: Option<u32>,
    /// For a video: its frames, the VF queries.
    pub frames: Vec<ReleasedVideoFrame>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReleasedVideoFrame {
    pub index: usize,
    pub pts_s: f64,
    pub sha256: Sha256,
}

impl ReleasedQuery {
    pub fn is_video(&self) -> bool {
        self.group.is_video()
    }

    /// A video frame's record id: `v01/sighted/prd001/VID_1.mp4#000012`.
    pub fn frame_record_id(&self, frame: &ReleasedVideoFrame) -> String {
        format!("{}#{:06}", self.record_id, frame.index)
    }
}

impl Manifest {
    /// The record ids (journeys and query files; their frames go with them) of the given
    /// volunteers, in manifest order.
    pub fn records_of(&self, volunteers: &BTreeSet<String>) -> Vec<String> {
        let mut ids = Vec::new();
        for journey in self.rsm.iter().flat_map(|r| &r.journeys) {
            if volunteers.contains(&journey.volunteer) {
                ids.push(journey.record_id.clone());
            }
        }
        for query in self.short.iter().flat_map(|s| &s.queries) {
            if volunteers.contains(&query.volunteer) {
                ids.push(query.record_id.clone());
            }
        }
        ids
    }

    /// The manifest without the records of the given volunteers (and without their
    /// contributions), for exporting a release after they withdrew their consent; with the
    /// record ids left out.
    pub fn without_volunteers(&self, volunteers: &BTreeSet<String>) -> (Manifest, Vec<String>) {
        let left_out = self.records_of(volunteers);
        if left_out.is_empty() {
            return (self.clone(), left_out);
        }
        let mut kept = self.clone();
        if let Some(rsm) = &mut kept.rsm {
            rsm.journeys.retain(|j| !volunteers.contains(&j.volunteer));
        }
        if let Some(short) = &mut kept.short {
            short.queries.retain(|q| !volunteers.contains(&q.volunteer));
        }
        kept.contributions
            .retain(|c| c.volunteer.as_ref().is_none_or(|v| !volunteers.contains(v)));
        (kept, left_out)
    }

    /// The manifest as stored: compact JSON and a newline. Field and record order are fixed, so
    /// the same release gives the same bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut bytes = serde_json::to_vec(self).expect("a manifest always serialises");
        bytes.push(b'\n');
        bytes
    }

    /// Reads a stored manifest.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, ManifestError> {
        let manifest: Self = serde_json::from_slice(bytes)
            .map_err(|source| ManifestError::NotAManifest { source })?;
        if manifest.format != MANIFEST_FORMAT {
            return Err(ManifestError::Format {
                found: manifest.format,
            });
        }
        Ok(manifest)
    }

    /// Records in the release: frames (RSM); views and query files with video frames (SHORT).
    pub fn record_count(&self) -> u64 {
        let rsm = self.rsm.as_ref().map_or(0, |r| {
            r.journeys.iter().map(|j| j.frames.len() as u64).sum()
        });
        let short = self.short.as_ref().map_or(0, |s| {
            s.views.len() as u64
                + s.queries
                    .iter()
                    .map(|q| {
                        if q.is_video() {
                            q.frames.len() as u64
                        } else {
                            1
                        }
                    })
                    .sum::<u64>()
        });
        rsm + short
    }
}

/// Parses `X.Y.Z` (digits only, no leading zeros but `0`).
pub fn parse_version(text: &str) -> Option<(u64, u64, u64)> {
    let mut parts = text.split('.');
    let mut next = || {
        let part = parts.next()?;
        if part.is_empty()
            || !part.bytes().all(|b| b.is_ascii_digit())
            || (part.len() > 1 && part.starts_with('0'))
        {
            return None;
        }
        part.parse::<u64>().ok()
    };
    let version = (next()?, next()?, next()?);
    parts.next().is_none().then_some(version)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn versions_are_three_plain_numbers() {
        assert_eq!(parse_version("1.2.3"), Some((1, 2, 3)));
        assert_eq!(parse_version("0.10.0"), Some((0, 10, 0)));
        for bad in [
            "1.2",
            "1.2.3.4",
            "01.2.3",
            "1.2.x",
            "",
            "1..3",
            "v1.2.3",
            "1.2.3-rc1",
        ] {
            assert_eq!(parse_version(bad), None, "{bad}");
        }
    }

    #[test]
    fn record_ids() {
        assert_eq!(journey_record_id("C3", 4), "C3-P04");
        assert_eq!(journey_record_id("C10", 12), "C10-P12");
    }
}
