"""The scenario result: the JSON of ``interfaces.md`` and the reason the run ended."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field

THREE_D_KEYS = ('min_altitude_m', 'min_depth_m', 'max_depth_m')


@dataclass
class ScenarioResult:
    """The JSON of ``interfaces.md`` (and the reason the run ended)."""

    scene: str
    reached_goal: bool = False
    collision: bool = False
    min_clearance_m: float = math.inf
    min_clearance_static_m: float | None = None    # to the obstacles that stand still (None: there are none)
    min_clearance_moving_m: float | None = None    # to the moving ones, where they were at each instant
    time_to_goal_s: float | None = None
    path_length_m: float = 0.0
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    replans: int = 0
    waypoints_reached: int = 0        # the mission's waypoints (the goal last) reached in order, by the truth
    waypoints_total: int = 1          # a scene without waypoints: its goal alone
    planning_ms: dict[str, float] = field(default_factory=lambda: {'median': 0.0, 'max': 0.0})
    end_reason: str = ''
    final_speed_mps: float = 0.0
    min_altitude_m: float | None = None      # 3-D scenes only: closest approach to the seabed
    min_depth_m: float | None = None         # 3-D scenes only: depths visited [m]
    max_depth_m: float | None = None
    is_3d: bool = field(default=False, repr=False)                # the 3-D keys go into the JSON
    trajectory: list = field(default_factory=list, repr=False)   # (t, x, y, z, speed); not in JSON

    @property
    def exit_code(self) -> int:
        """0 reached without collision, 1 otherwise."""
        return 0 if self.reached_goal and not self.collision else 1

    def to_json(self) -> str:
        """One line of JSON, numbers rounded for reading."""
        d = asdict(self)
        d.pop('trajectory')
        if not d.pop('is_3d'):
            for k in THREE_D_KEYS:
                d.pop(k)
        for k, v in d.items():
            if isinstance(v, float):
                d[k] = round(v, 3) if math.isfinite(v) else None
        d['planning_ms'] = {k: round(v, 2) for k, v in self.planning_ms.items()}
        return json.dumps(d)
