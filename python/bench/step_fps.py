"""Frames per second of ``Tracker.step`` called from Python against the Rust
tracker's own, on the same detections (issue 26: within 10 %).

The Rust number is ``fps_tracker`` of ``track run --json``: frames over the
time spent in ``Tracker::step`` alone (no reading, no writing). The Python
number is frames over the wall time of the loop that calls
``tracker.step(frame, boxes, keypoints)`` with numpy arrays made
beforehand: conversion of the arrays, the frame's checks and preparation,
the step, and the result array. Rounds alternate between the two and the
medians are compared.

    pip install .            # the wheel as users get it (release profile)
    python python/bench/step_fps.py --track target/release/track [--rounds 15]

CMC2 (FairMOT boxes, ``data/``) always; Shelf (OpenPose BODY_25, through
``track convert`` to JSON Lines) when ``../shared`` has it.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "python" / "tests"))

import track  # noqa: E402
from frames import det_txt_frames, jsonl_frames  # noqa: E402


def rust_fps(binary: Path, config: Path, out: Path) -> float:
    done = subprocess.run(
        [str(binary), "run", "--config", str(config), "--json", "-q",
         "--tracks", str(out / "t.csv"), "--poses", str(out / "p.csv")],
        capture_output=True, text=True, check=True,
    )
    return json.loads(done.stdout)["fps_tracker"]


def python_fps(config: Path, frames) -> float:
    tracker = track.Tracker.from_config(config)
    t0 = time.perf_counter()
    for n, boxes, keypoints in frames:
        tracker.step(n, boxes, keypoints or None)
    return len(frames) / (time.perf_counter() - t0)


def sequences(binary: Path, tmp: Path):
    cmc2 = ROOT / "configs" / "cmc2.toml"
    names = [f"Cam_{k}" for k in range(1, 5)]
    det = ROOT / "data" / "cmc" / "CMC2" / "det_fairmot"
    yield "CMC2", cmc2, det_txt_frames([det / f"{n}.txt" for n in names], names)
    shelf = ROOT / "configs" / "shelf.toml"
    if not (ROOT.parent / "shared" / "data" / "shelf").exists():
        print("Shelf: skipped, ../shared/data/shelf not found")
        return
    converted = tmp / "shelf.jsonl"
    subprocess.run([str(binary), "convert", "--config", str(shelf), "--out",
                    str(converted), "-q"], check=True)
    # The converted file is the config's input as the tracker sees it.
    yield "Shelf", shelf, list(jsonl_frames(converted))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--track", type=Path, default=ROOT / "target" / "release" / "track")
    ap.add_argument("--rounds", type=int, default=15)
    args = ap.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, "
          f"python {platform.python_version()}, track {track.__version__}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for name, config, frames in sequences(args.track, tmp):
            rust, py = [], []
            for _ in range(args.rounds):
                rust.append(rust_fps(args.track, config, tmp))
                py.append(python_fps(config, frames))
            r, p = statistics.median(rust), statistics.median(py)
            # Each round's two runs are seconds apart: their ratio suffers
            # less from the machine's changing load than the medians do.
            paired = statistics.median(q / s for q, s in zip(py, rust))
            print(f"{name}: {len(frames)} frames; Rust tracker {r:.0f} frames/s "
                  f"(best {max(rust):.0f}), Python Tracker.step {p:.0f} frames/s "
                  f"(best {max(py):.0f}): {100 * (p / r - 1):+.1f} % (medians of {args.rounds}), "
                  f"{100 * (max(py) / max(rust) - 1):+.1f} % (best), "
                  f"{100 * (paired - 1):+.1f} % (median of the rounds' ratios); "
                  f"load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
