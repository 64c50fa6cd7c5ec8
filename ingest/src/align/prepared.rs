//! A journey made ready to align, from the store or from a folder, and an alignment turned
//! into its stored form. Shared by `curator align` and the service, which aligns a journey as
//! soon as it is submitted.

use std::path::PathBuf;

use curator_schema::{Store, StoredAlignment, StoredFinding, StoredJourney, StoredPosition};
use serde::Serialize;

use super::{AlignError, AlignInput, AlignOptions, Alignment, JourneyFinding, Severity, SyncEvent};
use crate::journey::{self, JourneyError, JourneyFolder};
use crate::wheel::{self, WheelLog, WheelLogError};

/// Everything needed to align one journey.
#[derive(Debug, Clone)]
pub struct Prepared {
    pub journey_id: Option<i64>,
    pub corridor: String,
    pub device: String,
    pub video_start_unix_s: f64,
    pub start_uncertainty_s: f64,
    pub start_rule: String,
    pub frames_pts_s: Vec<f64>,
    pub motion_energy: Option<Vec<f64>>,
    pub wheel: WheelLog,
    pub sync: Vec<SyncEvent>,
    pub clock_offset_s: Option<f64>,
    /// Notes about how the start was chosen, reported as `start-rule-assumed` warnings.
    pub notes: Vec<String>,
}

/// A stored journey that cannot be made ready to align.
#[derive(Debug, thiserror::Error)]
pub enum PrepareError {
    #[error("reading the stored wheel log {path}: {source}")]
    ReadWheel {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Wheel(#[from] WheelLogError),
    #[error("reading the stored sync events: {0}")]
    Sync(#[from] serde_json::Error),
}

/// Nominal frame rates by device name, for the frame-rate check. The Nexus 4 records at a
/// variable 24–30 fps, so its nominal rate sits in the middle of that range.
pub fn device_fps(device: &str) -> Option<f64> {
    match device.to_ascii_lowercase().as_str() {
        "glass" => Some(30.0),
        "nexus4" => Some(27.0),
        _ => None,
    }
}

/// The stored wheel log, parsed again from its blob: the blob is the record, the sample rows
/// are its queryable copy.
pub fn wheel_from_store(store: &Store, journey: &StoredJourney) -> Result<WheelLog, PrepareError> {
    let path = store.blobs().path_for(&journey.wheel_sha256);
    let bytes = std::fs::read(&path).map_err(|source| PrepareError::ReadWheel {
        path: path.clone(),
        source,
    })?;
    Ok(wheel::parse_wheel_log(&path, &bytes)?)
}

impl Prepared {
    /// A stored journey, with the motion energy recorded at ingest.
    pub fn from_store(store: &Store, journey: StoredJourney) -> Result<Self, PrepareError> {
        let sync = journey::sync_events_from_json(&journey.fields.sync_events)?;
        let wheel = wheel_from_store(store, &journey)?;
        Ok(Self {
            journey_id: Some(journey.journey_id),
            corridor: journey.fields.corridor.clone(),
            device: journey.fields.device.clone(),
            video_start_unix_s: journey.fields.video_start_unix_ns as f64 / 1e9,
            start_uncertainty_s: journey.fields.start_uncertainty_s,
            start_rule: journey.fields.start_rule.clone(),
            frames_pts_s: journey.frames.iter().map(|f| f.pts_s).collect(),
            motion_energy: journey.frames.iter().map(|f| f.motion_energy).collect(),
            wheel,
            sync,
            clock_offset_s: journey.fields.clock_offset_s,
            notes: Vec::new(),
        })
    }

    /// A folder, decoding its frames for their motion energy only when `need_motion`.
    pub fn from_folder(folder: JourneyFolder, need_motion: bool) -> Result<Self, JourneyError> {
        let motion_energy = if need_motion {
            let scratch = tempfile::tempdir()?;
            let frames = journey::decode_frames(&folder, scratch.path())?;
            Some(frames.iter().map(|f| f.motion_energy).collect())
        } else {
            None
        };
        Ok(Self {
            journey_id: None,
            corridor: folder.manifest.corridor.clone(),
            device: folder.manifest.device.clone(),
            video_start_unix_s: folder.video_start_unix_s,
            start_uncertainty_s: folder.start_uncertainty_s,
            start_rule: folder.start_rule.clone(),
            frames_pts_s: folder.frames_pts_s.clone(),
            motion_energy,
            wheel: folder.wheel.clone(),
            sync: folder.sync.clone(),
            clock_offset_s: folder.manifest.clock_offset_s,
            notes: folder.start_notes.clone(),
        })
    }

    /// Aligns the journey (SPEC §5); the start notes become `start-rule-assumed` warnings.
    pub fn align(
        &self,
        corridor_length_m: Option<f64>,
        options: &AlignOptions,
    ) -> Result<Alignment, AlignError> {
        let input = AlignInput {
            video_start_unix_s: self.video_start_unix_s,
            video_start_uncertainty_s: self.start_uncertainty_s,
            frames_pts_s: &self.frames_pts_s,
            motion_energy: self.motion_energy.as_deref(),
            wheel: &self.wheel,
            sync: &self.sync,
            clock_offset_s: self.clock_offset_s,
            corridor_length_m,
            device_fps: device_fps(&self.device),
        };
        let mut alignment = super::align(&input, options)?;
        for note in &self.notes {
            alignment.findings.push(JourneyFinding {
                code: "start-rule-assumed",
                severity: Severity::Warning,
                message: note.clone(),
                first_frame: None,
                last_frame: None,
            });
        }
        Ok(alignment)
    }
}

/// The name a value serialises to (`"estimated"`, `"before-log"`, `"warning"`): the report's
/// words, taken from the one place that defines them.
pub fn serde_name<T: Serialize>(value: &T) -> String {
    serde_json::to_value(value)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

/// An alignment as the store keeps it.
pub fn to_stored(alignment: &Alignment) -> StoredAlignment {
    StoredAlignment {
        offset_s: alignment.offset_s,
        offset_source: serde_name(&alignment.offset_source),
        drift_ppm: alignment.drift_ppm,
        confidence: alignment.confidence,
        scale: alignment.scale,
        residuals_s: alignment.residuals_s.clone(),
        frames: alignment
            .frames
            .iter()
            .map(|f| {
                (
                    StoredPosition {
                        index: f.index,
                        t_wheel_unix_s: f.t_wheel_unix_s,
                        position_m: f.position_m,
                        uncertainty_m: f.uncertainty_m,
                    },
                    serde_name(&f.status),
                )
            })
            .collect(),
        findings: alignment
            .findings
            .iter()
            .map(|f| StoredFinding {
                code: f.code.to_string(),
                severity: serde_name(&f.severity),
                message: f.message.clone(),
                first_frame: f.first_frame,
                last_frame: f.last_frame,
            })
            .collect(),
    }
}

/// The wheel log as the alignment plot draws it: (wheel-clock seconds, metres).
pub fn plot_wheel(wheel: &WheelLog) -> Vec<(f64, f64)> {
    wheel
        .samples
        .iter()
        .map(|s| (s.t_unix_ns as f64 / 1e9, s.distance_m))
        .collect()
}
