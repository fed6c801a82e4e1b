# A parked obstacle that leaves: a vessel moored across the only corridor blocks it for 25 s, then
# leaves south through a gap in the wall. Until then the way is shut; afterwards the map must let go
# of its cells so that the corridor is used (not a long detour remembered from a vessel that has
# gone). Units: m, m/s, s.
name: moving_parked_leaves
bounds: {x_min: -5.0, y_min: -25.0, x_max: 45.0, y_max: 10.0}
start: {x: 0.0, y: 0.0, yaw: 0.0, depth: 2.0}
goal: {x: 40.0, y: 0.0}
obstacles:
  - {type: polyline, points: [[5.0, 5.0], [35.0, 5.0]], thickness: 0.5}
  - {type: polyline, points: [[5.0, -5.0], [16.0, -5.0]], thickness: 0.5}
  - {type: polyline, points: [[24.0, -5.0], [35.0, -5.0]], thickness: 0.5}
  - {type: polygon, points: [[18.5, -4.0], [21.5, -4.0], [21.5, 4.0], [18.5, 4.0]],
     motion: {path: [[18.5, -20.0]], speed: 0.5, start_s: 25.0}}
  # a wall that keeps the vehicle out of the gap the vessel leaves by
  - {type: polyline, points: [[10.0, -22.0], [30.0, -22.0]], thickness: 0.5}
