"""CPU cost of the nodes at real time, next to the rclpy floor, and the in-process speed (issue 17).

    python bench/bench_cpu.py                       # both clocks, 25 s windows on fig3d, then run_scenario
    python bench/bench_cpu.py --clock wall --window-s 20 --no-inprocess
    python bench/bench_cpu.py --env UV_NODE_EXECUTOR=single   # an environment variable for the nodes

The four nodes run as separate processes from this source tree (``python -c 'from <module> import
main; main()' --ros-args --params-file config/<node>.yaml -p ...``, the parameters of
``uv_sim.tools.run_config.scenario_parameters``), at real time on one of two clocks (``--clock``):

- ``wall``: no ``/clock``; vehicle_sim steps on the node (system) clock and every node runs on it —
  the shape on a vehicle, where the sensors and the thrusters are real and nothing owns time;
- ``sim``: vehicle_sim owns ``/clock`` at real-time factor 1 and the others follow it
  (``use_sim_time``), as ``run_scenario`` runs them: every node also takes ``/clock`` (50 Hz).

This process sends the goal (``uv_sim.tools.monitor.Monitor``) and, once the vehicle has driven
``--settle-s`` (by the odometry's stamps), reads each process's CPU time (utime + stime of
``/proc/<pid>/stat``) at the start and end of a ``--window-s`` window.

Next to them run the floors: do-nothing rclpy nodes (callbacks that return) that take every message
of each vehicle-side node's topics with a callback, with its timers, on the same clock; and the
generic floor of ``/work/shared/measured.md`` (``/odom``, ``/scan``, ``/costmap``, ``/local_plan``,
one 10 Hz timer) on the SingleThreadedExecutor and the EventsExecutor; and a node with one 20 Hz
timer and nothing else, whose sim-clock row less its wall-clock row is what ``/clock`` costs a
node.  The nodes themselves read ``/odom`` (the regulator ``/local_plan`` too) when they compute
(``uv_common.ros.PolledInput``), so they can cost less than their floor.  The nodes' floors run
on the nodes' executor (``spin_main``: rclpy's EventsExecutor, or the SingleThreadedExecutor with
``--env UV_NODE_EXECUTOR=single``);
EventsExecutor floors spin with ``spin_once(timeout_sec=1.0)`` in a loop (``EventsExecutor.spin()``
busy-waits a core in this rclpy: ``BENCH_EVENTS_SPIN=1`` shows it).

Last row: the closed loop in one process (``python -m uv_sim.tools.scenario --scene ... --json``), real-time
factor = sim_time_s / wall_time_s, with its outcome.

Targets: mapper + planner + regulator <= 12 % of one core, regulator <= 2 %, in-process >= 25x.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

NODES = {'vehicle_sim': 'uv_sim.vehicle_sim_node', 'mapper': 'uv_planning.mapper_node',
         'planner': 'uv_planning.planner_node', 'regulator': 'uv_control.regulator_node'}
VEHICLE_SIDE = ('mapper', 'planner', 'regulator')

# Floors: (subscriptions (topic, type, qos name), timer periods [s]) per node; 'generic' is the
# floor of measured.md.
FLOORS: dict[str, tuple[list[tuple[str, str, str]], list[float]]] = {
    'mapper': ([('/scan', 'sensor_msgs.msg.LaserScan', 'SENSOR'),
                ('/odom', 'nav_msgs.msg.Odometry', 'RELIABLE_10')], [1.0]),
    'planner': ([('/costmap', 'nav_msgs.msg.OccupancyGrid', 'LATCHED'),
                 ('/odom', 'nav_msgs.msg.Odometry', 'RELIABLE_10'),
                 ('/goal_pose', 'geometry_msgs.msg.PoseStamped', 'RELIABLE_1')], [0.1, 1.0]),
    'regulator': ([('/odom', 'nav_msgs.msg.Odometry', 'RELIABLE_10'),
                   ('/local_plan', 'nav_msgs.msg.Path', 'RELIABLE_1')], [0.05, 1.0]),
    'timer': ([], [0.05]),        # one 20 Hz timer: on the sim clock it wakes with /clock (what /clock costs)
    'generic': ([('/odom', 'nav_msgs.msg.Odometry', 'RELIABLE_10'),
                 ('/scan', 'sensor_msgs.msg.LaserScan', 'SENSOR'),
                 ('/costmap', 'nav_msgs.msg.OccupancyGrid', 'LATCHED'),
                 ('/local_plan', 'nav_msgs.msg.Path', 'RELIABLE_1')], [0.1]),
}

_WARM_UP = ('from uv_sim.scene import load_scene; from uv_sim.tools.warmup import warm_kernels; '
            'import sys; scene = load_scene(sys.argv[1]); warm_kernels(scene.is_3d, scene)')   # as run_as_processes


def cpu_seconds(pid: int) -> float:
    """utime + stime [s] of a process (all its threads) from /proc/<pid>/stat."""
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def thread_cpu_seconds(pid: int) -> dict[str, float]:
    """utime + stime [s] per thread name (the Python main thread as 'main') of a process."""
    out: dict[str, float] = {}
    for task in os.listdir(f'/proc/{pid}/task'):
        try:
            with open(f'/proc/{pid}/task/{task}/stat') as f:
                head, tail = f.read().rsplit(')', 1)
        except OSError:
            continue
        name = 'main' if int(task) == pid else head.split('(', 1)[1]
        fields = tail.split()
        out[name] = out.get(name, 0.0) + (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')
    return out


def run_floor(kind: str, use_sim_time: bool, events: bool) -> None:
    """The do-nothing node of ``FLOORS[kind]``; spins until SIGINT."""
    import importlib

    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from uv_common import ros as rc
    rclpy.init()
    node = rclpy.create_node(f'floor_{kind}_{"sim" if use_sim_time else "wall"}',
                             parameter_overrides=[Parameter('use_sim_time', value=use_sim_time)])
    subs, periods = FLOORS[kind]
    for topic, type_path, qos in subs:
        module, name = type_path.rsplit('.', 1)
        node.create_subscription(getattr(importlib.import_module(module), name), topic,
                                 lambda _msg: None, getattr(rc, qos))
    for period in periods:
        node.create_timer(period, lambda: None)
    if events:
        from rclpy.experimental import EventsExecutor
        executor = EventsExecutor()
    else:
        executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        if events and os.environ.get('BENCH_EVENTS_SPIN') == '1':
            executor.spin()                             # busy-waits in this rclpy (measured.md)
        while rclpy.ok():
            executor.spin_once(timeout_sec=1.0)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def _ros_arg(value: object) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    return str(value)


def start_processes(scene_file: Path, floors: list[tuple[str, bool, bool]], env: dict[str, str],
                    log_dir: Path | None, sim_time: bool = True) -> dict[str, subprocess.Popen]:
    """The four nodes (sources of this tree) and the floor nodes, each a process.  ``sim_time``:
    vehicle_sim owns ``/clock`` at real-time factor 1 and the others follow it; else every node is on
    the wall clock and there is no ``/clock`` (the shape on a vehicle).
    """
    from uv_sim.tools.run_config import load_scene_input, scenario_parameters
    params = scenario_parameters(load_scene_input(scene_file), scene_file, 1.0, None)
    if not sim_time:
        params['vehicle_sim']['publish_clock'] = False
        for name in VEHICLE_SIDE:
            params[name]['use_sim_time'] = False
    procs: dict[str, subprocess.Popen] = {}
    if log_dir:
        log_dir.mkdir(parents=True, exist_ok=True)

    def spawn(name: str, cmd: list[str]) -> None:
        out = open(log_dir / f'{name}.log', 'w') if log_dir else subprocess.DEVNULL  # noqa: SIM115
        procs[name] = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=out, stderr=subprocess.STDOUT)

    for name, module in NODES.items():
        cmd = [sys.executable, '-c', f'from {module} import main; main()', '--ros-args',
               '--params-file', str(ROOT / 'config' / f'{name}.yaml')]
        for k, v in params[name].items():
            cmd += ['-p', f'{k}:={_ros_arg(v)}']
        spawn(name, cmd)
    for kind, sim, events in floors:
        spawn(floor_name(kind, sim, events),
              [sys.executable, str(Path(__file__).resolve()), '--floor', kind]
              + (['--sim-time'] if sim else []) + (['--events'] if events else []))
    return procs


def floor_name(kind: str, sim: bool, events: bool) -> str:
    """Row label of a floor process."""
    return f'floor {kind} ({"sim" if sim else "wall"} time{", events" if events else ""})'


def peak_rss_mib(pid: int) -> float:
    """VmHWM [MiB] of a live process (nan once it has gone)."""
    try:
        with open(f'/proc/{pid}/status') as f:
            for line in f:
                if line.startswith('VmHWM:'):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return math.nan


class NoDriving(RuntimeError):
    """The vehicle did not drive before the deadline, or a node exited first: ``exit_codes`` of
    the processes that had ended and every process's ``rss_mib`` then."""

    def __init__(self, message: str, exit_codes: dict[str, int], rss_mib: dict[str, float]) -> None:
        super().__init__(message)
        self.exit_codes, self.rss_mib = exit_codes, rss_mib


def measure(scene_file: Path, window_s: float, settle_s: float, floors: list[tuple[str, bool, bool]],
            env: dict[str, str], log_dir: Path | None,
            profile_dir: Path | None = None, sim_time: bool = True,
            start_wait_s: float = 120.0) -> tuple[dict[str, float], dict]:
    """% of one core of each process over the window, and what the run did meanwhile (with each
    process's peak RSS [MiB] at the window's end, ``info['rss_mib']``).  :class:`NoDriving` when the
    vehicle does not drive within ``start_wait_s`` [s wall] or a process exits first."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from uv_sim.tools.monitor import Monitor
    from uv_sim.tools.run_config import load_scene_input
    from uv_sim.tools.runner import stop_processes
    scene = load_scene_input(scene_file)
    ctx = Context()
    rclpy.init(context=ctx, args=[])
    node = rclpy.create_node('bench_cpu_monitor', context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    monitor = Monitor(node, scene)
    procs = start_processes(scene_file, floors, env, log_dir, sim_time)
    info: dict = {}
    try:
        deadline = time.monotonic() + start_wait_s
        t0 = None                                        # the first /odom stamp (wall clock: not 0)
        while t0 is None or monitor.t - t0 < settle_s:   # start-up, goal, first plans
            if t0 is None and monitor.last is not None:
                t0 = monitor.t
            executor.spin_once(timeout_sec=0.05)
            monitor.end_reason(math.inf)
            dead = {n: p.poll() for n, p in procs.items() if p.poll() is not None}
            if time.monotonic() > deadline or dead:
                raise NoDriving(f'a node exited (exit codes {dead})' if dead else
                                f'no driving after {start_wait_s:g} s (t {monitor.t - (t0 or 0.0):.1f} s)',
                                dead, {n: peak_rss_mib(p.pid) for n, p in procs.items()})
        spies = profile(procs, window_s, profile_dir) if profile_dir else []
        cpu0 = {n: cpu_seconds(p.pid) for n, p in procs.items()}
        thr0 = {n: thread_cpu_seconds(p.pid) for n, p in procs.items()}
        wall0, sim0 = time.monotonic(), monitor.t
        reason = None
        while time.monotonic() - wall0 < window_s and reason is None:
            executor.spin_once(timeout_sec=0.05)
            reason = monitor.end_reason(math.inf)
        cpu1 = {n: cpu_seconds(p.pid) for n, p in procs.items()}
        thr1 = {n: thread_cpu_seconds(p.pid) for n, p in procs.items()}
        wall = time.monotonic() - wall0
        for spy in spies:
            spy.wait(timeout=30)
        info = {'window_wall_s': wall, 'window_sim_s': monitor.t - sim0, 'ended': reason,
                'replans': monitor.result.replans,
                'rss_mib': {n: peak_rss_mib(p.pid) for n, p in procs.items()},
                'threads_percent': {n: {t: round(100.0 * (v - thr0[n].get(t, 0.0)) / wall, 2)
                                        for t, v in thr1[n].items() if v - thr0[n].get(t, 0.0) > 0}
                                    for n in procs}}
        return {n: 100.0 * (cpu1[n] - cpu0[n]) / wall for n in procs}, info
    finally:
        stop_processes(list(procs.values()))
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def profile(procs: dict[str, subprocess.Popen], window_s: float, out_dir: Path) -> list[subprocess.Popen]:
    """py-spy (``pip install py-spy``) on each node process over the window: collapsed stacks
    ``<out_dir>/<node>.txt`` (flamegraph format; with BENCH_NATIVE=1 the C frames too, sampled
    blocking, and idle samples then included).
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    spy = Path(sys.executable).parent / 'py-spy'
    mode = ['--native'] if os.environ.get('BENCH_NATIVE') == '1' else ['--nonblocking']   # native: blocking
    return [subprocess.Popen([str(spy), 'record', '--pid', str(procs[n].pid), '--duration', str(int(window_s)),
                              '--rate', '200', '--format', 'raw'] + mode + [
                              '--output', str(out_dir / f'{n}.txt')],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for n in NODES]


def in_process(scene_file: Path, env: dict[str, str]) -> dict:
    """``run_scenario --json`` in a fresh process; its result with the real-time factor."""
    import resource
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run([sys.executable, '-m', 'uv_sim.tools.scenario', '--scene', str(scene_file), '--json'],
                         cwd=ROOT, env=env, capture_output=True, text=True, check=False)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu_s = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    lines = out.stdout.strip().splitlines()
    if not lines:
        raise RuntimeError(f'run_scenario printed nothing: {out.stderr[-2000:]}')
    r = json.loads(lines[-1])
    r['rtf'] = r['sim_time_s'] / r['wall_time_s'] if r['wall_time_s'] else float('nan')
    r['process_cpu_s'] = cpu_s          # the whole process, start-up (imports, numba cache) included
    return r


def print_table(cpu: dict[str, float], info: dict, floors: list[tuple[str, bool, bool]],
                runs: list[dict], events: bool, sim_time: bool = True) -> None:
    """The table of the issue: node, % of one core, ratio to its floor (on the nodes' executor)."""
    print('clock: ' + ('simulated (vehicle_sim owns /clock at real-time factor 1; nodes use_sim_time)' if sim_time
                       else 'wall (no /clock; every node on the system clock, as on a vehicle)'))
    print(f'window: {info["window_wall_s"]:.1f} s wall, {info["window_sim_s"]:.1f} s of stamps'
          + (f' (run ended early: {info["ended"]})' if info['ended'] else ''))
    print(f'| {"process":34s} | % of one core | floor [%] | ratio to floor |')
    print(f'|{"-" * 36}|---------------|-----------|----------------|')
    for name in NODES:
        fl = cpu.get(floor_name(name, sim_time, events)) if name in FLOORS else None
        ratio = f'{cpu[name] / fl:14.1f}' if fl else f'{"—":>14s}'
        print(f'| {name:34s} | {cpu[name]:13.1f} | {fl if fl else float("nan"):9.1f} | {ratio} |')
    side = sum(cpu[n] for n in VEHICLE_SIDE)
    side_floor = sum(cpu.get(floor_name(n, sim_time, events), 0.0) for n in VEHICLE_SIDE)
    print(f'| {"mapper + planner + regulator":34s} | {side:13.1f} | {side_floor:9.1f} | '
          f'{side / side_floor if side_floor else float("nan"):14.1f} |')
    for kind, sim, events in floors:
        name = floor_name(kind, sim, events)
        print(f'| {name:34s} | {cpu[name]:13.1f} | {"":9s} | {"":14s} |')
    for r in runs:
        print(f'| {"in-process fig3d (run_scenario)":34s} | {r["rtf"]:12.1f}x | real time | '
              f'{r["end_reason"]}, t_goal {r["time_to_goal_s"]} s, clearance {r["min_clearance_m"]} m, '
              f'replans {r["replans"]} |')
    for name in NODES:
        threads = ', '.join(f'{t} {v:.1f}' for t, v in sorted(info['threads_percent'][name].items(),
                                                              key=lambda kv: -kv[1]))
        print(f'  threads of {name} [% of one core]: {threads}')
    print(f'targets ({"sim" if sim_time else "wall"} clock): vehicle side {side:.1f} % (<= 12), '
          f'regulator {cpu["regulator"]:.1f} % (<= 2)'
          + (f', in-process {max(r["rtf"] for r in runs):.1f}x (>= 25)' if runs else ''))


def main(argv: list[str] | None = None) -> None:
    """Command line; see the module docstring."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--scene', default=str(ROOT / 'config' / 'scenes' / 'fig3d.yaml'))
    ap.add_argument('--window-s', type=float, default=25.0, help='measurement window [s wall]')
    ap.add_argument('--settle-s', type=float, default=4.0, help='sim time before the window [s]')
    ap.add_argument('--env', action='append', default=[], metavar='KEY=VALUE',
                    help='environment variable for the node processes and the in-process run')
    ap.add_argument('--clock', choices=('both', 'sim', 'wall'), default='both',
                    help='sim: vehicle_sim owns /clock at real-time factor 1; wall: no /clock, every node on '
                    'the system clock (the shape on a vehicle); both: one window each (default)')
    ap.add_argument('--no-floors', action='store_true', help='only the four nodes')
    ap.add_argument('--no-inprocess', action='store_true', help='skip the run_scenario row')
    ap.add_argument('--inprocess-runs', type=int, default=1)
    ap.add_argument('--only-inprocess', action='store_true')
    ap.add_argument('--logs', help='folder for the processes\' output')
    ap.add_argument('--json', help='also write the figures to this file')
    ap.add_argument('--profile', help='py-spy each node over the window into this folder (the CPU '
                    'figures then include the sampling cost)')
    ap.add_argument('--floor', choices=sorted(FLOORS), help=argparse.SUPPRESS)
    ap.add_argument('--sim-time', action='store_true', help=argparse.SUPPRESS)
    ap.add_argument('--events', action='store_true', help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.floor:
        run_floor(args.floor, args.sim_time, args.events)
        return
    env = dict(os.environ, PYTHONPATH=str(ROOT), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    for item in args.env:
        k, _, v = item.partition('=')
        env[k] = v
    subprocess.run([sys.executable, '-c', _WARM_UP, args.scene], cwd=ROOT, env=env, check=False)
    scene = Path(args.scene).resolve()
    events = env.get('UV_NODE_EXECUTOR', 'events') != 'single'
    modes = {'both': (False, True), 'sim': (True,), 'wall': (False,)}[args.clock]
    tables = []
    for sim_time in ([] if args.only_inprocess else modes):
        floors: list[tuple[str, bool, bool]] = []
        if not args.no_floors:    # each node's floor on the nodes' executor; the generic one on both
            floors = [(n, sim_time, events) for n in VEHICLE_SIDE] + [('timer', sim_time, events)] + [
                ('generic', sim_time, ev) for ev in (False, True)]
        cpu, info = measure(scene, args.window_s, args.settle_s, floors, env,
                            Path(args.logs) if args.logs else None,
                            Path(args.profile) if args.profile else None, sim_time)
        tables.append((cpu, info, floors, sim_time))
    runs = [] if args.no_inprocess else [in_process(scene, env) for _ in range(args.inprocess_runs)]
    for cpu, info, floors, sim_time in tables:
        print_table(cpu, info, floors, runs, events, sim_time)
        print()
    for r in runs:
        print(f'in-process: {r["rtf"]:.1f}x real time (sim / wall of the loop); process CPU '
              f'{r["process_cpu_s"]:.2f} s for {r["sim_time_s"]:.1f} s sim; {json.dumps(r)}')
    if args.json:
        Path(args.json).write_text(json.dumps({'sim' if t[3] else 'wall': {'cpu_percent': t[0], 'window': t[1]}
                                               for t in tables} | {'inprocess': runs}, indent=1))


if __name__ == '__main__':
    main()
