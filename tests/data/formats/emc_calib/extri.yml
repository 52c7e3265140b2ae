%YAML:1.0
---
names:
  - "A"
# x_cam = R X + T: camera at (0, -5, 1.5) looking along +y
R_A: !!opencv-matrix
  rows: 3
  cols: 1
  dt: d
  data: [ 1.5707963267948966, 0., 0. ]
T_A: !!opencv-matrix
  rows: 3
  cols: 1
  dt: d
  data: [ 0., 1.5, 5. ]
