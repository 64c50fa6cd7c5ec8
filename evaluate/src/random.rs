//! The RANDOM baseline, the sanity check published beside the RSM and SHORT results (SPEC §7):
//! a database frame, or a product, drawn uniformly for every query. Any real method must score
//! far below it in error, or far above it in mAP.
//!
//! The generator is written here rather than taken from a crate because the draws must stay the
//! same forever: a release's random scores can then be recomputed from its seed, on any machine,
//! with any later version of this tool. It is SplitMix64 (Steele, Lea and Flood, 2014), with
//! Lemire's multiply-and-reject reduction to a range, so every value of the range is exactly
//! equally likely.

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

/// SplitMix64: a 64-bit state advanced by a fixed odd constant, output through a mixing
/// function. Its period is 2⁶⁴ and every seed, zero included, gives a good stream.
#[derive(Debug, Clone)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A value in `0..bound`, exactly uniform (`bound > 0`).
    ///
    /// Lemire's method: the high word of `draw × bound` is the value; the low word tells whether
    /// the draw fell in the short stretch that would make some values more likely than others,
    /// and such a draw is replaced. The check is one comparison in all but a `bound / 2⁶⁴`
    /// fraction of draws.
    pub fn below(&mut self, bound: u64) -> u64 {
        assert!(bound > 0, "a range to draw from must not be empty");
        let mut product = u128::from(self.next_u64()) * u128::from(bound);
        let mut low = product as u64;
        if low < bound {
            // 2⁶⁴ mod bound: the number of low words that must be rejected.
            let threshold = bound.wrapping_neg() % bound;
            while low < threshold {
                product = u128::from(self.next_u64()) * u128::from(bound);
                low = product as u64;
            }
        }
        (product >> 64) as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_gives_the_reference_stream() {
        // The reference implementation's first outputs for seed 1234567 (as printed by the
        // C code of Vigna's xoroshiro page).
        let mut generator = SplitMix64::new(1_234_567);
        let draws: Vec<u64> = (0..5).map(|_| generator.next_u64()).collect();
        assert_eq!(
            draws,
            [
                6_457_827_717_110_365_317,
                3_203_168_211_198_807_973,
                9_817_491_932_198_370_423,
                4_593_380_528_125_082_431,
                16_408_922_859_458_223_821,
            ]
        );
    }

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

    #[test]
    fn reduction_rejects_the_biased_stretch() {
        // With a bound of 3 × 2⁶², a plain multiply-shift would give the values ≡ 0 (mod 3) for
        // half of all draws instead of a third: a quarter of draws must be rejected.
        let bound = 3u64 << 62;
        let mut generator = SplitMix64::new(3);
        let mut residues = [0u32; 3];
        for _ in 0..6000 {
            residues[(generator.below(bound) % 3) as usize] += 1;
        }
        assert!(
            residues.iter().all(|count| (1800..2200).contains(count)),
            "{residues:?}"
        );
        let mut generator = SplitMix64::new(3);
        assert!((0..1000).all(|_| generator.below(1) == 0));
        assert!((0..1000).all(|_| generator.below(u64::MAX) < u64::MAX));
    }
}
