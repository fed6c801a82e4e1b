# 3-D: a diver on a slow vertical round trip in the vehicle's lane, between 1 m and 9 m, while the
# vehicle runs at 5 m: the lane is blocked only while the diver is near the vehicle's depth, so
# the answer depends on when the vehicle gets there. Units: m, m/s.
name: moving_diver_sinking_3d
bounds: {x_min: -5.0, y_min: -10.0, x_max: 45.0, y_max: 10.0}
seabed: {depth: 15.0}
start: {x: 0.0, y: 0.0, yaw: 0.0, depth: 5.0}
goal: {x: 40.0, y: 0.0, depth: 5.0}
obstacles:
  - {type: sphere, center: [20.0, 0.0, 1.0], radius: 0.5,
     motion: {path: [[20.0, 0.0, 9.0]], speed: 0.3, repeat: reverse}}
