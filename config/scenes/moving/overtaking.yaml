# Overtaking a slower one: a vessel 8 m ahead on the vehicle's line, going the same way at
# 0.3 m/s. The vehicle (about 1 m/s) catches it up after some 11 s and must pass it with the
# passing distance kept all along, not cut in front of it. Units: m, m/s.
name: moving_overtaking
bounds: {x_min: -5.0, y_min: -15.0, x_max: 55.0, y_max: 15.0}
start: {x: 0.0, y: 0.0, yaw: 0.0, depth: 2.0}
goal: {x: 50.0, y: 0.0}
obstacles:
  - {type: polygon, points: [[6.5, -0.75], [9.5, -0.75], [9.5, 0.75], [6.5, 0.75]], motion: {velocity: [0.3, 0.0]}}
