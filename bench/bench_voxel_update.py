"""The 3-D distance update after a /voxel_map or a ping (issue 27): the transform's passes only where
the next reads them (``uv_planning.voxel_edt.squared_distance_window``) against the full transform of
the box grown by twice the cap, cropped (what the planner and the mapper did before), same run.

    python bench/bench_voxel_update.py

A box_trap-like grid (80 × 100 × 100 voxels at 0.25 m: the trap's walls, a seabed, a few returns),
then updates where some tens of voxels flicker inside a box of about 30 × 40 × 30 voxels (as the
sonar's view in the 3-D box_trap run; the planner's cap 4.15 m = 16.6 voxels, the mapper's 3 m).
Both are timed in CPU time (process time), which another process on the machine moves less.
"""

from __future__ import annotations

import os
import platform
import statistics
import time

import numpy as np

from uv_planning.voxel import squared_distance_voxels
from uv_planning.voxel_edt import grown_boxes, squared_distance_in_box


def scene(rng: np.random.Generator) -> np.ndarray:
    occ = np.zeros((80, 100, 100), bool)
    occ[8:24, 40:70, 40] = occ[8:24, 40:70, 70] = occ[8:24, 40, 40:70] = occ[8:24, 70, 40:70] = True
    occ[76:] = True
    occ |= rng.random(occ.shape) < 2e-4
    return occ


def old_update(occ: np.ndarray, box: tuple[int, ...], cap: float) -> np.ndarray:
    out, inner, _ = grown_boxes(box, occ.shape, cap)
    full = squared_distance_voxels(np.ascontiguousarray(occ[inner]), cap)
    rel = tuple(slice(o.start - i.start, o.stop - i.start) for o, i in zip(out, inner))
    return full[rel]


def main() -> None:
    rng = np.random.default_rng(0)
    occ = scene(rng)
    updates = []
    for _ in range(40):
        lo = (int(rng.integers(4, 20)), int(rng.integers(30, 45)), int(rng.integers(30, 45)))
        box = (lo[0], lo[0] + 30, lo[1], lo[1] + 40, lo[2], lo[2] + 30)
        new = occ.copy()
        sub = new[box[0]:box[1], box[2]:box[3], box[4]:box[5]]
        flip = rng.random(sub.shape) < 4e-4
        sub[flip] = ~sub[flip]
        updates.append((new, box))
        occ = new
    print(f'Machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, '
          f'load {os.getloadavg()[0]:.1f}')
    print('| cap [voxels] | update | CPU per update [ms] | old / new |')
    print('| --- | --- | --- | --- |')
    for cap in (16.6, 12.0):
        for o, b in updates[:2]:                                         # compiled or loaded first
            assert np.array_equal(old_update(o, b, cap), squared_distance_in_box(o, b, cap)[1])
        times: dict[str, list[float]] = {'old': [], 'new': []}
        for _ in range(3):
            for name, fn in (('old', old_update), ('new', squared_distance_in_box)):
                c = time.process_time()
                for o, b in updates:
                    fn(o, b, cap)
                times[name].append((time.process_time() - c) / len(updates))
        old, new = statistics.median(times['old']), statistics.median(times['new'])
        print(f'| {cap:g} | full transform of the box grown by 2 caps, cropped | {old * 1e3:.1f} | |')
        print(f'| {cap:g} | squared_distance_window (each pass where the next reads) | {new * 1e3:.1f} '
              f'| {old / new:.2f} |')


if __name__ == '__main__':
    main()
