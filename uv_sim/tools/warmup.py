"""Compile (or load from numba's cache) the kernels the nodes call, before time starts.

A node that compiles mid-run stalls for seconds on a cold cache (A*: 5–7 s), and under sim time
its inputs pile up meanwhile.  ``run_scenario`` and the replay call :func:`warm_kernels` in their
own process; ``run_as_processes`` runs it once in a child process that imports the package as the
executables do, so their numba cache is warm.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def warm_kernels(three_d: bool = False, scene: Any = None) -> None:
    """Run every numba kernel once on a tiny input (the 3-D ones with ``three_d``); with a 3-D
    ``scene`` (:class:`uv_sim.scene.Scene`) also the simulator's sonar, altimeter, radar and distance
    kernels on its own solids (without them vehicle_sim compiles for seconds at its first ping).
    """
    from uv_control.regulator import warm_kernels as warm_control
    from uv_planning.kernels import warm_kernels as warm_planning
    from uv_sim.dynamics import VehicleModel, VehicleParams
    from uv_sim.radar import _edge_hits
    from uv_sim.spatial import planar_distance_kernel
    warm_planning(three_d)
    warm_control()
    VehicleModel(VehicleParams()).step(np.zeros(3), 0.01)
    VehicleModel(VehicleParams()).step_many(np.zeros(3), 0.01, 2)
    _edge_hits(np.full(1, np.inf), np.ones((1, 2)), np.ones((1, 2)), np.ones((1, 2)))     # the 2-D radar
    planar_distance_kernel(np.ones((1, 3)), np.ones((1, 4)), np.zeros((1, 2), np.int64), np.ones((1, 2)))   # hull
    if scene is not None and scene.is_3d:
        warm_sim_kernels3d(scene)


def warm_sim_kernels3d(scene: Any) -> None:
    """The 3-D sensor and distance kernels vehicle_sim calls, on ``scene``'s solids (the argument
    types numba compiles for), from the start pose.
    """
    from uv_sim.radar import Radar, RadarConfig
    from uv_sim.sonar import Sonar, SonarConfig, altitude
    pos = np.array([scene.start.x, scene.start.y, -scene.start.depth], float)
    rpy = np.zeros(3)
    sonar = Sonar(SonarConfig(h_beams=4, v_beams=2))
    sonar.points(scene.solids, pos, rpy)
    sonar.points(scene.solids, pos, rpy, (np.zeros(3), np.eye(3)))
    altitude(scene.solids, pos, rpy, 50.0)
    radar = Radar(RadarConfig(beams=8))
    radar.scan_3d(scene.solids, float(pos[0]), float(pos[1]), float(pos[2]), 0.0)
    radar.scan_3d_rotated(scene.solids, pos, np.eye(3))
    scene.distance_3d(pos[None, :])
    if scene.seabed is not None:                 # the run's altitude metric, the march's slope bound
        from uv_sim.solids import seabed_distance
        seabed_distance(scene.seabed, pos[None, :])
        scene.seabed.max_gradient()
