# Several crossing at once: three vessels crossing the vehicle's line from both sides at different
# speeds, and a fourth on a loop, so that the gaps between them open and close while the vehicle
# drives: no single avoidance manoeuvre clears them all. Units: m, m/s.
name: moving_several_crossing
bounds: {x_min: -5.0, y_min: -20.0, x_max: 55.0, y_max: 20.0}
start: {x: 0.0, y: 0.0, yaw: 0.0, depth: 2.0}
goal: {x: 50.0, y: 0.0}
obstacles:
  - {type: circle, center: [12.0, -8.0], radius: 1.0, motion: {velocity: [0.0, 0.6]}}
  - {type: circle, center: [22.0, 14.0], radius: 1.0, motion: {velocity: [0.0, -0.7]}}
  - {type: polygon, points: [[30.0, -18.0], [33.0, -18.0], [33.0, -16.5], [30.0, -16.5]],
     motion: {velocity: [0.0, 0.9], face_travel: true}}
  - {type: circle, center: [40.0, 6.0], radius: 1.0,
     motion: {path: [[40.0, -6.0], [44.0, -6.0], [44.0, 6.0]], speed: 0.8, repeat: loop}}
