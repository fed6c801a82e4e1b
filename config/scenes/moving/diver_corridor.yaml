# A diver going back and forth across a corridor: walls 10 m apart, a diver (0.4 m) swimming from
# wall to wall at 0.4 m/s and back, forever. There is no way round: the vehicle must time its
# passage through the diver's lane (or wait), not sit in it. Units: m, m/s.
name: moving_diver_corridor
bounds: {x_min: -5.0, y_min: -10.0, x_max: 45.0, y_max: 10.0}
start: {x: 0.0, y: 0.0, yaw: 0.0, depth: 2.0}
goal: {x: 40.0, y: 0.0}
obstacles:
  - {type: polyline, points: [[5.0, 5.0], [35.0, 5.0]], thickness: 0.5}
  - {type: polyline, points: [[5.0, -5.0], [35.0, -5.0]], thickness: 0.5}
  - {type: circle, center: [20.0, -4.0], radius: 0.4,
     motion: {path: [[20.0, 4.0]], speed: 0.4, repeat: reverse}}
