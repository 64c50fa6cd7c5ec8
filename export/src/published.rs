//! The baseline scores published with RSM and SHORT, as data, and `baselines.json`, which
//! attaches the ones that apply to a benchmark beside the scores curator computed itself.
//!
//! Every figure is copied as printed in the source tables (SPEC §7). A cell the source left
//! empty ("–") has no entry at all: it is not reported, which is not the same as zero.

use curator_schema::{BenchmarkId, Condition, QueryGroup};
use serde::Serialize;

const SOURCE_SHORT_GROUPS: &str = "SHORT HA-4000 mAP per query group (SPEC §7)";
const SOURCE_SHORT_METHODS: &str = "SHORT methods table (SPEC §7)";
const SOURCE_RSM_LOO: &str = "RSM leave-one-journey-out best-match table (SPEC §7)";
const SOURCE_RSM_CDF: &str = "RSM P(|ε| ≤ x) table (SPEC §7)";
const SOURCE_RSM_PLACE_CELLS: &str = "RSM artificial place cells figures (SPEC §7)";
const SOURCE_RSM_RANDOM: &str = "RSM RANDOM sanity check (SPEC §7)";

const LSD_SLAM_FRAMES: &str = "LSD-SLAM used 1024×576 frames, not the 208×117 of the other methods";

/// One published figure, or one published statement (the RANDOM sanity check has no value).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PublishedScore {
    pub method: &'static str,
    /// The table of SPEC §7 the figure comes from.
    pub source: &'static str,
    /// What was evaluated and how, including what the source leaves unsaid.
    pub protocol: String,
    /// `mAP`, `accuracy`, `mean_abs_error_m`, `std_abs_error_m`, `min_abs_error_m`,
    /// `max_abs_error_m`, `auc_percent_min`, `auc_percent_max`, `p_abs_error_le_x` or
    /// `sanity_check`.
    pub metric: &'static str,
    /// `percent`, `m` or `fraction`; absent for a statement without a value.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unit: Option<&'static str>,
    /// A single figure.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub value: Option<f64>,
    /// The error bound x of a `p_abs_error_le_x` row, in metres.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub x_m: Option<f64>,
    /// The average of a figure given with its range (over products for SHORT, over
    /// bootstrap runs for the RSM CDF table).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub average: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

impl PublishedScore {
    fn new(
        method: &'static str,
        source: &'static str,
        protocol: String,
        metric: &'static str,
        unit: &'static str,
    ) -> Self {
        Self {
            method,
            source,
            protocol,
            metric,
            unit: Some(unit),
            value: None,
            x_m: None,
            average: None,
            min: None,
            max: None,
            note: None,
        }
    }

    fn value(mut self, value: f64) -> Self {
        self.value = Some(value);
        self
    }

    /// Sets min, max and average from a `[min, max, average]` triple, the order the source
    /// prints them in.
    fn range(mut self, [min, max, average]: [f64; 3]) -> Self {
        self.min = Some(min);
        self.max = Some(max);
        self.average = Some(average);
        self
    }

    fn note(mut self, note: impl Into<String>) -> Self {
        self.note = Some(note.into());
        self
    }
}

/// The published HA-4000 mAP of a query group.
fn ha4000_map(group: QueryGroup) -> f64 {
    match group {
        QueryGroup::StSg => 45.86,
        QueryGroup::VfSg => 36.86,
        QueryGroup::StBf => 27.56,
        QueryGroup::VfBf => 26.03,
    }
}

/// One row of the SHORT methods table: per-product `[min, max, average]`, `None` where the
/// source prints "–".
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

/// The one figure of the SHORT methods table printed with three decimals.
const SHORT_ODD_FIGURE: f64 = 89.101;
const SHORT_ODD_FIGURE_NOTE: &str = "the maximum 89.101 is printed so in the source (three \
     decimals where every other figure has two); kept as published, possibly a misprint";

/// RSM leave-one-journey-out: mean abs error (m), std (m), AUC min (%), AUC max (%).
const RSM_LOO: [(&str, [f64; 4]); 8] = [
    ("SF-GABOR", [1.59, 0.11, 96.11, 96.39]),
    ("DSIFT", [1.62, 0.11, 95.96, 96.31]),
    ("KP-SIFT", [2.14, 0.17, 94.58, 95.19]),
    ("LW-COLOR", [3.64, 1.13, 91.42, 92.25]),
    ("ST-GAUSS", [2.11, 0.24, 94.82, 95.57]),
    ("ST-GABOR", [2.54, 0.19, 93.90, 94.44]),
    ("HOG3D", [4.20, 1.33, 90.89, 91.83]),
    ("LSD-SLAM", [2.48, 2.37, 89.71, 90.61]),
];

/// RSM P(|ε| ≤ x): x (m), then SF-GABOR and LSD-SLAM as `[average, min, max]`.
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

/// RSM artificial place cells: method, then mean / std / min / max of |ε| in metres.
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

/// The published figures that apply to `benchmark`, in the order of the source tables;
/// empty for a benchmark the published experiments did not use.
pub fn published_for(benchmark: BenchmarkId) -> Vec<PublishedScore> {
    match benchmark {
        BenchmarkId::RsmLoo => rsm_loo(),
        BenchmarkId::ShortGroup { group, .. } => short_group(group),
        BenchmarkId::RsmCrossDevice | BenchmarkId::ShortByVolunteer => Vec::new(),
    }
}

/// Why a benchmark has no published figures, for the note in `baselines.json`.
fn missing_note(benchmark: BenchmarkId) -> &'static str {
    match benchmark {
        BenchmarkId::RsmCrossDevice => {
            "no published scores apply: every published RSM figure follows the \
             leave-one-journey-out protocol (benchmark rsm-loo), not a database from one \
             device with queries from the other"
        }
        BenchmarkId::ShortByVolunteer => {
            "no published scores apply: the published SHORT figures rank a whole query group \
             against the model views, not train/validation/test splits of the queries by \
             volunteer"
        }
        _ => "no published scores are known for this benchmark",
    }
}

/// `baselines.json`: the published figures for `benchmark` and the scores curator computed,
/// kept apart, as pretty JSON with a trailing newline. A benchmark without published
/// figures carries a `note` saying why.
pub fn baselines_json(benchmark: BenchmarkId, computed: &[serde_json::Value]) -> String {
    #[derive(Serialize)]
    struct Baselines<'a> {
        benchmark: BenchmarkId,
        #[serde(skip_serializing_if = "Option::is_none")]
        note: Option<&'static str>,
        published: Vec<PublishedScore>,
        computed: &'a [serde_json::Value],
    }
    let published = published_for(benchmark);
    let note = published.is_empty().then(|| missing_note(benchmark));
    let baselines = Baselines {
        benchmark,
        note,
        published,
        computed,
    };
    let mut text = serde_json::to_string_pretty(&baselines).expect("baselines serialise to JSON");
    text.push('\n');
    text
}

fn short_group(group: QueryGroup) -> Vec<PublishedScore> {
    let name = group.name();
    let database_caveat = "The source does not say whether the database held the model views \
         of the 30 SHORT-30 products or of all 100 SHORT-100 products.";
    let mut scores = vec![
        PublishedScore::new(
            "HA-4000",
            SOURCE_SHORT_GROUPS,
            format!(
                "{name} queries ranked against the SHORT model views; mAP over products. \
                 {database_caveat}"
            ),
            "mAP",
            "percent",
        )
        .value(ha4000_map(group)),
    ];
    // The methods table names no query group, but its HA-4000 averages (45.86 stills, 36.86
    // video frames) are the ST-SG and VF-SG figures: it reports the sighted queries, and
    // attaching it to a blindfolded benchmark would compare unlike with unlike.
    if group.condition() != Condition::Sighted {
        return scores;
    }
    type Column = fn(&MethodRow) -> Option<[f64; 3]>;
    let (columns, map_of, accuracy_of): (&str, Column, Column) = if group.is_video() {
        ("video frames", |r| r.video_map, |r| r.video_accuracy)
    } else {
        ("stills", |r| r.stills_map, |r| r.stills_accuracy)
    };
    let protocol = format!(
        "{name} queries ranked against the SHORT model views ({columns} columns; the table \
         names no group, and its HA-4000 averages equal the {name} figure); per-product \
         minimum, maximum and average. Accuracy as published is per-product one-against-all. \
         {database_caveat}"
    );
    for row in &SHORT_METHODS {
        let figures: [(&'static str, Option<[f64; 3]>); 2] =
            [("mAP", map_of(row)), ("accuracy", accuracy_of(row))];
        for (metric, triple) in figures {
            let Some(triple) = triple else { continue };
            let mut score = PublishedScore::new(
                row.method,
                SOURCE_SHORT_METHODS,
                protocol.clone(),
                metric,
                "percent",
            )
            .range(triple);
            if triple.contains(&SHORT_ODD_FIGURE) {
                score = score.note(SHORT_ODD_FIGURE_NOTE);
            }
            scores.push(score);
        }
    }
    scores
}

fn rsm_loo() -> Vec<PublishedScore> {
    let loo = "Leave one journey out: each journey's frames are the queries, the other passes \
         of the same corridor the database; a query's estimate is the position of its best \
         matching database frame (208×117 frames)";
    let mut scores = Vec::new();
    for (method, [mean, std, auc_min, auc_max]) in RSM_LOO {
        let figures = [
            ("mean_abs_error_m", "m", mean),
            ("std_abs_error_m", "m", std),
            ("auc_percent_min", "percent", auc_min),
            ("auc_percent_max", "percent", auc_max),
        ];
        for (metric, unit, value) in figures {
            let protocol = if metric.starts_with("auc") {
                format!("{loo}. AUC over bootstrap runs: minimum and maximum.")
            } else {
                format!("{loo}.")
            };
            let mut score =
                PublishedScore::new(method, SOURCE_RSM_LOO, protocol, metric, unit).value(value);
            if method == "LSD-SLAM" {
                score = score.note(LSD_SLAM_FRAMES);
            }
            scores.push(score);
        }
    }

    let cdf_protocol =
        format!("{loo}. P(|ε| ≤ x): average over bootstrap runs, with their minimum and maximum.");
    for (method, column) in [("SF-GABOR", 0), ("LSD-SLAM", 1)] {
        for (x_m, sf_gabor, lsd_slam) in RSM_CDF {
            let [average, min, max] = if column == 0 { sf_gabor } else { lsd_slam };
            let mut score = PublishedScore::new(
                method,
                SOURCE_RSM_CDF,
                cdf_protocol.clone(),
                "p_abs_error_le_x",
                "fraction",
            );
            score.x_m = Some(x_m);
            score.average = Some(average);
            score.min = Some(min);
            score.max = Some(max);
            if method == "LSD-SLAM" {
                score = score.note(LSD_SLAM_FRAMES);
            }
            scores.push(score);
        }
    }

    let family = "artificial place cells, a different method family from best-match \
         localisation, on the same leave-one-journey-out protocol";
    let variants = [
        (
            format!("Leave one journey out; {family}: sub-cell regression with 16 wide cells."),
            &PLACE_CELLS_SUB_CELL[..],
        ),
        (
            format!("Leave one journey out; {family}: cell-level argmax with 40 narrow cells."),
            &PLACE_CELLS_ARGMAX[..],
        ),
    ];
    for (protocol, rows) in variants {
        for &(method, figures) in rows {
            scores.extend(place_cell_scores(method, &protocol, figures, None));
        }
    }
    scores.extend(place_cell_scores(
        "LSD-SLAM",
        "Leave one journey out; LSD-SLAM as listed beside the artificial place cells figures.",
        PLACE_CELLS_LSD_SLAM,
        Some(LSD_SLAM_FRAMES),
    ));

    let mut random = PublishedScore::new(
        "RANDOM",
        SOURCE_RSM_RANDOM,
        format!("{loo}; RANDOM picks a random database frame for every query."),
        "sanity_check",
        "",
    )
    .note("no figure published: RANDOM must score far below every real method");
    random.unit = None;
    scores.push(random);
    scores
}

fn place_cell_scores(
    method: &'static str,
    protocol: &str,
    [mean, std, min, max]: [f64; 4],
    note: Option<&str>,
) -> Vec<PublishedScore> {
    // Several rows have a standard deviation above half their range (ST-GABOR argmax: 9.19
    // against 3.67–13.13), so the extremes cannot be over the same queries as the deviation.
    let extreme_note = "published as the minimum or maximum of |ε|; the source does not say \
         over what it is taken, and it is not over the same queries as the std";
    [
        ("mean_abs_error_m", mean, None),
        ("std_abs_error_m", std, None),
        ("min_abs_error_m", min, Some(extreme_note)),
        ("max_abs_error_m", max, Some(extreme_note)),
    ]
    .into_iter()
    .map(|(metric, value, extreme)| {
        let mut score = PublishedScore::new(
            method,
            SOURCE_RSM_PLACE_CELLS,
            protocol.to_owned(),
            metric,
            "m",
        )
        .value(value);
        let parts: Vec<&str> = [note, extreme].into_iter().flatten().collect();
        if !parts.is_empty() {
            score = score.note(parts.join("; "));
        }
        score
    })
    .collect()
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeSet;

    use super::*;

    fn id(name: &str) -> BenchmarkId {
        name.parse().unwrap()
    }

    fn find<'a>(
        scores: &'a [PublishedScore],
        method: &str,
        metric: &str,
    ) -> Vec<&'a PublishedScore> {
        scores
            .iter()
            .filter(|s| s.method == method && s.metric == metric)
            .collect()
    }

    #[test]
    fn short30_vf_sg_has_the_video_columns_and_the_group_figure() {
        let scores = published_for(id("short30-vf-sg"));
        let group = &scores[0];
        assert_eq!(group.source, SOURCE_SHORT_GROUPS);
        assert_eq!((group.method, group.metric), ("HA-4000", "mAP"));
        assert_eq!(group.value, Some(36.86));
        assert!(
            group
                .protocol
                .contains("30 SHORT-30 products or of all 100")
        );

        let ha500 = find(&scores, "HA-500", "mAP");
        assert_eq!(ha500.len(), 1);
        assert_eq!(
            (ha500[0].min, ha500[0].max, ha500[0].average),
            (Some(5.86), Some(62.43), Some(22.39))
        );

        let descriptor = find(&scores, "Descriptor match", "accuracy");
        assert_eq!(
            (descriptor[0].min, descriptor[0].max, descriptor[0].average),
            (Some(19.70), Some(48.98), Some(32.43))
        );
        assert!(find(&scores, "Descriptor match", "mAP").is_empty());

        let ha4000_accuracy = find(&scores, "HA-4000", "accuracy");
        assert_eq!(ha4000_accuracy[0].max, Some(89.101));
        assert!(
            ha4000_accuracy[0]
                .note
                .as_deref()
                .unwrap()
                .contains("89.101")
        );
        let flagged = scores.iter().filter(|s| s.note.is_some()).count();
        assert_eq!(flagged, 1, "only the 89.101 entry carries a note");

        // FV rows have no video figures at all.
        assert!(scores.iter().all(|s| !s.method.starts_with("FV-")));
        // 1 group figure + Descriptor match accuracy + 6 methods × (mAP, accuracy).
        assert_eq!(scores.len(), 1 + 1 + 6 * 2);
        // No stills figure leaked in (45.86 is the HA-4000 stills average).
        assert!(scores.iter().all(|s| s.average != Some(45.86)));
    }

    #[test]
    fn short_st_sg_has_the_stills_columns() {
        let scores = published_for(id("short100-st-sg"));
        assert_eq!(scores[0].value, Some(45.86));
        assert_eq!(scores.len(), 1 + 9 * 2);
        let fv = find(&scores, "FV-S8-256", "accuracy");
        assert_eq!(
            (fv[0].min, fv[0].max, fv[0].average),
            (Some(50.00), Some(83.68), Some(68.44))
        );
        assert!(scores.iter().all(|s| s.note.is_none()));
        assert_eq!(published_for(id("short30-st-sg")), scores);
    }

    #[test]
    fn blindfolded_groups_get_only_their_group_figure() {
        for (benchmark, value) in [("short30-st-bf", 27.56), ("short100-vf-bf", 26.03)] {
            let scores = published_for(id(benchmark));
            assert_eq!(scores.len(), 1, "{benchmark}");
            assert_eq!(scores[0].value, Some(value));
        }
    }

    #[test]
    fn rsm_loo_has_the_three_tables_and_the_sanity_check() {
        let scores = published_for(id("rsm-loo"));
        let loo: Vec<_> = scores
            .iter()
            .filter(|s| s.source == SOURCE_RSM_LOO)
            .collect();
        let methods: BTreeSet<_> = loo.iter().map(|s| s.method).collect();
        assert_eq!(methods.len(), 8);
        assert_eq!(loo.len(), 8 * 4);
        let sf = find(&scores, "SF-GABOR", "auc_percent_max");
        assert_eq!(sf.len(), 1);
        assert_eq!(sf[0].value, Some(96.39));
        let lsd = find(&scores, "LSD-SLAM", "mean_abs_error_m");
        assert!(
            lsd.iter()
                .all(|s| s.note.as_deref().unwrap().contains("1024×576"))
        );

        let cdf: Vec<_> = scores
            .iter()
            .filter(|s| s.source == SOURCE_RSM_CDF)
            .collect();
        assert_eq!(cdf.len(), 10 * 2);
        let row = cdf
            .iter()
            .find(|s| s.method == "LSD-SLAM" && s.x_m == Some(2.0))
            .unwrap();
        assert_eq!(
            (row.average, row.min, row.max),
            (Some(0.51), Some(0.50), Some(0.53))
        );

        let cells: Vec<_> = scores
            .iter()
            .filter(|s| s.source == SOURCE_RSM_PLACE_CELLS)
            .collect();
        assert_eq!(cells.len(), 11 * 4);
        assert!(cells.iter().all(|s| s.protocol.contains("one journey out")));
        let argmax_gabor = cells
            .iter()
            .find(|s| {
                s.method == "ST-GABOR"
                    && s.metric == "max_abs_error_m"
                    && s.protocol.contains("40 narrow")
            })
            .unwrap();
        assert_eq!(argmax_gabor.value, Some(13.13));

        let random = find(&scores, "RANDOM", "sanity_check");
        assert_eq!(random.len(), 1);
        assert_eq!(random[0].value, None);
        assert!(random[0].note.is_some());
        assert_eq!(scores.len(), 32 + 20 + 44 + 1);
    }

    #[test]
    fn other_benchmarks_have_none() {
        for benchmark in [BenchmarkId::RsmCrossDevice, BenchmarkId::ShortByVolunteer] {
            assert!(published_for(benchmark).is_empty(), "{benchmark}");
        }
    }

    #[test]
    fn baselines_json_keeps_published_and_computed_apart() {
        let computed = [serde_json::json!({"method": "mine", "mAP": 50.0})];
        let text = baselines_json(id("short30-vf-sg"), &computed);
        assert!(text.ends_with("}\n"));
        let value: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(value["benchmark"], "short30-vf-sg");
        assert_eq!(value["published"].as_array().unwrap().len(), 14);
        assert_eq!(value["computed"][0]["method"], "mine");
        assert!(value.get("note").is_none());
        assert!(
            !text.contains("null"),
            "absent figures are left out, not null"
        );

        let cross: serde_json::Value =
            serde_json::from_str(&baselines_json(id("rsm-cross-device"), &[])).unwrap();
        assert_eq!(cross["published"].as_array().unwrap().len(), 0);
        assert!(
            cross["note"]
                .as_str()
                .unwrap()
                .contains("leave-one-journey-out")
        );
        assert_eq!(
            baselines_json(id("rsm-loo"), &[]),
            baselines_json(id("rsm-loo"), &[])
        );
    }
}
