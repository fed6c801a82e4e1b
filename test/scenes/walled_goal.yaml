# A goal walled off on every side: the vehicle must not reach it, collide, or keep moving.
name: walled_goal
bounds: {x_min: -2.5, y_min: -2.5, x_max: 22.5, y_max: 22.5}
start: {x: 0.0, y: 0.0, yaw: 0.785, depth: 2.0}
goal: {x: 19.0, y: 19.0}
obstacles:
  - {type: polyline, points: [[15.5, 15.5], [22.0, 15.5], [22.0, 22.0], [15.5, 22.0], [15.5, 15.5]], thickness: 0.4}
