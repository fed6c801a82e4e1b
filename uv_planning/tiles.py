"""Rolling windows and sparse tiles, in 2-D and 3-D (no rclpy).

Long missions keep two kinds of map (issue 26):

* a **window** centred on the vehicle, a dense array of fine cells whose lower corner sits on whole
  cells of a fixed lattice (world cell index ``i`` spans ``[origin + i·res, origin + (i+1)·res)``);
  :func:`window_corner` says where the window's corner goes as the vehicle moves (by whole steps of
  ``step`` cells, clamped to the world's extent when it has one), :func:`shift_window` moves the
  content of an array by whole cells, filling what enters;
* a **coarse layer** over the whole mission, stored sparsely in tiles (:class:`SparseTiles`): only
  tiles that were written hold memory, so a 2 km × 2 km area with a few obstacles costs little;
  :func:`block_reduce` turns fine cells into coarse ones (the max, or any, of each block).

Index tuples are in array order: (row, col) in 2-D, (layer, row, col) in 3-D.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence

import numpy as np


def window_corner(centre_cell: Sequence[int], size_cells: Sequence[int], step_cells: int,
                  current: Sequence[int] | None = None,
                  world_lo: Sequence[int] | None = None, world_hi: Sequence[int] | None = None
                  ) -> tuple[int, ...]:
    """The lattice index of a window's lower corner, per axis.

    The corner is a multiple of ``step_cells`` (so a coarse cell of ``step_cells`` fine cells never
    straddles the window's edge) nearest to centring the window on ``centre_cell``; with ``current``
    given, the corner only moves once the centre is more than ``step_cells`` off the window's middle
    (no flip-flop on a boundary).  With the world's extent ``[world_lo, world_hi)`` [cells] given,
    the window stays inside it where it fits (a world smaller than the window: the corner is
    ``world_lo``).
    """
    out = []
    for a, (c, n) in enumerate(zip(centre_cell, size_cells, strict=True)):
        if current is not None and abs(c - (current[a] + n // 2)) <= step_cells:
            corner = int(current[a])
        else:
            corner = int(math.floor((c - n / 2) / step_cells + 0.5)) * step_cells
        if world_lo is not None and world_hi is not None:
            lo, hi = int(world_lo[a]), int(world_hi[a])
            if hi - lo <= n:
                corner = lo
            else:
                corner = min(max(corner, lo), hi - n)
        out.append(corner)
    return tuple(out)


def shift_window(values: np.ndarray, shift_cells: Sequence[int], fill: float | int | bool) -> np.ndarray:
    """A new array of the same shape where ``out[i] = values[i + shift]`` (the window's corner moved by
    ``+shift`` cells); cells that enter the window are ``fill``.
    """
    out = np.full_like(values, fill)
    src, dst = [], []
    for s, n in zip(shift_cells, values.shape, strict=True):
        s = int(s)
        if abs(s) >= n:
            return out
        src.append(slice(max(s, 0), n + min(s, 0)))
        dst.append(slice(max(-s, 0), n - max(s, 0)))
    out[tuple(dst)] = values[tuple(src)]
    return out


def block_reduce(fine: np.ndarray, factor: int, how: str = 'max', fill: float | int | bool = 0) -> np.ndarray:
    """Coarse cells of ``factor`` fine cells per axis: each the max (``how='max'``) or the any
    (``'any'``) of its block; a partial block at the high end is padded with ``fill``.
    """
    pad = [(0, (-n) % factor) for n in fine.shape]
    if any(p for _, p in pad):
        fine = np.pad(fine, pad, constant_values=fill)
    shape = []
    for n in fine.shape:
        shape += [n // factor, factor]
    blocks = fine.reshape(shape)
    axes = tuple(range(1, 2 * fine.ndim, 2))
    if how == 'any':
        return blocks.any(axis=axes)
    if how == 'max':
        return blocks.max(axis=axes)
    raise ValueError(f'block_reduce: how must be max or any, not {how!r}')


class SparseTiles:
    """An unbounded N-D array of cells stored as square tiles of ``tile_cells`` per axis, created on
    first write; every cell never written reads ``fill``.  Memory follows what was written, not the
    extent of the world (:attr:`memory_bytes`).
    """

    def __init__(self, ndim: int, tile_cells: int, dtype: np.dtype | type, fill: float | int | bool) -> None:
        if ndim < 1 or tile_cells < 1:
            raise ValueError('SparseTiles: ndim and tile_cells must be >= 1')
        self.ndim = ndim
        self.tile = int(tile_cells)
        self.dtype = np.dtype(dtype)
        self.fill = fill
        self.tiles: dict[tuple[int, ...], np.ndarray] = {}

    @property
    def memory_bytes(self) -> int:
        """Bytes held by the tiles' arrays."""
        return sum(t.nbytes for t in self.tiles.values())

    def __len__(self) -> int:
        return len(self.tiles)

    def _spans(self, lo: Sequence[int], shape: Sequence[int]
               ) -> Iterator[tuple[tuple[int, ...], tuple[slice, ...], tuple[slice, ...]]]:
        """(tile key, slice in the tile, slice in the block) of every tile the box overlaps."""
        t = self.tile
        ranges = [range(math.floor(a / t), math.floor((a + n - 1) / t) + 1) if n > 0 else range(0)
                  for a, n in zip(lo, shape, strict=True)]
        for key in np.ndindex(*[len(r) for r in ranges]):
            tk = tuple(r[i] for r, i in zip(ranges, key, strict=True))
            in_tile, in_block = [], []
            for a, n, k in zip(lo, shape, tk, strict=True):
                s, e = max(a, k * t), min(a + n, (k + 1) * t)
                in_tile.append(slice(s - k * t, e - k * t))
                in_block.append(slice(s - a, e - a))
            yield tk, tuple(in_tile), tuple(in_block)

    def write(self, lo: Sequence[int], block: np.ndarray, how: str = 'set') -> None:
        """Write ``block`` with its cell 0 at index ``lo``: ``'set'`` replaces, ``'max'`` keeps the
        larger.  A tile left all ``fill`` by a ``'set'`` is freed.
        """
        if block.ndim != self.ndim:
            raise ValueError(f'SparseTiles: a {block.ndim}-D block into {self.ndim}-D tiles')
        for key, in_tile, in_block in self._spans(lo, block.shape):
            part = block[in_block]
            tile = self.tiles.get(key)
            if tile is None:
                if not np.any(part != self.fill):
                    continue
                tile = self.tiles[key] = np.full((self.tile,) * self.ndim, self.fill, self.dtype)
            if how == 'max':
                np.maximum(tile[in_tile], part, out=tile[in_tile], casting='unsafe')
            elif how == 'set':
                tile[in_tile] = part
                if not np.any(tile != self.fill):
                    del self.tiles[key]
            else:
                raise ValueError(f'SparseTiles.write: how must be set or max, not {how!r}')

    def read(self, lo: Sequence[int], shape: Sequence[int]) -> np.ndarray:
        """The dense box of ``shape`` cells from index ``lo`` (a box over many more tiles than are
        held visits only the held ones).
        """
        out = np.full(tuple(int(n) for n in shape), self.fill, self.dtype)
        t = self.tile
        first = [math.floor(a / t) for a in lo]
        last = [math.floor((a + n - 1) / t) for a, n in zip(lo, shape, strict=True)]
        if math.prod(max(b - a + 1, 0) for a, b in zip(first, last, strict=True)) > 4 * len(self.tiles):
            for key, tile in self.tiles.items():
                if all(a <= k <= b for k, a, b in zip(key, first, last, strict=True)):
                    src, dst = [], []
                    for k, a, n in zip(key, lo, shape, strict=True):
                        s, e = max(a, k * t), min(a + n, (k + 1) * t)
                        src.append(slice(s - k * t, e - k * t))
                        dst.append(slice(s - a, e - a))
                    out[tuple(dst)] = tile[tuple(src)]
            return out
        for key, in_tile, in_block in self._spans(lo, shape):
            tile = self.tiles.get(key)
            if tile is not None:
                out[in_block] = tile[in_tile]
        return out

    def at(self, *index: np.ndarray) -> np.ndarray:
        """Values at cells given as one integer array per axis (any shape, broadcast)."""
        idx = np.broadcast_arrays(*[np.asarray(i, np.int64) for i in index])
        out = np.full(idx[0].shape, self.fill, self.dtype)
        if not self.tiles or out.size == 0:
            return out
        keys = np.stack([np.floor_divide(i, self.tile) for i in idx], axis=-1).reshape(-1, self.ndim)
        local = np.stack([np.mod(i, self.tile) for i in idx], axis=-1).reshape(-1, self.ndim)
        flat = out.reshape(-1)
        uniq, inverse = np.unique(keys, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        for j, key in enumerate(map(tuple, uniq.tolist())):
            tile = self.tiles.get(key)
            if tile is None:
                continue
            sel = inverse == j
            flat[sel] = tile[tuple(local[sel].T)]
        return out

    def extent(self) -> tuple[tuple[int, ...], tuple[int, ...]] | None:
        """(lo, hi) cell indices [lo, hi) of the written tiles' union, or None when empty."""
        if not self.tiles:
            return None
        keys = np.array(list(self.tiles), np.int64)
        return tuple((keys.min(0) * self.tile).tolist()), tuple(((keys.max(0) + 1) * self.tile).tolist())
