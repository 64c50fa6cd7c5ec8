//! Scoring with pinned metrics (SPEC §6), and the reference baselines.
//!
//! - [`export_dir`]: an export folder read back (`benchmark.json` and the split tables).
//! - [`predictions`]: predictions files, read strictly.
//! - [`rsm`]: localisation errors, the error CDF, AUC and bootstrap bands.
//! - [`rsm`]'s bootstrap also gives the average of each CDF point and the spread of the mean
//!   error over runs.
//! - [`short`]: per-product AP (VOC 2010+ and VOC 2007, both), mAP, top-1, balanced
//!   one-against-all accuracy, top-1 recall and per-video majority-vote accuracy.
//! - [`vote`]: sequential-frame voting (`short30-vf-vote`, Table 5): per product and N, the
//!   accuracy over videos and the std across them.
//! - [`path_id`]: path identification (`rsm-path-id`): the correct-corridor rate.
//! - [`selective`]: risk–coverage, for predictions with a confidence or abstentions.
//! - [`run`]: scoring an export against predictions, per fold, per corridor or group, per
//!   query device, and pooled; running a baseline over an export.
//! - [`picture`]: the error CDF with its band, and precision/recall curves, as SVG.
//! - [`appearance`]: the appearance baselines; [`random`]: the published sanity check.

use std::path::PathBuf;

pub mod appearance;
pub mod export_dir;
pub mod path_id;
pub mod picture;
pub mod predictions;
pub mod random;
pub mod rsm;
pub mod run;
pub mod selective;
pub mod short;
pub mod types;
pub mod vote;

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
