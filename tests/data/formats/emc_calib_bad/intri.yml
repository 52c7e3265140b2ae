%YAML:1.0
---
names:
  - "A"
K_A: !!opencv-matrix
  rows: 3
  cols: 3
  dt: d
  data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]
dist_A: !!opencv-matrix
  rows: 1
  cols: 5
  dt: d
  data: [ -0.1, 0.01, 0., 0., 0. ]
H_A: 480
W_A: 640
