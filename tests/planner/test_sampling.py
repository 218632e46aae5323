"""OMPL baselines: exact-kernel validity, seeded reproducibility, budgets, silence."""

from __future__ import annotations

import numpy as np
import pytest

from planner.base import solve
from planner.errors import PlannerTimedOut
from planner.geometry import segments_valid_reference
from planner.problem import Problem
from planner.sampling import PRM, RRT, BiRRT, SamplingParams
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
