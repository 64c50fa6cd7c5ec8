//! RSM's published tables (SPEC §7): Tables 8, 9 and 11, LSD-SLAM's text figures and the
//! RANDOM sanity check.

use curator_schema::{BenchmarkId, Rendition};

use super::{PublishedEntry, PublishedFigure};
use crate::benchmarks::Arrangement;
use crate::description::Dataset;

const RSM_APPEARANCE_FRAMES: Rendition = Rendition::new(208, 117);
const LSD_SLAM_FRAMES: Rendition = Rendition::new(1024, 576);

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

pub(super) const SUB_CELL: &str = "sub-cell regression, 16 wide cells";
pub(super) const ARGMAX: &str = "cell-level argmax, 40 narrow cells (0.61 m)";

const LSD_SLAM_ODOMETRY: &str = "LSD-SLAM is an odometry method, not a best-match one: it is \
     not a row of Table 8 and must not be compared as one";
const LSD_SLAM_RENDITION: &str = "measured on 1024×576 frames, not the 208×117 frames of the \
     appearance methods and of today's exports";
const LSD_SLAM_RECOVERY: &str = "run with a tracking-recovery exception (Table 11 says tracking \
     was lost in about 40 % of sequences); curator has no such exception";

pub(super) fn rsm_table_8() -> PublishedEntry {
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

pub(super) fn rsm_lsd_slam() -> PublishedEntry {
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
pub(super) fn rsm_table_9(lsd_slam: bool) -> PublishedEntry {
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

pub(super) fn rsm_random() -> PublishedEntry {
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

/// How the folds of `rsm-cross-device` follow the source's cross-device protocol, and where
/// they had to choose.
const CROSS_DEVICE_DIFFERENCE: &str = "the folds of rsm-cross-device follow the source's \
     arrangement: each fold's database is the passes of one corridor filmed with one device but \
     one, and its queries are that held-out pass and every pass filmed with the other device, \
     so most queries come from the other device; results are reported per query device \
     (`by_device`) and pooled, the pooled figure being the comparable one. Holding out one pass \
     of the database device is curator's reading of \"all the combinations of remaining \
     passes\"";
const CROSS_DEVICE_UNSAID: &str = "the source does not say how many passes made the \
     dictionary, whether the database was the same passes, or which corridors were used";

pub(super) fn rsm_table_11_place_cells() -> PublishedEntry {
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

pub(super) fn rsm_table_11_lsd_slam() -> PublishedEntry {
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
