"""Running a whole system: all four nodes in one process under simulated time, or each as its
own OS process (the deployment shape), watched by a :class:`~uv_sim.tools.monitor.Monitor`.

sim → radar → mapper → planner → regulator → sim; the simulator owns ``/clock`` (as fast as it can
in one process); the scene's goal goes out on ``/goal_pose``.  The run ends when the vehicle is
within the goal tolerance and nearly still, on a collision, on the timeout, or when the planner has
reported the goal unreachable for ``unreachable_s`` of simulated time.
"""

from __future__ import annotations

import signal
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uv_common.ros import make_executor
from uv_sim.tools.monitor import Monitor
from uv_sim.tools.result import ScenarioResult
from uv_sim.tools.run_config import (
    NODE_NAMES,
    BadInput,
    check_overrides,
    check_params_dir,
    load_scene_input,
    scenario_parameters,
)

WALL_TIMEOUT_S = 900.0      # a run's wall-clock limit by default [s]


def declared_parameters() -> dict[str, list[Any]]:
    """The parameter rows (``uv_common.ros.Param``) each node declares."""
    from uv_control import regulator_node
    from uv_planning import mapper_node, planner_node
    from uv_sim import vehicle_sim_node
    modules = {'vehicle_sim': vehicle_sim_node, 'mapper': mapper_node, 'planner': planner_node,
               'regulator': regulator_node}
    return {name: list(modules[name].PARAMS) for name in NODE_NAMES}


def run_scenario(scene_file: str | Path, params_dir: str | Path | None = None,
                 overrides: dict[str, dict[str, Any]] | None = None, timeout_s: float = 240.0,
                 quiet: bool = True, unreachable_s: float = 5.0, wall_timeout_s: float = WALL_TIMEOUT_S,
                 bag_dir: str | Path | None = None, storage: str = 'mcap', truth_tracks: bool = False
                 ) -> ScenarioResult:
    """Run a scene end to end in this process under simulated time; see the module docstring.
    ``truth_tracks``: ``/obstacles`` from the scene's truth (:mod:`uv_sim.tools.truth_tracks_node`),
    not from the mapper's tracker, to take the tracker out of the loop.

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
    node_classes = {'vehicle_sim': VehicleSimNode, 'mapper': MapperNode, 'planner': PlannerNode,
                    'regulator': RegulatorNode}

    scene = load_scene_input(scene_file)
    tables = declared_parameters()
    params_dir = check_params_dir(params_dir, tables)
    check_overrides(overrides or {}, tables)
    params = scenario_parameters(scene, scene_file, 0.0, overrides)
    from uv_sim.tools.warmup import warm_kernels
    warm_kernels(scene.is_3d, scene)          # no node stalls on compilation once time runs
    ctx = Context()
    rclpy.init(context=ctx, args=[])
    nodes: list[Any] = []
    executor = make_executor(ctx)
    try:
        for name in NODE_NAMES:
            cls = node_classes[name]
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
            from uv_sim.tools.bag import BagError
            from uv_sim.tools.bag_record_node import BagRecordNode
            try:
                rec = BagRecordNode(context=ctx, parameter_overrides=[
                    Parameter('output', value=str(bag_dir)), Parameter('storage', value=storage),
                    Parameter('discovery_period_s', value=0.05), Parameter('use_sim_time', value=True)])
            except (BagError, OSError) as exc:
                raise BadInput(f'--bag {bag_dir}: {exc}') from exc
            nodes.append(rec)
            executor.add_node(rec)
        if truth_tracks:
            from uv_sim.tools.truth_tracks_node import TruthTracksNode
            feeder = TruthTracksNode(str(scene_file), context=ctx,
                                     parameter_overrides=[Parameter('use_sim_time', value=True)])
            nodes.append(feeder)
            executor.add_node(feeder)
        wire_in_process(nodes)
        mon_node = rclpy.create_node('scenario_monitor', context=ctx)
        nodes.append(mon_node)
        executor.add_node(mon_node)
        monitor = Monitor(mon_node, scene, unreachable_s=unreachable_s, subscribe_odom=False,
                          goal_listeners=('planner', 'bag_record') if bag_dir is not None else ('planner',))
        nodes[0].odom_taps.append(monitor.on_odom)      # the simulator's /odom, no DDS hop
        return _watch(executor, monitor, timeout_s, wall_timeout_s, quiet)
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def wire_in_process(nodes: Sequence[Any]) -> None:
    """In one process the simulator (the first node) sets the other nodes' clocks each tick
    (:class:`uv_common.ros.ClockDriver`: no ``/clock`` round trip) and hands its ``/odom`` bytes
    straight to the nodes' polled ``/odom`` inputs (:meth:`uv_common.ros.PolledInput.feed_locally`:
    no DDS hop).  ``/clock`` and ``/odom`` are still published for whatever else listens.  A node's
    watchdog on the clock owner's death (the regulator's) is turned off: the owner is this process.
    """
    from uv_common.ros import ClockDriver
    sim, driver = nodes[0], ClockDriver()
    for node in nodes[1:]:
        driver.drive(node)
        if hasattr(node, 'clock_in_process'):        # a wall-clock watchdog on the clock owner: moot here
            node.clock_in_process()
        for polled in getattr(node, 'polled_inputs', ()):
            if polled.topic == '/odom' and polled.raw:
                sim.odom_taps.append(polled.feed_locally())
    sim.clock_driver = driver


def _watch(executor: Any, monitor: Monitor, timeout_s: float, wall_timeout_s: float,
           quiet: bool, faults: FaultPlan | None = None) -> ScenarioResult:
    """Spin until the monitor says the run is over (or the wall-clock limit).

    While the goal is not acknowledged, the monitor is asked after every callback (whether the
    planner listens is graph state); then its own callbacks ask and stop the spin, so the run ends
    after the same message as it would if asked after every callback.
    """
    import gc

    from rclpy.task import Future
    gc.collect()
    gc.freeze()                           # the nodes' long-lived objects: never scanned again
    thresholds = gc.get_threshold()
    gc.set_threshold(50_000, 20, 100)     # the loop makes many short-lived objects, few cycles
    try:
        return _spin(executor, monitor, timeout_s, wall_timeout_s, quiet, Future, faults)
    finally:
        gc.set_threshold(*thresholds)
        gc.unfreeze()


def _spin(executor: Any, monitor: Monitor, timeout_s: float, wall_timeout_s: float, quiet: bool,
          future_type: Any, faults: FaultPlan | None = None) -> ScenarioResult:
    """The loop of :func:`_watch` (with faults to do, it looks every 50 ms of wall time)."""
    wall0 = last = time.monotonic()
    while True:
        if faults is not None:
            faults.tick(monitor.t, monitor.speed)
        if monitor.polling() or faults is not None:
            executor.spin_once(timeout_sec=0.05)
            reason = monitor.end_reason(timeout_s)
        else:
            future = future_type()
            monitor.watch(timeout_s, future, wall0 + wall_timeout_s)
            left = wall_timeout_s - (time.monotonic() - wall0)
            executor.spin_until_future_complete(future, timeout_sec=max(min(left, 2.0), 0.0) + 0.01)
            reason = future.result() if future.done() else None
        if reason is None and time.monotonic() - wall0 > wall_timeout_s:
            reason = 'wall-clock timeout'
        if reason is not None:
            monitor.ended = reason
            return monitor.finish(reason, time.monotonic() - wall0)
        if not quiet and time.monotonic() - last >= 2.0:
            last = time.monotonic()
            print(monitor.progress_line(), file=sys.stderr)


def _ros_arg(value: Any) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    return str(value)


_WARM_UP = ('import sys; from uv_sim.scene import load_scene; from uv_sim.tools.warmup import warm_kernels; '
            'scene = load_scene(sys.argv[1]); warm_kernels(scene.is_3d, scene)')


def warm_compiled_kernels(scene_file: str | Path) -> None:
    """Compile (or load from numba's cache) the kernels the executables will call on this scene
    (the simulator's too), once, in a process that imports the package as they do, so no node
    stalls on compilation mid-run.
    """
    import subprocess
    import tempfile
    with tempfile.TemporaryDirectory() as cwd:                  # not the source tree
        subprocess.run([sys.executable, '-c', _WARM_UP, str(Path(scene_file).resolve())], cwd=cwd, check=False,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


FAULT_ACTIONS = ('kill', 'stop', 'cont', 'restart')


@dataclass(frozen=True)
class Fault:
    """A fault done to a node's process at sim time ``at_s`` [s]: ``kill`` (SIGKILL), ``stop``
    (SIGSTOP), ``cont`` (SIGCONT) or ``restart`` (start it again with its command).
    """

    at_s: float
    node: str
    action: str

    def __post_init__(self) -> None:
        if self.action not in FAULT_ACTIONS or self.node not in NODE_NAMES:
            raise ValueError(f'fault {self.action!r} on {self.node!r}: want one of {FAULT_ACTIONS} on one of '
                             f'{NODE_NAMES}')


class FaultPlan:
    """Does the faults to the node processes as sim time passes them, and keeps the vehicle's
    (sim time [s], speed [m/s]) at every look, so a test can see what the vehicle did meanwhile.
    """

    def __init__(self, faults: Sequence[Fault], start: Callable[[str], Any], procs: dict[str, Any],
                 after_mps: float = 0.0) -> None:
        self.todo = sorted(faults, key=lambda f: f.at_s)
        self.start, self.procs = start, procs
        self.after_mps = after_mps
        self.t0_s: float | None = 0.0 if after_mps <= 0.0 else None
        self.trace: list[tuple[float, float]] = []
        self.done: list[tuple[float, Fault]] = []

    def tick(self, t_s: float, speed_mps: float) -> None:
        """At each look of the watch loop: the faults now due (their ``at_s`` counted from
        :attr:`t0_s`, the first look at which the vehicle went at ``after_mps`` or faster, or
        from the start when ``after_mps`` is 0).
        """
        self.trace.append((t_s, speed_mps))
        if self.t0_s is None:
            if speed_mps < self.after_mps:
                return
            self.t0_s = t_s
        while self.todo and self.t0_s + self.todo[0].at_s <= t_s:
            f = self.todo.pop(0)
            proc = self.procs[f.node]
            if f.action == 'restart':
                if proc.poll() is None:
                    proc.kill()
                proc.wait()
                self.procs[f.node] = self.start(f.node)
            elif proc.poll() is None:
                proc.send_signal({'kill': signal.SIGKILL, 'stop': signal.SIGSTOP, 'cont': signal.SIGCONT}[f.action])
            self.done.append((t_s, f))


def run_as_processes(scene_file: str | Path, real_time_factor: float = 10.0,
                     params_dir: str | Path | None = None, timeout_s: float = 240.0,
                     wall_timeout_s: float = 600.0, quiet: bool = True,
                     log_dir: str | Path | None = None, bag_dir: str | Path | None = None,
                     faults: Sequence[Fault] = (), fault_plan: list[FaultPlan] | None = None,
                     truth_tracks: bool = False, faults_after_mps: float = 0.0) -> ScenarioResult:
    """The deployment shape: each node its own OS process, as ``ros2 run uv_navigation <node>
    --ros-args --params-file config/<node>.yaml`` starts it; this process only watches.  ``faults``
    are done to the processes on the way (the :class:`FaultPlan` is appended to ``fault_plan``), their
    times counted from when the vehicle first goes at ``faults_after_mps`` [m/s] (0: from the start);
    with faults the processes talk over UDP loopback only (:data:`~uv_common.ros.KILLABLE_PROCESS_ENV`).
    ``truth_tracks``: one more process publishes ``/obstacles`` from the scene's truth.
    """
    import os
    import shutil
    import subprocess

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from uv_common.ros import KILLABLE_PROCESS_ENV

    scene = load_scene_input(scene_file)
    params_dir = check_params_dir(params_dir, declared_parameters())
    params = scenario_parameters(scene, scene_file, real_time_factor, None)
    warm_compiled_kernels(scene_file)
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
        if truth_tracks:
            commands.append(('truth_tracks', [sys.executable, '-m', 'uv_sim.tools.truth_tracks_node',
                                              str(scene_file)]))
        by_name = dict(commands)
        env = {**os.environ, **(KILLABLE_PROCESS_ENV if faults else {})}

        def start(name: str) -> subprocess.Popen:
            out = open(logs / f'{name}.log', 'a') if logs else subprocess.DEVNULL  # noqa: SIM115
            proc = subprocess.Popen(by_name[name], stdout=out, stderr=subprocess.STDOUT, env=env)
            procs.append(proc)
            return proc

        running = {name: start(name) for name, _ in commands}
        plan = FaultPlan(faults, start, running, faults_after_mps) if faults else None
        if plan is not None and fault_plan is not None:
            fault_plan.append(plan)
        listeners = ('planner', 'bag_record') if bag_dir is not None else ('planner',)
        monitor = Monitor(node, scene, goal_listeners=listeners)
        return _watch(executor, monitor, timeout_s, wall_timeout_s, quiet, plan)
    finally:
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGCONT)     # a stopped process cannot take the Ctrl-C
        stop_processes(procs)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def stop_processes(procs: list[Any]) -> None:
    """Ctrl-C to every process still running, then up to 10 s each to exit before it is killed."""
    import subprocess
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for p in procs:
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
