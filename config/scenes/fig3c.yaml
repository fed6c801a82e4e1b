# The paper's Fig. 3c: a corner (type 2, "⌐") in front, across the direct line, its inner side
# facing the vehicle.  The paper's vehicle looped here before finding the way out.
name: fig3c
bounds: {x_min: -2.5, y_min: -2.5, x_max: 22.5, y_max: 22.5}
start: {x: 0.0, y: 0.0, yaw: 0.785, depth: 2.0}
goal: {x: 20.0, y: 20.0}
obstacles:
  - {type: corner, vertex: [13.0, 13.0], leg_length: 6.5, orientation_deg: 180.0, thickness: 0.5}
  - {type: circle, center: [4.0, 4.5], radius: 0.6}
