"""Theta*: any-angle A* over the cell centres (the search behind Nav2's Theta* planner).

Theta* expands the same 8-connected graph as A* (DESIGN.md: Euclidean step costs, no corner
cutting), but when a neighbour `n` of the expanded cell `s` is in line of sight of `s`'s
parent, it is linked to that parent directly:

    if LOS(parent(s), n):  g(n) = g(parent(s)) + |parent(s) n|,  parent(n) = parent(s)
    else:                  g(n) = g(s) + |s n|,                  parent(n) = s

so paths bend only where an obstacle forces them to. Line of sight is the exact kernel at the
problem's clearance (`Collision.segments_valid`); a cell is a vertex when its centre is a valid
point. The heuristic is the Euclidean distance to the goal. Nav2 adds a costmap term to the
cost; with a binary grid it vanishes. Deterministic; the generator is not used.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

from planner.astar import warm_up_kernels
from planner.errors import NoPathFound
from planner.problem import Path, Problem

_STEPS = [(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)]


class ThetaStar:
    """Any-angle A* on cell centres with exact line of sight at the clearance."""

    name = "thetastar"

    def warm_up(self, problem: Problem) -> None:
        warm_up_kernels()

    def plan(self, problem: Problem, rng: np.random.Generator) -> Path:
        grid, col = problem.grid, problem.collision
        s = grid.cell_size_m
        w, h = grid.width, grid.height
        # Cells whose centre is a valid point at the clearance are the search's vertices.
        jj, ii = np.mgrid[0:h, 0:w]
        centres = np.stack([(ii.ravel() + 0.5) * s, (jj.ravel() + 0.5) * s], axis=1)
        usable = col.points_valid(centres).reshape(h, w) & ~grid.blocked

        start_c = grid.cell_of(*problem.start)
        goal_c = grid.cell_of(*problem.goal)
        sx, sy = start_c[0] - 1, start_c[1] - 1
        gx, gy = goal_c[0] - 1, goal_c[1] - 1
        start, goal = problem.start, problem.goal

        def point(node: tuple[int, int]) -> tuple[float, float]:
            if node == (sx, sy):
                return start  # the exact start, which need not be a cell centre
            if node == (gx, gy):
                return goal
            return ((node[0] + 0.5) * s, (node[1] + 0.5) * s)

        def dist(a, b) -> float:
            return math.hypot(a[0] - b[0], a[1] - b[1])

        goal_pt = point((gx, gy))
        g = {(sx, sy): 0.0}
        parent = {(sx, sy): (sx, sy)}
        closed: set[tuple[int, int]] = set()
        heap = [(dist(start, goal_pt), 0.0, (sx, sy))]
        while heap:
            _, g_s, node = heapq.heappop(heap)
            if node in closed:
                continue
            closed.add(node)
            if node == (gx, gy):
                return Path(np.array(_trace(parent, node, point)))
            x, y = node
            p_node = parent[node]
            p_pt = point(p_node)
            nbrs = []
            for dx, dy in _STEPS:
                nx, ny = x + dx, y + dy
                if not (0 <= nx < w and 0 <= ny < h) or (nx, ny) in closed:
                    continue
                if not (usable[ny, nx] or (nx, ny) == (gx, gy)):
                    continue
                if dx and dy and (grid.blocked[y, nx] or grid.blocked[ny, x]):
                    continue  # no corner cutting (DESIGN.md)
                nbrs.append((nx, ny))
            if not nbrs:
                continue
            here = point(node)
            n_pts = np.array([point(n) for n in nbrs])
            # One batch call: the step s -> n, and the shortcut parent(s) -> n.
            a = np.vstack([np.tile(here, (len(nbrs), 1)), np.tile(p_pt, (len(nbrs), 1))])
            ok = col.segments_valid(a, np.vstack([n_pts, n_pts]))
            step_ok, los_ok = ok[: len(nbrs)], ok[len(nbrs):]
            for k, n in enumerate(nbrs):
                n_pt = n_pts[k]
                if los_ok[k] and p_node != node:
                    cand, par = g[p_node] + dist(p_pt, n_pt), p_node
                elif step_ok[k]:
                    cand, par = g_s + dist(here, n_pt), node
                else:
                    continue
                if cand < g.get(n, math.inf) - 1e-12:
                    g[n] = cand
                    parent[n] = par
                    heapq.heappush(heap, (cand + dist(n_pt, goal_pt), cand, n))
        raise NoPathFound(
            f"thetastar: no valid path from {problem.start} to {problem.goal} at clearance "
            f"{problem.clearance_m:g} m"
        )


def _trace(parent, node, point) -> list[tuple[float, float]]:
    out = [point(node)]
    while parent[node] != node:
        node = parent[node]
        out.append(point(node))
    return out[::-1]
