#!/bin/bash
# usage: run4.sh [--set k=v ...]   prints MOTA/IDF1/IDs/FP/FN for the 4 cases
T=${TRACK:-target/release/track}
G1=../shared/data/cmc/CMC1/gt_world.txt; G2=../shared/data/cmc/CMC2/gt_world.txt
ev() { $T eval --gt $1 --tracks $2 --json $3 | python3 -c "import json,sys; d=json.load(sys.stdin); print('%-14s MOTA %6.2f IDF1 %6.2f IDs %3d FP %3d FN %3d' % ('$4', d['MOTA'], d['IDF1'], d['IDs'], d['FP'], d['FN']))"; }
for c in cmc1_fairmot cmc2_fairmot cmc1_frcnn cmc2_frcnn; do
  $T --config /tmp/frc/$c.toml --tracks /tmp/frc/out_$c.csv -q "$@" || exit 1
done
ev $G1 /tmp/frc/out_cmc1_fairmot.csv "" c1_fair
ev $G2 /tmp/frc/out_cmc2_fairmot.csv "" c2_fair
ev $G1 /tmp/frc/out_cmc1_frcnn.csv "" c1_frcnn
ev $G2 /tmp/frc/out_cmc2_frcnn.csv "" c2_frcnn
ev $G2 /tmp/frc/out_cmc2_frcnn.csv "--distance ground" c2_frcnn_gnd
