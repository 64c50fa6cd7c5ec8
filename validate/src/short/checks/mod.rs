//! The SHORT checks (SPEC §2): every catalogue product's 3 × 12 grid of model views and masks,
//! exact and perceptual duplicates, and the query checks. Pure over what the store holds and
//! the cached pixel analyses, so a run costs only hashing comparisons, never decoding.
//!
//! This module holds the entry point and what the checks share; each group of checks has its
//! own module.

mod cells;
mod duplicates;
mod incremental;
mod queries;
mod record;
mod views;

use std::collections::{BTreeMap, HashMap};

use curator_schema::{BlobAnalysis, Elevation, Product, ProductId, Sha256};

use super::codes::severity;
use super::{Finding, ShortConfig, ShortInventory, ShortReport};

pub use super::analyse::THUMBNAIL_MAX_DIFFERENCE;
pub use incremental::ShortState;
pub use record::{CheckMetadata, CheckRecord, Texts};

const ROTATIONS: usize = 12;
const ELEVATIONS: usize = 3;

/// Record indexes per cell, `[elevation][rotation]`.
type Cells = [[Vec<usize>; ROTATIONS]; ELEVATIONS];

#[derive(Debug, Clone, Default)]
struct Grid {
    views: Cells,
    masks: Cells,
}

/// Collects findings, filling the severity from the code table.
struct Findings(Vec<Finding>);

impl Findings {
    fn push(
        &mut self,
        code: &'static str,
        product: Option<ProductId>,
        cell: Option<(usize, usize)>,
        path: Option<&str>,
        message: String,
    ) {
        self.0.push(Finding {
            code,
            severity: severity(code),
            product_id: product.map(|p| p.to_string()),
            elevation_cm: cell.map(|(e, _)| Elevation::HEIGHTS_CM[e]),
            rotation_deg: cell.map(|(_, r)| rotation_deg(r)),
            path: path.map(str::to_owned),
            volunteer: None,
            message,
        });
    }

    /// Says that the finding pushed last is about `volunteer`'s queries.
    fn about_volunteer(&mut self, volunteer: &str) {
        if let Some(last) = self.0.last_mut() {
            last.volunteer = Some(volunteer.to_owned());
        }
    }
}

fn rotation_deg(index: usize) -> u16 {
    // index < 12, so the product fits easily.
    u16::try_from(index * 30).unwrap_or(u16::MAX)
}

/// The grid cell a model record names, if it names a valid one.
fn cell_of(record: &CheckRecord) -> Option<(usize, usize)> {
    let e = Elevation::HEIGHTS_CM
        .iter()
        .position(|&h| Some(h) == record.elevation_cm)?;
    let deg = record.rotation_deg?;
    (deg % 30 == 0 && deg <= 330).then(|| (e, usize::from(deg / 30)))
}

fn cell_text(product: ProductId, (e, r): (usize, usize)) -> String {
    format!(
        "{product} {} cm {}°",
        Elevation::HEIGHTS_CM[e],
        rotation_deg(r)
    )
}

/// A picture's pixel size: the decoded size when the analysis has it, else the header's.
fn pixel_size(record: &CheckRecord, analysis: Option<&BlobAnalysis>) -> Option<(u32, u32)> {
    analysis
        .filter(|a| a.decoded)
        .and_then(|a| a.width.zip(a.height))
        .or_else(|| record.metadata.width.zip(record.metadata.height))
}

fn size_text(size: Option<(u32, u32)>) -> String {
    size.map_or_else(|| "no known size".to_owned(), |(w, h)| format!("{w}x{h}"))
}

fn record_cell(record: &CheckRecord) -> Option<(usize, usize)> {
    cell_of(record)
}

fn describe(record: &CheckRecord) -> String {
    match record_cell(record) {
        Some(cell) => format!("{} ({})", record.path, cell_text(record.product_id, cell)),
        None => record.path.to_string(),
    }
}

/// Runs every SHORT check over the inventory with the cached analyses.
pub fn check_short(
    inventory: &ShortInventory,
    analyses: &HashMap<Sha256, BlobAnalysis>,
    config: &ShortConfig,
) -> ShortReport {
    let records = &CheckRecord::all(&inventory.records);
    let mut out = Findings(Vec::new());
    let catalogue: BTreeMap<ProductId, &Product> = inventory
        .products
        .iter()
        .map(|p| (p.product_id, p))
        .collect();

    let (grids, queries) = cells::sort_into_grids(records, &catalogue, &mut out);
    let views = cells::view_order(&grids);
    let duplicated = duplicates::find_view_duplicates(records, analyses, config, &views, &mut out);
    duplicates::check_queries_against_views(records, analyses, config, &views, &queries, &mut out);
    let coverage = cells::coverage(
        records,
        analyses,
        config,
        &catalogue,
        &grids,
        &duplicated,
        &mut out,
    );
    queries::check_queries(records, analyses, config, &catalogue, &queries, &mut out);

    let mut findings = out.0;
    sort_findings(&mut findings);
    ShortReport {
        products: catalogue.len(),
        covered: coverage.iter().filter(|c| c.covered).count(),
        findings,
        coverage,
        config: config.clone(),
    }
}

/// Puts findings in the order reports list them: by product, cell, code, path and message.
fn sort_findings(findings: &mut [Finding]) {
    findings.sort_by(|a, b| {
        (
            &a.product_id,
            a.elevation_cm,
            a.rotation_deg,
            a.code,
            &a.path,
            &a.message,
        )
            .cmp(&(
                &b.product_id,
                b.elevation_cm,
                b.rotation_deg,
                b.code,
                &b.path,
                &b.message,
            ))
    });
}

#[cfg(test)]
pub(crate) mod tests;
