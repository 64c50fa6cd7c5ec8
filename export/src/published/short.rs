//! SHORT's published tables (SPEC §7): Tables 2, 3 (with Table 4, which repeats it) and 5.

use curator_schema::{BenchmarkId, FirstRelease, QueryGroup, TrainingSubset};

use super::{PublishedEntry, PublishedFigure};
use crate::benchmarks::Arrangement;
use crate::description::Dataset;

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

pub(super) fn short_table_2(group: QueryGroup) -> PublishedEntry {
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
        applies_to: vec![
            BenchmarkId::ShortGroup {
                products: FirstRelease::Short30,
                group,
            },
            BenchmarkId::ShortSubset {
                group,
                subset: TrainingSubset::Ts1,
            },
        ],
        notes: vec![SHORT_AP_NOTE, SHORT_RENDITION_NOTE],
        figures: vec![
            PublishedFigure::new("HA-4000", "mAP", "percent")
                .value(ha4000_map(group))
                .reading(AP_RULE_READING),
        ],
    }
}

/// Table 3's stills columns (on ST-SG) or its video-frames columns (on VF-SG).
pub(super) fn short_table_3(video: bool) -> PublishedEntry {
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
        applies_to: vec![
            BenchmarkId::ShortGroup {
                products: FirstRelease::Short30,
                group,
            },
            BenchmarkId::ShortSubset {
                group,
                subset: TrainingSubset::Ts1,
            },
        ],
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

pub(super) fn short_table_5() -> PublishedEntry {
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
        applies_to: vec![BenchmarkId::ShortVfVote],
        notes: vec![
            "the source's products had twelve videos each; short30-vf-vote votes over every \
             video of the release, of both sessions",
            "the source numbers products 1, 2, 3, …; they are read as prd001, prd002, prd003, …",
            "the source does not say whether the videos are of the sighted session, the \
             blindfolded one or both",
            SHORT_RENDITION_NOTE,
        ],
        figures,
    }
}
