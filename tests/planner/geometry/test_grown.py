"""The grown-occupancy move table equals one exact-kernel call per move, touching cases included."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from planner.geometry.collision import TOUCH_TOL_M, Collision
from planner.geometry.grown import centres_valid, classify_offsets, decidable, margin_m, moves_table
from planner.problem import Problem
from planner.search.astar import MOVES, move_table, move_table_reference
from worlds.catalog import load_world
from worlds.generate import far_apart_cells
from worlds.grid import Grid

ROSMAPS = Path(__file__).resolve().parents[2] / "data" / "rosmaps"

# Clearances in cells: the exact-touch boundaries (c/s + 1/2 an integer: straight moves touch;
# a half-integer: diagonals touch a grown corner) and values between them.
TOUCH_FACTORS = [0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0]
# Nudges [m] around a boundary: exactly on it, within the tolerance, at the tolerance (where
# only the kernel decides: +-1e-10 m is a true hit or miss, inside the float margin), beyond.
TOL = TOUCH_TOL_M
NUDGES = [0.0, 0.0, TOL, TOL + 1e-10, TOL - 1e-10, -TOL, 0.5 * TOL, 2 * TOL, 1e-12, -1e-12, 1e-6]


def _problem(grid: Grid, c: float) -> Problem | None:
    """A problem on `grid` at clearance c, from some cell whose centre is valid; None if none is."""
    if 2 * c >= min(grid.size_m):
        return None
    s = grid.cell_size_m
    rows, cols = np.indices(grid.blocked.shape)
    centres = np.stack([(cols.ravel() + 0.5) * s, (rows.ravel() + 0.5) * s], axis=1)
    ok = np.flatnonzero(Collision(grid, c).points_valid(centres))
    if len(ok) == 0:
        return None
    p = tuple(centres[ok[0]])
    return Problem(grid, p, p, c)


@st.composite
def rack_grids(draw) -> Grid:
    """Random grids of blocks and single cells, at a random cell size."""
    w = draw(st.integers(4, 26))
    h = draw(st.integers(4, 26))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    b = rng.random((h, w)) < draw(st.floats(0.0, 0.12))
    for _ in range(draw(st.integers(0, 4))):
        x, y = rng.integers(0, w), rng.integers(0, h)
        b[y : y + rng.integers(1, 4), x : x + rng.integers(1, 6)] = True
    s = draw(st.sampled_from([0.02, 0.05, 0.1, 0.25, 1.0]) | st.floats(0.01, 2.0))
    return Grid(b, cell_size_m=s)


@settings(max_examples=250, deadline=None)
@given(
    grid=rack_grids(),
    factor=st.sampled_from(TOUCH_FACTORS) | st.floats(0.5, 3.0),
    nudge=st.sampled_from(NUDGES),
)
def test_move_table_equals_a_kernel_call_per_move(grid: Grid, factor: float, nudge: float):
    c = factor * grid.cell_size_m + nudge
    problem = _problem(grid, max(c, 0.0))
    assume(problem is not None)
    assert np.array_equal(move_table(problem), move_table_reference(problem))


@settings(max_examples=100, deadline=None)
@given(
    grid=rack_grids(),
    factor=st.sampled_from([0.0, *TOUCH_FACTORS]) | st.floats(0.0, 3.0),
    nudge=st.sampled_from(NUDGES),
)
def test_centres_valid_equals_the_kernel(grid: Grid, factor: float, nudge: float):
    c = max(factor * grid.cell_size_m + nudge, 0.0)
    problem = _problem(grid, c)
    assume(problem is not None)
    s = grid.cell_size_m
    rows, cols = np.indices(grid.blocked.shape)
    centres = np.stack([(cols.ravel() + 0.5) * s, (rows.ravel() + 0.5) * s], axis=1)
    expected = problem.collision.points_valid(centres).reshape(grid.blocked.shape)
    assert np.array_equal(centres_valid(problem.collision), expected)


def _two_rooms(s: float) -> Grid:
    b = np.zeros((30, 40), bool)
    b[12:15, 5:30] = True
    b[20, 10] = True
    b[5:7, 33] = True
    return Grid(b, cell_size_m=s)


def test_exact_touch_is_decided_without_the_kernel_and_a_hair_more_by_it():
    s = 0.05
    grid = _two_rooms(s)
    touch = _problem(grid, 1.5 * s)  # c/s + 1/2 = 2: straight moves touch grown cells
    ok, calls = moves_table(touch.collision, MOVES, True)
    assert calls == 0
    assert np.array_equal(ok, move_table_reference(touch))
    # Penetrating by the tolerance (+- 1e-10 m): the margin cannot decide, the kernel does.
    for nudge, fewer in ((-1e-10, False), (1e-10, True)):
        hair = _problem(grid, 1.5 * s + TOUCH_TOL_M + nudge)
        ok_hair, calls = moves_table(hair.collision, MOVES, True)
        assert calls > 0
        assert np.array_equal(ok_hair, move_table_reference(hair))
        assert (ok_hair.sum() < ok.sum()) == fewer


def test_diagonal_rim_offsets_beyond_the_chebyshev_balls():
    # c = 1.1 s: the diagonal's sweep catches the cells two right and one down of its start,
    # which lie outside both endpoints' Chebyshev balls of radius 1.
    cls = classify_offsets((1, 1), 1.0, 1.1, TOUCH_TOL_M, 1e-10)
    assert cls.core == 1 and not cls.ring_ambiguous
    assert sorted(map(tuple, cls.hit.tolist())) == [(-1, 2), (2, -1)]
    assert len(cls.ambiguous) == 0
    b = np.zeros((7, 7), bool)
    b[1, 4] = True  # (col 4, row 1) = two right, one down of cell (col 2, row 2)
    p = _problem(Grid(b), 1.1)
    ok = move_table(p)
    assert not ok[2, 2, 1]  # the diagonal (1, 1) from (col 2, row 2) is invalid
    assert np.array_equal(ok, move_table_reference(p))


def test_margin_sits_between_float_error_and_the_tolerance():
    p = _problem(_two_rooms(0.05), 0.25)
    assert 1e-12 < margin_m(p.collision) < 0.5 * TOUCH_TOL_M


@pytest.mark.parametrize(
    ("rosmap", "clearances"),
    [("turtlebot3_world", [0.05, 0.1, 0.125, 0.2, 0.225, 0.25, 0.3]), ("aws_small_warehouse", [0.25])],
)
def test_ros_maps(rosmap, clearances):
    grid = load_world(ROSMAPS / rosmap / "map.yaml").grid
    for c in clearances:
        p = Problem.from_cells(grid, *far_apart_cells(grid, np.random.default_rng(0), c), c)
        assert np.array_equal(move_table(p), move_table_reference(p))


def test_cells_below_the_margin_fall_back_to_the_kernel():
    b = np.zeros((8, 8), bool)
    b[3, 2:6] = True
    grid = Grid(b, cell_size_m=1e-9)  # the clearance's half-cell exceeds the tolerance by 1e-10 m
    p = _problem(grid, 0.6e-9)
    assert not decidable(p.collision)
    assert np.array_equal(move_table(p), move_table_reference(p))
    assert centres_valid(p.collision).sum() > 0


def test_compiled_chessboard_transform_matches_scipy():
    from scipy import ndimage

    from planner.geometry.grown import _chessboard

    rng = np.random.default_rng(1)
    for _ in range(200):
        h, w = rng.integers(1, 40, 2)
        b = rng.random((h, w)) < rng.uniform(0, 0.3)
        ref = ndimage.distance_transform_cdt(~b, metric="chessboard").astype(np.int32)
        assert np.array_equal(_chessboard(b), ref)


@pytest.mark.parametrize("c_cells", [0.75, 1.1, 2.5])
def test_cells_far_from_obstacles_keep_the_reference_moves(c_cells: float):
    """Open floor with a few pillars: most cells lie beyond every offset a move's classes read
    (`_far_radius`) and take their 8 moves at once; the table still equals one kernel call per
    move."""
    from planner.geometry.grown import _far_radius, padded_distance

    rng = np.random.default_rng(7)
    b = np.zeros((34, 41), dtype=bool)
    b[rng.integers(0, 34, 6), rng.integers(0, 41, 6)] = True
    b[10:13, 20] = True
    col = Collision(Grid(b), c_cells)
    delta = margin_m(col)
    classes = [classify_offsets((int(dc), int(dr)), 1.0, c_cells, col.tol_m, delta) for dc, dr in MOVES]
    hit = np.concatenate([k.hit for k in classes]).reshape(-1, 2)
    amb = np.concatenate([k.ambiguous for k in classes]).reshape(-1, 2)
    far = _far_radius(MOVES, np.array([k.core for k in classes]), hit, amb)
    _, dist = padded_distance(b, 1)
    assert (dist[1:-1, 1:-1] > far).sum() > 50  # the shortcut is taken
    ok, _ = moves_table(col, MOVES, True)
    assert ok.any() and np.array_equal(ok, _reference_table(col))


def _reference_table(col: Collision) -> np.ndarray:
    """One exact-kernel call per move allowed by the no-corner-cutting rules."""
    from planner.search.astar import _allowed_moves

    s = col.grid.cell_size_m
    ok = _allowed_moves(col.grid.blocked)
    rows, cols, dirs = np.nonzero(ok)
    a = np.stack([(cols + 0.5) * s, (rows + 0.5) * s], axis=1)
    ok[rows, cols, dirs] = col.segments_valid(a, a + MOVES[dirs] * s)
    return ok


def test_summed_area_counts_blocked_cells():
    """The compiled table equals two numpy cumsums, for empty, thin and random images."""
    from planner.geometry.grown import summed_area

    rng = np.random.default_rng(3)
    shapes = [(0, 0), (1, 1), (0, 4), (4, 0), (1, 9), (9, 1), (23, 17)]
    for shape in shapes:
        b = rng.random(shape) < 0.3
        for dtype in (np.int32, np.int64):
            ref = np.zeros((shape[0] + 1, shape[1] + 1), dtype=dtype)
            ref[1:, 1:] = b.cumsum(axis=0, dtype=dtype).cumsum(axis=1, dtype=dtype)
            got = summed_area(b, dtype)
            assert got.dtype == dtype and np.array_equal(got, ref)


@pytest.mark.parametrize("shape", [(1, 1), (1, 9), (9, 1), (3, 3), (31, 44)])
@pytest.mark.parametrize("kind", ["empty", "full", "pillars"])
def test_packed_mask_equals_the_reference_on_odd_grids(shape: tuple[int, int], kind: str):
    """`_fill_moves`' sweep settles far cells (all moves) and cells within the core (none) at once
    and reads the rest move by move, some through the kernel. On one-cell, one-row, empty and
    full grids, and at clearances on and beside the touch boundaries (where the kernel is asked),
    the packed image is the reference table packed, with the bool table's kernel calls."""
    from planner.geometry.grown import moves_mask
    from planner.search.jump import pack_moves

    rng = np.random.default_rng(sum(shape))
    b = np.zeros(shape, dtype=bool) if kind != "full" else np.ones(shape, dtype=bool)
    if kind == "pillars":
        b[rng.integers(0, shape[0], 5), rng.integers(0, shape[1], 5)] = True
    asked = 0
    for c_cells in (0.6, 1.0 + TOL + 1e-10, 1.5 + TOL + 1e-10, 1.5 + TOL - 1e-10, 2.5, 4.0):
        col = Collision(Grid(b), c_cells)
        ok, calls = moves_table(col, MOVES, True)
        mask, mask_calls = moves_mask(col, MOVES)
        assert np.array_equal(ok, _reference_table(col))
        assert np.array_equal(mask, pack_moves(ok)) and mask_calls == calls
        asked += calls
    if kind == "pillars" and min(shape) > 3:
        assert asked > 0  # the kernel's pass ran
