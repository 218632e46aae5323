"""OMPL baselines: exact-kernel validity, seeded reproducibility, budgets that scale, silence."""

from __future__ import annotations

import numpy as np
import pytest

from planner.base import solve
from planner.errors import PlannerTimedOut
from planner.geometry.collision import segments_valid_reference
from planner.problem import Problem
from planner.search.sampling import PRM, RRT, BiRRT, Budget, SamplingParams, mean_free_run_m
from worlds.generate import WarehouseParams, far_apart_cells, random_warehouse
from worlds.grid import Grid


def _grid() -> Grid:
    # Two staggered walls: every path has to weave.
    b = np.zeros((12, 12), bool)
    b[4, :9] = True
    b[8, 3:] = True
    return Grid(b)


PROBLEM = Problem.from_cells(_grid(), (1, 1), (12, 12), 0.25)
PLANNERS = [RRT, BiRRT, PRM]


@pytest.mark.parametrize("cls", PLANNERS)
def test_paths_are_valid_for_the_exact_kernel(cls):
    for seed in range(3):
        path = solve(cls(), PROBLEM, np.random.default_rng(seed)).path
        w = path.waypoints
        assert segments_valid_reference(PROBLEM.grid, PROBLEM.clearance_m, w[:-1], w[1:]).all()


@pytest.mark.parametrize("cls", PLANNERS)
def test_same_seed_same_path_other_seed_other_path(cls):
    a = cls().plan(PROBLEM, np.random.default_rng(5))
    b = cls().plan(PROBLEM, np.random.default_rng(6))
    a2 = cls().plan(PROBLEM, np.random.default_rng(5))
    assert a == a2
    assert a != b


@pytest.mark.parametrize("cls", PLANNERS)
def test_simplifier_shortens_and_stays_valid(cls):
    raw = cls().plan(PROBLEM, np.random.default_rng(1))
    simple = cls(SamplingParams(simplify=True)).plan(PROBLEM, np.random.default_rng(1))
    assert PROBLEM.collision.path_valid(simple.waypoints)
    assert simple.length_m <= raw.length_m + 1e-9
    assert simple.nodes <= raw.nodes


@pytest.mark.parametrize("cls", PLANNERS)
def test_budget_exhausted_raises_timed_out(cls):
    b = np.zeros((8, 8), bool)
    b[4, :] = True  # the goal is unreachable
    p = Problem.from_cells(Grid(b), (1, 1), (8, 8), 0.0)
    params = SamplingParams(max_iterations=300, milestones=50, max_milestones=100, time_limit_s=5.0)
    with pytest.raises(PlannerTimedOut):
        cls(params).plan(p, np.random.default_rng(0))


def test_ompl_prints_nothing(capfd):
    for cls in PLANNERS:
        cls().plan(PROBLEM, np.random.default_rng(0))
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_bad_budget_is_rejected():
    with pytest.raises(ValueError, match="time_limit_s"):
        SamplingParams(time_limit_s=-1.0)
    for bad in (0.0, -0.5, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="free_run_fraction"):
            SamplingParams(free_run_fraction=bad)
    with pytest.raises(ValueError, match="min_range_cells"):
        SamplingParams(min_range_cells=float("nan"))


@pytest.mark.parametrize("cls", PLANNERS)
@pytest.mark.parametrize("cell", [(1, 1), (6, 7)])
def test_start_equals_goal_is_the_two_node_path(cls, cell):
    p = Problem.from_cells(_grid(), cell, cell, 0.25)
    path = solve(cls(), p, np.random.default_rng(0)).path
    assert path.waypoints.tolist() == [list(p.start), list(p.goal)]


def test_range_and_budgets_grow_with_the_map():
    small = Budget.of(SamplingParams(), PROBLEM)
    assert small.range_m == pytest.approx(0.07 * np.hypot(12, 12))  # 1.19 cells on 12 x 12
    assert (small.iterations, small.milestones, small.max_milestones) == (50_000, 150, 1500)
    g = random_warehouse(400, 400, np.random.default_rng(0))
    cells = far_apart_cells(g, np.random.default_rng(0))
    problem = Problem.from_cells(g, *cells, 0.25)
    big = Budget.of(SamplingParams(), problem)
    free = 400 * 400 - g.blocked_cells
    # 0.07 of the diagonal (39.6 cells) capped at half the mean free run (3.8 cells here)
    assert big.range_m == pytest.approx(0.5 * mean_free_run_m(g)) and 3 < big.range_m < 5
    uncapped = Budget.of(SamplingParams(free_run_fraction=None), problem)
    assert uncapped.range_m == pytest.approx(0.07 * np.hypot(400, 400))
    floored = Budget.of(SamplingParams(min_range_cells=10.0), problem)
    assert floored.range_m == pytest.approx(10.0)
    assert big.iterations == round(50 * free) and big.milestones == round(0.01 * free)
    assert big.max_milestones == free
    fixed = Budget.of(SamplingParams(range_cells=2.0), PROBLEM)
    assert fixed.range_m == 2.0


def test_the_paper_maps_keep_their_step():
    """Table 6 stays bit for bit: on the six paper maps half the mean free run (>= 1.23 cells)
    is floored at 2 cells, above 0.07 of the diagonal (1.98 cells), so the step is unchanged."""
    from worlds.catalog import list_worlds

    for world in list_worlds():
        p = Problem.from_cells(world.grid, world.start_cell, world.goal_cell, 0.25)
        assert Budget.of(SamplingParams(), p).range_m == 0.07 * np.hypot(20, 20)


def test_paper_range_stays_near_two_cells():
    assert 0.07 * np.hypot(20, 20) == pytest.approx(2.0, abs=0.03)


@pytest.mark.parametrize("cls", PLANNERS)
def test_a_400_by_400_warehouse_is_solved(cls):
    g = random_warehouse(400, 400, np.random.default_rng(7))
    p = Problem.from_cells(g, *far_apart_cells(g, np.random.default_rng(7), 0.25), 0.25)
    assert np.hypot(*np.subtract(p.goal, p.start)) > 250  # far apart: across the floor
    for seed in range(2):
        path = solve(cls(SamplingParams(time_limit_s=5.0)), p, np.random.default_rng(seed)).path
        assert p.collision.path_valid(path.waypoints)  # solve() checked the ends too


@pytest.mark.parametrize("cls", PLANNERS)
def test_warm_up_never_sees_the_users_problem(cls):
    """Issue 17: warm-up solves a tiny internal problem, so the timed call does all its own work."""
    seen: list[Problem] = []

    class Spy(cls):  # a new type: not yet warmed in this process
        def plan(self, problem, rng):
            seen.append(problem)
            return super().plan(problem, rng)

    user = Problem.from_cells(_grid(), (1, 1), (12, 12), 0.25)
    Spy().warm_up(user)
    assert len(seen) == 1
    warm = seen[0]
    assert warm is not user and warm.grid is not user.grid
    assert warm.grid.source == "warm_up" and warm.grid.width * warm.grid.height == 36
    assert (warm.start, warm.goal) != (user.start, user.goal)
    Spy().warm_up(user)  # once per process and planner type
    assert len(seen) == 1
    path = Spy().plan(user, np.random.default_rng(0))  # the user's problem only when asked
    assert seen[-1] is user and user.collision.path_valid(path.waypoints)


def test_mean_free_run():
    b = np.zeros((3, 4), bool)
    b[1, 1] = True  # rows: 4, 1 + 2, 4; columns: 3, 1 + 1, 3, 3
    assert mean_free_run_m(Grid(b, cell_size_m=0.5)) == pytest.approx(0.5 * 22 / 9)


@pytest.mark.parametrize("cls", [RRT, BiRRT])
def test_a_dense_warehouse_is_solved_with_the_free_run_step(cls):
    """Issue 17: on a 400 x 400 warehouse with 5 % one-cell pallets (35 % blocked) the step at
    half the mean free run (3 cells) finds a path within 80,000 iterations (about 0.3 s); the
    step of 0.07 of the diagonal (40 cells) it replaced does not (its moves hit pallets). An
    iteration budget, not a clock, so the test is the same on a loaded machine."""
    g = random_warehouse(400, 400, np.random.default_rng(2), WarehouseParams(clutter=0.05))
    assert g.blocked_cells / g.blocked.size > 0.34
    p = Problem.from_cells(g, *far_apart_cells(g, np.random.default_rng(2), 0.25), 0.25)
    budget = dict(max_iterations=80_000, iterations_per_free_cell=0.0, time_limit_s=120.0)
    path = cls(SamplingParams(**budget)).plan(p, np.random.default_rng(2))
    assert p.collision.path_valid(path.waypoints)
    with pytest.raises(PlannerTimedOut):
        cls(SamplingParams(free_run_fraction=None, **budget)).plan(p, np.random.default_rng(2))
