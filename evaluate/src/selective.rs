//! Risk–coverage: how a method's figure over the queries it accepts changes as it accepts fewer
//! and surer ones, for predictions that carry a `confidence` or an `abstain` column.
//!
//! The order, precisely:
//!
//! - A query is **answered** when it has an estimate (RSM) or a top-1 answer (SHORT) and the
//!   method did not abstain on it. A query the method abstained on, and a query without any
//!   prediction, is never accepted: it is left out at every coverage, so the curve stops at
//!   `max_coverage` = answered ÷ queries. (In the usual figures beside the curve both count as
//!   failures.)
//! - Answered queries are accepted from the highest confidence down. Queries of **equal
//!   confidence** (`==` on numbers, so −0 and +0 are equal) are accepted together, as one step:
//!   there is no point between them, whatever their order in the file. Answered queries without
//!   a confidence come after every query with one, together as one last step (as if they shared
//!   the confidence −∞).
//! - Coverage at a step = queries accepted so far ÷ all queries (abstentions and queries
//!   without a prediction included in the divisor). Risk at a step: RSM, the mean |ε| of the
//!   accepted queries, metres; SHORT, the share of accepted queries whose top-1 answer is wrong
//!   (their top-1 accuracy is 1 − risk, reported beside it).
//! - AURC = Σ_k (c_k − c_{k−1}) · r_k over the steps, c_0 = 0: the area under the step curve
//!   from coverage 0 to `max_coverage`. Without ties and abstentions this is the usual
//!   (1/n) Σ_k risk of the k surest queries. A method that abstains more covers less of the
//!   axis: compare AURCs at equal `max_coverage`.
//! - The figures "at 90 %" (and 80 %) are those of the first step whose coverage is at least
//!   90 % (80 %) (accepted × 100 ≥ 90 × queries, in integers), so with ties the coverage may
//!   exceed it; it is reported with the point. `None` when the curve never reaches it.

use crate::short::top1;
use crate::types::{RiskCoverage, RiskPoint, RsmQuery, ShortQuery};

/// What one query brings to the curve.
#[derive(Debug, Clone, Copy)]
struct Item {
    /// `None` when the query is not answered; else its loss (|ε|, or 1 for a wrong answer).
    loss: Option<f64>,
    confidence: Option<f64>,
    abstained: bool,
}

/// Risk–coverage of RSM queries, risk the mean |ε| of the accepted ones.
pub fn rsm_risk_coverage(queries: &[RsmQuery]) -> RiskCoverage {
    let items: Vec<Item> = queries
        .iter()
        .map(|q| Item {
            loss: q
                .estimate_m
                .filter(|_| !q.abstained)
                .map(|estimate| (estimate - q.truth_m).abs())
                .filter(|error| !error.is_nan()),
            confidence: q.confidence,
            abstained: q.abstained,
        })
        .collect();
    curve(&items, "mean |ε| of the accepted queries, metres", false)
}

/// Risk–coverage of SHORT queries, risk the top-1 error rate of the accepted ones.
pub fn short_risk_coverage(queries: &[ShortQuery]) -> RiskCoverage {
    let items: Vec<Item> = queries
        .iter()
        .map(|q| Item {
            loss: if q.abstained {
                None
            } else {
                top1(q).map(|answer| if answer == q.product_id { 0.0 } else { 1.0 })
            },
            confidence: q.confidence,
            abstained: q.abstained,
        })
        .collect();
    curve(
        &items,
        "top-1 error rate of the accepted queries (1 − their top-1 accuracy)",
        true,
    )
}

fn curve(items: &[Item], risk: &'static str, accuracy: bool) -> RiskCoverage {
    let queries = items.len();
    let abstained = items.iter().filter(|i| i.abstained).count();
    let without_prediction = items
        .iter()
        .filter(|i| !i.abstained && i.loss.is_none())
        .count();
    let mut answered: Vec<(Option<f64>, f64)> = items
        .iter()
        .filter_map(|i| i.loss.map(|loss| (i.confidence, loss)))
        .collect();
    let without_confidence = answered.iter().filter(|(c, _)| c.is_none()).count();
    // Highest confidence first, those without one last.
    answered.sort_by(|a, b| match (a.0, b.0) {
        (Some(x), Some(y)) => y.total_cmp(&x),
        (Some(_), None) => std::cmp::Ordering::Less,
        (None, Some(_)) => std::cmp::Ordering::Greater,
        (None, None) => std::cmp::Ordering::Equal,
    });

    let mut points = Vec::new();
    let (mut accepted, mut loss_sum) = (0usize, 0.0f64);
    // −0 and +0 sort apart under total_cmp but are adjacent, and equal under `==`.
    for step in answered.chunk_by(|a, b| a.0 == b.0) {
        accepted += step.len();
        loss_sum += step.iter().map(|(_, loss)| loss).sum::<f64>();
        let risk = loss_sum / accepted as f64;
        points.push(RiskPoint {
            coverage: accepted as f64 / queries as f64,
            accepted,
            confidence: step[0].0,
            risk,
            // SHORT losses are 0 or 1: the accepted minus the wrong are the right ones.
            accuracy: accuracy.then(|| (accepted as f64 - loss_sum) / accepted as f64),
        });
    }
    let mut aurc = None;
    let mut previous = 0usize;
    for point in &points {
        *aurc.get_or_insert(0.0) +=
            (point.accepted - previous) as f64 / queries as f64 * point.risk;
        previous = point.accepted;
    }
    let at = |percent: usize| {
        points
            .iter()
            .find(|p| p.accepted * 100 >= percent * queries)
            .copied()
    };
    RiskCoverage {
        risk,
        queries,
        abstained,
        without_prediction,
        without_confidence,
        max_coverage: if queries == 0 {
            0.0
        } else {
            accepted as f64 / queries as f64
        },
        at_90: at(90),
        at_80: at(80),
        points,
        aurc,
    }
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use super::*;

    fn rsm(error: Option<f64>, confidence: Option<f64>, abstained: bool) -> RsmQuery {
        RsmQuery {
            record_id: "q".into(),
            corridor: "C1".into(),
            truth_m: 10.0,
            estimate_m: error.map(|e| 10.0 + e),
            corridor_length_m: 50.0,
            confidence,
            abstained,
        }
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn hand_computed_curve_with_ties_and_abstentions() {
        // Ten queries: confidences 0.9 (error 1), 0.8 and 0.8 (errors 2 and −4), 0.5 (0),
        // two without a confidence (3, 1), two abstentions (one with an estimate), one without
        // a prediction, and one of confidence −0 tied with one of +0.
        let queries = [
            rsm(Some(1.0), Some(0.9), false),
            rsm(Some(2.0), Some(0.8), false),
            rsm(Some(-4.0), Some(0.8), false),
            rsm(Some(0.0), Some(0.5), false),
            rsm(Some(3.0), None, false),
            rsm(Some(1.0), None, false),
            rsm(Some(0.5), Some(0.99), true),
            rsm(None, None, true),
            rsm(None, Some(0.7), false),
            rsm(Some(2.0), Some(-0.0), false),
            rsm(Some(4.0), Some(0.0), false),
        ];
        let rc = rsm_risk_coverage(&queries);
        assert_eq!(rc.queries, 11);
        assert_eq!((rc.abstained, rc.without_prediction), (2, 1));
        assert_eq!(rc.without_confidence, 2);
        let steps: Vec<(usize, Option<f64>, f64)> = rc
            .points
            .iter()
            .map(|p| (p.accepted, p.confidence, p.risk))
            .collect();
        assert_eq!(
            steps,
            [
                (1, Some(0.9), 1.0),
                (3, Some(0.8), 7.0 / 3.0),
                (4, Some(0.5), 7.0 / 4.0),
                (6, Some(0.0), 13.0 / 6.0),
                (8, None, 17.0 / 8.0),
            ]
        );
        assert!(close(rc.max_coverage, 8.0 / 11.0));
        let aurc =
            (1.0 * 1.0 + 2.0 * 7.0 / 3.0 + 1.0 * 7.0 / 4.0 + 2.0 * 13.0 / 6.0 + 2.0 * 17.0 / 8.0)
                / 11.0;
        assert!(close(rc.aurc.unwrap(), aurc));
        // 80 % of 11 is 8.8 queries: never reached; nor 90 %.
        assert_eq!((rc.at_80, rc.at_90), (None, None));
        assert!(rc.points.iter().all(|p| p.accuracy.is_none()));

        // Without abstentions, the 80 % point is the first step covering 8 of 10.
        let rc = rsm_risk_coverage(&queries[..6]);
        assert_eq!(rc.at_80.unwrap().accepted, 6);
        assert_eq!(rc.at_90.unwrap().accepted, 6);
        let pick = [0, 1, 2, 3, 0].map(|i| queries[i].clone());
        let rc = rsm_risk_coverage(&pick);
        assert_eq!(rc.at_80.unwrap().accepted, 4);
        assert_eq!(rc.at_90.unwrap().accepted, 5);
    }

    #[test]
    fn short_risk_is_the_top1_error_rate() {
        let query = |truth: &str, answer: Option<&str>, confidence, abstained| ShortQuery {
            record_id: "q".into(),
            product_id: truth.into(),
            video: None,
            scores: answer
                .map(|a| BTreeMap::from([(a.to_owned(), 1.0)]))
                .unwrap_or_default(),
            confidence,
            abstained,
        };
        let queries = [
            query("a", Some("a"), Some(3.0), false),
            query("a", Some("b"), Some(2.0), false),
            query("b", Some("b"), Some(1.0), false),
            query("b", Some("b"), Some(9.0), true),
            query("b", None, Some(9.0), false),
        ];
        let rc = short_risk_coverage(&queries);
        let steps: Vec<(usize, f64, Option<f64>)> = rc
            .points
            .iter()
            .map(|p| (p.accepted, p.risk, p.accuracy))
            .collect();
        assert_eq!(
            steps,
            [
                (1, 0.0, Some(1.0)),
                (2, 0.5, Some(0.5)),
                (3, 1.0 / 3.0, Some(2.0 / 3.0))
            ]
        );
        assert_eq!((rc.abstained, rc.without_prediction), (1, 1));
        assert!(close(rc.aurc.unwrap(), (0.0 + 0.5 + 1.0 / 3.0) / 5.0));
        assert!(close(rc.max_coverage, 0.6));

        let empty = short_risk_coverage(&[]);
        assert_eq!(
            (empty.aurc, empty.at_80, empty.max_coverage),
            (None, None, 0.0)
        );
    }
}
