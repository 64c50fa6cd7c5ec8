//! Path identification (benchmark `rsm-path-id`): which corridor a query frame comes from,
//! the database holding every corridor.
//!
//! Conventions this module fixes:
//!
//! - **Answer.** A query's answer is the corridor of the database frame it matched. A query
//!   without a match (none given, or an abstention) has no answer, and is wrong.
//! - **Correct-corridor rate** = queries whose answer is their own corridor ÷ all queries; per
//!   corridor the same over that corridor's queries. `confusion` counts, per true corridor, the
//!   answers given (`none` for no answer).
//! - The position error when the corridor is right is scored by [`crate::rsm::score_rsm`] over
//!   those queries only (in `run`); in the usual RSM figures of the benchmark a wrong corridor
//!   counts as a failure.

use std::collections::BTreeMap;

use serde::Serialize;

/// One query: its corridor and the corridor of its match.
#[derive(Debug, Clone, PartialEq)]
pub struct PathQuery {
    pub corridor: String,
    pub answer: Option<String>,
}

impl PathQuery {
    pub fn is_right(&self) -> bool {
        self.answer.as_deref() == Some(self.corridor.as_str())
    }
}

/// The correct-corridor rate of a set of queries.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CorridorRate {
    pub queries: usize,
    pub right: usize,
    /// `right / queries`; `None` without queries.
    pub rate: Option<f64>,
}

impl CorridorRate {
    fn of<'a>(queries: impl Iterator<Item = &'a PathQuery>) -> Self {
        let (mut n, mut right) = (0, 0);
        for q in queries {
            n += 1;
            right += usize::from(q.is_right());
        }
        Self {
            queries: n,
            right,
            rate: (n > 0).then(|| right as f64 / n as f64),
        }
    }
}

/// Path-identification figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PathIdScores {
    pub queries: usize,
    /// Queries with an answer.
    pub answered: usize,
    pub right: usize,
    pub correct_corridor_rate: Option<f64>,
    pub by_corridor: BTreeMap<String, CorridorRate>,
    /// Per true corridor, how many queries were answered with each corridor (`none`: no
    /// answer).
    pub confusion: BTreeMap<String, BTreeMap<String, usize>>,
}

pub fn score_path_id(queries: &[PathQuery]) -> PathIdScores {
    let all = CorridorRate::of(queries.iter());
    let mut by: BTreeMap<&str, Vec<&PathQuery>> = BTreeMap::new();
    let mut confusion: BTreeMap<String, BTreeMap<String, usize>> = BTreeMap::new();
    for q in queries {
        by.entry(q.corridor.as_str()).or_default().push(q);
        *confusion
            .entry(q.corridor.clone())
            .or_default()
            .entry(q.answer.clone().unwrap_or_else(|| "none".into()))
            .or_default() += 1;
    }
    PathIdScores {
        queries: queries.len(),
        answered: queries.iter().filter(|q| q.answer.is_some()).count(),
        right: all.right,
        correct_corridor_rate: all.rate,
        by_corridor: by
            .into_iter()
            .map(|(c, qs)| (c.to_owned(), CorridorRate::of(qs.into_iter())))
            .collect(),
        confusion,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_count_a_missing_answer_as_wrong() {
        let q = |c: &str, a: Option<&str>| PathQuery {
            corridor: c.into(),
            answer: a.map(str::to_owned),
        };
        let scores = score_path_id(&[
            q("C1", Some("C1")),
            q("C1", Some("C2")),
            q("C2", None),
            q("C2", Some("C2")),
        ]);
        assert_eq!(scores.correct_corridor_rate, Some(0.5));
        assert_eq!(scores.answered, 3);
        assert_eq!(scores.by_corridor["C1"].rate, Some(0.5));
        assert_eq!(scores.confusion["C2"]["none"], 1);
        assert_eq!(scores.confusion["C1"]["C2"], 1);
        assert_eq!(score_path_id(&[]).correct_corridor_rate, None);
    }
}
