"""``plot_run BAG [--scene FILE] -o run.png``: a picture of a recorded run, like the paper's Fig. 3.

True obstacles (from the scene, or ``/scene/markers`` in the bag), the last ``/costmap`` shaded,
every ``/plan`` faint, the trajectory coloured by speed, start and goal, the point of least
clearance marked; prints the metrics JSON (the keys of ``run_scenario``).  For a 3-D scene (given
with ``--scene``) the picture adds a side view — distance along the path against depth, with the
seabed and the solids' depth ranges the path crosses — and the metrics are the 3-D ones
(clearance to solids and seabed, ``min_altitude_m``, ``min_depth_m``, ``max_depth_m``).

Moving obstacles: their tracks are drawn (dashed), each one's outline where it was at its closest
approach to the vehicle, the vehicle there, and a line between.  With ``--scene`` the clearances
are exact (each obstacle where its motion put it at each odometry time); from ``/scene/markers``
alone a moving obstacle is where the last republished markers (5 Hz) put it.  A 3-D bag without
``--scene`` has no exact solids (the markers draw them, they do not define them): its clearance
keys are null, with one warning.  The metrics are JSON (``null`` for what is not known); a run
without ``/odom`` is not reached.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uv_common.status import NavState, PlannerStatus, SimulatorStatus, StatusError
from uv_sim.scene import Geometry, Scene, SceneError, distance, load_scene, merge
from uv_sim.solids import signed_distance
from uv_sim.tools.bag import BagError, deserialize, read_messages
from uv_sim.tools.metrics import scene_trajectory_metrics, trajectory_metrics
from uv_sim.tools.run_config import BadInput, check_output_file

log = logging.getLogger(__name__)


def marker_obstacles(markers) -> dict[int, Geometry]:
    """Each obstacle of a ``/scene/markers`` array (ns ``obstacles``; cylinders → circles, line lists
    → polygons) by marker id.
    """
    out: dict[int, Geometry] = {}
    for m in markers.markers:
        if m.ns != 'obstacles':
            continue
        if m.type == 3:                                            # CYLINDER
            out[m.id] = Geometry(circles=np.array([[m.pose.position.x, m.pose.position.y, m.scale.x / 2.0]]))
        elif m.type == 5:                                          # LINE_LIST: polygon edges in order
            pts = [(p.x, p.y) for p in m.points]
            polygons, poly = [], []
            for a, b in zip(pts[0::2], pts[1::2]):
                poly.append(a)
                if np.allclose(b, poly[0]):
                    polygons.append(np.array(poly))
                    poly = []
            out[m.id] = Geometry(polygons=polygons)
    return out


def geometry_from_markers(markers) -> tuple[Geometry, dict[str, np.ndarray]]:
    """Obstacles (cylinders → circles, line lists → polygons) and start/goal from scene markers."""
    points = {m.ns: np.array([m.pose.position.x, m.pose.position.y])
              for m in markers.markers if m.ns in ('start', 'goal')}
    return merge(list(marker_obstacles(markers).values())), points


def _same(a: Geometry, b: Geometry) -> bool:
    return a.circles.shape == b.circles.shape and np.array_equal(a.circles, b.circles) and \
        len(a.polygons) == len(b.polygons) and all(np.array_equal(p, q) for p, q in zip(a.polygons, b.polygons))


def _reference(g: Geometry) -> np.ndarray:
    """A point of an obstacle to draw its track by: a circle's centre, else the first vertex."""
    return g.circles[0, :2] if len(g.circles) else g.polygons[0][0]


@dataclass
class Track:
    """A moving obstacle's track (M, 2) [m], and at its closest approach to the vehicle: the
    trajectory index, the distance [m] and the obstacle's outline there.
    """

    index: int
    path: np.ndarray
    closest_index: int
    closest_m: float
    outline: Geometry


def scene_tracks(run: dict, scene: Scene) -> list[Track]:
    """Every moving obstacle's track over the recorded time, exact from the scene's motions."""
    traj = _traj5(run)
    if not len(traj) or not scene.has_moving:
        return []
    t = traj[:, 0]
    pts = traj[:, 1:4] if scene.is_3d else traj[:, 1:3]
    out = []
    for i in scene.moving_indices:
        m = scene.motions[i]
        ts = np.linspace(t[0], t[-1], 400)
        path = m.origin[:2] + m.offsets(ts)[:, :2]
        d = scene.obstacle_clearance(i, t, pts)
        k = int(np.argmin(d))
        out.append(Track(i, path, k, float(d[k]), scene.at(float(t[k])).obstacle_geometry[i]))
    return out


def marker_tracks(run: dict) -> tuple[list[Track], np.ndarray, np.ndarray]:
    """From ``/scene/markers`` alone (2-D): the moving obstacles' tracks, and each trajectory point's
    clearance [m] to the static obstacles and to the moving ones (where the last markers before it
    put them).
    """
    series = [(t, marker_obstacles(msg)) for t, msg in run['marker_series']]
    tr = run['traj']
    if not series:
        return [], np.full(len(tr), np.inf), np.full(len(tr), np.inf)
    first = series[0][1]
    moving = sorted({i for _, obs in series[1:] for i, g in obs.items() if i in first and not _same(g, first[i])})
    xy = tr[:, 1:3]
    static = distance(merge([g for i, g in first.items() if i not in moving]), xy)
    snap = np.clip(np.searchsorted([t for t, _ in series], tr[:, 0], side='right') - 1, 0, len(series) - 1)
    per = np.full((len(moving), len(tr)), np.inf)
    for k in np.unique(snap):
        rows = snap == k
        obs = series[k][1]
        for j, i in enumerate(moving):
            if i in obs:
                per[j, rows] = distance(obs[i], xy[rows])
    tracks = []
    for j, i in enumerate(moving):
        path = np.array([_reference(obs[i]) for _, obs in series if i in obs])
        if len(tr):
            k = int(np.argmin(per[j]))
            tracks.append(Track(i, path, k, float(per[j, k]), series[snap[k]][1][i]))
    mov = per.min(axis=0) if len(moving) else np.full(len(tr), np.inf)
    return tracks, static, mov


def draw_tracks(ax, tracks: list[Track], traj: np.ndarray) -> None:
    """Each moving obstacle's track (dashed), its outline at the closest approach (hatched), the vehicle
    there, and the line between them.
    """
    import matplotlib.pyplot as plt
    for n, tk in enumerate(tracks):
        colour = plt.get_cmap('tab10')(n % 10)
        ax.plot(tk.path[:, 0], tk.path[:, 1], '--', color=colour, lw=1.2,
                label=f'obstacle {tk.index}: closest {tk.closest_m:.2f} m at t={traj[tk.closest_index, 0]:.1f} s')
        for c in tk.outline.circles:
            ax.add_patch(plt.Circle(c[:2], c[2], fill=False, ec=colour, hatch='//', lw=1.5))
        for p in tk.outline.polygons:
            ax.fill(p[:, 0], p[:, 1], fill=False, ec=colour, hatch='//', lw=1.5)
        v = traj[tk.closest_index, 1:3]
        ax.plot(*v, 'o', mfc='none', mec=colour, ms=9, mew=2)
        near = _reference(tk.outline)
        ax.plot([v[0], near[0]], [v[1], near[1]], ':', color=colour, lw=1)


def load_run(bag: str | Path) -> dict:
    """What the picture needs, read from a bag."""
    run: dict = {'traj': [], 'z': [], 'plans': [], 'costmap': None, 'markers': None,
                 'marker_series': [],          # (stamp [s], MarkerArray) of every /scene/markers
                 'planner': None,              # the last PlannerStatus
                 'collision': False, 'reached_at': None,
                 'dropped_statuses': 0}        # /diagnostics statuses that did not parse
    for m in read_messages(bag, ['/odom', '/plan', '/costmap', '/scene/markers', '/diagnostics']):
        msg = deserialize(m)
        if m.topic == '/odom':
            p, v = msg.pose.pose.position, msg.twist.twist.linear
            run['traj'].append((msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, p.x, p.y,
                                math.hypot(v.x, v.y)))
            run['z'].append(p.z)
        elif m.topic == '/plan':
            run['plans'].append(np.array([[q.pose.position.x, q.pose.position.y] for q in msg.poses]))
        elif m.topic == '/costmap':
            run['costmap'] = msg
        elif m.topic == '/scene/markers':
            if run['markers'] is None:                  # the first holds every obstacle (and the seabed)
                run['markers'] = msg
            stamps = [mk.header.stamp.sec + mk.header.stamp.nanosec * 1e-9 for mk in msg.markers]
            run['marker_series'].append((stamps[0] if stamps else m.stamp_ns * 1e-9, msg))
        else:
            for st in msg.status:
                try:
                    if PlannerStatus.is_from(st):
                        run['planner'] = pl = PlannerStatus.from_diagnostic(st)
                        if pl.state is NavState.REACHED and run['reached_at'] is None:
                            run['reached_at'] = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
                    elif SimulatorStatus.is_from(st) and SimulatorStatus.from_diagnostic(st).collision:
                        run['collision'] = True
                except StatusError:
                    run['dropped_statuses'] += 1
    if run['dropped_statuses']:
        log.warning('%s: dropped %d /diagnostics statuses that did not parse', bag, run['dropped_statuses'])
    run['traj'] = np.array(run['traj']).reshape(-1, 4)
    run['z'] = np.array(run['z'], float)
    return run


def _traj5(run: dict) -> np.ndarray:
    """The recorded trajectory as (N, 5) = t [s], x, y, z [m], speed [m/s]."""
    tr = run['traj']
    return np.column_stack([tr[:, :3], run['z'], tr[:, 3]]) if len(tr) else np.zeros((0, 5))


def _r3(v: float | None) -> float | None:
    return None if v is None or not math.isfinite(v) else round(float(v), 3)


def scene_metrics(run: dict, scene: Scene, metrics: dict, goal_tolerance_m: float = 0.5) -> dict:
    """Replace the clearance by the scene's exact one (every obstacle where it was at each odometry
    time; in 3-D to solids and seabed) and add the static/moving split and, in 3-D, the 3-D keys.
    """
    g = scene.goal
    goal = np.array([g.x, g.y, -g.depth]) if scene.is_3d else np.array([g.x, g.y])
    m = scene_trajectory_metrics(_traj5(run), scene, goal, goal_tolerance_m, 0.1)
    metrics.update(min_clearance_m=_r3(m.min_clearance_m), _min_clearance_index=m.min_clearance_index,
                   min_clearance_static_m=_r3(m.min_clearance_static_m),
                   min_clearance_moving_m=_r3(m.min_clearance_moving_m))
    if scene.is_3d:
        metrics.update(min_altitude_m=_r3(m.min_altitude_m), min_depth_m=m.min_depth_m, max_depth_m=m.max_depth_m)
    return metrics


def metrics_3d(run: dict, scene: Scene, metrics: dict, goal_tolerance_m: float = 0.5) -> dict:
    """Replace the clearance by the 3-D one and add the 3-D keys (interfaces.md, "Three dimensions")."""
    return scene_metrics(run, scene, metrics, goal_tolerance_m)


def side_view(ax, run: dict, scene: Scene) -> None:
    """Distance along the path [m] against depth [m]: the static solids' depth ranges crossed, the seabed."""
    tr = run['traj']
    if len(tr) < 2:
        return
    xy = tr[:, 1:3]
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    keep = np.concatenate([[0], np.flatnonzero(np.diff(np.floor(along / 0.1)) > 0) + 1])   # ~0.1 m apart
    xy, along, depth = xy[keep], along[keep], -run['z'][keep]
    floor = scene.seabed.depth_at(xy[:, 0], xy[:, 1]) if scene.seabed is not None else None
    deepest = float(max(depth.max(), floor.max() if floor is not None else 0.0)) + 2.0
    ds = np.arange(0.0, deepest, 0.1)
    pts = np.column_stack([np.repeat(xy, len(ds), axis=0), -np.tile(ds, len(xy))])
    solid = (signed_distance(scene.static_solids, pts, with_seabed=False) <= 0.0).reshape(len(xy), len(ds))
    ax.pcolormesh(along, ds, solid.T.astype(float), cmap='Greys', vmin=0, vmax=1.25, shading='nearest')
    if floor is not None:
        ax.fill_between(along, floor, deepest, color='tan', label='seabed')
    ax.plot(along, depth, color='tab:blue', lw=2, label='vehicle')
    ax.set_ylim(deepest, 0.0)
    ax.set_xlabel('distance along the path [m]')
    ax.set_ylabel('depth [m]')
    ax.set_title('side view (solids the path crosses in grey)')
    ax.legend(loc='lower right')


def run_metrics(run: dict, geometry: Geometry, goal: np.ndarray, name: str,
                goal_tolerance_m: float = 0.5, clearance: np.ndarray | None = None) -> dict:
    """The result JSON of ``run_scenario`` from a recorded run (wall time is not in a bag); a run
    without odometry is not reached.  ``clearance`` (N,) [m]: each point's, when already found.
    """
    m = trajectory_metrics(run['traj'], geometry, goal, goal_tolerance_m, 0.1, clearance)
    pl: PlannerStatus | None = run['planner']
    t_goal = run['reached_at'] if run['reached_at'] is not None else m.time_to_goal_s   # planner's word first
    if not len(run['traj']):
        t_goal = None                                  # nothing shows the vehicle got there
    return {'scene': name, 'reached_goal': t_goal is not None and not run['collision'],
            'collision': run['collision'], 'min_clearance_m': _r3(m.min_clearance_m),
            'time_to_goal_s': t_goal, 'path_length_m': round(m.path_length_m, 3),
            'sim_time_s': float(run['traj'][-1, 0]) if len(run['traj']) else 0.0, 'wall_time_s': None,
            'replans': pl.replans if pl is not None else sum(len(p) > 0 for p in run['plans']),
            'planning_ms': {'median': pl.planning_ms_median if pl is not None else 0.0,
                            'max': pl.planning_ms_max if pl is not None else 0.0},
            '_min_clearance_index': m.min_clearance_index}


def plot(run: dict, geometry: Geometry, start: np.ndarray, goal: np.ndarray, metrics: dict,
         out: str | Path, title: str, scene: Scene | None = None, tracks: list[Track] | None = None) -> None:
    """Write the picture (PNG, Agg backend); ``geometry`` the obstacles that stand still, ``tracks``
    the moving ones.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    three_d = scene is not None and scene.is_3d
    if three_d:
        fig, (ax, ax_side) = plt.subplots(2, 1, figsize=(7, 10.5), dpi=100, height_ratios=[2, 1])
        side_view(ax_side, run, scene)
    else:
        fig, ax = plt.subplots(figsize=(7, 7), dpi=100)
    cm = run['costmap']
    if cm is not None:
        v = np.asarray(cm.data, np.int16).reshape(cm.info.height, cm.info.width)
        shade = np.where(v >= 98, 0.55, np.where(v > 0, 0.85, np.where(v == 0, 1.0, 0.95)))
        x0, y0, r = cm.info.origin.position.x, cm.info.origin.position.y, cm.info.resolution
        ax.imshow(shade, origin='lower', cmap='gray', vmin=0, vmax=1,
                  extent=(x0, x0 + cm.info.width * r, y0, y0 + cm.info.height * r))
    for c in geometry.circles:
        ax.add_patch(plt.Circle(c[:2], c[2], color='black'))
    for p in geometry.polygons:
        ax.fill(p[:, 0], p[:, 1], color='black')
    for p in run['plans']:
        if len(p):
            ax.plot(p[:, 0], p[:, 1], color='tab:blue', alpha=0.15, lw=1)
    tr = run['traj']
    if len(tr) > 1:
        segs = np.stack([tr[:-1, 1:3], tr[1:, 1:3]], axis=1)
        lc = LineCollection(segs, cmap='viridis', array=tr[1:, 3], linewidths=2)
        ax.add_collection(lc)
        fig.colorbar(lc, ax=ax, fraction=0.046, label='speed [m/s]')
        i = metrics['_min_clearance_index']
        if metrics['min_clearance_m'] is not None and i >= 0:
            ax.plot(tr[i, 1], tr[i, 2], 'rx', ms=10, mew=2,
                    label=f'least clearance {metrics["min_clearance_m"]:.2f} m')
        draw_tracks(ax, tracks or [], tr)
    ax.plot(*start, 'bs', ms=8, label='start')
    ax.plot(*goal, 'g*', ms=14, label='goal')
    ax.set_aspect('equal')
    ax.set_xlabel('x (east) [m]')
    ax.set_ylabel('y (north) [m]')
    ax.set_title(title)
    ax.legend(loc='lower right')
    fig.savefig(out)
    plt.close(fig)


def _is_3d_markers(markers) -> bool:
    return markers is not None and any(m.ns in ('solids', 'seabed') for m in markers.markers)


def plot_bag(bag: str | Path, out: str | Path, scene_file: str | Path | None = None) -> dict:
    """Read a bag, write its picture, return the metrics (JSON-ready: ``None`` for what is not known)."""
    run = load_run(bag)
    scene = None
    tracks: list[Track] = []
    if scene_file is not None:
        scene = load_scene(scene_file)
        name = scene.name
        start, goal = np.array([scene.start.x, scene.start.y]), np.array([scene.goal.x, scene.goal.y])
        metrics = scene_metrics(run, scene, run_metrics(run, scene.static_geometry, goal, name))
        geometry, tracks = scene.static_geometry, scene_tracks(run, scene)
    elif run['markers'] is not None:
        geometry, pts = geometry_from_markers(run['markers'])
        name = Path(bag).name
        start, goal = pts.get('start', np.zeros(2)), pts.get('goal', np.zeros(2))
        if _is_3d_markers(run['markers']):
            log.warning('%s: a 3-D run: its clearance needs the scene\'s solids (pass --scene); '
                        'min_clearance_m is null', bag)
            metrics = run_metrics(run, geometry, goal, name, clearance=np.full(len(run['traj']), np.inf))
            metrics.update(min_clearance_m=None, min_clearance_static_m=None, min_clearance_moving_m=None,
                           _min_clearance_index=-1)
        else:
            tracks, static, moving = marker_tracks(run)
            metrics = run_metrics(run, geometry, goal, name, clearance=np.minimum(static, moving))
            moving_ids = {t.index for t in tracks}
            geometry = merge([g for i, g in marker_obstacles(run['markers']).items() if i not in moving_ids])
            metrics.update(min_clearance_static_m=_r3(float(static.min())) if geometry.circles.size or
                           geometry.polygons else None,
                           min_clearance_moving_m=_r3(float(moving.min())) if tracks and len(moving) else None)
    else:
        raise BagError(f'{bag}: no /scene/markers in the bag; pass --scene')
    plot(run, geometry, start, goal, metrics, out, f'{name}: {"reached" if metrics["reached_goal"] else "not reached"}',
         scene, tracks)
    metrics.pop('_min_clearance_index')
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in metrics.items()}


def main(argv: list[str] | None = None) -> None:
    """``plot_run BAG [--scene FILE] -o run.png``."""
    ap = argparse.ArgumentParser(prog='plot_run', description=__doc__.split('\n\n')[0])
    ap.add_argument('bag', help='rosbag2 folder')
    ap.add_argument('--scene', help='scene YAML (default: /scene/markers in the bag)')
    ap.add_argument('-o', '--output', default='run.png', help='PNG file to write')
    args = ap.parse_args(argv)
    try:
        check_output_file(args.output, '-o')                    # before the work: a directory, no folder
        metrics = plot_bag(args.bag, args.output, args.scene)
    except (BagError, SceneError, BadInput) as exc:
        print(f'plot_run: {exc}', file=sys.stderr)
        sys.exit(2)
    print(json.dumps(metrics, allow_nan=False))
