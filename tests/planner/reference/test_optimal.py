"""The reference planners: the corner-graph optimum equals brute force on tiny grids, the refined
path is never worse, and no planner beats it on the paper maps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.base import solve
from planner.errors import NoPathFound
from planner.motion import RobotLimits
from planner.problem import Path, Problem
from planner.reference.optimal import Optimal, ShortestLength, fastest_path, shortest_path
from planner.reference.visibility import bend_corners, visibility_graph
from planner.search.astar import AStar
from planner.search.thetastar import ThetaStar
from tests.conftest import block_maze
from worlds.grid import Grid

MODEL = RobotLimits()


def _time(points: np.ndarray) -> float:
    p = Path(points)
    return MODEL.motion_time_s(p.length_m, p.nodes, p.turn_rad)


def _brute_force(problem: Problem) -> float:
    """Minimum Eq. 33 motion time over every simple path of the visibility graph (branch and bound)."""
    g = visibility_graph(problem)
    n = len(g.points)
    adj = [[] for _ in range(n)]
    for i, j in g.edges:
        adj[i].append(j)
        adj[j].append(i)
    best = [math.inf]

    def dfs(path: list[int]) -> None:
        pts = g.points[path]
        # Cost so far is a lower bound on any extension (all terms are non-negative).
        lb = _time(pts) if len(path) >= 2 else 0.0
        if lb >= best[0]:
            return
        if path[-1] == 1:
            best[0] = lb
            return
        for k in adj[path[-1]]:
            if k not in path:
                dfs(path + [k])

    dfs([0])
    return best[0]


def _tiny_problems():
    rng = np.random.default_rng(7)
    out = []
    while len(out) < 12:
        w, h = rng.integers(3, 6, size=2)
        blocked = rng.random((h, w)) < 0.3
        blocked[0, 0] = blocked[-1, -1] = False
        c = float(rng.choice([0.0, 0.1, 0.2]))
        try:
            p = Problem.from_cells(Grid(blocked), (1, 1), (int(w), int(h)), c)
            fastest_path(p)
        except NoPathFound:
            continue
        out.append(p)
    return out


@pytest.mark.parametrize("problem", _tiny_problems())
def test_corner_optimum_equals_brute_force_on_tiny_grids(problem):
    got = _time(fastest_path(problem).waypoints)
    assert got == pytest.approx(_brute_force(problem), abs=1e-9)


@pytest.mark.parametrize("problem", _tiny_problems()[:6])
def test_paths_are_valid_and_references_are_consistent(problem):
    fast, short = fastest_path(problem), shortest_path(problem)
    for p in (fast, short):
        assert problem.collision.path_valid(p.waypoints)
        assert np.allclose(p.waypoints[0], problem.start) and np.allclose(p.waypoints[-1], problem.goal)
    # Each is optimal for its own objective.
    assert short.length_m <= fast.length_m + 1e-9
    assert _time(fast.waypoints) <= _time(short.waypoints) + 1e-9


def test_free_grid_gives_the_straight_line():
    p = Problem.from_cells(Grid(np.zeros((6, 8), bool)), (1, 1), (8, 6), 0.25)
    path = fastest_path(p)
    assert path.nodes == 2
    assert path.length_m == pytest.approx(math.hypot(7, 5))


def test_bend_corners_skip_walls_keep_convex_and_room_corners():
    # An L of three blocked cells at clearance 0: 5 convex corners and the reflex corner inside
    # the L (a room corner: a path along both walls bends there); the corners shared along the
    # straight edges lie on walls and are dropped.
    blocked = np.zeros((5, 5), bool)
    blocked[1, 1] = blocked[1, 2] = blocked[2, 1] = True
    p = Problem.from_cells(Grid(blocked), (1, 1), (5, 5), 0.0)
    corners = bend_corners(p)
    assert sorted(map(tuple, corners.tolist())) == [
        (1.0, 1.0), (1.0, 3.0), (2.0, 2.0), (2.0, 3.0), (3.0, 1.0), (3.0, 2.0)
    ]
    assert p.collision.points_valid(corners).all()


def test_walled_off_goal_raises_no_path():
    blocked = np.zeros((5, 5), bool)
    blocked[:, 2] = True
    p = Problem.from_cells(Grid(blocked), (1, 1), (5, 5), 0.0)
    for planner in (Optimal(), ShortestLength()):
        with pytest.raises(NoPathFound):
            planner.plan(p, np.random.default_rng(0))


@pytest.mark.parametrize("clearance", [0.0, 0.25])
def test_no_deterministic_planner_beats_the_optimum(clearance):
    checked = 0
    for seed in range(6):
        try:
            p = Problem.from_cells(block_maze(seed), (1, 1), (20, 20), clearance)
            best = solve(Optimal(), p, np.random.default_rng(0)).metrics.motion_time_s
        except NoPathFound:
            continue
        for planner in (ThetaStar(), AStar(), ShortestLength()):
            try:
                t = solve(planner, p, np.random.default_rng(0)).metrics.motion_time_s
            except NoPathFound:  # the grid planners cannot bend at a pinch; the corners can
                assert planner.name != "optimal_length"
                continue
            assert best <= t + 1e-6, planner.name
        checked += 1
    assert checked >= 3


def test_seams_between_blocked_cells_are_not_passages():
    # A wall one cell thick at clearance 0: corners lie on the seam x = 2 through it, and on
    # the map border past its end cells; neither is a passage.
    blocked = np.zeros((5, 4), bool)
    blocked[2, :] = True
    grid = Grid(blocked)
    p = Problem(grid, (2.0, 1.0), (2.0, 4.0), 0.0)
    assert not p.collision.segment_valid((2.0, 1.0), (2.0, 4.0))
    assert not p.collision.segment_valid((0.0, 1.0), (0.0, 4.0))  # map border
    assert p.collision.segment_valid((0.0, 0.5), (4.0, 0.5))  # free row
    with pytest.raises(NoPathFound):
        fastest_path(p)


@pytest.mark.parametrize("clearance", [0.0, 0.25])
def test_optimum_is_never_beaten_on_the_paper_maps(clearance):
    from planner.registry import make_planner
    from worlds.catalog import load_world

    for name in ("map1", "map2", "map3", "map4", "map5", "map6"):
        w = load_world(name)
        p = Problem.from_cells(w.grid, w.start_cell, w.goal_cell, clearance)
        best = solve(Optimal(), p, np.random.default_rng(0)).metrics.motion_time_s
        for algo in ("apso", "astar", "thetastar", "prm", "rrt", "birrt", "optimal_length"):
            t = solve(make_planner(algo), p, np.random.default_rng(1)).metrics.motion_time_s
            assert best <= t + 1e-6, (name, algo)


def test_the_three_references_are_registered():
    from planner.registry import algorithm_names, make_planner

    assert {"optimal", "optimal_graph", "optimal_length"} <= set(algorithm_names())
    assert [make_planner(n).name for n in ("optimal", "optimal_graph", "optimal_length")] == [
        "optimal", "optimal_graph", "optimal_length"
    ]


@pytest.mark.parametrize("objective", ["eq33", "executed"])
def test_refined_optimum_is_never_worse_than_the_corner_optimum(objective):
    from planner.reference.optimal import OptimalGraph
    from worlds.catalog import load_world

    for name in ("map1", "map3", "map5"):
        w = load_world(name)
        p = Problem.from_cells(w.grid, w.start_cell, w.goal_cell, 0.0, objective=objective)
        graph = solve(OptimalGraph(), p, np.random.default_rng(0)).path
        refined = solve(Optimal(), p, np.random.default_rng(0)).path
        assert p.cost_s(refined) <= p.cost_s(graph)


def test_route_seeds_on_a_large_fine_map_come_from_the_coarse_grid():
    """On Nav2's warehouse (1.7 M cells of 0.03 m, c = 0.25 m) the refinement's extra start routes
    are searched on the coarsened grid: both are found, run from start to goal, and are valid."""
    from planner.reference.optimal import route_key_nodes
    from planner.search.coarse import coarsening
    from worlds.catalog import load_world
    from worlds.generate import far_apart_cells

    root = __import__("pathlib").Path(__file__).resolve().parents[2]
    grid = load_world(root / "data" / "rosmaps" / "nav2_warehouse" / "warehouse.yaml", None).grid
    s, g = far_apart_cells(grid, np.random.default_rng(2), 0.25)
    problem = Problem.from_cells(grid, s, g, 0.25)
    assert coarsening(problem) == 4
    seeds = route_key_nodes(problem)
    assert len(seeds) == 2
    for nodes in seeds:
        assert np.array_equal(nodes[0], problem.start) and np.array_equal(nodes[-1], problem.goal)
        assert problem.collision.path_valid(nodes)
