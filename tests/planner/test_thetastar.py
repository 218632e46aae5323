"""Theta*: valid any-angle paths, never longer than the 8-connected A* path, deterministic."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.astar import AStar
from planner.errors import NoPathFound
from planner.problem import Problem
from planner.thetastar import ThetaStar
from tests.conftest import block_maze
from worlds.grid import Grid


def test_free_grid_is_one_straight_segment():
    p = Problem.from_cells(Grid(np.zeros((10, 10), bool)), (1, 1), (10, 10), 0.25)
    path = ThetaStar().plan(p, np.random.default_rng(0))
    assert path.nodes == 2
    assert path.length_m == pytest.approx(9 * math.sqrt(2))


@pytest.mark.parametrize("clearance", [0.0, 0.25])
def test_valid_and_no_longer_than_astar(clearance):
    checked = 0
    for seed in range(8):
        try:
            p = Problem.from_cells(block_maze(seed), (1, 1), (20, 20), clearance)
            grid_path = AStar().plan(p, np.random.default_rng(0))
        except NoPathFound:
            continue
        path = ThetaStar().plan(p, np.random.default_rng(0))
        assert p.collision.path_valid(path.waypoints)
        assert path.length_m <= grid_path.length_m + 1e-9
        assert path.nodes <= grid_path.nodes
        again = ThetaStar().plan(p, np.random.default_rng(99))
        assert again == path
        checked += 1
    assert checked >= 3


def test_walled_off_goal_raises_no_path():
    blocked = np.zeros((6, 6), bool)
    blocked[3, :] = True
    p = Problem.from_cells(Grid(blocked), (1, 1), (6, 6), 0.0)
    with pytest.raises(NoPathFound):
        ThetaStar().plan(p, np.random.default_rng(0))


def test_clearance_closes_a_one_cell_gap():
    # A wall with a one-cell door: open for a point robot, closed at clearance 0.6 m.
    blocked = np.zeros((7, 7), bool)
    blocked[3, :] = True
    blocked[3, 3] = False
    p0 = Problem.from_cells(Grid(blocked), (1, 1), (7, 7), 0.0)
    assert p0.collision.path_valid(ThetaStar().plan(p0, np.random.default_rng(0)).waypoints)
    p1 = Problem.from_cells(Grid(blocked), (2, 2), (6, 6), 0.6)
    with pytest.raises(NoPathFound):
        ThetaStar().plan(p1, np.random.default_rng(0))
