# The vehicle starts 1.3 m from a post, inside the 2 m passing distance, heading straight at it:
# it must back away (never closer than it started) and still reach the goal.
name: start_inside
bounds: {x_min: -2.5, y_min: -2.5, x_max: 22.5, y_max: 22.5}
start: {x: 2.0, y: 2.0, yaw: 0.785, depth: 2.0}
goal: {x: 18.0, y: 18.0}
obstacles:
  - {type: circle, center: [3.2, 3.2], radius: 0.4}
