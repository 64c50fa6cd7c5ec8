"""Independent reference for the pinned metrics of SPEC section 6, for tests/golden.rs.

Reads the scenarios the Rust test generated (JSON), computes every figure from the definitions
with numpy and scikit-learn, and writes them (JSON) for the test to compare:

    python3 golden.py INPUT.json OUTPUT.json

Nothing here is shared with the Rust code except the bootstrap's generator (SplitMix64 with
Lemire's reduction), which is re-implemented below from its published definition, because the
bands are defined by its draws.
"""

import json
import re
import sys
import warnings
from collections import Counter, defaultdict

import numpy as np
from sklearn.metrics import (
    average_precision_score,
    balanced_accuracy_score,
    precision_recall_curve,
    recall_score,
)

MASK64 = (1 << 64) - 1
CDF_GRID = np.arange(1, 11) * 0.25


class SplitMix64:
    def __init__(self, seed):
        self.state = seed & MASK64

    def next_u64(self):
        self.state = (self.state + 0x9E3779B97F4A7C15) & MASK64
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK64
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK64
        return z ^ (z >> 31)

    def below(self, bound):
        product = self.next_u64() * bound
        if (product & MASK64) < bound:
            threshold = ((1 << 64) - bound) % bound
            while (product & MASK64) < threshold:
                product = self.next_u64() * bound
        return product >> 64


def opt(value):
    return None if value is None else float(value)


def rsm_figures(abs_error, failed, length):
    """abs_error: |e| with inf for failures; failed: bool mask; length: L per query."""
    estimated = abs_error[~failed]
    has = estimated.size > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        contribution = np.where(failed, 0.0, np.maximum(0.0, 1.0 - abs_error / length))
    return {
        "failures": int(failed.sum()),
        "mean": opt(np.mean(estimated)) if has else None,
        "std": opt(np.std(estimated)) if has else None,
        "median": opt(np.median(estimated)) if has else None,
        "max": opt(np.max(estimated)) if has else None,
        "cdf": [float(np.mean(abs_error <= x)) for x in CDF_GRID],
        "auc": float(np.mean(contribution)),
    }


def band(values):
    values = [v for v in values if v is not None]
    return [min(values), max(values)] if values else None


def rsm(scenario):
    queries = scenario["queries"]
    truth = np.array([q["truth_m"] for q in queries], dtype=float)
    failed = np.array([q["estimate_m"] is None for q in queries], dtype=bool)
    estimate = np.array(
        [np.nan if q["estimate_m"] is None else q["estimate_m"] for q in queries], dtype=float
    )
    length = np.array([q["corridor_length_m"] for q in queries], dtype=float)
    abs_error = np.where(failed, np.inf, np.abs(estimate - truth))
    result = rsm_figures(abs_error, failed, length)

    bootstrap = scenario["bootstrap"]
    runs = []
    generator = SplitMix64(bootstrap["seed"])
    for _ in range(bootstrap["runs"]):
        drawn = np.array([generator.below(len(queries)) for _ in range(bootstrap["size"])])
        runs.append(rsm_figures(abs_error[drawn], failed[drawn], length[drawn]))
    result["bands"] = {
        key: band([run[key] for run in runs]) for key in ("mean", "std", "median", "max", "auc")
    }
    result["bands"]["cdf"] = [band([run["cdf"][k] for run in runs]) for k in range(len(CDF_GRID))]
    # Table 9's form: the average over runs of each CDF point; Table 8's sigma as the spread
    # (population std) of the runs' means, over the runs that have a mean.
    result["bands"]["cdf_average"] = [
        float(np.mean([run["cdf"][k] for run in runs])) for k in range(len(CDF_GRID))
    ]
    means = np.array([run["mean"] for run in runs if run["mean"] is not None], dtype=float)
    result["bands"]["mean_average"] = float(np.mean(means)) if means.size else None
    result["bands"]["mean_std"] = float(np.std(means, ddof=0)) if means.size else None

    answered = ~failed & ~np.array([q["abstained"] for q in queries], dtype=bool)
    confidence = confidences(queries)
    result["risk_coverage"] = risk_coverage(
        np.where(answered, abs_error, 0.0), answered, confidence, queries, accuracy=False
    )
    return result


def confidences(queries):
    """The queries' confidences, -inf where none is given: such queries are accepted last."""
    return np.array(
        [-np.inf if q["confidence"] is None else q["confidence"] for q in queries], dtype=float
    )


def risk_coverage(loss, answered, confidence, queries, accuracy):
    """Accept the answered queries whose confidence is at least t, for each distinct t from the
    highest down; abstentions and unanswered queries are never accepted."""
    n = len(queries)
    abstained = np.array([q["abstained"] for q in queries], dtype=bool)
    points = []
    # np.unique merges -0.0 and +0.0 (they compare equal).
    for threshold in np.unique(confidence[answered])[::-1]:
        accepted = answered & (confidence >= threshold)
        k = int(accepted.sum())
        risk = float(np.mean(loss[accepted]))
        points.append(
            {
                "accepted": k,
                "coverage": k / n,
                "confidence": None if np.isneginf(threshold) else float(threshold),
                "risk": risk,
                "accuracy": float(np.mean(loss[accepted] == 0.0)) if accuracy else None,
            }
        )
    accepted_counts = np.array([0] + [p["accepted"] for p in points])
    risks = np.array([p["risk"] for p in points])
    aurc = float(np.sum(np.diff(accepted_counts) / n * risks)) if points else None

    def first_reaching(percent):
        for p in points:
            if p["accepted"] * 100 >= percent * n:
                return p
        return None

    return {
        "queries": n,
        "abstained": int(abstained.sum()),
        "without_prediction": int((~answered & ~abstained).sum()),
        "without_confidence": int((answered & np.isneginf(confidence)).sum()),
        "max_coverage": float(answered.sum() / n) if n else 0.0,
        "points": points,
        "aurc": aurc,
        "at_90": first_reaching(90),
        "at_80": first_reaching(80),
    }


def pr_points(positive, score):
    """(recall, precision) after each distinct threshold, highest first; -inf ranks last."""
    finite = score[np.isfinite(score)]
    # scikit-learn refuses infinite scores: a value below every finite one ranks the same.
    floor = (finite.min() if finite.size else 0.0) - 1.0
    score = np.where(np.isfinite(score), score, floor)
    precision, recall, _ = precision_recall_curve(positive, score, drop_intermediate=False)
    # scikit-learn lists the lowest threshold first and appends the point (recall 0,
    # precision 1), which is no threshold: drop it and put the highest threshold first.
    return recall[:-1][::-1], precision[:-1][::-1]


def check_points_against_sklearn(positive, score, recall, precision):
    """The points must give scikit-learn's (uninterpolated) average precision, and the VOC
    rules, which interpolate, can only be above it."""
    finite = score[np.isfinite(score)]
    floor = (finite.min() if finite.size else 0.0) - 1.0
    expected = average_precision_score(positive, np.where(np.isfinite(score), score, floor))
    steps = np.diff(np.concatenate(([0.0], recall)))
    uninterpolated = float(np.sum(steps * precision))
    if abs(uninterpolated - expected) > 1e-9:
        raise AssertionError(f"PR points give AP {uninterpolated}, scikit-learn {expected}")
    if ap_voc2010(recall, precision) < expected - 1e-12:
        raise AssertionError("interpolated AP below the uninterpolated one")


def ap_voc2010(recall, precision):
    # The VOC development kit's formulation: make precision monotone from the right, then sum
    # the rectangles where recall changes.
    mrec = np.concatenate(([0.0], recall, [1.0]))
    mpre = np.concatenate(([0.0], precision, [0.0]))
    for i in range(len(mpre) - 2, -1, -1):
        mpre[i] = max(mpre[i], mpre[i + 1])
    changes = np.where(mrec[1:] != mrec[:-1])[0]
    return float(np.sum((mrec[changes + 1] - mrec[changes]) * mpre[changes + 1]))


def ap_voc07(recall, precision):
    total = 0.0
    for r in np.arange(11) / 10.0:
        reached = precision[recall >= r]
        total += reached.max() if reached.size else 0.0
    return float(total / 11.0)


def top1(scores):
    if not scores:
        return None
    return sorted(scores.items(), key=lambda item: (-item[1], item[0]))[0][0]


def short(scenario):
    queries = scenario["queries"]
    products = sorted(set(scenario["products"]))
    truth = np.array([q["product_id"] for q in queries], dtype=object)
    answers = np.array([top1(q["scores"]) for q in queries], dtype=object)

    result = {"queries": len(queries)}
    for rule, ap_of in (("voc2010", ap_voc2010), ("voc07", ap_voc07)):
        aps, curves = {}, {}
        for product in products:
            positive = truth == product
            if not positive.any():
                aps[product] = None
                continue
            score = np.array(
                [q["scores"].get(product, -np.inf) for q in queries], dtype=float
            )
            recall, precision = pr_points(positive, score)
            check_points_against_sklearn(positive, score, recall, precision)
            aps[product] = ap_of(recall, precision)
            curves[product] = [[float(r), float(p)] for r, p in zip(recall, precision)]
        present = [v for v in aps.values() if v is not None]
        result[rule] = {
            "ap": aps,
            "curves": curves,
            "map": float(np.mean(present)) if present else None,
            "map_min": float(np.min(present)) if present else None,
            "map_max": float(np.max(present)) if present else None,
        }

    result["top1"] = float(np.mean(answers == truth)) if len(queries) else None

    one_vs_all = {}
    for product in products:
        positive = truth == product
        if not positive.any():
            one_vs_all[product] = None
            continue
        with warnings.catch_warnings():
            # With one class only (every query a positive) scikit-learn warns and averages the
            # recall of the classes present, which is the TPR alone.
            warnings.simplefilter("ignore")
            one_vs_all[product] = float(balanced_accuracy_score(positive, answers == product))
    present = [v for v in one_vs_all.values() if v is not None]
    top1_recall = {
        product: float(recall_score(truth == product, answers == product))
        if (truth == product).any()
        else None
        for product in products
    }
    recalls = [v for v in top1_recall.values() if v is not None]
    result["top1_recall"] = top1_recall
    result["top1_recall_min"] = float(np.min(recalls)) if recalls else None
    result["top1_recall_max"] = float(np.max(recalls)) if recalls else None
    result["top1_recall_mean"] = float(np.mean(recalls)) if recalls else None
    result["one_vs_all"] = one_vs_all
    result["one_vs_all_min"] = float(np.min(present)) if present else None
    result["one_vs_all_max"] = float(np.max(present)) if present else None
    result["one_vs_all_mean"] = float(np.mean(present)) if present else None

    frames = defaultdict(list)
    for query, answer in zip(queries, answers):
        if query["video"] is not None:
            frames[query["video"]].append((query["product_id"], answer))
    right = 0
    for video_frames in frames.values():
        truths = {t for t, _ in video_frames}
        votes = Counter(a for _, a in video_frames if a is not None)
        if not votes or len(truths) != 1:
            continue
        winner = sorted(votes.items(), key=lambda item: (-item[1], item[0]))[0][0]
        right += winner in truths
    result["videos"] = len(frames)
    result["video_vote"] = right / len(frames) if frames else None

    abstained = np.array([q["abstained"] for q in queries], dtype=bool)
    answered = np.array([a is not None for a in answers], dtype=bool) & ~abstained
    wrong = np.array([0.0 if a == t else 1.0 for a, t in zip(answers, truth)])
    result["risk_coverage"] = risk_coverage(
        wrong, answered, confidences(queries), queries, accuracy=True
    )
    return result


def votes(scenario):
    """Sequential-frame voting: each video classified by the most common top-1 answer of its
    first N frames by frame index (ties to the lowest product id), per product and N."""
    queries = scenario["queries"]
    frames = defaultdict(list)
    for query, index in zip(queries, scenario["frame_indices"]):
        if query["video"] is None:
            continue
        frames[query["video"]].append((index, query["product_id"], top1(query["scores"])))
    single = defaultdict(list)
    for video_frames in frames.values():
        for _, truth, answer in video_frames:
            single[truth].append(answer == truth)
    result = {
        "videos": len(frames),
        "frames": sum(len(f) for f in frames.values()),
        "single_frame": {p: float(np.mean(v)) for p, v in single.items()},
        "by_frames": [],
    }
    for n in scenario["vote_frames"]:
        outcomes = defaultdict(list)
        for video_frames in frames.values():
            ordered = sorted(video_frames)
            truth = ordered[0][1]
            counts = Counter(a for _, _, a in ordered[:n] if a is not None)
            right = False
            if counts and len({t for _, t, _ in ordered}) == 1:
                best = max(counts.values())
                right = min(p for p, c in counts.items() if c == best) == truth
            outcomes[truth].append(1.0 if right else 0.0)
        products = {
            p: {
                "videos": len(v),
                "right": int(sum(v)),
                "accuracy": float(np.mean(v)),
                "std": float(np.std(v)),
            }
            for p, v in outcomes.items()
        }
        every = [x for v in outcomes.values() for x in v]
        result["by_frames"].append(
            {
                "frames": n,
                "videos": len(every),
                "accuracy": float(np.mean(every)) if every else None,
                "mean_accuracy": float(np.mean([p["accuracy"] for p in products.values()]))
                if products
                else None,
                "products": products,
            }
        )
    return result


def path_id(queries):
    """Path identification: the share of queries answered with their own corridor."""
    truth = np.array([q["corridor"] for q in queries], dtype=object)
    answer = np.array([q["answer"] for q in queries], dtype=object)
    right = truth == answer
    confusion = defaultdict(Counter)
    for t, a in zip(truth, answer):
        confusion[t]["none" if a is None else a] += 1
    return {
        "queries": len(queries),
        "answered": int(sum(a is not None for a in answer)),
        "right": int(right.sum()),
        "correct_corridor_rate": float(right.mean()) if len(queries) else None,
        "by_corridor": {
            c: {"queries": int((truth == c).sum()), "rate": float(right[truth == c].mean())}
            for c in set(truth)
        },
        "confusion": {t: dict(c) for t, c in confusion.items()},
    }


def device_key(device):
    """A device's fold name: lower-case ASCII letters and digits, every other run of characters
    one hyphen, none at the ends; "unknown" when nothing is left."""
    return re.sub(r"[^a-z0-9]+", "-", device.strip().lower()).strip("-") or "unknown"


def with_devices(scenario, figures_of):
    """The figures of all the queries, and under "by_device" those of each device's queries
    (in their order), every other input kept."""
    result = figures_of(scenario)
    groups = defaultdict(list)
    for query, device in zip(scenario["queries"], scenario["devices"]):
        groups[device_key(device)].append(query)
    result["by_device"] = {
        key: figures_of({**scenario, "queries": queries}) for key, queries in groups.items()
    }
    return result


def main():
    with open(sys.argv[1], encoding="utf-8") as source:
        scenarios = json.load(source)
    output = []
    for scenario in scenarios:
        output.append(
            {
                "name": scenario["name"],
                "rsm": with_devices(scenario["rsm"], rsm),
                "short": {
                    **with_devices(scenario["short"], short),
                    "votes": votes(scenario["short"]),
                },
                "path_id": path_id(scenario["path_id"]),
            }
        )
    with open(sys.argv[2], "w", encoding="utf-8") as sink:
        json.dump(output, sink)


if __name__ == "__main__":
    main()
