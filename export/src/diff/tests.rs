use curator_schema::Sha256;
use serde_json::json;

use super::*;
use crate::manifest::{
    Corridor, MANIFEST_FORMAT, ParentRef, RsmRelease, ShortRelease, ValidationSummary,
    journey_record_id,
};

fn sha(text: &str) -> Sha256 {
    Sha256::of_bytes(text.as_bytes())
}

fn manifest(dataset: Dataset, version: &str, settings: serde_json::Value) -> Manifest {
    Manifest {
        format: MANIFEST_FORMAT.to_owned(),
        dataset,
        version: version.to_owned(),
        name: format!("{}-{version}", dataset.as_str()),
        parent: None,
        created: "2026-01-01T00:00:00Z".to_owned(),
        created_by: "maintainer".to_owned(),
        tool_version: "0.1.0".to_owned(),
        notes: String::new(),
        license: None,
        citation: None,
        validation: ValidationSummary {
            settings,
            allowed: Vec::new(),
            counts: Vec::new(),
            findings: Vec::new(),
        },
        contributions: Vec::new(),
        left_out: Vec::new(),
        withdrawn: Vec::new(),
        rsm: None,
        short: None,
        privacy: Vec::new(),
    }
}

/// The next release of `parent`: same records, a higher version naming it as parent.
fn next(parent: &Manifest, version: &str) -> Manifest {
    let mut child = parent.clone();
    child.version = version.to_owned();
    child.name = format!("{}-{version}", parent.dataset.as_str());
    child.parent = Some(ParentRef {
        name: parent.name.clone(),
        manifest_sha256: Sha256::of_bytes(&parent.to_bytes()),
    });
    child
}

/// 20 frames, the last one past the end of the wheel log and so without a position.
fn journey(corridor: &str, pass: u32, device: &str) -> ReleasedJourney {
    let record_id = journey_record_id(corridor, pass);
    let frames = (0..20)
        .map(|index| {
            let positioned = index < 19;
            ReleasedFrame {
                index,
                pts_s: index as f64 / 30.0,
                sha256: sha(&format!("{record_id}/{index}")),
                position_m: positioned.then_some(0.1 + index as f64 * 0.37),
                uncertainty_m: positioned.then_some(0.1),
                status: if positioned { "ok" } else { "after-wheel-log" }.to_owned(),
            }
        })
        .collect();
    ReleasedJourney {
        record_id: record_id.clone(),
        contribution_id: i64::from(pass),
        corridor: corridor.to_owned(),
        pass,
        device: device.to_owned(),
        volunteer: "walker".to_owned(),
        consent: Some("consent-1".to_owned()),
        manifest_sha256: sha(&format!("{record_id} journey.toml")),
        video_sha256: Some(sha(&format!("{record_id} video"))),
        wheel_sha256: sha(&format!("{record_id} wheel")),
        offset_s: 1.25,
        offset_source: "given".to_owned(),
        drift_ppm: 0.0,
        scale: 1.0,
        frames,
    }
}

/// Corridors C1 and C2, passes 1 to 3 each (nexus4, glass, nexus4), 20 frames a pass.
fn rsm_release() -> Manifest {
    let mut release = manifest(Dataset::Rsm, "1.0.0", json!({}));
    let mut journeys = Vec::new();
    for corridor in ["C1", "C2"] {
        for (pass, device) in [(1, "nexus4"), (2, "glass"), (3, "nexus4")] {
            journeys.push(journey(corridor, pass, device));
        }
    }
    release.rsm = Some(RsmRelease {
        corridors: vec![
            Corridor {
                corridor: "C1".to_owned(),
                length_m: 57.9,
            },
            Corridor {
                corridor: "C2".to_owned(),
                length_m: 31.0,
            },
        ],
        journeys,
    });
    release
}

fn journey_mut<'m>(release: &'m mut Manifest, id: &str) -> &'m mut ReleasedJourney {
    release
        .rsm
        .as_mut()
        .unwrap()
        .journeys
        .iter_mut()
        .find(|j| j.record_id == id)
        .unwrap()
}

fn view(product: &str, elevation: usize, rotation: u16) -> ReleasedView {
    let record_id = format!("{product}_e{}_r{rotation:02}", elevation + 1);
    ReleasedView {
        contribution_id: 1,
        product_id: product.to_owned(),
        elevation_cm: Elevation::HEIGHTS_CM[elevation],
        rotation_deg: rotation * 30,
        sha256: sha(&record_id),
        media_type: "image/jpeg".to_owned(),
        width: Some(986),
        height: Some(653),
        mask_sha256: Some(sha(&format!("{record_id} mask"))),
        record_id,
    }
}

fn query(record_id: &str, product: &str, group: &str, frames: usize) -> ReleasedQuery {
    let volunteer = record_id.split('/').next().unwrap();
    ReleasedQuery {
        record_id: record_id.to_owned(),
        contribution_id: 2,
        product_id: product.to_owned(),
        group: group.parse().unwrap(),
        volunteer: volunteer.to_owned(),
        consent: None,
        condition: group.parse::<QueryGroup>().unwrap().condition(),
        device_make: Some("LGE".to_owned()),
        device_model: Some("Nexus 4".to_owned()),
        sha256: sha(record_id),
        media_type: "image/jpeg".to_owned(),
        width: Some(1280),
        height: Some(720),
        frames: (0..frames)
            .map(|index| ReleasedVideoFrame {
                index,
                pts_s: index as f64 / 30.0,
                sha256: sha(&format!("{record_id}#{index}")),
            })
            .collect(),
    }
}

const VIDEO_SG: &str = "v01/sighted/prd001/VID_0001.mp4";
const STILL_BF: &str = "v02/blindfolded/prd002/IMG_0002.jpg";

/// prd001 (SHORT-30, all 36 views), prd002 (SHORT-30, 4 views), prd031 (SHORT-100, 3
/// views); a still and a video in each of ST-SG/VF-SG (prd001) and ST-BF/VF-BF (prd002).
fn short_release() -> Manifest {
    let mut release = manifest(
        Dataset::Short,
        "1.0.0",
        json!({"short": {"dhash_threshold": 6, "min_stills": 5}}),
    );
    let product = |id: &str, first_release: &str| ReleasedProduct {
        product_id: id.to_owned(),
        name: format!("product {id}"),
        first_release: FirstRelease::parse(first_release).unwrap(),
    };
    let mut views = Vec::new();
    for elevation in 0..3 {
        for rotation in 0..12 {
            views.push(view("prd001", elevation, rotation));
        }
    }
    views.extend((0..4).map(|rotation| view("prd002", 0, rotation)));
    views.extend((0..3).map(|rotation| view("prd031", 1, rotation)));
    views.sort_by(|x, y| x.record_id.cmp(&y.record_id));
    release.short = Some(ShortRelease {
        products: vec![
            product("prd001", "SHORT-30"),
            product("prd002", "SHORT-30"),
            product("prd031", "SHORT-100"),
        ],
        views,
        queries: vec![
            query("v01/sighted/prd001/IMG_0001.jpg", "prd001", "ST-SG", 0),
            query(VIDEO_SG, "prd001", "VF-SG", 5),
            query(STILL_BF, "prd002", "ST-BF", 0),
            query("v02/blindfolded/prd002/VID_0002.mp4", "prd002", "VF-BF", 3),
        ],
        dhash_threshold: 6,
    });
    release
}

fn short_mut(release: &mut Manifest) -> &mut ShortRelease {
    release.short.as_mut().unwrap()
}

fn names(benchmarks: &[AffectedBenchmark]) -> Vec<&str> {
    benchmarks.iter().map(|b| b.benchmark.as_str()).collect()
}

fn benchmark<'d>(d: &'d ReleaseDiff, name: &str) -> &'d AffectedBenchmark {
    d.benchmarks
        .not_comparable
        .iter()
        .find(|b| b.benchmark == name)
        .unwrap_or_else(|| panic!("{name} should be affected"))
}

fn row<'d>(d: &'d ReleaseDiff, key: &str) -> &'d CountRow {
    d.counts
        .iter()
        .find(|r| r.key == key)
        .unwrap_or_else(|| panic!("no count row {key}"))
}

fn assert_no_changes(d: &ReleaseDiff) {
    for (kind, changes) in &d.records {
        assert_eq!(
            (changes.added, changes.removed, changes.changed),
            (0, 0, 0),
            "{kind}"
        );
        assert!(changes.changed_fields.is_empty(), "{kind}");
        assert!(!changes.truncated, "{kind}");
    }
    assert_eq!(d.ground_truth, GroundTruthChanges::default());
    assert!(d.benchmarks.not_comparable.is_empty());
    assert!(d.counts.iter().all(|r| r.delta == 0 && r.a == r.b));
}

#[test]
fn identical_rsm_releases_have_no_changes() {
    let a = rsm_release();
    let b = next(&a, "1.1.0");
    let d = diff(&a, &b).unwrap();
    assert_no_changes(&d);
    assert_eq!(d.records["journeys"].unchanged, 6);
    assert_eq!(d.records["frames"].unchanged, 120);
    assert_eq!(
        d.benchmarks.comparable,
        [
            "rsm-loo",
            "rsm-cross-device",
            "rsm-cross-device-folds",
            "rsm-db-size",
            "rsm-path-id"
        ]
    );
    assert_eq!(d.notes, ["rsm-1.1.0 names rsm-1.0.0 as its parent"]);
    assert_eq!(row(&d, "corridor C1 frames").b, 60);
    assert_eq!(row(&d, "device glass journeys").b, 2);
    assert_eq!(row(&d, "frames with a position").b, 114);
    let text = render_text(&d);
    assert!(
        text.starts_with("RSM release diff: rsm-1.0.0 → rsm-1.1.0\n"),
        "{text}"
    );
    assert!(text.contains("benchmarks: all comparable"), "{text}");
}

#[test]
fn identical_short_releases_have_no_changes() {
    let a = short_release();
    let b = next(&a, "1.1.0");
    let d = diff(&a, &b).unwrap();
    assert_no_changes(&d);
    assert_eq!(d.records["views"].unchanged, 43);
    assert_eq!(d.records["queries"].unchanged, 4);
    assert_eq!(d.records["video_frames"].unchanged, 8);
    assert_eq!(d.benchmarks.comparable.len(), 22);
    assert_eq!(d.benchmarks.comparable[0], "short30-st-sg");
    assert_eq!(d.benchmarks.comparable[21], "short-by-volunteer");
    assert_eq!(row(&d, "covered products (36 views)").a, 1);
    assert_eq!(row(&d, "SHORT-30 views").a, 40);
    assert_eq!(row(&d, "SHORT-100 views").a, 3);
    assert_eq!(row(&d, "group VF-SG images").a, 5);
    assert_eq!(row(&d, "group VF-SG videos").a, 1);
    assert_eq!(row(&d, "group ST-BF images").a, 1);
    assert_eq!(row(&d, "query images").a, 10);
}

#[test]
fn moved_positions_are_ground_truth_changes_of_their_corridor() {
    let a = rsm_release();
    let mut b = next(&a, "1.1.0");
    for frame in &mut journey_mut(&mut b, "C1-P02").frames[5..10] {
        *frame.position_m.as_mut().unwrap() += 0.75;
    }
    let d = diff(&a, &b).unwrap();

    let gt = &d.ground_truth;
    assert_eq!(gt.journeys.len(), 1);
    let moves = &gt.journeys[0];
    assert_eq!(moves.journey, "C1-P02");
    assert_eq!(moves.frames_moved, 5);
    assert_eq!(moves.max_change_m, 0.75);
    assert_eq!(moves.max_change_frame, Some(5));
    assert_eq!(moves.mean_change_m, 0.75);
    assert_eq!(
        (moves.frames_gained_position, moves.frames_lost_position),
        (0, 0)
    );
    assert_eq!(moves.offset_source.to, "given");
    assert_eq!(
        gt.largest_change,
        Some(LargestChange {
            journey: "C1-P02".to_owned(),
            frame: 5,
            change_m: 0.75
        })
    );

    let frames = &d.records["frames"];
    assert_eq!((frames.changed, frames.unchanged), (5, 115));
    assert_eq!(
        frames.changed_fields,
        BTreeMap::from([("position_m".to_owned(), 5)])
    );
    assert_eq!(frames.changed_ids[0], "C1-P02/000005");
    assert_eq!(d.records["journeys"].changed, 0);

    let loo = benchmark(&d, "rsm-loo");
    assert_eq!(loo.folds, ["C1-P01", "C1-P02", "C1-P03"]);
    assert_eq!(
        loo.fold_groups,
        [FoldGroup {
            group: "C1".to_owned(),
            affected: 3,
            total: 3
        }]
    );
    assert_eq!(loo.reasons, ["C1: 5 frames changed (5 moved)"]);
    let cross = benchmark(&d, "rsm-cross-device-folds");
    assert_eq!(
        cross.folds,
        ["C1-db-glass-query-nexus4", "C1-db-nexus4-query-glass"]
    );
    // Every path-identification fold holds every corridor in its database.
    let path = benchmark(&d, "rsm-path-id");
    assert_eq!(path.folds.len(), path.fold_groups[0].total);
    assert_eq!(path.fold_groups[0].group, "every corridor");
    assert!(d.benchmarks.comparable.is_empty());

    let text = render_text(&d);
    assert!(text.contains("rsm-loo: C1 (all 3 folds)"), "{text}");
    assert!(
        text.contains("rsm-cross-device-folds: C1 (all 2 folds)"),
        "{text}"
    );
    assert!(
        text.contains("rsm-cross-device: C1 (all 3 folds)"),
        "{text}"
    );
    assert!(
        text.contains("largest change 0.750 m (C1-P02 frame 5)"),
        "{text}"
    );
    assert!(!text.contains("C2-P0"), "{text}");
}

#[test]
fn journeys_are_sorted_by_largest_change_and_gains_are_counted() {
    let a = rsm_release();
    let mut b = next(&a, "1.1.0");
    journey_mut(&mut b, "C1-P01").frames[2].position_m = Some(0.1 + 2.0 * 0.37 + 0.2);
    let late = journey_mut(&mut b, "C2-P03");
    late.frames[3].position_m = Some(0.1 + 3.0 * 0.37 - 1.5);
    late.frames[19].position_m = Some(7.2);
    late.frames[19].status = "ok".to_owned();
    late.offset_s = 1.5;
    late.offset_source = "sync".to_owned();
    let d = diff(&a, &b).unwrap();

    let journeys: Vec<&str> = d
        .ground_truth
        .journeys
        .iter()
        .map(|j| j.journey.as_str())
        .collect();
    assert_eq!(journeys, ["C2-P03", "C1-P01"]);
    let late = &d.ground_truth.journeys[0];
    assert_eq!(late.max_change_m, 1.5);
    assert_eq!(late.frames_gained_position, 1);
    assert_eq!(
        late.offset_s,
        Change {
            from: 1.25,
            to: 1.5
        }
    );
    assert_eq!(d.records["journeys"].changed_ids, ["C2-P03"]);
    assert_eq!(
        d.records["frames"].changed_fields,
        BTreeMap::from([("position_m".to_owned(), 3), ("status".to_owned(), 1)])
    );
    assert_eq!(
        d.ground_truth.largest_change.as_ref().unwrap().journey,
        "C2-P03"
    );
    let text = render_text(&d);
    assert!(
        text.contains("offset 1.250 s → 1.500 s, source given → sync"),
        "{text}"
    );
}

#[test]
fn an_added_journey_affects_every_fold_of_its_corridor() {
    let a = rsm_release();
    let mut b = next(&a, "1.1.0");
    b.rsm
        .as_mut()
        .unwrap()
        .journeys
        .push(journey("C2", 4, "glass"));
    let d = diff(&a, &b).unwrap();

    assert_eq!(d.records["journeys"].added_ids, ["C2-P04"]);
    let frames = &d.records["frames"];
    assert_eq!((frames.added, frames.unchanged), (20, 120));
    assert_eq!(frames.added_ids[0], "C2-P04/000000");
    assert!(d.ground_truth.journeys.is_empty());

    let journeys = row(&d, "corridor C2 journeys");
    assert_eq!((journeys.a, journeys.b, journeys.delta), (3, 4, 1));
    assert_eq!(row(&d, "corridor C2 frames").delta, 20);
    assert_eq!(row(&d, "corridor C1 frames").delta, 0);
    assert_eq!(row(&d, "device glass journeys").delta, 1);
    assert_eq!(row(&d, "journeys").b, 7);

    let loo = benchmark(&d, "rsm-loo");
    assert_eq!(loo.folds, ["C2-P01", "C2-P02", "C2-P03", "C2-P04"]);
    assert_eq!(
        loo.reasons,
        ["C2: 1 journey added, 20 frames added, 1 fold only in the newer release"]
    );
    let cross = benchmark(&d, "rsm-cross-device-folds");
    assert_eq!(
        cross.folds,
        ["C2-db-glass-query-nexus4", "C2-db-nexus4-query-glass"]
    );
    assert!(render_text(&d).contains("rsm-loo: C2 (all 4 folds)"));
}

#[test]
fn a_surveyed_length_change_affects_the_whole_corridor() {
    let a = rsm_release();
    let mut b = next(&a, "1.1.0");
    b.rsm.as_mut().unwrap().corridors[0].length_m = 58.2;
    let d = diff(&a, &b).unwrap();
    assert_eq!(
        d.ground_truth.corridor_lengths,
        [CorridorLengthChange {
            corridor: "C1".to_owned(),
            from_m: Some(57.9),
            to_m: Some(58.2)
        }]
    );
    assert_eq!(
        benchmark(&d, "rsm-loo").folds,
        ["C1-P01", "C1-P02", "C1-P03"]
    );
    assert_eq!(benchmark(&d, "rsm-cross-device").fold_groups[0].group, "C1");
    assert!(d.records.values().all(|c| c.changed == 0));
}

#[test]
fn a_device_relabel_affects_cross_device_folds_only() {
    let a = rsm_release();
    let mut b = next(&a, "1.1.0");
    journey_mut(&mut b, "C2-P03").device = "glass".to_owned();
    let d = diff(&a, &b).unwrap();
    assert_eq!(d.records["journeys"].changed_ids, ["C2-P03"]);
    assert_eq!(
        names(&d.benchmarks.not_comparable),
        ["rsm-cross-device", "rsm-cross-device-folds"]
    );
    assert_eq!(
        d.benchmarks.comparable,
        ["rsm-loo", "rsm-db-size", "rsm-path-id"]
    );
    let cross = benchmark(&d, "rsm-cross-device-folds");
    assert_eq!(cross.reasons, ["C2: device of 1 journey changed"]);
    // As the source ran it, the relabelled pass now holds out from the other device's
    // database: its fold is renamed.
    let cross = benchmark(&d, "rsm-cross-device");
    assert_eq!(
        cross.reasons,
        [
            "C2: device of 1 journey changed, 1 fold only in the older release, 1 fold only in \
          the newer release"
        ]
    );
    assert_eq!(row(&d, "device glass journeys").delta, 1);
    assert_eq!(row(&d, "device nexus4 frames").delta, -20);
}

#[test]
fn releases_of_different_datasets_are_refused() {
    let rsm = rsm_release();
    let short = short_release();
    let error = diff(&rsm, &short).unwrap_err();
    assert_eq!(
        error.to_string(),
        "rsm-1.0.0 is an RSM release and short-1.0.0 a SHORT one: diff compares releases \
         of one dataset"
    );
    assert_eq!(
        diff(&short, &rsm).unwrap_err().to_string(),
        "short-1.0.0 is a SHORT release and rsm-1.0.0 an RSM one: diff compares releases \
         of one dataset"
    );
}

#[test]
fn lineage_is_noted() {
    let a = rsm_release();
    let b = next(&a, "1.1.0");
    let reversed = diff(&b, &a).unwrap();
    assert!(
        reversed.notes.contains(
            &"rsm-1.1.0 names rsm-1.0.0 as its parent: the newer release is on the left".to_owned()
        ),
        "{:?}",
        reversed.notes
    );
    let c = next(&b, "1.2.0");
    let skipped = diff(&a, &c).unwrap();
    assert_eq!(
        skipped.notes,
        [
            "rsm-1.2.0 names rsm-1.1.0 as its parent, not rsm-1.0.0: whether it descends \
          from rsm-1.0.0 cannot be told from the manifests alone"
        ]
    );
    assert_eq!(
        diff(&a, &a).unwrap().notes,
        ["both sides are the same release, rsm-1.0.0"]
    );
}

#[test]
fn a_relabelled_query_affects_its_group_and_the_volunteer_benchmark() {
    let a = short_release();
    let mut b = next(&a, "1.1.0");
    let still = short_mut(&mut b)
        .queries
        .iter_mut()
        .find(|q| q.record_id == STILL_BF)
        .unwrap();
    still.product_id = "prd001".to_owned();
    let d = diff(&a, &b).unwrap();

    assert_eq!(
        d.ground_truth.label_changes,
        [LabelChange {
            record_id: STILL_BF.to_owned(),
            field: "product_id".to_owned(),
            from: "prd002".to_owned(),
            to: "prd001".to_owned(),
        }]
    );
    assert_eq!(d.records["queries"].changed_ids, [STILL_BF]);
    assert_eq!(
        names(&d.benchmarks.not_comparable),
        [
            "short30-st-bf",
            "short100-st-bf",
            "short30-st-bf-ts1",
            "short30-st-bf-ts2",
            "short30-st-bf-ts3",
            "short-by-volunteer"
        ]
    );
    assert_eq!(benchmark(&d, "short30-st-bf").folds, ["ST-BF"]);
    assert_eq!(
        benchmark(&d, "short30-st-bf").reasons,
        ["ST-BF queries: 1 changed"]
    );
    assert!(benchmark(&d, "short-by-volunteer").folds.is_empty());
    assert_eq!(
        d.benchmarks.comparable,
        [
            "short30-st-sg",
            "short30-vf-sg",
            "short30-vf-bf",
            "short100-st-sg",
            "short100-vf-sg",
            "short100-vf-bf",
            "short30-st-sg-ts1",
            "short30-st-sg-ts2",
            "short30-st-sg-ts3",
            "short30-vf-sg-ts1",
            "short30-vf-sg-ts2",
            "short30-vf-sg-ts3",
            "short30-vf-bf-ts1",
            "short30-vf-bf-ts2",
            "short30-vf-bf-ts3",
            "short30-vf-vote"
        ]
    );
    let text = render_text(&d);
    assert!(
        text.contains(&format!("{STILL_BF} product_id: prd002 → prd001")),
        "{text}"
    );
    assert!(text.contains("short-by-volunteer: all folds"), "{text}");
}

#[test]
fn a_changed_short100_view_affects_short100_only() {
    let a = short_release();
    let mut b = next(&a, "1.1.0");
    let view = short_mut(&mut b)
        .views
        .iter_mut()
        .find(|v| v.record_id == "prd031_e2_r01")
        .unwrap();
    view.sha256 = sha("a better photo");
    let d = diff(&a, &b).unwrap();

    assert_eq!(d.records["views"].changed_ids, ["prd031_e2_r01"]);
    assert_eq!(
        d.records["views"].changed_fields,
        BTreeMap::from([("sha256".to_owned(), 1)])
    );
    assert!(d.ground_truth.label_changes.is_empty());
    assert_eq!(
        names(&d.benchmarks.not_comparable),
        [
            "short100-st-sg",
            "short100-vf-sg",
            "short100-st-bf",
            "short100-vf-bf"
        ]
    );
    assert_eq!(
        benchmark(&d, "short100-vf-bf").reasons,
        ["views: 1 changed"]
    );
    assert_eq!(
        d.benchmarks.comparable,
        [
            "short30-st-sg",
            "short30-vf-sg",
            "short30-st-bf",
            "short30-vf-bf",
            "short30-st-sg-ts1",
            "short30-st-sg-ts2",
            "short30-st-sg-ts3",
            "short30-vf-sg-ts1",
            "short30-vf-sg-ts2",
            "short30-vf-sg-ts3",
            "short30-st-bf-ts1",
            "short30-st-bf-ts2",
            "short30-st-bf-ts3",
            "short30-vf-bf-ts1",
            "short30-vf-bf-ts2",
            "short30-vf-bf-ts3",
            "short30-vf-vote",
            "short-by-volunteer"
        ]
    );
}

#[test]
fn video_frames_are_matched_by_index() {
    let a = short_release();
    let mut b = next(&a, "1.1.0");
    let video = short_mut(&mut b)
        .queries
        .iter_mut()
        .find(|q| q.record_id == VIDEO_SG)
        .unwrap();
    video.frames[2].sha256 = sha("re-extracted");
    video.frames.push(ReleasedVideoFrame {
        index: 5,
        pts_s: 5.0 / 30.0,
        sha256: sha("one more"),
    });
    let d = diff(&a, &b).unwrap();

    let frames = &d.records["video_frames"];
    assert_eq!((frames.added, frames.changed, frames.unchanged), (1, 1, 7));
    assert_eq!(frames.added_ids, [format!("{VIDEO_SG}#000005")]);
    assert_eq!(frames.changed_ids, [format!("{VIDEO_SG}#000002")]);
    assert_eq!(
        d.records["queries"].changed_fields,
        BTreeMap::from([("frames".to_owned(), 1)])
    );
    let images = row(&d, "group VF-SG images");
    assert_eq!((images.a, images.b, images.delta), (5, 6, 1));
    assert_eq!(
        names(&d.benchmarks.not_comparable),
        [
            "short30-vf-sg",
            "short100-vf-sg",
            "short30-vf-sg-ts1",
            "short30-vf-sg-ts2",
            "short30-vf-sg-ts3",
            "short30-vf-vote",
            "short-by-volunteer"
        ]
    );
}

#[test]
fn a_product_moved_into_short30_affects_every_short30_benchmark() {
    let a = short_release();
    let mut b = next(&a, "1.1.0");
    short_mut(&mut b).products[2].first_release = FirstRelease::Short30;
    short_mut(&mut b).dhash_threshold = 8;
    b.validation.settings = json!({"short": {"dhash_threshold": 8, "min_stills": 4}});
    let d = diff(&a, &b).unwrap();

    assert_eq!(
        d.ground_truth.label_changes,
        [LabelChange {
            record_id: "prd031".to_owned(),
            field: "first_release".to_owned(),
            from: "SHORT-100".to_owned(),
            to: "SHORT-30".to_owned(),
        }]
    );
    assert_eq!(
        names(&d.benchmarks.not_comparable),
        [
            "short30-st-sg",
            "short30-vf-sg",
            "short30-st-bf",
            "short30-vf-bf",
            "short30-st-sg-ts1",
            "short30-st-sg-ts2",
            "short30-st-sg-ts3",
            "short30-vf-sg-ts1",
            "short30-vf-sg-ts2",
            "short30-vf-sg-ts3",
            "short30-st-bf-ts1",
            "short30-st-bf-ts2",
            "short30-st-bf-ts3",
            "short30-vf-bf-ts1",
            "short30-vf-bf-ts2",
            "short30-vf-bf-ts3",
            "short30-vf-vote"
        ]
    );
    assert_eq!(
        benchmark(&d, "short30-st-sg").reasons,
        ["SHORT-30 products: prd031 added"]
    );
    let short30 = row(&d, "SHORT-30 products");
    assert_eq!((short30.a, short30.b), (2, 3));
    assert_eq!(row(&d, "SHORT-100 views").b, 0);
    assert!(
        d.notes.contains(
            &"the dhash threshold differs: 6 in short-1.0.0, 8 in short-1.1.0; duplicate \
          findings were made with different settings"
                .to_owned()
        )
    );
    assert!(
        d.notes
            .contains(&"validation settings differ: short.min_stills 5 → 4".to_owned())
    );
}

#[test]
fn id_lists_stop_at_the_cap() {
    let mut tally = Tally::new(2);
    for id in ["a", "b", "c"] {
        tally.added(|| id.to_owned());
    }
    tally.compared(&[], || unreachable!("unchanged records need no id"));
    let changes = tally.finish();
    assert_eq!(changes.added, 3);
    assert_eq!(changes.added_ids, ["a", "b"]);
    assert!(changes.truncated);
    assert_eq!(changes.unchanged, 1);
}

#[test]
fn json_has_one_object_with_the_documented_fields() {
    let a = rsm_release();
    let d = diff(&a, &next(&a, "1.1.0")).unwrap();
    let value = serde_json::to_value(&d).unwrap();
    let keys: BTreeSet<&str> = value
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    assert_eq!(
        keys,
        BTreeSet::from([
            "benchmarks",
            "counts",
            "dataset",
            "from",
            "ground_truth",
            "notes",
            "records",
            "to",
            "withdrawn"
        ])
    );
    assert_eq!(value["dataset"], "rsm");
    assert_eq!(value["records"]["frames"]["unchanged"], 120);
    assert_eq!(
        value["counts"][0],
        json!({"key": "journeys", "a": 6, "b": 6, "delta": 0})
    );
}

#[test]
fn a_device_with_spaces_names_its_folds_as_the_export_does() {
    let mut a = rsm_release();
    for journey in &mut a.rsm.as_mut().unwrap().journeys {
        if journey.device == "glass" {
            journey.device = "Google Glass".to_owned();
        }
    }
    let mut b = next(&a, "1.1.0");
    journey_mut(&mut b, "C1-P01").frames[3].position_m = Some(9.0);
    let d = diff(&a, &b).unwrap();
    let cross = benchmark(&d, "rsm-cross-device-folds");
    let exported: Vec<String> = benchmarks::folds(&b, BenchmarkId::RsmCrossDeviceFolds, 0)
        .unwrap()
        .into_iter()
        .map(|fold| fold.name)
        .filter(|name| name.starts_with("C1-"))
        .collect();
    assert_eq!(
        exported,
        [
            "C1-db-google-glass-query-nexus4",
            "C1-db-nexus4-query-google-glass"
        ]
    );
    assert_eq!(cross.folds, exported);
}

/// The layouts of the RSM protocol benchmarks over this release (3 passes of C1 and C2).
#[test]
fn rsm_protocol_layouts_follow_their_protocols() {
    let a = rsm_release();
    let sides = |fold: &benchmarks::Fold| -> (BTreeSet<String>, BTreeSet<String>) {
        let journeys = |role: &str| -> BTreeSet<String> {
            let side = fold.sides.iter().find(|s| s.role == role).unwrap();
            side.rows
                .iter()
                .map(|row| match row {
                    benchmarks::Row::Frame(j, _) => {
                        a.rsm.as_ref().unwrap().journeys[*j].record_id.clone()
                    }
                    _ => unreachable!(),
                })
                .collect()
        };
        (journeys("query"), journeys("database"))
    };
    let set = |ids: &[&str]| -> BTreeSet<String> { ids.iter().map(|s| (*s).to_owned()).collect() };

    // Database size: nested databases in a seeded order, the other passes queried.
    for seed in [0, 1, 7] {
        let folds = benchmarks::folds(&a, BenchmarkId::RsmDbSize, seed).unwrap();
        let names: Vec<&str> = folds.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["C1-db1", "C1-db2", "C2-db1", "C2-db2"]);
        let (q1, d1) = sides(&folds[0]);
        let (q2, d2) = sides(&folds[1]);
        assert_eq!((d1.len(), d2.len(), q1.len(), q2.len()), (1, 2, 2, 1));
        assert!(d1.is_subset(&d2) && q2.is_subset(&q1));
        assert!(d2.is_disjoint(&q2));
        assert_eq!(benchmarks::db_size_of_fold(&folds[1].name), Some(2));
    }
    let order = |seed| {
        let folds = benchmarks::folds(&a, BenchmarkId::RsmDbSize, seed).unwrap();
        sides(&folds[0]).1
    };
    assert!(
        (0..8).map(order).collect::<BTreeSet<_>>().len() > 1,
        "the seed draws the passes"
    );

    // Path identification: one fold per pass number, every other pass of every corridor.
    let folds = benchmarks::folds(&a, BenchmarkId::RsmPathId, 0).unwrap();
    assert_eq!(folds.len(), 3);
    assert_eq!(folds[1].name, "P02");
    assert_eq!(
        sides(&folds[1]),
        (
            set(&["C1-P02", "C2-P02"]),
            set(&["C1-P01", "C1-P03", "C2-P01", "C2-P03"])
        )
    );

    // Cross-device as the source ran it: the database one device's other passes.
    let folds = benchmarks::folds(&a, BenchmarkId::RsmCrossDevice, 0).unwrap();
    let fold = folds.iter().find(|f| f.name == "C1-P03-db-nexus4").unwrap();
    assert_eq!(sides(fold), (set(&["C1-P02", "C1-P03"]), set(&["C1-P01"])));
    // The only glass pass of a corridor has nothing of its device to match against.
    let fold = folds.iter().find(|f| f.name == "C1-P02-db-glass").unwrap();
    assert!(sides(fold).1.is_empty());
    assert_eq!(folds.len(), 6);
}
