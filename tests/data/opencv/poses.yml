%YAML:1.0
---
views:
   -
      image: "d.exr"
      rvec: !!opencv-matrix
         rows: 3
         cols: 1
         dt: d
         data: [ 2.9999999999999999e-01, -4.0000000000000002e-01,
             2.0000000000000001e-01 ]
      tvec: !!opencv-matrix
         rows: 3
         cols: 1
         dt: d
         data: [ 2.0000000000000001e-01, -1.0000000000000001e-01,
             5.5000000000000000e+00 ]
   -
      image: "a.exr"
      rvec: !!opencv-matrix
         rows: 3
         cols: 1
         dt: d
         data: [ 0., 0., 0. ]
      tvec: !!opencv-matrix
         rows: 3
         cols: 1
         dt: d
         data: [ 0., 0., 5. ]
   -
      image: "b.exr"
      rvec: !!opencv-matrix
         rows: 3
         cols: 1
         dt: d
         data: [ 0., 3.1415926535897931e+00, 0. ]
      tvec: !!opencv-matrix
         rows: 3
         cols: 1
         dt: d
         data: [ 0., 0., 5. ]
   -
      image: "c.exr"
      rvec: !!opencv-matrix
         rows: 3
         cols: 1
         dt: d
         data: [ 0., 1.5707963267948966e+00, 0. ]
      tvec: !!opencv-matrix
         rows: 3
         cols: 1
         dt: d
         data: [ 0., 0., 5. ]
