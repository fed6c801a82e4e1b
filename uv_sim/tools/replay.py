"""Replay a recorded run's inputs into the plain mapper and navigator and compare their outputs.

A bag of a closed-loop run holds the inputs (``/scan`` or ``/sonar/points``, ``/odom``,
``/goal_pose``, ``/tf_static``, in 3-D ``/altitude``), what the mapper and planner made of them
(``/costmap`` or ``/voxel_map``, ``/plan``) and ``/mapper/integrated``: the stamp of every reading the
live mapper integrated.  :func:`replay_planning` reads the bag in its time order and drives the same
plain objects the nodes hold — :class:`uv_planning.mapper.Mapper` and the planner's
:class:`uv_planning.navigator.Navigator` — straight from it, with no DDS in between, so the replay
never loses a message itself.  It feeds the mapper exactly the readings the live mapper integrated
(those it skipped, because it fell behind or dropped them, are skipped here too), so the rebuilt maps
are the recorded ones, stamp for stamp and cell for cell, unless the recorder missed an integrated
reading; the report says which (:class:`ReplayReport`).

A bag without ``/mapper/integrated`` (recorded before the mapper published it) is replayed with every
reading, and what the live run missed is estimated from the live mapper's counters in
``/diagnostics`` (:func:`live_scan_gaps`).

The planner is driven on map events only (:class:`PlannerReplay`): plans the live planner made on its
control timer (a recovery, a static map) are not a function of the stamps and are not replayed.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uv_common.status import MapperStatus

# The live mapper counts a scan once odometry has reached its stamp: a scan this much older than
# a diagnostic [s] must have been counted by then (odometry at 10 Hz or more, pose_tolerance 0.2 s).
COUNT_LAG_S = 0.5
INTEGRATED_TOPIC = '/mapper/integrated'


@dataclass(frozen=True)
class ScanGap:
    """Between two live mapper diagnostics (stamps [s]), ``missing`` bag scans were not integrated
    live (``missing > 0``), or the live mapper integrated scans the bag lacks (``missing < 0``:
    the recorder missed them).  ``dropped`` is what the mapper itself counted as dropped there.
    """

    after_s: float
    until_s: float
    missing: int
    dropped: int

    def describe(self) -> str:
        """One phrase."""
        what = (f'{self.missing} scans the live mapper never integrated' if self.missing > 0 else
                f'{-self.missing} scans the recorder missed' if self.missing < 0 else
                f'{self.dropped} scans the live mapper dropped')
        return f'{what} in {self.after_s:.2f}..{self.until_s:.2f} s'


@dataclass
class ReplayReport:
    """Recorded against replayed outputs, and what the live run, the recorder and the replay missed."""

    map_topic: str = '/costmap'    # what the mapper's maps are: /costmap (2-D) or /voxel_map (3-D)
    costmaps_recorded: int = 0
    costmaps_equal: int = 0
    plans_recorded: int = 0
    plans_replayed: int = 0
    plans_equal: int = 0           # leading recorded plans equal to the replayed ones, in order
    first_plan_difference: str = ''  # where the first plan that differs differs
    differing_costmaps: list[tuple[int, int]] = field(default_factory=list)   # stamps (sec, ns)
    scans_in_bag: int = 0          # sensor readings (scans or clouds) in the bag
    live_record: bool = False      # the bag holds /mapper/integrated
    live_integrated: int = 0       # readings the live mapper integrated, by its record
    live_skipped: list[float] = field(default_factory=list)     # bag readings it did not integrate [s]
    recorder_missed: list[float] = field(default_factory=list)  # integrated readings the bag lacks [s]
    live_diagnostics: int = 0      # live mapper diagnostics found in the bag
    live_gaps: list[ScanGap] = field(default_factory=list)      # estimated, without the record only
    replay_scans_integrated: int = 0
    replay_scans_dropped: int = 0  # by the replayed mapper (no odometry near the stamp, ...)
    replay_drop_reasons: list[str] = field(default_factory=list)

    @property
    def exact(self) -> bool:
        """Every recorded costmap and plan was reproduced."""
        return (self.costmaps_equal == self.costmaps_recorded
                and self.plans_equal == self.plans_recorded and self.plans_recorded > 0)

    @property
    def replay_expected(self) -> int:
        """Readings the replay had to integrate: the live run's that the bag holds (all the bag's
        without the record).
        """
        return self.live_integrated - len(self.recorder_missed) if self.live_record else self.scans_in_bag

    @property
    def replay_missed(self) -> int:
        """Readings the replay had to integrate and did not (dropped by the replayed mapper)."""
        return self.replay_expected - self.replay_scans_integrated

    @property
    def inputs_complete(self) -> bool:
        """The replay had every input the live mapper used and integrated them all: then it must be
        exact.  Without the record: the live counters show no gap either.
        """
        if self.live_record:
            return not self.recorder_missed and self.replay_missed == 0
        return self.live_diagnostics > 0 and not self.live_gaps and self.replay_missed == 0

    @property
    def first_gap_s(self) -> float | None:
        """Where the first missing input lies [s], if any."""
        if self.live_record:
            return min(self.recorder_missed) if self.recorder_missed else None
        starts = [g.after_s for g in self.live_gaps]
        return min(starts) if starts else None

    @property
    def first_difference_s(self) -> float | None:
        """Stamp [s] of the first recorded costmap that did not come back, if any."""
        return min(sec + ns * 1e-9 for sec, ns in self.differing_costmaps) if self.differing_costmaps else None

    def explanation(self) -> str:
        """Why the replay could not be exact, from the inputs that were missing; '' when nothing was."""
        parts = []
        if self.live_record:
            if self.recorder_missed:
                parts.append(f'{len(self.recorder_missed)} readings the live mapper integrated are not in the bag '
                             f'(the recorder missed them; first at {min(self.recorder_missed):.2f} s)')
        else:
            parts += [g.describe() for g in self.live_gaps]
            if self.live_diagnostics == 0:
                parts.append('no live mapper diagnostics in the bag (cannot tell what the live run dropped)')
        if self.replay_missed:
            parts.append(f'the replay integrated {self.replay_scans_integrated} of the {self.replay_expected} '
                         f'readings it was given ({"; ".join(sorted(set(self.replay_drop_reasons))[:3])})')
        return '; '.join(parts)

    def summary(self) -> str:
        """One line for logs."""
        maps = 'costmaps' if self.map_topic == '/costmap' else f'{self.map_topic} maps'
        line = (f'{self.costmaps_equal}/{self.costmaps_recorded} {maps} and {self.plans_equal}/'
                f'{self.plans_recorded} plans reproduced ({self.plans_replayed} replayed)')
        if self.live_record:
            line += (f'; the live mapper integrated {self.live_integrated} of the bag\'s {self.scans_in_bag} '
                     'readings, replayed exactly those')
        why = self.explanation()
        if not self.exact and self.first_difference_s is not None:
            line += f'; first difference at {self.first_difference_s:.2f} s'
        return f'{line}; missing inputs: {why}' if why else line


def live_scan_gaps(scan_stamps_s: list[float], diagnostics: list[tuple[float, int, int]]) -> list[ScanGap]:
    """Windows in which the live mapper missed scans the bag holds (or the bag missed scans), for a
    bag without ``/mapper/integrated``, from the mapper's counters.

    ``diagnostics`` are the live mapper's (stamp [s], scans integrated, scans dropped), in time
    order.  At a diagnostic stamped t the live mapper lacks at most ``upper`` = (bag scans stamped
    up to t) − (scans integrated) scans; some of these may only be pending (queued, or waiting for
    odometry).  A scan never integrated stays missing, so the count missing by t is the least
    ``upper`` of this and every later diagnostic (at the last one, which nothing follows, scans
    younger than ``COUNT_LAG_S`` are taken as pending).  A window is reported where that count grows, where the
    live mapper has more scans than the bag (the recorder missed some), or where its drop counter
    grows.
    """
    stamps = np.sort(np.asarray(scan_stamps_s, float))
    n = len(diagnostics)
    upper = [int(np.searchsorted(stamps, t, side='right')) - c for t, c, _ in diagnostics]
    missing = [0] * n
    least = np.inf
    for i in range(n - 1, -1, -1):
        least = min(least, upper[i])
        missing[i] = max(0, int(least))
    if n:                       # the last: what was missing before, or what is older than the lag
        t, c, _ = diagnostics[-1]
        lower = int(np.searchsorted(stamps, t - COUNT_LAG_S, side='right')) - c
        missing[-1] = min(max(missing[-2] if n > 1 else 0, lower, 0), max(upper[-1], 0))
    gaps: list[ScanGap] = []
    prev_t = float(stamps[0]) if len(stamps) else 0.0
    prev_missing = excess = prev_dropped = 0
    for i, (t, c, dropped) in enumerate(diagnostics):
        new_excess = max(excess, c - int(np.searchsorted(stamps, t, side='right')))
        if missing[i] > prev_missing or new_excess > excess or dropped > prev_dropped:
            count = missing[i] - prev_missing if missing[i] > prev_missing else -(new_excess - excess)
            gaps.append(ScanGap(prev_t, float(t), count, dropped - prev_dropped))
        prev_missing, excess, prev_dropped, prev_t = max(prev_missing, missing[i]), new_excess, dropped, float(t)
    return gaps


def read_live_mapper_diagnostics(bag_dir: str | Path, keys: tuple[str, str] = ('scans', 'dropped_scans')
                                 ) -> list[tuple[float, int, int]]:
    """(stamp [s], inputs integrated, inputs dropped) of every live mapper diagnostic in a bag
    (``keys``: the :class:`MapperStatus` fields that count them — scans in 2-D, clouds in 3-D).
    """
    from uv_common.status import StatusError
    from uv_sim.tools.bag import deserialize, read_messages
    out = []
    for m in read_messages(bag_dir, ['/diagnostics']):
        arr = deserialize(m)
        for st in arr.status:
            if not MapperStatus.is_from(st):
                continue
            try:
                s = MapperStatus.from_diagnostic(st)
            except StatusError:
                continue
            out.append((arr.header.stamp.sec + arr.header.stamp.nanosec * 1e-9, getattr(s, keys[0]),
                        getattr(s, keys[1])))
    return sorted(out)


def _costmap_cells(layers: Any) -> bytes:
    return np.ascontiguousarray(layers.costmap, np.int8).tobytes()


def _voxel_cells(layers: Any) -> bytes:
    return np.ascontiguousarray(layers.points, np.float32).tobytes()


def _read_scan(msg: Any, values: dict[str, Any]) -> Any:
    from uv_planning.conversions import read_scan
    return read_scan(msg)


def _read_cloud(msg: Any, values: dict[str, Any]) -> Any:
    from uv_planning.conversions import read_cloud
    return read_cloud(msg, values['sonar_range_max_m'])


#: What a replay reads and compares: 2-D, the radar's scans into /costmap; 3-D, the sonar's clouds
#: (placed through /tf_static) into /voxel_map.  ``read``: a bag message → the mapper's reading;
#: ``cells``: the published layers → the bytes of the recorded map's data.
REPLAY_2D = {'inputs': ['/scan', '/odom', '/goal_pose', '/tf_static'], 'sensor': '/scan', 'map': '/costmap',
             'counts': ('scans', 'dropped_scans'), 'read': _read_scan, 'cells': _costmap_cells}
REPLAY_3D = {'inputs': ['/sonar/points', '/odom', '/goal_pose', '/altitude', '/tf_static'],
             'sensor': '/sonar/points', 'map': '/voxel_map', 'counts': ('clouds', 'dropped_clouds'),
             'read': _read_cloud, 'cells': _voxel_cells}


class _QuietLog:
    """The logger :func:`uv_common.odometry.read_odometry` warns on: the replay counts, it does not log."""

    def warning(self, *args: Any, **kwargs: Any) -> None:
        pass


def _node_values(params: Iterable[Any], params_file: Path | None, name: str, extra: dict[str, Any]) -> dict[str, Any]:
    """A node's parameter values: its rows' defaults, then its parameter file's, then ``extra``."""
    import yaml
    values = {p.name: p.default for p in params}
    if params_file is not None and params_file.exists():
        data = yaml.safe_load(params_file.read_text()) or {}
        values.update((data.get(name) or {}).get('ros__parameters') or {})
    values.update(extra)
    return {k: float(v) if isinstance(values.get(k), float) and isinstance(v, int) else v for k, v in values.items()}


def _stamp(st: Any) -> tuple[int, int]:
    return int(st.sec), int(st.nanosec)


class PlannerReplay:
    """The planner node's behaviour (:class:`uv_planning.planner.Planner`, the code the node runs)
    fed from the replay: odometry, goals, altitude and the rebuilt maps → the ``/plan`` s it
    publishes, as the node writes them ((N, 3) positions [m]).
    """

    def __init__(self, values: dict[str, Any]) -> None:
        from uv_planning.mission import Waypoint, parse_waypoints
        from uv_planning.planner import Planner
        self.p = values
        self.planner = Planner(values)
        self.plans: list[np.ndarray] = []
        mission = parse_waypoints(values.get('waypoints', ''))      # the start-up mission, as the node
        goal_given = np.isfinite(values['goal_x']) and np.isfinite(values['goal_y'])
        if mission:
            if goal_given:
                mission.append(Waypoint(values['goal_x'], values['goal_y']))
            self._publish(self.planner.start_mission(mission))
        elif goal_given:
            self._publish(self.planner.nav.set_goal(values['goal_x'], values['goal_y']))

    def odometry(self, o: Any, now_s: float) -> None:
        """A validated ``/odom`` (:class:`uv_common.odometry.OdomSample`) taken at ``now_s`` [s]."""
        for out in self.planner.odometry(o, now_s):
            self._publish(out)

    def goal(self, msg: Any) -> None:
        """A ``/goal_pose`` (the node's checks: frame map, finite)."""
        p = msg.pose.position
        if msg.header.frame_id != 'map' or not np.isfinite([p.x, p.y]).all():
            return
        self._publish(self.planner.goal(p.x, p.y, p.z, msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9))

    def altitude(self, msg: Any) -> None:
        """An ``/altitude`` ``Range`` (3-D; the node's checks)."""
        self.planner.altitude(msg.range, msg.min_range, msg.max_range, msg.header.frame_id)

    def map(self, pub: Any, grid: Any, now_s: float) -> None:
        """A :class:`~uv_planning.mapper.Publication` of the mapper on ``grid``, read as the node
        reads the messages (``/costmap`` through its bytes: a float32 resolution; 3-D: the float32
        ``/voxel_map`` centres).
        """
        from types import SimpleNamespace

        from uv_planning.conversions import grid_bytes, read_grid
        from uv_planning.grid_parts import GridMap
        if self.p['mode'] == '3d':
            world_map: Any = np.ascontiguousarray(pub.layers.points, np.float32).astype(float)
        else:
            stamp = SimpleNamespace(sec=pub.stamp[0], nanosec=pub.stamp[1])
            world_map = GridMap(*read_grid(grid_bytes(pub.layers.costmap, grid, 'map', stamp))[2:])
        for out in self.planner.map(pub.stamp_s, world_map, now_s):
            self._publish(out)

    def tracks(self, tracks: Any, now_s: float) -> None:
        """The mapper's tracks of one reading (:class:`~uv_planning.tracks.TrackSet`), read as the
        node reads ``/obstacles`` (through the message).
        """
        from uv_planning.track_messages import tracks_from_msg, tracks_to_msg
        got = tracks_from_msg(tracks_to_msg(tracks))
        if not isinstance(got, str):
            self._publish(self.planner.tracks(got, now_s))

    def _publish(self, out: Any) -> None:
        if out.plan is None:
            return
        pts = np.asarray(out.plan, float)
        if not (pts.ndim == 2 and pts.shape[1] == 3):
            pts = np.hstack([pts.reshape(-1, 2), np.full((len(pts), 1), -self.p['depth_m'])])
        self.plans.append(pts)


def replay_planning(bag_dir: str | Path, rate: float = 0.0, timeout_s: float = 600.0,
                    scene_file: str | Path | None = None, params_dir: str | Path | None = None,
                    overrides: dict[str, dict[str, Any]] | None = None) -> ReplayReport:
    """Drive a fresh mapper and navigator from ``bag_dir``'s inputs and compare (module docstring);
    ``timeout_s`` bounds the wall time (``rate`` is not used: nothing is played in real time).  A bag
    with ``/voxel_map`` is a 3-D run: its clouds go into a 3-D mapper and navigator, with
    ``params_dir``'s files and what ``scene_file`` implies (bounds, depth); a 2-D bag uses the nodes'
    defaults, ``params_dir``'s files when given, and what ``scene_file`` implies when given (bounds,
    depth, a mission's ``waypoints``).

    ``overrides`` (node → name → value): parameters the live run was given on top of its files.

    Raises:
        ValueError: a 3-D bag without the scene file or the 3-D parameter folder.
        TimeoutError: the replay took longer than ``timeout_s``.
    """
    from uv_common.frames import Mount, MountTable
    from uv_common.messages import msg_to_path
    from uv_common.odometry import read_odometry
    from uv_planning import planner_setup
    from uv_planning.kernels import warm_kernels
    from uv_planning.mapper import BASE_FRAME, make_mapper, odometry_pose
    from uv_planning.mapper import PARAMS as MAPPER_PARAMS
    from uv_sim.tools.bag import deserialize, read_messages, read_topics

    three_d = '/voxel_map' in read_topics(bag_dir)
    kind = REPLAY_3D if three_d else REPLAY_2D
    implied: dict[str, dict[str, Any]] = {'mapper': {}, 'planner': {}}
    if three_d:
        if scene_file is None or params_dir is None:
            raise ValueError('a 3-D replay needs the scene file and the 3-D parameter folder')
        from uv_sim.tools.run_config import load_scene_input, scenario_parameters
        implied = scenario_parameters(load_scene_input(scene_file), scene_file, 0.0, None)
    elif scene_file is not None:                        # 2-D: the scene's bounds and mission, as the live run had
        from uv_sim.tools.run_config import load_scene_input, scenario_parameters
        implied = scenario_parameters(load_scene_input(scene_file), scene_file, 0.0, None)
    folder = Path(params_dir) if params_dir is not None else None
    values = {name: _node_values(rows, folder / f'{name}.yaml' if folder else None, name,
                                 {k: v for k, v in implied[name].items() if k != 'use_sim_time'})
              for name, rows in (('mapper', MAPPER_PARAMS), ('planner', planner_setup.PARAMS))}
    for name, given in (overrides or {}).items():
        if name in values:
            values[name].update(given)                 # what the live run was given on top of its files
    mv = values['mapper']
    warm_kernels(three_d)

    # What the live run made, and which readings its mapper integrated.
    recorded_plans = [msg_to_path(deserialize(m)) for m in read_messages(bag_dir, ['/plan'])]
    recorded_maps = [deserialize(m) for m in read_messages(bag_dir, [kind['map']])]
    headers = (deserialize(m) for m in read_messages(bag_dir, [INTEGRATED_TOPIC]))
    record = {(_stamp(h.stamp), h.frame_id) for h in headers}
    diagnostics = read_live_mapper_diagnostics(bag_dir, kind['counts'])

    mapper = make_mapper(mv, MountTable(BASE_FRAME, [Mount.from_xyz_rpy(
        BASE_FRAME, mv['radar_frame'], mv['radar_mount_xyz'], mv['radar_mount_rpy'])]))
    planner = PlannerReplay(values['planner'])
    quiet = _QuietLog()
    maps: dict[tuple[int, int], bytes] = {}
    in_bag: list[tuple[tuple[int, int], str]] = []
    drops: list[str] = []
    deadline = time.monotonic() + timeout_s

    def emit(out: Any, now_s: float) -> None:
        drops.extend(out.dropped)
        for tp in out.tracks:                              # the node publishes them first, as here
            planner.tracks(tp.tracks, now_s)
        for pub in out.publications:
            layers = pub.layers
            maps.setdefault(pub.stamp, kind['cells'](layers))
            planner.map(pub, layers.grid if layers.grid is not None else mapper.map.grid, now_s)

    for m in read_messages(bag_dir, kind['inputs']):
        if time.monotonic() > deadline:
            raise TimeoutError(f'replay of {bag_dir} took longer than {timeout_s:g} s')
        now_s = m.stamp_ns * 1e-9
        if m.topic == '/odom':
            o = read_odometry(quiet, m.data)
            if o is not None:
                emit(mapper.take_odometry(o.t_s, odometry_pose(o)), now_s)
                planner.odometry(o, now_s)
        elif m.topic == kind['sensor']:
            msg = deserialize(m)
            key = (_stamp(msg.header.stamp), msg.header.frame_id)
            in_bag.append(key)
            if record and key not in record:
                continue                                   # the live mapper did not integrate it
            got = kind['read'](msg, mv)
            out = mapper.drop(got) if isinstance(got, str) else mapper.take_reading(got)
            emit(out, now_s)
        elif m.topic == '/tf_static':
            for t in deserialize(m).transforms:
                tr, q = t.transform.translation, t.transform.rotation
                try:
                    mapper.add_mount(Mount.from_transform(t.header.frame_id, t.child_frame_id,
                                                          (tr.x, tr.y, tr.z), (q.x, q.y, q.z, q.w)))
                except ValueError:
                    continue
        elif m.topic == '/goal_pose':
            planner.goal(deserialize(m))
        elif m.topic == '/altitude':
            planner.altitude(deserialize(m))

    def seconds(key: tuple[tuple[int, int], str]) -> float:
        return key[0][0] + key[0][1] * 1e-9

    bag_keys = set(in_bag)
    report = ReplayReport(
        map_topic=kind['map'], costmaps_recorded=len(recorded_maps), plans_recorded=len(recorded_plans),
        plans_replayed=len(planner.plans), scans_in_bag=len(in_bag), live_record=bool(record),
        live_integrated=len(record), live_skipped=sorted(seconds(k) for k in bag_keys - record) if record else [],
        recorder_missed=sorted(seconds(k) for k in record - bag_keys), live_diagnostics=len(diagnostics),
        live_gaps=[] if record else live_scan_gaps([seconds(k) for k in in_bag], diagnostics),
        replay_scans_integrated=mapper.integrated, replay_scans_dropped=mapper.dropped, replay_drop_reasons=drops)
    for m in recorded_maps:
        key = _stamp(m.header.stamp)
        if maps.get(key) == bytes(np.asarray(m.data, np.int8)):
            report.costmaps_equal += 1
        else:
            report.differing_costmaps.append(key)
    for rec, rep in zip(recorded_plans, planner.plans):
        if rec.shape != rep.shape or not np.array_equal(rec, rep):
            report.first_plan_difference = (f'plan {report.plans_equal + 1}: recorded {rec.shape[0]} poses '
                                            f'from {rec[:1].round(3).tolist()}, replayed {rep.shape[0]} from '
                                            f'{rep[:1].round(3).tolist()}')
            break
        report.plans_equal += 1
    return report
