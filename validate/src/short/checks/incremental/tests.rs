//! The incremental checks against the reference: random stores built up in random batches,
//! compared with `check_short` over the records so far after every batch.

use std::collections::{BTreeSet, HashMap, HashSet};

use curator_schema::random::SplitMix64;
use curator_schema::{
    AssetRecord, AssetRole, BlobAnalysis, Condition, Elevation, FirstRelease, Product, ProductId,
    Sha256,
};

use super::ShortState;
use crate::short::checks::check_short;
use crate::short::checks::tests::{FULL, mask_analysis, picture, record};
use crate::short::{ShortConfig, ShortInventory};

const RENDITION: (u32, u32) = (986, 653);

/// A small world where collisions are common: few products, cells, paths, contents and
/// difference hashes, so that exact and perceptual duplicates, second files of a cell,
/// camera majorities and thin stills groups all change as records arrive.
struct World {
    random: SplitMix64,
    /// Difference hashes pictures are drawn near.
    bases: Vec<u64>,
    analyses: HashMap<Sha256, BlobAnalysis>,
    next_id: i64,
}

impl World {
    fn new(seed: u64) -> Self {
        let mut random = SplitMix64::new(seed);
        let bases = (0..6).map(|_| random.next_u64()).collect();
        Self {
            random,
            bases,
            analyses: HashMap::new(),
            next_id: 0,
        }
    }

    fn below(&mut self, n: u64) -> u64 {
        self.random.below(n)
    }

    fn chance(&mut self, percent: u64) -> bool {
        self.below(100) < percent
    }

    /// A content: one of few, so that the same bytes come back.
    fn content(&mut self, kind: &str) -> Sha256 {
        let n = self.below(40);
        Sha256::of_bytes(format!("{kind} {n}").as_bytes())
    }

    /// A hash near one of the bases: 0 to 9 bits flipped (the threshold is 6).
    fn near_hash(&mut self) -> u64 {
        let pick = self.below(self.bases.len() as u64) as usize;
        let base = self.bases[pick];
        let mut hash = base;
        for _ in 0..self.below(10) {
            hash ^= 1 << self.below(64);
        }
        hash
    }

    /// The analysis of a picture, decided the first time its bytes are seen; some have none.
    fn picture(&mut self, sha: Sha256, size: (u32, u32)) {
        if self.analyses.contains_key(&sha) || self.chance(5) {
            return;
        }
        let mut analysis = picture(sha, size, self.near_hash());
        if self.chance(8) {
            analysis.decoded = false;
            analysis.error = Some("truncated".into());
        }
        if self.chance(50) {
            // Thumbnails that agree or not, to exercise the confirmation step.
            let shade = if self.chance(70) { 100 } else { 200 };
            analysis.thumbnail = Some(vec![shade; 256]);
        }
        self.analyses.insert(sha, analysis);
    }

    fn record(&mut self, role: AssetRole, product: u16, path: String, sha: Sha256) -> AssetRecord {
        self.next_id += 1;
        let mut r = record(role, product, &path, sha);
        r.asset_id = self.next_id;
        r
    }

    fn model(&mut self, role: AssetRole) -> AssetRecord {
        let product = 1 + self.below(5) as u16; // product 5 is not in the catalogue
        let e = self.below(3) as usize;
        let r = self.below(4) as usize;
        let tag = ["", "b", "c"][self.below(3) as usize];
        let suffix = if role == AssetRole::ModelMask {
            "_mask"
        } else {
            ""
        };
        let path = format!("prd{product:03}/e{}/r{r:02}{tag}{suffix}.png", e + 1);
        let sha = self.content(if role == AssetRole::ModelMask {
            "mask"
        } else {
            "view"
        });
        let mut record = self.record(role, product, path, sha);
        record.elevation_cm = Some(Elevation::HEIGHTS_CM[e]);
        record.rotation_deg = Some(u16::try_from(r * 30).unwrap());
        if self.chance(3) {
            record.rotation_deg = Some(45);
        }
        if self.chance(15) {
            record.metadata.camera_model = Some("EOS 5D".into());
        }
        if self.chance(5) {
            record.metadata.orientation = Some(6);
        }
        let size = if self.chance(80) { FULL } else { RENDITION };
        (record.metadata.width, record.metadata.height) = (Some(size.0), Some(size.1));
        if role == AssetRole::ModelMask {
            if !self.analyses.contains_key(&sha) && !self.chance(5) {
                let pixels = if self.chance(10) { 0 } else { 5000 };
                let size = if self.chance(85) { FULL } else { RENDITION };
                self.analyses.insert(sha, mask_analysis(sha, size, pixels));
            }
        } else {
            self.picture(sha, size);
        }
        record
    }

    fn query(&mut self) -> AssetRecord {
        let video = self.chance(10);
        let role = if video {
            AssetRole::QueryVideo
        } else {
            AssetRole::QueryStill
        };
        let product = 1 + self.below(5) as u16;
        let volunteer = ["ana", "ben", "cy"][self.below(3) as usize];
        let condition = if self.chance(50) {
            Condition::Sighted
        } else {
            Condition::Blindfolded
        };
        let n = self.below(30);
        let path = format!(
            "{volunteer}/{}/prd{product:03}/IMG_{n:04}.jpg",
            condition.as_str()
        );
        // Some queries are a model view's bytes.
        let sha = if !video && self.chance(10) {
            self.content("view")
        } else {
            self.content("query")
        };
        let mut q = self.record(role, product, path, sha);
        q.volunteer = Some(volunteer.into());
        q.condition = Some(condition);
        q.group = role.query_group(condition);
        if self.chance(90) {
            q.device_make = Some("Apple".into());
            q.device_model = Some("iPhone 6".into());
        }
        q.metadata.media_type = Some(if video { "video/mp4" } else { "image/jpeg" }.into());
        let size = if self.chance(90) {
            (1280, 960)
        } else {
            (100, 80)
        };
        (q.metadata.width, q.metadata.height) = (Some(size.0), Some(size.1));
        if video {
            q.frames_state = Some(
                if self.chance(50) {
                    "extracted"
                } else {
                    "pending"
                }
                .into(),
            );
        } else {
            self.picture(sha, size);
        }
        q
    }

    fn any(&mut self) -> AssetRecord {
        match self.below(10) {
            0..=3 => self.model(AssetRole::ModelView),
            4..=6 => self.model(AssetRole::ModelMask),
            _ => self.query(),
        }
    }
}

fn catalogue() -> Vec<Product> {
    (1..=4)
        .map(|n| Product {
            product_id: ProductId::new(n).unwrap(),
            name: format!("product {n}"),
            first_release: if n == 4 {
                FirstRelease::Short100
            } else {
                FirstRelease::Short30
            },
        })
        .collect()
}

/// The analyses of the records' blobs the world has decided so far.
fn analyses_of(world: &World, records: &[AssetRecord]) -> HashMap<Sha256, BlobAnalysis> {
    records
        .iter()
        .filter_map(|r| world.analyses.get(&r.sha256).map(|a| (r.sha256, a.clone())))
        .collect()
}

/// Builds a random store in random batches and compares after each one; returns how many
/// findings the last comparison covered.
fn compare_along(seed: u64, config: &ShortConfig) -> usize {
    let mut world = World::new(seed);
    let products = catalogue();
    let mut state = ShortState::new(&products, config);
    let mut inventory = ShortInventory {
        products,
        records: Vec::new(),
    };
    let mut findings = 0;
    for step in 0..25 {
        let size = 1 + world.below(12);
        let batch: Vec<AssetRecord> = (0..size).map(|_| world.any()).collect();
        // Now and then a pending video's frames get extracted by a later ingest.
        let mut changed = Vec::new();
        for record in &mut inventory.records {
            if record.frames_state.as_deref() == Some("pending") && world.chance(30) {
                record.frames_state = Some("extracted".into());
                changed.push(record.clone());
            }
        }
        inventory.records.extend(batch.iter().cloned());
        let analyses = analyses_of(&world, &inventory.records);
        let new = analyses_of(&world, &batch);
        state.add(batch, changed, new);

        let expected = check_short(&inventory, &analyses, config);
        let got = state.report();
        assert_eq!(
            got.findings, expected.findings,
            "seed {seed}, step {step}: the findings differ"
        );
        assert_eq!(
            got, expected,
            "seed {seed}, step {step}: the reports differ"
        );
        findings = expected.findings.len();

        // What a submission is answered from contains every finding naming its paths.
        let paths: HashSet<&str> = inventory
            .records
            .iter()
            .rev()
            .take(size as usize)
            .map(|r| r.path.as_str())
            .collect();
        let subjects: BTreeSet<String> = ["prd002".to_owned()].into();
        let about = state.findings_about(paths.iter().copied(), &subjects);
        for finding in &expected.findings {
            let named = finding.path.as_deref().is_some_and(|p| paths.contains(p));
            let of_subject = finding.path.is_none()
                && finding
                    .product_id
                    .as_ref()
                    .is_some_and(|p| subjects.contains(p));
            if named || of_subject {
                assert!(
                    about.contains(finding),
                    "seed {seed}, step {step}: {finding:?} is missing"
                );
            }
        }
    }
    // Built at once, the state agrees as well.
    let analyses = analyses_of(&world, &inventory.records);
    assert_eq!(
        ShortState::build(&inventory, &analyses, config).report(),
        check_short(&inventory, &analyses, config),
        "seed {seed}: built at once"
    );
    findings
}

#[test]
fn incremental_checks_equal_a_full_check_after_every_batch() {
    let config = ShortConfig::default();
    let mut findings = 0;
    for seed in 0..40 {
        findings += compare_along(seed, &config);
    }
    // The worlds are small enough for many findings of every kind to arise.
    assert!(findings > 1000, "only {findings} findings compared");
}

#[test]
fn incremental_checks_hold_for_other_thresholds() {
    for threshold in [0, 1, 13, 63, 64, 200] {
        let config = ShortConfig {
            dhash_threshold: threshold,
            min_stills: 2,
            ..ShortConfig::default()
        };
        for seed in 0..6 {
            compare_along(1000 + seed, &config);
        }
    }
}

#[test]
fn near_index_finds_every_hash_within_the_threshold() {
    let mut random = SplitMix64::new(7);
    for threshold in [0, 3, 6, 20, 64] {
        let mut index = super::NearIndex::new(threshold);
        let base = random.next_u64();
        let hashes: Vec<u64> = (0..300)
            .map(|_| {
                let mut h = base;
                for _ in 0..random.below(u64::from(threshold) + 3) {
                    h ^= 1 << random.below(64);
                }
                h
            })
            .collect();
        for (i, &h) in hashes.iter().enumerate() {
            index.insert(h, i);
        }
        for &h in &hashes {
            let near: BTreeSet<usize> = index.near(h).into_iter().collect();
            for (i, &other) in hashes.iter().enumerate() {
                if (h ^ other).count_ones() <= threshold {
                    assert!(near.contains(&i), "threshold {threshold}");
                }
            }
        }
    }
}
