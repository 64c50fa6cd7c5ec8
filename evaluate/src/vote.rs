//! Sequential-frame voting (the source's Table 5, benchmark `short30-vf-vote`): a video is
//! classified by the majority vote of the top-1 answers of its first N frames.
//!
//! Conventions this module fixes:
//!
//! - **First N.** A video's frames are taken in frame-index order (ties, which an export never
//!   has, by record id); a video with fewer than N frames votes with all of them.
//! - **Votes.** A frame votes with its top-1 answer ([`crate::short`]'s rule, ties to the
//!   lowest product id); a frame without an answer does not vote. The most votes win, ties to
//!   the lowest product id. A video none of whose first N frames voted is wrong, and so is a
//!   video whose frames disagree on their ground truth.
//! - **Per product.** A video belongs to the product of its ground truth (its first frame's).
//!   The accuracy is the product's videos classified right ÷ its videos, and `std` the
//!   population standard deviation across those videos of 1 (right) or 0 (wrong):
//!   √(a(1 − a)), as Table 5 prints it (85.7 beside 35.0). `single_frame` is the share of the
//!   product's frames whose top-1 answer is right (every frame, not only the first N).
//! - **Pooled.** `accuracy` is right videos ÷ videos over all products; `mean_accuracy` the
//!   mean of the per-product accuracies.

use std::collections::{BTreeMap, BTreeSet};

use serde::Serialize;

/// The numbers of frames voted on, as Table 5 reports them.
pub const VOTE_FRAMES: [usize; 5] = [10, 30, 50, 70, 90];

/// One video frame with its top-1 answer.
#[derive(Debug, Clone, PartialEq)]
pub struct VoteFrame {
    pub record_id: String,
    pub video: String,
    pub frame_index: u64,
    /// Ground truth.
    pub product_id: String,
    /// The frame's top-1 answer; `None` when it has no score (or abstained).
    pub answer: Option<String>,
}

/// One product's videos at one N.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProductVote {
    pub videos: usize,
    pub right: usize,
    pub accuracy: f64,
    /// Population std across the product's videos of right (1) / wrong (0).
    pub std: f64,
}

/// Every video voted with its first `frames` frames.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VoteAt {
    pub frames: usize,
    pub videos: usize,
    /// Right videos ÷ videos; `None` without videos.
    pub accuracy: Option<f64>,
    /// Mean of the per-product accuracies.
    pub mean_accuracy: Option<f64>,
    pub products: BTreeMap<String, ProductVote>,
}

/// Sequential-frame voting figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VoteScores {
    pub videos: usize,
    pub frames: usize,
    /// Per product, the share of its frames whose top-1 answer is right (Table 5's "single").
    pub single_frame: BTreeMap<String, f64>,
    /// One entry per N of [`VOTE_FRAMES`], in that order.
    pub by_frames: Vec<VoteAt>,
}

/// Scores the frames by sequential voting at each N of `counts`.
pub fn score_votes(frames: &[VoteFrame], counts: &[usize]) -> VoteScores {
    let mut videos: BTreeMap<&str, Vec<&VoteFrame>> = BTreeMap::new();
    for frame in frames {
        videos.entry(frame.video.as_str()).or_default().push(frame);
    }
    for list in videos.values_mut() {
        list.sort_by(|a, b| {
            a.frame_index
                .cmp(&b.frame_index)
                .then_with(|| a.record_id.cmp(&b.record_id))
        });
    }
    let mut single: BTreeMap<String, (usize, usize)> = BTreeMap::new();
    for frame in frames {
        let entry = single.entry(frame.product_id.clone()).or_default();
        entry.0 += 1;
        entry.1 += usize::from(frame.answer.as_deref() == Some(frame.product_id.as_str()));
    }
    let by_frames = counts
        .iter()
        .map(|&n| {
            let mut products: BTreeMap<String, (usize, usize)> = BTreeMap::new();
            for list in videos.values() {
                let truth = &list[0].product_id;
                let first = &list[..n.min(list.len())];
                let truths: BTreeSet<&str> = list.iter().map(|f| f.product_id.as_str()).collect();
                let right = truths.len() == 1 && majority(first) == Some(truth.as_str());
                let entry = products.entry(truth.clone()).or_default();
                entry.0 += 1;
                entry.1 += usize::from(right);
            }
            let total: usize = products.values().map(|p| p.0).sum();
            let right: usize = products.values().map(|p| p.1).sum();
            let products: BTreeMap<String, ProductVote> = products
                .into_iter()
                .map(|(product, (videos, right))| {
                    let accuracy = right as f64 / videos as f64;
                    let vote = ProductVote {
                        videos,
                        right,
                        accuracy,
                        std: (accuracy * (1.0 - accuracy)).max(0.0).sqrt(),
                    };
                    (product, vote)
                })
                .collect();
            let accuracies: Vec<f64> = products.values().map(|p| p.accuracy).collect();
            VoteAt {
                frames: n,
                videos: total,
                accuracy: (total > 0).then(|| right as f64 / total as f64),
                mean_accuracy: (!accuracies.is_empty())
                    .then(|| accuracies.iter().sum::<f64>() / accuracies.len() as f64),
                products,
            }
        })
        .collect();
    VoteScores {
        videos: videos.len(),
        frames: frames.len(),
        single_frame: single
            .into_iter()
            .map(|(product, (n, right))| (product, right as f64 / n as f64))
            .collect(),
        by_frames,
    }
}

/// The most voted answer among the frames, ties to the lowest product id.
fn majority<'a>(frames: &[&'a VoteFrame]) -> Option<&'a str> {
    let mut votes: BTreeMap<&str, usize> = BTreeMap::new();
    for frame in frames {
        if let Some(answer) = &frame.answer {
            *votes.entry(answer.as_str()).or_default() += 1;
        }
    }
    let mut winner: Option<(&str, usize)> = None;
    // Ascending ids: on equal counts the lower id, met first, is kept.
    for (product, count) in votes {
        if winner.is_none_or(|(_, best)| count > best) {
            winner = Some((product, count));
        }
    }
    winner.map(|(product, _)| product)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(video: &str, index: u64, truth: &str, answer: Option<&str>) -> VoteFrame {
        VoteFrame {
            record_id: format!("{video}#{index:06}"),
            video: video.into(),
            frame_index: index,
            product_id: truth.into(),
            answer: answer.map(str::to_owned),
        }
    }

    #[test]
    fn the_first_frames_vote_and_ties_go_to_the_lowest_id() {
        let frames = vec![
            // a: the first two say prd002, the rest prd001.
            frame("a", 3, "prd001", Some("prd001")),
            frame("a", 0, "prd001", Some("prd002")),
            frame("a", 1, "prd001", Some("prd002")),
            frame("a", 2, "prd001", Some("prd001")),
            frame("a", 4, "prd001", Some("prd001")),
            // b: a tie between prd001 and prd003 goes to prd001; one frame does not vote.
            frame("b", 0, "prd001", Some("prd003")),
            frame("b", 1, "prd001", None),
            frame("b", 2, "prd001", Some("prd001")),
            // c: no vote at all.
            frame("c", 0, "prd002", None),
        ];
        let scores = score_votes(&frames, &[2, 3, 10]);
        assert_eq!(scores.videos, 3);
        let at = |k: usize, product: &str| &scores.by_frames[k].products[product];
        // N = 2: a → prd002, b → prd003 (its second frame does not vote): both wrong.
        assert_eq!((at(0, "prd001").right, at(0, "prd001").videos), (0, 2));
        assert_eq!(at(0, "prd001").std, 0.0);
        // N = 3: a → prd002; b → a tie of prd003 and prd001 → prd001, right.
        assert_eq!(at(1, "prd001").right, 1);
        assert!((at(1, "prd001").std - 0.5).abs() < 1e-12);
        // N = 10: every frame; a → prd001 three to two.
        assert_eq!(at(2, "prd001").right, 2);
        assert_eq!(at(2, "prd001").std, 0.0);
        assert_eq!(at(2, "prd002").right, 0);
        assert_eq!(scores.by_frames[2].accuracy, Some(2.0 / 3.0));
        assert_eq!(scores.by_frames[2].mean_accuracy, Some(0.5));
        assert_eq!(scores.single_frame["prd001"], 4.0 / 8.0);
        assert_eq!(scores.single_frame["prd002"], 0.0);
    }
}
