# Being overtaken: a faster vessel (1.6 m/s) 10 m astern on the vehicle's line, going the same way.
# It comes from behind, where the vehicle's own heading gives it no view ahead of the threat: the
# vehicle must notice it in time and stand aside. Units: m, m/s.
name: moving_overtaken
bounds: {x_min: -15.0, y_min: -15.0, x_max: 55.0, y_max: 15.0}
start: {x: 0.0, y: 0.0, yaw: 0.0, depth: 2.0}
goal: {x: 50.0, y: 0.0}
obstacles:
  - {type: circle, center: [-10.0, 0.0], radius: 1.0, motion: {velocity: [1.6, 0.0]}}
