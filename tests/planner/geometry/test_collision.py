"""The exact kernel: hand-checked cases and agreement with the plain-numpy statement of the rule."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.geometry.collision import Collision, segments_valid_reference
from tests.conftest import grids
from worlds.grid import Grid


def one_block() -> Grid:
    b = np.zeros((5, 5), dtype=bool)
    b[2, 2] = True  # cell (3, 3): [2, 3] x [2, 3]
    return Grid(b)


@pytest.mark.parametrize(
    ("c", "a", "b", "valid"),
    [
        (0.0, (0.5, 2.5), (4.5, 2.5), False),  # straight through the blocked cell
        (0.0, (0.5, 2.0), (4.5, 2.0), True),  # along its bottom edge: touching
        (0.0, (1.0, 4.0), (4.0, 1.0), False),  # the anti-diagonal crosses its interior
        (0.0, (1.5, 4.5), (4.5, 1.5), True),  # x + y = 6 touches only the corner (3, 3)
        (0.25, (0.5, 1.75), (4.5, 1.75), True),  # exactly c below the bottom edge
        (0.25, (0.5, 1.76), (4.5, 1.76), False),  # 0.01 m too close
        (0.25, (0.5, 1.75 + 5e-10), (4.5, 1.75 + 5e-10), True),  # within the 1e-9 m tolerance
        (0.25, (0.2, 0.5), (0.2, 4.5), False),  # closer than c to the map border
        (0.25, (0.25, 0.5), (0.25, 1.5), True),  # exactly c from the border
        (0.0, (2.5, 2.5), (2.5, 2.5), False),  # a point inside the blocked cell
        (0.0, (3.0, 2.5), (3.0, 2.5), True),  # a point on its edge
        (0.5, (0.5, 0.5), (4.5, 0.5), True),  # grown square starts at y = 1.5; border exactly c away
    ],
)
def test_hand_cases(c, a, b, valid):
    grid = one_block()
    assert Collision(grid, c).segment_valid(a, b) is valid
    assert bool(segments_valid_reference(grid, c, np.array([a]), np.array([b]))[0]) is valid


@settings(max_examples=60, deadline=None)
@given(grid=grids(), c=st.sampled_from([0.0, 0.1, 0.25, 0.5, 0.7]), seed=st.integers(0, 2**32 - 1))
def test_kernel_matches_reference(grid: Grid, c: float, seed: int):
    rng = np.random.default_rng(seed)
    w, h = grid.size_m
    m = 300
    a = rng.uniform(0, 1, (m, 2)) * [w, h]
    b = rng.uniform(0, 1, (m, 2)) * [w, h]
    # snap some endpoints to the half-cell lattice, where touching cases live
    a[: m // 3] = np.round(a[: m // 3] * 2) / 2
    b[: m // 3] = np.round(b[: m // 3] * 2) / 2
    b[m // 3 : m // 2, 0] = a[m // 3 : m // 2, 0]  # vertical segments
    b[m // 2 : 2 * m // 3, 1] = a[m // 2 : 2 * m // 3, 1]  # horizontal segments
    fast = Collision(grid, c).segments_valid(a, b)
    ref = segments_valid_reference(grid, c, a, b)
    assert np.array_equal(fast, ref)


def test_segment_direction_does_not_matter():
    grid = one_block()
    rng = np.random.default_rng(1)
    a, b = rng.uniform(0, 5, (500, 2)), rng.uniform(0, 5, (500, 2))
    col = Collision(grid, 0.25)
    assert np.array_equal(col.segments_valid(a, b), col.segments_valid(b, a))


def test_non_finite_and_bad_clearance():
    col = Collision(one_block(), 0.0)
    assert not col.segment_valid((np.nan, 1.0), (1.0, 1.0))
    with pytest.raises(ValueError, match="clearance"):
        Collision(one_block(), -0.1)
    with pytest.raises(ValueError, match="clearance"):
        Collision(one_block(), float("nan"))


def test_polylines_and_paths():
    col = Collision(one_block(), 0.0)
    good = np.array([[0.5, 0.5], [0.5, 4.5], [4.5, 4.5]])
    bad = np.array([[0.5, 0.5], [4.5, 4.5], [4.5, 0.5]])
    assert col.path_valid(good) and not col.path_valid(bad)
    assert col.first_invalid_segment(bad) == 0 and col.first_invalid_segment(good) is None
    assert list(col.polylines_valid(np.stack([good, bad]))) == [True, False]


def test_seams_between_blocked_cells_are_walls():
    """At clearance 0 the shared edge of two blocked cells lies inside the obstacle."""
    b = np.zeros((5, 4), dtype=bool)
    b[1, :] = True  # row y in [1, 2] fully blocked: a wall across the map
    b[3, 1:3] = True  # cells (2, 4), (3, 4): a two-cell shelf, seam x = 2
    grid = Grid(b)
    col = Collision(grid, 0.0)
    cases = [
        ((2.0, 0.5), (2.0, 2.5), False),  # up the seam x = 2 through the wall
        ((0.0, 0.5), (0.0, 2.5), False),  # along the map border past the wall's end cell
        ((2.0, 3.5), (2.0, 4.0), False),  # into the shelf along its seam
        ((2.0, 3.5), (2.0, 3.5), False),  # a point on the seam
        ((1.0, 3.0), (3.0, 3.0), True),  # along the shelf's outer bottom edge: touching
        ((0.5, 0.5), (3.5, 1.0), True),  # touching the wall's bottom face
        ((0.0, 0.2), (0.0, 0.9), True),  # along the border next to a free cell
        ((2.0, 2.0), (2.0, 2.0), True),  # a point on the wall's top face
    ]
    for a, bb, valid in cases:
        assert col.segment_valid(a, bb) is valid, (a, bb)
        assert bool(segments_valid_reference(grid, 0.0, np.array([a]), np.array([bb]))[0]) is valid
    # a 2 x 2 block: its centre vertex is inside the obstacle
    blk = np.zeros((4, 4), dtype=bool)
    blk[1:3, 1:3] = True
    assert not Collision(Grid(blk), 0.0).segment_valid((2.0, 2.0), (2.0, 2.0))
    assert Collision(Grid(blk), 0.0).segment_valid((1.0, 1.0), (1.0, 1.0))  # an outer corner


@settings(max_examples=60, deadline=None)
@given(grid=grids(max_side=10), seed=st.integers(0, 10**6))
def test_nearly_axis_parallel_segments_at_clearance_0_equal_the_reference(grid, seed):
    """Segments within a few tolerances of a grid line, where the seams between blocked cells
    decide (what corner snapping produces): the kernel equals its numpy restatement."""
    rng = np.random.default_rng(seed)
    col = Collision(grid, 0.0)
    a, b = [], []
    for _ in range(60):
        off = float(rng.choice([0.0, 5e-10, -9e-10, 1.5e-9, 2e-9, -2e-9, 2.5e-9, 4e-9]))
        if rng.random() < 0.5:  # near a vertical grid line x = k
            k = float(rng.integers(0, grid.width + 1))
            y0, y1 = rng.uniform(0, grid.height, 2)
            a.append((k, y0))
            b.append((k + off, y1))
        else:  # near a horizontal one
            k = float(rng.integers(0, grid.height + 1))
            x0, x1 = rng.uniform(0, grid.width, 2)
            a.append((x0, k))
            b.append((x1, k + off))
    a, b = np.array(a), np.array(b)
    np.testing.assert_array_equal(col.segments_valid(a, b), segments_valid_reference(grid, 0.0, a, b))


def test_the_seam_case_apso_found():
    """map1, c = 0: along the seam x = 13 through the wall of rows 7-8, 9e-10 m off the line."""
    from worlds.catalog import load_world

    grid = load_world("map1").grid
    col = Collision(grid, 0.0)
    a, b = (13.0, 4.793336439938463), (13.000000000937066, 16.00000000115842)
    assert not segments_valid_reference(grid, 0.0, np.array([a]), np.array([b]))[0]
    assert not col.segment_valid(a, b)
    assert col.segment_valid((13.0, 4.8), (13.0, 5.9))  # below the wall it is free


@pytest.mark.parametrize("c", [0.0, 0.25, 0.5, 1.0, 1.3, 2.5])
def test_kernel_with_a_summed_area_table_answers_as_the_kernel(c: float):
    """`segment_valid_sat` skips free columns and row runs but gives the kernel's answer: random
    segments (long, short, axis-parallel, out of the map) and segments that touch grown cells
    exactly (cell corners and centres at clearances on the touching boundaries)."""
    from planner.geometry.collision import segment_valid_compiled, segment_valid_sat
    from planner.geometry.grown import summed_area

    rng = np.random.default_rng(11)
    b = rng.random((37, 53)) < 0.04
    b[5:30, 20] = True  # a long wall: many rows per column run
    col = Collision(Grid(b), c)
    blocked, s, cc, tol = col.arrays
    sat = summed_area(blocked)
    ends = rng.uniform(-1.0, 54.0, (1500, 4))
    ends[:300] = np.round(ends[:300] * 2) / 2  # on cell corners and centres
    ends[300:400, 2] = ends[300:400, 0]  # vertical
    ends[400:500, 3] = ends[400:500, 1]  # horizontal
    ends[500:600, 2:] = ends[500:600, :2] + rng.uniform(-1.5, 1.5, (100, 2))  # short
    answers = set()
    for x0, y0, x1, y1 in ends:
        want = segment_valid_compiled(blocked, s, cc, tol, x0, y0, x1, y1)
        assert segment_valid_sat(blocked, sat, s, cc, tol, x0, y0, x1, y1) == want
        answers.add(bool(want))
    assert answers == {True, False}
