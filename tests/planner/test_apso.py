"""APSO: always valid, start to goal, same seed same path; beats A* on Eq. 33 on the paper maps."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.apso import APSO, APSOParams
from planner.astar import AStar
from planner.base import solve
from planner.errors import GoalBlocked, NoPathFound, StartBlocked, StartOutOfBounds
from planner.problem import Problem
from planner.pso import PSOParams
from tests.conftest import grids
from worlds.catalog import list_worlds
from worlds.grid import Grid

FAST = APSOParams(pso=PSOParams(population=12, iterations=25))


@settings(max_examples=40, deadline=None)
@given(
    grid=grids(max_side=12),
    c=st.sampled_from([0.0, 0.25]),
    fitness=st.sampled_from(["time", "length"]),
    seed=st.integers(0, 10**6),
)
def test_valid_endpoints_and_deterministic(grid: Grid, c: float, fitness: str, seed: int):
    free = grid.free_cells()
    if len(free) < 2:
        return
    pick = np.random.default_rng(seed).choice(len(free), 2, replace=False)
    problem = Problem.from_cells(grid, tuple(free[pick[0]]), tuple(free[pick[1]]), c)
    planner = APSO(dataclasses.replace(FAST, fitness=fitness))
    try:
        a = planner.plan(problem, np.random.default_rng(seed))
    except NoPathFound:
        with pytest.raises(NoPathFound):
            AStar().plan(problem, np.random.default_rng(0))
        return
    b = planner.plan(problem, np.random.default_rng(seed))
    w = a.waypoints
    assert problem.collision.path_valid(w)
    assert np.array_equal(w[0], problem.start) and np.array_equal(w[-1], problem.goal)
    assert np.array_equal(w, b.waypoints)
    astar = AStar().plan(problem, np.random.default_rng(0))
    assert a.length_m <= astar.length_m + 1e-9


def test_typed_errors():
    b = np.zeros((6, 6), dtype=bool)
    b[:, 3] = True  # a full wall
    g = Grid(b)
    rng = np.random.default_rng(0)
    with pytest.raises(NoPathFound):
        APSO(FAST).plan(Problem.from_cells(g, (1, 1), (6, 6), 0.0), rng)
    with pytest.raises(StartBlocked):
        Problem.from_cells(g, (4, 1), (6, 6), 0.0)
    with pytest.raises(GoalBlocked):
        Problem.from_cells(g, (1, 1), (4, 6), 0.0)
    with pytest.raises(StartOutOfBounds):
        Problem.from_cells(g, (1, 7), (6, 6), 0.0)


def test_fitness_names():
    with pytest.raises(ValueError, match="fitness"):
        APSOParams(fitness="speed")


@pytest.mark.parametrize("clearance", [0.25, 0.0])
def test_beats_astar_on_every_paper_map(clearance: float):
    """Acceptance: seeds 0-19, valid, below A*'s motion time; median reduction >= 15% per map."""
    worlds = [w for w in list_worlds() if w.name.startswith("map")]
    assert len(worlds) == 6
    for world in worlds:
        problem = Problem.from_cells(world.grid, world.start_cell, world.goal_cell, clearance)
        astar = solve(AStar(), problem, np.random.default_rng(0)).metrics.motion_time_s
        times = []
        for seed in range(20):
            plan = solve(APSO(), problem, np.random.default_rng(seed))  # solve() checks validity
            assert plan.metrics.motion_time_s < astar, (world.name, seed)
            times.append(plan.metrics.motion_time_s)
        reduction = 1 - np.median(times) / astar
        assert reduction >= 0.15, f"{world.name} at c={clearance}: median reduction {reduction:.3f}"
