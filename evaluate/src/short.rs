//! SHORT recognition figures with the pinned definitions of SPEC §6: per-product AP by both
//! rules (VOC 2010+ and the VOC 2007 11-point rule, each labelled; `ap`/`map` follow the rule
//! asked for, VOC 2010+ by default), mAP with its min and max, top-1 accuracy, per-product
//! balanced one-against-all accuracy and top-1 recall (the two readings of the published
//! "accuracy"), and per-video majority-vote accuracy.
//!
//! Conventions this module fixes where SPEC §6 leaves a choice:
//!
//! - **Ranking.** For a product, every query is ranked by its score for it. A query with no
//!   score for the product (or a NaN one) scores −∞, and all such queries are tied, so they enter
//!   together as the last threshold: at it recall reaches 1 and precision is that of the whole
//!   set (positives ÷ queries). A positive query without a score is thus found only at that final
//!   precision, never dropped. The scores −0 and +0 are the same threshold.
//! - **Points.** Precision and recall are taken after each distinct score, from the highest down.
//!   VOC 2010+: AP = Σ_k (R_k − R_{k−1}) · max_{j ≥ k} P_j with R_0 = 0. VOC 2007: the mean over
//!   r = i/10, i = 0…10, of the largest P_k with R_k ≥ r (0 if none); r is the double nearest to
//!   i/10, so a recall of exactly 3/10 counts for r = 0.3.
//! - **Catalogue.** `products` names the products scored (duplicates count once). A product with
//!   no positive query has no AP, no curve and no one-against-all accuracy, and is left out of
//!   every mean, min and max.
//! - **Top-1.** A query's answer is its highest score among all the products it scores (inside
//!   the catalogue or not: a winning score for an unknown product is the method's answer, and
//!   wrong), ties to the lowest product id in string order. A query with no score (NaN scores
//!   are ignored) has no answer and is wrong.
//! - **One against all, as published.** For product p, the decision "the top-1 answer is p" is
//!   scored on all queries by balanced accuracy, (TPR + TNR) / 2. This is the figure the published
//!   per-product accuracies are: a product the method never answers gets exactly 50.00 (TPR 0,
//!   TNR 1), which is the published minimum of several methods. When every query is a positive
//!   there is no TNR, and the accuracy is the TPR alone.
//! - **Top-1 recall.** For product p, the share of p's queries whose top-1 answer is p (the TPR
//!   above). It cannot be 50.00 by never answering p; it is the reading of a published
//!   per-product accuracy that balanced one-against-all cannot explain (a minimum below 50).
//! - **Videos.** The frames of a video vote with their top-1 answers (frames without an answer do
//!   not vote); the most votes win, ties to the lowest product id. A video no frame of which voted
//!   is wrong, and so is a video whose frames disagree on their ground truth (an input error that
//!   cannot be scored right).

use std::cmp::Ordering;
use std::collections::{BTreeMap, BTreeSet};
use std::iter::Peekable;

use crate::types::{ApFigures, ApRule, PrCurve, ShortQuery, ShortScores};

/// Scores SHORT queries against the catalogue `products` of the evaluated benchmark.
pub fn score_short(queries: &[ShortQuery], products: &[String], rule: ApRule) -> ShortScores {
    let catalogue: BTreeSet<&str> = products.iter().map(String::as_str).collect();
    let truths: BTreeSet<&str> = queries.iter().map(|q| q.product_id.as_str()).collect();
    // The products that have a positive query, in id order: only they have figures.
    let positive_products: Vec<&str> = catalogue
        .iter()
        .copied()
        .filter(|product| truths.contains(product))
        .collect();
    let index_of = |product: &str| positive_products.binary_search(&product).ok();
    let truth_index: Vec<Option<usize>> = queries.iter().map(|q| index_of(&q.product_id)).collect();
    let answers: Vec<Option<&str>> = queries.iter().map(top1).collect();
    let answer_index: Vec<Option<usize>> = answers.iter().map(|a| a.and_then(index_of)).collect();

    // Each query's scores are walked once, in id order, alongside the products in id order,
    // rather than looked up again for every product.
    let mut cursors: Vec<_> = queries.iter().map(|q| q.scores.iter().peekable()).collect();
    let mut ap_voc2010_of = BTreeMap::new();
    let mut ap_voc07_of = BTreeMap::new();
    let mut one_vs_all_accuracy = BTreeMap::new();
    let mut top1_recall = BTreeMap::new();
    let mut curves = Vec::new();
    for (k, &product) in positive_products.iter().enumerate() {
        let ranked = cursors
            .iter_mut()
            .zip(&truth_index)
            .map(|(cursor, truth)| (score_for(cursor, product), *truth == Some(k)))
            .collect();
        let points = pr_points(ranked);
        let (voc2010, voc07) = (ap_voc2010(&points), ap_voc07(&points));
        curves.push(PrCurve {
            product_id: product.to_owned(),
            ap: match rule {
                ApRule::Voc2010 => voc2010,
                ApRule::Voc07 => voc07,
            },
            points,
        });
        ap_voc2010_of.insert(product.to_owned(), Some(voc2010));
        ap_voc07_of.insert(product.to_owned(), Some(voc07));
        let (accuracy, recall) = one_vs_all(&truth_index, &answer_index, k);
        one_vs_all_accuracy.insert(product.to_owned(), Some(accuracy));
        top1_recall.insert(product.to_owned(), Some(recall));
    }
    for &product in &catalogue {
        for map in [
            &mut ap_voc2010_of,
            &mut ap_voc07_of,
            &mut one_vs_all_accuracy,
            &mut top1_recall,
        ] {
            map.entry(product.to_owned()).or_insert(None);
        }
    }

    let voc2010 = ap_figures(ApRule::Voc2010, ap_voc2010_of);
    let voc07 = ap_figures(ApRule::Voc07, ap_voc07_of);
    let chosen = match rule {
        ApRule::Voc2010 => voc2010.clone(),
        ApRule::Voc07 => voc07.clone(),
    };
    let accuracies: Vec<f64> = one_vs_all_accuracy.values().flatten().copied().collect();
    let recalls: Vec<f64> = top1_recall.values().flatten().copied().collect();
    let right = queries
        .iter()
        .zip(&answers)
        .filter(|(query, answer)| **answer == Some(query.product_id.as_str()))
        .count();
    let (video_vote_accuracy, videos) = video_vote(queries, &answers);

    ShortScores {
        queries: queries.len(),
        ap_rule: rule,
        map: chosen.map,
        map_min: chosen.map_min,
        map_max: chosen.map_max,
        ap: chosen.ap,
        voc2010,
        voc07,
        top1_accuracy: (!queries.is_empty()).then(|| right as f64 / queries.len() as f64),
        one_vs_all_min: accuracies.iter().copied().reduce(f64::min),
        one_vs_all_max: accuracies.iter().copied().reduce(f64::max),
        one_vs_all_mean: mean(&accuracies),
        one_vs_all_accuracy,
        top1_recall_min: recalls.iter().copied().reduce(f64::min),
        top1_recall_max: recalls.iter().copied().reduce(f64::max),
        top1_recall_mean: mean(&recalls),
        top1_recall,
        video_vote_accuracy,
        videos,
        risk_coverage: None,
        curves,
    }
}

fn ap_figures(rule: ApRule, ap: BTreeMap<String, Option<f64>>) -> ApFigures {
    let aps: Vec<f64> = ap.values().flatten().copied().collect();
    ApFigures {
        rule,
        map: mean(&aps),
        map_min: aps.iter().copied().reduce(f64::min),
        map_max: aps.iter().copied().reduce(f64::max),
        ap,
    }
}

fn mean(values: &[f64]) -> Option<f64> {
    (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
}

/// The query's score for `product`, from a cursor over its scores that earlier calls moved
/// only past lower ids: −∞ when it has none or it is NaN.
fn score_for<'a>(
    cursor: &mut Peekable<impl Iterator<Item = (&'a String, &'a f64)>>,
    product: &str,
) -> f64 {
    while let Some(&(id, &score)) = cursor.peek() {
        match id.as_str().cmp(product) {
            Ordering::Less => {
                cursor.next();
            }
            Ordering::Equal if !score.is_nan() => return score,
            Ordering::Equal | Ordering::Greater => break,
        }
    }
    f64::NEG_INFINITY
}

/// The `[recall, precision]` points after each distinct score, highest first, the −∞ group
/// last, of queries given as (score, is a positive), with at least one positive.
fn pr_points(mut ranked: Vec<(f64, bool)>) -> Vec<[f64; 2]> {
    let positives = ranked.iter().filter(|(_, positive)| *positive).count();
    debug_assert!(
        positives > 0,
        "a product with no positive query has no curve"
    );
    ranked.sort_unstable_by(|a, b| b.0.total_cmp(&a.0));

    let mut points = Vec::new();
    let (mut true_positives, mut seen) = (0usize, 0usize);
    // A threshold is a run of equal scores (−0 and +0, adjacent after the sort, are equal).
    for group in ranked.chunk_by(|a, b| a.0 == b.0) {
        seen += group.len();
        true_positives += group.iter().filter(|(_, positive)| *positive).count();
        points.push([
            true_positives as f64 / positives as f64,
            true_positives as f64 / seen as f64,
        ]);
    }
    points
}

/// VOC 2010+: Σ_k (R_k − R_{k−1}) · max_{j ≥ k} P_j over the points in threshold order.
fn ap_voc2010(points: &[[f64; 2]]) -> f64 {
    let mut best_precision_after = vec![0.0; points.len()];
    let mut best = 0.0f64;
    for (k, [_, precision]) in points.iter().enumerate().rev() {
        best = best.max(*precision);
        best_precision_after[k] = best;
    }
    let mut previous_recall = 0.0;
    let mut ap = 0.0;
    for ([recall, _], best) in points.iter().zip(best_precision_after) {
        ap += (recall - previous_recall) * best;
        previous_recall = *recall;
    }
    ap
}

/// VOC 2007: the mean over r ∈ {0, 0.1, …, 1} of the largest precision at recall ≥ r.
fn ap_voc07(points: &[[f64; 2]]) -> f64 {
    let total: f64 = (0..=10)
        .map(|i| {
            let r = f64::from(i) / 10.0;
            points
                .iter()
                .filter(|[recall, _]| *recall >= r)
                .map(|[_, precision]| *precision)
                .fold(0.0, f64::max)
        })
        .sum();
    total / 11.0
}

/// The query's top-1 answer: its best score, ties to the lowest product id.
pub fn top1(query: &ShortQuery) -> Option<&str> {
    let mut best: Option<(&str, f64)> = None;
    // The map iterates in ascending id order, so a strictly greater score is needed to win.
    for (product, &score) in &query.scores {
        if score.is_nan() {
            continue;
        }
        if best.is_none_or(|(_, best_score)| score > best_score) {
            best = Some((product.as_str(), score));
        }
    }
    best.map(|(product, _)| product)
}

/// Balanced accuracy of the decision "the answer is product `k`", and its TPR (the product's
/// top-1 recall), for a product with a positive query; truths and answers are given as indices
/// of the products with a positive.
fn one_vs_all(truths: &[Option<usize>], answers: &[Option<usize>], k: usize) -> (f64, f64) {
    let (mut positives, mut true_positives, mut negatives, mut true_negatives) = (0, 0, 0, 0);
    for (truth, answer) in truths.iter().zip(answers) {
        let said = *answer == Some(k);
        if *truth == Some(k) {
            positives += 1;
            true_positives += usize::from(said);
        } else {
            negatives += 1;
            true_negatives += usize::from(!said);
        }
    }
    let tpr = true_positives as f64 / positives as f64;
    let balanced = if negatives == 0 {
        tpr
    } else {
        (tpr + true_negatives as f64 / negatives as f64) / 2.0
    };
    (balanced, tpr)
}

/// Majority-vote accuracy over videos and the number of videos; the accuracy is `None` when no
/// query is a video frame.
fn video_vote(queries: &[ShortQuery], answers: &[Option<&str>]) -> (Option<f64>, usize) {
    #[derive(Default)]
    struct Tally<'a> {
        votes: BTreeMap<&'a str, usize>,
        truths: BTreeSet<&'a str>,
    }
    let mut videos: BTreeMap<&str, Tally> = BTreeMap::new();
    for (query, answer) in queries.iter().zip(answers) {
        let Some(video) = &query.video else { continue };
        let tally = videos.entry(video.as_str()).or_default();
        tally.truths.insert(query.product_id.as_str());
        if let Some(answer) = answer {
            *tally.votes.entry(answer).or_default() += 1;
        }
    }
    if videos.is_empty() {
        return (None, 0);
    }
    let right = videos
        .values()
        .filter(|tally| {
            // Ascending ids: on equal counts the lower id, met first, is kept.
            let mut winner: Option<(&str, usize)> = None;
            for (&product, &count) in &tally.votes {
                if winner.is_none_or(|(_, best)| count > best) {
                    winner = Some((product, count));
                }
            }
            match winner {
                Some((product, _)) => tally.truths.len() == 1 && tally.truths.contains(product),
                None => false,
            }
        })
        .count();
    (Some(right as f64 / videos.len() as f64), videos.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn query(truth: &str, scores: &[(&str, f64)]) -> ShortQuery {
        ShortQuery {
            record_id: format!("q-{truth}-{}", scores.len()),
            product_id: truth.to_owned(),
            video: None,
            scores: scores.iter().map(|(p, s)| ((*p).to_owned(), *s)).collect(),
            confidence: None,
            abstained: false,
        }
    }

    fn frame(truth: &str, video: &str, scores: &[(&str, f64)]) -> ShortQuery {
        ShortQuery {
            video: Some(video.to_owned()),
            ..query(truth, scores)
        }
    }

    fn catalogue(ids: &[&str]) -> Vec<String> {
        ids.iter().map(|id| (*id).to_owned()).collect()
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn three_queries_with_known_ap() {
        // Ranked for p: positive 0.9, negative 0.8, positive 0.7. Points (0.5, 1), (0.5, 0.5),
        // (1, 2/3): VOC 2010+ AP = 0.5 · 1 + 0 + 0.5 · 2/3 = 5/6; VOC 2007 = (6 · 1 + 5 · 2/3) / 11.
        let queries = [
            query("p", &[("p", 0.9), ("q", 0.1)]),
            query("q", &[("p", 0.8), ("q", 0.5)]),
            query("p", &[("p", 0.7), ("q", 0.2)]),
        ];
        let products = catalogue(&["p", "q"]);
        let scores = score_short(&queries, &products, ApRule::Voc2010);
        assert!(close(scores.ap["p"].unwrap(), 5.0 / 6.0));
        let curve = &scores.curves[0];
        assert_eq!(curve.product_id, "p");
        assert_eq!(curve.points, [[0.5, 1.0], [0.5, 0.5], [1.0, 2.0 / 3.0]]);
        // q: only positive ranked first → AP 1.
        assert_eq!(scores.ap["q"], Some(1.0));
        assert!(close(scores.map.unwrap(), (5.0 / 6.0 + 1.0) / 2.0));
        assert!(close(scores.map_min.unwrap(), 5.0 / 6.0));
        assert_eq!(scores.map_max, Some(1.0));

        let voc07 = score_short(&queries, &products, ApRule::Voc07);
        assert_eq!(voc07.ap_rule, ApRule::Voc07);
        assert!(close(
            voc07.ap["p"].unwrap(),
            (6.0 + 5.0 * 2.0 / 3.0) / 11.0
        ));
        assert!(close(voc07.curves[0].ap, voc07.ap["p"].unwrap()));
        // Both rules are always there, labelled, whichever was asked for.
        for scores in [&scores, &voc07] {
            assert_eq!(scores.voc2010.rule, ApRule::Voc2010);
            assert_eq!(scores.voc07.rule, ApRule::Voc07);
            assert!(close(scores.voc2010.ap["p"].unwrap(), 5.0 / 6.0));
            assert!(close(
                scores.voc07.ap["p"].unwrap(),
                (6.0 + 5.0 * 2.0 / 3.0) / 11.0
            ));
        }
        assert_eq!(voc07.map, voc07.voc07.map);
        assert_eq!(scores.map, scores.voc2010.map);
        assert_eq!(voc07.voc2010, scores.voc2010);
    }

    #[test]
    fn equal_scores_enter_together() {
        // A positive and a negative tied at 0.9: one threshold (0.5, 0.5), then (1, 2/3).
        // Taken one by one in input order it would be 5/6.
        let queries = [
            query("p", &[("p", 0.9)]),
            query("q", &[("p", 0.9)]),
            query("p", &[("p", 0.1)]),
        ];
        let scores = score_short(&queries, &catalogue(&["p"]), ApRule::Voc2010);
        assert!(close(scores.ap["p"].unwrap(), 2.0 / 3.0));
        assert_eq!(scores.curves[0].points, [[0.5, 0.5], [1.0, 2.0 / 3.0]]);
        // −0 and +0 are one threshold too.
        let zeros = [query("p", &[("p", 0.0)]), query("q", &[("p", -0.0)])];
        let scores = score_short(&zeros, &catalogue(&["p"]), ApRule::Voc2010);
        assert_eq!(scores.curves[0].points, [[1.0, 0.5]]);
    }

    #[test]
    fn queries_without_a_score_rank_last_together() {
        // Nobody scored p: one threshold at −∞ holding everything, AP = positives / queries.
        let queries = [
            query("p", &[("q", 0.3)]),
            query("q", &[("q", 0.9)]),
            query("p", &[]),
            query("q", &[("q", 0.2)]),
        ];
        let scores = score_short(&queries, &catalogue(&["p", "q"]), ApRule::Voc2010);
        assert_eq!(scores.ap["p"], Some(0.5));
        assert_eq!(scores.curves[0].points, [[1.0, 0.5]]);
        // For q the positive at 0.9 comes first, then the query scoring 0.3 (a negative), then
        // 0.2 (the second positive), then the unscored one.
        assert_eq!(
            scores.curves[1].points,
            [[0.5, 1.0], [0.5, 0.5], [1.0, 2.0 / 3.0], [1.0, 0.5]]
        );
        assert!(close(scores.ap["q"].unwrap(), 5.0 / 6.0));

        // A positive without a score is found at the end, at the precision of the whole set.
        let queries = [
            query("q", &[("p", 0.9)]),
            query("p", &[]),
            query("p", &[("p", 0.5)]),
        ];
        let scores = score_short(&queries, &catalogue(&["p"]), ApRule::Voc2010);
        assert_eq!(
            scores.curves[0].points,
            [[0.0, 0.0], [0.5, 0.5], [1.0, 2.0 / 3.0]]
        );
        assert!(close(scores.ap["p"].unwrap(), 2.0 / 3.0));
    }

    #[test]
    fn products_without_a_positive_are_left_out() {
        let queries = [query("p", &[("p", 0.9), ("r", 0.95)])];
        let scores = score_short(&queries, &catalogue(&["p", "r", "r"]), ApRule::Voc2010);
        assert_eq!(scores.ap.len(), 2);
        assert_eq!(scores.ap["r"], None);
        assert_eq!(scores.one_vs_all_accuracy["r"], None);
        assert_eq!(scores.map, Some(1.0));
        assert_eq!(scores.curves.len(), 1);
        // The answer is r, so p's only positive is missed; with no negative, accuracy = TPR.
        assert_eq!(scores.top1_accuracy, Some(0.0));
        assert_eq!(scores.one_vs_all_accuracy["p"], Some(0.0));

        let nothing = score_short(&[], &catalogue(&["p"]), ApRule::Voc2010);
        assert_eq!(
            (nothing.map, nothing.map_min, nothing.top1_accuracy),
            (None, None, None)
        );
        assert_eq!((nothing.video_vote_accuracy, nothing.videos), (None, 0));
    }

    #[test]
    fn top1_ties_go_to_the_lowest_id_and_no_score_is_wrong() {
        let tied = query("b", &[("c", 0.5), ("b", 0.5), ("a", 0.2)]);
        assert_eq!(top1(&tied), Some("b"));
        let tied = query("b", &[("c", 0.5), ("b", 0.5), ("a", 0.5)]);
        assert_eq!(top1(&tied), Some("a"));
        assert_eq!(top1(&query("a", &[])), None);
        assert_eq!(
            top1(&query("a", &[("a", f64::NAN), ("b", -3.0)])),
            Some("b")
        );
        assert_eq!(top1(&query("a", &[("a", f64::NEG_INFINITY)])), Some("a"));

        let queries = [
            query("a", &[("a", 0.7), ("b", 0.7)]),
            query("b", &[("a", 0.7), ("b", 0.7)]),
            query("b", &[]),
            query("b", &[("b", 0.1)]),
        ];
        let scores = score_short(&queries, &catalogue(&["a", "b"]), ApRule::Voc2010);
        assert_eq!(scores.top1_accuracy, Some(0.5));
    }

    #[test]
    fn one_vs_all_is_balanced_accuracy() {
        // Answers: a, a, b, none, c. Truths: a, b, b, b, c.
        let queries = [
            query("a", &[("a", 1.0)]),
            query("b", &[("a", 1.0)]),
            query("b", &[("b", 1.0)]),
            query("b", &[]),
            query("c", &[("c", 1.0)]),
        ];
        let products = catalogue(&["a", "b", "c", "d"]);
        let scores = score_short(&queries, &products, ApRule::Voc2010);
        let accuracy = &scores.one_vs_all_accuracy;
        // a: TPR 1/1, TNR 3/4. b: TPR 1/3, TNR 2/2. c: TPR 1, TNR 1. d: no positive.
        assert!(close(accuracy["a"].unwrap(), (1.0 + 0.75) / 2.0));
        assert!(close(accuracy["b"].unwrap(), (1.0 / 3.0 + 1.0) / 2.0));
        assert_eq!(accuracy["c"], Some(1.0));
        assert_eq!(accuracy["d"], None);
        assert!(close(scores.one_vs_all_min.unwrap(), 2.0 / 3.0));
        assert_eq!(scores.one_vs_all_max, Some(1.0));
        let mean = (0.875 + 2.0 / 3.0 + 1.0) / 3.0;
        assert!(close(scores.one_vs_all_mean.unwrap(), mean));
        assert!(close(scores.top1_accuracy.unwrap(), 3.0 / 5.0));
        // Top-1 recall is the TPR alone: a 1, b 1/3, c 1.
        let recall = &scores.top1_recall;
        assert_eq!(recall["a"], Some(1.0));
        assert!(close(recall["b"].unwrap(), 1.0 / 3.0));
        assert_eq!((recall["c"], recall["d"]), (Some(1.0), None));
        assert!(close(scores.top1_recall_min.unwrap(), 1.0 / 3.0));
        assert_eq!(scores.top1_recall_max, Some(1.0));
        assert!(close(
            scores.top1_recall_mean.unwrap(),
            (2.0 + 1.0 / 3.0) / 3.0
        ));

        // A product never answered scores exactly one half, as published minima do.
        let queries = [query("a", &[("b", 1.0)]), query("b", &[("b", 1.0)])];
        let scores = score_short(&queries, &catalogue(&["a", "b"]), ApRule::Voc2010);
        assert_eq!(scores.one_vs_all_accuracy["a"], Some(0.5));
    }

    #[test]
    fn videos_vote_by_majority() {
        let queries = [
            // v1, truth a: votes a, b, a → a, right.
            frame("a", "v1", &[("a", 0.9)]),
            frame("a", "v1", &[("b", 0.9)]),
            frame("a", "v1", &[("a", 0.4), ("b", 0.3)]),
            // v2, truth b: votes c, b, and a frame with no score → tie, to b, right.
            frame("b", "v2", &[("c", 0.9)]),
            frame("b", "v2", &[("b", 0.9)]),
            frame("b", "v2", &[]),
            // v3, truth c: votes b, a → tie, to a, wrong.
            frame("c", "v3", &[("b", 0.9)]),
            frame("c", "v3", &[("a", 0.9)]),
            // v4: no frame voted, wrong.
            frame("a", "v4", &[]),
            // v5: frames disagree on the truth, wrong whatever the vote.
            frame("a", "v5", &[("a", 0.9)]),
            frame("b", "v5", &[("a", 0.9)]),
            // Stills do not count.
            query("a", &[("a", 0.9)]),
        ];
        let scores = score_short(&queries, &catalogue(&["a", "b", "c"]), ApRule::Voc2010);
        assert_eq!(scores.videos, 5);
        assert_eq!(scores.video_vote_accuracy, Some(2.0 / 5.0));

        let stills = [query("a", &[("a", 0.9)])];
        let scores = score_short(&stills, &catalogue(&["a"]), ApRule::Voc2010);
        assert_eq!((scores.video_vote_accuracy, scores.videos), (None, 0));
    }

    #[test]
    fn voc07_counts_a_recall_of_exactly_three_tenths() {
        // Ten positives and a negative: three positives, then the negative, then the other
        // seven. Recall 0.3 is reached at precision 1.
        let mut queries: Vec<ShortQuery> = (0..3).map(|_| query("p", &[("p", 0.9)])).collect();
        queries.push(query("q", &[("p", 0.8)]));
        queries.extend((0..7).map(|_| query("p", &[("p", 0.1)])));
        let scores = score_short(&queries, &catalogue(&["p"]), ApRule::Voc07);
        // r = 0 … 0.3: 1; r = 0.4 … 1: 10/11.
        assert!(close(
            scores.ap["p"].unwrap(),
            (4.0 + 7.0 * 10.0 / 11.0) / 11.0
        ));
    }

    #[test]
    #[ignore = "timing: run with --release -- --ignored"]
    fn time_scoring_every_short_query() {
        // The size of SHORT's whole query set: 134,524 queries over the 30 SHORT-30 products,
        // each scored for all 100 products of SHORT-100.
        let products: Vec<String> = (1..=100).map(|n| format!("prd{n:03}")).collect();
        let queries: Vec<ShortQuery> = (0..134_524usize)
            .map(|i| ShortQuery {
                record_id: format!("q{i}"),
                product_id: products[i % 30].clone(),
                video: (i % 3 != 0).then(|| format!("v{}", i / 40)),
                scores: products
                    .iter()
                    .enumerate()
                    .map(|(k, p)| (p.clone(), ((i * 7919 + k * 104_729) % 1000) as f64 / 1000.0))
                    .collect(),
                confidence: None,
                abstained: false,
            })
            .collect();
        let start = std::time::Instant::now();
        let scores = score_short(&queries, &products, ApRule::Voc2010);
        eprintln!(
            "score_short, 134,524 queries × 100 products: {:?}",
            start.elapsed()
        );
        assert_eq!(scores.curves.len(), 30);
    }
}
