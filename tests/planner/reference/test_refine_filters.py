"""The refinement's shortcuts in front of the exact kernel change no answer: the deep-cell
sampling only rejects segments the kernel rejects, and the lattice merge still returns the
cheapest grown-cell corner whose two segments the kernel accepts (Nav2's warehouse, a crop)."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path as FsPath

import numpy as np
import pytest

from planner.geometry.clearcells import sat_table, tables
from planner.geometry.collision import Collision, segment_valid_compiled
from planner.motion import RobotLimits
from planner.reference.refine import MODE_EQ33, _axis_lattice, _crosses_deep, _lattice_merge, _merge_local
from worlds.catalog import load_world
from worlds.grid import Grid

NAV2 = FsPath(__file__).resolve().parents[2] / "data" / "rosmaps" / "nav2_warehouse" / "warehouse.yaml"


@lru_cache(maxsize=1)
def _crop() -> Grid:
    """A 240 x 240 cell corner of Nav2's warehouse map (0.03 m cells, shelves and walls)."""
    grid = load_world(NAV2, None).grid
    return Grid(grid.blocked[300:540, 300:540].copy(), cell_size_m=grid.cell_size_m)


@pytest.mark.parametrize("clearance", [0.05, 0.25])
def test_deep_sampling_only_rejects_what_the_kernel_rejects(clearance):
    grid = _crop()
    col = Collision(grid, clearance)
    blocked, s, c, tol = col.arrays
    deep = tables(col)[1]
    rng = np.random.default_rng(5)
    w, h = grid.size_m
    a = rng.uniform(0.0, 1.0, (2000, 2)) * (w, h)
    b = a + rng.normal(0.0, 1.0, (2000, 2)) * rng.choice([0.1, 1.0, 4.0], (2000, 1))
    valid = col.segments_valid(a, b)
    fired = 0
    for k in range(len(a)):
        if _crosses_deep(deep, s, a[k, 0], a[k, 1], b[k, 0], b[k, 1]):
            assert not valid[k], k
            fired += 1
    assert fired > 200  # it does settle many of the invalid ones
    assert fired < int((~valid).sum())  # ... but not all: the kernel still decides the rest


def test_lattice_merge_returns_the_cheapest_kernel_valid_corner():
    """Windows a, k, k', b of free points: the merge's answer is a corner of its lattice whose
    segments to a and b are kernel-valid, and no valid lattice corner is cheaper; NaN exactly
    when none is valid."""
    grid = _crop()
    col = Collision(grid, 0.25)
    blocked, s, c, tol = col.arrays
    deep, sat = tables(col)[1], sat_table(col)
    lim = RobotLimits().as_array()
    rng = np.random.default_rng(11)
    w, h = grid.size_m
    free = []
    while len(free) < 120:
        q = rng.uniform(0.3, 0.7, 2) * (w, h) + rng.uniform(-2.0, 2.0, 2)
        if col.points_valid(q[None])[0]:
            free.append(q)
    found = none = 0
    for t in range(30):
        p = np.array(free[4 * t: 4 * t + 4])
        qx, qy = _lattice_merge(p, 4, 1, blocked, sat, deep, s, c, tol, MODE_EQ33, lim)
        lo, hi = p.min(axis=0) - s, p.max(axis=0) + s
        xs, ys = _axis_lattice(lo[0], hi[0], s, c), _axis_lattice(lo[1], hi[1], s, c)
        best = np.inf
        for x in xs:
            for y in ys:
                cost = _merge_local(p, 4, 1, x, y, MODE_EQ33, lim)
                if cost < best and segment_valid_compiled(blocked, s, c, tol, p[0, 0], p[0, 1], x, y) and (
                    segment_valid_compiled(blocked, s, c, tol, x, y, p[3, 0], p[3, 1])
                ):
                    best = cost
        if np.isnan(qx):
            assert best == np.inf, t
            none += 1
            continue
        found += 1
        assert segment_valid_compiled(blocked, s, c, tol, p[0, 0], p[0, 1], qx, qy)
        assert segment_valid_compiled(blocked, s, c, tol, qx, qy, p[3, 0], p[3, 1])
        assert _merge_local(p, 4, 1, qx, qy, MODE_EQ33, lim) == best, t
    assert found >= 3 and none >= 3  # both outcomes are exercised
