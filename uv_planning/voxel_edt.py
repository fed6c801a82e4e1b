"""The capped 3-D distance transform computed only in a window (issue 27: speed).

After a ``/voxel_map`` the 3-D planner (and after a ping the mapper) recomputes the distance field
where voxels changed: exact in the box of the changes grown by the cap, from the occupancy of the
box grown by twice the cap (distances below the cap depend only on occupied voxels closer than it).
With a cap of 17 voxels both boxes cover most of a 80 × 100 × 100 grid, and the full transform of
the larger one did the second and third passes for voxels that were then thrown away.
:func:`squared_distance_window` does each pass only where the next one reads it: the first along
every row, keeping the window's columns; the second for the window's rows; the third for its layers.
Each row keeps the span of its finite values (the columns within the cap of an occupied voxel), and
the second and third passes take a row only over that span (session 10: 1.2× less CPU on a
box_trap-like grid, ``bench/bench_voxel_update.py``).
The values are those of :func:`uv_planning.voxel.squared_distance_voxels` cropped to the window,
bit for bit (``test/test_voxel_edt.py``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from uv_planning.voxel import _FASTMATH, _min_plus


@njit(cache=True, fastmath=_FASTMATH)
def squared_distance_window(occ: np.ndarray, cap_voxels: float, k0: int, k1: int, r0: int, r1: int,
                            c0: int, c1: int) -> np.ndarray:
    """``squared_distance_voxels(occ, cap_voxels)[k0:k1, r0:r1, c0:c1]`` [voxels²] (float32, ``inf``
    beyond the cap), without computing the rest.
    """
    nz, ny, nx = occ.shape
    cap = np.float32(cap_voxels * cap_voxels)
    reach = int(math.floor(cap_voxels))
    inf = np.float32(np.inf)
    wc, hr = c1 - c0, r1 - r0
    a = np.empty((nz, ny, wc), np.float32)
    row = np.empty(nx, np.int64)
    lo1 = np.full((nz, ny), wc, np.int64)               # each row's finite span [lo, hi) (empty: lo ≥ hi)
    hi1 = np.zeros((nz, ny), np.int64)
    for k in range(nz):                                 # pass 1: along each row, the window's columns kept
        for r in range(ny):
            last = -(1 << 30)
            for c in range(nx):
                if occ[k, r, c]:
                    last = c
                row[c] = c - last
            last = 1 << 30
            for c in range(nx - 1, c0 - 1, -1):
                if occ[k, r, c]:
                    last = c
                if c < c1:
                    dc = min(row[c], last - c)
                    if dc <= reach:
                        a[k, r, c - c0] = dc * dc
                        if hi1[k, r] == 0:
                            hi1[k, r] = c - c0 + 1
                        lo1[k, r] = c - c0
                    else:
                        a[k, r, c - c0] = inf
    b = np.empty((nz, hr, wc), np.float32)
    lo2 = np.full((nz, hr), wc, np.int64)
    hi2 = np.zeros((nz, hr), np.int64)
    layer_finite = np.zeros(nz, np.bool_)
    for k in range(nz):                                 # pass 2: the window's rows, rows within reach
        for r in range(r0, r1):
            i = r - r0
            lo, hi = lo1[k, r], hi1[k, r]
            dst = b[k, i]
            dst[:] = a[k, r]
            for dr in range(-reach, reach + 1):
                q = r + dr
                if dr != 0 and 0 <= q < ny and lo1[k, q] < hi1[k, q]:
                    s0, s1 = lo1[k, q], hi1[k, q]      # only the source row's finite span
                    _min_plus(dst[s0:s1], a[k, q, s0:s1], np.float32(dr * dr))
                    lo, hi = min(lo, s0), max(hi, s1)
            if lo < hi:
                lo2[k, i], hi2[k, i] = lo, hi
                layer_finite[k] = True
    out = np.empty((k1 - k0, hr, wc), np.float32)
    for k in range(k0, k1):                             # pass 3: the window's layers, layers within reach
        j = k - k0
        out[j] = b[k]
        for dk in range(-reach, reach + 1):
            q = k + dk
            if dk != 0 and 0 <= q < nz and layer_finite[q]:
                w = np.float32(dk * dk)
                for i in range(hr):
                    s0, s1 = lo2[q, i], hi2[q, i]
                    if s0 < s1:
                        _min_plus(out[j, i, s0:s1], b[q, i, s0:s1], w)
        o = out[j].reshape(hr * wc)
        for i in range(hr * wc):
            if o[i] > cap:
                o[i] = inf
    return out


def grown_boxes(box: tuple[int, int, int, int, int, int], shape: tuple[int, int, int], cap_voxels: float
                ) -> tuple[tuple[slice, ...], tuple[slice, ...], tuple[int, ...]]:
    """(the half-open box (k0, k1, r0, r1, c0, c1) grown by the cap and clipped: where the field
    changes; grown by twice the cap: the occupancy it depends on; the first's bounds inside the
    second (k0, k1, r0, r1, c0, c1)).
    """
    n = int(math.ceil(cap_voxels)) + 1
    lo = [max(a - n, 0) for a in box[0::2]]
    hi = [min(b + n, m) for b, m in zip(box[1::2], shape)]
    lo_i = [max(a - 2 * n, 0) for a in box[0::2]]
    hi_i = [min(b + 2 * n, m) for b, m in zip(box[1::2], shape)]
    out = tuple(slice(a, b) for a, b in zip(lo, hi))
    inner = tuple(slice(a, b) for a, b in zip(lo_i, hi_i))
    rel = tuple(v for a, b, ai in zip(lo, hi, lo_i) for v in (a - ai, b - ai))
    return out, inner, rel


def squared_distance_in_box(occupied: np.ndarray, box: tuple[int, int, int, int, int, int],
                            cap_voxels: float) -> tuple[tuple[slice, ...], np.ndarray]:
    """(where, the squared distances [voxels²] there) after the voxels of the half-open ``box``
    changed: the box grown by the cap, exact (the full transform of the new grid, cropped).
    """
    out, inner, rel = grown_boxes(box, occupied.shape, cap_voxels)
    return out, squared_distance_window(np.ascontiguousarray(occupied[inner]), cap_voxels, *rel)


__all__ = ['grown_boxes', 'squared_distance_in_box', 'squared_distance_window']
