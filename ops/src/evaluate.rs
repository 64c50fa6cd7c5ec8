//! Scoring a method's predictions against an export folder's ground truth with the pinned
//! metrics of SPEC §6 (`curator evaluate`), and the pictures of the pooled scores.

use std::path::{Path, PathBuf};

use curator_evaluate::export_dir::load_export;
use curator_evaluate::picture::{cdf_svg, pr_svg};
use curator_evaluate::predictions::read_predictions;

pub use curator_evaluate::run::{Evaluation, Options, Scores};
pub use curator_evaluate::{ApRule, Bootstrap, RiskCoverage, RiskPoint, RsmScores, ShortScores};

/// Why predictions could not be scored.
#[derive(Debug, thiserror::Error)]
pub enum ScoringError {
    /// The export folder or the predictions file cannot be read.
    #[error(transparent)]
    Read(#[from] curator_evaluate::EvaluateError),
    #[error("scoring {}", predictions.display())]
    Score {
        predictions: PathBuf,
        source: curator_evaluate::EvaluateError,
    },
}

/// Score the predictions file against the export folder.
#[derive(Debug, Clone)]
pub struct ScoringRequest<'a> {
    pub export: &'a Path,
    pub predictions: &'a Path,
    pub options: Options,
}

/// Scores the predictions: per fold, per corridor or group, per query device, and pooled.
pub fn evaluate(request: &ScoringRequest<'_>) -> Result<Evaluation, ScoringError> {
    let set = load_export(request.export)?;
    let predictions = read_predictions(request.predictions, set.dataset)?;
    curator_evaluate::run::evaluate(&set, &predictions, request.options).map_err(|source| {
        ScoringError::Score {
            predictions: request.predictions.to_path_buf(),
            source,
        }
    })
}

/// A picture of the pooled scores.
#[derive(Debug, Clone, PartialEq)]
pub struct Picture {
    /// The file name it is written under: `cdf.svg` (RSM) or `pr.svg` (SHORT).
    pub file_name: &'static str,
    /// What it shows, in words.
    pub what: &'static str,
    pub svg: String,
}

/// The pooled picture: the error CDF with its bootstrap band (RSM, up to 2.5 m) or the
/// precision/recall curves of the best and worst three products (SHORT).
pub fn pooled_picture(evaluation: &Evaluation) -> Picture {
    let title = format!("{} on {}", evaluation.benchmark, evaluation.release);
    match &evaluation.pooled {
        Scores::Rsm(scores) => Picture {
            file_name: "cdf.svg",
            what: "error CDF",
            svg: cdf_svg(
                &format!("{title}: error CDF, pooled"),
                &evaluation.abs_errors,
                scores,
                2.5,
            ),
        },
        Scores::Short(scores) => Picture {
            file_name: "pr.svg",
            what: "precision/recall curves",
            svg: pr_svg(&format!("{title}: precision/recall, pooled"), scores, 3),
        },
    }
}
