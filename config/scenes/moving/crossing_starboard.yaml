# Crossing from starboard: a vessel comes from the vehicle's right (south of an eastbound vehicle)
# heading north at 0.6 m/s, timed to reach the vehicle's line where the vehicle is: the give-way
# case (the vehicle must keep out of its way, passing astern of it). Units: m, m/s.
name: moving_crossing_starboard
bounds: {x_min: -5.0, y_min: -20.0, x_max: 45.0, y_max: 20.0}
start: {x: 0.0, y: 0.0, yaw: 0.0, depth: 2.0}
goal: {x: 40.0, y: 0.0}
obstacles:
  - {type: polygon, points: [[18.0, -13.0], [22.0, -13.0], [22.0, -11.0], [18.0, -11.0]],
     motion: {velocity: [0.0, 0.6]}}
