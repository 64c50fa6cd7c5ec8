//! The named benchmarks: which records of a release go on which side of which fold, and the
//! check that no file on one side is a copy or near-copy of a file on another.

use std::collections::{BTreeMap, BTreeSet, HashMap};

use curator_schema::random::splitmix64;
use curator_schema::{
    BenchmarkId, BlobAnalysis, DEFAULT_TS3_ELEVATION_CM, DeviceSlug, FirstRelease, QueryGroup,
    Rendition, Sha256, TrainingSubset,
};
use curator_validate::short::analyse::{hamming, same_picture};

use crate::description::Dataset;
use crate::manifest::Manifest;

/// Shares of the queries (by count) that `short-by-volunteer` aims for.
pub const BY_VOLUNTEER_SHARES: [(&str, f64); 3] =
    [("train", 0.6), ("validation", 0.2), ("test", 0.2)];

/// A benchmark's identity, dataset and protocol.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Benchmark {
    pub id: BenchmarkId,
    pub dataset: Dataset,
    pub protocol: String,
}

impl Benchmark {
    /// The benchmark of `id`, with its protocol text.
    pub fn of(id: BenchmarkId) -> Self {
        Self {
            id,
            dataset: id.dataset(),
            protocol: format!("{} {}", protocol(id), renditions_text(id.dataset())),
        }
    }

    /// Its name, as the command line and the documents spell it (`rsm-loo`).
    pub fn name(&self) -> String {
        self.id.to_string()
    }
}

impl Benchmark {
    /// The facts of its protocol that a published figure must share to be compared with it.
    pub fn key(&self) -> ProtocolKey {
        let (products, group, subset) = match self.id {
            BenchmarkId::ShortGroup { products, group } => {
                (Some(products), Some(group), Some(TrainingSubset::Ts1))
            }
            BenchmarkId::ShortSubset { group, subset } => {
                (Some(FirstRelease::Short30), Some(group), Some(subset))
            }
            BenchmarkId::ShortVfVote => {
                (Some(FirstRelease::Short30), None, Some(TrainingSubset::Ts1))
            }
            _ => (None, None, None),
        };
        ProtocolKey {
            dataset: self.dataset,
            products,
            group,
            subset,
            arrangement: match self.id {
                BenchmarkId::RsmLoo => Arrangement::LeaveOneJourneyOut,
                BenchmarkId::RsmCrossDevice => Arrangement::DatabaseFromOneDevice,
                BenchmarkId::RsmCrossDeviceFolds => Arrangement::EveryPairOfDevices,
                BenchmarkId::RsmDbSize => Arrangement::DatabaseSize,
                BenchmarkId::RsmPathId => Arrangement::PathIdentification,
                BenchmarkId::ShortGroup { .. } | BenchmarkId::ShortSubset { .. } => {
                    Arrangement::GroupAgainstModelViews
                }
                BenchmarkId::ShortVfVote => Arrangement::VideoVote,
                BenchmarkId::ShortByVolunteer => Arrangement::SplitByVolunteer,
            },
        }
    }

    /// The renditions its pictures are published at (SPEC §7, "Renditions"): the sizes a
    /// figure measured on them may be compared with. An export holds one of them,
    /// [`exported_rendition`].
    pub fn renditions(&self) -> &'static [Rendition] {
        Rendition::published(self.dataset)
    }
}

/// How a protocol arranges queries against a database (or train against test), in words
/// that both the benchmarks and the published figures use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Arrangement {
    /// RSM: each journey's frames against the other passes of its corridor, every device.
    LeaveOneJourneyOut,
    /// RSM: the database (and anything learnt) from the passes of one device, queries from
    /// every remaining pass of both devices (the source's cross-device protocol).
    DatabaseFromOneDevice,
    /// RSM: the database every pass of one device, the queries every pass of another.
    EveryPairOfDevices,
    /// RSM: the database n passes of the corridor drawn by seed, n from 1 to 9.
    DatabaseSize,
    /// RSM: which corridor a query comes from, with every corridor in the database.
    PathIdentification,
    /// SHORT: one query group ranked against the model views of a product set.
    GroupAgainstModelViews,
    /// SHORT: a video classified by the majority vote of its first frames.
    VideoVote,
    /// SHORT: the queries split into train, validation and test by volunteer.
    SplitByVolunteer,
}

/// The facts of a protocol that decide whether two results can be compared: the dataset,
/// the SHORT product set on the database side, the training subset of its views and the
/// query group, and the arrangement of queries against the database (which includes the
/// devices on each side).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ProtocolKey {
    pub dataset: Dataset,
    pub products: Option<FirstRelease>,
    pub group: Option<QueryGroup>,
    /// SHORT: the model views on the train side (TS1: all 36 of each product).
    pub subset: Option<TrainingSubset>,
    pub arrangement: Arrangement,
}

/// The size an export of the dataset holds today: RSM frames at 208×117, SHORT model views at
/// 986×653.
pub fn exported_rendition(dataset: Dataset) -> Rendition {
    match dataset {
        Dataset::Rsm => Rendition::new(208, 117),
        Dataset::Short => {
            let (width_px, height_px) = crate::write::VIEW_RENDITION;
            Rendition::new(width_px, height_px)
        }
    }
}

/// Every benchmark curator knows, in the fixed order of [`BenchmarkId::all`].
pub fn benchmarks() -> Vec<Benchmark> {
    BenchmarkId::all().into_iter().map(Benchmark::of).collect()
}

/// The sizes a benchmark's pictures can be exported at (SPEC §7, "Renditions").
fn renditions_text(dataset: Dataset) -> String {
    let published: Vec<String> = Rendition::published(dataset)
        .iter()
        .map(ToString::to_string)
        .collect();
    match dataset {
        Dataset::Rsm => format!(
            "Frames are exported at the 208x117 stored at ingest, or (--rendition) made from \
             each journey's video at its own size (native) or any WxH, with the same frames \
             and indices; the published renditions are {}. A journey ingested as a frames \
             folder has its 208x117 frames only. Published figures attach only to the \
             rendition they were measured on.",
            published.join(" ")
        ),
        Dataset::Short => format!(
            "Model views are exported at 986x653 (larger views resized), or (--views original) \
             as the stored originals at 4928x3264; the published renditions are {}. Published \
             figures attach only to the rendition they were measured on.",
            published.join(" ")
        ),
    }
}

/// What a benchmark's folds are, for `curator benchmarks`, the card and `benchmark.json`.
fn protocol(id: BenchmarkId) -> String {
    match id {
        BenchmarkId::RsmLoo => {
            "Leave one journey out (the published RSM protocol): one fold per corridor \
             and pass, named like C3-P04; its query split is that journey's frames, its \
             database split the frames of the other passes of the same corridor. Only \
             frames with a ground-truth position are listed. Nothing learnt may see \
             the held-out journey."
                .into()
        }
        BenchmarkId::RsmCrossDevice => {
            "Cross-device localisation as the source ran it (Table 11: \"a dictionary based \
             on a single device type was used, but all the combinations of remaining passes \
             were submitted as queries\"): for each corridor, each device and each pass \
             filmed with it, a fold named like C3-P04-db-nexus4 whose database (and anything \
             learnt) is every other pass of the corridor filmed with that device, and whose \
             queries are the held-out pass and every pass of the corridor filmed with the \
             other devices, so most queries come from another device. Results are reported \
             per query device (`by_device`). The source does not say how many passes made the \
             dictionary; holding one pass of the database device out, so that both devices \
             are queried, is curator's choice. A corridor filmed once with a device gives that \
             device a fold with an empty database. Only frames with a position are listed."
                .into()
        }
        BenchmarkId::RsmCrossDeviceFolds => {
            "Device pairs (the arrangement rsm-cross-device had before it followed the \
             source): for each corridor and ordered pair of devices, a fold named like \
             C3-db-nexus4-query-glass whose database is every pass of the corridor filmed \
             with the first device and whose queries are the passes filmed with the second, \
             so no query comes from the database's device. The source never ran this \
             arrangement, so no published figure attaches. Only frames with a position are \
             listed."
                .into()
        }
        BenchmarkId::RsmDbSize => {
            "Database size: for each corridor and each n from 1 to 9 (at most one fewer than \
             the corridor's passes), a fold named like C3-db3 whose database is n passes of \
             the corridor and whose queries are its other passes. The passes are put in an \
             order drawn with the seed (per corridor; fold seed-independent names), and the \
             database of n is the first n of that order, so each database holds the one \
             before it and the queries shrink as n grows. Results are reported per n \
             (`by_database_passes`), pooled over corridors. Only frames with a position are \
             listed."
                .into()
        }
        BenchmarkId::RsmPathId => {
            "Path identification: which corridor a query comes from, with the database \
             holding every corridor. One fold per pass number, named like P04: its queries \
             are the pass of that number of every corridor, its database every other pass of \
             every corridor, so no query's own journey (nor any other journey of its pass \
             number) is in its database. Holding out a pass number rather than one journey \
             is curator's choice, to keep the tables small. Predictions must name the matched \
             database frame (matched_record_id), whose corridor is the answer; scored by the \
             correct-corridor rate, and by the position error of the queries whose corridor \
             is right (a wrong corridor counts as a failure in the usual figures). Only \
             frames with a position are listed."
                .into()
        }
        BenchmarkId::ShortGroup { products, group } => {
            let products = match products {
                FirstRelease::Short30 => "the 30 SHORT-30 products",
                FirstRelease::Short100 => "all 100 products (70 of them distractors)",
            };
            format!(
                "SHORT recognition, group {group}: one fold named {group}; its test split is \
                 every {group} query of the SHORT-30 products, its train split the model \
                 views of {products}. The columns ts1, ts2 and ts3 mark the published \
                 training subsets: TS1 all 36 views, TS2 the 18 views every 60° at the three \
                 elevations, TS3 the 12 rotations at the middle elevation (47 cm)."
            )
        }
        BenchmarkId::ShortSubset { group, subset } => {
            let views = match subset {
                TrainingSubset::Ts1 => "TS1, all 36 views of each product (the same train side \
                                        as short30-<group>)"
                    .to_owned(),
                TrainingSubset::Ts2 => "TS2, the 18 views every 60° (rotations r00, r02, …, \
                                        r10) at the three elevations"
                    .to_owned(),
                TrainingSubset::Ts3 => format!(
                    "TS3, the 12 rotations at one elevation: {DEFAULT_TS3_ELEVATION_CM} cm \
                     unless the export asks for another (--ts3-elevation 17|47|68). The \
                     source says \"the same elevation\" and does not name it; \
                     {DEFAULT_TS3_ELEVATION_CM} cm is curator's choice, and benchmark.json \
                     records the one used (ts3_elevation_cm); the tables' ts3 column marks \
                     the 47 cm views whatever the elevation asked"
                ),
            };
            format!(
                "SHORT recognition with a training subset, group {group}: one fold named \
                 {group}-{}; its test split is every {group} query of the SHORT-30 products, \
                 its train split only the model views of the 30 SHORT-30 products in {views}.",
                subset.name()
            )
        }
        BenchmarkId::ShortVfVote => {
            "SHORT sequential-frame voting (Table 5): one fold named vf-vote; its test split is \
             every frame of every query video (sighted and blindfolded: the source does not \
             say which) of the SHORT-30 products, its train split the model views of the 30 \
             SHORT-30 products (TS1). A method scores every frame; a video is classified by \
             the majority vote of the top-1 answers of its first N frames in frame order, for \
             N = 10, 30, 50, 70 and 90 (a video with fewer frames votes with all of them), \
             ties to the lowest product id. Reported per product: the single-frame accuracy \
             (top-1 recall over its frames), and for each N the accuracy over its videos \
             (videos classified correctly / videos) with the population std across its \
             videos (`vote`)."
                .into()
        }
        BenchmarkId::ShortByVolunteer => {
            "SHORT queries of all four groups split into train, validation and test by \
             volunteer (about 60/20/20 of the queries), for methods that learn from \
             queries: volunteers who share a phone stay together, so no volunteer and no \
             phone is on two sides. The split is drawn with a seed; the fold is named \
             seed-N."
                .into()
        }
    }
}

/// One of the benchmark's records on one side of a fold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Row {
    /// Journey index, frame index (positions in the manifest's vectors).
    Frame(usize, usize),
    /// View index.
    View(usize),
    /// Query index (a still).
    Still(usize),
    /// Query index (a video), frame position in its frame list.
    VideoFrame(usize, usize),
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Side {
    /// `query`, `database`, `train`, `validation`, `test`.
    pub role: &'static str,
    pub rows: Vec<Row>,
}

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Fold {
    pub name: String,
    /// What the fold belongs to beyond itself: its corridor for the RSM benchmarks (every fold
    /// of a corridor shares the corridor's passes), its query group for the SHORT groups, and
    /// nothing for the volunteer split.
    pub group: Option<String>,
    pub sides: Vec<Side>,
}

/// Why a benchmark's splits cannot be made from a release.
#[derive(Debug, thiserror::Error)]
pub enum BenchmarkError {
    #[error("{benchmark} is a benchmark of {expected}, and {release} is a {found} release")]
    WrongDataset {
        benchmark: BenchmarkId,
        release: String,
        expected: &'static str,
        found: &'static str,
    },
    #[error("{benchmark} has no fold in {release}: {why}")]
    Empty {
        benchmark: BenchmarkId,
        release: String,
        why: String,
    },
    #[error(
        "{benchmark} refused: {count} file(s) on one side are the same picture as a file on \
         another side of the same fold; the first: {first}"
    )]
    Duplicates {
        benchmark: BenchmarkId,
        count: usize,
        first: String,
        pairs: Vec<String>,
    },
}

/// What a benchmark's folds may depend on beyond the release: the seed of seeded splits, and
/// TS3's elevation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FoldParameters {
    pub seed: u64,
    /// The elevation of TS3's views, cm (17, 47 or 68).
    pub ts3_elevation_cm: u16,
}

impl FoldParameters {
    /// The seed given, TS3 at its default elevation.
    pub fn seeded(seed: u64) -> Self {
        Self {
            seed,
            ts3_elevation_cm: DEFAULT_TS3_ELEVATION_CM,
        }
    }
}

/// The folds of `benchmark` over the release, ready to export: refused when no fold has
/// something on every side.
pub fn folds(
    manifest: &Manifest,
    benchmark: BenchmarkId,
    seed: u64,
) -> Result<Vec<Fold>, BenchmarkError> {
    folds_with(manifest, benchmark, FoldParameters::seeded(seed))
}

/// [`folds`] with every parameter.
pub fn folds_with(
    manifest: &Manifest,
    benchmark: BenchmarkId,
    parameters: FoldParameters,
) -> Result<Vec<Fold>, BenchmarkError> {
    let folds = fold_layout_with(manifest, benchmark, parameters)?;
    if folds
        .iter()
        .all(|f| f.sides.iter().any(|s| s.rows.is_empty()))
    {
        return Err(BenchmarkError::Empty {
            benchmark,
            release: manifest.name.clone(),
            why: match benchmark {
                BenchmarkId::RsmLoo | BenchmarkId::RsmDbSize => {
                    "every fold needs a journey with positions and another pass of the same \
                     corridor"
                        .into()
                }
                BenchmarkId::RsmCrossDevice => {
                    "a fold needs a corridor walked with two devices, one of them at least twice"
                        .into()
                }
                BenchmarkId::RsmCrossDeviceFolds => {
                    "a fold needs a corridor walked with two devices".into()
                }
                BenchmarkId::RsmPathId => {
                    "a fold needs journeys of at least two pass numbers".into()
                }
                BenchmarkId::ShortByVolunteer => "the queries of at least three volunteers (or \
                                                  phones) are needed for three sides"
                    .into(),
                BenchmarkId::ShortGroup { .. } | BenchmarkId::ShortSubset { .. } => {
                    "a fold needs queries of the group and model views of the products".into()
                }
                BenchmarkId::ShortVfVote => {
                    "a fold needs query videos of SHORT-30 products and their model views".into()
                }
            },
        });
    }
    Ok(folds)
}

/// Every fold the protocol of `benchmark` lays out over the release, empty sides included:
/// what `release diff` compares between two releases, and what [`folds`] checks before an
/// export.
pub fn fold_layout(
    manifest: &Manifest,
    benchmark: BenchmarkId,
    seed: u64,
) -> Result<Vec<Fold>, BenchmarkError> {
    fold_layout_with(manifest, benchmark, FoldParameters::seeded(seed))
}

/// [`fold_layout`] with every parameter.
pub fn fold_layout_with(
    manifest: &Manifest,
    benchmark: BenchmarkId,
    parameters: FoldParameters,
) -> Result<Vec<Fold>, BenchmarkError> {
    if benchmark.dataset() != manifest.dataset {
        return Err(BenchmarkError::WrongDataset {
            benchmark,
            release: manifest.name.clone(),
            expected: benchmark.dataset().title(),
            found: manifest.dataset.title(),
        });
    }
    let seed = parameters.seed;
    Ok(match benchmark {
        BenchmarkId::RsmLoo => rsm_loo(manifest),
        BenchmarkId::RsmCrossDevice => rsm_cross_device(manifest),
        BenchmarkId::RsmCrossDeviceFolds => rsm_device_pairs(manifest),
        BenchmarkId::RsmDbSize => rsm_db_size(manifest, seed),
        BenchmarkId::RsmPathId => rsm_path_id(manifest),
        BenchmarkId::ShortByVolunteer => by_volunteer(manifest, seed),
        BenchmarkId::ShortGroup { products, group } => {
            short_group(manifest, group, products, |_| true)
        }
        BenchmarkId::ShortSubset { group, subset } => {
            let mut folds = short_group(manifest, group, FirstRelease::Short30, |view| {
                subset.holds(
                    view.elevation_cm,
                    view.rotation_deg,
                    parameters.ts3_elevation_cm,
                )
            });
            for fold in &mut folds {
                fold.name = format!("{group}-{}", subset.name());
            }
            folds
        }
        BenchmarkId::ShortVfVote => short_vf_vote(manifest),
    })
}

/// Frames with a position, per journey index.
fn placed_frames(manifest: &Manifest, journey: usize) -> Vec<Row> {
    let Some(rsm) = &manifest.rsm else {
        return Vec::new();
    };
    rsm.journeys[journey]
        .frames
        .iter()
        .enumerate()
        .filter(|(_, f)| f.position_m.is_some())
        .map(|(i, _)| Row::Frame(journey, i))
        .collect()
}

fn rsm_loo(manifest: &Manifest) -> Vec<Fold> {
    let Some(rsm) = &manifest.rsm else {
        return Vec::new();
    };
    let mut folds = Vec::new();
    for (j, journey) in rsm.journeys.iter().enumerate() {
        let database: Vec<Row> = rsm
            .journeys
            .iter()
            .enumerate()
            .filter(|(k, other)| *k != j && other.corridor == journey.corridor)
            .flat_map(|(k, _)| placed_frames(manifest, k))
            .collect();
        folds.push(Fold {
            name: journey.record_id.clone(),
            group: Some(journey.corridor.clone()),
            sides: vec![
                Side {
                    role: "query",
                    rows: placed_frames(manifest, j),
                },
                Side {
                    role: "database",
                    rows: database,
                },
            ],
        });
    }
    folds
}

/// The journeys of each corridor by device (in manifest order within each).
fn journeys_by_corridor_and_device(
    manifest: &Manifest,
) -> BTreeMap<&str, BTreeMap<DeviceSlug, Vec<usize>>> {
    let mut by_corridor: BTreeMap<&str, BTreeMap<DeviceSlug, Vec<usize>>> = BTreeMap::new();
    if let Some(rsm) = &manifest.rsm {
        for (j, journey) in rsm.journeys.iter().enumerate() {
            by_corridor
                .entry(journey.corridor.as_str())
                .or_default()
                .entry(DeviceSlug::of(&journey.device))
                .or_default()
                .push(j);
        }
    }
    by_corridor
}

/// The placed frames of `journeys`, in the order given.
fn rows_of(manifest: &Manifest, journeys: &[usize]) -> Vec<Row> {
    journeys
        .iter()
        .flat_map(|&j| placed_frames(manifest, j))
        .collect()
}

fn query_and_database(query: Vec<Row>, database: Vec<Row>) -> Vec<Side> {
    vec![
        Side {
            role: "query",
            rows: query,
        },
        Side {
            role: "database",
            rows: database,
        },
    ]
}

/// The source's cross-device protocol: the database from one device's passes (one held out),
/// the queries the held-out pass and every pass of the other devices.
fn rsm_cross_device(manifest: &Manifest) -> Vec<Fold> {
    let Some(rsm) = &manifest.rsm else {
        return Vec::new();
    };
    let mut folds = Vec::new();
    for (corridor, devices) in &journeys_by_corridor_and_device(manifest) {
        if devices.len() < 2 {
            continue;
        }
        let mut all: Vec<usize> = devices.values().flatten().copied().collect();
        all.sort_unstable();
        for (db_device, db_journeys) in devices {
            for &held in db_journeys {
                let database: Vec<usize> =
                    db_journeys.iter().copied().filter(|&j| j != held).collect();
                let queries: Vec<usize> = all
                    .iter()
                    .copied()
                    .filter(|j| !database.contains(j))
                    .collect();
                folds.push(Fold {
                    name: format!("{}-db-{db_device}", rsm.journeys[held].record_id),
                    group: Some((*corridor).to_owned()),
                    sides: query_and_database(
                        rows_of(manifest, &queries),
                        rows_of(manifest, &database),
                    ),
                });
            }
        }
    }
    folds
}

/// Every ordered pair of devices of a corridor.
fn rsm_device_pairs(manifest: &Manifest) -> Vec<Fold> {
    let mut folds = Vec::new();
    for (corridor, devices) in &journeys_by_corridor_and_device(manifest) {
        for (db_device, db_journeys) in devices {
            for (query_device, query_journeys) in devices {
                if db_device == query_device {
                    continue;
                }
                folds.push(Fold {
                    name: format!("{corridor}-db-{db_device}-query-{query_device}"),
                    group: Some((*corridor).to_owned()),
                    sides: query_and_database(
                        rows_of(manifest, query_journeys),
                        rows_of(manifest, db_journeys),
                    ),
                });
            }
        }
    }
    folds
}

/// The most database passes `rsm-db-size` tries.
pub const DB_SIZE_MAX_PASSES: usize = 9;

/// Database size: per corridor, its passes in a seeded order; the database of n the first n.
fn rsm_db_size(manifest: &Manifest, seed: u64) -> Vec<Fold> {
    let Some(rsm) = &manifest.rsm else {
        return Vec::new();
    };
    let mut by_corridor: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for (j, journey) in rsm.journeys.iter().enumerate() {
        by_corridor
            .entry(journey.corridor.as_str())
            .or_default()
            .push(j);
    }
    let mut folds = Vec::new();
    for (corridor, journeys) in by_corridor {
        let mut order = journeys.clone();
        order.sort_by_key(|&j| (seeded_key(seed, &rsm.journeys[j].record_id), j));
        let most = journeys
            .len()
            .saturating_sub(1)
            .clamp(1, DB_SIZE_MAX_PASSES);
        for n in 1..=most {
            let mut database: Vec<usize> = order.iter().copied().take(n).collect();
            database.sort_unstable();
            let queries: Vec<usize> = journeys
                .iter()
                .copied()
                .filter(|j| !database.contains(j))
                .collect();
            folds.push(Fold {
                name: format!("{corridor}-db{n}"),
                group: Some(corridor.to_owned()),
                sides: query_and_database(
                    rows_of(manifest, &queries),
                    rows_of(manifest, &database),
                ),
            });
        }
    }
    folds
}

/// The number of database passes of an `rsm-db-size` fold, from its name (`C3-db3`).
pub fn db_size_of_fold(name: &str) -> Option<usize> {
    name.rsplit_once("-db")
        .and_then(|(_, n)| n.parse().ok())
        .filter(|n| (1..=DB_SIZE_MAX_PASSES).contains(n))
}

/// Path identification: per pass number, that pass of every corridor against every other
/// pass of every corridor.
fn rsm_path_id(manifest: &Manifest) -> Vec<Fold> {
    let Some(rsm) = &manifest.rsm else {
        return Vec::new();
    };
    let passes: BTreeSet<u32> = rsm.journeys.iter().map(|j| j.pass).collect();
    passes
        .into_iter()
        .map(|pass| {
            let (queries, database): (Vec<usize>, Vec<usize>) =
                (0..rsm.journeys.len()).partition(|&j| rsm.journeys[j].pass == pass);
            Fold {
                name: format!("P{pass:02}"),
                group: None,
                sides: query_and_database(
                    rows_of(manifest, &queries),
                    rows_of(manifest, &database),
                ),
            }
        })
        .collect()
}

/// The query rows of a query record: the still itself, or the video's frames.
fn query_rows(manifest: &Manifest, q: usize) -> Vec<Row> {
    let query = &manifest.short.as_ref().expect("SHORT release").queries[q];
    if query.is_video() {
        (0..query.frames.len())
            .map(|f| Row::VideoFrame(q, f))
            .collect()
    } else {
        vec![Row::Still(q)]
    }
}

fn short_group(
    manifest: &Manifest,
    group: QueryGroup,
    products: FirstRelease,
    view_kept: impl Fn(&crate::manifest::ReleasedView) -> bool,
) -> Vec<Fold> {
    let Some(short) = &manifest.short else {
        return Vec::new();
    };
    let first_release: HashMap<&str, FirstRelease> = short
        .products
        .iter()
        .map(|p| (p.product_id.as_str(), p.first_release))
        .collect();
    // The test side is always the group's queries of the SHORT-30 products; the product set
    // decides only which model views are the train side.
    let in_set = |product: &str, set: FirstRelease| {
        first_release
            .get(product)
            .is_some_and(|first| set.includes(*first))
    };
    let test: Vec<Row> = short
        .queries
        .iter()
        .enumerate()
        .filter(|(_, q)| q.group == group && in_set(&q.product_id, FirstRelease::Short30))
        .flat_map(|(i, _)| query_rows(manifest, i))
        .collect();
    let train: Vec<Row> = short
        .views
        .iter()
        .enumerate()
        .filter(|(_, v)| products == FirstRelease::Short100 || in_set(&v.product_id, products))
        .filter(|(_, v)| view_kept(v))
        .map(|(i, _)| Row::View(i))
        .collect();
    vec![Fold {
        name: group.to_string(),
        group: Some(group.to_string()),
        sides: vec![
            Side {
                role: "train",
                rows: train,
            },
            Side {
                role: "test",
                rows: test,
            },
        ],
    }]
}

/// Sequential-frame voting: every frame of every query video of the SHORT-30 products against
/// their model views.
fn short_vf_vote(manifest: &Manifest) -> Vec<Fold> {
    let Some(short) = &manifest.short else {
        return Vec::new();
    };
    let short30: BTreeSet<&str> = short
        .products
        .iter()
        .filter(|p| FirstRelease::Short30.includes(p.first_release))
        .map(|p| p.product_id.as_str())
        .collect();
    let test: Vec<Row> = short
        .queries
        .iter()
        .enumerate()
        .filter(|(_, q)| q.is_video() && short30.contains(q.product_id.as_str()))
        .flat_map(|(i, _)| query_rows(manifest, i))
        .collect();
    let train: Vec<Row> = short
        .views
        .iter()
        .enumerate()
        .filter(|(_, v)| short30.contains(v.product_id.as_str()))
        .map(|(i, _)| Row::View(i))
        .collect();
    vec![Fold {
        name: "vf-vote".into(),
        group: Some("VF".into()),
        sides: vec![
            Side {
                role: "train",
                rows: train,
            },
            Side {
                role: "test",
                rows: test,
            },
        ],
    }]
}

fn seeded_key(seed: u64, text: &str) -> u64 {
    // FNV-1a of the text, then mixed with the seed: stable across platforms and versions.
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h = (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
    }
    splitmix64(h ^ splitmix64(seed))
}

fn by_volunteer(manifest: &Manifest, seed: u64) -> Vec<Fold> {
    let Some(short) = &manifest.short else {
        return Vec::new();
    };
    // Volunteers joined by a shared phone (make and model) form one group.
    let volunteers: BTreeSet<&str> = short.queries.iter().map(|q| q.volunteer.as_str()).collect();
    let index: HashMap<&str, usize> = volunteers
        .iter()
        .enumerate()
        .map(|(i, v)| (*v, i))
        .collect();
    let mut parent: Vec<usize> = (0..volunteers.len()).collect();
    fn find(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let mut phone_owner: HashMap<String, usize> = HashMap::new();
    for q in &short.queries {
        let (Some(make), Some(model)) = (&q.device_make, &q.device_model) else {
            continue;
        };
        let phone = format!(
            "{} {}",
            make.trim().to_lowercase(),
            model.trim().to_lowercase()
        );
        let v = index[q.volunteer.as_str()];
        match phone_owner.get(&phone) {
            Some(&other) => {
                let (a, b) = (find(&mut parent, v), find(&mut parent, other));
                parent[a.max(b)] = a.min(b);
            }
            None => {
                phone_owner.insert(phone, v);
            }
        }
    }
    let names: Vec<&str> = volunteers.iter().copied().collect();
    let mut groups: BTreeMap<usize, Vec<&str>> = BTreeMap::new();
    for (i, name) in names.iter().enumerate() {
        let root = find(&mut parent, i);
        groups.entry(root).or_default().push(name);
    }
    let mut rows_of: HashMap<&str, Vec<Row>> = HashMap::new();
    for (i, q) in short.queries.iter().enumerate() {
        rows_of
            .entry(q.volunteer.as_str())
            .or_default()
            .extend(query_rows(manifest, i));
    }
    let mut ordered: Vec<(u64, Vec<&str>)> = groups
        .into_values()
        .map(|members| (seeded_key(seed, members[0]), members))
        .collect();
    ordered.sort();
    let total: usize = rows_of.values().map(Vec::len).sum();
    let mut sides: Vec<Side> = BY_VOLUNTEER_SHARES
        .iter()
        .map(|(role, _)| Side {
            role,
            rows: Vec::new(),
        })
        .collect();
    for (n, (_, members)) in ordered.into_iter().enumerate() {
        // The first three groups seed test, validation and train, so that no side is empty;
        // after that the side furthest below its share takes the next group (ties: test
        // first, then validation).
        let (best, _) = if n < sides.len() {
            (sides.len() - 1 - n, 0.0)
        } else {
            BY_VOLUNTEER_SHARES
                .iter()
                .enumerate()
                .map(|(i, (_, share))| (i, share * total as f64 - sides[i].rows.len() as f64))
                .rev()
                .fold((usize::MAX, f64::NEG_INFINITY), |best, (i, deficit)| {
                    if deficit > best.1 { (i, deficit) } else { best }
                })
        };
        for member in members {
            sides[best]
                .rows
                .extend(rows_of.remove(member).unwrap_or_default());
        }
    }
    for side in &mut sides {
        side.rows.sort();
    }
    vec![Fold {
        name: format!("seed-{seed}"),
        group: None,
        sides,
    }]
}

/// The blob a row's file comes from.
pub fn row_blob(manifest: &Manifest, row: Row) -> Sha256 {
    match row {
        Row::Frame(j, f) => manifest.rsm.as_ref().expect("RSM").journeys[j].frames[f].sha256,
        Row::View(v) => manifest.short.as_ref().expect("SHORT").views[v].sha256,
        Row::Still(q) => manifest.short.as_ref().expect("SHORT").queries[q].sha256,
        Row::VideoFrame(q, f) => {
            manifest.short.as_ref().expect("SHORT").queries[q].frames[f].sha256
        }
    }
}

/// A record id for messages.
pub fn row_record_id(manifest: &Manifest, row: Row) -> String {
    match row {
        Row::Frame(j, f) => {
            let journey = &manifest.rsm.as_ref().expect("RSM").journeys[j];
            journey.frame_record_id(&journey.frames[f])
        }
        Row::View(v) => manifest.short.as_ref().expect("SHORT").views[v]
            .record_id
            .clone(),
        Row::Still(q) => manifest.short.as_ref().expect("SHORT").queries[q]
            .record_id
            .clone(),
        Row::VideoFrame(q, f) => {
            let query = &manifest.short.as_ref().expect("SHORT").queries[q];
            query.frame_record_id(&query.frames[f])
        }
    }
}

/// Refuses folds in which a file on one side is the same bytes as a file on another side, or,
/// for SHORT, the same picture by difference hash (within the release's threshold) confirmed by
/// the thumbnails. RSM frames are compared by bytes only: passes of one corridor are meant to
/// look alike, which is what the benchmark measures.
pub fn check_duplicates_across(
    manifest: &Manifest,
    benchmark: BenchmarkId,
    folds: &[Fold],
    analyses: &HashMap<Sha256, BlobAnalysis>,
) -> Result<(), BenchmarkError> {
    let threshold = manifest.short.as_ref().map(|s| s.dhash_threshold);
    let mut pairs = Vec::new();
    for fold in folds {
        let mut owner: HashMap<Sha256, (usize, Row)> = HashMap::new();
        for (s, side) in fold.sides.iter().enumerate() {
            for &row in &side.rows {
                let sha = row_blob(manifest, row);
                match owner.get(&sha) {
                    Some(&(other, first)) if other != s => pairs.push(format!(
                        "fold {}: {} ({}) and {} ({}) are the same bytes",
                        fold.name,
                        row_record_id(manifest, first),
                        fold.sides[other].role,
                        row_record_id(manifest, row),
                        side.role
                    )),
                    Some(_) => {}
                    None => {
                        owner.insert(sha, (s, row));
                    }
                }
            }
        }
        if let Some(threshold) = threshold {
            pairs.extend(perceptual_pairs(manifest, fold, analyses, threshold));
        }
    }
    if pairs.is_empty() {
        return Ok(());
    }
    Err(BenchmarkError::Duplicates {
        benchmark,
        count: pairs.len(),
        first: pairs[0].clone(),
        pairs,
    })
}

/// Pairs across sides within `threshold` bits, found through the pigeonhole principle: split
/// the 64-bit hash into threshold + 1 bands; two hashes within the threshold agree exactly on
/// at least one band, so only hashes sharing a band value are compared.
fn perceptual_pairs(
    manifest: &Manifest,
    fold: &Fold,
    analyses: &HashMap<Sha256, BlobAnalysis>,
    threshold: u32,
) -> Vec<String> {
    let bands = (threshold + 1).min(64) as usize;
    let band_of = |hash: u64, b: usize| -> (usize, u64) {
        let start = b * 64 / bands;
        let end = (b + 1) * 64 / bands;
        let width = end - start;
        let mask = if width == 64 {
            u64::MAX
        } else {
            (1u64 << width) - 1
        };
        (b, (hash >> start) & mask)
    };
    let mut entries: Vec<(usize, Row, Sha256, u64)> = Vec::new();
    for (s, side) in fold.sides.iter().enumerate() {
        for &row in &side.rows {
            let sha = row_blob(manifest, row);
            if let Some(hash) = analyses
                .get(&sha)
                .filter(|a| a.decoded)
                .and_then(|a| a.dhash)
            {
                entries.push((s, row, sha, hash));
            }
        }
    }
    let mut index: HashMap<(usize, u64), Vec<usize>> = HashMap::new();
    for (i, entry) in entries.iter().enumerate() {
        for b in 0..bands {
            index.entry(band_of(entry.3, b)).or_default().push(i);
        }
    }
    let mut found: BTreeSet<(usize, usize)> = BTreeSet::new();
    for bucket in index.values() {
        for (x, &i) in bucket.iter().enumerate() {
            for &k in &bucket[x + 1..] {
                let (a, b) = (&entries[i], &entries[k]);
                if a.0 == b.0 || a.2 == b.2 || found.contains(&(i.min(k), i.max(k))) {
                    continue;
                }
                let (Some(x), Some(y)) = (analyses.get(&a.2), analyses.get(&b.2)) else {
                    continue;
                };
                if same_picture(x, y, threshold).is_some() {
                    found.insert((i.min(k), i.max(k)));
                }
            }
        }
    }
    found
        .into_iter()
        .map(|(i, k)| {
            let (a, b) = (&entries[i], &entries[k]);
            format!(
                "fold {}: {} ({}) and {} ({}) are the same picture (difference hashes {} bits \
                 apart, threshold {threshold})",
                fold.name,
                row_record_id(manifest, a.1),
                fold.sides[a.0].role,
                row_record_id(manifest, b.1),
                fold.sides[b.0].role,
                hamming(a.3, b.3)
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use curator_schema::Condition;

    const SEEDED_V01: u64 = 7_297_307_302_103_549_212;

    fn id(name: &str) -> BenchmarkId {
        name.parse().unwrap()
    }

    #[test]
    fn seeded_keys_are_stable() {
        // A change here changes every published short-by-volunteer split.
        assert_eq!(seeded_key(0, "v01"), SEEDED_V01);
        assert_ne!(seeded_key(0, "v01"), seeded_key(1, "v01"));
        assert_ne!(seeded_key(0, "v01"), seeded_key(0, "v02"));
    }

    use crate::manifest::{
        MANIFEST_FORMAT, ReleasedProduct, ReleasedQuery, ReleasedView, ShortRelease,
        ValidationSummary,
    };
    use curator_schema::AnalysisKind;

    fn sha(n: u8) -> Sha256 {
        Sha256::of_bytes(&[n])
    }

    /// Two SHORT-30 products' first view, and three ST-SG stills of three volunteers.
    fn short_manifest() -> Manifest {
        let view = |n: u8, product: &str| ReleasedView {
            record_id: format!("{product}_e1_r00"),
            contribution_id: 1,
            product_id: product.into(),
            elevation_cm: 17,
            rotation_deg: 0,
            sha256: sha(n),
            media_type: "image/jpeg".into(),
            width: Some(99),
            height: Some(65),
            mask_sha256: None,
        };
        let query = |n: u8, volunteer: &str| ReleasedQuery {
            record_id: format!("{volunteer}/sighted/prd001/IMG_{n}.jpg"),
            contribution_id: 2,
            product_id: "prd001".into(),
            group: QueryGroup::StSg,
            volunteer: volunteer.into(),
            consent: None,
            condition: Condition::Sighted,
            device_make: None,
            device_model: Some(format!("phone of {volunteer}")),
            sha256: sha(n),
            media_type: "image/jpeg".into(),
            width: Some(640),
            height: Some(480),
            frames: Vec::new(),
        };
        Manifest {
            format: MANIFEST_FORMAT.into(),
            dataset: Dataset::Short,
            version: "1.0.0".into(),
            name: "short-1.0.0".into(),
            parent: None,
            created: "2026-12-12T00:00:00Z".into(),
            created_by: "test".into(),
            tool_version: "0".into(),
            notes: String::new(),
            license: None,
            citation: None,
            validation: ValidationSummary {
                settings: serde_json::Value::Null,
                allowed: Vec::new(),
                counts: Vec::new(),
                findings: Vec::new(),
            },
            contributions: Vec::new(),
            left_out: Vec::new(),
            withdrawn: Vec::new(),
            rsm: None,
            short: Some(ShortRelease {
                products: ["prd001", "prd002"]
                    .iter()
                    .map(|p| ReleasedProduct {
                        product_id: (*p).into(),
                        name: (*p).into(),
                        first_release: FirstRelease::Short30,
                    })
                    .collect(),
                views: vec![view(1, "prd001"), view(2, "prd002")],
                queries: vec![query(10, "v01"), query(11, "v02"), query(12, "v03")],
                dhash_threshold: 6,
            }),
            privacy: Vec::new(),
        }
    }

    fn analysis(n: u8, dhash: u64, thumbnail: u8) -> (Sha256, BlobAnalysis) {
        (
            sha(n),
            BlobAnalysis {
                sha256: sha(n),
                version: 2,
                kind: AnalysisKind::Picture,
                decoded: true,
                error: None,
                width: None,
                height: None,
                dhash: Some(dhash),
                thumbnail: Some(vec![thumbnail; 256]),
                mask: None,
            },
        )
    }

    #[test]
    fn a_query_that_is_a_views_picture_refuses_the_export() {
        let manifest = short_manifest();
        let folds = folds(&manifest, id("short30-st-sg"), 0).unwrap();
        let far = 0xffff_0000_ffff_0000u64;
        let mut analyses: HashMap<Sha256, BlobAnalysis> = [
            analysis(1, 0x0123_4567_89ab_cdef, 10),
            analysis(2, 0x0f0f_0f0f_0f0f_0f0f, 200),
            analysis(10, far, 50),
            analysis(11, far ^ 0xff00, 90),
            analysis(12, !far, 120),
        ]
        .into_iter()
        .collect();
        check_duplicates_across(&manifest, id("short30-st-sg"), &folds, &analyses).unwrap();

        // v02's still is prd001's view re-encoded: 3 bits apart, thumbnails agree.
        analyses.insert(sha(11), analysis(11, 0x0123_4567_89ab_cdef ^ 0b1011, 11).1);
        let error =
            check_duplicates_across(&manifest, id("short30-st-sg"), &folds, &analyses).unwrap_err();
        let text = error.to_string();
        assert!(
            text.contains("prd001_e1_r00 (train)") && text.contains("IMG_11.jpg (test)"),
            "{text}"
        );
        assert!(text.contains("3 bits apart"), "{text}");

        // A close hash whose thumbnail disagrees is a different picture.
        analyses.insert(sha(11), analysis(11, 0x0123_4567_89ab_cdef ^ 0b1011, 240).1);
        check_duplicates_across(&manifest, id("short30-st-sg"), &folds, &analyses).unwrap();
    }

    #[test]
    fn by_volunteer_keeps_each_volunteer_on_one_side_and_fills_all_three() {
        let manifest = short_manifest();
        for seed in 0..5 {
            let folds = folds(&manifest, id("short-by-volunteer"), seed).unwrap();
            assert_eq!(folds[0].name, format!("seed-{seed}"));
            let sizes: Vec<usize> = folds[0].sides.iter().map(|s| s.rows.len()).collect();
            assert_eq!(sizes, [1, 1, 1], "seed {seed}");
        }
        // The same bytes by two volunteers on two sides are refused.
        let mut manifest = manifest;
        manifest.short.as_mut().unwrap().queries[2].sha256 = sha(10);
        let folds = folds(&manifest, id("short-by-volunteer"), 0).unwrap();
        let error =
            check_duplicates_across(&manifest, id("short-by-volunteer"), &folds, &HashMap::new())
                .unwrap_err();
        assert!(error.to_string().contains("the same bytes"), "{error}");
    }

    #[test]
    fn every_benchmark_is_named_once() {
        let names: BTreeSet<String> = benchmarks().iter().map(Benchmark::name).collect();
        assert_eq!(names.len(), 27);
        assert!(names.contains("short30-vf-bf") && names.contains("short100-st-sg"));
    }
}
