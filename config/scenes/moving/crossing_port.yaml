# Crossing from port: the mirror of crossing_starboard, a vessel from the vehicle's left (north)
# heading south at 0.6 m/s: the stand-on case, where the other vessel should give way (and the
# vehicle must still act if it does not). Units: m, m/s.
name: moving_crossing_port
bounds: {x_min: -5.0, y_min: -20.0, x_max: 45.0, y_max: 20.0}
start: {x: 0.0, y: 0.0, yaw: 0.0, depth: 2.0}
goal: {x: 40.0, y: 0.0}
obstacles:
  - {type: polygon, points: [[18.0, 11.0], [22.0, 11.0], [22.0, 13.0], [18.0, 13.0]],
     motion: {velocity: [0.0, -0.6]}}
