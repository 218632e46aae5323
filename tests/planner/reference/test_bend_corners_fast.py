"""The compiled corner set's shortcuts change no corner: the point test by the summed-area table
and the probes over only the boxes near a corner give the exact kernel's answers (Nav2's
warehouse and depot, crops, against the plain-numpy statement of the rule)."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path as FsPath

import numpy as np
import pytest

from planner.errors import PlanningError
from planner.geometry.clearcells import sat_table
from planner.geometry.collision import Collision
from planner.problem import Problem
from planner.reference.visibility import bend_corners, bend_corners_reference, point_valid_sat
from worlds.catalog import load_world
from worlds.grid import Grid

MAPS = FsPath(__file__).resolve().parents[2] / "data" / "rosmaps"


CROPS = {  # map: (yaml, first row, first column) of a 200 x 200 cell piece with many edges
    "warehouse": (MAPS / "nav2_warehouse" / "warehouse.yaml", 900, 800),
    "depot": (MAPS / "nav2_depot" / "depot.yaml", 0, 300),
}


@lru_cache(maxsize=2)
def _crop(name: str) -> Grid:
    """A 200 x 200 cell piece of a Nav2 map (shelves, walls, sensor speckle)."""
    path, r, q = CROPS[name]
    grid = load_world(path, None).grid
    return Grid(grid.blocked[r : r + 200, q : q + 200].copy(), cell_size_m=grid.cell_size_m)


def _problem(grid: Grid, clearance: float) -> Problem:
    """A problem on the grid at the clearance, between two far-apart cells that admit it."""
    centres = (np.argwhere(np.ones(grid.blocked.shape, dtype=bool))[:, ::-1] + 0.5) * grid.cell_size_m
    free = np.argwhere(Collision(grid, clearance).points_valid(centres).reshape(grid.blocked.shape))
    cells = [(int(q) + 1, int(r) + 1) for r, q in free]
    for a, b in zip(cells, reversed(cells), strict=True):
        try:
            return Problem.from_cells(grid, a, b, clearance)
        except PlanningError:  # a cell on the border band: try the next pair
            continue
    raise AssertionError("no free pair")


@pytest.mark.parametrize("name", ["warehouse", "depot"])
@pytest.mark.parametrize("cells", [0.5, 1.0, 1.5, 10 / 3, 8.3333])
def test_compiled_corners_equal_the_reference_on_real_maps(name, cells):
    grid = _crop(name)
    p = _problem(grid, cells * grid.cell_size_m)
    fast = bend_corners(p)
    assert len(fast) > 20  # shelves and walls: corners to compare
    assert np.array_equal(fast, bend_corners_reference(p))


@pytest.mark.parametrize("clearance", [0.05, 0.25])
def test_point_test_by_the_table_is_the_kernel(clearance):
    grid = _crop("warehouse")
    col = Collision(grid, clearance)
    blocked, s, c, tol = col.arrays
    sat = sat_table(col)
    rng = np.random.default_rng(3)
    h, w = blocked.shape
    # lattice corners {k s - c, k s + c} (where corners lie), exact touches, and random points
    ks = rng.integers(-2, max(h, w) + 2, (3000, 2)) * s
    sign = rng.choice([-1.0, 1.0], (3000, 2))
    pts = np.vstack([ks + sign * c, ks + sign * (c + rng.choice([-1, 1], (3000, 1)) * 0.5 * tol),
                     rng.uniform(-0.1, 1.0, (3000, 2)) * (w * s, h * s)])
    want = col.points_valid(pts)
    got = np.array([point_valid_sat(blocked, sat, s, c, tol, x, y) for x, y in pts])
    assert want.sum() > 200 and (~want).sum() > 200  # both answers occur
    assert np.array_equal(got, want)
