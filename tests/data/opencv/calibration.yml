%YAML:1.0
---
calibration_time: "Thu 01 Jan 2026 00:00:00 UTC"
nframes: 4
image_width: 48
image_height: 40
board_width: 9
board_height: 6
square_size: 2.5000000000000001e-02
flags: 0
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 92., 0., 23., 0., 93., 21., 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -1.0000000000000001e-01, 2.0000000000000000e-02,
       1.0000000000000000e-03, -2.0000000000000000e-03,
       5.0000000000000001e-03 ]
avg_reprojection_error: 2.0000000000000001e-01
# a set of 6-tuples (rotation vector + translation vector) for each view
extrinsic_parameters: !!opencv-matrix
   rows: 4
   cols: 6
   dt: d
   data: [ 0., 0., 0., 0., 0., 5., 0., 3.1415926535897931e+00, 0., 0.,
       0., 5., 0., 1.5707963267948966e+00, 0., 0., 0., 5.,
       2.9999999999999999e-01, -4.0000000000000002e-01,
       2.0000000000000001e-01, 2.0000000000000001e-01,
       -1.0000000000000001e-01, 5.5000000000000000e+00 ]
