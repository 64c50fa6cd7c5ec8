//! Golden tests of the pinned metrics: fixed pseudo-random predictions are scored here and by an
//! independent implementation in Python (`tests/golden/golden.py`, numpy and scikit-learn),
//! and every figure must agree to 1e-9: the RSM figures, bands, bootstrap averages and std of
//! the mean; both AP rules, top-1, balanced one-against-all, top-1 recall and video votes;
//! risk–coverage with abstentions, ties and missing confidences; sequential-frame voting per
//! product and N (accuracy over videos and the std across them, single-frame accuracy) and the
//! path-identification rates (correct corridor, per corridor, confusion). The same queries also go
//! through `evaluate` as an export and a predictions file, whose pooled and per-device results
//! must agree with the reference's figures of all queries and of each device's.
//!
//! Without python3, numpy or scikit-learn the test is skipped with a message, except under CI
//! (the `CI` variable set), where it fails: `python3 -m pip install numpy scikit-learn`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;

use curator_evaluate::export_dir::{ExportSet, Fold, Row};
use curator_evaluate::path_id::{PathIdScores, PathQuery, score_path_id};
use curator_evaluate::predictions::{
    Estimate, Predictions, ProductScore, RsmPrediction, ShortPrediction,
};
use curator_evaluate::rsm::{SplitMix64, score_rsm};
use curator_evaluate::run::{Evaluation, Options, Scores, evaluate};
use curator_evaluate::selective::{rsm_risk_coverage, short_risk_coverage};
use curator_evaluate::short::score_short;
use curator_evaluate::vote::{VOTE_FRAMES, VoteFrame, VoteScores, score_votes};
use curator_evaluate::{
    ApFigures, ApRule, Bootstrap, RiskCoverage, RsmQuery, RsmScores, ShortQuery, ShortScores,
};
use curator_schema::Dataset;
use serde_json::{Value, json};

const TOLERANCE: f64 = 1e-9;

/// Whether the reference can run; panics under CI when it cannot.
fn python_ready() -> bool {
    let probe = Command::new("python3")
        .args(["-c", "import numpy, sklearn"])
        .output();
    let problem = match probe {
        Ok(output) if output.status.success() => return true,
        // The last line of a traceback says which module is missing.
        Ok(output) => String::from_utf8_lossy(&output.stderr)
            .lines()
            .last()
            .unwrap_or("python3 failed")
            .to_owned(),
        Err(error) => format!("cannot run python3: {error}"),
    };
    if std::env::var_os("CI").is_some() {
        panic!(
            "the golden test needs python3 with numpy and scikit-learn under CI ({problem}); \
             install them with `python3 -m pip install numpy scikit-learn`"
        );
    }
    eprintln!(
        "skipping the golden test: python3 with numpy and scikit-learn is needed ({problem})"
    );
    false
}

/// A small deterministic source of test data (not the bootstrap's draws).
struct Data(SplitMix64);

impl Data {
    fn new(seed: u64) -> Self {
        Self(SplitMix64::new(seed))
    }

    fn below(&mut self, bound: u64) -> u64 {
        self.0.below(bound)
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.0.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    fn chance(&mut self, probability: f64) -> bool {
        self.unit() < probability
    }
}

struct RsmSpec {
    queries: usize,
    failure_rate: f64,
    bootstrap: Bootstrap,
}

/// How often the method abstains or gives no confidence. These draws come from a generator of
/// their own, so that the queries, scores and estimates are those of the scenarios without them.
#[derive(Clone, Copy)]
struct SelectionSpec {
    abstain: f64,
    no_confidence: f64,
}

/// Turns some queries into abstentions (their estimate or scores dropped, as `evaluate` does)
/// and gives the others a confidence with one decimal (many ties), higher where the method did
/// better, or none.
fn rsm_selection(data: &mut Data, spec: SelectionSpec, queries: &mut [RsmQuery]) {
    for query in queries {
        if data.chance(spec.abstain) {
            query.abstained = true;
            query.estimate_m = None;
        }
        if !data.chance(spec.no_confidence) {
            let error = query
                .estimate_m
                .map_or(10.0, |estimate| (estimate - query.truth_m).abs());
            let raw = 1.0 / (1.0 + error) + (data.unit() - 0.5) * 0.4;
            query.confidence = Some((raw * 10.0).round() / 10.0);
        }
    }
}

fn short_selection(data: &mut Data, spec: SelectionSpec, queries: &mut [ShortQuery]) {
    for query in queries {
        if data.chance(spec.abstain) {
            query.abstained = true;
            query.scores.clear();
        }
        if !data.chance(spec.no_confidence) {
            let best = query
                .scores
                .values()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max);
            let raw = best.max(-1.0) + (data.unit() - 0.5) * 0.3;
            query.confidence = Some((raw * 10.0).round() / 10.0);
        }
    }
}

fn rsm_queries(data: &mut Data, spec: &RsmSpec) -> Vec<RsmQuery> {
    // Two surveyed corridors and one whose L is the largest ground truth of its frames.
    let corridors = [("C1", 57.9), ("C2", 31.0), ("C6", 55.4)];
    (0..spec.queries)
        .map(|i| {
            let (corridor, length_m) = corridors[i % corridors.len()];
            // Half the positions and errors are multiples of 1/8 m and 1/4 m, so that some
            // errors fall exactly on the CDF's grid; the rest are arbitrary.
            let truth_m = if data.chance(0.5) {
                data.below((length_m * 8.0) as u64) as f64 / 8.0
            } else {
                data.unit() * length_m
            };
            let error_m = match data.below(10) {
                0..=3 => (data.below(25) as f64 - 12.0) * 0.25,
                4..=7 => (data.unit() - 0.5) * 6.0,
                8 => (data.unit() - 0.5) * 2.0 * length_m,
                // Beyond the corridor's length: the AUC must clamp the query at 0.
                _ => length_m * (1.0 + data.unit()),
            };
            let estimate_m = (!data.chance(spec.failure_rate)).then_some(truth_m + error_m);
            RsmQuery {
                record_id: format!("{corridor}/f{i:05}"),
                corridor: corridor.to_owned(),
                truth_m,
                estimate_m,
                corridor_length_m: length_m,
                confidence: None,
                abstained: false,
            }
        })
        .collect()
}

struct ShortSpec {
    queries: usize,
    catalogue: usize,
    /// The ground truths are drawn from the first `truths` products of the catalogue; the
    /// others have no positive query.
    truths: usize,
    /// Probability that a query has no score for a given product.
    missing: f64,
    /// Probability that a query has no score at all.
    unscored: f64,
    /// Whether some queries are frames of videos (of 1 to 6 frames) rather than stills.
    videos: bool,
}

fn product(n: usize) -> String {
    format!("prd{n:03}")
}

fn short_queries(data: &mut Data, spec: &ShortSpec) -> (Vec<ShortQuery>, Vec<String>) {
    let catalogue: Vec<String> = (1..=spec.catalogue).map(product).collect();
    // A product outside the catalogue that the method also scores: it competes for top-1.
    let scored: Vec<String> = catalogue
        .iter()
        .cloned()
        .chain([product(99)])
        // The last product of the catalogue is scored by nobody.
        .filter(|id| *id != product(spec.catalogue) || spec.catalogue == 1)
        .collect();
    let mut queries = Vec::with_capacity(spec.queries);
    let mut video: Option<(String, String, usize)> = None;
    for i in 0..spec.queries {
        let still_truth = product(1 + data.below(spec.truths as u64) as usize);
        let (truth, video_id) = match video.take() {
            Some((id, truth, left)) if spec.videos && left > 0 => {
                video = Some((id.clone(), truth.clone(), left - 1));
                (truth, Some(id))
            }
            _ if spec.videos && data.chance(0.6) => {
                let id = format!("video{i:05}");
                let frames = 1 + data.below(6) as usize;
                video = Some((id.clone(), still_truth.clone(), frames - 1));
                (still_truth, Some(id))
            }
            _ => (still_truth, None),
        };
        let mut scores = BTreeMap::new();
        if !data.chance(spec.unscored) {
            for id in &scored {
                if data.chance(spec.missing) {
                    continue;
                }
                let base = if *id == truth { 0.55 } else { 0.3 };
                // One decimal: many ties, and some −0.0.
                let raw = base + (data.unit() - 0.5) * 0.9;
                scores.insert(id.clone(), (raw * 10.0).round() / 10.0);
            }
        }
        queries.push(ShortQuery {
            record_id: format!("q{i:05}"),
            product_id: truth,
            video: video_id,
            scores,
            confidence: None,
            abstained: false,
        });
    }
    (queries, catalogue)
}

struct Scenario {
    name: &'static str,
    seed: u64,
    rsm: RsmSpec,
    short: ShortSpec,
    selection: SelectionSpec,
}

/// The queries of a scenario, with their abstentions and confidences.
fn scenario_queries(scenario: &Scenario) -> (Vec<RsmQuery>, Vec<ShortQuery>, Vec<String>) {
    let mut data = Data::new(scenario.seed);
    let mut rsm = rsm_queries(&mut data, &scenario.rsm);
    let (mut short, products) = short_queries(&mut data, &scenario.short);
    let mut selection = Data::new(scenario.seed ^ 0x5e1e_c7ed);
    rsm_selection(&mut selection, scenario.selection, &mut rsm);
    short_selection(&mut selection, scenario.selection, &mut short);
    (rsm, short, products)
}

/// The camera of query `i`, as an export's `device` column gives it: two named, and one left
/// empty (`unknown` in `by_device`).
fn device_of(i: usize) -> &'static str {
    ["LG Nexus 4", "Google Glass (Explorer)", ""][(i / 2) % 3]
}

fn row(record_id: &str) -> Row {
    Row {
        record_id: record_id.to_owned(),
        file: String::new(),
        corridor: None,
        position_m: None,
        product_id: None,
        group: None,
        kind: None,
        mask_file: None,
        video: None,
        device: None,
        frame_index: None,
    }
}

fn one_fold(dataset: Dataset, queries: Vec<Row>, references: Vec<Row>) -> ExportSet {
    let (query_role, reference_role) = match dataset {
        Dataset::Rsm => ("query", "database"),
        Dataset::Short => ("test", "train"),
    };
    ExportSet {
        dir: PathBuf::new(),
        benchmark: "golden".into(),
        dataset,
        release: "golden".into(),
        manifest_sha256: String::new(),
        folds: vec![Fold {
            name: "all".into(),
            query_role: query_role.into(),
            queries: queries.into_iter().map(Arc::new).collect(),
            reference_role: reference_role.into(),
            references: references.into_iter().map(Arc::new).collect(),
        }],
        corridor_lengths: [("C1", 57.9), ("C2", 31.0), ("C6", 55.4)]
            .map(|(c, l)| (c.to_owned(), l))
            .into(),
        products: Vec::new(),
    }
}

/// The RSM queries as an export and a predictions file would give them to `evaluate`: an
/// abstention as a row without an estimate, a failure as no row.
fn rsm_export(queries: &[RsmQuery]) -> (ExportSet, Predictions) {
    let rows = queries
        .iter()
        .enumerate()
        .map(|(i, q)| Row {
            corridor: Some(q.corridor.clone()),
            position_m: Some(q.truth_m),
            device: Some(device_of(i).to_owned()).filter(|d| !d.is_empty()),
            frame_index: None,
            ..row(&q.record_id)
        })
        .collect();
    let predictions = queries
        .iter()
        .enumerate()
        .filter(|(_, q)| q.abstained || q.estimate_m.is_some())
        .map(|(i, q)| RsmPrediction {
            line: i as u64 + 2,
            fold: None,
            record_id: q.record_id.clone(),
            estimate: q.estimate_m.map(Estimate::Position),
            confidence: q.confidence,
            abstain: Some(q.abstained),
        })
        .collect();
    (
        one_fold(Dataset::Rsm, rows, Vec::new()),
        Predictions::Rsm(predictions),
    )
}

/// The SHORT queries as an export (a model view per product of the catalogue) and a long-form
/// predictions file: a query's confidence on its first row only, an abstention as one row
/// without a product.
fn short_export(queries: &[ShortQuery], products: &[String]) -> (ExportSet, Predictions) {
    let rows = queries
        .iter()
        .enumerate()
        .map(|(i, q)| Row {
            product_id: Some(q.product_id.clone()),
            group: Some("ST-SG".into()),
            kind: Some(
                if q.video.is_some() {
                    "video_frame"
                } else {
                    "query_still"
                }
                .into(),
            ),
            video: q.video.clone(),
            device: Some(device_of(i).to_owned()).filter(|d| !d.is_empty()),
            frame_index: None,
            ..row(&q.record_id)
        })
        .collect();
    let views = products
        .iter()
        .map(|p| Row {
            product_id: Some(p.clone()),
            kind: Some("model_view".into()),
            ..row(&format!("{p}_e1_r00"))
        })
        .collect();
    let mut predictions = Vec::new();
    for q in queries {
        let prediction = |score: Option<ProductScore>, first: bool| ShortPrediction {
            line: predictions.len() as u64 + 2,
            fold: None,
            record_id: q.record_id.clone(),
            score,
            confidence: q.confidence.filter(|_| first),
            abstain: q.abstained.then_some(true),
        };
        if q.abstained {
            predictions.push(prediction(None, true));
            continue;
        }
        let rows: Vec<ShortPrediction> = q
            .scores
            .iter()
            .enumerate()
            .map(|(k, (product_id, score))| {
                prediction(
                    Some(ProductScore {
                        product_id: product_id.clone(),
                        score: *score,
                    }),
                    k == 0,
                )
            })
            .collect();
        predictions.extend(rows);
    }
    (
        one_fold(Dataset::Short, rows, views),
        Predictions::Short(predictions),
    )
}

fn scenarios() -> Vec<Scenario> {
    let bootstrap = |runs, size, seed| Bootstrap { runs, size, seed };
    let short = |queries, catalogue, truths, missing, unscored, videos| ShortSpec {
        queries,
        catalogue,
        truths,
        missing,
        unscored,
        videos,
    };
    vec![
        Scenario {
            name: "large",
            seed: 1,
            rsm: RsmSpec {
                queries: 1200,
                failure_rate: 0.15,
                bootstrap: bootstrap(40, 1000, 0x5eed),
            },
            short: short(900, 14, 10, 0.2, 0.05, true),
            selection: SelectionSpec {
                abstain: 0.1,
                no_confidence: 0.1,
            },
        },
        Scenario {
            name: "medium",
            seed: 2,
            rsm: RsmSpec {
                queries: 501,
                failure_rate: 0.05,
                bootstrap: bootstrap(60, 501, 3),
            },
            short: short(300, 8, 8, 0.5, 0.1, true),
            selection: SelectionSpec {
                abstain: 0.02,
                no_confidence: 0.0,
            },
        },
        Scenario {
            name: "sparse",
            seed: 3,
            rsm: RsmSpec {
                queries: 40,
                failure_rate: 0.5,
                bootstrap: bootstrap(200, 3, 4),
            },
            short: short(60, 12, 4, 0.85, 0.3, true),
            selection: SelectionSpec {
                abstain: 0.2,
                no_confidence: 1.0,
            },
        },
        Scenario {
            name: "small",
            seed: 4,
            rsm: RsmSpec {
                queries: 2,
                failure_rate: 0.0,
                bootstrap: bootstrap(5, 2, 5),
            },
            short: short(7, 3, 2, 0.3, 0.0, false),
            selection: SelectionSpec {
                abstain: 0.0,
                no_confidence: 0.5,
            },
        },
        Scenario {
            name: "one product",
            seed: 5,
            rsm: RsmSpec {
                queries: 5,
                failure_rate: 1.0,
                bootstrap: bootstrap(3, 4, 6),
            },
            // Every query is a positive: one against all has no negative.
            short: short(9, 2, 1, 0.3, 0.1, true),
            selection: SelectionSpec {
                abstain: 0.2,
                no_confidence: 0.3,
            },
        },
    ]
}

fn rsm_json(queries: &[RsmQuery], bootstrap: Bootstrap) -> Value {
    json!({
        "queries": queries.iter().map(|q| json!({
            "truth_m": q.truth_m,
            "estimate_m": q.estimate_m,
            "corridor_length_m": q.corridor_length_m,
            "confidence": q.confidence,
            "abstained": q.abstained,
        })).collect::<Vec<_>>(),
        "devices": (0..queries.len()).map(device_of).collect::<Vec<_>>(),
        "bootstrap": { "runs": bootstrap.runs, "size": bootstrap.size, "seed": bootstrap.seed },
    })
}

/// Each video frame's index in its video: its order of appearance reversed, so that the first
/// frames of a video by index are the last ones listed.
fn frame_indices(queries: &[ShortQuery]) -> Vec<Option<u64>> {
    let mut total: BTreeMap<&str, u64> = BTreeMap::new();
    for q in queries {
        if let Some(video) = &q.video {
            *total.entry(video).or_default() += 1;
        }
    }
    let mut seen: BTreeMap<&str, u64> = BTreeMap::new();
    queries
        .iter()
        .map(|q| {
            let video = q.video.as_deref()?;
            let k = seen.entry(video).or_default();
            *k += 1;
            Some(total[video] - *k)
        })
        .collect()
}

/// The numbers of frames the golden voting is compared at: small ones, which the videos of
/// the scenarios (1 to 6 frames) exercise, and the published ones.
const GOLDEN_VOTE_FRAMES: [usize; 9] = [1, 2, 3, 4, 10, 30, 50, 70, 90];

fn vote_frames(queries: &[ShortQuery]) -> Vec<VoteFrame> {
    queries
        .iter()
        .zip(frame_indices(queries))
        .filter_map(|(q, index)| {
            Some(VoteFrame {
                record_id: q.record_id.clone(),
                video: q.video.clone()?,
                frame_index: index?,
                product_id: q.product_id.clone(),
                answer: curator_evaluate::short::top1(q).map(str::to_owned),
            })
        })
        .collect()
}

/// Path-identification queries: each RSM query's corridor, answered with it about half the
/// time, with no corridor a tenth, and otherwise with another of four corridors.
fn path_queries(data: &mut Data, queries: &[RsmQuery]) -> Vec<PathQuery> {
    let corridors = ["C1", "C2", "C5", "C6"];
    queries
        .iter()
        .map(|q| {
            let answer = match data.below(10) {
                0..=4 => Some(q.corridor.clone()),
                5 => None,
                _ => Some(corridors[data.below(4) as usize].to_owned()),
            };
            PathQuery {
                corridor: q.corridor.clone(),
                answer,
            }
        })
        .collect()
}

fn path_json(queries: &[PathQuery]) -> Value {
    json!(
        queries
            .iter()
            .map(|q| json!({"corridor": q.corridor, "answer": q.answer}))
            .collect::<Vec<_>>()
    )
}

fn short_json(queries: &[ShortQuery], products: &[String]) -> Value {
    json!({
        "products": products,
        "vote_frames": GOLDEN_VOTE_FRAMES,
        "frame_indices": frame_indices(queries),
        "queries": queries.iter().map(|q| json!({
            "product_id": q.product_id,
            "video": q.video,
            "scores": q.scores,
            "confidence": q.confidence,
            "abstained": q.abstained,
        })).collect::<Vec<_>>(),
        "devices": (0..queries.len()).map(device_of).collect::<Vec<_>>(),
    })
}

/// Compares figures and keeps every disagreement.
#[derive(Default)]
struct Comparison {
    compared: usize,
    mismatches: Vec<String>,
}

impl Comparison {
    fn number(&mut self, label: &str, ours: f64, reference: &Value) {
        self.compared += 1;
        match reference.as_f64() {
            Some(expected) if (ours - expected).abs() <= TOLERANCE => {}
            _ => self
                .mismatches
                .push(format!("{label}: ours {ours}, reference {reference}")),
        }
    }

    fn optional(&mut self, label: &str, ours: Option<f64>, reference: &Value) {
        match ours {
            Some(ours) => self.number(label, ours, reference),
            None => {
                self.compared += 1;
                if !reference.is_null() {
                    self.mismatches
                        .push(format!("{label}: ours none, reference {reference}"));
                }
            }
        }
    }

    fn count(&mut self, label: &str, ours: usize, reference: &Value) {
        self.compared += 1;
        if reference.as_u64() != Some(ours as u64) {
            self.mismatches
                .push(format!("{label}: ours {ours}, reference {reference}"));
        }
    }

    fn band(&mut self, label: &str, ours: Option<[f64; 2]>, reference: &Value) {
        match ours {
            Some([min, max]) => {
                self.number(&format!("{label} min"), min, &reference[0]);
                self.number(&format!("{label} max"), max, &reference[1]);
            }
            None => self.optional(label, None, reference),
        }
    }
}

fn compare_rsm(
    comparison: &mut Comparison,
    name: &str,
    queries: &[RsmQuery],
    bootstrap: Bootstrap,
    reference: &Value,
) {
    let scores = score_rsm(queries, bootstrap);
    compare_risk_coverage(
        comparison,
        &format!("{name} rsm"),
        &rsm_risk_coverage(queries),
        &reference["risk_coverage"],
    );
    compare_rsm_scores(comparison, name, &scores, reference);
}

/// Every figure of `scores` but risk–coverage.
fn compare_rsm_scores(
    comparison: &mut Comparison,
    name: &str,
    scores: &RsmScores,
    reference: &Value,
) {
    let label = |figure: &str| format!("{name} rsm {figure}");
    comparison.count(&label("failures"), scores.failures, &reference["failures"]);
    comparison.optional(&label("mean"), scores.mean_abs_error_m, &reference["mean"]);
    comparison.optional(&label("std"), scores.std_abs_error_m, &reference["std"]);
    comparison.optional(
        &label("median"),
        scores.median_abs_error_m,
        &reference["median"],
    );
    comparison.optional(&label("max"), scores.max_abs_error_m, &reference["max"]);
    comparison.number(&label("auc"), scores.auc, &reference["auc"]);
    for (k, [x, p]) in scores.cdf.iter().enumerate() {
        comparison.number(&label(&format!("P(|e| <= {x})")), *p, &reference["cdf"][k]);
    }

    let bands = scores.bootstrap.as_ref().expect("bootstrap bands");
    let reference = &reference["bands"];
    let pair = |band: Option<curator_evaluate::Band>| band.map(|band| [band.min, band.max]);
    comparison.band(
        &label("band mean"),
        pair(bands.mean_abs_error_m),
        &reference["mean"],
    );
    comparison.band(
        &label("band std"),
        pair(bands.std_abs_error_m),
        &reference["std"],
    );
    comparison.band(
        &label("band median"),
        pair(bands.median_abs_error_m),
        &reference["median"],
    );
    comparison.band(
        &label("band max"),
        pair(bands.max_abs_error_m),
        &reference["max"],
    );
    comparison.band(&label("band auc"), pair(Some(bands.auc)), &reference["auc"]);
    for (k, [x, min, max]) in bands.cdf.iter().enumerate() {
        comparison.band(
            &label(&format!("band P(|e| <= {x})")),
            Some([*min, *max]),
            &reference["cdf"][k],
        );
    }
    comparison.count(
        &label("bootstrap cdf average points"),
        bands.cdf_average.len(),
        &json!(reference["cdf_average"].as_array().map_or(0, Vec::len)),
    );
    for (k, [x, average]) in bands.cdf_average.iter().enumerate() {
        comparison.number(
            &label(&format!("bootstrap average P(|e| <= {x})")),
            *average,
            &reference["cdf_average"][k],
        );
    }
    comparison.optional(
        &label("bootstrap average of the mean"),
        bands.mean_abs_error_average_m,
        &reference["mean_average"],
    );
    comparison.optional(
        &label("bootstrap std of the mean"),
        bands.mean_abs_error_std_m,
        &reference["mean_std"],
    );
}

fn compare_risk_coverage(
    comparison: &mut Comparison,
    label: &str,
    ours: &RiskCoverage,
    reference: &Value,
) {
    let label = |figure: &str| format!("{label} risk-coverage {figure}");
    comparison.count(&label("queries"), ours.queries, &reference["queries"]);
    comparison.count(&label("abstained"), ours.abstained, &reference["abstained"]);
    comparison.count(
        &label("without prediction"),
        ours.without_prediction,
        &reference["without_prediction"],
    );
    comparison.count(
        &label("without confidence"),
        ours.without_confidence,
        &reference["without_confidence"],
    );
    comparison.number(
        &label("max coverage"),
        ours.max_coverage,
        &reference["max_coverage"],
    );
    comparison.optional(&label("AURC"), ours.aurc, &reference["aurc"]);
    let points = reference["points"].as_array().expect("points");
    comparison.count(&label("points"), ours.points.len(), &json!(points.len()));
    let point = |comparison: &mut Comparison,
                 label: &str,
                 ours: &curator_evaluate::RiskPoint,
                 reference: &Value| {
        comparison.count(
            &format!("{label} accepted"),
            ours.accepted,
            &reference["accepted"],
        );
        comparison.number(
            &format!("{label} coverage"),
            ours.coverage,
            &reference["coverage"],
        );
        comparison.optional(
            &format!("{label} confidence"),
            ours.confidence,
            &reference["confidence"],
        );
        comparison.number(&format!("{label} risk"), ours.risk, &reference["risk"]);
        comparison.optional(
            &format!("{label} accuracy"),
            ours.accuracy,
            &reference["accuracy"],
        );
    };
    if ours.points.len() == points.len() {
        for (k, (ours, reference)) in ours.points.iter().zip(points).enumerate() {
            point(comparison, &label(&format!("point {k}")), ours, reference);
        }
    }
    for (name, ours) in [("at 90 %", &ours.at_90), ("at 80 %", &ours.at_80)] {
        let key = if name == "at 90 %" { "at_90" } else { "at_80" };
        match ours {
            Some(ours) => point(comparison, &label(name), ours, &reference[key]),
            None => comparison.optional(&label(name), None, &reference[key]),
        }
    }
}

/// Both rules' figures of one scoring, against the reference's of each rule.
fn compare_ap_figures(
    comparison: &mut Comparison,
    label: &str,
    figures: &ApFigures,
    reference: &Value,
) {
    comparison.optional(&format!("{label} mAP"), figures.map, &reference["map"]);
    comparison.optional(
        &format!("{label} mAP min"),
        figures.map_min,
        &reference["map_min"],
    );
    comparison.optional(
        &format!("{label} mAP max"),
        figures.map_max,
        &reference["map_max"],
    );
    for (product, ap) in &figures.ap {
        comparison.optional(
            &format!("{label} AP {product}"),
            *ap,
            &reference["ap"][product],
        );
    }
}

fn compare_ap(comparison: &mut Comparison, label: &str, scores: &ShortScores, reference: &Value) {
    comparison.optional(&format!("{label} mAP"), scores.map, &reference["map"]);
    comparison.optional(
        &format!("{label} mAP min"),
        scores.map_min,
        &reference["map_min"],
    );
    comparison.optional(
        &format!("{label} mAP max"),
        scores.map_max,
        &reference["map_max"],
    );
    comparison.count(
        &format!("{label} products"),
        scores.ap.len(),
        &json!(reference["ap"].as_object().map_or(0, |ap| ap.len())),
    );
    for (product, ap) in &scores.ap {
        comparison.optional(
            &format!("{label} AP {product}"),
            *ap,
            &reference["ap"][product],
        );
    }
    let curves = reference["curves"].as_object().expect("curves");
    comparison.count(
        &format!("{label} curves"),
        scores.curves.len(),
        &json!(curves.len()),
    );
    for curve in &scores.curves {
        let points = &reference["curves"][&curve.product_id];
        let expected = points.as_array().map_or(0, Vec::len);
        let curve_label = format!("{label} curve {}", curve.product_id);
        comparison.count(
            &format!("{curve_label} points"),
            curve.points.len(),
            &json!(expected),
        );
        if curve.points.len() == expected {
            for (k, [recall, precision]) in curve.points.iter().enumerate() {
                comparison.number(&format!("{curve_label} recall {k}"), *recall, &points[k][0]);
                comparison.number(
                    &format!("{curve_label} precision {k}"),
                    *precision,
                    &points[k][1],
                );
            }
        }
        comparison.optional(
            &format!("{curve_label} ap"),
            Some(curve.ap),
            &reference["ap"][&curve.product_id],
        );
    }
}

fn compare_short(
    comparison: &mut Comparison,
    name: &str,
    queries: &[ShortQuery],
    products: &[String],
    reference: &Value,
) {
    let voc2010 = score_short(queries, products, ApRule::Voc2010);
    let voc07 = score_short(queries, products, ApRule::Voc07);
    compare_ap(
        comparison,
        &format!("{name} short voc07"),
        &voc07,
        &reference["voc07"],
    );
    compare_short_scores(comparison, name, &voc2010, reference);
    compare_ap_figures(
        comparison,
        &format!("{name} short asked voc07, voc2010 figures"),
        &voc07.voc2010,
        &reference["voc2010"],
    );
    compare_ap_figures(
        comparison,
        &format!("{name} short asked voc07, voc07 figures"),
        &voc07.voc07,
        &reference["voc07"],
    );
    compare_risk_coverage(
        comparison,
        &format!("{name} short"),
        &short_risk_coverage(queries),
        &reference["risk_coverage"],
    );
    // The rule changes the APs only.
    assert_eq!(voc07.top1_accuracy, voc2010.top1_accuracy);
    assert_eq!(voc07.one_vs_all_accuracy, voc2010.one_vs_all_accuracy);
    assert_eq!(voc07.top1_recall, voc2010.top1_recall);
}

/// Every figure of SHORT scores asked by the VOC 2010+ rule, but risk–coverage.
fn compare_short_scores(
    comparison: &mut Comparison,
    name: &str,
    voc2010: &ShortScores,
    reference: &Value,
) {
    assert_eq!(voc2010.ap_rule, ApRule::Voc2010);
    compare_ap(
        comparison,
        &format!("{name} short voc2010"),
        voc2010,
        &reference["voc2010"],
    );
    let label = |figure: &str| format!("{name} short {figure}");
    comparison.count(&label("queries"), voc2010.queries, &reference["queries"]);
    comparison.optional(&label("top-1"), voc2010.top1_accuracy, &reference["top1"]);
    for (product, accuracy) in &voc2010.one_vs_all_accuracy {
        comparison.optional(
            &label(&format!("one-vs-all {product}")),
            *accuracy,
            &reference["one_vs_all"][product],
        );
    }
    comparison.optional(
        &label("one-vs-all min"),
        voc2010.one_vs_all_min,
        &reference["one_vs_all_min"],
    );
    comparison.optional(
        &label("one-vs-all max"),
        voc2010.one_vs_all_max,
        &reference["one_vs_all_max"],
    );
    comparison.optional(
        &label("one-vs-all mean"),
        voc2010.one_vs_all_mean,
        &reference["one_vs_all_mean"],
    );
    comparison.optional(
        &label("video vote"),
        voc2010.video_vote_accuracy,
        &reference["video_vote"],
    );
    comparison.count(&label("videos"), voc2010.videos, &reference["videos"]);
    // Both rules in every result, whichever rule was asked for.
    compare_ap_figures(
        comparison,
        &label("asked voc2010, voc2010 figures"),
        &voc2010.voc2010,
        &reference["voc2010"],
    );
    compare_ap_figures(
        comparison,
        &label("asked voc2010, voc07 figures"),
        &voc2010.voc07,
        &reference["voc07"],
    );
    for (product, recall) in &voc2010.top1_recall {
        comparison.optional(
            &label(&format!("top-1 recall {product}")),
            *recall,
            &reference["top1_recall"][product],
        );
    }
    comparison.optional(
        &label("top-1 recall min"),
        voc2010.top1_recall_min,
        &reference["top1_recall_min"],
    );
    comparison.optional(
        &label("top-1 recall max"),
        voc2010.top1_recall_max,
        &reference["top1_recall_max"],
    );
    comparison.optional(
        &label("top-1 recall mean"),
        voc2010.top1_recall_mean,
        &reference["top1_recall_mean"],
    );
}

/// `evaluate`'s pooled and per-device results against the reference's figures of all the
/// queries and of each device's.
fn compare_evaluation(
    comparison: &mut Comparison,
    name: &str,
    evaluation: &Evaluation,
    selective: bool,
    reference: &Value,
) {
    let by_device = reference["by_device"].as_object().expect("by_device");
    comparison.count(
        &format!("{name} devices"),
        evaluation.by_device.len(),
        &json!(by_device.len()),
    );
    let results = std::iter::once(("pooled".to_owned(), &evaluation.pooled, reference)).chain(
        evaluation.by_device.iter().map(|(device, scores)| {
            (
                format!("device {device}"),
                scores,
                &reference["by_device"][device],
            )
        }),
    );
    for (group, scores, reference) in results {
        let label = format!("{name} evaluate {group}");
        if !reference.is_object() {
            comparison.compared += 1;
            comparison
                .mismatches
                .push(format!("{label}: the reference has no such device"));
            continue;
        }
        let risk_coverage = match scores {
            Scores::Rsm(scores) => {
                compare_rsm_scores(comparison, &format!("{label} rsm"), scores, reference);
                &scores.risk_coverage
            }
            Scores::Short(scores) => {
                compare_short_scores(comparison, &format!("{label} short"), scores, reference);
                &scores.risk_coverage
            }
        };
        match risk_coverage {
            Some(ours) => {
                assert!(
                    selective,
                    "{label}: risk–coverage of unselective predictions"
                );
                compare_risk_coverage(comparison, &label, ours, &reference["risk_coverage"]);
            }
            None => assert!(!selective, "{label}: no risk–coverage"),
        }
    }
}

fn compare_votes(comparison: &mut Comparison, label: &str, ours: &VoteScores, reference: &Value) {
    comparison.count(
        &format!("{label} videos"),
        ours.videos,
        &reference["videos"],
    );
    comparison.count(
        &format!("{label} frames"),
        ours.frames,
        &reference["frames"],
    );
    let single = reference["single_frame"]
        .as_object()
        .cloned()
        .unwrap_or_default();
    comparison.count(
        &format!("{label} single products"),
        ours.single_frame.len(),
        &json!(single.len()),
    );
    for (product, value) in &ours.single_frame {
        comparison.number(
            &format!("{label} single {product}"),
            *value,
            &reference["single_frame"][product],
        );
    }
    let empty = Vec::new();
    let theirs = reference["by_frames"].as_array().unwrap_or(&empty);
    comparison.count(
        &format!("{label} N count"),
        ours.by_frames.len(),
        &json!(theirs.len()),
    );
    for (at, reference) in ours.by_frames.iter().zip(theirs) {
        let label = format!("{label} N={}", at.frames);
        comparison.count(&format!("{label} frames"), at.frames, &reference["frames"]);
        comparison.count(&format!("{label} videos"), at.videos, &reference["videos"]);
        comparison.optional(
            &format!("{label} accuracy"),
            at.accuracy,
            &reference["accuracy"],
        );
        comparison.optional(
            &format!("{label} mean accuracy"),
            at.mean_accuracy,
            &reference["mean_accuracy"],
        );
        let products = reference["products"]
            .as_object()
            .cloned()
            .unwrap_or_default();
        comparison.count(
            &format!("{label} products"),
            at.products.len(),
            &json!(products.len()),
        );
        for (product, vote) in &at.products {
            let theirs = &reference["products"][product];
            comparison.count(
                &format!("{label} {product} videos"),
                vote.videos,
                &theirs["videos"],
            );
            comparison.count(
                &format!("{label} {product} right"),
                vote.right,
                &theirs["right"],
            );
            comparison.number(
                &format!("{label} {product} accuracy"),
                vote.accuracy,
                &theirs["accuracy"],
            );
            comparison.number(&format!("{label} {product} std"), vote.std, &theirs["std"]);
        }
    }
}

fn compare_path_id(
    comparison: &mut Comparison,
    label: &str,
    ours: &PathIdScores,
    reference: &Value,
) {
    comparison.count(
        &format!("{label} queries"),
        ours.queries,
        &reference["queries"],
    );
    comparison.count(
        &format!("{label} answered"),
        ours.answered,
        &reference["answered"],
    );
    comparison.count(&format!("{label} right"), ours.right, &reference["right"]);
    comparison.optional(
        &format!("{label} rate"),
        ours.correct_corridor_rate,
        &reference["correct_corridor_rate"],
    );
    for (corridor, rate) in &ours.by_corridor {
        let theirs = &reference["by_corridor"][corridor];
        comparison.count(
            &format!("{label} {corridor} queries"),
            rate.queries,
            &theirs["queries"],
        );
        comparison.optional(
            &format!("{label} {corridor} rate"),
            rate.rate,
            &theirs["rate"],
        );
    }
    for (truth, answers) in &ours.confusion {
        for (answer, n) in answers {
            comparison.count(
                &format!("{label} confusion {truth} {answer}"),
                *n,
                &reference["confusion"][truth][answer],
            );
        }
    }
}

fn run_reference(input: &Path, output: &Path) -> Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/golden.py");
    let run = Command::new("python3")
        .arg(&script)
        .arg(input)
        .arg(output)
        .output()
        .expect("run python3");
    assert!(
        run.status.success(),
        "{} failed: {}",
        script.display(),
        String::from_utf8_lossy(&run.stderr)
    );
    serde_json::from_slice(&std::fs::read(output).expect("read the reference's figures"))
        .expect("the reference's figures are JSON")
}

#[test]
fn figures_match_an_independent_implementation() {
    if !python_ready() {
        return;
    }
    let mut cases = Vec::new();
    let mut input = Vec::new();
    let mut paths = Vec::new();
    for scenario in scenarios() {
        let (rsm, short, products) = scenario_queries(&scenario);
        let path = path_queries(&mut Data::new(scenario.seed ^ 0x9a7), &rsm);
        input.push(json!({
            "name": scenario.name,
            "rsm": rsm_json(&rsm, scenario.rsm.bootstrap),
            "short": short_json(&short, &products),
            "path_id": path_json(&path),
        }));
        paths.push(path);
        cases.push((scenario, rsm, short, products));
    }

    let folder = tempfile::tempdir().expect("temporary folder");
    let input_path = folder.path().join("scenarios.json");
    std::fs::write(&input_path, serde_json::to_vec(&input).expect("serialise")).expect("write");
    let reference = run_reference(&input_path, &folder.path().join("figures.json"));

    let mut comparison = Comparison::default();
    for (k, (scenario, rsm, short, products)) in cases.iter().enumerate() {
        let expected = &reference[k];
        assert_eq!(expected["name"], scenario.name);
        compare_rsm(
            &mut comparison,
            scenario.name,
            rsm,
            scenario.rsm.bootstrap,
            &expected["rsm"],
        );
        compare_short(
            &mut comparison,
            scenario.name,
            short,
            products,
            &expected["short"],
        );

        // The same queries through `evaluate`, from an export and predictions: abstentions as
        // failures, confidences given once per query, results per device.
        let (set, predictions) = rsm_export(rsm);
        let options = Options {
            rule: ApRule::Voc2010,
            bootstrap: scenario.rsm.bootstrap,
        };
        let evaluation = evaluate(&set, &predictions, options).expect("evaluate RSM");
        compare_evaluation(
            &mut comparison,
            scenario.name,
            &evaluation,
            predictions.is_selective(),
            &expected["rsm"],
        );
        let (set, predictions) = short_export(short, products);
        let evaluation = evaluate(&set, &predictions, options).expect("evaluate SHORT");
        compare_evaluation(
            &mut comparison,
            scenario.name,
            &evaluation,
            predictions.is_selective(),
            &expected["short"],
        );

        // Sequential-frame voting, directly at small and published N, and through `evaluate`
        // of a short30-vf-vote export (frames listed out of index order).
        let votes = score_votes(&vote_frames(short), &GOLDEN_VOTE_FRAMES);
        compare_votes(
            &mut comparison,
            &format!("{} votes", scenario.name),
            &votes,
            &expected["short"]["votes"],
        );
        let (mut set, predictions) = short_export(short, products);
        set.benchmark = "short30-vf-vote".into();
        let indices = frame_indices(short);
        for fold in &mut set.folds {
            for (row, index) in fold.queries.iter_mut().zip(&indices) {
                let mut with_index = (**row).clone();
                with_index.frame_index = *index;
                *row = Arc::new(with_index);
            }
        }
        let evaluation = evaluate(&set, &predictions, options).expect("evaluate votes");
        match &evaluation.vote {
            Some(vote) => {
                // The published N are the last five of the golden ones.
                let mut pooled = vote.pooled.clone();
                assert_eq!(
                    pooled
                        .by_frames
                        .iter()
                        .map(|a| a.frames)
                        .collect::<Vec<_>>(),
                    VOTE_FRAMES
                );
                let mut reference = expected["short"]["votes"].clone();
                let all = reference["by_frames"].as_array().unwrap().clone();
                reference["by_frames"] = json!(all[GOLDEN_VOTE_FRAMES.len() - 5..]);
                pooled.by_frames.truncate(5);
                compare_votes(
                    &mut comparison,
                    &format!("{} evaluate votes", scenario.name),
                    &pooled,
                    &reference,
                );
            }
            None => comparison
                .mismatches
                .push(format!("{}: evaluate gave no vote", scenario.name)),
        }

        compare_path_id(
            &mut comparison,
            &format!("{} path id", scenario.name),
            &score_path_id(&paths[k]),
            &expected["path_id"],
        );
    }
    eprintln!(
        "golden: {} figures compared over {} scenarios, {} disagree",
        comparison.compared,
        cases.len(),
        comparison.mismatches.len()
    );
    assert!(
        comparison.mismatches.is_empty(),
        "figures that disagree with the reference:\n{}",
        comparison.mismatches.join("\n")
    );
}

#[test]
fn scenarios_exercise_the_hard_cases() {
    // The golden comparison is only as good as its data: check that it holds ties, missing
    // scores, unscored queries, products without positives, failures and exact grid errors.
    let mut ties = 0;
    let mut missing = 0;
    let mut unscored = 0;
    let mut without_positive = 0;
    let mut failures = 0;
    let mut on_grid = 0;
    let mut beyond_length = 0;
    let mut videos = 0;
    let (mut abstained, mut without_confidence, mut confidence_ties) = (0, 0, 0);
    let (mut at_90, mut beyond_90) = (0, 0);
    for scenario in scenarios() {
        let (rsm, short, products) = scenario_queries(&scenario);
        let curves = [rsm_risk_coverage(&rsm), short_risk_coverage(&short)];
        for curve in &curves {
            abstained += curve.abstained;
            without_confidence += curve.without_confidence;
            at_90 += usize::from(curve.at_90.is_some());
            // A step of tied confidences that jumps past 90 %.
            beyond_90 += usize::from(
                curve
                    .at_90
                    .is_some_and(|p| p.accepted * 100 > 90 * curve.queries),
            );
            let mut previous = 0;
            for point in &curve.points {
                confidence_ties += usize::from(point.accepted - previous > 1);
                previous = point.accepted;
            }
        }
        for query in &rsm {
            match query.estimate_m {
                None => failures += 1,
                Some(estimate) => {
                    let error = (estimate - query.truth_m).abs();
                    on_grid +=
                        usize::from(error > 0.0 && (error / 0.25).fract() == 0.0 && error <= 2.5);
                    beyond_length += usize::from(error > query.corridor_length_m);
                }
            }
        }
        for product in &products {
            let mut seen: Vec<f64> = short
                .iter()
                .filter_map(|q| q.scores.get(product).copied())
                .collect();
            missing += short.len() - seen.len();
            let before = seen.len();
            seen.sort_by(f64::total_cmp);
            seen.dedup();
            ties += before - seen.len();
            without_positive += usize::from(!short.iter().any(|q| q.product_id == *product));
        }
        unscored += short.iter().filter(|q| q.scores.is_empty()).count();
        videos += short.iter().filter(|q| q.video.is_some()).count();
    }
    eprintln!(
        "ties {ties}, missing {missing}, unscored {unscored}, without positive {without_positive}, \
         failures {failures}, on grid {on_grid}, beyond L {beyond_length}, video frames {videos}"
    );
    assert!(ties > 100 && missing > 100 && unscored > 10);
    assert!(without_positive >= 5 && failures > 50 && on_grid > 50 && beyond_length > 10);
    assert!(videos > 100);
    eprintln!(
        "abstained {abstained}, without confidence {without_confidence}, tied steps \
         {confidence_ties}, curves reaching 90 % {at_90} (past it {beyond_90})"
    );
    assert!(abstained > 100 && without_confidence > 100 && confidence_ties > 20);
    assert!(at_90 >= 2 && beyond_90 >= 1);
}
