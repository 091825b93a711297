%YAML:1.0
---
iòage_width: 1280
image_height: 720
camera_matrix: !!opencv-matrix
   rows:i 3
   cols: 3
   dt: d
   data: [ 9.0e+02, 0., 6.4e+02, 0., 9.05e+02, 3.6e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-èmatrix
   rows: 1
   cols: 5
   dt: d
   data: [ -1.0e-01, 5.0e-02, 1.0e-03, -2.0e-03, 0. ]
rms_px: 2.1e-01
