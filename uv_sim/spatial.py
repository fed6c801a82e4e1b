"""What of a scene lies near a point: a uniform hash grid over the obstacles' primitives (no rclpy).

A sensor sweep, the hull's clearance and a run's clearance metrics need only the obstacles within
reach of where they are evaluated.  Every primitive of a scene (a circle or a polygon in 2-D; a
prism, box or sphere in 3-D) gets a bounding circle in x, y; :class:`PrimitiveIndex` files each
circle in the cells of a uniform grid its bounding box overlaps (a dict of cells: a 2 km × 2 km
scene with a few hundred obstacles costs a few thousand entries), and gives back the primitives
whose bounding circle comes within a distance of a point or a box.

The subsets built from it give the same answers as the whole scene:

* a ray cast to ``reach`` [m] meets only primitives whose bounding circle comes within ``reach``
  of its origin, so :meth:`LocalGeometry.near` / :meth:`LocalSolids.near` of that reach give the
  same first hit for every hit closer than ``reach`` (farther ones are out of range either way);
* the nearest obstacle is found by widening the search until the nearest primitive found is no
  farther than the search radius (every primitive left out is farther):
  :meth:`LocalGeometry.distance`, :meth:`LocalSolids.distance` equal :func:`uv_sim.scene.distance`
  and :func:`uv_sim.solids.signed_distance` (to rounding: the 2-D one is a numba loop over the
  same formulas);
* a seabed hill adds ``h·exp(−ρ²/2r²)`` everywhere; within a region only the hills that add more
  than :data:`HILL_TOLERANCE_M` there are kept (:func:`seabed_near`), so the depth there differs
  from the whole seabed's by less than that times the number of hills (1e-12 m each).

A query is answered for the whole grid cell its point lies in (what is within reach of any point
of the cell: a superset, so the answers stay exact), and the subsets are cached by cell and reach:
as the vehicle moves a lookup is a dict access, and the arrays the kernels read are built when it
enters a cell.  A scene of at most :data:`SMALL_SCENE` primitives is not indexed at all.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import replace
from typing import TypeVar

import numpy as np
from numba import njit

from uv_sim.scene import Geometry, distance
from uv_sim.solids import Seabed, Solids, polygon_signed_distance_2d, signed_distance

#: Side of the index's cells [m]: about half a sensor's reach (radar 10 m, sonar 20 m).
CELL_M = 10.0
#: A hill adding less than this [m] anywhere in a region is left out there.
HILL_TOLERANCE_M = 1e-12
#: First search radius [m] of a nearest-obstacle query; it grows ×4 until the answer is exact.
FIRST_RADIUS_M = 8.0
#: Subsets kept per index (the sensors and the clearance ask for a few reaches, near a cell border
#: for two or four cells).
CACHE_SIZE = 32
#: A primitive whose bounding box would cover more cells than this is checked on every query instead.
MAX_CELLS_PER_PRIMITIVE = 1024
#: A scene of at most this many primitives is not indexed: every query gets all of them, computed
#: as before the index existed (fig3d, the 3-D scenes: the same bits, no lookup).
SMALL_SCENE = 48
#: Around a cell, the seabed's hills that matter for a clearance are taken this far [m]: the
#: distance search stays within twice the vertical gap (water up to 100 m deep, interfaces.md); a
#: deeper gap takes the whole seabed.
SEABED_MARGIN_M = 250.0


class PrimitiveIndex:
    """Bounding circles (centres (N, 2) [m], radii (N,) [m]) in a uniform grid of ``cell_m`` [m]."""

    def __init__(self, centers: np.ndarray, radii: np.ndarray, cell_m: float = CELL_M) -> None:
        self.centers = np.asarray(centers, float).reshape(-1, 2)
        self.radii = np.asarray(radii, float).reshape(-1)
        self.cell_m = float(cell_m)
        cells: dict[tuple[int, int], list[int]] = {}
        always: list[int] = []
        lo = np.floor((self.centers - self.radii[:, None]) / self.cell_m).astype(np.int64)
        hi = np.floor((self.centers + self.radii[:, None]) / self.cell_m).astype(np.int64)
        for k in range(len(self.radii)):
            (i0, j0), (i1, j1) = lo[k], hi[k]
            if (i1 - i0 + 1) * (j1 - j0 + 1) > MAX_CELLS_PER_PRIMITIVE:
                always.append(k)
                continue
            for i in range(i0, i1 + 1):
                for j in range(j0, j1 + 1):
                    cells.setdefault((i, j), []).append(k)
        self.cells = {key: np.array(v, np.int64) for key, v in cells.items()}
        self.always = np.array(always, np.int64)

    def __len__(self) -> int:
        return len(self.radii)

    def near_box(self, x0: float, y0: float, x1: float, y1: float, reach_m: float) -> np.ndarray:
        """Sorted indices of the primitives whose bounding circle comes within ``reach_m`` [m] of the
        box [x0, x1] × [y0, y1] [m] (a point when x0 = x1, y0 = y1).
        """
        if not len(self.radii):
            return np.zeros(0, np.int64)
        c = self.cell_m
        i0, i1 = math.floor((x0 - reach_m) / c), math.floor((x1 + reach_m) / c)
        j0, j1 = math.floor((y0 - reach_m) / c), math.floor((y1 + reach_m) / c)
        if (i1 - i0 + 1) * (j1 - j0 + 1) > len(self.cells):           # a wide query: scan what exists
            parts = [v for (i, j), v in self.cells.items() if i0 <= i <= i1 and j0 <= j <= j1]
        else:
            parts = [v for i in range(i0, i1 + 1) for j in range(j0, j1 + 1)
                     if (v := self.cells.get((i, j))) is not None]
        parts.append(self.always)
        cand = np.unique(np.concatenate(parts)) if len(parts) > 1 else parts[0]
        if not len(cand):
            return cand
        p = self.centers[cand]
        dx = np.maximum(np.maximum(x0 - p[:, 0], p[:, 0] - x1), 0.0)
        dy = np.maximum(np.maximum(y0 - p[:, 1], p[:, 1] - y1), 0.0)
        return cand[np.hypot(dx, dy) - self.radii[cand] <= reach_m]

    def near(self, x: float, y: float, reach_m: float) -> np.ndarray:
        """Sorted indices of the primitives whose bounding circle comes within ``reach_m`` of (x, y) [m]."""
        return self.near_box(x, y, x, y, reach_m)


def polygon_circle(points: np.ndarray) -> tuple[np.ndarray, float]:
    """A circle (centre [m], radius [m]) holding the polygon: its bounding box's centre."""
    p = np.asarray(points, float)
    c = (p.min(axis=0) + p.max(axis=0)) / 2.0
    return c, float(np.max(np.hypot(*(p - c).T)))


T = TypeVar('T')


class _Subsets:
    """A small LRU of subsets keyed by (cell, reach)."""

    def __init__(self) -> None:
        self._cache: OrderedDict[tuple, object] = OrderedDict()

    def get(self, key: tuple, build: Callable[[], T]) -> T:
        hit = self._cache.get(key)
        if hit is None:
            hit = self._cache[key] = build()
            if len(self._cache) > CACHE_SIZE:
                self._cache.popitem(last=False)
        else:
            self._cache.move_to_end(key)
        return hit


def _groups(cells: np.ndarray) -> list[np.ndarray]:
    """Indices of the points, grouped by their grid cells (N, 2)."""
    if len(cells) <= 1:
        return [np.arange(len(cells))] if len(cells) else []
    _, inverse = np.unique(cells, axis=0, return_inverse=True)
    order = np.argsort(inverse.ravel(), kind='stable')
    bounds = np.flatnonzero(np.diff(inverse.ravel()[order])) + 1
    return np.split(order, bounds)


class _Indexed:
    """What :class:`LocalGeometry` and :class:`LocalSolids` share: the index, the cell-keyed subsets,
    the widening nearest-distance search.
    """

    index: PrimitiveIndex

    def _init_index(self, centers: np.ndarray, radii: np.ndarray, cell_m: float) -> None:
        self.index = PrimitiveIndex(centers, radii, cell_m)
        self.small = len(radii) <= SMALL_SCENE
        self._everything = np.arange(len(radii), dtype=np.int64)
        self._subsets = _Subsets()

    def _cell(self, x_m: float, y_m: float) -> tuple[int, int]:
        c = self.index.cell_m
        return math.floor(x_m / c), math.floor(y_m / c)

    def _near_cell(self, cell: tuple[int, int], reach_m: float) -> np.ndarray:
        """Indices of the primitives within ``reach_m`` of any point of ``cell``."""
        if self.small:
            return self._everything
        c = self.index.cell_m
        i, j = cell
        return self.index.near_box(i * c, j * c, (i + 1) * c, (j + 1) * c, reach_m)

    def _widening(self, points: np.ndarray, dist_of: Callable[[tuple[int, int], float, np.ndarray], np.ndarray]
                  ) -> np.ndarray:
        """Exact nearest distances [m] of ``points`` (N, ≥ 2; x, y first), cell by cell:
        ``dist_of(cell, radius, pts)`` gives the distances to the primitives within ``radius`` of the
        cell (and whatever else always counts, e.g. a seabed); the search widens until the answer
        is within its radius (or holds every primitive).
        """
        out = np.full(len(points), np.inf)
        cells = np.floor(points[:, :2] / self.index.cell_m).astype(np.int64)
        for group in _groups(cells):
            cell = (int(cells[group[0], 0]), int(cells[group[0], 1]))
            todo = group
            radius = math.inf if self.small else FIRST_RADIUS_M
            while len(todo):
                d = dist_of(cell, radius, points[todo])
                done = d <= radius
                if math.isinf(radius) or len(self._near_cell(cell, radius)) == len(self.index):
                    done[:] = True
                out[todo[done]] = d[done]
                todo = todo[~done]
                radius *= 4.0
        return out


class LocalGeometry(_Indexed):
    """A 2-D :class:`~uv_sim.scene.Geometry` indexed: its primitives near a point, exact distances."""

    def __init__(self, geometry: Geometry, cell_m: float = CELL_M) -> None:
        self.geometry = geometry
        self.n_circles = len(geometry.circles)
        circles = [polygon_circle(p) for p in geometry.polygons]
        centers = np.concatenate([geometry.circles[:, :2].reshape(-1, 2),
                                  np.array([c for c, _ in circles]).reshape(-1, 2)])
        radii = np.concatenate([geometry.circles[:, 2].reshape(-1), np.array([r for _, r in circles])])
        self._init_index(centers, radii, cell_m)
        self._edges = geometry.polygon_edges

    def subset(self, idx: np.ndarray) -> Geometry:
        """The geometry holding the primitives ``idx``."""
        return self._packed(idx)[0]

    def _packed(self, idx: np.ndarray) -> tuple[Geometry, tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """The geometry of the primitives ``idx`` and its arrays for :func:`planar_distance_kernel`."""
        if len(idx) == len(self.index):
            g = self.geometry
        else:
            ci, pi = idx[idx < self.n_circles], idx[idx >= self.n_circles] - self.n_circles
            g = Geometry(circles=self.geometry.circles[ci], polygons=[self.geometry.polygons[k] for k in pi])
            g.__dict__['polygon_edges'] = [self._edges[k] for k in pi]    # the cached property, found once
        edges = g.polygon_edges
        counts = np.array([len(e) for e in edges], np.int64)
        index = np.stack([np.cumsum(counts) - counts, counts], axis=1) if len(counts) else np.zeros((0, 2), np.int64)
        flat = np.ascontiguousarray(np.concatenate(edges) if edges else np.zeros((0, 4)))
        return g, (np.ascontiguousarray(g.circles.reshape(-1, 3)), flat, index)

    def _at(self, cell: tuple[int, int], reach_m: float) -> tuple[Geometry, tuple]:
        return self._subsets.get((cell, reach_m), lambda: self._packed(self._near_cell(cell, reach_m)))

    def near(self, x_m: float, y_m: float, reach_m: float) -> Geometry:
        """Every primitive with a point within ``reach_m`` [m] of (x, y) [m] (and perhaps a few more)."""
        if self.small:
            return self.geometry
        return self._at(self._cell(x_m, y_m), reach_m)[0]

    def distance(self, points_xy: np.ndarray) -> np.ndarray:
        """:func:`uv_sim.scene.distance` of (N, 2) points [m] (to rounding), looking only near each;
        a small scene's exactly (the same function).
        """
        pts = np.ascontiguousarray(np.atleast_2d(np.asarray(points_xy, float))[:, :2])
        if self.small:
            return distance(self.geometry, pts)
        return self._widening(pts, lambda cell, r, p: planar_distance_kernel(*self._at(cell, r)[1],
                                                                             np.ascontiguousarray(p)))


@njit(cache=True)
def planar_distance_kernel(circles: np.ndarray, edges: np.ndarray, poly_index: np.ndarray,
                           pts: np.ndarray) -> np.ndarray:
    """(N,) signed distances [m] from points (N, 2) to circles (C, 3) and polygons (edges (E, 4),
    ``poly_index`` (P, 2) = first edge, count); ``+inf`` for none: :func:`uv_sim.scene.distance` in
    one loop.
    """
    out = np.empty(pts.shape[0])
    for i in range(pts.shape[0]):
        x, y = pts[i, 0], pts[i, 1]
        best = math.inf
        for k in range(circles.shape[0]):
            best = min(best, math.hypot(x - circles[k, 0], y - circles[k, 1]) - circles[k, 2])
        for p in range(poly_index.shape[0]):
            best = min(best, polygon_signed_distance_2d(edges, poly_index[p, 0], poly_index[p, 1], x, y))
        out[i] = best
    return out


def seabed_near(seabed: Seabed | None, x0: float, y0: float, x1: float, y1: float) -> Seabed | None:
    """The seabed with only the hills that add more than :data:`HILL_TOLERANCE_M` [m] somewhere in the
    box [x0, x1] × [y0, y1] [m], and the bound of its gradient over the box (the ray march's steps
    there: far hills no longer shorten them).  Valid inside the box only.
    """
    if seabed is None or not len(seabed.hills):
        return seabed
    h = np.asarray(seabed.hills, float)
    dx = np.maximum(np.maximum(x0 - h[:, 0], h[:, 0] - x1), 0.0)
    dy = np.maximum(np.maximum(y0 - h[:, 1], h[:, 1] - y1), 0.0)
    rho2 = dx * dx + dy * dy
    with np.errstate(divide='ignore'):
        keep = np.log(np.abs(h[:, 2]) / HILL_TOLERANCE_M) > rho2 / (2.0 * h[:, 3] ** 2)
    # |∇ of a hill| = |h|/r · g(ρ/r), g(u) = u·exp(−u²/2), at most g(1); over the box ρ lies in
    # [ρ_min, ρ_max], so g is at most its value at the end nearest u = 1 (or g(1) inside)
    fx = np.maximum(np.abs(x0 - h[:, 0]), np.abs(x1 - h[:, 0]))
    fy = np.maximum(np.abs(y0 - h[:, 1]), np.abs(y1 - h[:, 1]))
    u0, u1 = np.sqrt(rho2) / h[:, 3], np.hypot(fx, fy) / h[:, 3]
    u = np.clip(1.0, u0, u1)
    bound = math.hypot(seabed.slope_x, seabed.slope_y) + float(np.sum(np.abs(h[:, 2]) / h[:, 3] * u
                                                                      * np.exp(-u * u / 2.0)))
    return replace(seabed, hills=h[keep], gradient_bound=bound)


class LocalSolids(_Indexed):
    """3-D :class:`~uv_sim.solids.Solids` indexed by their footprints: the solids near a point (with
    the seabed's hills that matter there), exact signed distances.
    """

    def __init__(self, solids: Solids, cell_m: float = CELL_M) -> None:
        self.solids = solids
        s = solids
        poly = [polygon_circle(p) for p in s.polygons]
        centers = [s.circles[:, :2].reshape(-1, 2), np.array([c for c, _ in poly]).reshape(-1, 2),
                   s.boxes[:, :2].reshape(-1, 2), s.spheres[:, :2].reshape(-1, 2)]
        radii = [s.circles[:, 2].reshape(-1), np.array([r for _, r in poly]),
                 np.hypot(s.boxes[:, 3], s.boxes[:, 4]).reshape(-1), s.spheres[:, 3].reshape(-1)]
        self.kinds = np.cumsum([0] + [len(r) for r in radii])        # where circles, polygons, boxes, spheres start
        self._init_index(np.concatenate(centers), np.concatenate(radii), cell_m)
        self.small = self.small and (s.seabed is None or len(s.seabed.hills) <= SMALL_SCENE)

    @property
    def seabed(self) -> Seabed | None:
        return self.solids.seabed

    def subset(self, idx: np.ndarray, seabed: Seabed | None) -> Solids:
        """The solids ``idx`` and ``seabed``."""
        if len(idx) == len(self.index) and seabed is self.seabed:
            return self.solids
        k, s = self.kinds, self.solids
        part = [idx[(idx >= k[j]) & (idx < k[j + 1])] - k[j] for j in range(4)]
        return Solids(circles=s.circles[part[0]], polygons=[s.polygons[i] for i in part[1]],
                      polygon_depths=s.polygon_depths[part[1]].reshape(-1, 2), boxes=s.boxes[part[2]],
                      spheres=s.spheres[part[3]], seabed=seabed)

    def _seabed_of(self, cell: tuple[int, int], margin_m: float) -> Seabed | None:
        c = self.index.cell_m
        i, j = cell
        return seabed_near(self.seabed, i * c - margin_m, j * c - margin_m, (i + 1) * c + margin_m,
                           (j + 1) * c + margin_m)

    def _at(self, cell: tuple[int, int], reach_m: float, margin_m: float) -> Solids:
        return self._subsets.get((cell, reach_m, margin_m), lambda: self.subset(
            self._near_cell(cell, reach_m), self._seabed_of(cell, margin_m)))

    def near(self, x_m: float, y_m: float, reach_m: float) -> Solids:
        """Every solid with a point within ``reach_m`` [m] of (x, y) [m] horizontally, and the seabed with
        the hills that matter within that reach.
        """
        if self.small:
            return self.solids
        return self._at(self._cell(x_m, y_m), reach_m, reach_m)

    def distance(self, points_xyz: np.ndarray, with_seabed: bool = True) -> np.ndarray:
        """:func:`uv_sim.solids.signed_distance` of (N, 3) ENU points [m], looking only near each; a small
        scene's exactly (the same function).

        The seabed's distance is searched within twice the vertical gap of each point (horizontally,
        see :func:`uv_sim.solids.seabed_distance_kernel`), so its hills are taken within
        :data:`SEABED_MARGIN_M` of the cell (the whole seabed for a deeper gap).
        """
        pts = np.ascontiguousarray(np.atleast_2d(np.asarray(points_xyz, float)).reshape(-1, 3))
        if self.small:
            return signed_distance(self.solids, pts, with_seabed)
        use_sb = with_seabed and self.seabed is not None
        deep = use_sb and float(np.max(self.seabed.depth_m + np.abs(self.seabed.slope_x) * np.abs(pts[:, 0])
                                       + np.abs(self.seabed.slope_y) * np.abs(pts[:, 1]) + pts[:, 2])) \
            > SEABED_MARGIN_M / 2.0 - 1.0                              # a gap the margin does not cover

        def dist_of(cell: tuple[int, int], radius: float, p: np.ndarray) -> np.ndarray:
            if not use_sb:
                return signed_distance(self._at(cell, radius, 0.0), p, False)
            if deep:
                return signed_distance(self.subset(self._near_cell(cell, radius), self.seabed), p, True)
            return signed_distance(self._at(cell, radius, SEABED_MARGIN_M), p, True)
        return self._widening(pts, dist_of)
