//! The SHORT checks kept up to date as records are added, for a service that answers each
//! submission with what the checks say about it. [`ShortState`] holds the records, their
//! analyses and every finding sorted by what it depends on: one record alone (where a record
//! belongs, a query's own checks), one view or query still against the views before it (the
//! duplicate checks), one product's grid, or one volunteer's stills of a product in a session.
//! Adding records re-checks only the units they touch; indexes of the views by content hash
//! and by difference hash find the views and queries a new view can be a duplicate of, so a
//! new picture is compared with its few near neighbours, never with every stored one.
//!
//! The result equals [`super::check_short`] over the same records (the tests compare the two
//! after every step of random sequences of additions), which stays the reference and what
//! `validate short` runs.

use std::collections::{BTreeMap, BTreeSet, HashMap, HashSet};

use curator_schema::{AssetRecord, AssetRole, BlobAnalysis, Product, ProductId, Sha256};

use super::cells::{Place, ProductCheck, place};
use super::duplicates::{exact_query, exact_view, perceptual_query, perceptual_view};
use super::queries::{StillsKey, check_query, check_stills};
use super::record::{CheckRecord, Texts};
use super::{Findings, Grid, ROTATIONS, sort_findings};
use crate::short::analyse::same_picture;
use crate::short::{Finding, ProductCoverage, ShortConfig, ShortInventory, ShortReport};

/// Difference hashes indexed for "within `threshold` bits" look-ups (multi-index hashing):
/// the 64 bits are cut into `threshold + 1` parts, and two hashes at most `threshold` bits
/// apart agree on at least one part (pigeonhole), so the records sharing a part with a hash
/// are all its candidates. A threshold of 64 bits or more makes every record a candidate.
#[derive(Debug, Clone)]
struct NearIndex {
    /// (shift, mask) of each part.
    parts: Vec<(u32, u64)>,
    /// Per part: part value → records.
    tables: Vec<HashMap<u64, Vec<usize>>>,
    /// Every record, when the parts cannot narrow the search.
    all: Vec<usize>,
}

impl NearIndex {
    fn new(threshold: u32) -> Self {
        let count = threshold.saturating_add(1);
        let parts = if count > 64 {
            Vec::new()
        } else {
            // Spread 64 bits over `count` parts, the first ones a bit wider.
            let (base, wider) = (64 / count, 64 % count);
            let mut shift = 0;
            (0..count)
                .map(|k| {
                    let width = base + u32::from(k < wider);
                    let mask = if width == 64 {
                        u64::MAX
                    } else {
                        (1u64 << width) - 1
                    };
                    let part = (shift, mask);
                    shift += width;
                    part
                })
                .collect()
        };
        Self {
            tables: vec![HashMap::new(); parts.len()],
            parts,
            all: Vec::new(),
        }
    }

    fn insert(&mut self, hash: u64, record: usize) {
        if self.parts.is_empty() {
            self.all.push(record);
        }
        for (table, &(shift, mask)) in self.tables.iter_mut().zip(&self.parts) {
            table
                .entry((hash >> shift) & mask)
                .or_default()
                .push(record);
        }
    }

    /// Every record whose hash may be within the threshold of `hash` (a superset, each once).
    fn near(&self, hash: u64) -> Vec<usize> {
        let mut found: Vec<usize> = self.all.clone();
        for (table, &(shift, mask)) in self.tables.iter().zip(&self.parts) {
            if let Some(records) = table.get(&((hash >> shift) & mask)) {
                found.extend(records);
            }
        }
        found.sort_unstable();
        found.dedup();
        found
    }
}

/// Records by a key: the newest record with each key, and per record the one before it
/// with the same key, so that a key with one record costs one map entry and no list.
#[derive(Debug, Clone)]
struct Chains<K> {
    heads: HashMap<K, usize>,
    /// Per record: the previous record with its key, or `usize::MAX`.
    previous: Vec<usize>,
}

impl<K: std::hash::Hash + Eq> Chains<K> {
    fn new() -> Self {
        Self {
            heads: HashMap::new(),
            previous: Vec::new(),
        }
    }

    /// Adds `record`, the next one (records are added in index order).
    fn push(&mut self, key: K, record: usize) {
        debug_assert_eq!(record, self.previous.len());
        let previous = self.heads.insert(key, record).unwrap_or(usize::MAX);
        self.previous.push(previous);
    }

    /// The records with `key`, newest first.
    fn get(&self, key: &K) -> impl Iterator<Item = usize> + '_ {
        let mut next = self.heads.get(key).copied().unwrap_or(usize::MAX);
        std::iter::from_fn(move || {
            let record = (next != usize::MAX).then_some(next)?;
            next = self.previous[record];
            Some(record)
        })
    }
}

/// The key records are found by path with: a hash of it (the look-up then compares paths),
/// so that the state holds each path once.
fn path_key(path: &str) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut hasher = std::hash::DefaultHasher::new();
    path.hash(&mut hasher);
    hasher.finish()
}

/// The difference hash of an analysis the duplicate checks compare: decoded, with a hash.
fn hash_of(analysis: Option<&BlobAnalysis>) -> Option<u64> {
    analysis.filter(|a| a.decoded).and_then(|a| a.dhash)
}

/// The SHORT checks over a growing set of records, updated by [`ShortState::add`].
#[derive(Debug, Clone)]
pub struct ShortState {
    config: ShortConfig,
    products: BTreeMap<ProductId, Product>,
    /// In the order they were added (the store's id order), as `check_short` reads them.
    records: Vec<CheckRecord>,
    /// The texts the records share.
    texts: Texts,
    /// The model views and masks as stored, for the pages that show them.
    models: Vec<AssetRecord>,
    analyses: HashMap<Sha256, BlobAnalysis>,
    /// Where each record belongs.
    places: Vec<Place>,
    grids: BTreeMap<ProductId, Grid>,
    by_path: Chains<u64>,
    by_sha: Chains<Sha256>,
    /// Model views (in a grid) and query stills by difference hash.
    view_hashes: NearIndex,
    query_hashes: NearIndex,
    /// Findings about one record alone, where there are any: where it belongs, a query's
    /// own checks.
    own: HashMap<usize, Vec<Finding>>,
    /// Per record: whether it was checked as a query (and counted in its stills group).
    counted: Vec<bool>,
    /// A view's or query still's duplicate finding.
    duplicate: HashMap<usize, Finding>,
    /// The views with a duplicate finding, whose cells are then unsound.
    duplicated: HashSet<usize>,
    /// Each catalogue product's grid findings and coverage.
    checked: BTreeMap<ProductId, (Vec<Finding>, ProductCoverage)>,
    /// Stills per volunteer, product and session, and the finding when too few.
    stills: BTreeMap<StillsKey, (usize, Vec<Finding>)>,
    /// Query videos whose frames were not extracted yet, by asset id: the records a later
    /// ingest may still change.
    unsettled: BTreeMap<i64, usize>,
    /// Bumped by every change, so that a view built from the state knows when it is stale.
    revision: u64,
}

impl ShortState {
    /// The checks of a store with this catalogue and no records yet.
    pub fn new(products: &[Product], config: &ShortConfig) -> Self {
        let mut state = Self {
            config: config.clone(),
            products: products.iter().map(|p| (p.product_id, p.clone())).collect(),
            records: Vec::new(),
            texts: Texts::default(),
            models: Vec::new(),
            analyses: HashMap::new(),
            places: Vec::new(),
            grids: products
                .iter()
                .map(|p| (p.product_id, Grid::default()))
                .collect(),
            by_path: Chains::new(),
            by_sha: Chains::new(),
            view_hashes: NearIndex::new(config.dhash_threshold),
            query_hashes: NearIndex::new(config.dhash_threshold),
            own: HashMap::new(),
            counted: Vec::new(),
            duplicate: HashMap::new(),
            duplicated: HashSet::new(),
            checked: BTreeMap::new(),
            stills: BTreeMap::new(),
            unsettled: BTreeMap::new(),
            revision: 0,
        };
        let all: BTreeSet<ProductId> = state.products.keys().copied().collect();
        state.check_products(&all);
        state
    }

    /// The checks of everything in `inventory`.
    pub fn build(
        inventory: &ShortInventory,
        analyses: &HashMap<Sha256, BlobAnalysis>,
        config: &ShortConfig,
    ) -> Self {
        let mut state = Self::new(&inventory.products, config);
        let wanted: HashMap<Sha256, BlobAnalysis> = inventory
            .records
            .iter()
            .filter_map(|r| analyses.get(&r.sha256).map(|a| (r.sha256, a.clone())))
            .collect();
        state.add(inventory.records.clone(), Vec::new(), wanted);
        state
    }

    /// Whether the state was built for this catalogue (a changed catalogue moves records
    /// between grids and findings, so it calls for a new state).
    pub fn has_catalogue(&self, products: &[Product]) -> bool {
        products.len() == self.products.len()
            && products
                .iter()
                .all(|p| self.products.get(&p.product_id) == Some(p))
    }

    /// The largest asset id among the records: a store's new records have larger ones.
    pub fn last_asset_id(&self) -> i64 {
        self.records.iter().map(|r| r.asset_id).max().unwrap_or(0)
    }

    /// The asset ids of records a later ingest may change (query videos whose frames are
    /// pending), to be read again with the new records.
    pub fn unsettled(&self) -> Vec<i64> {
        self.unsettled.keys().copied().collect()
    }

    /// Whether the analysis of `sha` is known.
    pub fn has_analysis(&self, sha: &Sha256) -> bool {
        self.analyses.contains_key(sha)
    }

    /// Counts the changes, so that views built from the state can tell they are stale.
    pub fn revision(&self) -> u64 {
        self.revision
    }

    /// Adds records (after every record already added, in the store's id order), replaces
    /// `changed` ones (matched by asset id among the unsettled), learns `analyses`, and
    /// re-checks what they touch.
    pub fn add(
        &mut self,
        records: Vec<AssetRecord>,
        changed: Vec<AssetRecord>,
        analyses: HashMap<Sha256, BlobAnalysis>,
    ) {
        self.revision += 1;
        let mut views: BTreeSet<usize> = BTreeSet::new();
        let mut queries: BTreeSet<usize> = BTreeSet::new();
        let mut products: BTreeSet<ProductId> = BTreeSet::new();

        // New analyses first, so that new records are indexed with them.
        let mut learnt: Vec<Sha256> = Vec::new();
        for (sha, analysis) in analyses {
            if self.analyses.get(&sha) != Some(&analysis) {
                self.analyses.insert(sha, analysis);
                learnt.push(sha);
            }
        }
        for sha in &learnt {
            let with: Vec<usize> = self.by_sha.get(sha).collect();
            for i in with {
                self.index_hash(i);
                self.touch(i, &mut views, &mut queries, &mut products);
            }
        }
        for record in records {
            let i = self.insert(record);
            self.index_hash(i);
            self.touch(i, &mut views, &mut queries, &mut products);
        }
        for record in changed {
            if let Some(&i) = self.unsettled.get(&record.asset_id) {
                if record.frames_state.as_deref() == Some("extracted") {
                    self.unsettled.remove(&record.asset_id);
                }
                self.records[i] = CheckRecord::new(record, &mut self.texts);
                queries.insert(i);
            }
        }

        // A changed view can be (or stop being) a duplicate, and so can the later views and
        // the query stills with its bytes or a near difference hash.
        let mut affected = views.clone();
        for &v in &views {
            let sha = self.records[v].sha256;
            for i in self.by_sha.get(&sha) {
                match self.places[i] {
                    Place::View(..) => affected.insert(i),
                    Place::Query => queries.insert(i),
                    _ => false,
                };
            }
            if let Some(hash) = hash_of(self.analyses.get(&sha)) {
                affected.extend(self.view_hashes.near(hash));
                queries.extend(self.query_hashes.near(hash));
            }
        }
        for v in affected {
            let was = self.duplicated.contains(&v);
            self.check_view_duplicate(v);
            if (was != self.duplicated.contains(&v) || views.contains(&v))
                && let Place::View(product, _) = self.places[v]
            {
                products.insert(product);
            }
        }
        let catalogue: BTreeMap<ProductId, &Product> =
            self.products.iter().map(|(&id, p)| (id, p)).collect();
        let mut groups: BTreeSet<StillsKey> = BTreeSet::new();
        for &q in &queries {
            let query = &self.records[q];
            let mut out = Findings(Vec::new());
            let key = check_query(
                query,
                self.analyses.get(&query.sha256),
                &self.config,
                &catalogue,
                &mut out,
            );
            // A query is counted once, when it is added (its key never changes).
            if let (Some(key), false) = (key, self.counted[q]) {
                self.stills.entry(key.clone()).or_default().0 += 1;
                groups.insert(key);
            }
            self.counted[q] = true;
            if out.0.is_empty() {
                self.own.remove(&q);
            } else {
                self.own.insert(q, out.0);
            }
        }
        for q in queries {
            self.check_query_duplicate(q);
        }
        for key in groups {
            let (count, findings) = self.stills.get_mut(&key).expect("counted above");
            let mut out = Findings(Vec::new());
            check_stills(&key, *count, &self.config, &mut out);
            *findings = out.0;
        }
        self.check_products(&products);
    }

    /// Adds one record to the indexes and its cell; returns its index.
    fn insert(&mut self, record: AssetRecord) -> usize {
        let i = self.records.len();
        if matches!(record.role, AssetRole::ModelView | AssetRole::ModelMask) {
            self.models.push(record.clone());
        }
        let record = CheckRecord::new(record, &mut self.texts);
        let mut out = Findings(Vec::new());
        let slot = place(&record, |p| self.products.contains_key(&p), &mut out);
        if !out.0.is_empty() {
            self.own.insert(i, out.0);
        }
        self.by_path.push(path_key(&record.path), i);
        self.by_sha.push(record.sha256, i);
        self.counted.push(false);
        if record.role == AssetRole::QueryVideo
            && record.frames_state.as_deref() != Some("extracted")
        {
            self.unsettled.insert(record.asset_id, i);
        }
        self.records.push(record);
        if let Place::View(product, (e, r)) | Place::Mask(product, (e, r)) = slot {
            let grid = self.grids.entry(product).or_default();
            let cell = if matches!(slot, Place::View(..)) {
                &mut grid.views[e][r]
            } else {
                &mut grid.masks[e][r]
            };
            // Path order, and id order among equal paths, as a stable sort would leave them.
            let records = &self.records;
            let at = cell.partition_point(|&x| records[x].path <= records[i].path);
            cell.insert(at, i);
        }
        self.places.push(slot);
        i
    }

    /// Puts a view or query still with a hash into its index.
    fn index_hash(&mut self, i: usize) {
        let record = &self.records[i];
        let Some(hash) = hash_of(self.analyses.get(&record.sha256)) else {
            return;
        };
        match self.places[i] {
            Place::View(..) => self.view_hashes.insert(hash, i),
            Place::Query if record.role == AssetRole::QueryStill => {
                self.query_hashes.insert(hash, i);
            }
            _ => {}
        }
    }

    /// Notes what a new or newly analysed record asks to re-check.
    fn touch(
        &self,
        i: usize,
        views: &mut BTreeSet<usize>,
        queries: &mut BTreeSet<usize>,
        products: &mut BTreeSet<ProductId>,
    ) {
        match self.places[i] {
            Place::View(..) => {
                views.insert(i);
            }
            Place::Mask(product, _) => {
                products.insert(product);
            }
            Place::Query => {
                queries.insert(i);
            }
            Place::Reported => {}
        }
    }

    /// Where a view comes in the order the duplicate checks walk: product, cell, path, id.
    fn order(&self, i: usize) -> (ProductId, usize, &str, usize) {
        match self.places[i] {
            Place::View(product, (e, r)) => (product, e * ROTATIONS + r, &*self.records[i].path, i),
            _ => unreachable!("only views are ordered"),
        }
    }

    fn cell(&self, i: usize) -> Option<(ProductId, (usize, usize))> {
        match self.places[i] {
            Place::View(product, cell) => Some((product, cell)),
            _ => None,
        }
    }

    /// The first view, in the checks' order, with the bytes of `sha`.
    fn first_view_with(&self, sha: &Sha256) -> Option<usize> {
        self.by_sha
            .get(sha)
            .filter(|&i| matches!(self.places[i], Place::View(..)))
            .min_by(|&a, &b| self.order(a).cmp(&self.order(b)))
    }

    /// The first view, in the checks' order, that is the same picture as `analysis` and that
    /// `keep` accepts, with the distance.
    fn first_view_like(
        &self,
        analysis: Option<&BlobAnalysis>,
        keep: impl Fn(usize) -> bool,
    ) -> Option<(u32, usize)> {
        let analysis = analysis?;
        let hash = hash_of(Some(analysis))?;
        self.view_hashes
            .near(hash)
            .into_iter()
            .filter(|&i| keep(i))
            .filter_map(|i| {
                let other = self.analyses.get(&self.records[i].sha256)?;
                same_picture(other, analysis, self.config.dhash_threshold).map(|d| (d, i))
            })
            .min_by(|a, b| self.order(a.1).cmp(&self.order(b.1)))
    }

    /// A view's duplicate finding: the same bytes as the first view with them, if that one
    /// is of another cell; else the same picture as an earlier view of another cell.
    fn check_view_duplicate(&mut self, j: usize) {
        self.duplicate.remove(&j);
        self.duplicated.remove(&j);
        let sha = self.records[j].sha256;
        let mut out = Findings(Vec::new());
        match self.first_view_with(&sha) {
            Some(first) if first != j && self.cell(first) != self.cell(j) => {
                exact_view(&self.records, j, first, &mut out);
            }
            _ => {
                let order = self.order(j);
                let found = self.first_view_like(self.analyses.get(&sha), |i| {
                    self.order(i) < order
                        && self.cell(i) != self.cell(j)
                        && self.records[i].sha256 != sha
                });
                if let Some(found) = found {
                    perceptual_view(&self.records, &self.config, j, found, &mut out);
                }
            }
        }
        if let Some(finding) = out.0.pop() {
            self.duplicate.insert(j, finding);
            self.duplicated.insert(j);
        }
    }

    /// A query still's duplicate finding: the same bytes or picture as a model view.
    fn check_query_duplicate(&mut self, q: usize) {
        self.duplicate.remove(&q);
        if self.records[q].role != AssetRole::QueryStill {
            return;
        }
        let sha = self.records[q].sha256;
        let mut out = Findings(Vec::new());
        if let Some(view) = self.first_view_with(&sha) {
            exact_query(&self.records, q, view, &mut out);
        } else if let Some(found) = self.first_view_like(self.analyses.get(&sha), |_| true) {
            perceptual_query(&self.records, &self.config, q, found, &mut out);
        }
        if let Some(finding) = out.0.pop() {
            self.duplicate.insert(q, finding);
        }
    }

    /// Checks the grids of `products` again.
    fn check_products(&mut self, products: &BTreeSet<ProductId>) {
        let check = ProductCheck {
            records: &self.records,
            analyses: &self.analyses,
            config: &self.config,
            duplicated: &self.duplicated,
        };
        for id in products {
            let (Some(product), Some(grid)) = (self.products.get(id), self.grids.get(id)) else {
                continue;
            };
            let mut out = Findings(Vec::new());
            let coverage = check.product(product, grid, &mut out);
            self.checked.insert(*id, (out.0, coverage));
        }
    }

    /// The report `check_short` gives for the same records.
    pub fn report(&self) -> ShortReport {
        let mut findings: Vec<Finding> = self
            .own
            .values()
            .flatten()
            .chain(self.duplicate.values())
            .chain(self.checked.values().flat_map(|(f, _)| f))
            .chain(self.stills.values().flat_map(|(_, f)| f))
            .cloned()
            .collect();
        sort_findings(&mut findings);
        let coverage: Vec<ProductCoverage> =
            self.checked.values().map(|(_, c)| c.clone()).collect();
        ShortReport {
            products: self.products.len(),
            covered: coverage.iter().filter(|c| c.covered).count(),
            findings,
            coverage,
            config: self.config.clone(),
        }
    }

    /// In report order, every finding that names one of `paths` or is about one of
    /// `products` (ids as text), and possibly others: what a submission's answer is picked
    /// from without building the whole report.
    pub fn findings_about<'a>(
        &self,
        paths: impl IntoIterator<Item = &'a str>,
        products: &BTreeSet<String>,
    ) -> Vec<Finding> {
        let mut records: BTreeSet<usize> = BTreeSet::new();
        let mut grids: BTreeSet<ProductId> = BTreeSet::new();
        for path in paths {
            let named = self.by_path.get(&path_key(path));
            for i in named.filter(|&i| &*self.records[i].path == path) {
                records.insert(i);
                if let Place::View(product, _) | Place::Mask(product, _) = self.places[i] {
                    grids.insert(product);
                }
            }
        }
        let named = |id: &ProductId| products.contains(&id.to_string());
        grids.extend(self.checked.keys().filter(|id| named(id)));
        let mut findings: Vec<Finding> = records
            .iter()
            .flat_map(|i| {
                self.own
                    .get(i)
                    .into_iter()
                    .flatten()
                    .chain(self.duplicate.get(i))
            })
            .chain(grids.iter().flat_map(|id| {
                self.checked
                    .get(id)
                    .into_iter()
                    .flat_map(|(findings, _)| findings)
            }))
            .chain(
                self.stills
                    .iter()
                    .filter(|((_, product, _), _)| named(product))
                    .flat_map(|(_, (_, findings))| findings),
            )
            .cloned()
            .collect();
        sort_findings(&mut findings);
        findings
    }

    /// The catalogue and its model views and masks as stored (the queries are left out:
    /// the state keeps only what the checks read of them).
    pub fn models(&self) -> ShortInventory {
        ShortInventory {
            products: self.products.values().cloned().collect(),
            records: self.models.clone(),
        }
    }
}

#[cfg(test)]
mod tests;
