"""The navigator's 2-D parts (no rclpy): A* on the ``/costmap`` grid, and the 2-D distance field the
dynamic window samples.

* :class:`GridPlanner` (a :class:`uv_planning.navigator.GlobalPlanner`): takes a :class:`GridMap`
  (``/costmap`` values and their grid), keeps the distance to the sensed obstacles (for the planning
  margin and the clearance part), plans with :func:`uv_planning.astar.plan_on_costmap` from the
  vehicle's cell to the goal's, one ``/plan`` point per cell, the last one on the goal itself; the
  moving obstacles' bands (:meth:`GridPlanner.take_tracks`) are a soft cost there;
* :class:`FlatClearance` (a :class:`uv_planning.navigator.Clearance`): the distance field on the
  grid, the dynamic window's own checks and top speed, the rollout stitched to the path; the plans
  carry no depth (the node publishes them at its planning depth).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from uv_planning import astar as A
from uv_planning.dwa import DistanceField, PathReference, stitch_to_path
from uv_planning.grid import LETHAL, GridSpec, ObstacleDistance
from uv_planning.moving import band_cells, band_mask, with_band
from uv_planning.navigator import Candidate, NavigatorConfig, Place, Pose, Route
from uv_planning.replanning import path_blocked
from uv_planning.tracks import TrackSet


@dataclass(frozen=True)
class GridMap:
    """A ``/costmap``: int8 values (height, width) and their grid."""

    values: np.ndarray
    spec: GridSpec


def outside_map(bounds: tuple[float, float, float, float], goal: Place) -> str | None:
    """"outside the map" with the goal and the map's extent in metres, or None when (x, y) is on it."""
    x_min, y_min, x_max, y_max = bounds
    x, y = goal[0], goal[1]
    if x_min <= x < x_max and y_min <= y < y_max:
        return None
    return (f'({x:.6g}, {y:.6g}) m is outside the map (x {x_min:g} .. {x_max:g} m, '
            f'y {y_min:g} .. {y_max:g} m)')


class GridPlanner:
    """A* on the costmap, the planning margin, the path's cells (see the module docstring)."""

    point_columns = 2

    def __init__(self, astar: A.AStarConfig | None = None) -> None:
        self.astar = astar if astar is not None else A.AStarConfig()
        self.workspace = A.AStarWorkspace()
        self.costmap: np.ndarray | None = None
        self.spec: GridSpec | None = None
        self.distance_m: np.ndarray | None = None
        self.margin_mask: np.ndarray | None = None
        self.obstacle_field: ObstacleDistance | None = None   # kept from costmap to costmap
        self.cells = np.zeros((0, 2), np.int64)
        self.planned_values = np.zeros(0, np.int8)
        self.margin_m = 0.0                                    # passing distance + planning margin [m]
        self.band_s, self.band_cost = 0.0, 0
        self.tracks = TrackSet(0.0)                            # their bands are A*'s soft cost

    def configure(self, cfg: NavigatorConfig, astar: A.AStarConfig | None = None) -> None:
        """New parameters (A*'s too, when given; its goal tolerance is the navigator's): the path and
        the distance field are kept.
        """
        self.astar = replace(astar if astar is not None else self.astar, goal_tolerance_m=cfg.goal_tolerance_m)
        self.workspace = A.AStarWorkspace()
        self.margin_m = cfg.dwa.passing_distance_m + cfg.planning_margin_m
        self.band_s, self.band_cost = cfg.moving.band_s, cfg.moving.band_cost
        if self.distance_m is not None:
            self.margin_mask = self.distance_m < self.margin_m

    def observe_altitude(self, depth_m: float, altitude_m: float) -> None:
        """Nothing to do: the grid has no depth."""

    def goal_problem(self, goal: Place) -> str | None:
        """A goal off the costmap's grid: "outside the map" (None before the first costmap)."""
        return None if self.spec is None else outside_map(self.spec.bounds, goal)

    @property
    def has_map(self) -> bool:
        """A costmap was taken."""
        return self.costmap is not None

    @property
    def obstacle_distance(self) -> DistanceField:
        """The distance field [m] to the sensed cells of the last costmap."""
        return DistanceField(self.spec, self.distance_m)

    def take_map(self, world_map: GridMap) -> bool:
        """Use this costmap: the distance to its sensed cells and the planning margin; True (the path
        dropped) on a grid of another size, resolution or origin.
        """
        values, spec = world_map.values, world_map.spec
        other = self.spec is not None and spec != self.spec
        if other:
            self.drop()
        self.costmap, self.spec = values, spec
        if self.obstacle_field is None or self.obstacle_field.spec != spec:
            self.obstacle_field = ObstacleDistance(spec)
        self.distance_m = self.obstacle_field.distances(values == LETHAL)
        self.margin_mask = self.distance_m < self.margin_m
        return other

    def take_tracks(self, tracks: TrackSet) -> None:
        """The moving obstacles now (``tracks`` at the time of the call): their bands
        (:func:`uv_planning.moving.band_cells`) are a soft cost for the next plans (computed when one
        is made).
        """
        self.tracks = tracks

    @property
    def band(self) -> tuple[np.ndarray, np.ndarray]:
        """(rows, cols) of the cells in the tracks' bands."""
        if self.spec is None or not len(self.tracks):
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        return band_cells(self.spec, self.tracks, self.band_s, self.margin_m)

    def band_crosses(self, from_index: int) -> bool:
        """A band crosses the held path at or after its cell ``from_index`` (its cell centres tested)."""
        if not len(self.tracks) or len(self.cells) <= from_index or self.spec is None:
            return False
        x, y = self.spec.cell_to_world(self.cells[from_index:, 0], self.cells[from_index:, 1])
        centres = np.stack([x, y, np.zeros(len(x))], axis=1)
        return bool(band_mask(centres, self.tracks, self.band_s, self.margin_m, vertical=False).any())

    def planning_costmap(self) -> np.ndarray:
        """The costmap with the tracks' bands as a soft cost (:func:`uv_planning.moving.with_band`)."""
        return with_band(self.costmap, self.band, self.band_cost)

    def goal_distance_m(self, at: Place, goal: Place) -> float:
        """Horizontal distance [m]."""
        return math.hypot(goal[0] - at[0], goal[1] - at[1])

    def progress(self, at: Place, route: Route | None) -> tuple[int, float]:
        """The path point nearest to ``at`` (one per cell) and the distance [m] to it."""
        if route is None:
            return 0, 0.0
        d, j = route.reference.tree.query((at[0], at[1]))
        return int(j), float(d)

    def blocked(self, from_index: int) -> bool:
        """:func:`uv_planning.replanning.path_blocked` on the held cells."""
        return path_blocked(self.costmap, self.cells, self.planned_values, from_index)

    def plan(self, at: Place, goal: Place, from_index: int, held_blocked: bool) -> Candidate:
        """A* from the vehicle's cell to the goal's (see :func:`uv_planning.astar.plan_on_costmap`).

        Raises:
            PlanningError: A*'s typed failures.
        """
        spec = self.spec
        start = tuple(int(v) for v in spec.world_to_cell(at[0], at[1]))
        goal_cell = tuple(int(v) for v in spec.world_to_cell(goal[0], goal[1]))
        costmap = self.planning_costmap()
        result = A.plan_on_costmap(costmap, start, goal_cell, spec.resolution, self.astar,
                                   self.margin_mask, self.workspace)
        mult = A.step_multipliers(costmap, self.astar)
        held = (A.path_cost(mult, self.cells[from_index:]) if len(self.cells) and not held_blocked
                else math.inf)
        x, y = spec.cell_to_world(result.cells[:, 0], result.cells[:, 1])
        pts = np.stack([x, y], axis=1)
        if result.goal_cell == goal_cell:
            pts[-1] = goal[:2]
        return Candidate(points=pts, route=Route(PathReference(pts), np.zeros(0)), cost=result.cost,
                         held_cost=held, cells=result.cells,
                         summary=f'{len(pts)} cells, cost {result.cost:.0f}, {result.expansions} expansions')

    def adopt(self, candidate: Candidate) -> None:
        """Hold its cells and their values now."""
        self.cells = candidate.cells
        self.planned_values = self.costmap[self.cells[:, 0], self.cells[:, 1]]

    def drop(self) -> None:
        """Hold no path."""
        self.cells = np.zeros((0, 2), np.int64)
        self.planned_values = np.zeros(0, np.int8)


class FlatClearance:
    """The 2-D distance field, the window as configured, the rollout stitched to the path."""

    def configure(self, cfg: NavigatorConfig, own: None = None) -> None:
        """Nothing of its own."""

    def field(self, obstacle_distance: DistanceField) -> DistanceField:
        """The costmap's distance field, as it is."""
        return obstacle_distance

    def checks(self) -> None:
        """The dynamic window's default (braking before the passing distance)."""
        return None

    def prepare(self, pose: Pose, route: Route | None) -> None:
        """No limit of its own."""
        return None

    def local_plan(self, traj_xy: np.ndarray, pose: Pose, route: Route, goal_xy: np.ndarray) -> np.ndarray:
        """The rollout, then the next part of the path (:func:`uv_planning.dwa.stitch_to_path`)."""
        return stitch_to_path(traj_xy, route.reference, goal_xy)

    def with_vertical(self, points: np.ndarray, pose: Pose | None, route: Route | None) -> np.ndarray:
        """As they are: the node publishes them at its planning depth."""
        return points
