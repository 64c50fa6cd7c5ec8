//! What scoring needs, whatever it was read from: per fold, the queries with their ground
//! truth, and what the methods' predictions say about them.

use std::collections::BTreeMap;

use serde::Serialize;

/// One RSM query frame and what a method estimated for it.
#[derive(Debug, Clone, PartialEq)]
pub struct RsmQuery {
    pub record_id: String,
    pub corridor: String,
    /// Ground truth, metres along the corridor.
    pub truth_m: f64,
    /// The method's estimate; `None` is a failure (|ε| = ∞ in the CDF, 0 in the AUC).
    pub estimate_m: Option<f64>,
    /// L of the AUC: the corridor's surveyed length, or the largest ground-truth position of
    /// its frames in the release.
    pub corridor_length_m: f64,
}

/// Bootstrap settings: `runs` resamples of `size` queries drawn with replacement, seeded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Bootstrap {
    pub runs: usize,
    pub size: usize,
    pub seed: u64,
}

impl Default for Bootstrap {
    /// SPEC §6: 1,000 runs of 10,000 queries, fixed seed.
    fn default() -> Self {
        Self {
            runs: 1000,
            size: 10_000,
            seed: 0x5eed,
        }
    }
}

/// The x grid of the RSM error CDF, metres: 0.25, 0.50, …, 2.50.
pub fn cdf_grid() -> Vec<f64> {
    (1..=10).map(|k| f64::from(k) * 0.25).collect()
}

/// Min and max of a figure over the bootstrap runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Band {
    pub min: f64,
    pub max: f64,
}

/// Bootstrap bands of every RSM figure. Figures over queries with an estimate (mean, std,
/// median, max) are `None` in a run whose sample holds no estimate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RsmBands {
    pub runs: usize,
    pub size: usize,
    pub seed: u64,
    pub mean_abs_error_m: Option<Band>,
    pub std_abs_error_m: Option<Band>,
    pub median_abs_error_m: Option<Band>,
    pub max_abs_error_m: Option<Band>,
    /// One band per x of [`cdf_grid`], as `[x_m, min, max]`.
    pub cdf: Vec<[f64; 3]>,
    pub auc: Band,
}

/// The RSM figures of SPEC §6 over a set of queries.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RsmScores {
    pub queries: usize,
    pub failures: usize,
    /// Over the queries with an estimate; `None` when there is none.
    pub mean_abs_error_m: Option<f64>,
    /// Population form (divides by n).
    pub std_abs_error_m: Option<f64>,
    /// Mean of the two middle values for an even count.
    pub median_abs_error_m: Option<f64>,
    pub max_abs_error_m: Option<f64>,
    /// `[x_m, P(|ε| ≤ x)]` over all queries, failures counted as |ε| = ∞.
    pub cdf: Vec<[f64; 2]>,
    /// Mean over all queries of max(0, 1 − |ε|/L); a failure scores 0.
    pub auc: f64,
    /// `None` when there are no queries or the bootstrap was switched off (runs = 0).
    pub bootstrap: Option<RsmBands>,
}

/// One SHORT query and the scores a method gave it.
#[derive(Debug, Clone, PartialEq)]
pub struct ShortQuery {
    pub record_id: String,
    /// Ground truth.
    pub product_id: String,
    /// For a video frame: the video's record id (frames of one video vote together).
    pub video: Option<String>,
    /// The method's score per product; a product missing here scores −∞ for this query.
    pub scores: BTreeMap<String, f64>,
}

/// Which AP rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ApRule {
    /// VOC 2010 and later: area under the interpolated precision/recall curve, every recall
    /// point (SPEC §6). The default.
    #[default]
    Voc2010,
    /// VOC 2007: the 11-point interpolated average (recall 0, 0.1, …, 1).
    Voc07,
}

/// A precision/recall curve: `(recall, precision)` after each distinct score threshold.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PrCurve {
    pub product_id: String,
    pub ap: f64,
    pub points: Vec<[f64; 2]>,
}

/// The SHORT figures of SPEC §6 over a set of queries.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShortScores {
    pub queries: usize,
    pub ap_rule: ApRule,
    /// Mean AP over the products that have a positive query; `None` when none has.
    pub map: Option<f64>,
    pub map_min: Option<f64>,
    pub map_max: Option<f64>,
    /// AP per product of the catalogue given; `None` for a product with no positive query.
    pub ap: BTreeMap<String, Option<f64>>,
    /// Top-1 over queries: the best-scored product (ties to the lowest id) is the truth; a
    /// query with no score at all is wrong.
    pub top1_accuracy: Option<f64>,
    /// Per product, one against all, balanced ((TPR + TNR) / 2) over top-1 decisions, as the
    /// published accuracies are; `None` for a product with no positive query.
    pub one_vs_all_accuracy: BTreeMap<String, Option<f64>>,
    pub one_vs_all_min: Option<f64>,
    pub one_vs_all_max: Option<f64>,
    pub one_vs_all_mean: Option<f64>,
    /// Majority vote of the frames of each video (ties to the lowest product id), over
    /// videos; `None` when no query is a video frame.
    pub video_vote_accuracy: Option<f64>,
    pub videos: usize,
    /// The curves of every product with a positive query, for pictures.
    #[serde(skip)]
    pub curves: Vec<PrCurve>,
}
