#!/bin/bash
# mean over 3 perturbed copies (6% boxes dropped at random) of each case
T=target/release/track
for c in c1_fairmot c2_fairmot c1_frcnn c2_frcnn; do
  g=../shared/data/cmc/CMC${c:1:1}/gt_world.txt
  for s in 1 2 3; do
    $T --config /tmp/frc/pert/${c}_s$s.toml --tracks /tmp/frc/pert/${c}_s$s.csv -q "$@"
    $T eval --gt $g --tracks /tmp/frc/pert/${c}_s$s.csv --json
    [ $c = c2_frcnn ] && $T eval --gt $g --tracks /tmp/frc/pert/${c}_s$s.csv --json --distance ground
  done | python3 -c "
import json,sys
L=[json.loads(l) for l in sys.stdin if l.strip()]
for tag,sub in (('giou',L[0::2] if '$c'=='c2_frcnn' else L),('gnd',L[1::2] if '$c'=='c2_frcnn' else [])):
  if sub: print('pert %-12s %-4s MOTA %6.2f IDF1 %6.2f IDs %5.1f' % ('$c',tag,sum(d['MOTA'] for d in sub)/len(sub),sum(d['IDF1'] for d in sub)/len(sub),sum(d['IDs'] for d in sub)/len(sub)))"
done
