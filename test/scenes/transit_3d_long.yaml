# A 3-D transit longer than the planner's 50 m window (issue 26): 130 m east through a field of
# columns standing on a 16 m seabed, a wall with a gap, and a box to pass over; the goal lies beyond
# the window from the start (the coarse route, refined in the window as it rolls).
name: transit_3d_long
bounds: {x_min: -5.0, y_min: -20.0, x_max: 140.0, y_max: 20.0}
seabed: {depth: 16.0}
start: {x: 0.0, y: 0.0, yaw: 0.0, depth: 8.0}
goal: {x: 130.0, y: 0.0, depth: 8.0}
obstacles:
  - {type: circle, center: [20.0, 1.0], radius: 1.0, depth_range: [0.0, 30.0]}
  - {type: circle, center: [35.0, -3.0], radius: 1.5, depth_range: [0.0, 30.0]}
  - {type: circle, center: [48.0, 2.5], radius: 1.0, depth_range: [0.0, 30.0]}
  - {type: polyline, points: [[65.0, -20.0], [65.0, -4.0]], thickness: 0.5, depth_range: [0.0, 30.0]}
  - {type: polyline, points: [[65.0, 4.0], [65.0, 20.0]], thickness: 0.5, depth_range: [0.0, 30.0]}
  - {type: box, center: [90.0, 0.0, 12.0], size: [6.0, 10.0, 6.0], orientation_deg: 0.0}
  - {type: circle, center: [110.0, -1.0], radius: 1.5, depth_range: [0.0, 30.0]}
