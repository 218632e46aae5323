"""Execution acceptance on the six paper maps (seed 0; seeds 0-4 are in scripts/eq33_vs_physics.py).

Zero contacts, |simulated - trajectory| <= max(1 %, 0.1 s), final position error <= 2 cm.
"""

from __future__ import annotations

import numpy as np
import pytest

from planner.base import solve
from planner.problem import Problem
from planner.registry import make_planner
from sim.pipeline import run_path
from worlds.catalog import load_world


@pytest.mark.parametrize("algorithm", ["apso", "astar"])
@pytest.mark.parametrize("world", [f"map{i}" for i in range(1, 7)])
def test_paper_map_executes_as_predicted(world, algorithm):
    w = load_world(world)
    problem = Problem.from_cells(w.grid, w.start_cell, w.goal_cell)
    plan = solve(make_planner(algorithm), problem, np.random.default_rng(0))
    e = run_path(w.grid, plan.path).report
    assert e["collisions"] == 0
    assert abs(e["simulated_s"] - e["predicted_trajectory_s"]) <= max(0.01 * e["predicted_trajectory_s"], 0.1)
    assert e["final_position_error_m"] <= 0.02
    arrivals = np.array(e["node_arrival_simulated_s"])
    assert np.all(np.diff(arrivals) > 0)


def test_same_seed_same_simulation_twice():
    w = load_world("map3")
    problem = Problem.from_cells(w.grid, w.start_cell, w.goal_cell)
    results = []
    for _ in range(2):
        plan = solve(make_planner("apso"), problem, np.random.default_rng(3))
        results.append(run_path(w.grid, plan.path))
    a, b = (r.execution for r in results)
    assert a.simulated_s == b.simulated_s
    assert a.final_pose == b.final_pose
    assert np.array_equal(a.node_arrival_s, b.node_arrival_s)
