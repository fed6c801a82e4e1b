# The paper's Fig. 3a, rebuilt from its text: single circles (type 1) across the direct line from
# the start to the goal; the vehicle passes them in a "snake" manner.  Units: m, rad.
name: fig3a
bounds: {x_min: -2.5, y_min: -2.5, x_max: 22.5, y_max: 22.5}
start: {x: 0.0, y: 0.0, yaw: 0.785, depth: 2.0}
goal: {x: 20.0, y: 20.0}
obstacles:
  - {type: circle, center: [5.0, 5.0], radius: 0.8}
  - {type: circle, center: [10.0, 10.5], radius: 0.8}
  - {type: circle, center: [15.0, 15.0], radius: 0.8}
  - {type: circle, center: [12.5, 5.5], radius: 0.6}
  - {type: circle, center: [5.5, 12.5], radius: 0.6}
