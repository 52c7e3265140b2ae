"""One sequence stepped once through ``Tracker.step``, for counting
instructions (issue 26: the Python path within 10 % of the Rust tracker).

Run under callgrind, the inclusive instructions of the native
``Tracker.step`` (or of CPython's call of it, minus those of a run with
``--load-only``) against those of the Rust ``Tracker::step`` in ``track
run`` on the same config are the overhead of the Python path.
``python/bench/instructions.sh`` does all of that and prints the table of
docs/benchmarks.md.

    python python/bench/step_count.py cmc2 [--load-only]
    python python/bench/step_count.py shelf --jsonl shelf.jsonl [--load-only]

``--jsonl``: Shelf converted by ``track convert --config configs/shelf.toml``
beforehand, so that the conversion runs in neither count.
"""

from __future__ import annotations

import argparse
import gc
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "python" / "tests"))

import track  # noqa: E402
from frames import det_txt_frames, jsonl_frames  # noqa: E402


def load(name: str, jsonl: Path | None):
    """The config and the frames (number, boxes, keypoints) of `name`."""
    if name == "cmc2":
        names = [f"Cam_{k}" for k in range(1, 5)]
        det = ROOT / "data" / "cmc" / "CMC2" / "det_fairmot"
        frames = det_txt_frames([det / f"{n}.txt" for n in names], names)
        return ROOT / "configs" / "cmc2.toml", frames
    if jsonl is None:
        sys.exit("shelf: give --jsonl (track convert --config configs/shelf.toml)")
    return ROOT / "configs" / "shelf.toml", list(jsonl_frames(jsonl))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sequence", choices=["cmc2", "shelf"])
    ap.add_argument("--jsonl", type=Path)
    ap.add_argument("--load-only", action="store_true",
                    help="read the frames and make the tracker, step nothing")
    args = ap.parse_args()
    config, frames = load(args.sequence, args.jsonl)
    tracker = track.Tracker.from_config(config)
    # Both modes end alike: no collection during the loop (its garbage,
    # the result arrays, goes by reference counting) and no teardown.
    gc.disable()
    if not args.load_only:
        for n, boxes, keypoints in frames:
            tracker.step(n, boxes, keypoints or None)
    sys.stdout.flush()
    os._exit(0)


if __name__ == "__main__":
    main()
