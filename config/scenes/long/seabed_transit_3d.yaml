# Why: issue 26's 3-D mission over a varied seabed. 500 m east over a sloping seabed of 30 hills
# (some rising above the 10 m cruise depth), with spheres, boxes, posts and walls standing on it and
# two waypoints at 7 m and 16 m: the voxel map must follow the vehicle and the seabed's relief.
# Route check: feasible with 2 m clearance on a 1 m grid.
name: seabed_transit3
bounds: {x_min: -15.0, y_min: -45.0, x_max: 515.0, y_max: 45.0}
start: {x: 0.0, y: 0.0, yaw: -0.079, depth: 10.0}
goal: {x: 500.0, y: 0.0, depth: 10.0}
waypoints:
  - {x: 166.667, y: -13.259, depth: 7.0}
  - {x: 333.333, y: -8.422, depth: 16.0}
seabed:
  depth: 32.0
  slope_x: 0.01
  hills:
    - {center: [400.637, 6.573], height: 7.883, radius: 12.064}
    - {center: [239.526, -27.221], height: 20.692, radius: 7.591}
    - {center: [195.614, 1.339], height: 14.613, radius: 14.215}
    - {center: [368.919, 36.501], height: 11.684, radius: 15.08}
    - {center: [348.108, -16.582], height: 6.03, radius: 19.628}
    - {center: [149.201, -14.881], height: 23.834, radius: 14.192}
    - {center: [235.655, 21.862], height: 6.607, radius: 15.898}
    - {center: [187.122, -32.732], height: 19.21, radius: 19.04}
    - {center: [103.596, 10.407], height: 11.963, radius: 16.385}
    - {center: [361.082, -22.503], height: 22.598, radius: 15.207}
    - {center: [341.399, 25.606], height: 14.571, radius: 16.622}
    - {center: [439.24, -31.814], height: 22.995, radius: 11.515}
    - {center: [239.842, -28.293], height: 19.969, radius: 10.088}
    - {center: [435.57, -17.97], height: 17.236, radius: 11.595}
    - {center: [306.455, -24.269], height: 9.606, radius: 16.456}
    - {center: [376.112, 5.358], height: 24.422, radius: 8.881}
    - {center: [425.451, -26.481], height: 25.287, radius: 14.732}
    - {center: [303.442, 37.645], height: 21.741, radius: 17.059}
    - {center: [27.047, -10.457], height: 7.698, radius: 8.709}
    - {center: [106.933, 28.691], height: 8.535, radius: 10.155}
    - {center: [246.423, 27.957], height: 25.305, radius: 15.914}
    - {center: [106.844, 3.599], height: 20.119, radius: 6.726}
    - {center: [247.594, -29.967], height: 15.615, radius: 13.507}
    - {center: [387.052, -8.507], height: 6.392, radius: 13.388}
    - {center: [102.616, 19.301], height: 13.774, radius: 11.327}
    - {center: [454.727, -8.562], height: 12.977, radius: 10.872}
    - {center: [240.383, -32.537], height: 16.935, radius: 18.9}
    - {center: [281.461, 19.513], height: 24.943, radius: 17.79}
    - {center: [372.003, 25.053], height: 22.403, radius: 9.553}
    - {center: [240.982, -12.583], height: 11.235, radius: 14.002}
obstacles:
  - {type: box, center: [164.406, 9.018, 5.338], size: [4.655, 4.339, 4.12], orientation_deg: 31.728}
  - {type: box, center: [94.41, 0.957, 10.954], size: [3.997, 3.183, 4.796], orientation_deg: 87.803}
  - {type: sphere, center: [84.12, -16.728, 8.7], radius: 2.073}
  - {type: box, center: [455.359, -28.423, 12.338], size: [7.308, 7.999, 2.431], orientation_deg: 193.427}
  - {type: circle, center: [291.498, -24.783], radius: 1.906, depth_range: [14.384, 29.006]}
  - {type: box, center: [19.214, -33.117, 25.045], size: [3.421, 6.015, 3.216], orientation_deg: 95.456}
  - {type: box, center: [345.828, -14.572, 10.861], size: [4.971, 6.704, 3.549], orientation_deg: 57.59}
  - {type: box, center: [223.538, 28.33, 16.581], size: [2.007, 4.042, 4.307], orientation_deg: 247.014}
  - {type: box, center: [426.923, 13.95, 19.142], size: [5.998, 3.943, 4.008], orientation_deg: 221.403}
  - {type: sphere, center: [384.378, -1.503, 6.13], radius: 2.715}
  - {type: box, center: [315.809, 10.904, 8.835], size: [6.313, 2.467, 4.599], orientation_deg: 315.464}
  - {type: sphere, center: [467.349, -27.689, 27.536], radius: 1.802}
  - {type: circle, center: [142.07, -8.952], radius: 0.742, depth_range: [6.503, 15.244]}
  - {type: sphere, center: [325.224, 16.779, 14.8], radius: 1.868}
  - {type: sphere, center: [219.826, 4.739, 17.796], radius: 1.424}
  - {type: circle, center: [270.077, -25.229], radius: 1.853, depth_range: [19.327, 25.631]}
  - {type: polyline, points: [[78.3, 9.49], [81.111, 18.195]], thickness: 0.5, depth_range: [19.82, 33.182]}
  - {type: circle, center: [361.908, -3.71], radius: 1.503, depth_range: [5.643, 16.317]}
  - {type: circle, center: [321.475, 5.884], radius: 1.267, depth_range: [9.216, 27.448]}
  - {type: sphere, center: [219.169, 32.107, 5.811], radius: 1.024}
  - {type: sphere, center: [415.509, 37.137, 10.957], radius: 1.397}
  - {type: polyline, points: [[297.09, -1.132], [300.542, 12.208]], thickness: 0.5, depth_range: [11.145, 26.401]}
  - {type: polyline, points: [[394.697, 22.958], [383.602, 23.041]], thickness: 0.5, depth_range: [16.998, 34.168]}
  - {type: sphere, center: [450.511, 31.076, 23.223], radius: 1.654}
  - {type: circle, center: [78.891, -27.403], radius: 1.939, depth_range: [16.838, 34.521]}
  - {type: polyline, points: [[195.255, 0.751], [195.139, -4.889]], thickness: 0.5, depth_range: [5.949, 20.169]}
  - {type: circle, center: [422.821, -0.526], radius: 1.666, depth_range: [16.132, 28.199]}
  - {type: sphere, center: [359.931, 3.469, 5.121], radius: 2.987}
  - {type: polyline, points: [[19.938, 14.509], [20.578, 19.957]], thickness: 0.5, depth_range: [14.424, 37.109]}
  - {type: sphere, center: [171.51, 17.259, 14.131], radius: 2.356}
  - {type: sphere, center: [310.313, 23.284, 5.288], radius: 2.227}
  - {type: box, center: [28.503, 25.51, 9.468], size: [3.335, 5.906, 2.144], orientation_deg: 88.004}
  - {type: circle, center: [157.841, -18.355], radius: 1.389, depth_range: [7.204, 11.757]}
  - {type: sphere, center: [344.459, -15.621, 4.355], radius: 1.485}
  - {type: circle, center: [214.756, 10.151], radius: 0.605, depth_range: [20.927, 25.678]}
  - {type: box, center: [465.291, -6.334, 8.971], size: [5.525, 3.231, 3.604], orientation_deg: 325.56}
  - {type: sphere, center: [99.221, 29.147, 4.185], radius: 2.44}
  - {type: sphere, center: [156.934, -28.963, 10.623], radius: 1.04}
  - {type: circle, center: [41.481, 33.86], radius: 1.056, depth_range: [7.466, 34.412]}
  - {type: circle, center: [422.574, 21.861], radius: 1.296, depth_range: [18.482, 37.379]}
  - {type: sphere, center: [474.631, 1.694, 5.181], radius: 2.191}
  - {type: circle, center: [359.359, 9.746], radius: 0.941, depth_range: [6.981, 19.421]}
  - {type: sphere, center: [139.71, -9.683, 10.219], radius: 1.296}
  - {type: polyline, points: [[202.023, -12.064], [207.67, -16.513]], thickness: 0.5, depth_range: [5.574, 21.131]}
  - {type: sphere, center: [246.412, 5.633, 6.594], radius: 2.356}
  - {type: circle, center: [397.874, -19.595], radius: 0.587, depth_range: [3.457, 28.483]}
  - {type: circle, center: [41.017, -29.156], radius: 1.056, depth_range: [15.896, 34.197]}
  - {type: polyline, points: [[36.515, -24.181], [31.65, -16.366]], thickness: 0.5, depth_range: [10.645, 36.133]}
  - {type: box, center: [363.369, 15.38, 5.248], size: [4.375, 5.44, 3.781], orientation_deg: 207.881}
  - {type: sphere, center: [438.743, 34.219, 14.536], radius: 1.081}
  - {type: circle, center: [191.102, 23.033], radius: 1.351, depth_range: [4.167, 31.113]}
  - {type: sphere, center: [396.343, 8.545, 16.782], radius: 1.078}
  - {type: box, center: [36.574, -27.957, 21.324], size: [5.536, 2.222, 2.824], orientation_deg: 254.235}
  - {type: sphere, center: [178.744, -23.239, 5.206], radius: 2.862}
  - {type: polyline, points: [[38.284, 4.039], [35.899, -3.398]], thickness: 0.5, depth_range: [20.565, 36.541]}
  - {type: sphere, center: [71.116, -0.084, 25.135], radius: 2.732}
  - {type: circle, center: [373.06, -9.457], radius: 1.97, depth_range: [4.832, 13.664]}
  - {type: sphere, center: [261.842, -25.655, 7.66], radius: 1.121}
  - {type: circle, center: [297.636, -29.365], radius: 1.63, depth_range: [22.968, 28.285]}
  - {type: box, center: [198.255, -8.399, 9.065], size: [6.726, 2.694, 2.974], orientation_deg: 19.886}
