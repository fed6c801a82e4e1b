"""``plot_run BAG [--scene FILE] -o run.png``: a picture of a recorded run, like the paper's Fig. 3.

True obstacles (from the scene, or ``/scene/markers`` in the bag), the last ``/costmap`` shaded,
every ``/plan`` faint, the trajectory coloured by speed, start and goal, the point of least
clearance marked; prints the metrics JSON (the keys of ``run_scenario``).  For a 3-D scene (given
with ``--scene``) the picture adds a side view — distance along the path against depth, with the
seabed and the solids' depth ranges the path crosses — and the metrics are the 3-D ones
(clearance to solids and seabed, ``min_altitude_m``, ``min_depth_m``, ``max_depth_m``).
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
from pathlib import Path

import numpy as np

from uv_common.status import NavState, PlannerStatus, SimulatorStatus, StatusError
from uv_sim.bag import BagError, deserialize, read_messages
from uv_sim.metrics import trajectory_metrics, trajectory_metrics_3d
from uv_sim.scene import Geometry, Scene, SceneError, load_scene
from uv_sim.solids import signed_distance

log = logging.getLogger(__name__)


def geometry_from_markers(markers) -> tuple[Geometry, dict[str, np.ndarray]]:
    """Obstacles (cylinders → circles, line lists → polygons) and start/goal from scene markers."""
    circles, polygons, points = [], [], {}
    for m in markers.markers:
        if m.ns in ('start', 'goal'):
            points[m.ns] = np.array([m.pose.position.x, m.pose.position.y])
        elif m.type == 3:                                          # CYLINDER
            circles.append([m.pose.position.x, m.pose.position.y, m.scale.x / 2.0])
        elif m.type == 5:                                          # LINE_LIST: polygon edges in order
            pts = [(p.x, p.y) for p in m.points]
            poly: list = []
            for a, b in zip(pts[0::2], pts[1::2]):
                poly.append(a)
                if np.allclose(b, poly[0]):
                    polygons.append(np.array(poly))
                    poly = []
    return Geometry(np.array(circles).reshape(-1, 3), polygons), points


def load_run(bag: str | Path) -> dict:
    """What the picture needs, read from a bag."""
    run: dict = {'traj': [], 'z': [], 'plans': [], 'costmap': None, 'markers': None,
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
            run['markers'] = msg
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


def metrics_3d(run: dict, scene: Scene, metrics: dict, goal_tolerance_m: float = 0.5) -> dict:
    """Replace the clearance by the 3-D one and add the 3-D keys (interfaces.md, "Three dimensions")."""
    tr = run['traj']
    traj = np.column_stack([tr[:, :3], run['z'], tr[:, 3]]) if len(tr) else np.zeros((0, 5))
    g = scene.goal
    m = trajectory_metrics_3d(traj, scene, np.array([g.x, g.y, -g.depth]), goal_tolerance_m, 0.1)
    metrics.update(min_clearance_m=round(m.min_clearance_m, 3), _min_clearance_index=m.min_clearance_index,
                   min_altitude_m=None if m.min_altitude_m is None else round(m.min_altitude_m, 3),
                   min_depth_m=m.min_depth_m, max_depth_m=m.max_depth_m)
    return metrics


def side_view(ax, run: dict, scene: Scene) -> None:
    """Distance along the path [m] against depth [m]: the solids' depth ranges crossed, the seabed."""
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
    solid = (signed_distance(scene.solids, pts, with_seabed=False) <= 0.0).reshape(len(xy), len(ds))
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
                goal_tolerance_m: float = 0.5) -> dict:
    """The result JSON of ``run_scenario`` from a recorded run (wall time is not in a bag)."""
    m = trajectory_metrics(run['traj'], geometry, goal, goal_tolerance_m, 0.1)
    pl: PlannerStatus | None = run['planner']
    t_goal = run['reached_at'] if run['reached_at'] is not None else m.time_to_goal_s   # planner's word first
    return {'scene': name, 'reached_goal': t_goal is not None and not run['collision'],
            'collision': run['collision'], 'min_clearance_m': round(m.min_clearance_m, 3),
            'time_to_goal_s': t_goal, 'path_length_m': round(m.path_length_m, 3),
            'sim_time_s': float(run['traj'][-1, 0]) if len(run['traj']) else 0.0, 'wall_time_s': None,
            'replans': pl.replans if pl is not None else sum(len(p) > 0 for p in run['plans']),
            'planning_ms': {'median': pl.planning_ms_median if pl is not None else 0.0,
                            'max': pl.planning_ms_max if pl is not None else 0.0},
            '_min_clearance_index': m.min_clearance_index}


def plot(run: dict, geometry: Geometry, start: np.ndarray, goal: np.ndarray, metrics: dict,
         out: str | Path, title: str, scene: Scene | None = None) -> None:
    """Write the picture (PNG, Agg backend)."""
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
        ax.plot(tr[i, 1], tr[i, 2], 'rx', ms=10, mew=2,
                label=f'least clearance {metrics["min_clearance_m"]:.2f} m')
    ax.plot(*start, 'bs', ms=8, label='start')
    ax.plot(*goal, 'g*', ms=14, label='goal')
    ax.set_aspect('equal')
    ax.set_xlabel('x (east) [m]')
    ax.set_ylabel('y (north) [m]')
    ax.set_title(title)
    ax.legend(loc='lower right')
    fig.savefig(out)
    plt.close(fig)


def plot_bag(bag: str | Path, out: str | Path, scene_file: str | Path | None = None) -> dict:
    """Read a bag, write its picture, return the metrics."""
    run = load_run(bag)
    scene = None
    if scene_file is not None:
        scene = load_scene(scene_file)
        geometry, name = scene.geometry, scene.name
        start, goal = np.array([scene.start.x, scene.start.y]), np.array([scene.goal.x, scene.goal.y])
    elif run['markers'] is not None:
        geometry, pts = geometry_from_markers(run['markers'])
        name = Path(bag).name
        start, goal = pts.get('start', np.zeros(2)), pts.get('goal', np.zeros(2))
    else:
        raise BagError(f'{bag}: no /scene/markers in the bag; pass --scene')
    metrics = run_metrics(run, geometry, goal, name)
    if scene is not None and scene.is_3d:
        metrics = metrics_3d(run, scene, metrics)
    plot(run, geometry, start, goal, metrics, out, f'{name}: {"reached" if metrics["reached_goal"] else "not reached"}',
         scene)
    metrics.pop('_min_clearance_index')
    return metrics


def main(argv: list[str] | None = None) -> None:
    """``plot_run BAG [--scene FILE] -o run.png``."""
    ap = argparse.ArgumentParser(prog='plot_run', description=__doc__.split('\n\n')[0])
    ap.add_argument('bag', help='rosbag2 folder')
    ap.add_argument('--scene', help='scene YAML (default: /scene/markers in the bag)')
    ap.add_argument('-o', '--output', default='run.png', help='PNG file to write')
    args = ap.parse_args(argv)
    try:
        metrics = plot_bag(args.bag, args.output, args.scene)
    except (BagError, SceneError) as exc:
        print(f'plot_run: {exc}', file=sys.stderr)
        sys.exit(2)
    print(json.dumps(metrics))
