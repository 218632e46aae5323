"""The quick certificates in front of the exact kernel never contradict it."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path as FsPath

import numpy as np
import pytest

from planner.geometry.clearcells import (
    clear_cells,
    deep_cells,
    point_deep,
    segment_clear,
    segment_deep,
    segment_valid_quick,
    summed_area,
)
from planner.geometry.collision import Collision
from worlds.catalog import load_world
from worlds.grid import Grid

NAV2 = FsPath(__file__).resolve().parents[2] / "data" / "rosmaps" / "nav2_warehouse" / "warehouse.yaml"


@lru_cache(maxsize=1)
def _crop() -> Grid:
    """A 240 x 240 cell corner of Nav2's warehouse map (0.03 m cells, shelves and walls)."""
    grid = load_world(NAV2, None).grid
    return Grid(grid.blocked[300:540, 300:540].copy(), cell_size_m=grid.cell_size_m)


@pytest.mark.parametrize("clearance", [0.0, 0.02, 0.05, 0.25])
def test_certificates_agree_with_the_kernel(clearance):
    grid = _crop()
    col = Collision(grid, clearance)
    blocked, s, c, tol = col.arrays
    clear, deep = clear_cells(blocked, s, c, tol), deep_cells(blocked, s, c)
    sat, none = summed_area(blocked), np.zeros((0, 0), dtype=np.int64)  # with and without the table
    rng = np.random.default_rng(3)
    w, h = grid.size_m
    a = rng.uniform(-0.1, 1.1, (1500, 2)) * (w, h)
    # short and long segments, some from exact grown-cell corners (touching cases)
    b = a + rng.normal(0.0, 1.0, (1500, 2)) * rng.choice([0.05, 0.5, 3.0], (1500, 1))
    q = rng.integers(0, grid.width, 300)
    r = rng.integers(0, grid.height, 300)
    a[:300] = np.stack([(q + 0.5) * s + (0.5 * s + c), (r + 0.5) * s + (0.5 * s + c)], axis=1)
    valid = col.segments_valid(a, b)
    point_ok = col.points_valid(a)
    n_clear = n_deep = n_point = 0
    for k in range(len(a)):
        args = (a[k, 0], a[k, 1], b[k, 0], b[k, 1])
        if segment_clear(clear, s, c, tol, *args):
            assert valid[k], k
            n_clear += 1
        if segment_deep(deep, s, *args):
            assert not valid[k], k
            n_deep += 1
        if point_deep(deep, s, a[k, 0], a[k, 1]):
            assert not point_ok[k], k
            n_point += 1
        assert segment_valid_quick(blocked, sat, clear, deep, s, c, tol, *args) == valid[k]
        assert segment_valid_quick(blocked, none, clear, deep, s, c, tol, *args) == valid[k]
    if clearance > 0:
        assert n_clear > 50  # the certificate does fire
    if clearance >= s:
        assert n_deep > 50 and n_point > 20
    else:
        assert n_deep == 0 and not deep.any()


def test_no_cell_is_clear_at_zero_clearance_or_on_a_full_grid():
    blocked = np.ones((5, 5), dtype=bool)
    assert not clear_cells(blocked, 1.0, 0.3, 1e-9).any()
    assert not clear_cells(np.zeros((5, 5), dtype=bool), 1.0, 0.0, 1e-9).any()
    assert clear_cells(np.zeros((5, 5), dtype=bool), 1.0, 0.3, 1e-9).all()
    assert deep_cells(blocked, 1.0, 2.0).all()
