//! The baseline scores published with RSM and SHORT, as data, and `baselines.json`, which
//! attaches the ones that apply to a benchmark beside the scores curator computed itself.
//!
//! Every figure is copied as printed in the source (SPEC §7). A cell the source left empty
//! ("–") has no figure at all: it is not reported, which is not the same as zero.
//!
//! The figures are grouped in entries, one per source table (or section) and per part of it
//! that was measured on its own terms: a query group, a rendition. An entry carries its source,
//! the protocol as the source states it, the facts of that protocol a benchmark must share to
//! be compared with it ([`ProtocolKey`]), the rendition it was measured on, the benchmarks it
//! applies to, and notes for what the source leaves ambiguous. A figure attaches to a benchmark
//! only through an entry that names it; the tests check that every such benchmark has the
//! entry's protocol.

use curator_schema::{BenchmarkId, FirstRelease, QueryGroup, Rendition};
use serde::Serialize;

use crate::benchmarks::{Arrangement, Benchmark, ProtocolKey, exported_rendition};
use crate::description::Dataset;

const RSM_APPEARANCE_FRAMES: Rendition = Rendition::new(208, 117);
const LSD_SLAM_FRAMES: Rendition = Rendition::new(1024, 576);

/// One published table, or the part of it measured on one protocol and rendition.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PublishedEntry {
    /// Where in the source the figures are printed: `Table 3`, `§4.7 text`, `Fig. 26`.
    pub source: &'static str,
    /// What the table reports, in a few words.
    pub title: &'static str,
    /// The protocol as the source states it.
    pub protocol: &'static str,
    pub dataset: Dataset,
    /// SHORT: the products whose model views were the database.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub products: Option<FirstRelease>,
    /// SHORT: the query group the figures are of.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub group: Option<QueryGroup>,
    pub arrangement: Arrangement,
    /// The size of the pictures the figures were measured on; `null` where the source does
    /// not state it or no picture is involved (a note says which).
    pub rendition: Option<Rendition>,
    /// The benchmarks whose protocol is the entry's; empty where curator has none yet.
    pub applies_to: Vec<BenchmarkId>,
    /// What the source leaves ambiguous, and how the figures were read.
    pub notes: Vec<&'static str>,
    pub figures: Vec<PublishedFigure>,
}

impl PublishedEntry {
    /// The facts of the source's protocol a benchmark must share to be compared with it.
    pub fn key(&self) -> ProtocolKey {
        ProtocolKey {
            dataset: self.dataset,
            products: self.products,
            group: self.group,
            arrangement: self.arrangement,
        }
    }
}

/// One published figure, or one published statement (the RANDOM sanity check has no value).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PublishedFigure {
    pub method: &'static str,
    /// `mAP`, `accuracy`, `vote_accuracy`, `mean_abs_error_m`, `sigma_epsilon_m`,
    /// `plus_minus_m`, `std_abs_error_m`, `min_abs_error_m`, `max_abs_error_m`,
    /// `auc_percent_min`, `auc_percent_max`, `p_abs_error_le_x`, `percent_abs_error_below_x`
    /// or `sanity_check`.
    pub metric: &'static str,
    /// `percent`, `m` or `fraction`; absent for a statement without a value.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unit: Option<&'static str>,
    /// The variant of the method where the table has more than one (place cells).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub variant: Option<&'static str>,
    /// The product of a per-product figure.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub product: Option<&'static str>,
    /// The number of frames voted on, for a vote accuracy.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frames: Option<u32>,
    /// The error bound x of a `p_abs_error_le_x` or `percent_abs_error_below_x` row, in
    /// metres.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub x_m: Option<f64>,
    /// A single figure.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub value: Option<f64>,
    /// The average of a figure given with its range (over products for SHORT, over
    /// Monte-Carlo runs for the RSM CDF table).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub average: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max: Option<f64>,
    /// The spread printed beside a vote accuracy (the std across videos).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub std: Option<f64>,
    /// What the figure is read as, where the source does not define it exactly (the AP rule,
    /// the kind of accuracy, what σε spreads over).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reading: Option<&'static str>,
    /// Where the figure is printed, when not in the entry's own source (text beside a table).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub source: Option<&'static str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<&'static str>,
}

impl PublishedFigure {
    fn new(method: &'static str, metric: &'static str, unit: &'static str) -> Self {
        Self {
            method,
            metric,
            unit: Some(unit),
            variant: None,
            product: None,
            frames: None,
            x_m: None,
            value: None,
            average: None,
            min: None,
            max: None,
            std: None,
            reading: None,
            source: None,
            note: None,
        }
    }

    fn value(mut self, value: f64) -> Self {
        self.value = Some(value);
        self
    }

    /// Sets min, max and average from a `[min, max, average]` triple, the order the SHORT
    /// methods table prints them in.
    fn range(mut self, [min, max, average]: [f64; 3]) -> Self {
        self.min = Some(min);
        self.max = Some(max);
        self.average = Some(average);
        self
    }

    fn reading(mut self, reading: &'static str) -> Self {
        self.reading = Some(reading);
        self
    }

    fn note(mut self, note: &'static str) -> Self {
        self.note = Some(note);
        self
    }
}

// ---------------------------------------------------------------------------------------------
// SHORT

/// Table 2: the published HA-4000 mAP of a query group.
fn ha4000_map(group: QueryGroup) -> f64 {
    match group {
        QueryGroup::StSg => 45.86,
        QueryGroup::VfSg => 36.86,
        QueryGroup::StBf => 27.56,
        QueryGroup::VfBf => 26.03,
    }
}

/// One row of Table 3: per-product `[min, max, average]`, `None` where the source prints "–".
struct MethodRow {
    method: &'static str,
    stills_map: Option<[f64; 3]>,
    stills_accuracy: Option<[f64; 3]>,
    video_map: Option<[f64; 3]>,
    video_accuracy: Option<[f64; 3]>,
}

const SHORT_METHODS: [MethodRow; 9] = [
    MethodRow {
        method: "Descriptor match",
        stills_map: Some([25.11, 86.65, 55.72]),
        stills_accuracy: Some([61.43, 95.26, 77.51]),
        video_map: None,
        video_accuracy: Some([19.70, 48.98, 32.43]),
    },
    MethodRow {
        method: "HA-500",
        stills_map: Some([6.23, 66.54, 24.54]),
        stills_accuracy: Some([49.32, 85.55, 61.38]),
        video_map: Some([5.86, 62.43, 22.39]),
        video_accuracy: Some([50.00, 85.82, 61.09]),
    },
    MethodRow {
        method: "HA-4000",
        stills_map: Some([10.40, 91.34, 45.86]),
        stills_accuracy: Some([50.00, 93.53, 70.23]),
        video_map: Some([9.12, 72.24, 36.86]),
        video_accuracy: Some([50.15, 89.101, 68.25]),
    },
    MethodRow {
        method: "LLC-KP-500",
        stills_map: Some([0.90, 62.31, 13.03]),
        stills_accuracy: Some([47.99, 92.57, 70.67]),
        video_map: Some([0.53, 57.55, 10.19]),
        video_accuracy: Some([48.19, 82.50, 67.01]),
    },
    MethodRow {
        method: "LLC-KP-4000",
        stills_map: Some([0.89, 79.06, 19.73]),
        stills_accuracy: Some([50.00, 97.64, 69.72]),
        video_map: Some([0.56, 70.47, 14.00]),
        video_accuracy: Some([48.89, 83.13, 67.74]),
    },
    MethodRow {
        method: "LLC-S8-500",
        stills_map: Some([0.96, 59.85, 12.87]),
        stills_accuracy: Some([52.22, 86.94, 69.37]),
        video_map: Some([0.43, 38.71, 9.08]),
        video_accuracy: Some([51.46, 91.88, 69.41]),
    },
    MethodRow {
        method: "LLC-S8-4000",
        stills_map: Some([1.12, 65.38, 17.89]),
        stills_accuracy: Some([44.03, 87.85, 71.14]),
        video_map: Some([0.67, 47.37, 11.20]),
        video_accuracy: Some([49.03, 88.13, 68.38]),
    },
    MethodRow {
        method: "FV-S3-256",
        stills_map: Some([4.55, 63.39, 20.54]),
        stills_accuracy: Some([50.00, 93.19, 73.73]),
        video_map: None,
        video_accuracy: None,
    },
    MethodRow {
        method: "FV-S8-256",
        stills_map: Some([3.40, 61.26, 18.39]),
        stills_accuracy: Some([50.00, 83.68, 68.44]),
        video_map: None,
        video_accuracy: None,
    },
];

/// The methods whose Table 3 averages Table 4 prints again (stills and video mAP).
const TABLE_4_METHODS: [&str; 4] = ["HA-4000", "HA-500", "LLC-S8-4000", "FV-S8-256"];

/// The one figure of Table 3 printed with three decimals.
const SHORT_ODD_FIGURE: f64 = 89.101;
const SHORT_ODD_FIGURE_NOTE: &str = "the maximum 89.101 is printed so in the source (three \
     decimals where every other figure has two); kept as published, possibly a misprint";

const AP_RULE_READING: &str = "mean over products of AP by the VOC 2007 11-point rule, \
     believed likelier (the source compares its mAPs with VOC-2007 figures and does not state \
     its rule); curator's default is VOC 2010+, every recall point";
const BALANCED_READING: &str = "per-product balanced one-against-all accuracy, (TPR + TNR) / \
     2, over all queries: fits this SVM-based row (several minima of the table are exactly \
     50.00, a product never answered)";
const TOP1_RECALL_READING: &str = "per-product top-1 recall (the share of a product's queries \
     whose top answer is that product): a minimum of 19.70 cannot be balanced one-against-all \
     accuracy, whose true-negative rate over 29 other products keeps it near or above one half";
const DESCRIPTOR_STILLS_READING: &str = "not settled by the figures (a minimum of 61.43 fits \
     either reading); per-product top-1 recall believed likelier, as for the same method's \
     video-frames column";

const SHORT_RENDITION_NOTE: &str = "the source does not state the size of the model views or \
     queries the figures were measured on (model views exist as 4928×3264 originals and \
     986×653; exports hold 986×653)";
const SHORT_AP_NOTE: &str = "mAP: the source does not state its AP rule; it compares its mAPs \
     with VOC-2007 figures, so the VOC 2007 11-point rule is believed likelier for these numbers \
     (each mAP's `reading` says so); curator reports VOC 2010+ by default";

fn short_table_2(group: QueryGroup) -> PublishedEntry {
    PublishedEntry {
        source: "Table 2",
        title: "SHORT HA-4000 mAP per query group",
        protocol: "the query group's queries against \"the database of 1,080 models\": the \
                   model views of the 30 SHORT-30 products (30 products × 36 views); mAP over \
                   products",
        dataset: Dataset::Short,
        products: Some(FirstRelease::Short30),
        group: Some(group),
        arrangement: Arrangement::GroupAgainstModelViews,
        rendition: None,
        applies_to: vec![BenchmarkId::ShortGroup {
            products: FirstRelease::Short30,
            group,
        }],
        notes: vec![SHORT_AP_NOTE, SHORT_RENDITION_NOTE],
        figures: vec![
            PublishedFigure::new("HA-4000", "mAP", "percent")
                .value(ha4000_map(group))
                .reading(AP_RULE_READING),
        ],
    }
}

/// Table 3's stills columns (on ST-SG) or its video-frames columns (on VF-SG).
fn short_table_3(video: bool) -> PublishedEntry {
    let group = if video {
        QueryGroup::VfSg
    } else {
        QueryGroup::StSg
    };
    let mut figures = Vec::new();
    for row in &SHORT_METHODS {
        let (map, accuracy) = if video {
            (row.video_map, row.video_accuracy)
        } else {
            (row.stills_map, row.stills_accuracy)
        };
        if let Some(triple) = map {
            let mut figure = PublishedFigure::new(row.method, "mAP", "percent")
                .range(triple)
                .reading(AP_RULE_READING);
            if TABLE_4_METHODS.contains(&row.method) {
                figure = figure.note(
                    "its average is printed again in Table 4 (dataset comparison); attached \
                     once, here",
                );
            }
            figures.push(figure);
        }
        if let Some(triple) = accuracy {
            let reading = match (row.method, video) {
                ("Descriptor match", true) => TOP1_RECALL_READING,
                ("Descriptor match", false) => DESCRIPTOR_STILLS_READING,
                _ => BALANCED_READING,
            };
            let mut figure = PublishedFigure::new(row.method, "accuracy", "percent")
                .range(triple)
                .reading(reading);
            if triple.contains(&SHORT_ODD_FIGURE) {
                figure = figure.note(SHORT_ODD_FIGURE_NOTE);
            }
            figures.push(figure);
        }
    }
    PublishedEntry {
        source: "Table 3",
        title: if video {
            "SHORT methods, video-frames columns: per-product minimum, maximum and average"
        } else {
            "SHORT methods, stills columns: per-product minimum, maximum and average"
        },
        protocol: "59,226 queries (stills and video frames; a subset of the 134,524) against \
                   the 1,080 model views of the 30 SHORT-30 products; mAP and accuracy per \
                   product, printed as minimum / maximum / average",
        dataset: Dataset::Short,
        products: Some(FirstRelease::Short30),
        group: Some(group),
        arrangement: Arrangement::GroupAgainstModelViews,
        rendition: None,
        applies_to: vec![BenchmarkId::ShortGroup {
            products: FirstRelease::Short30,
            group,
        }],
        notes: vec![
            if video {
                "the table names no query group: its video-frames columns are read as VF-SG, \
                 because the HA-4000 average (36.86) equals Table 2's VF-SG figure and Table 4 \
                 calls the same figures SHORT-VF"
            } else {
                "the table names no query group: its stills columns are read as ST-SG, \
                 because the HA-4000 average (45.86) equals Table 2's ST-SG figure and Table 4 \
                 calls the same figures SHORT-ST"
            },
            "the source used 59,226 queries, stills and video frames together; a full-group \
             export has more (the published ST-SG group alone holds 2,797 stills and VF-SG \
             91,293 video frames), and the source does not say which queries were kept",
            "\"accuracy\" is not defined exactly in the source: each accuracy figure's \
             `reading` gives the reading that fits its row (balanced one-against-all for the \
             SVM-based rows, per-product top-1 recall for the descriptor-match video row)",
            SHORT_AP_NOTE,
            "Table 4 repeats the averages of HA-4000, HA-500, LLC-S8-4000 and FV-S8-256 \
             (SHORT-ST / SHORT-VF); they are attached once, here",
            "a cell the source prints as \"–\" has no figure",
            SHORT_RENDITION_NOTE,
        ],
        figures,
    }
}

/// Table 5: product (as printed), single-frame accuracy, then (accuracy, std) for each N.
const VOTE_FRAMES: [u32; 5] = [10, 30, 50, 70, 90];
/// A product's accuracy and std for each N of [`VOTE_FRAMES`].
type Votes = [(f64, f64); 5];
const VOTES: [(&str, f64, Votes); 6] = [
    (
        "prd001",
        37.9,
        [
            (85.7, 35.0),
            (85.7, 35.0),
            (85.7, 35.0),
            (92.9, 25.8),
            (92.9, 25.8),
        ],
    ),
    (
        "prd002",
        55.6,
        [
            (75.0, 43.3),
            (75.0, 43.3),
            (66.7, 47.1),
            (75.0, 43.3),
            (91.7, 27.6),
        ],
    ),
    (
        "prd003",
        40.9,
        [
            (73.3, 44.2),
            (73.3, 44.2),
            (80.0, 40.0),
            (80.0, 40.0),
            (80.0, 40.0),
        ],
    ),
    (
        "prd005",
        43.1,
        [
            (62.5, 48.4),
            (62.5, 48.4),
            (62.5, 48.4),
            (87.5, 33.1),
            (87.5, 33.1),
        ],
    ),
    (
        "prd006",
        80.6,
        [
            (92.3, 26.7),
            (100.0, 0.0),
            (100.0, 0.0),
            (100.0, 0.0),
            (100.0, 0.0),
        ],
    ),
    (
        "prd007",
        46.2,
        [
            (78.6, 41.0),
            (78.6, 41.0),
            (92.9, 25.8),
            (92.9, 25.8),
            (92.9, 25.8),
        ],
    ),
];

fn short_table_5() -> PublishedEntry {
    let mut figures = Vec::new();
    for (product, single, votes) in VOTES {
        let mut figure = PublishedFigure::new("Descriptor match", "accuracy", "percent")
            .value(single)
            .reading("single-frame accuracy over the product's video frames");
        figure.product = Some(product);
        figures.push(figure);
        for (frames, (accuracy, std)) in VOTE_FRAMES.into_iter().zip(votes) {
            let mut figure = PublishedFigure::new("Descriptor match", "vote_accuracy", "percent")
                .value(accuracy);
            figure.product = Some(product);
            figure.frames = Some(frames);
            figure.std = Some(std);
            figures.push(figure);
        }
    }
    PublishedEntry {
        source: "Table 5",
        title: "SHORT sequential-frame voting",
        protocol: "a video is classified by the majority vote of its first N query frames; \
                   accuracy = videos classified correctly / videos queried, per product over \
                   its twelve videos, with the std across videos; descriptor matching \
                   (source §2.2.4–2.2.5) against the SHORT-30 model views",
        dataset: Dataset::Short,
        products: Some(FirstRelease::Short30),
        group: None,
        arrangement: Arrangement::VideoVote,
        rendition: None,
        applies_to: Vec::new(),
        notes: vec![
            "no benchmark of this protocol exists yet (a voting benchmark of SHORT-30 videos), \
             so the entry attaches to none",
            "the source numbers products 1, 2, 3, …; they are read as prd001, prd002, prd003, …",
            "the source does not say whether the videos are of the sighted session, the \
             blindfolded one or both",
            SHORT_RENDITION_NOTE,
        ],
        figures,
    }
}

// ---------------------------------------------------------------------------------------------
// RSM

/// Table 8: µε (m), σε (m), AUC min (%), AUC max (%).
const RSM_BEST_MATCH: [(&str, [f64; 4]); 7] = [
    ("SF-GABOR", [1.59, 0.11, 96.11, 96.39]),
    ("DSIFT", [1.62, 0.11, 95.96, 96.31]),
    ("KP-SIFT", [2.14, 0.17, 94.58, 95.19]),
    ("LW-COLOR", [3.64, 1.13, 91.42, 92.25]),
    ("ST-GAUSS", [2.11, 0.24, 94.82, 95.57]),
    ("ST-GABOR", [2.54, 0.19, 93.90, 94.44]),
    ("HOG3D", [4.20, 1.33, 90.89, 91.83]),
];

/// Table 9: x (m), then SF-GABOR and LSD-SLAM as `[average, min, max]`.
const RSM_CDF: [(f64, [f64; 3], [f64; 3]); 10] = [
    (0.25, [0.23, 0.22, 0.25], [0.06, 0.05, 0.07]),
    (0.50, [0.53, 0.52, 0.55], [0.15, 0.14, 0.16]),
    (0.75, [0.67, 0.66, 0.69], [0.23, 0.21, 0.24]),
    (1.00, [0.73, 0.71, 0.74], [0.29, 0.28, 0.31]),
    (1.25, [0.80, 0.79, 0.82], [0.36, 0.34, 0.37]),
    (1.50, [0.85, 0.84, 0.86], [0.41, 0.40, 0.42]),
    (1.75, [0.89, 0.88, 0.90], [0.47, 0.46, 0.49]),
    (2.00, [0.92, 0.92, 0.94], [0.51, 0.50, 0.53]),
    (2.25, [0.94, 0.93, 0.95], [0.55, 0.54, 0.57]),
    (2.50, [0.96, 0.95, 0.97], [0.60, 0.58, 0.61]),
];

/// The text figures beside Table 9: the share of errors below 2.5 m, then within a ≈3 m
/// grid cell, in percent, for SF-GABOR and LSD-SLAM.
const RSM_CDF_TEXT: [(f64, f64); 2] = [(95.95, 59.88), (98.25, 69.59)];

/// Table 11: method, then mean / std / min / max of |ε| in metres.
const PLACE_CELLS_SUB_CELL: [(&str, [f64; 4]); 5] = [
    ("SIFT", [3.42, 2.72, 0.38, 6.47]),
    ("DSIFT", [2.78, 2.45, 0.47, 6.54]),
    ("SF-GABOR", [2.49, 2.07, 0.46, 5.60]),
    ("ST-GABOR", [7.94, 5.54, 2.63, 10.45]),
    ("ST-GAUSS", [3.18, 2.64, 0.45, 7.17]),
];
const PLACE_CELLS_ARGMAX: [(&str, [f64; 4]); 5] = [
    ("SIFT", [4.48, 5.14, 0.34, 7.56]),
    ("DSIFT", [4.10, 5.64, 0.31, 6.10]),
    ("SF-GABOR", [4.81, 7.11, 0.68, 8.47]),
    ("ST-GABOR", [9.65, 9.19, 3.67, 13.13]),
    ("ST-GAUSS", [3.79, 5.44, 0.69, 8.12]),
];
const PLACE_CELLS_LSD_SLAM: [f64; 4] = [2.48, 2.37, 1.21, 3.20];

const SUB_CELL: &str = "sub-cell regression, 16 wide cells";
const ARGMAX: &str = "cell-level argmax, 40 narrow cells (0.61 m)";

const LSD_SLAM_ODOMETRY: &str = "LSD-SLAM is an odometry method, not a best-match one: it is \
     not a row of Table 8 and must not be compared as one";
const LSD_SLAM_RENDITION: &str = "measured on 1024×576 frames, not the 208×117 frames of the \
     appearance methods and of today's exports";
const LSD_SLAM_RECOVERY: &str = "run with a tracking-recovery exception (Table 11 says tracking \
     was lost in about 40 % of sequences); curator has no such exception";

fn rsm_table_8() -> PublishedEntry {
    let mut figures = Vec::new();
    for (method, [mean, sigma, auc_min, auc_max]) in RSM_BEST_MATCH {
        figures.push(PublishedFigure::new(method, "mean_abs_error_m", "m").value(mean));
        figures.push(
            PublishedFigure::new(method, "sigma_epsilon_m", "m")
                .value(sigma)
                .reading(
                    "σε as printed: read as the spread of the mean |ε| over the permuted runs, \
                     not the per-query standard deviation (the source is ambiguous)",
                ),
        );
        figures.push(PublishedFigure::new(method, "auc_percent_min", "percent").value(auc_min));
        figures.push(PublishedFigure::new(method, "auc_percent_max", "percent").value(auc_max));
    }
    PublishedEntry {
        source: "Table 8",
        title: "RSM best-match localisation: µε, σε and the AUC range",
        protocol: "leave one journey out, best match: a query's estimate is the position of \
                   its best-matching database frame; 208×117 frames; \"a subset of the complete \
                   RSM dataset\"; the estimates come from permuting the queries, the dictionary \
                   and the database paths",
        dataset: Dataset::Rsm,
        products: None,
        group: None,
        arrangement: Arrangement::LeaveOneJourneyOut,
        rendition: Some(RSM_APPEARANCE_FRAMES),
        applies_to: vec![BenchmarkId::RsmLoo],
        notes: vec![
            "σε cannot be a per-query spread (0.11 m beside a mean of 1.59 m, with \
             P(|ε| ≤ 0.25 m) = 0.23): it reads as the spread of the mean error over the \
             permuted runs, and the source is ambiguous; curator's `std` is the per-query \
             population std and is not the comparable figure, the std of the mean over \
             bootstrap runs is",
            "measured on \"a subset of the complete RSM dataset\"; the source does not say \
             which passes, so a full export has more queries",
            "the AUC minimum and maximum are over the permuted runs",
        ],
        figures,
    }
}

fn rsm_lsd_slam() -> PublishedEntry {
    PublishedEntry {
        source: "§4.7 text",
        title: "RSM LSD-SLAM localisation error and AUC",
        protocol: "box plots over corridors C1 and C3 for multiple leave-one-out passes \
                   (µe = 2.48 ± 2.37 m); \"Area-Under-Curve comparisons\" by leave-one-out \
                   without frame sampling (AUC 89.71–90.61 %)",
        dataset: Dataset::Rsm,
        products: None,
        group: None,
        arrangement: Arrangement::LeaveOneJourneyOut,
        rendition: Some(LSD_SLAM_FRAMES),
        applies_to: vec![BenchmarkId::RsmLoo],
        notes: vec![
            LSD_SLAM_ODOMETRY,
            LSD_SLAM_RENDITION,
            LSD_SLAM_RECOVERY,
            "the error figures are over corridors C1 and C3 only",
        ],
        figures: vec![
            PublishedFigure::new("LSD-SLAM", "mean_abs_error_m", "m").value(2.48),
            PublishedFigure::new("LSD-SLAM", "plus_minus_m", "m")
                .value(2.37)
                .reading(
                    "the ± of \"2.48 ± 2.37 m\" as printed; the source does not say whether it \
                     is the per-query standard deviation or a spread over runs",
                ),
            PublishedFigure::new("LSD-SLAM", "auc_percent_min", "percent").value(89.71),
            PublishedFigure::new("LSD-SLAM", "auc_percent_max", "percent").value(90.61),
        ],
    }
}

/// Table 9's column of one method, with the text figures beside it.
fn rsm_table_9(lsd_slam: bool) -> PublishedEntry {
    let method = if lsd_slam { "LSD-SLAM" } else { "SF-GABOR" };
    let mut figures = Vec::new();
    for (x_m, sf_gabor, lsd) in RSM_CDF {
        let [average, min, max] = if lsd_slam { lsd } else { sf_gabor };
        let mut figure = PublishedFigure::new(method, "p_abs_error_le_x", "fraction");
        figure.x_m = Some(x_m);
        figure.average = Some(average);
        figure.min = Some(min);
        figure.max = Some(max);
        figures.push(figure);
    }
    let [(below, below_lsd), (cell, cell_lsd)] = RSM_CDF_TEXT;
    let mut below_2_5 = PublishedFigure::new(method, "percent_abs_error_below_x", "percent")
        .value(if lsd_slam { below_lsd } else { below })
        .reading("the share of the sampled CDF values with an error below 2.5 m, on average");
    below_2_5.x_m = Some(2.5);
    below_2_5.source = Some("text beside Table 9");
    figures.push(below_2_5);
    let mut within_cell = PublishedFigure::new(method, "percent_abs_error_below_x", "percent")
        .value(if lsd_slam { cell_lsd } else { cell })
        .reading("the share of errors within a grid cell of about 3 m");
    within_cell.x_m = Some(3.0);
    within_cell.source = Some("text of a later chapter");
    within_cell.note = Some("the cell is \"≈3 m\" in the source; x = 3.0 is approximate");
    figures.push(within_cell);

    let mut notes = vec![
        "each figure is the average, minimum and maximum over Monte-Carlo runs of 10 million \
         random queries drawn from all the error measurements (Fig. 29), not curator's 1,000 \
         runs of 10,000; curator's full-sample P(|ε| ≤ x) with its band is not the comparable \
         figure, the average over bootstrap runs is",
    ];
    if lsd_slam {
        notes.extend([LSD_SLAM_ODOMETRY, LSD_SLAM_RENDITION, LSD_SLAM_RECOVERY]);
    }
    PublishedEntry {
        source: "Table 9",
        title: if lsd_slam {
            "RSM P(|ε| ≤ x), LSD-SLAM column"
        } else {
            "RSM P(|ε| ≤ x), SF-GABOR column"
        },
        protocol: "leave one journey out; P(|ε| ≤ x) for x = 0.25 … 2.50 m as average (min, \
                   max) over Monte-Carlo runs (Fig. 29: 10 million random queries sampled from \
                   all the error measurements)",
        dataset: Dataset::Rsm,
        products: None,
        group: None,
        arrangement: Arrangement::LeaveOneJourneyOut,
        rendition: Some(if lsd_slam {
            LSD_SLAM_FRAMES
        } else {
            RSM_APPEARANCE_FRAMES
        }),
        applies_to: vec![BenchmarkId::RsmLoo],
        notes,
        figures,
    }
}

fn rsm_random() -> PublishedEntry {
    let mut random = PublishedFigure::new("RANDOM", "sanity_check", "")
        .note("no figure published: RANDOM must score far below every real method");
    random.unit = None;
    PublishedEntry {
        source: "Fig. 26",
        title: "RSM RANDOM sanity check",
        protocol: "a RANDOM method (a random database frame for every query) must score far \
                   below every real method",
        dataset: Dataset::Rsm,
        products: None,
        group: None,
        arrangement: Arrangement::LeaveOneJourneyOut,
        rendition: None,
        applies_to: vec![BenchmarkId::RsmLoo],
        notes: vec![
            "published beside the leave-one-journey-out results; RANDOM looks at no pixel, so \
             no rendition applies",
        ],
        figures: vec![random],
    }
}

const CROSS_DEVICE_PROTOCOL: &str = "\"a dictionary based on a single device type was used, \
     but all the combinations of remaining passes were submitted as queries\", the majority of \
     the queries coming from the other device; 208×117 frames";

/// How the source's cross-device protocol differs from the folds of `rsm-cross-device`.
const CROSS_DEVICE_DIFFERENCE: &str = "the folds of rsm-cross-device differ from the source's \
     arrangement: each fold's database is every pass of one corridor filmed with one device and \
     its queries are only the passes filmed with the other device, so no query comes from the \
     database's own device; in the source the dictionary came from one device's passes and \
     every remaining pass of both devices was a query, pooled in one figure. The figures are \
     attached for reference, not as a like-for-like comparison";
const CROSS_DEVICE_UNSAID: &str = "the source does not say how many passes made the \
     dictionary, whether the database was the same passes, or which corridors were used";

fn rsm_table_11_place_cells() -> PublishedEntry {
    let mut figures = Vec::new();
    for (variant, rows) in [
        (SUB_CELL, &PLACE_CELLS_SUB_CELL),
        (ARGMAX, &PLACE_CELLS_ARGMAX),
    ] {
        for &(method, values) in rows {
            figures.extend(place_cell_figures(method, Some(variant), values));
        }
    }
    PublishedEntry {
        source: "Table 11",
        title: "RSM artificial place cells: mean / std / min / max of |ε|",
        protocol: CROSS_DEVICE_PROTOCOL,
        dataset: Dataset::Rsm,
        products: None,
        group: None,
        arrangement: Arrangement::DatabaseFromOneDevice,
        rendition: Some(RSM_APPEARANCE_FRAMES),
        applies_to: vec![BenchmarkId::RsmCrossDevice],
        notes: vec![
            CROSS_DEVICE_DIFFERENCE,
            CROSS_DEVICE_UNSAID,
            PLACE_CELL_EXTREMES,
            "artificial place cells are a different method family from best-match \
             localisation; the two variants are told apart by `variant`",
        ],
        figures,
    }
}

fn rsm_table_11_lsd_slam() -> PublishedEntry {
    PublishedEntry {
        source: "Table 11",
        title: "RSM LSD-SLAM row of the place-cells table: mean / std / min / max of |ε|",
        protocol: CROSS_DEVICE_PROTOCOL,
        dataset: Dataset::Rsm,
        products: None,
        group: None,
        arrangement: Arrangement::DatabaseFromOneDevice,
        rendition: Some(LSD_SLAM_FRAMES),
        applies_to: vec![BenchmarkId::RsmCrossDevice],
        notes: vec![
            "its mean and std equal the §4.7 leave-one-out figures (2.48 ± 2.37 m over C1 and \
             C3), and LSD-SLAM learns no dictionary: the row may repeat that result for \
             comparison rather than come from a cross-device run; the source does not say",
            CROSS_DEVICE_DIFFERENCE,
            LSD_SLAM_ODOMETRY,
            LSD_SLAM_RENDITION,
            LSD_SLAM_RECOVERY,
            PLACE_CELL_EXTREMES,
        ],
        figures: place_cell_figures("LSD-SLAM", None, PLACE_CELLS_LSD_SLAM),
    }
}

// Several rows have a standard deviation above half their range (ST-GABOR argmax: 9.19
// against 3.67–13.13), so the extremes cannot be over the same queries as the deviation.
const PLACE_CELL_EXTREMES: &str = "the minimum and maximum of |ε| are printed without saying \
     over what they are taken; they are not over the same queries as the std (several stds are \
     above half the range)";

fn place_cell_figures(
    method: &'static str,
    variant: Option<&'static str>,
    [mean, std, min, max]: [f64; 4],
) -> Vec<PublishedFigure> {
    [
        ("mean_abs_error_m", mean),
        ("std_abs_error_m", std),
        ("min_abs_error_m", min),
        ("max_abs_error_m", max),
    ]
    .into_iter()
    .map(|(metric, value)| {
        let mut figure = PublishedFigure::new(method, metric, "m").value(value);
        figure.variant = variant;
        figure
    })
    .collect()
}

// ---------------------------------------------------------------------------------------------
// Attaching

/// Every published entry of SPEC §7, in the order of the source: the SHORT tables, then the
/// RSM ones.
pub fn catalogue() -> Vec<PublishedEntry> {
    let mut entries: Vec<PublishedEntry> = QueryGroup::ALL.into_iter().map(short_table_2).collect();
    entries.push(short_table_3(false));
    entries.push(short_table_3(true));
    entries.push(short_table_5());
    entries.push(rsm_table_8());
    entries.push(rsm_lsd_slam());
    entries.push(rsm_table_9(false));
    entries.push(rsm_table_9(true));
    entries.push(rsm_table_11_place_cells());
    entries.push(rsm_table_11_lsd_slam());
    entries.push(rsm_random());
    entries
}

/// The published entries that apply to `benchmark`, in the order of the source; empty for a
/// benchmark whose protocol the source never ran.
pub fn published_for(benchmark: BenchmarkId) -> Vec<PublishedEntry> {
    catalogue()
        .into_iter()
        .filter(|e| e.applies_to.contains(&benchmark))
        .collect()
}

/// How many published figures apply to `benchmark`, over all its entries.
pub fn published_figure_count(benchmark: BenchmarkId) -> usize {
    published_for(benchmark)
        .iter()
        .map(|e| e.figures.len())
        .sum()
}

/// Why a benchmark has no published figures, for the note in `baselines.json` and the card;
/// `None` for a benchmark that has some.
pub fn missing_note(benchmark: BenchmarkId) -> Option<&'static str> {
    if !published_for(benchmark).is_empty() {
        return None;
    }
    Some(match benchmark {
        BenchmarkId::ShortGroup {
            products: FirstRelease::Short100,
            ..
        } => {
            "no published figure applies: the source never evaluated SHORT-100. Its SHORT \
             figures (Tables 2 and 3) rank the queries against \"the database of 1,080 \
             models\", the model views of the 30 SHORT-30 products, not against the model \
             views of all 100 products with 70 distractors; they attach to the short30 \
             benchmarks only"
        }
        BenchmarkId::ShortByVolunteer => {
            "no published figure applies: the published SHORT figures rank a whole query group \
             against the model views, not train/validation/test splits of the queries by \
             volunteer"
        }
        _ => "no published figure applies: the source did not evaluate this protocol",
    })
}

/// `baselines.json`: the published entries for `benchmark` and the scores curator computed,
/// kept apart, as pretty JSON with a trailing newline. A benchmark without published figures
/// carries a `note` saying why. `rendition` is the size of the export's own pictures, beside
/// the one each entry was measured on.
pub fn baselines_json(benchmark: BenchmarkId, computed: &[serde_json::Value]) -> String {
    #[derive(Serialize)]
    struct Baselines<'a> {
        benchmark: BenchmarkId,
        rendition: Rendition,
        #[serde(skip_serializing_if = "Option::is_none")]
        note: Option<&'static str>,
        published: Vec<PublishedEntry>,
        computed: &'a [serde_json::Value],
    }
    let baselines = Baselines {
        benchmark,
        rendition: exported_rendition(Benchmark::of(benchmark).dataset),
        note: missing_note(benchmark),
        published: published_for(benchmark),
        computed,
    };
    let mut text = serde_json::to_string_pretty(&baselines).expect("baselines serialise to JSON");
    text.push('\n');
    text
}

#[cfg(test)]
mod tests;
