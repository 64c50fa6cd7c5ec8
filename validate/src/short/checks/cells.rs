//! The coverage grid: sorting model views and masks into each product's 3 × 12 cells, the
//! order the views are compared in, and each product's coverage and subsets.

use std::collections::{BTreeMap, HashMap, HashSet};

use curator_schema::{AssetRole, BlobAnalysis, Elevation, Product, ProductId, Sha256};

use super::record::CheckRecord;
use super::views::{CellContext, check_cell, majority_camera};
use super::{ELEVATIONS, Findings, Grid, ROTATIONS, cell_of};
use crate::short::{CellState, ProductCoverage, ShortConfig, Subsets};

/// Where a record belongs in the checks.
#[derive(Debug, Clone, Copy)]
pub(super) enum Place {
    /// A model view of a catalogue product's cell.
    View(ProductId, (usize, usize)),
    /// A mask of a catalogue product's cell.
    Mask(ProductId, (usize, usize)),
    /// A query still or video.
    Query,
    /// A model view or mask of no catalogue product or no valid cell, reported.
    Reported,
}

/// Where `record` belongs, reporting a model view or mask of no catalogue product or no
/// valid cell.
pub(super) fn place(
    record: &CheckRecord,
    in_catalogue: impl Fn(ProductId) -> bool,
    out: &mut Findings,
) -> Place {
    match record.role {
        AssetRole::ModelView | AssetRole::ModelMask => {
            if !in_catalogue(record.product_id) {
                out.push(
                    "view-product-unknown",
                    Some(record.product_id),
                    None,
                    Some(&record.path),
                    format!("expected a catalogue product, found {}", record.product_id),
                );
                return Place::Reported;
            }
            let Some(cell) = cell_of(record) else {
                out.push(
                    "view-bad-cell",
                    Some(record.product_id),
                    None,
                    Some(&record.path),
                    format!(
                        "expected elevation 17, 47 or 68 cm and rotation 0..330° by 30°, \
                         found elevation {:?} cm and rotation {:?}°",
                        record.elevation_cm, record.rotation_deg
                    ),
                );
                return Place::Reported;
            };
            if record.role == AssetRole::ModelView {
                Place::View(record.product_id, cell)
            } else {
                Place::Mask(record.product_id, cell)
            }
        }
        AssetRole::QueryStill | AssetRole::QueryVideo => Place::Query,
    }
}

/// Sorts the model views and masks into the grids of the catalogue's products, reporting
/// those of no product or no valid cell; returns the grids and the indexes of the queries.
/// The records of a cell are in path order.
pub(super) fn sort_into_grids(
    records: &[CheckRecord],
    catalogue: &BTreeMap<ProductId, &Product>,
    out: &mut Findings,
) -> (BTreeMap<ProductId, Grid>, Vec<usize>) {
    let mut grids: BTreeMap<ProductId, Grid> =
        catalogue.keys().map(|&p| (p, Grid::default())).collect();
    let mut queries: Vec<usize> = Vec::new();
    for (i, record) in records.iter().enumerate() {
        match place(record, |p| catalogue.contains_key(&p), out) {
            Place::View(product, (e, r)) => grids.entry(product).or_default().views[e][r].push(i),
            Place::Mask(product, (e, r)) => grids.entry(product).or_default().masks[e][r].push(i),
            Place::Query => queries.push(i),
            Place::Reported => {}
        }
    }
    for grid in grids.values_mut() {
        for cell in grid.views.iter_mut().chain(grid.masks.iter_mut()).flatten() {
            cell.sort_by(|&a, &b| records[a].path.cmp(&records[b].path));
        }
    }
    (grids, queries)
}

/// The model views in a fixed order (product, elevation, rotation, path), each with a key
/// naming its cell. Of two copies the later one is reported, naming the earlier, so one
/// problem gives one finding.
pub(super) fn view_order(grids: &BTreeMap<ProductId, Grid>) -> Vec<(usize, u32)> {
    let mut views: Vec<(usize, u32)> = Vec::new();
    for (product, grid) in grids {
        for (e, row) in grid.views.iter().enumerate() {
            for (r, cell) in row.iter().enumerate() {
                let key = u32::from(product.number()) * 36 + (e * ROTATIONS + r) as u32;
                views.extend(cell.iter().map(|&i| (i, key)));
            }
        }
    }
    views
}

/// Checks every cell of every product and works out each product's coverage and subsets.
pub(super) fn coverage(
    records: &[CheckRecord],
    analyses: &HashMap<Sha256, BlobAnalysis>,
    config: &ShortConfig,
    catalogue: &BTreeMap<ProductId, &Product>,
    grids: &BTreeMap<ProductId, Grid>,
    duplicated: &HashSet<usize>,
    out: &mut Findings,
) -> Vec<ProductCoverage> {
    grids
        .iter()
        .map(|(product, grid)| {
            let checked = ProductCheck {
                records,
                analyses,
                config,
                duplicated,
            };
            checked.product(catalogue[product], grid, out)
        })
        .collect()
}

/// What the check of one product's grid reads besides the grid.
pub(super) struct ProductCheck<'a> {
    pub(super) records: &'a [CheckRecord],
    pub(super) analyses: &'a HashMap<Sha256, BlobAnalysis>,
    pub(super) config: &'a ShortConfig,
    /// The views reported as duplicates of other cells' views.
    pub(super) duplicated: &'a HashSet<usize>,
}

impl ProductCheck<'_> {
    /// Checks every cell of one product and works out its coverage and subsets.
    pub(super) fn product(
        &self,
        product: &Product,
        grid: &Grid,
        out: &mut Findings,
    ) -> ProductCoverage {
        let (records, analyses, config) = (self.records, self.analyses, self.config);
        let majority = majority_camera(records, grid);
        let mut cells = [[CellState::Missing; ROTATIONS]; ELEVATIONS];
        for (e, row) in cells.iter_mut().enumerate() {
            for (r, state) in row.iter_mut().enumerate() {
                *state = check_cell(
                    records,
                    analyses,
                    config,
                    CellContext {
                        product: product.product_id,
                        cell: (e, r),
                        views: &grid.views[e][r],
                        masks: &grid.masks[e][r],
                        majority: majority.as_ref(),
                        duplicated: self.duplicated,
                    },
                    out,
                );
            }
        }
        let sound = |e: usize, r: usize| cells[e][r] == CellState::Sound;
        let ts1 = (0..ELEVATIONS).all(|e| (0..ROTATIONS).all(|r| sound(e, r)));
        let ts2 = (0..ELEVATIONS).all(|e| (0..ROTATIONS).step_by(2).all(|r| sound(e, r)));
        let ts3_elevations_cm = (0..ELEVATIONS)
            .filter(|&e| (0..ROTATIONS).all(|r| sound(e, r)))
            .map(|e| Elevation::HEIGHTS_CM[e])
            .collect();
        ProductCoverage {
            product_id: product.product_id.to_string(),
            first_release: product.first_release.as_str().to_owned(),
            cells,
            covered: ts1,
            subsets: Subsets {
                ts1,
                ts2,
                ts3_elevations_cm,
            },
        }
    }
}
