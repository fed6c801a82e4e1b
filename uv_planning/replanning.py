"""When to run A* again and whether to take its path (no rclpy).

The paper: "Algorithm starts each time when the value of the cell in the path is modified or when
the desired movement parameters are changed."  Here a plan is made when

* the goal changes (``goal``),
* a cell ahead on the current path became impassable (``blocked``),
* the vehicle is farther than ``deviation_m`` from the path (``deviation``),
* the last plan failed, or a recovery asked for one (``forced``),
* and otherwise at most at ``rate_hz`` (``periodic``).

A periodic plan replaces the current path only when it is cheaper than what is left of the current
one by the fraction ``switch_margin``; every other reason takes the new path.  This keeps the path
from flipping between two near-equal ways around an obstacle.

The navigator asks at every map it takes, with the map's stamp as ``now_s``, so the
decisions depend on the messages only (see ``planner_node``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uv_planning.grid import VISITED


@dataclass
class ReplanPolicy:
    """Replanning triggers and the switch rule."""

    rate_hz: float = 1.0
    deviation_m: float = 1.0
    switch_margin: float = 0.1
    last_plan_s: float = -np.inf

    def reasons(self, now_s: float, goal_changed: bool, blocked: bool, deviation_m: float,
                forced: bool) -> list[str]:
        """Why a plan is due now (empty list: none)."""
        out = []
        if goal_changed:
            out.append('goal')
        if blocked:
            out.append('blocked')
        if deviation_m > self.deviation_m:
            out.append('deviation')
        if forced:
            out.append('forced')
        if not out and self.rate_hz > 0.0 and now_s - self.last_plan_s >= 1.0 / self.rate_hz:
            out.append('periodic')
        return out

    def accept(self, reasons: list[str], current_remaining_cost: float, new_cost: float) -> bool:
        """Take the new path?  Always, unless the only reason is the periodic one and the new
        path is not cheaper by ``switch_margin``.
        """
        if reasons != ['periodic'] or not np.isfinite(current_remaining_cost):
            return True
        return new_cost < (1.0 - self.switch_margin) * current_remaining_cost


def path_blocked(costmap: np.ndarray, cells: np.ndarray, planned_values: np.ndarray,
                 from_index: int) -> bool:
    """True when a path cell at or after ``from_index`` is impassable now but was not when the
    path was planned (cells the path was allowed to escape through stay allowed), or lies off
    ``costmap`` (a grid of another size: the path must be planned anew).  Cells (N, D) index a
    costmap of D dimensions (rows, columns; or layers, rows, columns).
    """
    if len(cells) == 0:
        return False
    ahead = cells[from_index:]
    if np.any((ahead < 0) | (ahead >= costmap.shape)):
        return True
    now = costmap[tuple(ahead.T)].astype(np.int16)
    before = planned_values[from_index:].astype(np.int16)
    return bool(np.any((now >= VISITED) & (before < VISITED)))
