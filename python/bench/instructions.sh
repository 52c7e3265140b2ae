#!/bin/sh
# Instructions of `Tracker.step` called from Python against those of the
# Rust tracker's `Tracker::step` on the same frames (issue 26: the Python
# path within 10 % of the Rust tracker), counted by callgrind, so that the
# other processes on a shared machine do not move the numbers.
#
#   python/bench/instructions.sh [PYTHON] [TRACK]
#
# PYTHON: a Python with the package installed as users get it (`pip install
# .`, release profile), default `python3`; TRACK: the release binary,
# default target/release/track. Per sequence (CMC2; Shelf when ../shared
# has it), with one rayon thread (worker threads waiting for work would add
# instructions that are no work) and a fixed hash seed:
#
#   rust    `track run` on the config: inclusive instructions of
#           `track::tracker::step::Tracker::step` (what `fps_tracker` times;
#           the reading of the files is outside it)
#   inner   `Tracker::step` inside the Python run of
#           python/bench/step_count.py (the same frames: equal to `rust` up
#           to the allocator's and hash maps' differences)
#   step    the native `Tracker.step` in that run, inclusive (argument
#           parsing, the arrays' conversion, the checks, the frame's
#           preparation, the step, the result array)
#   call    CPython's call of the method (`method_vectorcall_VARARGS_KEYWORDS`:
#           the argument tuple, PyO3's trampoline, `step`), the run stepping
#           minus the run only loading; what the loop's bytecode adds on top
#           is a few dozen instructions a frame (a Python without that
#           function, e.g. another version, counts 0 here: -100 %)
#
# and the overheads (step - rust) / rust and (call - rust) / rust. (The whole
# script stepping minus the whole script only loading is no measure: the
# load phases of two runs differ by several per cent of `rust` themselves,
# 5 % on CMC2.)
set -eu
PY=${1:-python3}
TRACK=${2:-target/release/track}
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
export RAYON_NUM_THREADS=1 PYTHONHASHSEED=0

# Instructions callgrind collects running "$@" (toggled on inside the
# function $1 when it is not empty).
count() {
    fn=$1
    shift
    if [ -n "$fn" ]; then set -- "--toggle-collect=$fn" "$@"; fi
    valgrind --tool=callgrind --callgrind-out-file="$TMP/cg.out" "$@" 2>&1 >/dev/null |
        sed -n 's/.*Collected : \([0-9]*\).*/\1/p'
}

RUST_STEP='track::tracker::step::Tracker::step'
PY_STEP='_track::PyTracker::__pymethod_step__'
echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) cores; $($PY --version); $(valgrind --version)"
CALL='method_vectorcall_VARARGS_KEYWORDS'
printf '%-6s %7s %13s %13s %13s %13s %7s %7s\n' sequence frames rust inner step call step% call%
for seq in cmc2 shelf; do
    config="$ROOT/configs/$seq.toml"
    set --
    if [ "$seq" = shelf ]; then
        if [ ! -d "$ROOT/../shared/data/shelf" ]; then
            echo "shelf: skipped, ../shared/data/shelf not found"
            continue
        fi
        "$TRACK" convert --config "$config" --out "$TMP/shelf.jsonl" -q
        set -- --jsonl "$TMP/shelf.jsonl"
    fi
    frames=$("$TRACK" run --config "$config" --json -q --tracks "$TMP/t.csv" --poses "$TMP/p.csv" 2>/dev/null |
        "$PY" -c 'import json, sys; print(json.load(sys.stdin)["frames"])')
    rust=$(count "$RUST_STEP" "$TRACK" run --config "$config" -q --tracks "$TMP/t.csv" --poses "$TMP/p.csv")
    inner=$(count "$RUST_STEP" "$PY" "$ROOT/python/bench/step_count.py" "$seq" "$@")
    step=$(count "$PY_STEP" "$PY" "$ROOT/python/bench/step_count.py" "$seq" "$@")
    call=$(count "$CALL" "$PY" "$ROOT/python/bench/step_count.py" "$seq" "$@")
    call0=$(count "$CALL" "$PY" "$ROOT/python/bench/step_count.py" "$seq" "$@" --load-only)
    "$PY" - "$seq" "$frames" "$rust" "$inner" "$step" "$call" "$call0" <<'EOF'
import sys
seq, frames, rust, inner, step, call, call0 = sys.argv[1], *map(int, sys.argv[2:])
call -= call0
pc = lambda x: f"{100 * (x - rust) / rust:+.1f}%"
print(f"{seq:<6} {frames:>7} {rust:>13,} {inner:>13,} {step:>13,} {call:>13,} {pc(step):>7} {pc(call):>7}")
EOF
done
