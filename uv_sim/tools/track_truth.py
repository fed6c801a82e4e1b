"""The mapper's tracks against a scene's truth, open loop, in one process (no rclpy).

:func:`track_scene` drives the vehicle kinematically along the line from the scene's start to its
goal (``speed_mps``; it waits where going on would bring it within ``standoff_m`` of an obstacle,
and backs away from a moving one that comes closer), casts the simulator's radar (2-D) or sonar (3-D) on the scene as
it stands at each reading's instant, and feeds odometry and readings to the mapper's plain
pipeline (:func:`uv_planning.mapper.make_mapper`, tracking on).  Every confirmed track published
is matched to the nearest moving obstacle's true centre (:func:`true_centre`; within
``match_m`` plus its radius); the figures (:class:`TrackAccuracy`) are the errors of the matched
tracks: position RMS [m], velocity RMS and 95th percentile [m/s], id switches (a moving obstacle's
matched track id changing), the time from an obstacle's first return to its first confirmed
track [s], and the tracks matched to no moving obstacle (false tracks).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uv_common.frames import Mount, MountTable, Pose, quaternion_from_rpy
from uv_sim.radar import Radar, RadarConfig, Worlds
from uv_sim.scene import Scene, load_scene
from uv_sim.sonar import Sonar, SonarConfig

RADAR_RATE_HZ = 10.0
SONAR_RATE_HZ = 5.0
ODOM_RATE_HZ = 50.0


def _footprint_centroid(ob: dict[str, Any]) -> np.ndarray:
    """Centre (x, y, depth) [m] of an obstacle as written (t = 0): the centre of a circle, sphere,
    box or half rectangle, the area centroid of a polygon, the mean of a polyline's points.
    """
    kind = ob['type']
    if kind == 'polygon':
        p = np.asarray(ob['points'], float)[:, :2]
        x, y = p[:, 0], p[:, 1]
        xn, yn = np.roll(x, -1), np.roll(y, -1)
        cross = x * yn - xn * y
        area = cross.sum() / 2.0
        c = np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (6.0 * area)
        depth = float(np.mean(ob.get('depth_range', [0.0, 0.0])))
        return np.array([c[0], c[1], depth])
    if 'center' in ob:
        c = list(map(float, ob['center']))
        return np.array(c if len(c) == 3 else c + [float(np.mean(ob.get('depth_range', [0.0, 0.0])))])
    p = np.asarray(ob.get('points', [ob.get('vertex', [0.0, 0.0])]), float)
    return np.array([p[:, 0].mean(), p[:, 1].mean(), 0.0])


def true_centre(scene: Scene, i: int, t_s: float) -> np.ndarray:
    """Obstacle ``i``'s centre in ``map`` (x, y, z = −depth) [m] at sim time ``t_s`` [s]."""
    c0 = _footprint_centroid(scene.obstacles[i])
    m = scene.motions_or_none()[i]
    if m is None:
        return np.array([c0[0], c0[1], -c0[2]])
    off = m.offsets(t_s)[0]
    rel = c0[:2] - m.origin[:2]
    ca, sa = math.cos(off[3]), math.sin(off[3])
    xy = m.origin[:2] + off[:2] + np.array([ca * rel[0] - sa * rel[1], sa * rel[0] + ca * rel[1]])
    return np.array([xy[0], xy[1], -(c0[2] + off[2])])


def true_velocity(scene: Scene, i: int, t_s: float, dt_s: float = 0.02) -> np.ndarray:
    """Obstacle ``i``'s centre velocity [m/s] at ``t_s`` [s] (central difference over ``dt_s``)."""
    return (true_centre(scene, i, t_s + dt_s) - true_centre(scene, i, t_s - dt_s)) / (2.0 * dt_s)


@dataclass
class TrackAccuracy:
    """One scene's figures (module docstring); NaN where nothing was matched."""

    scene: str
    position_rms_m: float
    velocity_rms_mps: float
    velocity_p95_mps: float
    id_switches: int
    first_track_s: float            # worst over the moving obstacles seen; NaN: one seen was never tracked
    false_tracks: int
    samples: int
    tracker_ms_median: float = 0.0
    errors: dict[str, list[float]] = field(default_factory=dict, repr=False)


def _next_position(scene: Scene, t_s: float, xy: np.ndarray, z: float, unit: np.ndarray, goal: np.ndarray,
                   step_m: float, standoff_m: float) -> np.ndarray:
    """The vehicle's next position: on along the line to the goal; while a moving obstacle is within
    ``standoff_m``, away from its centre (never through a static one); else where it is.
    """
    def clear(p: np.ndarray) -> tuple[float, float]:
        q = np.append(p, z)[None, :] if scene.is_3d else p[None, :]
        static, moving = scene.clearances(np.array([t_s]), q)
        return float(static[0]), float(moving[0])

    static, moving = clear(xy)
    if moving < standoff_m:
        near = min(scene.moving_indices, key=lambda i: float(scene.obstacle_clearance(
            i, np.array([t_s]), (np.append(xy, z) if scene.is_3d else xy)[None, :])[0]))
        away = xy - true_centre(scene, near, t_s)[:2]
        nxt = xy + step_m * away / max(float(np.linalg.norm(away)), 1e-9)
        return nxt if clear(nxt)[0] > 1.0 else xy
    nxt = xy + step_m * unit
    s, m = clear(nxt)
    if min(s, m) > standoff_m and float(np.dot(goal - xy, unit)) > 0.5:
        return nxt
    return xy


def mapper_values(scene: Scene, scene_file: str | Path, three_d: bool,
                  overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """The mapper's parameter values for ``scene``: its defaults, the repository's config file of
    the dimension, the bounds the scene implies, ``overrides``.
    """
    import yaml

    from uv_planning.mapper import PARAMS
    from uv_sim.tools.run_config import scenario_parameters
    values = {p.name: p.default for p in PARAMS}
    cfg = Path(__file__).resolve().parents[2] / 'config' / ('3d' if three_d else '') / 'mapper.yaml'
    if cfg.is_file():
        values.update(((yaml.safe_load(cfg.read_text()) or {}).get('mapper') or {}).get('ros__parameters') or {})
    values.update({k: v for k, v in scenario_parameters(scene, scene_file, 0.0, None)['mapper'].items()
                   if k != 'use_sim_time'})
    values.update(overrides or {})
    return values


def _stamp(t_s: float) -> tuple[int, int]:
    ns = int(round(t_s * 1e9))
    return ns // 1_000_000_000, ns % 1_000_000_000


def track_scene(scene_file: str | Path, duration_s: float = 60.0, speed_mps: float = 0.5,
                standoff_m: float = 3.0, match_m: float = 2.0,
                overrides: dict[str, Any] | None = None) -> TrackAccuracy:
    """Run the open-loop tracking of one scene (module docstring) and give its figures."""
    from uv_planning.mapper import BASE_FRAME, make_mapper
    from uv_planning.mapping import Scan
    from uv_planning.voxel import Cloud

    scene = load_scene(scene_file)
    three_d = scene.is_3d
    values = mapper_values(scene, scene_file, three_d, overrides)
    mapper = make_mapper(values, MountTable(BASE_FRAME, [Mount(BASE_FRAME, 'radar_link'),
                                                         Mount(BASE_FRAME, 'sonar_link')]))
    worlds = Worlds(scene)
    radar = Radar(RadarConfig(noise_sigma_m=0.01, seed=0))
    sonar = Sonar(SonarConfig(noise_sigma_m=0.02, range_max_m=float(values['sonar_range_max_m'])))
    start = np.array([scene.start.x, scene.start.y])
    goal = np.array([scene.goal.x, scene.goal.y])
    heading = goal - start
    yaw = math.atan2(heading[1], heading[0])
    unit = heading / max(float(np.linalg.norm(heading)), 1e-9)
    z = -scene.start.depth
    moving_ids = scene.moving_indices
    rate = SONAR_RATE_HZ if three_d else RADAR_RATE_HZ
    pos_err, vel_err = [], []
    last_id: dict[int, int] = {}
    switches = 0
    first_return: dict[int, float] = {}
    first_track: dict[int, float] = {}
    false_ids: set[int] = set()
    xy = start.copy()
    q = quaternion_from_rpy(0.0, 0.0, yaw)
    n_odom = int(round(ODOM_RATE_HZ / rate))
    t = 0.0
    for k in range(int(duration_s * rate)):
        t_read = (k + 1) / rate
        for j in range(n_odom):                           # odometry up to the reading's stamp
            t = t_read - (n_odom - 1 - j) / ODOM_RATE_HZ
            xy = _next_position(scene, t, xy, z, unit, goal, speed_mps / ODOM_RATE_HZ, standoff_m)
            mapper.take_odometry(t, Pose(float(xy[0]), float(xy[1]), yaw, z, q))
        world = worlds.at(t_read)
        pos3 = np.array([xy[0], xy[1], z])
        if three_d:
            pts = sonar.points(world.solids, pos3, np.array([0.0, 0.0, yaw]))
            reading: Any = Cloud('sonar_link', _stamp(t_read), pts[:, :3].astype(float),
                                 float(values['sonar_range_max_m']))
            returns = pts[:, :3].astype(float)
            c, s = math.cos(yaw), math.sin(yaw)
            returns = pos3 + returns @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]).T
        else:
            ranges = world.level_fan(radar, float(xy[0]), float(xy[1]), z, yaw)
            reading = Scan('radar_link', _stamp(t_read), radar.angle_min_rad, radar.angle_increment_rad,
                           ranges, radar.config.range_min_m, radar.config.range_max_m)
            ok = np.isfinite(ranges)
            a = radar.body_angles_rad[ok] + yaw
            returns = np.column_stack([xy[0] + ranges[ok] * np.cos(a), xy[1] + ranges[ok] * np.sin(a),
                                       np.full(int(ok.sum()), z)])
        for i in moving_ids:                               # an obstacle's first return
            if i not in first_return and len(returns) and \
                    float(np.min(np.abs(scene.obstacle_clearance(i, np.full(len(returns), t_read), returns)))) < 0.1:
                first_return[i] = t_read
        out = mapper.take_reading(reading)
        for pub in out.tracks:
            for tr in pub.tracks.tracks:
                best, best_d = None, math.inf
                for i in moving_ids:
                    c = true_centre(scene, i, pub.tracks.stamp_s)
                    d = np.asarray(tr.position_m) - c
                    d = d if three_d else d[:2]
                    dist = float(np.linalg.norm(d)) - tr.radius_m
                    if dist < best_d:
                        best, best_d = i, dist
                if best is None or best_d > match_m:
                    false_ids.add(tr.id)
                    continue
                c = true_centre(scene, best, pub.tracks.stamp_s)
                v = true_velocity(scene, best, pub.tracks.stamp_s)
                dims = 3 if three_d else 2
                pos_err.append(float(np.linalg.norm((np.asarray(tr.position_m) - c)[:dims])))
                vel_err.append(float(np.linalg.norm((np.asarray(tr.velocity_mps) - v)[:dims])))
                first_track.setdefault(best, pub.tracks.stamp_s)
                if best in last_id and last_id[best] != tr.id:
                    switches += 1
                last_id[best] = tr.id
    seen = [i for i in first_return]
    delays = [first_track[i] - first_return[i] if i in first_track else math.nan for i in seen]
    pe, ve = np.asarray(pos_err), np.asarray(vel_err)
    ms = mapper.track_ms
    return TrackAccuracy(
        scene=scene.name,
        position_rms_m=float(np.sqrt(np.mean(pe ** 2))) if len(pe) else math.nan,
        velocity_rms_mps=float(np.sqrt(np.mean(ve ** 2))) if len(ve) else math.nan,
        velocity_p95_mps=float(np.percentile(ve, 95)) if len(ve) else math.nan,
        id_switches=switches,
        first_track_s=float(max(delays)) if delays else math.nan,
        false_tracks=len(false_ids), samples=len(pe),
        tracker_ms_median=float(np.median(ms)) if ms else 0.0,
        errors={'position_m': pos_err, 'velocity_mps': vel_err})
