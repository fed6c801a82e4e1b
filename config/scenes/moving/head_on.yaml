# Head-on: another vessel on the vehicle's own line, coming straight at it at 0.6 m/s. The vehicle
# (about 1 m/s) closes at 1.6 m/s; the two meet near x = 19 m after about 19 s. The textbook case of
# a rule-of-the-road encounter (both alter to starboard). Units: m, m/s.
name: moving_head_on
bounds: {x_min: -5.0, y_min: -15.0, x_max: 55.0, y_max: 15.0}
start: {x: 0.0, y: 0.0, yaw: 0.0, depth: 2.0}
goal: {x: 45.0, y: 0.0}
obstacles:
  - {type: circle, center: [50.0, 0.0], radius: 1.0, motion: {velocity: [-0.6, 0.0]}}
