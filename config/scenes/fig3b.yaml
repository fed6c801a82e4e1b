# The paper's Fig. 3b: the singles of Fig. 3a plus one corner (type 2, "⌐") and one half-rectangle
# (type 3, "⊓") placed aside the path.  Units: m, deg for orientations.
name: fig3b
bounds: {x_min: -2.5, y_min: -2.5, x_max: 22.5, y_max: 22.5}
start: {x: 0.0, y: 0.0, yaw: 0.785, depth: 2.0}
goal: {x: 20.0, y: 20.0}
obstacles:
  - {type: circle, center: [4.5, 4.5], radius: 0.5}
  - {type: circle, center: [11.0, 3.0], radius: 0.5}
  - {type: circle, center: [3.0, 11.0], radius: 0.5}
  - {type: circle, center: [10.5, 10.5], radius: 0.5}
  - {type: circle, center: [17.0, 9.5], radius: 0.5}
  - {type: circle, center: [9.5, 17.0], radius: 0.5}
  - {type: circle, center: [16.0, 16.0], radius: 0.5}
  - {type: corner, vertex: [1.0, 17.0], leg_length: 4.0, orientation_deg: 0.0, thickness: 0.5}
  - {type: half_rectangle, center: [19.0, 4.0], width: 5.0, depth: 3.0, orientation_deg: 180.0, thickness: 0.5}
