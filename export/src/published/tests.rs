//! Checks of the published figures: each attached only to benchmarks of its own protocol, and
//! each copied exactly as SPEC §7 prints it. The expected figures are written out here from
//! SPEC §7, not read from it.

use std::collections::BTreeSet;

use super::rsm::{ARGMAX, SUB_CELL};
use super::*;
use crate::benchmarks::benchmarks;

fn id(name: &str) -> BenchmarkId {
    name.parse().unwrap()
}

fn sources(entries: &[PublishedEntry]) -> Vec<&'static str> {
    entries.iter().map(|e| e.source).collect()
}

/// The one figure of `method` and `metric` (and `variant`, product, frames or x where the
/// table has several) in the entries from `source`.
fn one<'a>(
    entries: &'a [PublishedEntry],
    source: &str,
    method: &str,
    metric: &str,
    pick: impl Fn(&PublishedFigure) -> bool,
) -> &'a PublishedFigure {
    let found: Vec<&PublishedFigure> = entries
        .iter()
        .filter(|e| e.source == source)
        .flat_map(|e| &e.figures)
        .filter(|f| f.method == method && f.metric == metric && pick(f))
        .collect();
    assert_eq!(found.len(), 1, "{source} {method} {metric}: {found:?}");
    found[0]
}

fn any(_: &PublishedFigure) -> bool {
    true
}

fn triple(f: &PublishedFigure) -> (Option<f64>, Option<f64>, Option<f64>) {
    (f.min, f.max, f.average)
}

#[test]
fn no_figure_is_attached_to_a_benchmark_of_another_protocol() {
    let all = benchmarks();
    assert_eq!(all.len(), BenchmarkId::all().len());
    for benchmark in &all {
        for entry in published_for(benchmark.id) {
            let what = format!("{} on {}", entry.source, benchmark.name());
            // Dataset, product set, query group and device arrangement.
            assert_eq!(entry.key(), benchmark.key(), "{what}");
            // Rendition: one the benchmark's pictures are published at, and where it is not
            // the size this export holds, the entry says so; where the source states none,
            // a note says why.
            match entry.rendition {
                Some(rendition) => {
                    assert!(benchmark.renditions().contains(&rendition), "{what}");
                    if rendition != crate::benchmarks::exported_rendition(benchmark.dataset) {
                        let size = format!("{}×{}", rendition.width_px, rendition.height_px);
                        assert!(
                            entry.notes.iter().any(|n| n.contains(&size)),
                            "{what}: measured on {size}, and no note says so"
                        );
                    }
                }
                None => assert!(
                    entry
                        .notes
                        .iter()
                        .any(|n| n.contains("size") || n.contains("rendition")),
                    "{what}: no rendition and no note saying why"
                ),
            }
        }
    }
    // Every entry applies to exactly the benchmarks of its protocol: none is left off one
    // whose protocol it shares, and one whose protocol curator lacks attaches to none.
    for entry in catalogue() {
        let same_protocol: Vec<BenchmarkId> = all
            .iter()
            .filter(|b| b.key() == entry.key())
            .map(|b| b.id)
            .collect();
        assert_eq!(entry.applies_to, same_protocol, "{}", entry.source);
        assert!(!entry.protocol.is_empty() && !entry.notes.is_empty());
    }
}

#[test]
fn short100_benchmarks_have_no_figure_and_say_why() {
    let short100: Vec<BenchmarkId> = BenchmarkId::all()
        .into_iter()
        .filter(|b| {
            matches!(
                b,
                BenchmarkId::ShortGroup {
                    products: FirstRelease::Short100,
                    ..
                }
            )
        })
        .collect();
    assert_eq!(short100.len(), 4);
    for benchmark in short100 {
        assert!(published_for(benchmark).is_empty(), "{benchmark}");
        let value: serde_json::Value = serde_json::from_str(&baselines_json(
            benchmark,
            &ExportRendition::default_for(Dataset::Short),
            &[],
        ))
        .unwrap();
        assert_eq!(value["published"].as_array().unwrap().len(), 0);
        let note = value["note"].as_str().unwrap();
        assert!(note.contains("never evaluated SHORT-100"), "{note}");
        assert!(note.contains("1,080 models"), "{note}");
    }
}

#[test]
fn short30_groups_have_tables_2_and_3_with_their_sources() {
    let st_sg = published_for(id("short30-st-sg"));
    assert_eq!(sources(&st_sg), ["Table 2", "Table 3"]);
    assert_eq!(st_sg[0].figures.len(), 1);
    // Nine methods, each with a stills mAP and a stills accuracy.
    assert_eq!(st_sg[1].figures.len(), 9 * 2);
    assert!(st_sg[1].notes.iter().any(|n| n.contains("59,226")));
    assert!(st_sg[1].notes.iter().any(|n| n.contains("Table 4")));
    assert!(st_sg.iter().all(|e| e.group == Some(QueryGroup::StSg)));

    let vf_sg = published_for(id("short30-vf-sg"));
    assert_eq!(sources(&vf_sg), ["Table 2", "Table 3"]);
    // Six methods with both video figures, descriptor match with an accuracy only, the FV
    // rows with none.
    assert_eq!(vf_sg[1].figures.len(), 6 * 2 + 1);
    assert!(
        vf_sg[1]
            .figures
            .iter()
            .all(|f| !f.method.starts_with("FV-"))
    );
    // No stills figure leaked in (45.86 is the HA-4000 stills average).
    assert!(vf_sg[1].figures.iter().all(|f| f.average != Some(45.86)));

    for benchmark in ["short30-st-bf", "short30-vf-bf"] {
        assert_eq!(
            sources(&published_for(id(benchmark))),
            ["Table 2"],
            "{benchmark}"
        );
    }
    assert!(published_for(id("short-by-volunteer")).is_empty());
    assert!(missing_note(id("short-by-volunteer")).is_some());
    // TS1 is the 1,080 models: the same figures; TS2 and TS3 have none.
    assert_eq!(
        sources(&published_for(id("short30-st-sg-ts1"))),
        ["Table 2", "Table 3"]
    );
    for name in ["short30-st-sg-ts2", "short30-vf-bf-ts3"] {
        assert!(published_for(id(name)).is_empty(), "{name}");
        assert!(
            missing_note(id(name)).unwrap().contains("TS2 or TS3"),
            "{name}"
        );
    }
    // Table 5 attaches to the voting benchmark, and to it only.
    let table_5: Vec<_> = catalogue()
        .into_iter()
        .filter(|e| e.source == "Table 5")
        .collect();
    assert_eq!(table_5.len(), 1);
    assert_eq!(table_5[0].applies_to, [id("short30-vf-vote")]);
    assert_eq!(sources(&published_for(id("short30-vf-vote"))), ["Table 5"]);
}

#[test]
fn short_figures_carry_the_reading_that_fits_them() {
    let st_sg = published_for(id("short30-st-sg"));
    let vf_sg = published_for(id("short30-vf-sg"));
    let descriptor_video = one(&vf_sg, "Table 3", "Descriptor match", "accuracy", any);
    assert!(descriptor_video.reading.unwrap().contains("top-1 recall"));
    for method in ["HA-500", "LLC-KP-4000"] {
        let reading = one(&vf_sg, "Table 3", method, "accuracy", any).reading;
        assert!(reading.unwrap().contains("balanced one-against-all"));
    }
    let fv = one(&st_sg, "Table 3", "FV-S8-256", "accuracy", any);
    assert!(fv.reading.unwrap().contains("balanced one-against-all"));
    for entries in [&st_sg, &vf_sg] {
        for figure in entries.iter().flat_map(|e| &e.figures) {
            if figure.metric == "mAP" {
                assert!(figure.reading.unwrap().contains("VOC 2007 11-point"));
            }
        }
    }
    // 89.101 is kept and flagged; it is the only figure with a note of that kind.
    let odd = one(&vf_sg, "Table 3", "HA-4000", "accuracy", any);
    assert_eq!(odd.max, Some(89.101));
    assert!(odd.note.unwrap().contains("89.101"));
    let flagged: Vec<_> = catalogue()
        .into_iter()
        .flat_map(|e| e.figures)
        .filter(|f| f.note.is_some_and(|n| n.contains("printed so")))
        .collect();
    assert_eq!(flagged.len(), 1);
    // Table 4's repeats are marked on Table 3's figures, not listed twice.
    let ha500 = one(&st_sg, "Table 3", "HA-500", "mAP", any);
    assert!(ha500.note.unwrap().contains("Table 4"));
    assert!(catalogue().iter().all(|e| e.source != "Table 4"));
}

#[test]
fn rsm_loo_has_tables_8_and_9_and_lsd_slam_as_its_own_entry() {
    let loo = published_for(id("rsm-loo"));
    assert_eq!(
        sources(&loo),
        ["Table 8", "§4.7 text", "Table 9", "Table 9", "Fig. 26"]
    );
    let table_8 = &loo[0];
    let methods: BTreeSet<_> = table_8.figures.iter().map(|f| f.method).collect();
    assert_eq!(methods.len(), 7);
    assert!(
        !methods.contains("LSD-SLAM"),
        "LSD-SLAM is no best-match row"
    );
    assert_eq!(table_8.rendition, Some(Rendition::new(208, 117)));
    let sigma = one(&loo, "Table 8", "SF-GABOR", "sigma_epsilon_m", any);
    assert!(sigma.reading.unwrap().contains("spread of the mean"));
    assert!(table_8.notes.iter().any(|n| n.contains("per-query")));

    let lsd = &loo[1];
    assert_eq!(lsd.rendition, Some(Rendition::new(1024, 576)));
    assert!(lsd.figures.iter().all(|f| f.method == "LSD-SLAM"));
    assert!(lsd.protocol.contains("C1 and C3"));
    assert!(lsd.notes.iter().any(|n| n.contains("tracking-recovery")));

    assert_eq!(loo[2].rendition, Some(Rendition::new(208, 117)));
    assert_eq!(loo[3].rendition, Some(Rendition::new(1024, 576)));
    assert!(loo[2].figures.iter().all(|f| f.method == "SF-GABOR"));
    assert!(loo[3].figures.iter().all(|f| f.method == "LSD-SLAM"));
    assert!(loo[2].protocol.contains("Monte-Carlo"));

    let random = &loo[4].figures;
    assert_eq!((random[0].method, random[0].value), ("RANDOM", None));
    // No place-cell figure is on leave-one-journey-out any more.
    assert!(loo.iter().all(|e| e.source != "Table 11"));
}

#[test]
fn rsm_cross_device_has_table_11_and_its_folds_follow_the_source() {
    let cross = published_for(id("rsm-cross-device"));
    assert_eq!(sources(&cross), ["Table 11", "Table 11"]);
    assert!(cross[0].protocol.contains("single device type"));
    assert!(cross.iter().all(|e| {
        e.notes
            .iter()
            .any(|n| n.contains("folds of rsm-cross-device follow the source"))
    }));
    // The device pairs it had before are kept under another name, with no figure.
    assert!(published_for(id("rsm-cross-device-folds")).is_empty());
    assert!(
        missing_note(id("rsm-cross-device-folds"))
            .unwrap()
            .contains("Table 11")
    );
    for name in ["rsm-db-size", "rsm-path-id"] {
        assert!(published_for(id(name)).is_empty(), "{name}");
        assert!(missing_note(id(name)).is_some(), "{name}");
    }
    // 5 methods × 2 variants × 4 figures, then the LSD-SLAM row.
    assert_eq!(cross[0].figures.len(), 40);
    assert_eq!(cross[1].figures.len(), 4);
    assert_eq!(cross[1].rendition, Some(Rendition::new(1024, 576)));
    assert!(cross[1].notes.iter().any(|n| n.contains("§4.7")));
}

#[test]
fn figures_are_copied_as_spec_prints_them() {
    let all = catalogue();
    let value = |source, method, metric| one(&all, source, method, metric, any).value;

    // Table 2: every group.
    let group = |g: QueryGroup| {
        all.iter()
            .find(|e| e.source == "Table 2" && e.group == Some(g))
            .unwrap()
            .figures[0]
            .value
    };
    assert_eq!(group(QueryGroup::StSg), Some(45.86));
    assert_eq!(group(QueryGroup::VfSg), Some(36.86));
    assert_eq!(group(QueryGroup::StBf), Some(27.56));
    assert_eq!(group(QueryGroup::VfBf), Some(26.03));

    // Table 3 (min / max / average).
    let st = |e: &PublishedEntry| e.group == Some(QueryGroup::StSg);
    let stills: Vec<PublishedEntry> = all
        .iter()
        .filter(|e| e.source == "Table 3" && st(e))
        .cloned()
        .collect();
    let video: Vec<PublishedEntry> = all
        .iter()
        .filter(|e| e.source == "Table 3" && e.group == Some(QueryGroup::VfSg))
        .cloned()
        .collect();
    let t3 = |entries: &[PublishedEntry], method, metric| {
        triple(one(entries, "Table 3", method, metric, any))
    };
    assert_eq!(
        t3(&stills, "Descriptor match", "mAP"),
        (Some(25.11), Some(86.65), Some(55.72))
    );
    assert_eq!(
        t3(&stills, "LLC-KP-500", "accuracy"),
        (Some(47.99), Some(92.57), Some(70.67))
    );
    assert_eq!(
        t3(&stills, "FV-S3-256", "mAP"),
        (Some(4.55), Some(63.39), Some(20.54))
    );
    assert_eq!(
        t3(&video, "Descriptor match", "accuracy"),
        (Some(19.70), Some(48.98), Some(32.43))
    );
    assert_eq!(
        t3(&video, "HA-4000", "accuracy"),
        (Some(50.15), Some(89.101), Some(68.25))
    );
    assert_eq!(
        t3(&video, "LLC-S8-500", "mAP"),
        (Some(0.43), Some(38.71), Some(9.08))
    );
    assert_eq!(
        t3(&video, "LLC-S8-4000", "accuracy"),
        (Some(49.03), Some(88.13), Some(68.38))
    );

    // Table 5.
    let vote = |product, frames: Option<u32>| {
        let f = one(&all, "Table 5", "Descriptor match", "vote_accuracy", |f| {
            f.product == Some(product) && f.frames == frames
        });
        (f.value, f.std)
    };
    assert_eq!(vote("prd001", Some(70)), (Some(92.9), Some(25.8)));
    assert_eq!(vote("prd002", Some(50)), (Some(66.7), Some(47.1)));
    assert_eq!(vote("prd006", Some(30)), (Some(100.0), Some(0.0)));
    assert_eq!(vote("prd007", Some(10)), (Some(78.6), Some(41.0)));
    let single = one(&all, "Table 5", "Descriptor match", "accuracy", |f| {
        f.product == Some("prd005")
    });
    assert_eq!(single.value, Some(43.1));

    // Table 8.
    assert_eq!(value("Table 8", "SF-GABOR", "mean_abs_error_m"), Some(1.59));
    assert_eq!(value("Table 8", "SF-GABOR", "sigma_epsilon_m"), Some(0.11));
    assert_eq!(value("Table 8", "KP-SIFT", "auc_percent_max"), Some(95.19));
    assert_eq!(value("Table 8", "LW-COLOR", "sigma_epsilon_m"), Some(1.13));
    assert_eq!(value("Table 8", "HOG3D", "auc_percent_min"), Some(90.89));

    // §4.7 text.
    assert_eq!(
        value("§4.7 text", "LSD-SLAM", "mean_abs_error_m"),
        Some(2.48)
    );
    assert_eq!(value("§4.7 text", "LSD-SLAM", "plus_minus_m"), Some(2.37));
    assert_eq!(
        value("§4.7 text", "LSD-SLAM", "auc_percent_min"),
        Some(89.71)
    );
    assert_eq!(
        value("§4.7 text", "LSD-SLAM", "auc_percent_max"),
        Some(90.61)
    );

    // Table 9 (average, min, max) and the text beside it.
    let cdf = |method, x| {
        let f = one(&all, "Table 9", method, "p_abs_error_le_x", |f| {
            f.x_m == Some(x)
        });
        (f.average, f.min, f.max)
    };
    assert_eq!(cdf("SF-GABOR", 0.25), (Some(0.23), Some(0.22), Some(0.25)));
    assert_eq!(cdf("SF-GABOR", 2.0), (Some(0.92), Some(0.92), Some(0.94)));
    assert_eq!(cdf("LSD-SLAM", 0.75), (Some(0.23), Some(0.21), Some(0.24)));
    assert_eq!(cdf("LSD-SLAM", 2.5), (Some(0.60), Some(0.58), Some(0.61)));
    let text = |method, x| {
        one(&all, "Table 9", method, "percent_abs_error_below_x", |f| {
            f.x_m == Some(x)
        })
        .value
    };
    assert_eq!(text("SF-GABOR", 2.5), Some(95.95));
    assert_eq!(text("LSD-SLAM", 2.5), Some(59.88));
    assert_eq!(text("SF-GABOR", 3.0), Some(98.25));
    assert_eq!(text("LSD-SLAM", 3.0), Some(69.59));

    // Table 11.
    let cell = |method, variant: Option<&str>, metric| {
        one(&all, "Table 11", method, metric, |f| f.variant == variant).value
    };
    assert_eq!(cell("SIFT", Some(SUB_CELL), "mean_abs_error_m"), Some(3.42));
    assert_eq!(
        cell("ST-GABOR", Some(SUB_CELL), "max_abs_error_m"),
        Some(10.45)
    );
    assert_eq!(cell("DSIFT", Some(ARGMAX), "std_abs_error_m"), Some(5.64));
    assert_eq!(
        cell("ST-GABOR", Some(ARGMAX), "max_abs_error_m"),
        Some(13.13)
    );
    assert_eq!(
        cell("ST-GAUSS", Some(ARGMAX), "min_abs_error_m"),
        Some(0.69)
    );
    assert_eq!(cell("LSD-SLAM", None, "min_abs_error_m"), Some(1.21));
    assert_eq!(cell("LSD-SLAM", None, "max_abs_error_m"), Some(3.20));
}

#[test]
fn baselines_json_keeps_published_and_computed_apart() {
    let computed = [serde_json::json!({"method": "mine", "mAP": 50.0})];
    let views = ExportRendition::default_for(Dataset::Short);
    let text = baselines_json(id("short30-vf-sg"), &views, &computed);
    assert!(text.ends_with("}\n"));
    let value: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(value["benchmark"], "short30-vf-sg");
    assert_eq!(value["rendition"], "986x653");
    let published = value["published"].as_array().unwrap();
    assert_eq!(published.len(), 2);
    assert_eq!(published[1]["source"], "Table 3");
    assert_eq!(published[1]["products"], "SHORT-30");
    assert_eq!(published[1]["group"], "VF-SG");
    assert_eq!(published[1]["arrangement"], "group-against-model-views");
    assert_eq!(published[1]["applies_to"][0], "short30-vf-sg");
    assert!(
        published[1]["rendition"].is_null(),
        "not stated by the source"
    );
    assert_eq!(published[1]["figures"].as_array().unwrap().len(), 13);
    assert_eq!(value["computed"][0]["method"], "mine");
    assert!(value.get("note").is_none());
    assert_eq!(published_figure_count(id("short30-vf-sg"), &views), 1 + 13);

    let frames = ExportRendition::default_for(Dataset::Rsm);
    let loo: serde_json::Value =
        serde_json::from_str(&baselines_json(id("rsm-loo"), &frames, &[])).unwrap();
    assert_eq!(loo["rendition"], "208x117");
    let listed = |value: &serde_json::Value, key: &str| -> Vec<String> {
        value[key]
            .as_array()
            .map(|a| {
                a.iter()
                    .map(|e| e["source"].as_str().unwrap().to_owned())
                    .collect()
            })
            .unwrap_or_default()
    };
    // Figures measured on 208×117 frames, and those of no stated size; LSD-SLAM's 1024×576
    // ones are named as left out.
    assert!(listed(&loo, "published").contains(&"Table 8".to_owned()));
    assert!(!listed(&loo, "published").contains(&"§4.7 text".to_owned()));
    assert_eq!(listed(&loo, "other_renditions")[0], "§4.7 text");
    assert_eq!(loo["other_renditions"][0]["rendition"], "1024x576");
    let figure = &loo["published"][0]["figures"][0];
    assert!(
        figure.get("average").is_none(),
        "absent figures are left out, not null"
    );
    assert_eq!(
        baselines_json(id("rsm-loo"), &frames, &[]),
        baselines_json(id("rsm-loo"), &frames, &[])
    );

    let lsd = ExportRendition::of_size(Rendition::new(1024, 576));
    let loo: serde_json::Value =
        serde_json::from_str(&baselines_json(id("rsm-loo"), &lsd, &[])).unwrap();
    assert_eq!(loo["rendition"], "1024x576");
    let published = listed(&loo, "published");
    assert!(published.contains(&"§4.7 text".to_owned()), "{published:?}");
    assert!(!published.contains(&"Table 8".to_owned()), "{published:?}");
    for entry in loo["published"].as_array().unwrap() {
        assert!(entry["rendition"].is_null() || entry["rendition"] == "1024x576");
    }
    assert!(listed(&loo, "other_renditions").contains(&"Table 8".to_owned()));

    // Journeys of several native sizes share no size: only entries of no stated size attach.
    let mixed = ExportRendition {
        asked: "native".into(),
        sizes: vec![Rendition::new(1280, 720), Rendition::new(1920, 1080)],
    };
    for entry in published_for_export(id("rsm-loo"), &mixed) {
        assert!(entry.rendition.is_none(), "{}", entry.source);
    }
}
