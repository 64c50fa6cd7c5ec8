//! SHORT validation (SPEC §2): the 36-view coverage grid of every product, the soundness of
//! views and masks, exact and perceptual duplicates, and the query checks; and the coverage
//! picture. Pixel-level facts come from [`analyse`], cached per blob in the store, so that a
//! run only decodes what is new.

pub mod analyse;
mod box_average;
pub mod checks;
pub mod codes;
mod mask_rows;
pub mod picture;
mod scaled_jpeg;

use serde::{Deserialize, Serialize};

use curator_schema::{AssetRecord, DATABASE_FILE, Product, Sha256, Store, StoreError};

/// Everything validation looks at, read from the store.
#[derive(Debug, Clone, Default)]
pub struct ShortInventory {
    /// The product catalogue.
    pub products: Vec<Product>,
    /// Every SHORT record: model views, masks, query stills and videos.
    pub records: Vec<AssetRecord>,
}

/// Settings a maintainer may change. A store keeps its own (`curator settings`, under
/// [`SETTING`]); what it does not set is the default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ShortConfig {
    /// Accepted pixel sizes of a model view (width, height): the full size and the rendition.
    pub view_sizes: Vec<(u32, u32)>,
    /// Accepted grey levels of a mask.
    pub mask_levels: Vec<u8>,
    /// Stills requested per volunteer, product and session.
    pub min_stills: usize,
    /// Largest Hamming distance between difference hashes that counts as the same picture.
    pub dhash_threshold: u32,
    /// The published range of query resolutions: smallest and largest (width, height), either
    /// orientation.
    pub query_min: (u32, u32),
    pub query_max: (u32, u32),
}

impl Default for ShortConfig {
    fn default() -> Self {
        Self {
            view_sizes: vec![(4928, 3264), (986, 653)],
            mask_levels: vec![0, 255],
            min_stills: 5,
            dhash_threshold: 6,
            query_min: (320, 240),
            query_max: (3264, 2448),
        }
    }
}

/// The name the SHORT checks' settings are kept under in a store.
pub const SETTING: &str = "short_checks";

impl ShortConfig {
    /// The settings `store` keeps, or the defaults when it keeps none. A kept value that no
    /// longer reads (edited by hand, or from a newer curator) is an error naming the setting,
    /// not silently the defaults.
    pub async fn of_store(store: &Store) -> Result<Self, StoreError> {
        let Some(kept) = store.setting(SETTING).await? else {
            return Ok(Self::default());
        };
        let unreadable = |what: String| StoreError::Inconsistent {
            path: store.root().join(DATABASE_FILE),
            what: format!(
                "the setting {SETTING:?} ({}): {what}; `curator settings reset` goes back to \
                 the defaults",
                kept.value_json
            ),
        };
        let config: Self =
            serde_json::from_str(&kept.value_json).map_err(|e| unreadable(e.to_string()))?;
        config.sound().map_err(unreadable)?;
        Ok(config)
    }

    /// Keeps these settings in `store`, for every command and the service that open it.
    pub async fn save_to(&self, store: &Store) -> Result<(), StoreError> {
        let json = serde_json::to_string(self).expect("the settings serialise");
        store.set_setting(SETTING, &json).await
    }

    /// Whether these settings can be checked with: at least one view size and one mask level,
    /// no zero sizes, and a query range whose smallest size is not above its largest.
    pub fn sound(&self) -> Result<(), String> {
        if self.view_sizes.is_empty() {
            return Err("no accepted view size".into());
        }
        if let Some((w, h)) = self.view_sizes.iter().find(|(w, h)| *w == 0 || *h == 0) {
            return Err(format!("the view size {w}x{h} has a zero side"));
        }
        if self.mask_levels.is_empty() {
            return Err("no accepted mask grey level".into());
        }
        if self.dhash_threshold > 64 {
            return Err(format!(
                "a difference-hash threshold of {} is more than the hash's 64 bits",
                self.dhash_threshold
            ));
        }
        let (min, max) = (self.query_min, self.query_max);
        if min.0 > max.0 || min.1 > max.1 {
            return Err(format!(
                "the smallest query size {}x{} is above the largest {}x{}",
                min.0, min.1, max.0, max.1
            ));
        }
        Ok(())
    }
}

/// How much a finding matters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    /// Blocks a release.
    Error,
    /// Listed for review.
    Warning,
}

impl Severity {
    /// The word reports use: `error` or `warning`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Error => "error",
            Self::Warning => "warning",
        }
    }
}

/// One thing validation found, with a stable kebab-case code (see [`codes::FINDING_CODES`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Finding {
    pub code: &'static str,
    pub severity: Severity,
    pub product_id: Option<String>,
    pub elevation_cm: Option<u16>,
    pub rotation_deg: Option<u16>,
    /// The record's path as ingested, when the finding is about one file.
    pub path: Option<String>,
    /// The volunteer, when the finding is about one volunteer's queries as a whole (too few
    /// stills in a session).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub volunteer: Option<String>,
    pub message: String,
}

/// The state of one cell of a product's 3 × 12 grid, as the picture colours it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CellState {
    /// Exactly one view, sound, with a sound mask.
    Sound,
    Missing,
    /// Two or more files claim the cell.
    Duplicate,
    /// The view is sound but its mask is missing or bad.
    BadMask,
    /// The view's pixel size is not an accepted one.
    WrongSize,
    /// Another problem with the view (unreadable, other camera, a duplicate of another cell's
    /// picture, ...).
    Unsound,
}

impl CellState {
    /// Every state, in the order legends list them.
    pub const ALL: [CellState; 6] = [
        CellState::Sound,
        CellState::Missing,
        CellState::Duplicate,
        CellState::BadMask,
        CellState::WrongSize,
        CellState::Unsound,
    ];
}

/// The published training subsets a product can supply.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Subsets {
    /// TS1: all 36 views.
    pub ts1: bool,
    /// TS2: the 18 views every 60° at all three elevations.
    pub ts2: bool,
    /// TS3: the 12 rotations at one elevation; the elevations (cm) that have them all.
    pub ts3_elevations_cm: Vec<u16>,
}

/// One product's grid.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProductCoverage {
    pub product_id: String,
    pub first_release: String,
    /// `cells[e][r]`: elevation index 0..3 (17, 47, 68 cm), rotation index 0..12 (× 30°).
    pub cells: [[CellState; 12]; 3],
    /// All 36 cells sound.
    pub covered: bool,
    pub subsets: Subsets,
}

/// The outcome of `validate short`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShortReport {
    /// Products in the catalogue.
    pub products: usize,
    /// Products whose 36 cells are all sound.
    pub covered: usize,
    pub findings: Vec<Finding>,
    pub coverage: Vec<ProductCoverage>,
    /// The settings the checks ran with (the perceptual threshold among them).
    pub config: ShortConfig,
}

/// Reads every SHORT record and the catalogue.
pub async fn inventory(store: &Store) -> Result<ShortInventory, StoreError> {
    let mut products: Vec<_> = store.products().await?.into_values().collect();
    products.sort_by_key(|p| p.product_id);
    let records = store.assets_where(|_| true).await?;
    Ok(ShortInventory { products, records })
}

/// Analyses the blobs without a current analysis (on `jobs` threads); a blob that cannot be
/// read is logged (the checks report the record).
pub async fn analyse_new(store: &Store, jobs: usize) -> Result<(), StoreError> {
    log_run(&analyse::analyse_pending(store, jobs).await?);
    Ok(())
}

/// As [`analyse_new`], among the blobs `shas` only (those of records just added), so that
/// the store is read only about them.
pub async fn analyse_new_among(
    store: &Store,
    shas: &[Sha256],
    jobs: usize,
) -> Result<(), StoreError> {
    let pending = store
        .blobs_to_analyse_among(analyse::ANALYSIS_VERSION, shas)
        .await?;
    log_run(&analyse::analyse_blobs(store, pending, jobs).await?);
    Ok(())
}

fn log_run(run: &analyse::AnalysisRun) {
    for (sha, reason) in &run.failed_to_read {
        tracing::warn!(%sha, reason, "a stored blob could not be read");
    }
    tracing::debug!(analysed = run.analysed, "pixel analysis");
}

/// Analyses the blobs without a current analysis (on `jobs` threads), then checks everything:
/// what `curator validate short` and the service's coverage page show.
pub async fn run(
    store: &Store,
    config: &ShortConfig,
    jobs: usize,
) -> Result<ShortReport, StoreError> {
    analyse_new(store, jobs).await?;
    let inventory = inventory(store).await?;
    let analyses = store.analyses().await?;
    Ok(checks::check_short(&inventory, &analyses, config))
}
