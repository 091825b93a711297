%YAML:1.0
---
image_width: 1920
image_height: 1080
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1350., 0., 960., 0., 1350., 540., 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 8
   cols: 1
   dt: d
   data: [ 1.0e-01, -2.0e-01, 0., 0., 5.0e-02, 0., 0., 0. ]
