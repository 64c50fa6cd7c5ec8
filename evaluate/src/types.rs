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
    /// The method's confidence in its estimate, higher is surer (risk–coverage only).
    pub confidence: Option<f64>,
    /// The method abstained: the query has no estimate in every figure.
    pub abstained: bool,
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
    /// The average over runs of each run's P(|ε| ≤ x), as `[x_m, average]`: the form of the
    /// source's Table 9 (an average over Monte-Carlo runs, with min and max).
    pub cdf_average: Vec<[f64; 2]>,
    /// The average over runs of each run's mean |ε| (over the runs that have one).
    pub mean_abs_error_average_m: Option<f64>,
    /// The spread of the mean |ε| over runs: the population standard deviation (dividing by
    /// the number of runs that have a mean) of each run's mean. This is the reading of Table
    /// 8's σε that fits it (the spread of the mean over permuted runs), unlike
    /// [`RsmScores::std_abs_error_m`], the spread of the queries' errors.
    pub mean_abs_error_std_m: Option<f64>,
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
    /// Risk (mean |ε| of the accepted queries) against coverage, when the predictions carry a
    /// confidence or an abstention; `None` otherwise. The figures above count an abstention as
    /// a failure.
    pub risk_coverage: Option<RiskCoverage>,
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
    /// The method's confidence in its answer, higher is surer (risk–coverage only).
    pub confidence: Option<f64>,
    /// The method abstained: the query counts as unscored (−∞ for every product, wrong at
    /// top-1) in every figure, whatever scores it was given.
    pub abstained: bool,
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

/// The AP figures under one rule.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ApFigures {
    pub rule: ApRule,
    /// Mean AP over the products that have a positive query; `None` when none has.
    pub map: Option<f64>,
    pub map_min: Option<f64>,
    pub map_max: Option<f64>,
    /// AP per product of the catalogue given; `None` for a product with no positive query.
    pub ap: BTreeMap<String, Option<f64>>,
}

/// The SHORT figures of SPEC §6 over a set of queries.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShortScores {
    pub queries: usize,
    /// The rule of `map`, `map_min`, `map_max` and `ap` (`--ap`); both rules are always in
    /// `voc2010` and `voc07` as well.
    pub ap_rule: ApRule,
    /// Mean AP over the products that have a positive query; `None` when none has.
    pub map: Option<f64>,
    pub map_min: Option<f64>,
    pub map_max: Option<f64>,
    /// AP per product of the catalogue given; `None` for a product with no positive query.
    pub ap: BTreeMap<String, Option<f64>>,
    /// The AP figures by the VOC 2010+ rule (every recall point).
    pub voc2010: ApFigures,
    /// The AP figures by the VOC 2007 rule (11 points).
    pub voc07: ApFigures,
    /// Top-1 over queries: the best-scored product (ties to the lowest id) is the truth; a
    /// query with no score at all is wrong.
    pub top1_accuracy: Option<f64>,
    /// Per product, one against all, balanced ((TPR + TNR) / 2) over top-1 decisions, as the
    /// published accuracies are; `None` for a product with no positive query.
    pub one_vs_all_accuracy: BTreeMap<String, Option<f64>>,
    pub one_vs_all_min: Option<f64>,
    pub one_vs_all_max: Option<f64>,
    pub one_vs_all_mean: Option<f64>,
    /// Per product, top-1 recall: the share of its queries whose top-1 answer is it (the TPR
    /// of the one-against-all decision); `None` for a product with no positive query. Their
    /// mean is the balanced accuracy of the top-1 answers over the products with a query.
    pub top1_recall: BTreeMap<String, Option<f64>>,
    pub top1_recall_min: Option<f64>,
    pub top1_recall_max: Option<f64>,
    pub top1_recall_mean: Option<f64>,
    /// Majority vote of the frames of each video (ties to the lowest product id), over
    /// videos; `None` when no query is a video frame.
    pub video_vote_accuracy: Option<f64>,
    pub videos: usize,
    /// Top-1 accuracy (and error rate) against coverage, when the predictions carry a
    /// confidence or an abstention; `None` otherwise. The figures above count an abstention as
    /// a failure (the query unscored).
    pub risk_coverage: Option<RiskCoverage>,
    /// The curves of every product with a positive query (their AP by `ap_rule`), for
    /// pictures.
    #[serde(skip)]
    pub curves: Vec<PrCurve>,
}

/// One point of a risk–coverage curve: the queries accepted down to one confidence.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RiskPoint {
    /// Accepted queries ÷ all queries.
    pub coverage: f64,
    pub accepted: usize,
    /// The lowest confidence accepted; `None` for the answered queries given no confidence.
    pub confidence: Option<f64>,
    /// RSM: mean |ε| of the accepted queries, metres. SHORT: their top-1 error rate.
    pub risk: f64,
    /// SHORT: top-1 accuracy of the accepted queries (right ÷ accepted, 1 − risk); `None`
    /// for RSM.
    pub accuracy: Option<f64>,
}

/// Selective prediction: how the figure of the accepted queries changes as fewer, surer, queries
/// are accepted ([`crate::selective`] fixes the order and the ties).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RiskCoverage {
    /// What `risk` measures, in words.
    pub risk: &'static str,
    pub queries: usize,
    /// Queries the method abstained on: never accepted.
    pub abstained: usize,
    /// Queries without an estimate (RSM) or any score (SHORT) that did not abstain: never
    /// accepted either.
    pub without_prediction: usize,
    /// Answered queries without a confidence: accepted last, together.
    pub without_confidence: usize,
    /// The coverage when every answered query is accepted.
    pub max_coverage: f64,
    /// After each distinct confidence, highest first.
    pub points: Vec<RiskPoint>,
    /// Σ_k (c_k − c_{k−1}) · r_k over the points, c_0 = 0; `None` with no answered query.
    pub aurc: Option<f64>,
    /// The first point whose coverage is at least 90 % (80 %); `None` if none reaches it.
    pub at_90: Option<RiskPoint>,
    pub at_80: Option<RiskPoint>,
}
