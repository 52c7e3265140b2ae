"""Frames per second of ``Tracker.step`` called from Python against the Rust
tracker's own, on the same detections (issue 26: within 10 %).

The Rust number is ``fps_tracker`` of ``track run --json``: frames over the
time spent in ``Tracker::step`` alone (no reading, no writing). The Python
number is frames over the wall time of the loop that calls
``tracker.step(frame, boxes, keypoints)`` with numpy arrays made
beforehand: conversion of the arrays, the frame's checks and preparation,
the step, and the result array: more work than ``fps_tracker`` times
(its run checks and prepares each frame outside the timed step), so the
comparison is against Python. Rounds alternate between the two and the
medians are compared. Each ``track run`` is a new process, its heap and
caches cold; with ``--fresh`` each Python round is one too (a new
interpreter that loads the frames, then steps them), else the rounds share
this interpreter, whose heap is warm after the first.

Like with like, each Python round also gives the tracker's own
``fps_tracker``: frames over ``Tracker.tracker_seconds``, the step timed as
``track run`` times it. Against the command line's it shows how the step
itself fares in the Python process (same code, same timer); the loop
against it, what the Python path costs (conversion, checks, the call).

    pip install .            # the wheel as users get it (release profile)
    python python/bench/step_fps.py --track target/release/track [--rounds 15] [--fresh]

Per sequence it prints the medians, the best rounds, the median of the
rounds' ratios, and how busy the machine was meanwhile: the load average
and, on Linux, the share of CPU time the other processes took while the
rounds ran (``/proc/stat``: the time neither idle nor this benchmark's).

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


def python_fps(config: Path, frames) -> tuple[float, float]:
    """Frames per second of the loop, and of the tracker's step in it
    (``tracker_seconds``)."""
    tracker = track.Tracker.from_config(config)
    t0 = time.perf_counter()
    for n, boxes, keypoints in frames:
        tracker.step(n, boxes, keypoints or None)
    loop = time.perf_counter() - t0
    return len(frames) / loop, len(frames) / tracker.tracker_seconds


def fresh_python_fps(config: Path, source: Path) -> tuple[float, float]:
    """``python_fps`` in a new interpreter (``--one``)."""
    done = subprocess.run(
        [sys.executable, __file__, "--one", str(config), str(source)],
        capture_output=True, text=True, check=True,
    )
    loop, step = done.stdout.split()
    return float(loop), float(step)


def load(config: Path, source: Path):
    """The frames of ``source``: the converted JSON Lines of a config, or
    a folder of ``Cam_k.txt`` (CMC)."""
    if source.suffix == ".jsonl":
        return list(jsonl_frames(source))
    names = [f"Cam_{k}" for k in range(1, 5)]
    return det_txt_frames([source / f"{n}.txt" for n in names], names)


def cpu_ticks():
    """(busy, total) CPU ticks of the machine so far, and this process's
    and its children's (``None`` off Linux)."""
    try:
        with open("/proc/stat") as f:
            ticks = [int(v) for v in f.readline().split()[1:]]
    except OSError:
        return None
    own = os.times()
    hz = os.sysconf("SC_CLK_TCK")
    mine = (own.user + own.system + own.children_user + own.children_system) * hz
    # idle and iowait are not busy.
    return sum(ticks) - ticks[3] - ticks[4], sum(ticks), mine


def others_share(before, after) -> str:
    if before is None or after is None:
        return ""
    busy, total, mine = (b - a for a, b in zip(before, after))
    return f", other processes {100 * max(busy - mine, 0) / max(total, 1):.0f} % of the CPU time"


def sequences(binary: Path, tmp: Path):
    """(name, config, the frames' source) per sequence."""
    yield "CMC2", ROOT / "configs" / "cmc2.toml", ROOT / "data" / "cmc" / "CMC2" / "det_fairmot"
    shelf = ROOT / "configs" / "shelf.toml"
    if not (ROOT.parent / "shared" / "data" / "shelf").exists():
        print("Shelf: skipped, ../shared/data/shelf not found")
        return
    converted = tmp / "shelf.jsonl"
    subprocess.run([str(binary), "convert", "--config", str(shelf), "--out",
                    str(converted), "-q"], check=True)
    # The converted file is the config's input as the tracker sees it.
    yield "Shelf", shelf, converted


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--track", type=Path, default=ROOT / "target" / "release" / "track")
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--fresh", action="store_true",
                    help="each Python round in a new interpreter, as each track run is")
    ap.add_argument("--one", nargs=2, type=Path, metavar=("CONFIG", "SOURCE"),
                    help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        config, source = args.one
        print(*python_fps(config, load(config, source)))
        return
    print(f"machine: {platform.processor() or platform.machine()}, "
          f"python {platform.python_version()}, track {track.__version__}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for name, config, source in sequences(args.track, tmp):
            frames = load(config, source)
            rust, loop, step = [], [], []
            before = cpu_ticks()
            for _ in range(args.rounds):
                rust.append(rust_fps(args.track, config, tmp))
                fps = (fresh_python_fps(config, source) if args.fresh
                       else python_fps(config, frames))
                loop.append(fps[0])
                step.append(fps[1])
            others = others_share(before, cpu_ticks())
            med = statistics.median
            r, p, s = med(rust), med(loop), med(step)
            # Each round's runs are seconds apart: their ratio suffers less
            # from the machine's changing load than the medians do.
            paired = med(q / t for q, t in zip(loop, rust))
            print(f"{name}: {len(frames)} frames, {args.rounds} rounds"
                  f"{' (fresh interpreters)' if args.fresh else ''}; "
                  f"Rust fps_tracker {r:.0f} frames/s (best {max(rust):.0f}), "
                  f"Python loop of Tracker.step {p:.0f} frames/s (best {max(loop):.0f}): "
                  f"{100 * (p / r - 1):+.1f} % (medians), "
                  f"{100 * (max(loop) / max(rust) - 1):+.1f} % (best), "
                  f"{100 * (paired - 1):+.1f} % (median of the rounds' ratios)")
            print(f"    like with like: the step in Python (tracker_seconds) {s:.0f} frames/s, "
                  f"{100 * (med(t / q for t, q in zip(step, rust)) - 1):+.1f} % against "
                  f"fps_tracker; the loop against it {100 * (med(q / t for q, t in zip(loop, step)) - 1):+.1f} % "
                  f"(medians of the rounds' ratios); "
                  f"load average {os.getloadavg()[0]:.1f}{others}")

if __name__ == "__main__":
    main()
