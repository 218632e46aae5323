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
