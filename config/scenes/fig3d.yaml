# The paper's Fig. 3d, the scene its vehicle was trapped in: a half-rectangle (type 3, "⊓") in
# front, across the direct line, opening toward the start.  The back wall's centre is 19.8 m from
# the start, so a 10 m radar sees it only from inside the U.
name: fig3d
bounds: {x_min: -2.5, y_min: -2.5, x_max: 22.5, y_max: 22.5}
start: {x: 0.0, y: 0.0, yaw: 0.785, depth: 2.0}
goal: {x: 20.0, y: 20.0}
obstacles:
  - {type: half_rectangle, center: [14.0, 14.0], width: 8.0, depth: 6.0, orientation_deg: 225.0, thickness: 0.5}
