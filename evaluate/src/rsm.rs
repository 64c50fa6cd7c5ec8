//! RSM localisation figures with the pinned definitions of SPEC §6: the absolute error's mean,
//! population standard deviation, median and maximum over the queries that have an estimate,
//! the failures beside them, the error CDF and the AUC over all queries, and bootstrap bands.
//!
//! Conventions this module fixes where SPEC §6 is silent:
//!
//! - A query counts as a failure when it has no estimate, and also when its error is not a
//!   number (a NaN estimate or truth): such a query has no position, so it is treated exactly
//!   like a missing estimate (|ε| = ∞ in the CDF, 0 in the AUC) rather than poisoning the mean.
//! - The AUC needs a corridor length L > 0. A query with L ≤ 0 (or not finite) contributes 0;
//!   the loaders never produce one, and debug builds assert it.
//! - With no query at all, every CDF point and the AUC are 0, the figures over estimates are
//!   `None`, and there is no bootstrap.
//! - Bootstrap runs draw from all queries, failures included. A run whose sample holds no
//!   estimate has no mean, std, median or max; such a figure's band is taken over the runs that
//!   have it, and is `None` when no run has it. `runs == 0` or `size == 0` switches the bootstrap
//!   off.
//! - Besides each figure's band, the bootstrap gives the average over runs of every CDF point
//!   (the form of the source's Table 9) and the average and population standard deviation over
//!   runs of the mean |ε| (the "std of the mean", the reading of Table 8's σε that fits it),
//!   taken over the runs that have a mean.
//!
//! The bootstrap draws are published numbers, so the generator is written here and must never
//! change: see [`SplitMix64`] for the generator and the order of the draws.

use crate::types::{Band, Bootstrap, RsmBands, RsmQuery, RsmScores, cdf_grid};

/// Scores RSM queries with the figures of SPEC §6, and bootstrap bands unless `bootstrap.runs`
/// or `bootstrap.size` is 0 (or there is no query).
pub fn score_rsm(queries: &[RsmQuery], bootstrap: Bootstrap) -> RsmScores {
    let grid = cdf_grid();
    let prepared: Vec<Prepared> = queries.iter().map(|q| Prepared::new(q, &grid)).collect();
    let mut scratch = Scratch::new(grid.len(), queries.len());
    let full = scratch.figures(&prepared, 0..prepared.len());

    let bootstrap = (!prepared.is_empty() && bootstrap.runs > 0 && bootstrap.size > 0)
        .then(|| bands(&prepared, &grid, bootstrap, &mut scratch));

    RsmScores {
        queries: queries.len(),
        failures: full.failures,
        mean_abs_error_m: full.mean,
        std_abs_error_m: full.std,
        median_abs_error_m: full.median,
        max_abs_error_m: full.max,
        cdf: grid.iter().zip(&full.cdf).map(|(&x, &p)| [x, p]).collect(),
        auc: full.auc,
        bootstrap,
        risk_coverage: None,
    }
}

/// What the figures need of one query, computed once so that a bootstrap draw costs a lookup.
#[derive(Debug, Clone, Copy)]
struct Prepared {
    /// |ε|, `None` for a failure.
    abs_error_m: Option<f64>,
    /// max(0, 1 − |ε|/L); 0 for a failure.
    auc: f64,
    /// The index of the first x of the CDF grid with |ε| ≤ x, or the grid's length when there
    /// is none (a failure, or |ε| above the last x). The CDF at grid index k is then the share
    /// of queries whose `first_cdf_index` is at most k.
    first_cdf_index: usize,
}

impl Prepared {
    fn new(query: &RsmQuery, grid: &[f64]) -> Self {
        let abs_error_m = query
            .estimate_m
            .map(|estimate| (estimate - query.truth_m).abs())
            .filter(|error| !error.is_nan());
        let length_m = query.corridor_length_m;
        debug_assert!(
            length_m > 0.0 && length_m.is_finite(),
            "corridor length of {} must be positive, found {length_m}",
            query.record_id
        );
        let auc = match abs_error_m {
            Some(error) if length_m > 0.0 && length_m.is_finite() => {
                (1.0 - error / length_m).max(0.0)
            }
            _ => 0.0,
        };
        let first_cdf_index = abs_error_m
            .and_then(|error| grid.iter().position(|&x| error <= x))
            .unwrap_or(grid.len());
        Self {
            abs_error_m,
            auc,
            first_cdf_index,
        }
    }
}

/// The figures of one sample of queries (the full set, or one bootstrap run).
#[derive(Debug, Clone, PartialEq)]
struct Figures {
    failures: usize,
    mean: Option<f64>,
    std: Option<f64>,
    median: Option<f64>,
    max: Option<f64>,
    /// P(|ε| ≤ x) for each x of the grid.
    cdf: Vec<f64>,
    auc: f64,
}

/// Buffers reused from one bootstrap run to the next.
#[derive(Debug)]
struct Scratch {
    errors: Vec<f64>,
    /// Queries per `first_cdf_index`, the last slot for those within no x of the grid.
    histogram: Vec<usize>,
}

impl Scratch {
    fn new(grid_len: usize, capacity: usize) -> Self {
        Self {
            errors: Vec::with_capacity(capacity),
            histogram: vec![0; grid_len + 1],
        }
    }

    /// The figures of the sample `indices` (with repeats) of `prepared`.
    fn figures(&mut self, prepared: &[Prepared], indices: impl Iterator<Item = usize>) -> Figures {
        self.errors.clear();
        self.histogram.fill(0);
        let mut drawn = 0usize;
        let mut auc_sum = 0.0;
        for index in indices {
            let query = &prepared[index];
            drawn += 1;
            auc_sum += query.auc;
            self.histogram[query.first_cdf_index] += 1;
            if let Some(error) = query.abs_error_m {
                self.errors.push(error);
            }
        }

        let grid_len = self.histogram.len() - 1;
        let mut within = 0usize;
        let cdf = self.histogram[..grid_len]
            .iter()
            .map(|&count| {
                within += count;
                share(within, drawn)
            })
            .collect();

        let estimated = self.errors.len();
        let (mean, std, median, max) = if estimated == 0 {
            (None, None, None, None)
        } else {
            let n = estimated as f64;
            let mean = self.errors.iter().sum::<f64>() / n;
            // Two passes: the variance about the mean, not E[x²] − mean², which loses digits.
            let variance = self
                .errors
                .iter()
                .map(|error| (error - mean) * (error - mean))
                .sum::<f64>()
                / n;
            let max = self
                .errors
                .iter()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max);
            (
                Some(mean),
                Some(variance.sqrt()),
                Some(median(&mut self.errors)),
                Some(max),
            )
        };

        Figures {
            failures: drawn - estimated,
            mean,
            std,
            median,
            max,
            cdf,
            auc: if drawn == 0 {
                0.0
            } else {
                auc_sum / drawn as f64
            },
        }
    }
}

fn share(count: usize, total: usize) -> f64 {
    if total == 0 {
        0.0
    } else {
        count as f64 / total as f64
    }
}

/// The median of a non-empty slice of numbers (no NaN), reordering it: the middle value, or the
/// mean of the two middle values for an even count. Selection, not sorting, keeps a bootstrap
/// run linear in its size.
fn median(values: &mut [f64]) -> f64 {
    let middle = values.len() / 2;
    let odd = values.len() % 2 == 1;
    let (below, upper, _) = values.select_nth_unstable_by(middle, f64::total_cmp);
    let upper = *upper;
    if odd {
        upper
    } else {
        // The lower middle value is the largest of those placed before the upper one.
        let lower = below.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (lower + upper) / 2.0
    }
}

/// Min and max of a figure over the runs that have it.
#[derive(Debug, Clone, Copy, Default)]
struct Range(Option<Band>);

impl Range {
    fn add(&mut self, value: Option<f64>) {
        let Some(value) = value else { return };
        let band = self.0.get_or_insert(Band {
            min: value,
            max: value,
        });
        band.min = band.min.min(value);
        band.max = band.max.max(value);
    }
}

fn bands(
    prepared: &[Prepared],
    grid: &[f64],
    bootstrap: Bootstrap,
    scratch: &mut Scratch,
) -> RsmBands {
    let mut generator = SplitMix64::new(bootstrap.seed);
    let population = prepared.len() as u64;
    let mut mean = Range::default();
    let mut std = Range::default();
    let mut median = Range::default();
    let mut max = Range::default();
    let mut auc = Range::default();
    let mut cdf = vec![Range::default(); grid.len()];
    let mut cdf_sum = vec![0.0; grid.len()];
    let mut run_means = Vec::with_capacity(bootstrap.runs);
    for _ in 0..bootstrap.runs {
        let draws = (0..bootstrap.size).map(|_| generator.below(population) as usize);
        let run = scratch.figures(prepared, draws);
        mean.add(run.mean);
        run_means.extend(run.mean);
        std.add(run.std);
        median.add(run.median);
        max.add(run.max);
        auc.add(Some(run.auc));
        for ((range, sum), p) in cdf.iter_mut().zip(&mut cdf_sum).zip(run.cdf) {
            range.add(Some(p));
            *sum += p;
        }
    }
    let (mean_average, mean_std) = if run_means.is_empty() {
        (None, None)
    } else {
        let n = run_means.len() as f64;
        let average = run_means.iter().sum::<f64>() / n;
        let variance = run_means
            .iter()
            .map(|m| (m - average) * (m - average))
            .sum::<f64>()
            / n;
        (Some(average), Some(variance.sqrt()))
    };
    // Every run has a CDF and an AUC, and there is at least one run.
    let always = |range: Range| range.0.unwrap_or(Band { min: 0.0, max: 0.0 });
    RsmBands {
        runs: bootstrap.runs,
        size: bootstrap.size,
        seed: bootstrap.seed,
        mean_abs_error_m: mean.0,
        std_abs_error_m: std.0,
        median_abs_error_m: median.0,
        max_abs_error_m: max.0,
        cdf: grid
            .iter()
            .zip(cdf)
            .map(|(&x, range)| {
                let band = always(range);
                [x, band.min, band.max]
            })
            .collect(),
        auc: always(auc),
        cdf_average: grid
            .iter()
            .zip(cdf_sum)
            .map(|(&x, sum)| [x, sum / bootstrap.runs as f64])
            .collect(),
        mean_abs_error_average_m: mean_average,
        mean_abs_error_std_m: mean_std,
    }
}

/// The bootstrap's generator, the one the random baseline draws with ([`crate::random`]).
///
/// The bootstrap seeds one generator with [`Bootstrap::seed`] and draws run after run, each run
/// taking `size` indices `below(queries.len())` into the queries in their given order. Only
/// integer arithmetic is involved, so the draws are the same on every platform; they are pinned
/// by tests because published bands depend on them.
pub use crate::random::SplitMix64;

#[cfg(test)]
mod tests {
    use super::*;

    fn query(truth_m: f64, estimate_m: Option<f64>, corridor_length_m: f64) -> RsmQuery {
        RsmQuery {
            record_id: format!("q{truth_m}"),
            corridor: "C1".to_owned(),
            truth_m,
            estimate_m,
            corridor_length_m,
            confidence: None,
            abstained: false,
        }
    }

    const OFF: Bootstrap = Bootstrap {
        runs: 0,
        size: 0,
        seed: 0,
    };

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn hand_computed_figures() {
        // Errors 0.25, −1.0, 3.0 and a failure, in a 50 m corridor.
        let queries = [
            query(10.0, Some(10.25), 50.0),
            query(20.0, Some(19.0), 50.0),
            query(30.0, Some(33.0), 50.0),
            query(40.0, None, 50.0),
        ];
        let scores = score_rsm(&queries, OFF);
        assert_eq!(scores.queries, 4);
        assert_eq!(scores.failures, 1);
        let mean = (0.25 + 1.0 + 3.0) / 3.0;
        assert!(close(scores.mean_abs_error_m.unwrap(), mean));
        let variance =
            ((0.25f64 - mean).powi(2) + (1.0f64 - mean).powi(2) + (3.0f64 - mean).powi(2)) / 3.0;
        assert!(close(scores.std_abs_error_m.unwrap(), variance.sqrt()));
        assert_eq!(scores.median_abs_error_m, Some(1.0));
        assert_eq!(scores.max_abs_error_m, Some(3.0));
        // 0.25 is within x = 0.25 (≤, not <); 1.0 from x = 1.0; 3.0 never; the failure never.
        let expected = [1, 1, 1, 2, 2, 2, 2, 2, 2, 2].map(|count| f64::from(count) / 4.0);
        for ([x, p], (k, want)) in scores.cdf.iter().zip(expected.iter().enumerate()) {
            assert_eq!(*x, (k + 1) as f64 * 0.25);
            assert_eq!(p, want, "P(|ε| ≤ {x})");
        }
        let auc = ((1.0 - 0.25 / 50.0) + (1.0 - 1.0 / 50.0) + (1.0 - 3.0 / 50.0) + 0.0) / 4.0;
        assert!(close(scores.auc, auc));
        assert_eq!(scores.bootstrap, None);
    }

    #[test]
    fn median_of_an_even_count_is_the_mean_of_the_two_middle_values() {
        let queries = [
            query(0.0, Some(4.0), 10.0),
            query(0.0, Some(1.0), 10.0),
            query(0.0, Some(-2.0), 10.0),
            query(0.0, Some(12.0), 10.0),
        ];
        let scores = score_rsm(&queries, OFF);
        assert_eq!(scores.median_abs_error_m, Some(3.0));
        // An error beyond L scores 0 in the AUC, never below.
        assert!(close(scores.auc, (0.6 + 0.9 + 0.8 + 0.0) / 4.0));
        let mut values = [5.0, 1.0, 4.0, 2.0, 3.0, 0.0];
        assert_eq!(median(&mut values), 2.5);
        assert_eq!(median(&mut [7.0]), 7.0);
    }

    #[test]
    fn failures_only_and_no_queries() {
        let scores = score_rsm(&[query(1.0, None, 10.0), query(2.0, None, 10.0)], OFF);
        assert_eq!(scores.failures, 2);
        assert_eq!(scores.mean_abs_error_m, None);
        assert_eq!(scores.median_abs_error_m, None);
        assert!(scores.cdf.iter().all(|[_, p]| *p == 0.0));
        assert_eq!(scores.auc, 0.0);

        let empty = score_rsm(&[], Bootstrap::default());
        assert_eq!(empty.queries, 0);
        assert_eq!(empty.bootstrap, None);
        assert_eq!(empty.cdf.len(), 10);
        assert_eq!(empty.auc, 0.0);
    }

    #[test]
    fn a_nan_estimate_is_a_failure() {
        let scores = score_rsm(
            &[
                query(1.0, Some(f64::NAN), 10.0),
                query(2.0, Some(2.5), 10.0),
            ],
            OFF,
        );
        assert_eq!(scores.failures, 1);
        assert_eq!(scores.mean_abs_error_m, Some(0.5));
        assert_eq!(scores.cdf[1][1], 0.5);
    }

    #[test]
    fn default_bootstrap_draws_are_pinned() {
        // The first indices of the default bootstrap over 10,000 queries, and over 7: published
        // bands depend on them, so they must never change.
        let mut generator = SplitMix64::new(Bootstrap::default().seed);
        let draws: Vec<u64> = (0..8).map(|_| generator.below(10_000)).collect();
        assert_eq!(draws, PINNED_10000);
        let mut generator = SplitMix64::new(Bootstrap::default().seed);
        let draws: Vec<u64> = (0..8).map(|_| generator.below(7)).collect();
        assert_eq!(draws, PINNED_7);
    }

    const PINNED_10000: [u64; 8] = [388, 3328, 3646, 4407, 466, 3699, 1618, 724];
    const PINNED_7: [u64; 8] = [0, 2, 2, 3, 0, 2, 1, 0];

    fn sample(n: usize) -> Vec<RsmQuery> {
        let mut generator = SplitMix64::new(99);
        (0..n)
            .map(|i| {
                let truth = generator.below(5000) as f64 / 100.0;
                let estimate =
                    (i % 9 != 0).then(|| truth + (generator.below(601) as f64 - 300.0) / 100.0);
                query(truth, estimate, 50.0)
            })
            .collect()
    }

    #[test]
    fn bootstrap_is_deterministic_and_brackets_the_full_sample() {
        let queries = sample(2000);
        let bootstrap = Bootstrap {
            runs: 200,
            size: 2000,
            seed: 7,
        };
        let scores = score_rsm(&queries, bootstrap);
        let bands = scores.bootstrap.clone().unwrap();
        assert_eq!(score_rsm(&queries, bootstrap).bootstrap.unwrap(), bands);
        assert_ne!(
            score_rsm(
                &queries,
                Bootstrap {
                    seed: 8,
                    ..bootstrap
                }
            )
            .bootstrap
            .unwrap(),
            bands
        );
        assert_eq!((bands.runs, bands.size, bands.seed), (200, 2000, 7));
        let inside = |band: Option<Band>, value: Option<f64>| {
            let (band, value) = (band.unwrap(), value.unwrap());
            band.min <= value && value <= band.max && band.min < band.max
        };
        assert!(inside(bands.mean_abs_error_m, scores.mean_abs_error_m));
        assert!(inside(bands.std_abs_error_m, scores.std_abs_error_m));
        assert!(inside(bands.median_abs_error_m, scores.median_abs_error_m));
        assert!(inside(Some(bands.auc), Some(scores.auc)));
        // The largest error of a resample is at most the largest of all.
        assert!(bands.max_abs_error_m.unwrap().max <= scores.max_abs_error_m.unwrap());
        for ([x, min, max], [x_full, p]) in bands.cdf.iter().zip(&scores.cdf) {
            assert_eq!(x, x_full);
            assert!(min <= p && p <= max, "{x}: {min} ≤ {p} ≤ {max}");
        }
    }

    #[test]
    fn one_run_is_the_figures_of_its_draws() {
        let queries = sample(301);
        let bootstrap = Bootstrap {
            runs: 1,
            size: 301,
            seed: 11,
        };
        let bands = score_rsm(&queries, bootstrap).bootstrap.unwrap();
        let mut generator = SplitMix64::new(11);
        let drawn: Vec<RsmQuery> = (0..301)
            .map(|_| queries[generator.below(301) as usize].clone())
            .collect();
        let run = score_rsm(&drawn, OFF);
        let exact = |band: Option<Band>, value: Option<f64>| {
            let band = band.unwrap();
            assert_eq!(band.min, band.max);
            assert_eq!(Some(band.min), value);
        };
        exact(bands.mean_abs_error_m, run.mean_abs_error_m);
        exact(bands.std_abs_error_m, run.std_abs_error_m);
        exact(bands.median_abs_error_m, run.median_abs_error_m);
        exact(bands.max_abs_error_m, run.max_abs_error_m);
        exact(Some(bands.auc), Some(run.auc));
        for ([_, min, max], [_, p]) in bands.cdf.iter().zip(&run.cdf) {
            assert_eq!((min, max), (p, p));
        }
        // One run: its averages are its figures, and the mean does not spread.
        for ([_, average], [_, p]) in bands.cdf_average.iter().zip(&run.cdf) {
            assert_eq!(average, p);
        }
        assert_eq!(bands.mean_abs_error_average_m, run.mean_abs_error_m);
        assert_eq!(bands.mean_abs_error_std_m, Some(0.0));
    }

    #[test]
    fn std_of_the_mean_is_the_spread_of_the_runs_means() {
        // Two queries, errors 1 and 3, runs of one draw: each run's mean is 1 or 3.
        let queries = [query(0.0, Some(1.0), 50.0), query(0.0, Some(3.0), 50.0)];
        let bootstrap = Bootstrap {
            runs: 40,
            size: 1,
            seed: 2,
        };
        let bands = score_rsm(&queries, bootstrap).bootstrap.unwrap();
        let mut generator = SplitMix64::new(2);
        let means: Vec<f64> = (0..40)
            .map(|_| if generator.below(2) == 0 { 1.0 } else { 3.0 })
            .collect();
        let average = means.iter().sum::<f64>() / 40.0;
        let variance = means.iter().map(|m| (m - average).powi(2)).sum::<f64>() / 40.0;
        assert!(close(bands.mean_abs_error_average_m.unwrap(), average));
        assert!(close(bands.mean_abs_error_std_m.unwrap(), variance.sqrt()));
        // P(|ε| ≤ 1) averages to the share of runs that drew the first query.
        let ones = means.iter().filter(|m| **m == 1.0).count() as f64 / 40.0;
        assert!(close(bands.cdf_average[3][1], ones));
        assert!(0.0 < ones && ones < 1.0);
        // The per-query std is another figure: 1 here.
        assert_eq!(score_rsm(&queries, bootstrap).std_abs_error_m, Some(1.0));
    }

    #[test]
    fn a_run_without_estimates_has_no_mean() {
        // One estimate among many failures: with size 1, most runs draw a failure only.
        let mut queries = vec![query(5.0, Some(6.0), 10.0)];
        queries.extend((0..9).map(|i| query(f64::from(i), None, 10.0)));
        let bands = score_rsm(
            &queries,
            Bootstrap {
                runs: 50,
                size: 1,
                seed: 1,
            },
        )
        .bootstrap
        .unwrap();
        let mean = bands.mean_abs_error_m.unwrap();
        assert_eq!((mean.min, mean.max), (1.0, 1.0));
        assert_eq!((bands.auc.min, bands.auc.max), (0.0, 0.9));

        let failures = [query(1.0, None, 10.0)];
        let bands = score_rsm(&failures, Bootstrap::default())
            .bootstrap
            .unwrap();
        assert_eq!(bands.mean_abs_error_m, None);
        assert_eq!(bands.max_abs_error_m, None);
        assert_eq!(bands.mean_abs_error_average_m, None);
        assert_eq!(bands.mean_abs_error_std_m, None);
        assert!(
            bands
                .cdf
                .iter()
                .all(|[_, min, max]| (*min, *max) == (0.0, 0.0))
        );
    }

    #[test]
    #[ignore = "timing: run with --release -- --ignored"]
    fn time_the_default_bootstrap_of_ten_thousand_queries() {
        let queries = sample(10_000);
        let start = std::time::Instant::now();
        let scores = score_rsm(&queries, Bootstrap::default());
        let elapsed = start.elapsed();
        eprintln!(
            "score_rsm, 10,000 queries, default bootstrap ({} runs of {}): {elapsed:?}",
            Bootstrap::default().runs,
            Bootstrap::default().size
        );
        assert!(scores.bootstrap.is_some());
    }
}
