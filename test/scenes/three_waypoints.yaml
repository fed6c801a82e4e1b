# A mission of three waypoints round a post: east, north (a wider tolerance), then the goal west of it.
name: three_waypoints
bounds: {x_min: -5.0, y_min: -5.0, x_max: 20.0, y_max: 20.0}
start: {x: 0.0, y: 0.0, yaw: 0.0, depth: 2.0}
waypoints:
  - {x: 12.0, y: 0.0}
  - {x: 12.0, y: 12.0, tolerance_m: 1.5}
goal: {x: 0.0, y: 12.0}
obstacles:
  - {type: circle, center: [6.0, 6.0], radius: 1.0}
  - {type: circle, center: [12.0, 6.0], radius: 0.8}
