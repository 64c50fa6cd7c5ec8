//! Scoring with pinned metrics (SPEC §6), and the reference baselines.
//!
//! - [`export_dir`]: an export folder read back (`benchmark.json` and the split tables).
//! - [`predictions`]: predictions files, read strictly.
//! - [`rsm`]: localisation errors, the error CDF, AUC and bootstrap bands.
//! - [`short`]: per-product AP (VOC 2010+ or VOC 2007), mAP, top-1, one-against-all and
//!   per-video majority-vote accuracy.
//! - [`run`]: scoring an export against predictions, per fold, per corridor or group, and
//!   pooled; running a baseline over an export.
//! - [`picture`]: the error CDF with its band, and precision/recall curves, as SVG.
//! - [`appearance`]: the appearance baselines; [`random`]: the published sanity check.

use std::path::PathBuf;

pub mod appearance;
pub mod export_dir;
pub mod picture;
pub mod predictions;
pub mod random;
pub mod rsm;
pub mod run;
pub mod short;
pub mod types;

pub use types::*;

/// Why scoring could not be done.
#[derive(Debug, thiserror::Error)]
pub enum EvaluateError {
    #[error("{}{}: {message}", path.display(), line.map_or_else(String::new, |l| format!(":{l}")))]
    File {
        path: PathBuf,
        line: Option<u64>,
        message: String,
    },
    #[error("predictions line {line}: {message}")]
    Prediction { line: u64, message: String },
    #[error("{} picture(s) could not be read:\n  {}", .0.len(), .0.join("\n  "))]
    Pictures(Vec<String>),
}
