"""`optimal` on a large fine map calls every kernel with argument types the ahead-of-time list
holds, so it never starts numba's jit (a tuple or a writable copy where the list has a readonly
array used to send the corner search and the guide field to the jit inside the timed call)."""

from __future__ import annotations

import numpy as np

from planner.geometry import aot, jit
from planner.problem import Problem
from planner.registry import make_planner
from planner.search.coarse import coarsening
from worlds.grid import Grid


def _hall() -> Grid:
    """520 x 520 cells of 0.05 m (over the coarsening threshold): rows of shelves, a wall."""
    blocked = np.zeros((520, 520), dtype=bool)
    for r in range(60, 460, 80):
        for q in range(40, 480, 120):
            blocked[r : r + 20, q : q + 90] = True
    blocked[250:270, 0:300] = True
    return Grid(blocked, cell_size_m=0.05)


def test_optimal_on_a_fine_map_needs_only_listed_kernel_types():
    problem = Problem.from_cells(_hall(), (10, 10), (510, 510), 0.25)
    assert coarsening(problem) > 1  # the coarse start routes and the coarse guide field run
    listed = {(e["kernel"], e["args"]) for e in aot.read_manifest()["kernels"]}
    planner = make_planner("optimal")
    with jit.record_calls() as seen:
        path = planner.plan(problem, np.random.default_rng(0))
    assert problem.collision.path_valid(path.waypoints)
    names = {name for name, _ in seen}
    assert {"planner.reference.cornergraph:_search", "planner.geometry.gridfield:cell_field"} <= names
    assert not {k for k in seen if None in k[1]}  # every argument has a type the module can hold
    assert seen <= listed, sorted(seen - listed)
