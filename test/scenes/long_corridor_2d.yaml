# Issue 26: a 2-D scene longer than the planner's 60 m window (160 m × 40 m): posts, the paper's
# trap (a "⊓" opening toward the start, across the direct line, as in fig3d, but 20 m deep: the
# 10 m radar sees its back wall only from inside) half way, and a wall the route must go round
# further on.  The goal is off the window until the last 30 m: the route is planned on the coarse
# layer and refined inside the window; walls seen long ago stay in the coarse layer.
name: long_corridor_2d
bounds: {x_min: -5.0, y_min: -20.0, x_max: 155.0, y_max: 20.0}
start: {x: 0.0, y: 0.0, yaw: 0.0, depth: 2.0}
goal: {x: 148.0, y: 0.0}
obstacles:
  - {type: circle, center: [25.0, 3.0], radius: 1.5}
  - {type: circle, center: [40.0, -5.0], radius: 2.0}
  - {type: half_rectangle, center: [80.0, 0.0], width: 16.0, depth: 20.0, orientation_deg: 180.0, thickness: 0.5}
  - {type: polyline, points: [[110.0, -20.0], [110.0, 5.0]], thickness: 0.5}
  - {type: circle, center: [130.0, 8.0], radius: 1.5}
