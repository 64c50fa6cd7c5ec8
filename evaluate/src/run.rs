//! Scoring an export's queries against predictions, per fold, per corridor or group, and
//! pooled; and the reference baselines, which make predictions from the export's own files.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use curator_schema::{BenchmarkId, Dataset, DeviceSlug};

use serde::Serialize;

use crate::export_dir::{ExportSet, Fold, Row};
use crate::path_id::{PathIdScores, PathQuery, score_path_id};
use crate::predictions::{Estimate, Predictions, ProductScore, RsmPrediction, ShortPrediction};
use crate::vote::{VOTE_FRAMES, VoteFrame, VoteScores, score_votes};
use crate::{
    ApRule, Bootstrap, EvaluateError, RsmQuery, RsmScores, ShortQuery, ShortScores, appearance,
    random,
};

/// How to score.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Options {
    pub rule: ApRule,
    pub bootstrap: Bootstrap,
}

/// The scores of one set of queries.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Scores {
    Rsm(RsmScores),
    Short(ShortScores),
}

/// `curator evaluate`'s result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    pub benchmark: String,
    pub release: String,
    pub dataset: Dataset,
    /// Where the definitions come from.
    pub metrics: &'static str,
    pub pooled: Scores,
    pub folds: BTreeMap<String, Scores>,
    /// RSM: per corridor; SHORT: per query group.
    #[serde(rename = "by")]
    pub by: BTreeMap<String, Scores>,
    /// Per query device, by its fold-name form (`DeviceSlug`: `nexus4`, `glass`,
    /// `apple-iphone-5`; `unknown` where the export's `device` column is empty).
    pub by_device: BTreeMap<String, Scores>,
    /// Whether the predictions carry a confidence or an abstention: then every result has
    /// `risk_coverage`, and its usual figures count an abstention as a failure.
    pub selective: bool,
    /// Queries the method abstained on (counted as failures, or as unscored, in the usual
    /// figures).
    pub abstentions: usize,
    /// Predictions read, and queries that had none (counted as failures or as −∞ everywhere).
    pub predictions: usize,
    pub queries_without_prediction: usize,
    /// `rsm-path-id`: the correct-corridor rate, and the position error of the queries whose
    /// corridor is right (in the figures above a wrong corridor counts as a failure).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub path_identification: Option<PathIdentification>,
    /// `rsm-db-size`: the figures pooled over corridors per number of database passes.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub by_database_passes: BTreeMap<usize, Scores>,
    /// `rsm-cross-device`: the figures per database device (each fold's database is one
    /// device's passes), beside `by_device`, per query device.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub by_database_device: BTreeMap<String, Scores>,
    /// `short30-vf-vote`: sequential-frame voting, pooled and per query device.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vote: Option<Votes>,
    /// RSM: every pooled query's |ε| (`None` for a failure), for the CDF picture.
    #[serde(skip)]
    pub abs_errors: Vec<Option<f64>>,
}

/// Path identification over all queries and per query device.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PathIdentification {
    #[serde(flatten)]
    pub pooled: PathIdScores,
    /// The RSM figures of the queries whose corridor is right, only.
    pub position_when_right: RsmScores,
    pub by_device: BTreeMap<String, PathIdScores>,
}

/// Sequential-frame voting over all videos and per query device.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Votes {
    #[serde(flatten)]
    pub pooled: VoteScores,
    pub by_device: BTreeMap<String, VoteScores>,
}

fn short_products(set: &ExportSet, fold: &Fold) -> Vec<String> {
    let mut products: BTreeSet<String> = fold
        .references
        .iter()
        .chain(&fold.queries)
        .filter_map(|r| r.product_id.clone())
        .collect();
    if products.is_empty() {
        products.extend(set.products.iter().cloned());
    }
    products.into_iter().collect()
}

/// Scores `predictions` against the export's ground truth.
pub fn evaluate(
    set: &ExportSet,
    predictions: &Predictions,
    options: Options,
) -> Result<Evaluation, EvaluateError> {
    // Where each record is a query: fold indices.
    let mut query_folds: HashMap<&str, Vec<usize>> = HashMap::new();
    for (f, fold) in set.folds.iter().enumerate() {
        for row in &fold.queries {
            query_folds
                .entry(row.record_id.as_str())
                .or_default()
                .push(f);
        }
    }
    let fold_index: HashMap<&str, usize> = set
        .folds
        .iter()
        .enumerate()
        .map(|(i, f)| (f.name.as_str(), i))
        .collect();
    let not_a_query = |line: u64, record: &str, fold: &Option<String>| EvaluateError::Prediction {
        line,
        message: match fold {
            Some(f) => format!("{record} is not a query of fold {f} of {}", set.benchmark),
            None => format!("{record} is not a query of {}", set.benchmark),
        },
    };
    // The folds a prediction applies to.
    let targets =
        |line: u64, record: &str, fold: &Option<String>| -> Result<Vec<usize>, EvaluateError> {
            let folds = query_folds
                .get(record)
                .ok_or_else(|| not_a_query(line, record, fold))?;
            match fold {
                None => Ok(folds.clone()),
                Some(name) => {
                    let index = *fold_index.get(name.as_str()).ok_or_else(|| {
                        EvaluateError::Prediction {
                            line,
                            message: format!("{} has no fold {name}", set.benchmark),
                        }
                    })?;
                    if folds.contains(&index) {
                        Ok(vec![index])
                    } else {
                        Err(not_a_query(line, record, fold))
                    }
                }
            }
        };

    let selective = predictions.is_selective();
    match (set.dataset, predictions) {
        (Dataset::Rsm, Predictions::Rsm(rows)) => {
            evaluate_rsm(set, rows, options, selective, &targets)
        }
        (Dataset::Short, Predictions::Short(rows)) => {
            evaluate_short(set, rows, options, selective, &targets)
        }
        (dataset, _) => Err(EvaluateError::Prediction {
            line: 1,
            message: format!(
                "these predictions are not of the {dataset} dataset's form (RSM: record_id,position_m or record_id,matched_record_id; SHORT: record_id,product_id,score)"
            ),
        }),
    }
}

type Targets<'a> = dyn Fn(u64, &str, &Option<String>) -> Result<Vec<usize>, EvaluateError> + 'a;

fn evaluate_rsm(
    set: &ExportSet,
    rows: &[RsmPrediction],
    options: Options,
    selective: bool,
    targets: &Targets<'_>,
) -> Result<Evaluation, EvaluateError> {
    // prediction[fold][record]
    let mut predicted: Vec<HashMap<&str, Predicted>> = vec![HashMap::new(); set.folds.len()];
    let benchmark = set.benchmark.parse::<BenchmarkId>().ok();
    let path_id = benchmark == Some(BenchmarkId::RsmPathId);
    let databases: Vec<HashMap<&str, &Row>> = set
        .folds
        .iter()
        .map(|f| {
            f.references
                .iter()
                .map(|r| (r.record_id.as_str(), r.as_ref()))
                .collect()
        })
        .collect();
    for p in rows {
        for f in targets(p.line, &p.record_id, &p.fold)? {
            let (estimate_m, matched_corridor) = match &p.estimate {
                None => (None, None),
                Some(Estimate::Position(_)) if path_id => {
                    return Err(EvaluateError::Prediction {
                        line: p.line,
                        message: format!(
                            "{}: rsm-path-id scores the corridor of the matched database \
                             frame, so its predictions name it (record_id,matched_record_id), \
                             not a position",
                            p.record_id
                        ),
                    });
                }
                Some(Estimate::Position(v)) => (Some(*v), None),
                Some(Estimate::Matched(id)) => {
                    let matched = databases[f]
                        .get(id.as_str())
                        .filter(|r| r.position_m.is_some())
                        .ok_or_else(|| EvaluateError::Prediction {
                            line: p.line,
                            message: format!(
                                "{id} (matched by {}) is not a database frame of fold {}",
                                p.record_id, set.folds[f].name
                            ),
                        })?;
                    (matched.position_m, matched.corridor.clone())
                }
            };
            predicted[f].insert(
                p.record_id.as_str(),
                Predicted {
                    estimate_m,
                    matched_corridor,
                    confidence: p.confidence,
                    abstained: p.abstain == Some(true),
                },
            );
        }
    }
    let score = |queries: &[RsmQuery]| {
        let mut scores = crate::rsm::score_rsm(queries, options.bootstrap);
        if selective {
            scores.risk_coverage = Some(crate::selective::rsm_risk_coverage(queries));
        }
        Scores::Rsm(scores)
    };
    let mut folds = BTreeMap::new();
    let mut pooled = Vec::new();
    let mut by_corridor: BTreeMap<String, Vec<RsmQuery>> = BTreeMap::new();
    let mut by_device: BTreeMap<String, Vec<RsmQuery>> = BTreeMap::new();
    let mut by_passes: BTreeMap<usize, Vec<RsmQuery>> = BTreeMap::new();
    let mut by_db_device: BTreeMap<String, Vec<RsmQuery>> = BTreeMap::new();
    let mut paths: Vec<(String, PathQuery, RsmQuery)> = Vec::new();
    let (mut without, mut abstentions) = (0, 0);
    for (f, fold) in set.folds.iter().enumerate() {
        let queries: Vec<(&Row, RsmQuery)> = fold
            .queries
            .iter()
            .filter_map(|row| {
                let given = predicted[f].get(row.record_id.as_str());
                let mut query = rsm_query(set, row, given)?;
                if path_id {
                    let answer = given
                        .filter(|g| !g.abstained)
                        .and_then(|g| g.matched_corridor.clone());
                    let path = PathQuery {
                        corridor: query.corridor.clone(),
                        answer,
                    };
                    // A wrong corridor's position is no estimate of this one's.
                    if !path.is_right() {
                        query.estimate_m = None;
                    }
                    paths.push((device_of(row), path, query.clone()));
                }
                Some((row.as_ref(), query))
            })
            .collect();
        let queries_only = || queries.iter().map(|(_, q)| q.clone());
        match benchmark {
            Some(BenchmarkId::RsmDbSize) => {
                if let Some(n) = db_size_of_fold(&fold.name) {
                    by_passes.entry(n).or_default().extend(queries_only());
                }
            }
            Some(BenchmarkId::RsmCrossDevice) => {
                if let Some((_, device)) = fold.name.rsplit_once("-db-") {
                    by_db_device
                        .entry(device.to_owned())
                        .or_default()
                        .extend(queries_only());
                }
            }
            _ => {}
        }
        without += queries
            .iter()
            .filter(|(row, _)| !predicted[f].contains_key(row.record_id.as_str()))
            .count();
        abstentions += queries.iter().filter(|(_, q)| q.abstained).count();
        for (row, q) in &queries {
            by_corridor
                .entry(q.corridor.clone())
                .or_default()
                .push(q.clone());
            by_device.entry(device_of(row)).or_default().push(q.clone());
        }
        let queries: Vec<RsmQuery> = queries.into_iter().map(|(_, q)| q).collect();
        folds.insert(fold.name.clone(), score(&queries));
        pooled.extend(queries);
    }
    let abs_errors = pooled
        .iter()
        .map(|q| q.estimate_m.map(|e| (e - q.truth_m).abs()))
        .collect();
    let path_identification = path_id.then(|| {
        let mut per_device: BTreeMap<String, Vec<PathQuery>> = BTreeMap::new();
        for (device, path, _) in &paths {
            per_device
                .entry(device.clone())
                .or_default()
                .push(path.clone());
        }
        let all: Vec<PathQuery> = paths.iter().map(|(_, p, _)| p.clone()).collect();
        let right: Vec<RsmQuery> = paths
            .iter()
            .filter(|(_, p, _)| p.is_right())
            .map(|(_, _, q)| q.clone())
            .collect();
        PathIdentification {
            pooled: score_path_id(&all),
            position_when_right: crate::rsm::score_rsm(&right, options.bootstrap),
            by_device: per_device
                .into_iter()
                .map(|(d, p)| (d, score_path_id(&p)))
                .collect(),
        }
    });
    Ok(Evaluation {
        benchmark: set.benchmark.clone(),
        release: set.release.clone(),
        dataset: set.dataset,
        metrics: METRICS,
        pooled: score(&pooled),
        folds,
        by: by_corridor
            .into_iter()
            .map(|(c, q)| (c, score(&q)))
            .collect(),
        by_device: by_device.into_iter().map(|(d, q)| (d, score(&q))).collect(),
        selective,
        abstentions,
        predictions: rows.len(),
        queries_without_prediction: without,
        path_identification,
        by_database_passes: by_passes.into_iter().map(|(n, q)| (n, score(&q))).collect(),
        by_database_device: by_db_device
            .into_iter()
            .map(|(d, q)| (d, score(&q)))
            .collect(),
        vote: None,
        abs_errors,
    })
}

/// What the predictions say of one RSM query in one fold.
#[derive(Debug, Clone)]
struct Predicted {
    estimate_m: Option<f64>,
    /// The corridor of the matched database frame, when the prediction named one.
    matched_corridor: Option<String>,
    confidence: Option<f64>,
    abstained: bool,
}

/// The number of database passes of an `rsm-db-size` fold, from its name (`C3-db3`).
fn db_size_of_fold(name: &str) -> Option<usize> {
    name.rsplit_once("-db")
        .and_then(|(_, n)| n.parse().ok())
        .filter(|n| *n >= 1)
}

/// The key of a query's device in `by_device`.
fn device_of(row: &Row) -> String {
    DeviceSlug::of(row.device.as_deref().unwrap_or("")).to_string()
}

/// Where the metric definitions are pinned.
pub const METRICS: &str = "the pinned definitions of SPEC §6";

/// The query of `row`; an abstention has no estimate, whatever the row said.
fn rsm_query(set: &ExportSet, row: &Row, predicted: Option<&Predicted>) -> Option<RsmQuery> {
    let truth_m = row.position_m?;
    let corridor = row.corridor.clone().unwrap_or_default();
    let abstained = predicted.is_some_and(|p| p.abstained);
    Some(RsmQuery {
        record_id: row.record_id.clone(),
        corridor_length_m: set.corridor_lengths.get(&corridor).copied().unwrap_or(0.0),
        corridor,
        truth_m,
        estimate_m: predicted.and_then(|p| p.estimate_m).filter(|_| !abstained),
        confidence: predicted.and_then(|p| p.confidence),
        abstained,
    })
}

/// What the predictions say of one SHORT query in one fold, with the line that first gave
/// its confidence and its abstention, to name in a disagreement.
#[derive(Debug, Clone, Default)]
struct ShortPredicted {
    scores: BTreeMap<String, f64>,
    confidence: Option<(f64, u64)>,
    abstain: Option<(bool, u64)>,
}

/// Keeps the query's value of a per-query column, or refuses one that disagrees with an
/// earlier row's.
fn agree<T: PartialEq + Copy + std::fmt::Display>(
    kept: &mut Option<(T, u64)>,
    given: Option<T>,
    line: u64,
    column: &str,
    record: &str,
) -> Result<(), EvaluateError> {
    let Some(value) = given else { return Ok(()) };
    match kept {
        None => {
            *kept = Some((value, line));
            Ok(())
        }
        Some((earlier, _)) if *earlier == value => Ok(()),
        Some((earlier, earlier_line)) => Err(EvaluateError::Prediction {
            line,
            message: format!(
                "{column} {value} for {record} disagrees with {earlier} on line {earlier_line}: \
                 it is the query's, and its rows must agree"
            ),
        }),
    }
}

fn evaluate_short(
    set: &ExportSet,
    rows: &[ShortPrediction],
    options: Options,
    selective: bool,
    targets: &Targets<'_>,
) -> Result<Evaluation, EvaluateError> {
    let mut predicted: Vec<HashMap<&str, ShortPredicted>> = vec![HashMap::new(); set.folds.len()];
    for p in rows {
        for f in targets(p.line, &p.record_id, &p.fold)? {
            let query = predicted[f].entry(p.record_id.as_str()).or_default();
            if let Some(ProductScore { product_id, score }) = &p.score {
                query.scores.insert(product_id.clone(), *score);
            }
            agree(
                &mut query.confidence,
                p.confidence,
                p.line,
                "confidence",
                &p.record_id,
            )?;
            agree(
                &mut query.abstain,
                p.abstain,
                p.line,
                "abstain",
                &p.record_id,
            )?;
        }
    }
    let score = |queries: &[ShortQuery], products: &[String]| {
        let mut scores = crate::short::score_short(queries, products, options.rule);
        if selective {
            scores.risk_coverage = Some(crate::selective::short_risk_coverage(queries));
        }
        Scores::Short(scores)
    };
    let mut folds = BTreeMap::new();
    let mut pooled = Vec::new();
    let mut pooled_products = BTreeSet::new();
    let mut by_group: BTreeMap<String, Vec<ShortQuery>> = BTreeMap::new();
    let benchmark = set.benchmark.parse::<BenchmarkId>().ok();
    let mut vote_frames: Vec<(String, VoteFrame)> = Vec::new();
    let mut by_device: BTreeMap<String, Vec<ShortQuery>> = BTreeMap::new();
    let (mut without, mut abstentions) = (0, 0);
    for (f, fold) in set.folds.iter().enumerate() {
        let products = short_products(set, fold);
        let queries: Vec<ShortQuery> = fold
            .queries
            .iter()
            .map(|row| {
                let given = predicted[f].get(row.record_id.as_str());
                let abstained = given.and_then(|g| g.abstain).is_some_and(|(a, _)| a);
                ShortQuery {
                    record_id: row.record_id.clone(),
                    product_id: row.product_id.clone().unwrap_or_default(),
                    video: row.video.clone(),
                    // An abstention is scored as a query given no score.
                    scores: given
                        .filter(|_| !abstained)
                        .map(|g| g.scores.clone())
                        .unwrap_or_default(),
                    confidence: given.and_then(|g| g.confidence).map(|(c, _)| c),
                    abstained,
                }
            })
            .collect();
        without += fold
            .queries
            .iter()
            .filter(|row| {
                predicted[f]
                    .get(row.record_id.as_str())
                    .is_none_or(|g| g.scores.is_empty())
            })
            .count();
        abstentions += queries.iter().filter(|q| q.abstained).count();
        folds.insert(fold.name.clone(), score(&queries, &products));
        for (row, q) in fold.queries.iter().zip(&queries) {
            by_group
                .entry(row.group.clone().unwrap_or_default())
                .or_default()
                .push(q.clone());
            by_device.entry(device_of(row)).or_default().push(q.clone());
        }
        if benchmark == Some(BenchmarkId::ShortVfVote) {
            for (row, q) in fold.queries.iter().zip(&queries) {
                if let Some(video) = &row.video {
                    vote_frames.push((
                        device_of(row),
                        VoteFrame {
                            record_id: row.record_id.clone(),
                            video: video.clone(),
                            frame_index: row.frame_index.unwrap_or(0),
                            product_id: q.product_id.clone(),
                            answer: crate::short::top1(q).map(str::to_owned),
                        },
                    ));
                }
            }
        }
        pooled_products.extend(products);
        pooled.extend(queries);
    }
    let products: Vec<String> = pooled_products.into_iter().collect();
    let vote = (benchmark == Some(BenchmarkId::ShortVfVote)).then(|| {
        let mut per_device: BTreeMap<String, Vec<VoteFrame>> = BTreeMap::new();
        for (device, frame) in &vote_frames {
            per_device
                .entry(device.clone())
                .or_default()
                .push(frame.clone());
        }
        let all: Vec<VoteFrame> = vote_frames.iter().map(|(_, f)| f.clone()).collect();
        Votes {
            pooled: score_votes(&all, &VOTE_FRAMES),
            by_device: per_device
                .into_iter()
                .map(|(d, f)| (d, score_votes(&f, &VOTE_FRAMES)))
                .collect(),
        }
    });
    Ok(Evaluation {
        benchmark: set.benchmark.clone(),
        release: set.release.clone(),
        dataset: set.dataset,
        metrics: METRICS,
        pooled: score(&pooled, &products),
        folds,
        by: by_group
            .into_iter()
            .map(|(g, q)| (g, score(&q, &products)))
            .collect(),
        by_device: by_device
            .into_iter()
            .map(|(d, q)| (d, score(&q, &products)))
            .collect(),
        selective,
        abstentions,
        predictions: rows.len(),
        queries_without_prediction: without,
        path_identification: None,
        by_database_passes: BTreeMap::new(),
        by_database_device: BTreeMap::new(),
        vote,
        abs_errors: Vec::new(),
    })
}

/// A reference method.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// A random database frame (RSM) or product (SHORT), seeded: the published sanity check.
    Random,
    /// Gradient-orientation histograms (RSM) or colour and gradient histograms (SHORT),
    /// compared with χ²; see [`appearance`].
    Appearance,
}

impl Method {
    pub fn parse(text: &str) -> Option<Self> {
        match text {
            "random" => Some(Self::Random),
            "appearance" => Some(Self::Appearance),
            _ => None,
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Self::Random => "random",
            Self::Appearance => "appearance",
        }
    }
}

/// A baseline's predictions and the parameters that made them.
#[derive(Debug, Clone, PartialEq)]
pub struct BaselineRun {
    pub predictions: Predictions,
    /// The method's name and every parameter, written next to its scores.
    pub parameters: serde_json::Value,
}

/// Per-fold seed of the random baseline: the same fold gets the same draws whatever the other
/// folds are.
fn fold_seed(seed: u64, fold: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in fold.bytes() {
        h = (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
    }
    h ^ seed
}

/// Runs `method` over every fold of the export, reading the pictures from the folder.
pub fn run_baseline(
    set: &ExportSet,
    method: Method,
    seed: u64,
    jobs: usize,
) -> Result<BaselineRun, EvaluateError> {
    match (set.dataset, method) {
        (Dataset::Rsm, Method::Random) => {
            let mut out = Vec::new();
            for fold in &set.folds {
                let picks = random::random_matches(
                    fold.queries.len(),
                    fold.references.len(),
                    fold_seed(seed, &fold.name),
                );
                for (row, pick) in fold.queries.iter().zip(picks) {
                    if let Some(i) = pick {
                        out.push(rsm_prediction(fold, row, i));
                    }
                }
            }
            Ok(BaselineRun {
                predictions: Predictions::Rsm(out),
                parameters: serde_json::json!({ "method": "random", "seed": seed,
                    "rule": "a database frame of the fold drawn uniformly per query (SplitMix64, seed mixed with the fold name)" }),
            })
        }
        (Dataset::Short, Method::Random) => {
            let mut out = Vec::new();
            for fold in &set.folds {
                let products = short_products(set, fold);
                let picks = random::random_products(
                    fold.queries.len(),
                    &products,
                    fold_seed(seed, &fold.name),
                );
                for (row, pick) in fold.queries.iter().zip(picks) {
                    if let Some(product_id) = pick {
                        out.push(ShortPrediction {
                            line: 0,
                            fold: Some(fold.name.clone()),
                            record_id: row.record_id.clone(),
                            score: Some(ProductScore {
                                product_id,
                                score: 1.0,
                            }),
                            confidence: None,
                            abstain: None,
                        });
                    }
                }
            }
            Ok(BaselineRun {
                predictions: Predictions::Short(out),
                parameters: serde_json::json!({ "method": "random", "seed": seed,
                    "rule": "one product of the fold drawn uniformly per query, score 1 (SplitMix64, seed mixed with the fold name)" }),
            })
        }
        (Dataset::Rsm, Method::Appearance) => {
            let files: BTreeSet<&str> = set
                .folds
                .iter()
                .flat_map(|f| f.queries.iter().chain(&f.references))
                .map(|r| r.file.as_str())
                .collect();
            let descriptors = describe_all(
                set,
                &files.into_iter().collect::<Vec<_>>(),
                jobs,
                |bytes, _| Ok(appearance::rsm_descriptor(bytes)?),
            )?;
            let mut out = Vec::new();
            for fold in &set.folds {
                // Each file is described once; a fold only points at its descriptors.
                let of = |rows: &[Arc<Row>]| -> Vec<&[f32]> {
                    rows.iter()
                        .map(|r| descriptors[r.file.as_str()].as_slice())
                        .collect()
                };
                let queries = of(&fold.queries);
                let database = of(&fold.references);
                let matches = appearance::best_matches(&queries, &database, jobs);
                for (row, pick) in fold.queries.iter().zip(matches) {
                    if let Some(i) = pick {
                        out.push(rsm_prediction(fold, row, i));
                    }
                }
            }
            Ok(BaselineRun {
                predictions: Predictions::Rsm(out),
                parameters: appearance::rsm_parameters(),
            })
        }
        (Dataset::Short, Method::Appearance) => short_appearance(set, jobs),
    }
}

/// The SHORT appearance baseline: every file described once, then each query scored against
/// the model views of its fold's products.
fn short_appearance(set: &ExportSet, jobs: usize) -> Result<BaselineRun, EvaluateError> {
    let mut out = Vec::new();
    let files: BTreeSet<(&str, Option<&str>)> = set
        .folds
        .iter()
        .flat_map(|f| f.queries.iter().chain(&f.references))
        .map(|r| {
            let mask = (r.kind.as_deref() == Some("model_view"))
                .then_some(r.mask_file.as_deref())
                .flatten();
            (r.file.as_str(), mask)
        })
        .collect();
    let masks: HashMap<&str, Option<&str>> = files.iter().copied().collect();
    let list: Vec<&str> = files.iter().map(|(f, _)| *f).collect();
    let descriptors = describe_all(set, &list, jobs, |bytes, file| {
        let mask =
            match masks.get(file).copied().flatten() {
                Some(mask) => Some(std::fs::read(set.dir.join(mask)).map_err(|source| {
                    PictureError::Mask {
                        mask: mask.to_owned(),
                        source,
                    }
                })?),
                None => None,
            };
        Ok(appearance::short_descriptor(bytes, mask.as_deref())?)
    })?;
    for fold in &set.folds {
        let products = short_products(set, fold);
        let index: HashMap<&str, usize> = products
            .iter()
            .enumerate()
            .map(|(i, p)| (p.as_str(), i))
            .collect();
        let train: Vec<(usize, Vec<f32>)> = fold
            .references
            .iter()
            .filter_map(|r| {
                let p = *index.get(r.product_id.as_deref()?)?;
                Some((p, descriptors[r.file.as_str()].clone()))
            })
            .collect();
        let queries: Vec<Vec<f32>> = fold
            .queries
            .iter()
            .map(|r| descriptors[r.file.as_str()].clone())
            .collect();
        let scores = appearance::product_scores(&queries, &train, products.len(), jobs);
        for (row, per_product) in fold.queries.iter().zip(scores) {
            for (p, score) in per_product.into_iter().enumerate() {
                if score.is_finite() {
                    out.push(ShortPrediction {
                        line: 0,
                        fold: Some(fold.name.clone()),
                        record_id: row.record_id.clone(),
                        score: Some(ProductScore {
                            product_id: products[p].clone(),
                            score,
                        }),
                        confidence: None,
                        abstain: None,
                    });
                }
            }
        }
    }
    Ok(BaselineRun {
        predictions: Predictions::Short(out),
        parameters: appearance::short_parameters(),
    })
}

fn rsm_prediction(fold: &Fold, row: &Row, database_index: usize) -> RsmPrediction {
    RsmPrediction {
        line: 0,
        fold: Some(fold.name.clone()),
        record_id: row.record_id.clone(),
        estimate: Some(Estimate::Matched(
            fold.references[database_index].record_id.clone(),
        )),
        confidence: None,
        abstain: None,
    }
}

/// Why one file of an export could not be described; each becomes a line of
/// [`EvaluateError::Pictures`], after the file's name.
#[derive(Debug, thiserror::Error)]
enum PictureError {
    #[error("{source}")]
    Read { source: std::io::Error },
    #[error("{mask}: {source}")]
    Mask {
        mask: String,
        source: std::io::Error,
    },
    #[error(transparent)]
    Describe(#[from] appearance::AppearanceError),
}

/// Describes every file once, on `jobs` threads; an unreadable file is an error naming it.
fn describe_all<'a>(
    set: &ExportSet,
    files: &[&'a str],
    jobs: usize,
    describe: impl Fn(&[u8], &str) -> Result<Vec<f32>, PictureError> + Sync,
) -> Result<HashMap<&'a str, Vec<f32>>, EvaluateError> {
    let next = AtomicUsize::new(0);
    let jobs = jobs.clamp(1, files.len().max(1));
    let results: Vec<(usize, Result<Vec<f32>, PictureError>)> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..jobs)
            .map(|_| {
                scope.spawn(|| {
                    let mut out = Vec::new();
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(file) = files.get(i) else { break };
                        let result = std::fs::read(set.dir.join(file))
                            .map_err(|source| PictureError::Read { source })
                            .and_then(|bytes| describe(&bytes, file));
                        out.push((i, result));
                    }
                    out
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().unwrap_or_default())
            .collect()
    });
    let mut out = HashMap::with_capacity(files.len());
    let mut failures = Vec::new();
    for (i, result) in results {
        match result {
            Ok(d) => {
                out.insert(files[i], d);
            }
            Err(e) => failures.push(format!("{}: {e}", files[i])),
        }
    }
    if !failures.is_empty() {
        failures.sort();
        return Err(EvaluateError::Pictures(failures));
    }
    if out.len() != files.len() {
        return Err(EvaluateError::Pictures(vec![
            "a worker stopped before describing every picture".into(),
        ]));
    }
    Ok(out)
}
