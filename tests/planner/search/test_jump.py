"""Jump point search: the same optimal length as A* over the same move table, every step a move of it."""

from __future__ import annotations

import numpy as np
import pytest

from planner.geometry.grown import summed_area
from planner.problem import Problem
from planner.search import jump
from planner.search.astar import (
    JUMP_MIN_CELLS,
    MOVE_COST,
    MOVES,
    AStar,
    _search,
    astar_cells,
    grid_path,
    jump_grid_path,
    move_mask,
    move_table,
)
from planner.search.coarse import MIN_FACTOR
from planner.search.polish import polish
from planner.search.thetastar import coarse_path, fine_path
from worlds.catalog import list_worlds
from worlds.generate import far_apart_cells, random_warehouse


def kinds(cells: np.ndarray) -> tuple[int, int]:
    """(straight, diagonal) steps of a chain of cells; asserts each step is one of the 8 moves."""
    d = np.abs(np.diff(np.asarray(cells), axis=0))
    assert d.max(initial=0) <= 1 and (d.sum(axis=1) > 0).all()
    return int((d.sum(axis=1) == 1).sum()), int((d.sum(axis=1) == 2).sum())


def steps_allowed(ok: np.ndarray, nodes: np.ndarray, w: int) -> bool:
    r, c = nodes[:-1] // w, nodes[:-1] % w
    dc, dr = np.diff(nodes % w), np.diff(nodes // w)
    d = [int(np.flatnonzero((MOVES[:, 0] == a) & (MOVES[:, 1] == b))[0]) for a, b in zip(dc, dr, strict=True)]
    return bool(ok[r, c, d].all())


def test_directions_match_astar():
    assert np.array_equal(np.stack([jump._DC, jump._DR], axis=1), MOVES)


def test_pack_moves_round_trips():
    ok = np.random.default_rng(3).random((7, 9, 8)) < 0.5
    m = jump.pack_moves(ok)
    assert np.array_equal(np.unpackbits(m[..., None], axis=2, bitorder="little").astype(bool), ok)


@pytest.mark.parametrize("seed", range(40))
def test_optimal_on_arbitrary_move_tables(seed: int):
    """Any table, not only one a clearance makes: random moves (none off the grid), random
    start and goal; the length equals plain A*'s on the same table, or both find nothing."""
    rng = np.random.default_rng(seed)
    h, w = int(rng.integers(1, 30)), int(rng.integers(1, 30))
    ok = rng.random((h, w, 8)) < rng.uniform(0.55, 0.97)
    rows, cols = np.indices((h, w))
    for d, (dc, dr) in enumerate(MOVES):
        ok[:, :, d] &= (rows + dr >= 0) & (rows + dr < h) & (cols + dc >= 0) & (cols + dc < w)
    for _ in range(10):
        start, goal = (int(v) for v in rng.integers(h * w, size=2))
        ref = _search(ok, MOVES, MOVE_COST, start, goal)
        got = jump.jump_path(jump.pack_moves(ok), start, goal)
        assert len(got) == 0 if len(ref) == 0 else got[0] == start and got[-1] == goal
        if len(ref):
            cells = np.stack([got % w, got // w], axis=1)
            ref_cells = np.stack([ref % w, ref // w], axis=1)
            assert kinds(cells) == kinds(ref_cells)  # same length, exactly
            assert steps_allowed(ok, got, w)


@pytest.mark.parametrize("clearance", [0.4, 0.9, 1.9])
def test_generated_hall_same_length_as_astar(clearance: float):
    """A generated 300 x 300 warehouse hall at clearances below and above half a cell (the
    grown box's half-width is 1/2 + c/s cells; at 0.9 and 1.9 its fraction is below one half,
    which lets a diagonal pass a side cell whose centre is not valid): every pair's length
    equals A*'s."""
    grid = random_warehouse(300, 300, np.random.default_rng(11))
    for k in range(2):
        s, g = far_apart_cells(grid, np.random.default_rng(k), clearance)
        problem = Problem.from_cells(grid, s, g, clearance)
        old = grid_path(problem)
        new = jump_grid_path(problem)
        assert tuple(new[0]) == tuple(old[0]) and tuple(new[-1]) == tuple(old[-1])
        assert kinds(new) == kinds(old)
        w = grid.width
        assert steps_allowed(move_table(problem), (new[:, 1] - 1) * w + new[:, 0] - 1, w)
        pts = AStar().plan(problem, np.random.default_rng(0)).waypoints  # below the threshold: A*'s own
        assert problem.collision.path_valid(pts)


def test_move_mask_is_the_packed_table():
    grid = random_warehouse(60, 50, np.random.default_rng(5))
    for c in (0.3, 0.7, 1.6):
        problem = Problem.from_cells(grid, *far_apart_cells(grid, np.random.default_rng(0), c), c)
        assert np.array_equal(move_mask(problem), jump.pack_moves(move_table(problem)))


def test_paper_maps_keep_astars_own_paths():
    worlds = list_worlds()
    assert len(worlds) >= 6
    for world in worlds:
        grid = world.grid
        if grid.width * grid.height > JUMP_MIN_CELLS:
            continue
        problem = Problem.from_cells(grid, world.start_cell, world.goal_cell, 0.25)
        assert np.array_equal(astar_cells(problem), grid_path(problem))


def test_start_is_goal_and_unreachable():
    assert list(jump.jump_path(np.zeros((3, 3), np.uint8), 4, 4)) == [4]
    assert len(jump.jump_path(np.zeros((3, 3), np.uint8), 0, 8)) == 0
    full = np.full((1, 5), 0b00010001, np.uint8)  # east and west moves along one row
    full[0, 0], full[0, 4] = 0b00000001, 0b00010000
    assert list(jump.jump_path(full, 0, 4)) == [0, 1, 2, 3, 4]


@pytest.mark.parametrize("seed", range(2))
def test_coarse_theta_on_a_hall_is_valid_and_no_longer_than_fine(seed: int):
    """Theta*'s large-map branch on a generated 300 x 300 warehouse, each cell split in 2 x 2
    (600 x 600 cells of 0.05 m), at c = 0.25 m (k = 2): a valid path between the exact start
    and goal, its length within 1 % of the fine search's (on the Nav2 and aws maps it is
    shorter; see docs/results/gridsearch.json)."""
    grid = random_warehouse(300, 300, np.random.default_rng(20 + seed), cell_size_m=0.05)
    grid = type(grid)(np.kron(grid.blocked, np.ones((2, 2), dtype=bool)), cell_size_m=0.05)
    s, g = far_apart_cells(grid, np.random.default_rng(seed), 0.25)
    problem = Problem.from_cells(grid, s, g, 0.25)
    k = int(0.25 / (2 * 0.05) + 1e-9)  # `coarsening`'s factor, which the grid's size would refuse
    assert k >= MIN_FACTOR
    pts = coarse_path(problem, k)
    assert pts is not None and problem.collision.path_valid(pts)
    assert tuple(pts[0]) == problem.start and tuple(pts[-1]) == problem.goal
    fine = fine_path(problem)
    length = float(np.hypot(*np.diff(pts, axis=0).T).sum())
    assert length <= 1.01 * float(np.hypot(*np.diff(fine, axis=0).T).sum())


def test_polish_only_shortens_and_stays_valid():
    grid = random_warehouse(120, 90, np.random.default_rng(4), cell_size_m=0.05)
    for k in range(3):
        problem = Problem.from_cells(grid, *far_apart_cells(grid, np.random.default_rng(k), 0.1), 0.1)
        cells = grid_path(problem)
        pts = (cells - 0.5) * grid.cell_size_m
        arrays = problem.collision.arrays
        out = polish(pts, arrays, summed_area(arrays[0], np.int64), 2)
        assert problem.collision.path_valid(out)
        assert np.array_equal(out[0], pts[0]) and np.array_equal(out[-1], pts[-1])
        assert np.hypot(*np.diff(out, axis=0).T).sum() <= np.hypot(*np.diff(pts, axis=0).T).sum() + 1e-9
        assert len(out) < len(pts)
