"""The navigator's 2-D parts (no rclpy): A* on the ``/costmap`` grid, and the 2-D distance field the
dynamic window samples.

* :class:`GridPlanner` (a :class:`uv_planning.navigator.GlobalPlanner`): takes a :class:`GridMap`
  (``/costmap`` values and their grid), keeps the distance to the sensed obstacles (for the planning
  margin and the clearance part), plans with :func:`uv_planning.astar.plan_on_costmap` from the
  vehicle's cell to the goal's, one ``/plan`` point per cell, the last one on the goal itself; the
  moving obstacles' bands (:meth:`GridPlanner.take_tracks`) are a soft cost there;
* long missions (issue 26): the costmap may be a window that moves with the vehicle (its origin
  moves by whole cells): the held path's cells are re-indexed, the distance field shifted.  Every
  window is written into a coarse layer over the whole mission (:class:`uv_planning.coarse.CoarseLayer`);
  window blocks that entered unseen and that the coarse layer holds as sensed count as sensed (walls
  seen long ago stay when they come back into the window).  A goal off the window (within the
  scene's bounds) is reached by the coarse route (:func:`uv_planning.coarse.coarse_route`), refined
  by the fine A* up to where the route leaves the window (the join): the path is the fine part then
  the route's rest, replanned whenever the window moves;
* :class:`FlatClearance` (a :class:`uv_planning.navigator.Clearance`): the distance field on the
  grid, the dynamic window's own checks and top speed, the rollout stitched to the path; the plans
  carry no depth (the node publishes them at its planning depth).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from uv_planning import astar as A
from uv_planning.astar_kernel import STRAIGHT_COST
from uv_planning.coarse import CoarseLayer, coarse_route
from uv_planning.dwa import DistanceField, DwaConfig, PathReference, admitted_part, stitch_to_path
from uv_planning.grid import LETHAL, UNKNOWN, GridSpec, ObstacleDistance
from uv_planning.moving import band_cells, band_mask, with_band
from uv_planning.navigator import Candidate, NavigatorConfig, Place, Pose, Route
from uv_planning.replanning import path_blocked
from uv_planning.tiles import shift_window
from uv_planning.tracks import TrackSet

JOIN_INSET_CELLS = 2          # the join stays this many coarse cells inside the window's edge
JOIN_TRIES = 6                # joins tried, each further back along the route, before failing
JOIN_BACK_POINTS = 3          # route points (about a coarse cell apart) between two joins tried


def field_reach_m(cfg: NavigatorConfig) -> float:
    """How far [m] the planner's distance field must be exact: beyond it every reader answers the
    same for any larger distance, so the field is capped there (:class:`ObstacleDistance`'s
    ``cap_m``; a new obstacle then changes the cells within the cap of it, not the empty part of
    the window).  Its readers: the planning margin (``< passing + planning margin``), the held
    route's rest and the dynamic window's braking check and local plan's cut (``< passing
    distance``), and the clearance critic, which saturates at ``passing + clearance margin +
    lookahead``.  The moving obstacles' fallback (the rollout of the largest least of the
    predicted and the static clearance) runs only when every rollout fails a check, so each one's
    least is below the passing distance there: the cap changes none of its choices either.
    """
    d = cfg.dwa
    return max(d.passing_distance_m + cfg.planning_margin_m,
               d.passing_distance_m + d.clearance_margin_m + d.lookahead_m)


@dataclass(frozen=True)
class GridMap:
    """A ``/costmap``: int8 values (height, width) and their grid."""

    values: np.ndarray
    spec: GridSpec


@dataclass(frozen=True)
class GridPath:
    """A plan's record: its fine cells (N, 2) in the window, and the cost of the coarse route's rest
    beyond them (A*'s units; 0 when the goal is in the window).
    """

    cells: np.ndarray
    rest_cost: float = 0.0
    rest: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))   # the route's points beyond [m]


def outside_map(bounds: tuple[float, float, float, float], goal: Place) -> str | None:
    """"outside the map" with the goal and the map's extent in metres, or None when (x, y) is on it."""
    x_min, y_min, x_max, y_max = bounds
    x, y = goal[0], goal[1]
    if x_min <= x < x_max and y_min <= y < y_max:
        return None
    return (f'({x:.6g}, {y:.6g}) m is outside the map (x {x_min:g} .. {x_max:g} m, '
            f'y {y_min:g} .. {y_max:g} m)')


def changed_box(last: np.ndarray | None, values: np.ndarray) -> tuple[int, int, int, int] | None:
    """The box (r0, r1, c0, c1) of the cells where ``values`` differs from ``last`` (the same grid),
    (0, 0, 0, 0) when none does; None without a ``last`` of that shape.
    """
    if last is None or last.shape != values.shape:
        return None
    diff = last != values
    rows, cols = np.flatnonzero(diff.any(axis=1)), np.flatnonzero(diff.any(axis=0))
    if len(rows) == 0:
        return 0, 0, 0, 0
    return int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1


class GridPlanner:
    """A* on the costmap, the planning margin, the path's cells (see the module docstring)."""

    point_columns = 2

    def __init__(self, astar: A.AStarConfig | None = None,
                 world_bounds: tuple[float, float, float, float] | None = None,
                 coarse_resolution_m: float = 1.0) -> None:
        """``world_bounds`` (x_min, y_min, x_max, y_max) [m]: the scene's, where goals off the costmap
        are still taken (None: the costmap's only); ``coarse_resolution_m``: the coarse layer's cell
        [m] (0: no coarse layer).
        """
        self.astar = astar if astar is not None else A.AStarConfig()
        self.world_bounds = world_bounds
        self.coarse_m = float(coarse_resolution_m)
        self.coarse: CoarseLayer | None = None                # on the first costmap's lattice
        self.remembered: np.ndarray | None = None              # window blocks unseen since they entered
        self.rest_cost = 0.0                                   # the held plan's coarse rest
        self.rest = np.zeros((0, 2))                           # its points [m]
        self.rest_clear = np.zeros(0, bool)                    # ... that kept the passing distance when adopted
        self.passing_m = 0.0                                   # the passing distance [m]
        self.window_moves = 0
        self.raw_costmap: np.ndarray | None = None             # as received (self.costmap: as planned on)
        self.workspace = A.AStarWorkspace()
        self.costmap: np.ndarray | None = None
        self.spec: GridSpec | None = None
        self.distance_m: np.ndarray | None = None
        self.margin_mask: np.ndarray | None = None
        self.obstacle_field: ObstacleDistance | None = None   # kept from costmap to costmap
        self.field_cap_m = math.inf                            # its cap (field_reach_m) [m]
        self.held_blocks: tuple[np.ndarray, np.ndarray, tuple] | None = None   # the last costmap's coarse blocks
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
        self.passing_m = cfg.dwa.passing_distance_m
        self.band_s, self.band_cost = cfg.moving.band_s, cfg.moving.band_cost
        self.field_cap_m = field_reach_m(cfg)
        if self.obstacle_field is not None and self.obstacle_field.cap_m != self.field_cap_m:
            self.obstacle_field = ObstacleDistance(self.spec, self.field_cap_m)    # the same cells, capped anew
            self.obstacle_field.take_codes(self.costmap, LETHAL)
            self.distance_m = self.obstacle_field.distance_m
        if self.distance_m is not None:
            self.margin_mask = self.distance_m < self.margin_m

    def observe_altitude(self, depth_m: float, altitude_m: float) -> None:
        """Nothing to do: the grid has no depth."""

    def goal_problem(self, goal: Place) -> str | None:
        """A goal off the costmap's grid and off the scene's bounds: "outside the map" (None before
        the first costmap).
        """
        if self.spec is None:
            return None
        problem = outside_map(self.spec.bounds, goal)
        if problem is None or self.world_bounds is None or self.coarse is None:
            return problem
        return outside_map(self.world_bounds, goal)

    @property
    def has_map(self) -> bool:
        """A costmap was taken."""
        return self.costmap is not None

    @property
    def obstacle_distance(self) -> DistanceField:
        """The distance field [m] to the sensed cells of the last costmap, capped at
        :func:`field_reach_m` (rounded up to whole cells: farther cells read that).
        """
        return DistanceField(self.spec, self.distance_m, self.obstacle_field.bordered)

    def take_map(self, world_map: GridMap) -> bool:
        """Use this costmap: the coarse layer, the distance to its sensed cells and the planning
        margin.  True (plan anew) on a grid of another size or resolution (the path dropped), or on a
        window moved while the path held runs beyond it (its join must move); a window moved by whole
        cells keeps the path's cells, re-indexed.

        What follows the costmap is updated where it changed: the coarse blocks in the box of cells
        that differ from the last costmap (all of them when the window moved), the distance field
        in the rows a changed sensed cell can reach (:meth:`ObstacleDistance.take_codes`, in place)
        and the margin in those rows; each the same as computed from the whole costmap anew.
        """
        values, spec = world_map.values, world_map.spec
        moved = self._window_shift(spec)
        other = self.spec is not None and spec != self.spec and moved is None
        if other:
            self.drop()
        if moved is not None:
            self.window_moves += 1
            self.cells = self.cells - np.array(moved, np.int64)
            if self.obstacle_field is not None:
                self.obstacle_field.shift(moved[0], moved[1], spec)
        last = self.raw_costmap if moved is None and not other else None
        self.raw_costmap = values
        values = self._take_coarse(values, spec, moved, other, changed_box(last, values))
        self.costmap, self.spec = values, spec
        whole = moved is not None or self.margin_mask is None
        if self.obstacle_field is None or self.obstacle_field.spec != spec:
            self.obstacle_field = ObstacleDistance(spec, self.field_cap_m)
            whole = True
        rows = self.obstacle_field.take_codes(values, LETHAL)
        self.distance_m = self.obstacle_field.distance_m        # the field's own, kept up to date in place
        if whole or self.margin_mask.shape != spec.shape:
            self.margin_mask = self.distance_m < self.margin_m
        elif rows.any():
            self.margin_mask[rows] = self.distance_m[rows] < self.margin_m
        return other or (moved is not None and self.rest_cost > 0.0)

    def _window_shift(self, spec: GridSpec) -> tuple[int, int] | None:
        """(rows, cols) the window moved by, when ``spec`` is the last grid moved by whole cells (same
        size and resolution); None otherwise (no grid yet, the same one, or another).
        """
        old = self.spec
        if old is None or spec == old or spec.shape != old.shape or spec.resolution != old.resolution:
            return None
        dr, dc = (spec.origin_y - old.origin_y) / spec.resolution, (spec.origin_x - old.origin_x) / spec.resolution
        r, c = round(dr), round(dc)
        if abs(dr - r) > 1e-6 or abs(dc - c) > 1e-6:
            return None
        return int(r), int(c)

    def _take_coarse(self, values: np.ndarray, spec: GridSpec, moved: tuple[int, int] | None,
                     other: bool, changed: tuple[int, int, int, int] | None = None) -> np.ndarray:
        """Write the window into the coarse layer; the costmap to plan on: blocks unseen since they
        entered the window that the coarse layer holds as sensed are sensed (module docstring).
        ``changed``: the box (r0, r1, c0, c1) of the cells that differ from the last costmap on the
        same grid (None: not known, every block anew), (0, 0, 0, 0) when none do.
        """
        if self.coarse_m <= 0.0:
            return values
        if self.coarse is None:
            self.coarse = CoarseLayer(self.coarse_m, spec.origin_x, spec.origin_y)
        if self.coarse.corner(spec) is None:
            self.remembered = None
            return values
        k = self.coarse.factor(spec)
        nb = (-(-spec.height // k), -(-spec.width // k))
        if self.remembered is None or self.remembered.shape != nb or other:
            self.remembered = np.zeros(nb, bool)
        elif moved is not None:
            if moved[0] % k or moved[1] % k:
                self.remembered[:] = False
            else:
                self.remembered = shift_window(self.remembered, (moved[0] // k, moved[1] // k), True)
        blocks = self._blocks(values, spec, k, changed)
        self.remembered &= ~blocks[1]
        written = self.coarse.write(values, spec, keep=self.remembered, blocks=blocks)
        walls = self.remembered & (written == LETHAL)
        if not walls.any():
            return values
        fine = np.repeat(np.repeat(walls, k, axis=0), k, axis=1)[:spec.height, :spec.width]
        out = values.copy()
        out[fine & (values == UNKNOWN)] = LETHAL
        return out

    def _blocks(self, values: np.ndarray, spec: GridSpec, k: int,
                changed: tuple[int, int, int, int] | None) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`CoarseLayer.blocks` of ``values``: those of the last costmap with the blocks over
        the ``changed`` box recomputed (all of them when it is None or the grid is another).
        """
        held = self.held_blocks
        if changed is None or held is None or held[2] != (spec.shape, k):
            blocks = self.coarse.blocks(values, spec)
        else:
            coarse, seen = held[0].copy(), held[1].copy()
            r0, r1, c0, c1 = changed
            if r1 > r0:
                b0, b1, d0, d1 = r0 // k, -(-r1 // k), c0 // k, -(-c1 // k)
                part, part_seen = self.coarse.blocks(values[b0 * k:b1 * k, d0 * k:d1 * k], spec)
                coarse[b0:b1, d0:d1], seen[b0:b1, d0:d1] = part, part_seen
            blocks = (coarse, seen)
        self.held_blocks = (blocks[0], blocks[1], (spec.shape, k))
        return blocks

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
        """:func:`uv_planning.replanning.path_blocked` on the held cells, or a point of the held
        coarse route's rest that lies in the window, and kept the passing distance from the sensed
        obstacles when the plan was adopted, does not any more (a vehicle that stopped there moves
        no window, so nothing else would replan it).
        """
        return (path_blocked(self.costmap, self.cells, self.planned_values, from_index)
                or bool((self.rest_clear & ~self._rest_keeps_passing()).any()))

    def _rest_keeps_passing(self) -> np.ndarray:
        """(M,) whether each point of the held rest is off the window or keeps the passing distance."""
        if not len(self.rest) or self.distance_m is None:
            return np.ones(len(self.rest), bool)
        r, c = self.spec.world_to_cell(self.rest[:, 0], self.rest[:, 1])
        r, c = np.asarray(r, np.int64), np.asarray(c, np.int64)
        inside = np.asarray(self.spec.in_bounds(r, c), bool)
        out = np.ones(len(self.rest), bool)
        out[inside] = self.distance_m[r[inside], c[inside]] >= self.passing_m
        return out

    def plan(self, at: Place, goal: Place, from_index: int, held_blocked: bool) -> Candidate:
        """A* from the vehicle's cell to the goal's (see :func:`uv_planning.astar.plan_on_costmap`).

        Raises:
            PlanningError: A*'s typed failures.
        """
        spec = self.spec
        start = tuple(int(v) for v in spec.world_to_cell(at[0], at[1]))
        goal_cell = tuple(int(v) for v in spec.world_to_cell(goal[0], goal[1]))
        costmap = self.planning_costmap()
        mult = A.step_multipliers(costmap, self.astar)
        held = (A.path_cost(mult, self.cells[from_index:]) + self.rest_cost
                if len(self.cells) and not held_blocked else math.inf)
        if self.coarse is None or bool(spec.in_bounds(*goal_cell)):
            result = A.plan_on_costmap(costmap, start, goal_cell, spec.resolution, self.astar,
                                       self.margin_mask, self.workspace)
            x, y = spec.cell_to_world(result.cells[:, 0], result.cells[:, 1])
            pts = np.stack([x, y], axis=1)
            if result.goal_cell == goal_cell:
                pts[-1] = goal[:2]
            return Candidate(points=pts, route=Route(PathReference(pts), np.zeros(0)), cost=result.cost,
                             held_cost=held, cells=GridPath(result.cells),
                             summary=f'{len(pts)} cells, cost {result.cost:.0f}, {result.expansions} expansions')
        return self._plan_through_window(costmap, start, goal, held)

    def _plan_through_window(self, costmap: np.ndarray, start: tuple[int, int], goal: Place,
                             held: float) -> Candidate:
        """The goal off the window: the coarse route, the fine A* to its join, the route's rest.

        Raises:
            PlanningError: the coarse route's or the fine A*'s failures (the last join tried).
        """
        spec = self.spec
        at_xy = spec.cell_to_world(*start)
        route = coarse_route(self.coarse, (float(at_xy[0]), float(at_xy[1])), (goal[0], goal[1]),
                             self.margin_m, self.astar, self.world_bounds)
        x0, y0, x1, y1 = self._join_box(spec)
        p = route.points
        inside = (p[:, 0] >= x0) & (p[:, 0] < x1) & (p[:, 1] >= y0) & (p[:, 1] < y1)
        out = np.flatnonzero(~inside)
        first_out = int(out[0]) if len(out) else len(p)
        error = A.LastFailure()
        for t in range(JOIN_TRIES):
            j = max(first_out - 1 - t * JOIN_BACK_POINTS, 0)
            join = tuple(int(v) for v in spec.world_to_cell(p[j, 0], p[j, 1]))
            try:
                result = A.plan_on_costmap(costmap, start, join, spec.resolution, self.astar,
                                           self.margin_mask, self.workspace)
            except (A.NoPath, A.GoalOccupied) as exc:
                error.keep(exc)
                if j == 0:
                    break
                continue
            x, y = spec.cell_to_world(result.cells[:, 0], result.cells[:, 1])
            rest = p[j + 1:]
            pts = np.concatenate([np.stack([x, y], axis=1), rest])
            rest_m = A.path_length_m(np.concatenate([pts[len(x) - 1:len(x)], rest]))
            rest_cost = rest_m / spec.resolution * STRAIGHT_COST
            return Candidate(points=pts, route=Route(PathReference(pts), np.zeros(0)), cost=result.cost + rest_cost,
                             held_cost=held, cells=GridPath(result.cells, rest_cost, rest),
                             summary=f'{len(x)} cells to the join then {len(rest)} coarse points '
                                     f'({route.length_m:.0f} m route), cost {result.cost + rest_cost:.0f}, '
                                     f'{result.expansions} + {route.expansions} expansions')
        error.raise_it()

    def _join_box(self, spec: GridSpec) -> tuple[float, float, float, float]:
        """Where the coarse route may be joined (x0, y0, x1, y1) [m]: the window less
        ``JOIN_INSET_CELLS`` coarse cells on each side where the window ends inside the scene's
        bounds.  A side the window shares with the bounds (within a coarse cell) is no edge the
        route leaves the window by (the map ends there, the route stays within it): a route along
        the scene's edge is refined by the fine A* like any other, not joined at the vehicle.
        """
        inset = JOIN_INSET_CELLS * self.coarse_m
        x0, y0, x1, y1 = spec.bounds
        if self.world_bounds is None:
            return x0 + inset, y0 + inset, x1 - inset, y1 - inset
        wx0, wy0, wx1, wy1 = self.world_bounds
        near = self.coarse_m
        return (-math.inf if x0 <= wx0 + near else x0 + inset, -math.inf if y0 <= wy0 + near else y0 + inset,
                math.inf if x1 >= wx1 - near else x1 - inset, math.inf if y1 >= wy1 - near else y1 - inset)

    def adopt(self, candidate: Candidate) -> None:
        """Hold its cells, their values now, and the cost of its coarse rest."""
        held = candidate.cells
        if not isinstance(held, GridPath):
            held = GridPath(np.asarray(held, np.int64))
        self.cells, self.rest_cost = held.cells, held.rest_cost
        self.rest = np.asarray(held.rest, float).reshape(-1, 2)
        self.rest_clear = self._rest_keeps_passing()
        self.planned_values = self.costmap[self.cells[:, 0], self.cells[:, 1]]

    def drop(self) -> None:
        """Hold no path."""
        self.cells = np.zeros((0, 2), np.int64)
        self.planned_values = np.zeros(0, np.int8)
        self.rest_cost = 0.0
        self.rest, self.rest_clear = np.zeros((0, 2)), np.zeros(0, bool)


class FlatClearance:
    """The 2-D distance field, the window as configured, the rollout stitched to the path and cut
    where the path comes closer to a sensed obstacle than the window admits
    (:func:`uv_planning.dwa.admitted_part`).
    """

    def __init__(self) -> None:
        self.passing_distance_m = DwaConfig().passing_distance_m
        self.last_field: DistanceField | None = None

    def configure(self, cfg: NavigatorConfig, own: None = None) -> None:
        """The passing distance [m] the local plan keeps."""
        self.passing_distance_m = cfg.dwa.passing_distance_m

    def field(self, obstacle_distance: DistanceField) -> DistanceField:
        """The costmap's distance field, as it is (kept for the local plan's cut)."""
        self.last_field = obstacle_distance
        return obstacle_distance

    def checks(self) -> None:
        """The dynamic window's default (braking before the passing distance)."""
        return None

    def prepare(self, pose: Pose, route: Route | None) -> None:
        """No limit of its own."""
        return None

    def local_plan(self, traj_xy: np.ndarray, pose: Pose, route: Route, goal_xy: np.ndarray) -> np.ndarray:
        """The rollout, then the next part of the path (:func:`uv_planning.dwa.stitch_to_path`) up to
        where it comes closer to a sensed obstacle than the window's limit
        (:func:`uv_planning.dwa.admitted_part`).
        """
        plan = stitch_to_path(traj_xy, route.reference, goal_xy)
        if self.last_field is None:
            return plan
        return admitted_part(plan, len(traj_xy), self.last_field, self.passing_distance_m)

    def with_vertical(self, points: np.ndarray, pose: Pose | None, route: Route | None) -> np.ndarray:
        """As they are: the node publishes them at its planning depth."""
        return points
