"""Redundant-node removal (Sec. III-A): collinear nodes, then line-of-sight transitions."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.astar import cells_to_path, grid_path
from planner.problem import Path, Problem
from planner.prune import prune, remove_collinear_cells, remove_collinear_points, remove_transitions
from tests.conftest import grids


def test_collinear_cells_integer_cross_product():
    cells = np.array([[1, 1], [1, 2], [1, 3], [2, 4], [3, 5], [4, 5], [5, 5]])  # vertical run first
    assert remove_collinear_cells(cells).tolist() == [[1, 1], [1, 3], [3, 5], [5, 5]]
    back = np.array([[1, 1], [2, 1], [1, 1]])  # a reversal is not collinear-redundant
    assert remove_collinear_cells(back).tolist() == back.tolist()


def test_collinear_points_and_duplicates():
    p = np.array([[0, 0], [1, 1e-12], [2, 0], [2, 0], [2, 3]], dtype=float)
    assert remove_collinear_points(p).tolist() == [[0, 0], [2, 0], [2, 3]]


@settings(max_examples=60, deadline=None)
@given(grid=grids(max_side=14), c=st.sampled_from([0.0, 0.25]), seed=st.integers(0, 10**6))
def test_prune_keeps_validity_and_never_lengthens(grid, c, seed):
    free = grid.free_cells()
    if len(free) < 2:
        return
    rng = np.random.default_rng(seed)
    s, t = free[rng.choice(len(free), 2, replace=False)]
    problem = Problem.from_cells(grid, tuple(s), tuple(t), c)
    try:
        raw = cells_to_path(problem, grid_path(problem))
    except Exception:
        return
    pruned = prune(raw, problem.collision)
    assert problem.collision.path_valid(pruned)
    assert np.array_equal(pruned[0], raw[0]) and np.array_equal(pruned[-1], raw[-1])
    assert len(pruned) <= len(raw)
    assert Path(pruned).length_m <= Path(raw).length_m + 1e-9
    # every kept node is one of the raw nodes
    assert all(any(np.array_equal(q, r) for r in raw) for q in pruned)


def test_transition_kept_only_where_the_shortcut_collides():
    b = np.zeros((5, 5), dtype=bool)
    b[2, 1:4] = True  # a wall across the middle, open at both ends
    from worlds.grid import Grid

    problem = Problem.from_cells(Grid(b), (3, 1), (3, 5), 0.0)
    raw = cells_to_path(problem, remove_collinear_cells(grid_path(problem)))
    out = remove_transitions(raw, problem.collision)
    col = problem.collision
    for k in range(1, len(out) - 1):  # dropping any kept node would collide (SIT.1)
        assert not col.segment_valid(out[k - 1], out[k + 1])
