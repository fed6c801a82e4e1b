# 3-D: a vessel at the surface while the vehicle is shallow. Its hull draws 1.5 m and the vehicle
# runs at 2.5 m: passing under it leaves 1 m between them, so the vehicle must go deeper or
# round. The vessel crosses from starboard and turns with its course. Units: m, m/s.
name: moving_surface_vessel_3d
bounds: {x_min: -5.0, y_min: -20.0, x_max: 45.0, y_max: 20.0}
seabed: {depth: 20.0}
start: {x: 0.0, y: 0.0, yaw: 0.0, depth: 2.5}
goal: {x: 40.0, y: 0.0, depth: 2.5}
obstacles:
  - {type: box, center: [20.0, -14.0, 0.75], size: [8.0, 3.0, 1.5], orientation_deg: 90.0,
     motion: {path: [[20.0, 0.0], [30.0, 14.0]], speed: 0.8, face_travel: true}}
