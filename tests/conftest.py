"""Shared test helpers: hypothesis strategies for random grids."""

from __future__ import annotations

import numpy as np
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
