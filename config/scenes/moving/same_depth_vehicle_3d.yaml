# 3-D: another vehicle at the same depth, head-on, 6 m down, then climbing to 4 m on its way: the
# encounter happens in the water column, not at the surface, and can be solved by depth as well as
# by turning. Units: m, m/s.
name: moving_same_depth_vehicle_3d
bounds: {x_min: -5.0, y_min: -15.0, x_max: 55.0, y_max: 15.0}
seabed: {depth: 15.0}
start: {x: 0.0, y: 0.0, yaw: 0.0, depth: 6.0}
goal: {x: 45.0, y: 0.0, depth: 6.0}
obstacles:
  - {type: sphere, center: [48.0, 0.0, 6.0], radius: 0.8,
     motion: {path: [[20.0, 0.0, 6.0], [0.0, 0.0, 4.0]], speed: 0.6}}
