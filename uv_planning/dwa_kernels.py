"""The dynamic window's compiled loops, each next to the numpy (or scipy) form it must equal to the
last bit (no rclpy): the tests hold one against the other.

* :func:`unicycle_arcs` — the rollout points of constant-(v, ω) arcs, the trigonometry once per
  distinct ω (a window has few) — against :func:`unicycle_arcs_numpy`;
* :class:`PathBlocks` — the nearest path point of many query points by blocks of the path with
  their bounding circles, ties left to the KD-tree — against ``cKDTree.query``;
* :func:`sample_bordered` — a distance grid with a ring of 0 around it read at world points —
  against :func:`sample_bordered_numpy`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

MIN_ARC_RADPS = 1e-4       # |ω| below this is taken as this [rad/s]: one formula for every sample
BLOCK_POINTS = 16          # path points per bounding circle of PathBlocks


# --------------------------------------------------------------------------------------------
# Rollouts


def arc_rates(w: np.ndarray) -> np.ndarray:
    """The yaw rates [rad/s] the arcs use: |ω| below 1e-4 rad/s is taken as 1e-4 (over 3 s at 1 m/s
    that bends a straight line by under half a millimetre).
    """
    return np.where(np.abs(w) < MIN_ARC_RADPS, np.where(w < 0, -MIN_ARC_RADPS, MIN_ARC_RADPS), w)


def unicycle_arcs(x0: float, y0: float, yaw0: float, v: np.ndarray, w: np.ndarray, t: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, y, yaw) (S, K) [m, rad] of S constant-(v, ω) arcs at the times ``t`` (K,) [s]:
    x0 + (v/ω)·(sin(yaw0 + ω t) − sin yaw0), y0 − (v/ω)·(cos(yaw0 + ω t) − cos yaw0), yaw0 + ω t.
    """
    w_arc = arc_rates(w)
    # The trigonometry depends on ω only: once per distinct ω, then gathered in the loop.
    w_unique, which = np.unique(w_arc, return_inverse=True)
    yaw_arc = yaw0 + w_unique[:, None] * t[None, :]
    sin_u, cos_u = np.sin(yaw_arc) - np.sin(yaw0), np.cos(yaw_arc) - np.cos(yaw0)
    return _arcs(float(x0), float(y0), float(yaw0), np.ascontiguousarray(v, float), np.ascontiguousarray(w, float),
                 np.ascontiguousarray(w_arc, float), which.astype(np.int64).ravel(), sin_u, cos_u, t)


def unicycle_arcs_numpy(x0: float, y0: float, yaw0: float, v: np.ndarray, w: np.ndarray, t: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`unicycle_arcs` in numpy, the same floats."""
    w_arc = arc_rates(w)
    w_unique, which = np.unique(w_arc, return_inverse=True)
    yaw_arc = yaw0 + w_unique[:, None] * t[None, :]
    sin_arc, cos_arc = (np.sin(yaw_arc) - np.sin(yaw0))[which], (np.cos(yaw_arc) - np.cos(yaw0))[which]
    r = (v / w_arc)[:, None]
    return x0 + r * sin_arc, y0 - r * cos_arc, yaw0 + w[:, None] * t[None, :]


@njit(cache=True)
def _arcs(x0: float, y0: float, yaw0: float, v: np.ndarray, w: np.ndarray, w_arc: np.ndarray, which: np.ndarray,
          sin_u: np.ndarray, cos_u: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The arc points from the trigonometry of each distinct ω (rows of ``sin_u``, ``cos_u``; sample
    s uses row ``which[s]``).
    """
    n, k = v.shape[0], t.shape[0]
    x, y, yaw = np.empty((n, k)), np.empty((n, k)), np.empty((n, k))
    for s in range(n):
        r = v[s] / w_arc[s]
        u = which[s]
        for j in range(k):
            x[s, j] = x0 + r * sin_u[u, j]
            y[s, j] = y0 - r * cos_u[u, j]
            yaw[s, j] = yaw0 + w[s] * t[j]
    return x, y, yaw


# --------------------------------------------------------------------------------------------
# The nearest path point


class PathBlocks:
    """A path's points (N, 2) [m] in blocks of ``BLOCK_POINTS`` with their bounding circles, to find
    the nearest point of many query points as the KD-tree ``tree`` of the same points does.
    """

    def __init__(self, points: np.ndarray, tree: cKDTree) -> None:
        self.tree = tree
        self.xs = np.ascontiguousarray(points[:, 0]) if points.ndim == 2 else np.zeros(0)
        self.ys = np.ascontiguousarray(points[:, 1]) if points.ndim == 2 else np.zeros(0)
        nb = -(-len(self.xs) // BLOCK_POINTS)
        pad = np.full(nb * BLOCK_POINTS - len(self.xs), np.nan)
        bx = np.concatenate([self.xs, pad]).reshape(nb, BLOCK_POINTS)
        by = np.concatenate([self.ys, pad]).reshape(nb, BLOCK_POINTS)
        self.cx, self.cy = np.nanmean(bx, axis=1), np.nanmean(by, axis=1)
        r = np.nanmax(np.hypot(bx - self.cx[:, None], by - self.cy[:, None]), axis=1) if nb else np.zeros(0)
        self.radius = r * (1.0 + 1e-12) + 1e-9

    def nearest(self, qx: np.ndarray, qy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance [m] to, and index of, the nearest point of every query point (flat arrays): what
        ``tree.query`` answers, the same floats (the tree itself settles exact ties, and takes
        non-finite input).
        """
        qx, qy = np.ascontiguousarray(qx, float), np.ascontiguousarray(qy, float)
        if len(self.xs) == 0 or not (np.isfinite(self.radius).all() and np.isfinite(qx).all()
                                     and np.isfinite(qy).all()):
            return self.tree.query(np.stack([qx, qy], axis=1))
        d, i, tied = _nearest_on_path(self.xs, self.ys, self.cx, self.cy, self.radius, qx, qy)
        if tied.any():                    # the KD-tree's choice among equally near points
            i[tied] = self.tree.query(np.stack([qx[tied], qy[tied]], axis=1))[1]
        return d, i


@njit(cache=True)
def _nearest_on_path(px: np.ndarray, py: np.ndarray, cx: np.ndarray, cy: np.ndarray, radius: np.ndarray,
                     qx: np.ndarray, qy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nearest of the points (px, py) [m] to each query point: distance ``sqrt(dx² + dy²)`` of the
    least ``dx² + dy²`` (as the KD-tree computes it), the lowest index at it, and whether another
    point is exactly as near.  Exact: the points come in blocks of ``BLOCK_POINTS`` within
    ``radius`` of (cx, cy); a block whose circle lies farther than the best so far (by 1e-9 m) is
    skipped.
    """
    n, m, nb = px.shape[0], qx.shape[0], cx.shape[0]
    dist = np.empty(m)
    idx = np.empty(m, np.int64)
    tied = np.zeros(m, np.bool_)
    margin = 1e-9
    seed = 0
    for j in range(m):
        x, y = qx[j], qy[j]
        dx, dy = x - px[seed], y - py[seed]        # the previous answer bounds this one (neighbours)
        best2, bi, tie = dx * dx + dy * dy, seed, False
        best = math.sqrt(best2)
        for b in range(nb):
            ex, ey = x - cx[b], y - cy[b]
            reach = best + radius[b] + margin
            if ex * ex + ey * ey > reach * reach:   # the whole block is farther than the best
                continue
            for k in range(b * BLOCK_POINTS, min((b + 1) * BLOCK_POINTS, n)):
                dx, dy = x - px[k], y - py[k]
                d2 = dx * dx + dy * dy              # compared squared, as the KD-tree does
                if d2 < best2:
                    best2, bi, tie = d2, k, False
                    best = math.sqrt(d2)
                elif d2 == best2 and k != bi:
                    tie = True                      # the KD-tree will choose
                    bi = min(bi, k)
        dist[j] = best
        idx[j] = bi
        tied[j] = tie
        seed = bi
    return dist, idx, tied


# --------------------------------------------------------------------------------------------
# Sampling a distance grid


def sample_bordered_numpy(bordered: np.ndarray, rows: np.ndarray, cols: np.ndarray, h: int, w: int) -> np.ndarray:
    """The values of a grid (h, w) with a ring of 0 around it (``bordered``, flat (h + 2)·(w + 2)) at
    cells (``GridSpec.world_to_cell``'s rows and columns, any shape), clipped into the ring.
    """
    r = np.clip(rows + 1, 0, h + 1)
    c = np.clip(cols + 1, 0, w + 1)
    return bordered.take(r * (w + 2) + c)


@njit(cache=True)
def sample_bordered(bordered: np.ndarray, x: np.ndarray, y: np.ndarray, origin_x: float, origin_y: float,
                    res: float, h: int, w: int) -> np.ndarray:
    """:func:`sample_bordered_numpy` at finite world points (flat) [m]: the cell of
    ``GridSpec.world_to_cell`` (``floor((x − x0) / res)``), clipped into the ring of 0.
    """
    out = np.empty(x.shape[0], bordered.dtype)
    for i in range(x.shape[0]):
        c = int(math.floor((x[i] - origin_x) / res)) + 1
        r = int(math.floor((y[i] - origin_y) / res)) + 1
        c = min(max(c, 0), w + 1)
        r = min(max(r, 0), h + 1)
        out[i] = bordered[r * (w + 2) + c]
    return out
