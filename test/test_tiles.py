"""Rolling windows and sparse tiles (uv_planning.tiles) against dense arrays."""

import numpy as np
import pytest

from uv_planning.tiles import SparseTiles, block_reduce, shift_window, window_corner


@pytest.mark.parametrize('ndim', [2, 3])
def test_sparse_tiles_equal_a_dense_array(ndim):
    rng = np.random.default_rng(ndim)
    size = (13, 40, 37)[-ndim:]
    dense = np.zeros(size, np.int8)
    tiles = SparseTiles(ndim, 8, np.int8, 0)
    base = (-5, -17, 3)[-ndim:]          # negative indices too
    for _ in range(30):
        shape = tuple(int(rng.integers(1, n)) for n in size)
        lo = tuple(int(rng.integers(0, n - s + 1)) for n, s in zip(size, shape))
        block = rng.integers(0, 5, shape).astype(np.int8) * (rng.random(shape) < 0.3)
        how = 'max' if rng.random() < 0.5 else 'set'
        sl = tuple(slice(a, a + s) for a, s in zip(lo, shape))
        dense[sl] = np.maximum(dense[sl], block) if how == 'max' else block
        tiles.write(tuple(a + b for a, b in zip(lo, base)), block, how)
    assert np.array_equal(tiles.read(base, size), dense)
    idx = [rng.integers(0, n, 500) for n in size]
    assert np.array_equal(tiles.at(*[i + b for i, b in zip(idx, base)]), dense[tuple(idx)])
    # outside everything written: fill, and no tile for it
    assert not tiles.read(tuple(b - 1000 for b in base), (4,) * ndim).any()


def test_sparse_tiles_memory_follows_what_is_written():
    tiles = SparseTiles(2, 64, np.int8, 0)
    block = np.zeros((2000, 2000), np.int8)     # a 2 km square at 1 m, five obstacles
    for r, c in [(10, 10), (500, 1500), (1999, 0), (1000, 1000), (1500, 300)]:
        block[r, c] = 100
    tiles.write((0, 0), block)
    assert len(tiles) == 5
    assert tiles.memory_bytes == 5 * 64 * 64
    tiles.write((1000, 1000), np.zeros((1, 1), np.int8))      # clearing the only cell frees the tile
    assert len(tiles) == 4
    assert tiles.extent() == ((0, 0), (2048, 1536))


def test_shift_window_moves_content_by_whole_cells():
    a = np.arange(20).reshape(4, 5)
    s = shift_window(a, (1, -2), -1)
    for r in range(4):
        for c in range(5):
            r0, c0 = r + 1, c - 2
            assert s[r, c] == (a[r0, c0] if 0 <= r0 < 4 and 0 <= c0 < 5 else -1)
    assert (shift_window(a, (4, 0), 0) == 0).all()


def test_block_reduce_max_and_any():
    fine = np.zeros((5, 7), np.int8)
    fine[4, 6] = 3
    fine[0, 1] = 1
    assert block_reduce(fine, 2).tolist() == [[1, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 3]]
    assert block_reduce(fine > 0, 4, 'any').tolist() == [[True, False], [False, True]]


def test_window_corner_centres_snaps_and_holds():
    assert window_corner((100, 250), (60, 60), 10) == (70, 220)
    # held while the centre stays within one step of the middle, moved by whole steps after
    assert window_corner((105, 259), (60, 60), 10, current=(70, 220)) == (70, 220)
    assert window_corner((111, 250), (60, 60), 10, current=(70, 220)) == (80, 220)
    # clamped to the world; a world smaller than the window starts at its corner
    assert window_corner((5, 5), (60, 60), 10, world_lo=(0, 0), world_hi=(500, 500)) == (0, 0)
    assert window_corner((495, 5), (60, 60), 10, world_lo=(0, 0), world_hi=(500, 500)) == (440, 0)
    assert window_corner((20, 20), (60, 60), 10, world_lo=(0, 0), world_hi=(40, 40)) == (0, 0)
