"""Shared test helpers: hypothesis strategies for random grids."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import strategies as st

from worlds.grid import Grid


@st.composite
def grids(draw, min_side: int = 3, max_side: int = 12, max_density: float = 0.45) -> Grid:
    """A random occupancy grid of 1 m cells."""
    w = draw(st.integers(min_side, max_side))
    h = draw(st.integers(min_side, max_side))
    density = draw(st.floats(0.0, max_density))
    seed = draw(st.integers(0, 2**32 - 1))
    blocked = np.random.default_rng(seed).random((h, w)) < density
    return Grid(blocked)


def block_maze(seed: int) -> Grid:
    """A 20 x 20 map of 28 random 2 x 2 blocks (no diagonal pinches), corners kept free."""
    rng = np.random.default_rng(seed)
    b = np.zeros((20, 20), bool)
    for _ in range(28):
        x, y = rng.integers(0, 19, 2)
        b[y : y + 2, x : x + 2] = True
    b[:2, :2] = False
    b[-2:, -2:] = False
    return Grid(b)


def pytest_collection_modifyitems(config, items) -> None:
    """Keep each test file on one pytest-xdist worker, and every Ray test on the same one.

    `scripts/test.sh` runs the suite with `-n auto --dist loadgroup`: a file's module-scoped
    fixtures (worlds, clusters) are then built once, and no two Ray clusters start at once.
    Without xdist the marks do nothing.
    """
    for item in items:
        path = item.nodeid.split("::", 1)[0]
        group = "ray" if path.startswith("tests/sim/batch/ray/") else path
        item.add_marker(pytest.mark.xdist_group(group))
