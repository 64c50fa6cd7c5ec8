//! SplitMix64 (Steele, Lea and Flood, 2014), the one pseudo-random generator of curator: the
//! benchmarks' seeded fold orders, the RANDOM baseline's draws and the bootstrap bands, and the
//! test pictures' noise.
//!
//! It is written here rather than taken from a crate because its output must stay the same
//! forever: an export's bytes and a release's random scores depend on it, and must be made again
//! from their seed on any machine, with any later version of this tool. One copy, so that two
//! places can never drift apart by a mistyped constant.

/// The increment of the state: 2⁶⁴ divided by the golden ratio, rounded to an odd number.
const GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// SplitMix64's output function: a bijection of 64-bit values that spreads every input bit over
/// the whole output. Also a good hash of a value already combined from several (lattice noise).
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The first output of [`SplitMix64::new(seed)`](SplitMix64::new): a fixed 64-bit mix of
/// `seed`, for seeded orders and seeds of other generators, where nearby inputs must give
/// unrelated outputs.
pub fn splitmix64(seed: u64) -> u64 {
    mix64(seed.wrapping_add(GAMMA))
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
        self.state = self.state.wrapping_add(GAMMA);
        mix64(self.state)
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
    fn the_mix_is_the_first_draw_and_keeps_its_pinned_values() {
        // The values the benchmarks' fold orders and the test pictures were seeded with before
        // the generator had one home: exports made from a seed must keep their bytes.
        let pinned = [
            (0, 0xE220_A839_7B1D_CDAF),
            (1, 0x910A_2DEC_8902_5CC1),
            (42, 0xBDD7_3226_2FEB_6E95),
            (0x5EED, 0x09F1_FD9D_03F0_A9B4),
            (u64::MAX, 0xE4D9_7177_1B65_2C20),
        ];
        for (seed, value) in pinned {
            assert_eq!(splitmix64(seed), value, "seed {seed}");
            assert_eq!(mix64(seed.wrapping_add(GAMMA)), value, "seed {seed}");
            assert_eq!(SplitMix64::new(seed).next_u64(), value, "seed {seed}");
        }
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
