"""``run_scenario``: the whole loop in one process under simulated time, and its result.

sim → radar → mapper → planner → regulator → sim, the four nodes on one rclpy executor in a private
Context; the simulator owns ``/clock`` and runs as fast as it can; the scene's goal goes out on
``/goal_pose``.  The run ends when the vehicle is within the goal tolerance and nearly still, on a
collision, on the timeout, or when the planner has reported the goal unreachable for
``unreachable_s`` of simulated time.

Exit codes: 0 reached without collision, 1 not reached, 2 bad input.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from uv_sim.metrics import trajectory_metrics

NODE_NAMES = ('vehicle_sim', 'mapper', 'planner', 'regulator')


@dataclass
class ScenarioResult:
    """The JSON of ``interfaces.md`` (and the reason the run ended)."""

    scene: str
    reached_goal: bool = False
    collision: bool = False
    min_clearance_m: float = math.inf
    time_to_goal_s: float | None = None
    path_length_m: float = 0.0
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    replans: int = 0
    planning_ms: dict[str, float] = field(default_factory=lambda: {'median': 0.0, 'max': 0.0})
    end_reason: str = ''
    final_speed_mps: float = 0.0
    trajectory: list = field(default_factory=list, repr=False)   # (t, x, y, speed); not in JSON

    @property
    def exit_code(self) -> int:
        """0 reached without collision, 1 otherwise."""
        return 0 if self.reached_goal and not self.collision else 1

    def to_json(self) -> str:
        """One line of JSON, numbers rounded for reading."""
        d = asdict(self)
        d.pop('trajectory')
        for k, v in d.items():
            if isinstance(v, float):
                d[k] = round(v, 3) if math.isfinite(v) else None
        d['planning_ms'] = {k: round(v, 2) for k, v in self.planning_ms.items()}
        return json.dumps(d)


class BadInput(Exception):
    """A scene, parameter file or override that cannot be used (exit code 2)."""


def parse_overrides(items: list[str]) -> dict[str, dict[str, Any]]:
    """``node.param=value`` strings (value in YAML) into {node: {param: value}}."""
    out: dict[str, dict[str, Any]] = {}
    for item in items:
        key, sep, raw = item.partition('=')
        node, dot, param = key.partition('.')
        if not sep or not dot or node not in NODE_NAMES or not param:
            raise BadInput(f'--set {item!r}: expected NODE.PARAM=VALUE with NODE one of '
                           f'{", ".join(NODE_NAMES)}')
        out.setdefault(node, {})[param] = yaml.safe_load(raw)
    return out


def default_params_dir() -> Path:
    """``config/`` of the source tree, else ``share/uv_navigation/config`` of the install."""
    here = Path(__file__).resolve().parent.parent / 'config'
    if (here / 'planner.yaml').is_file():
        return here
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory('uv_navigation')) / 'config'
    except Exception:  # noqa: BLE001 - no ament index: fall back to the source layout
        return here


class Monitor:
    """Watches a run from the outside, as any node could: ``/odom``, ``/diagnostics``; sends the
    goal on ``/goal_pose``.  Works the same in-process and against separate processes.
    """

    def __init__(self, node: Any, scene: Any, goal_tolerance_m: float, settle_speed_mps: float = 0.1,
                 unreachable_s: float = 5.0, goal_subscribers: int = 1) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseStamped
        from nav_msgs.msg import Odometry

        from uv_sim.ros_common import RELIABLE_1, RELIABLE_10
        self.node, self.scene = node, scene
        self.tol, self.settle, self.unreachable_s = goal_tolerance_m, settle_speed_mps, unreachable_s
        self.goal = np.array([scene.goal.x, scene.goal.y])
        self.goal_subscribers = goal_subscribers      # the planner, and a recorder if any
        self.result = ScenarioResult(scene=scene.name)
        self.last: np.ndarray | None = None
        self.speed = 0.0
        self.t = 0.0
        self.goal_sent_at: float | None = None
        self.planner_has_goal = False
        self.failure: str | None = None
        self.unreachable_since: float | None = None
        self.goal_pub = node.create_publisher(PoseStamped, '/goal_pose', RELIABLE_1)
        node.create_subscription(Odometry, '/odom', self.on_odom, RELIABLE_10)
        node.create_subscription(DiagnosticArray, '/diagnostics', self.on_diagnostics, RELIABLE_10)

    def on_odom(self, msg: Any) -> None:
        p = msg.pose.pose.position
        xy = np.array([p.x, p.y])
        self.last = xy
        tw = msg.twist.twist.linear
        self.speed = math.hypot(tw.x, tw.y)
        self.t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self.result.trajectory.append((self.t, p.x, p.y, self.speed))

    def on_diagnostics(self, msg: Any) -> None:
        for st in msg.status:
            values = {kv.key: kv.value for kv in st.values}
            if st.name == 'vehicle_sim' and values.get('collision') == 'True':
                self.result.collision = True
            if st.name == 'planner':
                self.result.replans = int(values.get('replans', 0))
                self.result.planning_ms = {'median': float(values.get('planning_ms_median', 0.0)),
                                           'max': float(values.get('planning_ms_max', 0.0))}
                self.planner_has_goal = st.message != 'waiting for a goal'
                if st.message == 'goal reached' and not self.result.reached_goal:
                    self.result.reached_goal, self.result.time_to_goal_s = True, self.t
                self.failure = st.message if st.level == ERROR_LEVEL else None

    def send_goal(self) -> None:
        """(Re)send the goal until the planner reports it has one."""
        from geometry_msgs.msg import PoseStamped
        if self.planner_has_goal or self.last is None or self.goal_pub.get_subscription_count() < self.goal_subscribers:
            return
        if self.goal_sent_at is not None and self.t - self.goal_sent_at < 2.0:
            return
        msg = PoseStamped()
        msg.header.frame_id = 'map'
        msg.header.stamp.sec = int(self.t)
        msg.header.stamp.nanosec = int((self.t % 1.0) * 1e9)
        msg.pose.position.x, msg.pose.position.y = float(self.goal[0]), float(self.goal[1])
        msg.pose.position.z = -self.scene.start.depth
        msg.pose.orientation.w = 1.0
        self.goal_pub.publish(msg)
        self.goal_sent_at = self.t

    def end_reason(self, timeout_s: float) -> str | None:
        """Why the run is over, or None while it goes on."""
        self.send_goal()
        r = self.result
        if r.collision:
            return 'collision'
        if self.last is not None and float(np.hypot(*(self.goal - self.last))) <= self.tol \
                and self.speed < self.settle and not r.reached_goal:
            r.reached_goal, r.time_to_goal_s = True, self.t
        if r.reached_goal:
            return 'reached'
        if self.failure is not None:
            self.unreachable_since = self.t if self.unreachable_since is None else self.unreachable_since
            if self.t - self.unreachable_since >= self.unreachable_s and self.speed < self.settle:
                return f'unreachable ({self.failure})'
        else:
            self.unreachable_since = None
        if self.t >= timeout_s:
            return 'timeout'
        return None

    def progress_line(self) -> str:
        d = float(np.hypot(*(self.goal - self.last))) if self.last is not None else math.inf
        return (f'[{self.scene.name}] t={self.t:6.1f} s  to goal {d:5.2f} m  speed {self.speed:4.2f} m/s'
                f'  replans {self.result.replans}')

    def finish(self, reason: str, wall_s: float) -> ScenarioResult:
        r = self.result
        m = trajectory_metrics(np.array(r.trajectory).reshape(-1, 4), self.scene.geometry, self.goal,
                               self.tol, self.settle)
        r.min_clearance_m, r.path_length_m = m.min_clearance_m, m.path_length_m
        r.end_reason, r.wall_time_s, r.sim_time_s, r.final_speed_mps = reason, wall_s, self.t, self.speed
        return r


ERROR_LEVEL = b'\x02'


def _load(scene_file: str | Path) -> Any:
    from uv_sim.scene import SceneError, load_scene
    try:
        return load_scene(scene_file)
    except SceneError as exc:
        raise BadInput(str(exc)) from exc


def scenario_parameters(scene: Any, scene_file: str | Path, real_time_factor: float,
                        overrides: dict[str, dict[str, Any]] | None) -> dict[str, dict[str, Any]]:
    """Per-node parameters a scene implies (bounds, depth, clock), then the user's overrides."""
    b = scene.bounds
    params: dict[str, dict[str, Any]] = {
        'vehicle_sim': {'scene_file': str(scene_file), 'publish_clock': True,
                        'real_time_factor': float(real_time_factor)},
        'mapper': {'x_min': b.x_min, 'y_min': b.y_min, 'x_max': b.x_max, 'y_max': b.y_max,
                   'use_sim_time': True},
        'planner': {'depth_m': scene.start.depth, 'use_sim_time': True},
        'regulator': {'depth_m': scene.start.depth, 'use_sim_time': True},
    }
    for node, values in (overrides or {}).items():
        params.setdefault(node, {}).update(values)
    return params


def _goal_tolerance(params_dir: Path, params: dict[str, dict[str, Any]]) -> float:
    tol = params.get('planner', {}).get('goal_tolerance_m')
    if tol is None:
        f = params_dir / 'planner.yaml'
        data = yaml.safe_load(f.read_text()) if f.is_file() else {}
        tol = ((data or {}).get('planner', {}).get('ros__parameters', {}) or {}).get('goal_tolerance_m', 0.5)
    return float(tol)


def run_scenario(scene_file: str | Path, params_dir: str | Path | None = None,
                 overrides: dict[str, dict[str, Any]] | None = None, timeout_s: float = 240.0,
                 quiet: bool = True, unreachable_s: float = 5.0, wall_timeout_s: float = 900.0,
                 bag_dir: str | Path | None = None, storage: str = 'mcap') -> ScenarioResult:
    """Run a scene end to end in this process under simulated time; see the module docstring.

    Raises:
        BadInput: the scene or a parameter is malformed.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.exceptions import InvalidParameterValueException
    from rclpy.parameter import Parameter

    from uv_control.regulator_node import RegulatorNode
    from uv_planning.mapper_node import MapperNode
    from uv_planning.planner_node import PlannerNode
    from uv_sim.scene import SceneError
    from uv_sim.vehicle_sim_node import VehicleSimNode

    scene = _load(scene_file)
    params_dir = Path(params_dir) if params_dir else default_params_dir()
    params = scenario_parameters(scene, scene_file, 0.0, overrides)
    ctx = Context()
    rclpy.init(context=ctx, args=[])
    nodes: list[Any] = []
    executor = make_executor(ctx)
    try:
        for name, cls in zip(NODE_NAMES, (VehicleSimNode, MapperNode, PlannerNode, RegulatorNode)):
            yaml_file = params_dir / f'{name}.yaml'
            cli = ['--ros-args', '--params-file', str(yaml_file)] if yaml_file.is_file() else []
            over = [Parameter(k, value=v) for k, v in params.get(name, {}).items()]
            try:
                node = cls(context=ctx, cli_args=cli, parameter_overrides=over)
            except (InvalidParameterValueException, SceneError, ValueError, TypeError) as exc:
                raise BadInput(f'{name}: {exc}') from exc
            nodes.append(node)
            executor.add_node(node)
        if bag_dir is not None:
            from uv_sim.bag import BagError
            from uv_sim.bag_record_node import BagRecordNode
            try:
                rec = BagRecordNode(context=ctx, parameter_overrides=[
                    Parameter('output', value=str(bag_dir)), Parameter('storage', value=storage),
                    Parameter('discovery_period_s', value=0.05), Parameter('use_sim_time', value=True)])
            except BagError as exc:
                raise BadInput(str(exc)) from exc
            nodes.append(rec)
            executor.add_node(rec)
        mon_node = rclpy.create_node('scenario_monitor', context=ctx)
        nodes.append(mon_node)
        executor.add_node(mon_node)
        monitor = Monitor(mon_node, scene, nodes[2].p['goal_tolerance_m'], unreachable_s=unreachable_s,
                          goal_subscribers=2 if bag_dir is not None else 1)
        return _watch(executor, monitor, timeout_s, wall_timeout_s, quiet)
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def _watch(executor: Any, monitor: Monitor, timeout_s: float, wall_timeout_s: float,
           quiet: bool) -> ScenarioResult:
    """Spin until the monitor says the run is over (or the wall-clock limit)."""
    wall0 = last = time.monotonic()
    while True:
        executor.spin_once(timeout_sec=0.05)
        reason = monitor.end_reason(timeout_s)
        if reason is None and time.monotonic() - wall0 > wall_timeout_s:
            reason = 'wall-clock timeout'
        if reason is not None:
            return monitor.finish(reason, time.monotonic() - wall0)
        if not quiet and time.monotonic() - last >= 2.0:
            last = time.monotonic()
            print(monitor.progress_line(), file=sys.stderr)


def make_executor(ctx: Any) -> Any:
    """Rclpy's EventsExecutor (much less overhead per callback) when UV_EXECUTOR is not
    ``single``, else the SingleThreadedExecutor.
    """
    from rclpy.executors import SingleThreadedExecutor
    if os.environ.get('UV_EXECUTOR', 'events') == 'single':
        return SingleThreadedExecutor(context=ctx)
    from rclpy.experimental import EventsExecutor
    return EventsExecutor(context=ctx)


def _ros_arg(value: Any) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    return str(value)


_WARM_UP = ('import numpy as np; from uv_planning.astar import astar; from uv_sim.dynamics import '
            'VehicleModel, VehicleParams; astar(np.ones((3, 3)), (0, 0), (2, 2)); '
            'VehicleModel(VehicleParams()).step(np.zeros(3), 0.01)')


def warm_compiled_kernels() -> None:
    """Compile (or load from numba's cache) the installed package's kernels once, in a process
    that imports it as the executables do, so no node stalls on compilation mid-run.
    """
    import subprocess
    import tempfile
    with tempfile.TemporaryDirectory() as cwd:                  # not the source tree
        subprocess.run([sys.executable, '-c', _WARM_UP], cwd=cwd, check=False,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def run_as_processes(scene_file: str | Path, real_time_factor: float = 10.0,
                     params_dir: str | Path | None = None, timeout_s: float = 240.0,
                     wall_timeout_s: float = 600.0, quiet: bool = True,
                     log_dir: str | Path | None = None, bag_dir: str | Path | None = None) -> ScenarioResult:
    """The deployment shape: each node its own OS process, as ``ros2 run uv_navigation <node>
    --ros-args --params-file config/<node>.yaml`` starts it; this process only watches.
    """
    import shutil
    import signal
    import subprocess

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    scene = _load(scene_file)
    params_dir = Path(params_dir) if params_dir else default_params_dir()
    params = scenario_parameters(scene, scene_file, real_time_factor, None)
    warm_compiled_kernels()
    bindir = Path(sys.executable).parent
    procs: list[subprocess.Popen] = []
    commands = []
    logs = Path(log_dir) if log_dir else None
    if logs:
        logs.mkdir(parents=True, exist_ok=True)
    ctx = Context()
    rclpy.init(context=ctx, args=[])
    node = rclpy.create_node('scenario_monitor', context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    try:
        for name in NODE_NAMES:
            exe = shutil.which(name, path=str(bindir)) or shutil.which(name)
            if exe is None:
                raise BadInput(f'executable {name} not found (is the package installed?)')
            cmd = [exe, '--ros-args', '--params-file', str(params_dir / f'{name}.yaml')]
            for k, v in params.get(name, {}).items():
                cmd += ['-p', f'{k}:={_ros_arg(v)}']
            commands.append((name, cmd))
        if bag_dir is not None:
            exe = shutil.which('bag_record', path=str(bindir)) or shutil.which('bag_record')
            if exe is None:
                raise BadInput('executable bag_record not found (is the package installed?)')
            commands.append(('bag_record', [exe, '--ros-args', '-p', f'output:={bag_dir}', '-p',
                                            'use_sim_time:=true', '-p', 'discovery_period_s:=0.1']))
            # Time starts once the mapper and the recorder listen, so the bag holds every input.
            commands = [(name, cmd + ['-p', 'wait_for_subscribers:=2'] if name == 'vehicle_sim' else cmd)
                        for name, cmd in commands]
        for name, cmd in commands:
            out = open(logs / f'{name}.log', 'w') if logs else subprocess.DEVNULL  # noqa: SIM115
            procs.append(subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT))
        monitor = Monitor(node, scene, _goal_tolerance(params_dir, params),
                          goal_subscribers=2 if bag_dir is not None else 1)
        return _watch(executor, monitor, timeout_s, wall_timeout_s, quiet)
    finally:
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def main(argv: list[str] | None = None) -> None:
    """``run_scenario --scene FILE [...]``: print the result JSON; exit 0/1/2."""
    ap = argparse.ArgumentParser(prog='run_scenario', description=__doc__.split('\n\n')[0])
    ap.add_argument('--scene', required=True, help='scene YAML file')
    ap.add_argument('--params-dir', help='folder with <node>.yaml parameter files '
                    '(default: the package config/)')
    ap.add_argument('--set', action='append', default=[], metavar='NODE.PARAM=VALUE',
                    help='override one parameter (repeatable)')
    ap.add_argument('--timeout-s', type=float, default=240.0, help='simulated-time limit [s]')
    ap.add_argument('--bag', help='record every topic into this rosbag2 folder (MCAP)')
    ap.add_argument('--plot', help='write a picture of the run (needs --bag)')
    ap.add_argument('--json', action='store_true', help='print only the result JSON on stdout')
    ap.add_argument('--quiet', action='store_true', help='no progress lines on stderr')
    args = ap.parse_args(argv)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    try:
        if args.plot and not args.bag:
            raise BadInput('--plot needs --bag')
        result = run_scenario(args.scene, args.params_dir, parse_overrides(args.set),
                              args.timeout_s, quiet=args.quiet or args.json, bag_dir=args.bag)
        if args.plot:
            from uv_sim.plot_run import plot_bag
            plot_bag(args.bag, args.plot, args.scene)
            if not args.json:
                print(f'run_scenario: bag in {args.bag}, picture in {args.plot}', file=sys.stderr)
    except BadInput as exc:
        print(f'run_scenario: {exc}', file=sys.stderr)
        sys.exit(2)
    if not args.json:
        status = 'REACHED' if result.exit_code == 0 else 'NOT REACHED'
        print(f'{result.scene}: {status} ({result.end_reason}) in {result.sim_time_s:.1f} s sim, '
              f'{result.wall_time_s:.1f} s wall; min clearance {result.min_clearance_m:.2f} m',
              file=sys.stderr)
    print(result.to_json())
    sys.exit(result.exit_code)


if __name__ == '__main__':
    main()
