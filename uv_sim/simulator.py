"""The simulated vehicle's behaviour as a plain object (no rclpy): the physics tick, the command
timeout, the collision check and the sensors' schedule.

``vehicle_sim`` feeds a :class:`Simulator` the thruster commands with their times and steps it
once per tick; each :meth:`Simulator.step` returns a :class:`SimStep` saying what the tick did
(time, pose, twist, a collision that began, the sensors due) and the node turns that into
messages.  The sensors are simulated where their mounts put them: the radar's fan is held level
against the vehicle's own roll and pitch (as the 2-D mapper assumes), the sonar turns with the
whole vehicle.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from uv_common.frames import Mount, PlanarMount, quaternion_from_rpy, rotation_matrix_from_rpy
from uv_common.status import Level, SimulatorStatus
from uv_sim.dynamics import VehicleModel
from uv_sim.radar import PlanarWorld, Radar, SolidWorld, Worlds
from uv_sim.scene import Scene
from uv_sim.solids import Solids
from uv_sim.sonar import Sonar, altitude
from uv_sim.spatial import LocalSolids

DIAGNOSTICS_PERIOD_S = 1.0      # the status, once a simulated second


class Output(enum.Enum):
    """What a tick can make due besides odometry."""

    SCAN = 'scan'
    SONAR = 'sonar'
    ALTITUDE = 'altitude'
    DIAGNOSTICS = 'diagnostics'


@dataclass(frozen=True)
class SimConfig:
    """The tick [s] and its RK4 substeps, the command timeout [s], the hull radius [m], what a
    collision does (``stop`` or ``continue``), the sensors' rates [Hz] (None = no such sensor) and
    whether the simulator owns time (else it follows the node clock from its first tick).
    """

    tick_s: float
    substeps: int
    command_timeout_s: float
    vehicle_radius_m: float
    collision_behavior: str
    radar_rate_hz: float
    sonar_rate_hz: float | None = None
    altimeter_rate_hz: float | None = None
    altimeter_range_max_m: float = 50.0
    owns_time: bool = True


@dataclass(frozen=True)
class Collision:
    """Where a collision began: ENU position [m] and distance [m] to the nearest obstacle."""

    position: tuple[float, float, float]
    distance_m: float


@dataclass(frozen=True)
class SimStep:
    """One tick: the time it ends at [s], pose (x, y, z [m] in ``map``, quaternion x, y, z, w), body
    twist (linear [m/s], angular [rad/s] in ``base_link``), the command applied [rev/min] (zero
    after the timeout), a collision that began on it, and what else is due now.
    """

    time_s: float
    pose: tuple[float, ...]
    twist: tuple[float, ...]
    command_rpm: np.ndarray
    collision: Collision | None
    due: frozenset[Output]


class Simulator:
    """The vehicle in its scene, stepped tick by tick, with its radar, sonar and altimeter."""

    def __init__(self, scene: Scene, model: VehicleModel, radar: Radar, cfg: SimConfig,
                 radar_mount: Mount, sonar: Sonar | None = None, sonar_mount: Mount | None = None) -> None:
        self.scene, self.model, self.radar, self.sonar, self.cfg = scene, model, radar, sonar, cfg
        self.worlds = Worlds(scene)                    # 2-D or 3-D, chosen once; moving obstacles at each time
        self._seabed = LocalSolids(Solids(seabed=scene.seabed))    # the altimeter's
        self.radar_mount = radar_mount
        self.sonar_mount = sonar_mount if sonar_mount is not None else Mount('base_link', 'sonar_link')
        self.time_s = 0.0
        self.cmd = np.zeros(3)
        self.cmd_time_s = -math.inf
        self.collided = False
        self._last_distance = (np.zeros(2), -math.inf)     # (where, distance [m]) last evaluated
        self._next = {Output.SCAN: 0.0, Output.SONAR: 0.0, Output.ALTITUDE: 0.0, Output.DIAGNOSTICS: 0.0}
        self._period = {Output.SCAN: 1.0 / cfg.radar_rate_hz, Output.DIAGNOSTICS: DIAGNOSTICS_PERIOD_S}
        if sonar is not None and cfg.sonar_rate_hz is not None:
            self._period[Output.SONAR] = 1.0 / cfg.sonar_rate_hz
        if cfg.altimeter_rate_hz is not None:
            self._period[Output.ALTITUDE] = 1.0 / cfg.altimeter_rate_hz

    # ---- inputs ------------------------------------------------------------------------------

    def command(self, rpm: np.ndarray, now_s: float) -> None:
        """A [left, vertical, right] command [rev/min] received at ``now_s`` [s]."""
        self.cmd = np.asarray(rpm, float)
        self.cmd_time_s = now_s

    # ---- the tick ----------------------------------------------------------------------------

    def step(self, now_s: float) -> SimStep:
        """Advance one tick from ``now_s`` [s] (the simulator's own time, or the node clock it follows)."""
        cfg = self.cfg
        if not cfg.owns_time and self.time_s == 0.0:     # following the node clock: start there
            self.time_s = now_s
            for k in self._next:
                self._next[k] = now_s
        cmd = self.cmd if now_s - self.cmd_time_s <= cfg.command_timeout_s else np.zeros(3)
        if not (self.collided and cfg.collision_behavior == 'stop'):
            self.model.step_many(cmd, cfg.tick_s / cfg.substeps, cfg.substeps)
        self.time_s += cfg.tick_s
        pos, rpy = self.model.pose_enu()
        collision = self.check_collision(pos)
        pose = (*map(float, pos), *quaternion_from_rpy(*map(float, rpy)))
        twist = tuple(map(float, self.model.twist_flu()))
        due = []
        for k, period in self._period.items():            # scan, sonar, altitude, diagnostics: in order
            if self.time_s >= self._next[k]:
                self._next[k] += period
                due.append(k)
        return SimStep(self.time_s, pose, twist, cmd, collision, frozenset(due))

    def check_collision(self, pos: np.ndarray) -> Collision | None:
        """The distance from the true ENU position [m] to the geometry; the collision when one begins
        here (``stop`` then holds the vehicle: its velocities go to zero).
        """
        world = self.world
        here = world.point(pos)
        # Distance is 1-Lipschitz: far from everything it need not be evaluated every tick (while
        # obstacles move, every tick: a turning obstacle's points have no speed bound).
        p_eval, d_eval = self._last_distance
        if not self.worlds.moving and len(p_eval) == len(here) and \
                d_eval - float(np.linalg.norm(here - p_eval)) > self.cfg.vehicle_radius_m + 0.05:
            return None
        d = world.clearance_m(pos)
        self._last_distance = (here.copy(), d)
        if d < self.cfg.vehicle_radius_m and not self.collided:
            self.collided = True
            if self.cfg.collision_behavior == 'stop':
                self.model.state.nu[:] = 0.0
            return Collision((float(pos[0]), float(pos[1]), float(pos[2])), d)
        return None

    # ---- sensors -----------------------------------------------------------------------------

    @property
    def world(self) -> PlanarWorld | SolidWorld:
        """What the hull and sensors meet now: every obstacle where it is at :attr:`time_s` (each sweep is
        cast at one instant, the tick's time).
        """
        return self.worlds.at(self.time_s)

    def radar_ranges(self) -> np.ndarray:
        """One sweep's ranges [m] cast from the radar's mount: level fan (held against the vehicle's
        roll and pitch) turned by the vehicle's yaw and the mount.
        """
        pos, rpy = self.model.pose_enu()
        m = self.radar_mount
        if (m.roll, m.pitch) == (0.0, 0.0):                     # a level mount: the fan as it always was
            x, y, yaw = PlanarMount(m.x, m.y, m.yaw).sensor_pose(pos[0], pos[1], rpy[2])
            return self.world.level_fan(self.radar, x, y, pos[2] + m.z, yaw)
        turn = rotation_matrix_from_rpy(0.0, 0.0, float(rpy[2]))
        origin = pos + turn @ m.translation()
        return self.world.rotated_fan(self.radar, origin, turn @ m.rotation_matrix())

    def sonar_points(self) -> np.ndarray:
        """One sonar ping from its mount: (M, 4) float32 x, y, z [m] in ``sonar_link`` and range [m]."""
        pos, rpy = self.model.pose_enu()
        m = self.sonar_mount
        mount = None if m.is_identity() else (m.translation(), m.rotation_matrix())
        reach = self.sonar.config.range_max_m + float(np.linalg.norm(m.translation()))   # from the vehicle's centre
        near = self.world.solids_near(float(pos[0]), float(pos[1]), reach)
        return self.sonar.points(near, pos, rpy, mount)

    def altitude_m(self) -> float:
        """Altimeter: straight down to the seabed [m], ``+inf`` without one in range."""
        pos, rpy = self.model.pose_enu()
        reach = self.cfg.altimeter_range_max_m
        seabed = self._seabed.near(float(pos[0]), float(pos[1]), reach)        # the hills that matter here
        return altitude(seabed, pos, rpy, reach)   # the seabed alone

    def status(self, cmd: np.ndarray, callback_errors: int = 0) -> SimulatorStatus:
        """Collision and thruster saturation (of the command ``cmd`` [rev/min])."""
        sat = bool(np.any(np.abs(cmd) > self.model.params.max_rpm))
        if self.collided:
            level, text = Level.ERROR, 'collision'
        elif sat:
            level, text = Level.WARN, 'thruster command saturated'
        else:
            level, text = Level.OK, 'running'
        return SimulatorStatus(level=level, message=text, collision=self.collided, saturated=sat,
                               callback_errors=callback_errors, sim_time_s=self.time_s,
                               rpm=[round(float(v), 1) for v in self.model.state.rpm])
