//! Read models of the stored records: every record in id order (`curator list assets`), what
//! the store holds per role and query phone (the demo), and the SHORT query figures of SPEC §2
//! (`curator stats short`).

use std::collections::BTreeMap;
use std::ops::ControlFlow;

use curator_schema::{AssetRecord, FirstRelease, Store, StoreError};
use curator_validate::short_stats::{ShortStats, short_stats};

/// Records read from the store per page.
const PAGE: u32 = 1000;

/// Calls `visit` with every stored record in id order, a page at a time, until it breaks.
pub async fn each_asset<F>(store: &Store, mut visit: F) -> Result<(), StoreError>
where
    F: FnMut(&AssetRecord) -> ControlFlow<()>,
{
    let mut after = 0;
    loop {
        let page = store.list_assets(after, PAGE).await?;
        let Some(last) = page.last() else {
            return Ok(());
        };
        after = last.asset_id;
        for record in &page {
            if visit(record).is_break() {
                return Ok(());
            }
        }
    }
}

/// What the store holds: records per role (and query group), and query phones.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StoredCounts {
    /// `model-view`, `query ST-SG`, …: records of each role, queries per group.
    pub by_role: BTreeMap<String, usize>,
    /// `make model` of each query phone (from EXIF, or declared by the volunteer).
    pub phones: BTreeMap<String, usize>,
}

/// Counts every stored record by role and phone.
pub async fn stored_counts(store: &Store) -> Result<StoredCounts, StoreError> {
    let mut counts = StoredCounts::default();
    each_asset(store, |record| {
        let key = match &record.group {
            Some(group) => format!("{} {group}", record.role.as_str()),
            None => record.role.as_str().to_string(),
        };
        *counts.by_role.entry(key).or_default() += 1;
        if let Some(model) = &record.device_model {
            let make = record.device_make.as_deref().unwrap_or("?");
            *counts.phones.entry(format!("{make} {model}")).or_default() += 1;
        }
        ControlFlow::Continue(())
    })
    .await?;
    Ok(counts)
}

/// The SHORT queries per group with per-product figures over the SHORT-30 products (SPEC §2);
/// a catalogue without them falls back to the products that have queries.
pub async fn short_query_stats(store: &Store) -> Result<ShortStats, StoreError> {
    let (counts, pending) = store.query_image_counts().await?;
    let catalogue = store.products().await?;
    let mut products: Vec<String> = catalogue
        .values()
        .filter(|p| p.first_release == FirstRelease::Short30)
        .map(|p| p.product_id.to_string())
        .collect();
    if products.is_empty() {
        products = counts.iter().map(|(p, _, _)| p.clone()).collect();
        products.dedup();
    }
    products.sort();
    products.dedup();
    Ok(short_stats(&counts, &products, pending))
}
