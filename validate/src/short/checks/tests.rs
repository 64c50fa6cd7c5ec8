use std::collections::HashMap;

use super::*;
use crate::short::{CellState, ShortConfig, ShortInventory, ShortReport};
use curator_schema::{
    AnalysisKind, AssetRecord, AssetRole, BlobAnalysis, Condition, Elevation, FirstRelease,
    MaskStats, MediaMetadata, Product, ProductId, Sha256,
};

pub(crate) const FULL: (u32, u32) = (4928, 3264);

/// A far-from-everything 64-bit value per seed (splitmix64), so that random pairs sit
/// about 32 bits apart, far above the threshold.
pub(crate) fn scramble(seed: u64) -> u64 {
    curator_schema::random::splitmix64(seed)
}

pub(crate) fn record(role: AssetRole, product: u16, path: &str, sha: Sha256) -> AssetRecord {
    AssetRecord {
        asset_id: 0,
        path: path.to_owned(),
        sha256: sha,
        bytes: 1,
        metadata: MediaMetadata {
            media_type: Some("image/png".into()),
            camera_make: Some("Canon".into()),
            camera_model: Some("EOS 600D".into()),
            ..MediaMetadata::default()
        },
        role,
        product_id: ProductId::new(product).unwrap(),
        elevation_cm: None,
        rotation_deg: None,
        group: None,
        volunteer: None,
        condition: None,
        device_make: None,
        device_model: None,
        device_source: None,
        frames_state: None,
        frames: None,
        blob_path: String::new(),
        contribution_id: None,
    }
}

pub(crate) fn picture(sha: Sha256, size: (u32, u32), dhash: u64) -> BlobAnalysis {
    BlobAnalysis {
        sha256: sha,
        version: 1,
        kind: AnalysisKind::Picture,
        decoded: true,
        error: None,
        width: Some(size.0),
        height: Some(size.1),
        dhash: Some(dhash),
        thumbnail: None,
        mask: None,
    }
}

pub(crate) fn mask_analysis(sha: Sha256, size: (u32, u32), object_pixels: u64) -> BlobAnalysis {
    BlobAnalysis {
        sha256: sha,
        version: 1,
        kind: AnalysisKind::Mask,
        decoded: true,
        error: None,
        width: Some(size.0),
        height: Some(size.1),
        dhash: None,
        thumbnail: None,
        mask: Some(MaskStats {
            levels: if object_pixels == 0 {
                vec![0]
            } else {
                vec![0, 255]
            },
            object_pixels,
            bbox: (object_pixels > 0).then_some((10, 10, 100, 100)),
            edges: String::new(),
        }),
    }
}

/// The test's store: records plus analyses.
#[derive(Default)]
pub(crate) struct Fixture {
    pub inventory: ShortInventory,
    pub analyses: HashMap<Sha256, BlobAnalysis>,
}

impl Fixture {
    pub(crate) fn product(&mut self, n: u16, release: FirstRelease) {
        self.inventory.products.push(Product {
            product_id: ProductId::new(n).unwrap(),
            name: format!("product {n}"),
            first_release: release,
        });
    }

    /// Adds a view and its mask to a cell; returns the view's record index.
    pub(crate) fn cell(&mut self, n: u16, e: usize, r: usize, tag: &str) -> usize {
        let (cm, deg) = (Elevation::HEIGHTS_CM[e], rotation_deg(r));
        let view_sha = Sha256::of_bytes(format!("view {n} {e} {r} {tag}").as_bytes());
        let mut view = record(
            AssetRole::ModelView,
            n,
            &format!("prd{n:03}/e{}/r{r:02}{tag}.png", e + 1),
            view_sha,
        );
        view.elevation_cm = Some(cm);
        view.rotation_deg = Some(deg);
        view.metadata.width = Some(FULL.0);
        view.metadata.height = Some(FULL.1);
        let seed = u64::from(n) * 1000 + (e * 12 + r) as u64 * 10 + tag.len() as u64;
        self.analyses
            .insert(view_sha, picture(view_sha, FULL, scramble(seed)));
        let mask_sha = Sha256::of_bytes(format!("mask {n} {e} {r} {tag}").as_bytes());
        let mut mask = record(
            AssetRole::ModelMask,
            n,
            &format!("prd{n:03}/e{}/r{r:02}{tag}_mask.png", e + 1),
            mask_sha,
        );
        mask.elevation_cm = Some(cm);
        mask.rotation_deg = Some(deg);
        self.analyses
            .insert(mask_sha, mask_analysis(mask_sha, FULL, 5000));
        self.inventory.records.push(view);
        self.inventory.records.push(mask);
        self.inventory.records.len() - 2
    }

    pub(crate) fn complete(&mut self, n: u16, release: FirstRelease) {
        self.product(n, release);
        for e in 0..3 {
            for r in 0..12 {
                self.cell(n, e, r, "");
            }
        }
    }

    fn find(&self, n: u16, role: AssetRole, cm: u16, deg: u16) -> usize {
        self.inventory
            .records
            .iter()
            .position(|x| {
                x.role == role
                    && x.product_id.number() == n
                    && x.elevation_cm == Some(cm)
                    && x.rotation_deg == Some(deg)
            })
            .unwrap()
    }

    pub(crate) fn check(&self) -> ShortReport {
        check_short(&self.inventory, &self.analyses, &ShortConfig::default())
    }
}

fn summary(report: &ShortReport) -> Vec<(&'static str, String, Option<u16>, Option<u16>)> {
    report
        .findings
        .iter()
        .map(|f| {
            (
                f.code,
                f.product_id.clone().unwrap_or_default(),
                f.elevation_cm,
                f.rotation_deg,
            )
        })
        .collect()
}

#[test]
fn a_complete_product_is_covered_with_every_subset() {
    let mut fx = Fixture::default();
    fx.complete(1, FirstRelease::Short30);
    let report = fx.check();
    assert!(report.findings.is_empty(), "{:#?}", report.findings);
    assert_eq!((report.products, report.covered), (1, 1));
    let c = &report.coverage[0];
    assert!(c.covered && c.subsets.ts1 && c.subsets.ts2);
    assert_eq!(c.subsets.ts3_elevations_cm, [17, 47, 68]);
    assert_eq!(c.first_release, "SHORT-30");
}

#[test]
fn damaged_cells_are_named_exactly() {
    let mut fx = Fixture::default();
    fx.complete(1, FirstRelease::Short30);
    fx.complete(2, FirstRelease::Short30);
    fx.complete(3, FirstRelease::Short100);

    // Product 2: a deleted cell (view and mask).
    let v = fx.find(2, AssetRole::ModelView, 17, 0);
    fx.inventory.records.remove(v);
    let m = fx.find(2, AssetRole::ModelMask, 17, 0);
    fx.inventory.records.remove(m);
    // A second file for one cell.
    let extra = fx.cell(2, 0, 1, "_copy");
    fx.inventory.records.remove(extra + 1); // only the view, the cell keeps one mask
    // A resized duplicate: the view of 47 cm 90° is the 17 cm 60° picture at rendition size.
    let source = fx.find(2, AssetRole::ModelView, 17, 60);
    let source_hash = fx.analyses[&fx.inventory.records[source].sha256]
        .dhash
        .unwrap();
    let resized = fx.find(2, AssetRole::ModelView, 47, 90);
    let resized_sha = fx.inventory.records[resized].sha256;
    fx.analyses.insert(
        resized_sha,
        picture(resized_sha, (986, 653), source_hash ^ 0b101),
    );
    let resized_mask = fx.find(2, AssetRole::ModelMask, 47, 90);
    let resized_mask_sha = fx.inventory.records[resized_mask].sha256;
    fx.analyses.insert(
        resized_mask_sha,
        mask_analysis(resized_mask_sha, (986, 653), 300),
    );
    // A blank mask.
    let blank = fx.find(2, AssetRole::ModelMask, 47, 120);
    let blank_sha = fx.inventory.records[blank].sha256;
    fx.analyses
        .insert(blank_sha, mask_analysis(blank_sha, FULL, 0));
    // A mask of the wrong size.
    let small = fx.find(2, AssetRole::ModelMask, 68, 150);
    let small_sha = fx.inventory.records[small].sha256;
    fx.analyses
        .insert(small_sha, mask_analysis(small_sha, (986, 653), 300));
    // One view from another camera.
    let other = fx.find(2, AssetRole::ModelView, 68, 180);
    fx.inventory.records[other].metadata.camera_model = Some("EOS 5D".into());
    // Product 3: only an odd rotation missing, so TS2 and two TS3 elevations survive.
    let v = fx.find(3, AssetRole::ModelView, 47, 30);
    fx.inventory.records.remove(v);
    let m = fx.find(3, AssetRole::ModelMask, 47, 30);
    fx.inventory.records.remove(m);

    let report = fx.check();
    let p2 = |code, e, r| (code, "prd002".to_owned(), Some(e), Some(r));
    assert_eq!(
        summary(&report),
        vec![
            p2("view-missing", 17, 0),
            p2("view-duplicate-cell", 17, 30),
            p2("view-duplicate-cell", 17, 30),
            p2("duplicate-perceptual", 47, 90),
            p2("mask-empty", 47, 120),
            p2("mask-size-mismatch", 68, 150),
            p2("view-camera-mismatch", 68, 180),
            ("view-missing", "prd003".to_owned(), Some(47), Some(30)),
        ]
    );
    let perceptual = &report.findings[3];
    assert!(
        perceptual.message.contains("distance 2, threshold 6"),
        "{}",
        perceptual.message
    );
    assert!(perceptual.message.contains("prd002 17 cm 60°"));
    assert_eq!(perceptual.severity, super::super::Severity::Error);
    assert!(
        report
            .findings
            .iter()
            .all(|f| super::super::codes::explain(f.code).is_some())
    );

    assert_eq!((report.products, report.covered), (3, 1));
    let c2 = &report.coverage[1];
    assert_eq!(c2.cells[0][0], CellState::Missing);
    assert_eq!(c2.cells[0][1], CellState::Duplicate);
    assert_eq!(c2.cells[1][3], CellState::Unsound);
    assert_eq!(c2.cells[1][4], CellState::BadMask);
    assert_eq!(c2.cells[2][5], CellState::BadMask);
    assert_eq!(c2.cells[2][6], CellState::Unsound);
    assert_eq!(c2.cells[0][2], CellState::Sound);
    let sound = c2
        .cells
        .iter()
        .flatten()
        .filter(|s| **s == CellState::Sound);
    assert_eq!(sound.count(), 30);
    assert!(!c2.subsets.ts1 && !c2.subsets.ts2);
    assert!(c2.subsets.ts3_elevations_cm.is_empty());
    let c3 = &report.coverage[2];
    assert!(!c3.covered && c3.subsets.ts2);
    assert_eq!(c3.subsets.ts3_elevations_cm, [17, 68]);
    assert_eq!(c3.first_release, "SHORT-100");
}

#[test]
fn wrong_sizes_unreadable_views_and_exact_copies_are_found() {
    let mut fx = Fixture::default();
    fx.complete(1, FirstRelease::Short30);
    let wrong = fx.find(1, AssetRole::ModelView, 17, 0);
    let sha = fx.inventory.records[wrong].sha256;
    fx.analyses.insert(sha, picture(sha, (1000, 700), 42));
    let broken = fx.find(1, AssetRole::ModelView, 17, 30);
    let sha = fx.inventory.records[broken].sha256;
    if let Some(a) = fx.analyses.get_mut(&sha) {
        a.decoded = false;
        a.error = Some("truncated".into());
    }
    let original = fx.find(1, AssetRole::ModelView, 47, 0);
    let copy = fx.find(1, AssetRole::ModelView, 68, 0);
    fx.inventory.records[copy].sha256 = fx.inventory.records[original].sha256;
    let report = fx.check();
    let codes: Vec<_> = summary(&report)
        .into_iter()
        .map(|(c, _, e, r)| (c, e.unwrap(), r.unwrap()))
        .collect();
    assert_eq!(
        codes,
        [
            ("view-wrong-size", 17, 0),
            ("view-unreadable", 17, 30),
            ("duplicate-exact", 68, 0)
        ]
    );
    assert_eq!(report.coverage[0].cells[0][0], CellState::WrongSize);
}

fn query(
    fx: &mut Fixture,
    role: AssetRole,
    product: u16,
    volunteer: &str,
    condition: Condition,
    path: &str,
) -> usize {
    let sha = Sha256::of_bytes(path.as_bytes());
    let mut q = record(role, product, path, sha);
    q.volunteer = Some(volunteer.into());
    q.condition = Some(condition);
    q.group = role.query_group(condition);
    q.device_make = Some("Apple".into());
    q.device_model = Some("iPhone 6".into());
    q.metadata.camera_make = Some("Apple".into());
    q.metadata.camera_model = Some("iPhone 6".into());
    q.metadata.media_type = Some(if role == AssetRole::QueryVideo {
        "video/mp4".into()
    } else {
        "image/jpeg".into()
    });
    q.metadata.width = Some(1280);
    q.metadata.height = Some(960);
    if role == AssetRole::QueryVideo {
        q.frames_state = Some("extracted".into());
    } else {
        let seed = 1_000_000 + fx.inventory.records.len() as u64;
        fx.analyses
            .insert(sha, picture(sha, (1280, 960), scramble(seed)));
    }
    fx.inventory.records.push(q);
    fx.inventory.records.len() - 1
}

#[test]
fn query_checks_find_each_problem_once() {
    use AssetRole::{QueryStill, QueryVideo};
    use Condition::{Blindfolded, Sighted};
    let mut fx = Fixture::default();
    fx.complete(1, FirstRelease::Short30);
    fx.complete(2, FirstRelease::Short100);
    for i in 0..5 {
        query(
            &mut fx,
            QueryStill,
            1,
            "v01",
            Sighted,
            &format!("q/v01/sg/{i}.jpg"),
        );
    }
    let no_phone = query(
        &mut fx,
        QueryStill,
        1,
        "v01",
        Sighted,
        "q/v01/sg/nophone.jpg",
    );
    let r = &mut fx.inventory.records[no_phone];
    r.device_make = None;
    r.device_model = None;
    r.metadata.camera_make = None;
    r.metadata.camera_model = None;
    let low = query(&mut fx, QueryStill, 1, "v01", Sighted, "q/v01/sg/low.jpg");
    let sha = fx.inventory.records[low].sha256;
    fx.analyses.insert(sha, picture(sha, (200, 150), 7));
    // Portrait within range must pass: 960 x 1280.
    let portrait = query(
        &mut fx,
        QueryStill,
        1,
        "v01",
        Sighted,
        "q/v01/sg/portrait.jpg",
    );
    let sha = fx.inventory.records[portrait].sha256;
    fx.analyses
        .insert(sha, picture(sha, (960, 1280), scramble(77)));
    // A query still that is a model view's bytes, and one that is its picture re-encoded.
    let view = fx.find(1, AssetRole::ModelView, 47, 210);
    let view_sha = fx.inventory.records[view].sha256;
    let view_hash = fx.analyses[&view_sha].dhash.unwrap();
    let exact = query(&mut fx, QueryStill, 1, "v01", Sighted, "q/v01/sg/exact.jpg");
    fx.inventory.records[exact].sha256 = view_sha;
    let similar = query(
        &mut fx,
        QueryStill,
        1,
        "v01",
        Sighted,
        "q/v01/sg/similar.jpg",
    );
    let sha = fx.inventory.records[similar].sha256;
    fx.analyses
        .insert(sha, picture(sha, (1280, 960), view_hash ^ 0b1000_0001));
    query(
        &mut fx,
        QueryStill,
        99,
        "v01",
        Sighted,
        "q/v01/sg/unknown.jpg",
    );
    query(
        &mut fx,
        QueryStill,
        2,
        "v01",
        Sighted,
        "q/v01/sg/short100.jpg",
    );
    for i in 0..3 {
        query(
            &mut fx,
            QueryStill,
            1,
            "v02",
            Blindfolded,
            &format!("q/v02/bf/{i}.jpg"),
        );
    }
    let pending = query(
        &mut fx,
        QueryVideo,
        1,
        "v01",
        Sighted,
        "q/v01/sg/pending.mp4",
    );
    fx.inventory.records[pending].frames_state = Some("pending".into());
    query(&mut fx, QueryVideo, 1, "v01", Sighted, "q/v01/sg/done.mp4");
    let not_image = query(&mut fx, QueryStill, 1, "v03", Sighted, "q/v03/sg/clip.jpg");
    fx.inventory.records[not_image].metadata.media_type = Some("video/mp4".into());

    let report = fx.check();
    let mut got: Vec<(&str, Option<String>)> = report
        .findings
        .iter()
        .map(|f| (f.code, f.path.clone()))
        .collect();
    got.sort();
    let p = |s: &str| Some(s.to_owned());
    let mut expected = vec![
        ("query-phone-unknown", p("q/v01/sg/nophone.jpg")),
        ("query-resolution-out-of-range", p("q/v01/sg/low.jpg")),
        ("duplicate-exact", p("q/v01/sg/exact.jpg")),
        // The copied view's bytes are 4928x3264, larger than any published query.
        ("query-resolution-out-of-range", p("q/v01/sg/exact.jpg")),
        ("duplicate-perceptual", p("q/v01/sg/similar.jpg")),
        ("query-product-unknown", p("q/v01/sg/unknown.jpg")),
        ("query-product-not-short30", p("q/v01/sg/short100.jpg")),
        ("query-too-few-stills", None),
        ("query-too-few-stills", None),
        ("query-video-frames-pending", p("q/v01/sg/pending.mp4")),
        ("query-group-mismatch", p("q/v03/sg/clip.jpg")),
    ];
    expected.sort();
    assert_eq!(got, expected, "{:#?}", report.findings);
    let few: Vec<&str> = report
        .findings
        .iter()
        .filter(|f| f.code == "query-too-few-stills")
        .map(|f| f.message.as_str())
        .collect();
    assert!(few.iter().any(|m| m.contains("v02")
        && m.contains("prd001")
        && m.contains("blindfolded")
        && m.contains("found 3")));
    assert!(
        few.iter()
            .any(|m| m.contains("v03") && m.contains("found 1"))
    );
    let similar = report
        .findings
        .iter()
        .find(|f| f.code == "duplicate-perceptual")
        .unwrap();
    assert!(similar.message.contains("distance 2, threshold 6"));
    assert!(report.coverage[0].covered);
}
