#!/bin/bash
# The 4 cases: configs/cmc{1,2}.toml with only the detection paths swapped
# (absolute paths, outputs in /tmp/frc). Run from the project root.
mkdir -p /tmp/frc
for s in 1 2; do for d in fairmot frcnn; do
  sed -e "s#\.\./\.\./shared#$(cd ..; pwd)/shared#g" -e "s#det_fairmot#det_$d#g" \
      -e "s#\.\./out/cmc${s}_tracks.csv#/tmp/frc/cmc${s}_$d.csv#" configs/cmc$s.toml > /tmp/frc/cmc${s}_$d.toml
done; done
