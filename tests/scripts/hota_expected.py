#!/usr/bin/env python3
"""Expected HOTA / DetA / AssA / LocA and MT / PT / ML / Frag for the MOT
fixtures in ../shared/fixtures/mot, computed with TrackEval and py-motmetrics
independently of the Rust code. Test-only: the Rust test
`tests/integration/eval_fixtures.rs::hota_fixture_scores_reproduce` reads the JSON this
script writes (tests/data/eval/hota_reference.json).

    python3 -m venv /tmp/hota-venv
    /tmp/hota-venv/bin/pip install trackeval==1.3.0 motmetrics==1.4.0
    # once: the small synthetic pair (seeded; committed, so not re-run)
    /tmp/hota-venv/bin/python tests/scripts/hota_expected.py --make-synthetic tests/data/eval
    /tmp/hota-venv/bin/python tests/scripts/hota_expected.py \
        ../shared/fixtures/mot tests/data/eval

It scores ../shared/fixtures/mot/gt.txt against each est_*.txt there
("fixtures") and tests/data/eval/synth_gt.txt against synth_est.txt
("synthetic": a pair made for non-trivial MT / PT / ML / Frag, with
trajectories tracked exactly 80 % and 20 % of their frames, gaps in the
ground truth, a switch and false positives), and writes
tests/data/eval/hota_reference.json.

Protocols (as `track eval`):
- giou:   d = 0.5 * (1 - GIoU) of the 3D boxes centre +- half, threshold T = 0.5
- ground: d = Euclidean (x, y) distance in metres, threshold T = 1.0
HOTA similarity of a pair: s = max(0, 1 - d / T), so s = max(0, GIoU) for the
giou protocol and TrackEval's euclidean similarity with zero_distance = T for
the ground protocol. HOTA, DetA, AssA are TrackEval's summaries (the mean over
alpha = 0.05, 0.10, ..., 0.95). `LocA` is TrackEval's summary (an alpha
without true positives counts as LocA = 1).

CLEAR events (for MT / PT / ML / Frag): pairs with d > T are not allowed
(NaN in the distance matrix given to motmetrics.MOTAccumulator.update), one
update per frame of gt | est. MT / PT / ML use the ratio (frames in which the
gt object is matched or switched) / (frames in which it exists), counted from
the MATCH / SWITCH / MISS events only: py-motmetrics 1.4.0's own
`track_ratios` also counts its extra TRANSFER / ASCEND / MIGRATE events in
both numerator and denominator; that variant is written too (`*_motmetrics`).
Frag is py-motmetrics' `num_fragmentations`.
"""

import json
import os
import sys

import numpy as np

import motmetrics
import trackeval
from trackeval.metrics import HOTA

THRESHOLDS = {"giou": 0.5, "ground": 1.0}


def read_mot(path):
    """Rows (frame, id, centre[3], half[3]) of the MOT world layout."""
    rows = []
    with open(path) as f:
        for line in f:
            v = line.split()
            if not v:
                continue
            rows.append((int(float(v[0])), int(float(v[1])),
                         np.array([float(x) for x in v[7:10]]),
                         np.array([float(x) for x in v[10:13]])))
    return rows


def giou_distance(ca, ha, cb, hb):
    a0, a1 = ca - ha, ca + ha
    b0, b1 = cb - hb, cb + hb
    inter = np.prod(np.clip(np.minimum(a1, b1) - np.maximum(a0, b0), 0, None))
    hull = np.prod(np.maximum(a1, b1) - np.minimum(a0, b0))
    va, vb = np.prod(a1 - a0), np.prod(b1 - b0)
    union = va + vb - inter
    if hull <= 0:
        return 0.0
    iou = inter / union if union > 0 else 0.0
    return 0.5 * (1.0 - (iou - (hull - union) / hull))


def distance(name, a, b):
    if name == "giou":
        return giou_distance(a[2], a[3], b[2], b[3])
    return float(np.hypot(a[2][0] - b[2][0], a[2][1] - b[2][1]))


def by_frame(rows):
    out = {}
    for r in rows:
        out.setdefault(r[0], []).append(r)
    return out


def hota(gt, est, name):
    """TrackEval's HOTA on similarity max(0, 1 - d / T)."""
    thr = THRESHOLDS[name]
    g, e = by_frame(gt), by_frame(est)
    frames = sorted(set(g) | set(e))
    gt_index = {i: k for k, i in enumerate(dict.fromkeys(r[1] for r in gt))}
    est_index = {i: k for k, i in enumerate(dict.fromkeys(r[1] for r in est))}
    data = {"gt_ids": [], "tracker_ids": [], "similarity_scores": [],
            "num_gt_dets": len(gt), "num_tracker_dets": len(est),
            "num_gt_ids": len(gt_index), "num_tracker_ids": len(est_index),
            "num_timesteps": len(frames)}
    for t in frames:
        gs, es = g.get(t, []), e.get(t, [])
        sim = np.zeros((len(gs), len(es)))
        for i, a in enumerate(gs):
            for j, b in enumerate(es):
                sim[i, j] = max(0.0, 1.0 - distance(name, a, b) / thr)
        data["gt_ids"].append(np.array([gt_index[r[1]] for r in gs], dtype=int))
        data["tracker_ids"].append(np.array([est_index[r[1]] for r in es], dtype=int))
        data["similarity_scores"].append(sim)
    res = HOTA().eval_sequence(data)
    # TrackEval's summary: the mean over the 19 alpha thresholds.
    out = {k: 100.0 * float(np.mean(res[k])) for k in
           ["HOTA", "DetA", "AssA", "DetRe", "DetPr", "AssRe", "AssPr"]}
    out["LocA"] = 100.0 * float(np.mean(res["LocA"]))
    out["alphas_with_TP"] = int((res["HOTA_TP"] > 0).sum())
    return out


def clear(gt, est, name):
    """MT / PT / ML / Frag from py-motmetrics events."""
    thr = THRESHOLDS[name]
    g, e = by_frame(gt), by_frame(est)
    acc = motmetrics.MOTAccumulator(auto_id=False)
    for t in sorted(set(g) | set(e)):
        gs, es = g.get(t, []), e.get(t, [])
        d = np.full((len(gs), len(es)), np.nan)
        for i, a in enumerate(gs):
            for j, b in enumerate(es):
                v = distance(name, a, b)
                if v <= thr:
                    d[i, j] = v
        acc.update([r[1] for r in gs], [r[1] for r in es], d, frameid=t)
    mh = motmetrics.metrics.create()
    s = mh.compute(acc, metrics=["mostly_tracked", "partially_tracked",
                                 "mostly_lost", "num_fragmentations",
                                 "num_switches", "num_false_positives",
                                 "num_misses"], name="x")
    ev = acc.mot_events
    ev = ev[ev.Type.isin(["MATCH", "SWITCH", "MISS"])]
    present = ev.OId.value_counts()
    tracked = ev[ev.Type != "MISS"].OId.value_counts()
    ratio = (tracked.reindex(present.index).fillna(0.0) / present).to_numpy()
    mt = int((ratio >= 0.8).sum())
    ml = int((ratio < 0.2).sum())
    return {
        "MT": mt, "PT": int(len(ratio) - mt - ml), "ML": ml,
        "Frag": int(s["num_fragmentations"].iloc[0]),
        "MT_motmetrics": int(s["mostly_tracked"].iloc[0]),
        "PT_motmetrics": int(s["partially_tracked"].iloc[0]),
        "ML_motmetrics": int(s["mostly_lost"].iloc[0]),
        # Cross-checks against ../shared/fixtures/mot/expected.json.
        "IDs": int(s["num_switches"].iloc[0]),
        "FP": int(s["num_false_positives"].iloc[0]),
        "FN": int(s["num_misses"].iloc[0]),
    }


def write_mot(path, rows):
    with open(path, "w") as f:
        for frame, pid, c, h in sorted(rows, key=lambda r: (r[0], r[1])):
            f.write("%d %d -1 -1 -1 -1 -1 %.5f %.5f %.5f %.5f %.5f %.5f\n"
                    % (frame, pid, c[0], c[1], c[2], h[0], h[1], h[2]))


def make_synthetic(folder):
    """A seeded pair: 8 people on lanes 1.5 m apart over frames 1..60."""
    rng = np.random.RandomState(16)
    frames = range(1, 61)

    def truth(k, t):
        c = np.array([1.0 + 0.1 * t + 0.2 * np.sin(t / 7.0 + k), 1.5 * k, 0.8])
        return c, np.array([0.3, 0.3, 0.8])

    present = {k: list(frames) for k in range(1, 9)}
    present[5] = [t for t in frames if not 30 <= t <= 35]  # gap in the truth
    present[6] = list(range(20, 46))
    present[8] = list(range(1, 51))
    # gt id -> [(first, last, est id, offset)]: frames tracked by which id
    spans = {
        1: [(1, 60, 11, 0.0)],                                  # MT
        2: [(1, 9, 12, 0.0), (14, 24, 12, 0.0), (29, 39, 12, 0.0),
            (44, 60, 12, 0.0)],                                 # 48/60: MT, 3 frags
        3: [(1, 30, 13, 0.0), (31, 57, 23, 0.2)],               # switch, MT
        4: [(1, 10, 14, 0.0), (21, 30, 14, 0.0), (41, 50, 14, 0.0)],  # PT, 2 frags
        5: [(1, 50, 15, 0.0)],                                  # 44/54: MT, 0 frags
        6: [(20, 23, 16, 0.0)],                                 # 4/26: ML
        8: [(5, 9, 18, 0.0), (30, 34, 18, 0.0)],                # 10/50: PT, 1 frag
    }                                                           # 7: never, ML
    gt, est = [], []
    for k, ts in present.items():
        for t in ts:
            c, h = truth(k, t)
            gt.append((t, k, c, h))
            for first, last, eid, off in spans.get(k, []):
                if first <= t <= last:
                    ce = c + rng.normal(0, 0.03, 3) + np.array([off, 0, 0])
                    he = np.clip(h + rng.normal(0, 0.02, 3), 0.05, None)
                    est.append((t, eid, ce, he))
    for n, t in enumerate(sorted(rng.choice(list(frames), 15, replace=False))):
        c = np.array([rng.uniform(0, 8), rng.uniform(-1, 12), 0.8])
        est.append((int(t), 90 + n % 3, c, np.array([0.3, 0.3, 0.8])))
    os.makedirs(folder, exist_ok=True)
    write_mot(os.path.join(folder, "synth_gt.txt"), gt)
    write_mot(os.path.join(folder, "synth_est.txt"), est)


def score_files(folder, gt_name, est_names):
    gt = read_mot(os.path.join(folder, gt_name))
    out = {}
    for f in est_names:
        est = read_mot(os.path.join(folder, f))
        out[f] = {}
        for name in THRESHOLDS:
            r = hota(gt, est, name)
            r.update(clear(gt, est, name))
            out[f][name] = {k: (round(v, 6) if isinstance(v, float) else v) for k, v in r.items()}
    return out


def main():
    if sys.argv[1] == "--make-synthetic":
        make_synthetic(sys.argv[2])
        return
    fixtures, folder = sys.argv[1], sys.argv[2]
    files = sorted(f for f in os.listdir(fixtures) if f.startswith("est_") and f.endswith(".txt"))
    out = {"_how": (
        "tests/scripts/hota_expected.py with trackeval %s (HOTA().eval_sequence, mean over "
        "alpha 0.05..0.95) and motmetrics %s, numpy %s; "
        "similarity max(0, 1 - d / T); percentages 0-100; command: "
        "python tests/scripts/hota_expected.py ../shared/fixtures/mot tests/data/eval" % (
            getattr(trackeval, "__version__", "1.3.0"), motmetrics.__version__, np.__version__)),
        "thresholds": THRESHOLDS,
        "fixtures": score_files(fixtures, "gt.txt", files),
        "synthetic": score_files(folder, "synth_gt.txt", ["synth_est.txt"])}
    out_path = os.path.join(folder, "hota_reference.json")
    with open(out_path, "w") as fh:
        json.dump(out, fh, indent=1, sort_keys=True)
        fh.write("\n")
    print(json.dumps(out, indent=1, sort_keys=True))


if __name__ == "__main__":
    main()
