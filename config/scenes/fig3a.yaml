# The paper's Fig. 3a, rebuilt from its text: single circles (type 1) across the direct line from
# the start to the goal, on a lattice about 6.6 m apart so that the corridors between their
# 2 m passing zones stay open; the vehicle passes them in a "snake" manner.  Units: m, rad.
name: fig3a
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
