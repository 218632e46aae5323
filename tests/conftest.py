"""Shared test helpers: hypothesis strategies for random grids; the suite's one kernel warm-up."""

from __future__ import annotations

import os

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


@pytest.hookimpl(tryfirst=True)
def pytest_sessionstart(session) -> None:
    """Load (or, after an install, compile) the planning kernels once, before any test runs.

    The CLI prints one notice line when it compiles a kernel. Tests of one-line errors read
    stderr whole, so the first of them to plan in a fresh clone would see two lines; in one
    process an earlier test had always compiled the kernels first, but pytest-xdist's workers
    take the files in an order of their own. Run here, in the controller before its workers
    start (or in the one process without xdist), the compile is paid once and cached on disk.
    """
    # The ahead-of-time kernels (planner/geometry/aot.py): the suite builds only the "core"
    # module (apso plan / apso run, what the CLI tests start in fresh processes); the other
    # planners' kernels run on numba's jit here, as before. Workers and subprocesses inherit it.
    os.environ.setdefault("APSO_AOT_BUILD", "core")
    if hasattr(session.config, "workerinput"):  # an xdist worker: the controller did it
        return
    from planner.geometry import aot

    aot.allow_build()  # before anything calls a kernel (loading map1 does)
    from planner.base import solve
    from planner.mapf.solvers import warm_up as warm_up_mapf
    from planner.problem import Problem
    from planner.registry import algorithm_names, make_planner
    from sim.world import merge_rectangles
    from worlds.catalog import load_world

    world = load_world("map1")
    problem = Problem.from_cells(world.grid, world.start_cell, world.goal_cell, 0.25)
    try:  # the warm-up builds the core module if missing; tests only load it
        for name in algorithm_names():
            if name not in ("rrt", "birrt", "prm"):  # OMPL: no numba kernels
                solve(make_planner(name), problem, np.random.default_rng(0))
    finally:
        aot.allow_build(False)
    warm_up_mapf()
    merge_rectangles(world.grid.blocked)
