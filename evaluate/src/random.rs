//! The RANDOM baseline, the sanity check published beside the RSM and SHORT results (SPEC §7):
//! a database frame, or a product, drawn uniformly for every query. Any real method must score
//! far below it in error, or far above it in mAP.
//!
//! The draws must stay the same forever, so that a release's random scores can be recomputed
//! from its seed on any machine with any later version of this tool: they come from
//! [`curator_schema::random::SplitMix64`], curator's one generator, with Lemire's
//! multiply-and-reject reduction to a range, so every value of the range is exactly equally
//! likely.

/// For each query, a database index drawn uniformly with a seeded generator.
///
/// Query `q` takes the generator's `q`-th draw, so the first draws do not depend on how many
/// queries there are. Every entry is `None` when `database == 0`, and `Some` otherwise.
pub fn random_matches(queries: usize, database: usize, seed: u64) -> Vec<Option<usize>> {
    if database == 0 {
        return vec![None; queries];
    }
    let mut generator = SplitMix64::new(seed);
    (0..queries)
        .map(|_| Some(generator.below(database as u64) as usize))
        .collect()
}

/// For each query, one product drawn uniformly from `products` (score 1.0 for it, nothing
/// else).
///
/// The draws are those of [`random_matches`] with the same seed and `products.len()`. Every
/// entry is `None` when `products` is empty.
pub fn random_products(queries: usize, products: &[String], seed: u64) -> Vec<Option<String>> {
    random_matches(queries, products.len(), seed)
        .into_iter()
        .map(|index| index.map(|index| products[index].clone()))
        .collect()
}

/// The generator, shared with the benchmarks' seeded orders so that both stay the same forever.
pub use curator_schema::random::SplitMix64;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_draws_are_pinned() {
        // These figures are part of every release's random scores: they must never change.
        assert_eq!(
            random_matches(8, 1500, 0x5eed),
            PINNED_MATCHES.map(Some).to_vec()
        );
        let products: Vec<String> = (1..=30).map(|n| format!("prd{n:03}")).collect();
        let drawn = random_products(4, &products, 7);
        assert_eq!(
            drawn,
            PINNED_PRODUCTS.map(|id| Some(id.to_owned())).to_vec()
        );
    }

    const PINNED_MATCHES: [usize; 8] = [58, 499, 547, 661, 70, 554, 242, 108];
    const PINNED_PRODUCTS: [&str; 4] = ["prd012", "prd001", "prd028", "prd018"];

    #[test]
    fn same_seed_same_draws_and_prefix_stable() {
        let a = random_matches(1000, 13_500, 42);
        assert_eq!(a, random_matches(1000, 13_500, 42));
        assert_ne!(a, random_matches(1000, 13_500, 43));
        assert_eq!(a[..10], random_matches(10, 13_500, 42)[..]);
        assert!(a.iter().all(|m| m.is_some_and(|index| index < 13_500)));
    }

    #[test]
    fn empty_database_or_catalogue_gives_none() {
        assert_eq!(random_matches(3, 0, 1), vec![None, None, None]);
        assert_eq!(random_products(2, &[], 1), vec![None, None]);
        assert!(random_matches(0, 10, 1).is_empty());
        assert_eq!(random_matches(4, 1, 9), vec![Some(0); 4]);
    }

    #[test]
    fn draws_are_uniform() {
        // 60,000 draws over 6 values: each count is 10,000 ± a few hundred (χ² with 5 degrees
        // of freedom stays below 20.5 with probability 0.999).
        let mut counts = [0f64; 6];
        for index in random_matches(60_000, 6, 2024).into_iter().flatten() {
            counts[index] += 1.0;
        }
        let chi2: f64 = counts
            .iter()
            .map(|c| (c - 10_000.0).powi(2) / 10_000.0)
            .sum();
        assert!(chi2 < 20.5, "{counts:?}, χ² = {chi2}");
    }
}
