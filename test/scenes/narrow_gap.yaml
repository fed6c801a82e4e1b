# A 4.3 m gap in a wall across the way: wide enough for the 2 m passing distance on both sides,
# too narrow for the planner's extra 0.3 m margin, which must give way.
name: narrow_gap
bounds: {x_min: -2.5, y_min: -2.5, x_max: 22.5, y_max: 22.5}
start: {x: 10.0, y: 0.0, yaw: 1.57, depth: 2.0}
goal: {x: 10.0, y: 20.0}
obstacles:
  - {type: polyline, points: [[-2.5, 10.0], [7.65, 10.0]], thickness: 0.4}
  - {type: polyline, points: [[12.35, 10.0], [22.5, 10.0]], thickness: 0.4}
