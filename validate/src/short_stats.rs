//! The per-group query table of SPEC §2 (images, and per product min / max / mean), computed
//! from what the store holds, so that a maintainer can hold a release against the published
//! figures.

use std::collections::{BTreeMap, HashMap};

use curator_schema::QueryGroup;
use serde::Serialize;

/// One row of the table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GroupStats {
    pub images: u64,
    pub per_product_min: u64,
    pub per_product_max: u64,
    pub per_product_mean: f64,
}

/// The whole table, `stats short --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShortStats {
    /// `ST-SG`, `VF-SG`, `ST-BF`, `VF-BF` and `all`.
    pub groups: BTreeMap<String, GroupStats>,
    /// The products the per-product figures are over.
    pub products: usize,
    /// Query videos whose frames are not extracted yet (their VF images are not counted).
    pub videos_pending_frames: u64,
}

/// The published smallest number of query images per SHORT-30 product in each group (SPEC §2).
pub const PUBLISHED_PER_PRODUCT_MIN: [(QueryGroup, u64); 4] = [
    (QueryGroup::StSg, 75),
    (QueryGroup::VfSg, 2_115),
    (QueryGroup::StBf, 32),
    (QueryGroup::VfBf, 832),
];

/// Builds the table from `(product_id, group, images)` counts. The per-product figures are
/// over `products` (the query set's products, SHORT-30's 30 in the published table), a product
/// without images counting as 0; products outside that list are still counted in `images`.
pub fn short_stats(
    counts: &[(String, QueryGroup, u64)],
    products: &[String],
    videos_pending_frames: u64,
) -> ShortStats {
    let mut per_product: HashMap<(&str, QueryGroup), u64> = HashMap::new();
    let mut totals: HashMap<QueryGroup, u64> = HashMap::new();
    for (product, group, images) in counts {
        *per_product.entry((product.as_str(), *group)).or_default() += images;
        *totals.entry(*group).or_default() += images;
    }
    let figures = |group: Option<QueryGroup>| -> GroupStats {
        let values: Vec<u64> = products
            .iter()
            .map(|product| match group {
                Some(group) => per_product
                    .get(&(product.as_str(), group))
                    .copied()
                    .unwrap_or(0),
                None => QueryGroup::ALL
                    .iter()
                    .map(|g| {
                        per_product
                            .get(&(product.as_str(), *g))
                            .copied()
                            .unwrap_or(0)
                    })
                    .sum(),
            })
            .collect();
        let images = match group {
            Some(group) => totals.get(&group).copied().unwrap_or(0),
            None => QueryGroup::ALL
                .iter()
                .map(|g| totals.get(g).copied().unwrap_or(0))
                .sum(),
        };
        GroupStats {
            images,
            per_product_min: values.iter().copied().min().unwrap_or(0),
            per_product_max: values.iter().copied().max().unwrap_or(0),
            per_product_mean: if values.is_empty() {
                0.0
            } else {
                values.iter().sum::<u64>() as f64 / values.len() as f64
            },
        }
    };
    let mut groups: BTreeMap<String, GroupStats> = QueryGroup::ALL
        .iter()
        .map(|g| (g.to_string(), figures(Some(*g))))
        .collect();
    groups.insert("all".into(), figures(None));
    ShortStats {
        groups,
        products: products.len(),
        videos_pending_frames,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_counts_groups_and_products_with_zeros() {
        let counts = vec![
            ("prd001".to_string(), QueryGroup::StSg, 5),
            ("prd002".to_string(), QueryGroup::StSg, 7),
            ("prd001".to_string(), QueryGroup::VfBf, 150),
            // A product outside the query set still counts in the group's images.
            ("prd099".to_string(), QueryGroup::StSg, 2),
        ];
        let products = vec![
            "prd001".to_string(),
            "prd002".to_string(),
            "prd003".to_string(),
        ];
        let stats = short_stats(&counts, &products, 1);
        let st = &stats.groups["ST-SG"];
        assert_eq!(
            (st.images, st.per_product_min, st.per_product_max),
            (14, 0, 7)
        );
        assert!((st.per_product_mean - 4.0).abs() < 1e-9);
        let vf = &stats.groups["VF-BF"];
        assert_eq!((vf.images, vf.per_product_max), (150, 150));
        let all = &stats.groups["all"];
        assert_eq!(
            (all.images, all.per_product_min, all.per_product_max),
            (164, 0, 155)
        );
        assert_eq!(stats.groups["VF-SG"].images, 0);
        assert_eq!(stats.videos_pending_frames, 1);
    }
}
