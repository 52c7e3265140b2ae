#!/usr/bin/env python3
"""Independent scorer for `track eval-pose --protocol generic` (test only).

Computes, from the two CSV files alone, the scores that
`tests/integration/eval_fixtures.rs` checks the Rust evaluator against:
AP, recall and precision at 25..150 mm (VoxelPose's AP@K evaluation),
false positives per frame, MPJPE and PCK of the per-frame optimal matching,
IDF1 and ID switches. The definitions are those of `src/eval/pose_match.rs`:

- a pose is the joints listed for one (frame, id); the distance of two poses
  is the mean Euclidean joint error over the joints both list (none: no
  distance); frames are those of the ground truth, estimates elsewhere are
  ignored;
- AP@K: each estimate takes the closest true pose of its frame; estimates
  sorted by descending number of observed joints (stable: frame, then id);
  a true positive has distance < K and a closest truth not yet taken;
  precision made non-increasing from the right, AP = sum of recall steps
  times precision; recall / precision = final TP over truths / estimates;
- matching per frame: scipy's linear_sum_assignment on the distances, pairs
  above `match_mm` (or without distance) forbidden, maximum number of pairs
  first; FP = unmatched estimates, MPJPE = mean distance of matched pairs,
  PCK = true joints whose matched estimate joint is within `pck_mm`, over
  all true joints;
- IDF1 from the identity assignment that maximises the frames in which a
  true and an estimated id are within `match_mm`; an ID switch is a truth
  matched to another estimated id than at its previous match.

Usage (numpy and scipy in a venv):
    python3 -m venv /tmp/venv && /tmp/venv/bin/pip install numpy scipy
    /tmp/venv/bin/python tests/scripts/pose_ap_expected.py NAME GT EST [...]
prints one JSON object: how it was made, and per NAME the two paths and
their scores.
"""

import csv
import json
import sys
from collections import defaultdict

import numpy as np
from scipy.optimize import linear_sum_assignment

THRESHOLDS_MM = [25, 50, 75, 100, 125, 150]
MATCH_MM = 500.0
PCK_MM = 150.0
FORBIDDEN = 1.0e6


def load(path):
    """{frame: {id: (joints dict j -> xyz array, observed count)}}."""
    poses = defaultdict(dict)
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        key = "actor" if "actor" in reader.fieldnames else "id"
        for row in reader:
            frame, pid = int(row["frame"]), int(row[key])
            joints, observed = poses[frame].setdefault(pid, ({}, {}))
            j = int(row["joint"])
            joints[j] = np.array([float(row[c]) for c in "xyz"])
            observed[j] = row.get("observed", "1") == "1"
    return {
        frame: {pid: (j, sum(o.values())) for pid, (j, o) in by_id.items()}
        for frame, by_id in poses.items()
    }


def distance(a, b):
    common = sorted(set(a) & set(b))
    if not common:
        return np.inf
    return float(np.mean([np.linalg.norm(a[j] - b[j]) for j in common]))


def score(gt_path, est_path):
    gt, est = load(gt_path), load(est_path)
    ranked = []  # (observed joints, closest distance mm, global truth index)
    n_truth = n_est = matched = fp = 0
    error_sum = 0.0
    joints_total = joints_found = 0
    last, switches = {}, 0
    together = defaultdict(int)
    truth_frames, est_frames = defaultdict(int), defaultdict(int)
    for frame in sorted(gt):
        truths = sorted(gt[frame].items())
        estimates = sorted(est.get(frame, {}).items())
        d = np.array(
            [[distance(e[0], t[0]) for _, t in truths] for _, e in estimates]
        ).reshape(len(estimates), len(truths))
        for i, (eid, (_, observed)) in enumerate(estimates):
            j = int(np.argmin(d[i])) if np.isfinite(d[i]).any() else 0
            ranked.append((observed, 1000.0 * d[i, j], n_truth + j))
            est_frames[eid] += 1
        for tid, (joints, _) in truths:
            truth_frames[tid] += 1
            joints_total += len(joints)
        ok = d <= MATCH_MM / 1000.0
        for i, j in zip(*np.nonzero(ok)):
            together[(truths[j][0], estimates[i][0])] += 1
        if len(estimates) and len(truths):
            rows, cols = linear_sum_assignment(np.where(ok, d, FORBIDDEN))
            pairs = [(i, j) for i, j in zip(rows, cols) if ok[i, j]]
        else:
            pairs = []
        for i, j in pairs:
            (eid, (ejoints, _)), (tid, (tjoints, _)) = estimates[i], truths[j]
            matched += 1
            error_sum += d[i, j]
            joints_found += sum(
                1
                for k in tjoints
                if k in ejoints
                and np.linalg.norm(tjoints[k] - ejoints[k]) <= PCK_MM / 1000.0
            )
            if tid in last and last[tid] != eid:
                switches += 1
            last[tid] = eid
        fp += len(estimates) - len(pairs)
        n_truth += len(truths)
        n_est += len(estimates)

    # Stable sort on descending score only (Python's sort is stable).
    ranked.sort(key=lambda r: -r[0])
    aps, recalls, precisions = {}, {}, {}
    for k in THRESHOLDS_MM:
        taken = set()
        hits = []
        for _, dist_mm, truth in ranked:
            hit = dist_mm < k and truth not in taken
            if hit:
                taken.add(truth)
            hits.append(hit)
        tp = np.cumsum(hits)
        recall = tp / n_truth
        precision = tp / np.arange(1, len(ranked) + 1)
        precision = np.maximum.accumulate(precision[::-1])[::-1]
        steps = np.diff(np.concatenate(([0.0], recall)))
        aps[str(k)] = 100.0 * float(np.sum(steps * precision))
        final = int(tp[-1]) if len(tp) else 0
        recalls[str(k)] = 100.0 * final / n_truth
        precisions[str(k)] = 100.0 * final / len(ranked) if ranked else None

    tids, eids = sorted(truth_frames), sorted(est_frames)
    counts = np.array([[together[(t, e)] for e in eids] for t in tids], float)
    counts = counts.reshape(len(tids), len(eids))
    rows, cols = linear_sum_assignment(-counts)
    idtp = float(counts[rows, cols].sum())
    return {
        "frames": len(gt),
        "gt_poses": n_truth,
        "est_poses": n_est,
        "matched": matched,
        "fp": fp,
        "fn": n_truth - matched,
        "fp_per_frame": fp / len(gt),
        "mpjpe_mm": 1000.0 * error_sum / matched if matched else None,
        "pck": 100.0 * joints_found / joints_total,
        "ap": aps,
        "map": float(np.mean(list(aps.values()))),
        "recall": recalls,
        "mar": float(np.mean(list(recalls.values()))),
        "precision": precisions,
        "idf1": 100.0 * 2 * idtp / (n_truth + n_est),
        "idp": 100.0 * idtp / n_est,
        "idr": 100.0 * idtp / n_truth,
        "id_switches": switches,
    }


HOW = (
    "Written by tests/scripts/pose_ap_expected.py (numpy, scipy "
    "linear_sum_assignment), independently of the Rust evaluator, run from the "
    "crate root as: python tests/scripts/pose_ap_expected.py "
    "small tests/data/eval/pose_gt_small.csv tests/data/eval/pose_est_small.csv "
    "shelf_est_shelf15 ../shared/data/shelf/gt_pose3d.csv "
    "../shared/fixtures/pose/est_shelf15.csv > tests/data/eval/pose_ap_reference.json. "
    "Protocol generic (joint index to joint index), match 500 mm, PCK 150 mm; "
    "percentages 0-100, MPJPE in mm. tests/integration/eval_fixtures.rs reproduces every "
    "number to 0.01 and the counts exactly. tests/data/eval/pose_*_small.csv "
    "are hand-made: 5 frames, 3 actors of 4 joints; an identity switch, a "
    "duplicate, far and near (600 mm) false positives, joints missing on both "
    "sides, an estimate in a frame without ground truth."
)


def main(argv):
    if not argv or len(argv) % 3:
        sys.exit(__doc__)
    cases = {}
    for name, gt_path, est_path in zip(argv[::3], argv[1::3], argv[2::3]):
        cases[name] = {
            "gt": gt_path,
            "est": est_path,
            "scores": score(gt_path, est_path),
        }
    json.dump({"how": HOW, "cases": cases}, sys.stdout, indent=1)
    print()


if __name__ == "__main__":
    main(sys.argv[1:])
