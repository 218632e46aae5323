"""APSO: always valid, start to goal, same seed same path; never worse than A*; its variants."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path as FilePath

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.base import solve
from planner.errors import GoalBlocked, NoPathFound, StartBlocked, StartOutOfBounds
from planner.problem import Problem
from planner.reference.optimal import fastest_path
from planner.registry import algorithm_names, make_planner
from planner.search.astar import AStar
from planner.swarm.apso import APSO, OURS, OURS_PSO, PAPER, VARIANTS, APSOParams, variant
from planner.swarm.pso import BASIC_PSO, PSOParams
from tests.conftest import grids
from worlds.catalog import list_worlds, load_world
from worlds.grid import Grid

ROOT = FilePath(__file__).resolve().parents[3]
FAST_PSO = PSOParams(population=12, iterations=25)
FAST = dataclasses.replace(OURS, pso=dataclasses.replace(OURS_PSO, population=12, iterations=25))
TURTLEBOT = ROOT / "tests" / "data" / "rosmaps" / "turtlebot3_world" / "map.yaml"


@settings(max_examples=40, deadline=None)
@given(
    grid=grids(max_side=12),
    c=st.sampled_from([0.0, 0.25]),
    which=st.sampled_from(["ours", "length", "paper", "executed"]),
    seed=st.integers(0, 10**6),
)
def test_valid_endpoints_deterministic_never_worse_than_astar(grid: Grid, c: float, which: str, seed: int):
    free = grid.free_cells()
    if len(free) < 2:
        return
    pick = np.random.default_rng(seed).choice(len(free), 2, replace=False)
    objective = "executed" if which == "executed" else "eq33"
    problem = Problem.from_cells(grid, tuple(free[pick[0]]), tuple(free[pick[1]]), c, objective=objective)
    params = {
        "ours": FAST,
        "executed": dataclasses.replace(FAST, second_route="always"),
        "length": dataclasses.replace(FAST, fitness="length"),
        "paper": dataclasses.replace(PAPER, pso=FAST_PSO),
    }[which]
    planner = APSO(params)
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
    if which == "length":
        assert a.length_m <= astar.length_m + 1e-6
    elif which != "paper":  # the final 1e-4 m corner snap may cost up to ~1e-4 s per node
        assert problem.cost_s(a) <= problem.cost_s(astar) + 1e-3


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


def test_parameter_names():
    with pytest.raises(ValueError, match="fitness"):
        APSOParams(fitness="speed")
    with pytest.raises(ValueError, match="second_route"):
        APSOParams(second_route="sometimes")
    with pytest.raises(ValueError, match="merge_span"):
        APSOParams(merge_span=0)


def test_variants_are_registered_and_differ_only_where_documented():
    names = ["apso", "apso_paper", "apso_length", "apso_basic_pso", "apso_siw", "apso_sobl", "apso_no_pso"]
    assert set(names) <= set(algorithm_names())
    for name in names:
        planner = make_planner(name)
        assert planner.name == name and planner.params == VARIANTS[name]
    assert variant("apso").params == OURS == APSOParams()
    # the paper's literal algorithm: one r, the chord box, no seed, length fitness, none of ours
    assert (PAPER.init_r, PAPER.box, PAPER.elitist, PAPER.fitness) == ("shared", "chord", False, "length")
    assert (PAPER.delete, PAPER.merge_span, PAPER.sweeps, PAPER.snap_m, PAPER.snap_cells) == (
        False,
        1,
        1,
        0,
        0,
    )
    assert PAPER.second_route == "never" and not PAPER.final_prune and PAPER.pso == PSOParams()
    # ablations: everything of ours, only the PSO changes
    for name, inertia, obl in (
        ("apso_basic_pso", "linear", "none"),
        ("apso_siw", "stochastic", "none"),
        ("apso_sobl", "linear", "stochastic"),
    ):
        p = VARIANTS[name]
        assert (p.pso.inertia, p.pso.obl) == (inertia, obl)
        assert dataclasses.replace(p, pso=OURS_PSO) == OURS
    assert (BASIC_PSO.inertia, BASIC_PSO.obl) == (VARIANTS["apso_basic_pso"].pso.inertia, "none")
    assert dataclasses.replace(VARIANTS["apso_no_pso"], use_pso=True) == OURS


def test_no_pso_is_astar_and_node_removal():
    world = load_world("map2")
    problem = Problem.from_cells(world.grid, world.start_cell, world.goal_cell, 0.25)
    planner = make_planner("apso_no_pso")
    a = planner.plan(problem, np.random.default_rng(0))
    assert a == planner.plan(problem, np.random.default_rng(99))  # no randomness is used
    keys = planner.key_nodes(problem)
    assert a.nodes <= len(keys)
    assert all(any(np.allclose(q, k, atol=1e-4) for k in keys) for q in a.waypoints)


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


def test_fine_map_issue_pair_within_two_percent_of_optimal():
    """Issue 8: on turtlebot3_world (0.05 m cells) A* threads between the pillars; APSO used to
    end 27 % above `optimal` with 13 nodes. Now within 2 % (seeds 0-2)."""
    grid = load_world(TURTLEBOT).grid
    problem = Problem.from_cells(grid, (172, 168), (232, 231), 0.25)
    best = problem.cost_s(fastest_path(problem))
    for seed in range(3):
        path = solve(APSO(), problem, np.random.default_rng(seed)).path
        assert problem.cost_s(path) <= 1.02 * best, seed
        assert path.nodes <= 4
        assert np.diff(path.waypoints, axis=0).any(axis=1).all()


def test_executed_objective_pays_off_in_executed_time():
    """Issue 9 on map1 (c = 0.25): planning for the executed time gives a path the robot drives
    faster than the Eq. 33 path (median over seeds 0-4)."""
    world = load_world("map1")
    eq33, executed = (
        Problem.from_cells(world.grid, world.start_cell, world.goal_cell, 0.25, objective=o)
        for o in ("eq33", "executed")
    )
    assert APSO().cost_model(executed).mode == "executed" and APSO().cost_model(eq33).mode == "eq33"
    with_eq33 = [executed.cost_s(APSO().plan(eq33, np.random.default_rng(s))) for s in range(5)]
    with_exec = [executed.cost_s(APSO().plan(executed, np.random.default_rng(s))) for s in range(5)]
    assert np.median(with_exec) < np.median(with_eq33)


@pytest.mark.parametrize("name", [f"map{i}" for i in range(1, 7)])
def test_executed_objective_is_never_slower_than_eq33_for_the_same_seed(name):
    """The Eq. 33 plan competes under the executed objective, so per seed the robot's time is
    never worse (issue 9 asks it of the median; this holds seed by seed)."""
    world = load_world(name)
    eq33, executed = (
        Problem.from_cells(world.grid, world.start_cell, world.goal_cell, 0.25, objective=o)
        for o in ("eq33", "executed")
    )
    for seed in (0, 1):
        a = executed.cost_s(APSO().plan(executed, np.random.default_rng(seed)))
        b = executed.cost_s(APSO().plan(eq33, np.random.default_rng(seed)))
        assert a <= b + 1e-9


def test_every_kernel_loads_ahead_of_time_in_a_fresh_process():
    """Issues 10 and 17: after one plan, a new process plans map1 without compiling anything and
    without numba: every kernel it calls comes from the ahead-of-time module."""
    world = load_world("map1")
    problem = Problem.from_cells(world.grid, world.start_cell, world.goal_cell, 0.25)
    solve(APSO(), problem, np.random.default_rng(0))  # builds the module if needed
    script = (
        "import sys, numpy as np\n"
        "from planner.base import solve\nfrom planner.problem import Problem\n"
        "from planner.registry import make_planner\nfrom worlds.catalog import load_world\n"
        "from planner.geometry import jit\n"
        "w = load_world('map1')\n"
        "p = Problem.from_cells(w.grid, w.start_cell, w.goal_cell, 0.25)\n"
        "with jit.record_calls() as seen:\n"
        "    solve(make_planner('apso'), p, np.random.default_rng(0))\n"
        "assert 'numba' not in sys.modules, 'numba was imported'\n"
        "assert len({k for k, _ in seen}) >= 10, seen\n"
        "for name, key in seen:\n"
        "    assert key in jit.REGISTRY[name]._aot, (name, key)\n"
        "print('ok')\n"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=300
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "ok"
