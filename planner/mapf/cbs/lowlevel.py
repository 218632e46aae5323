"""CBS's low level: one agent's shortest path in space-time under constraints (Sharon et al. 2015, §4.2).

The free cells of the grid are numbered 0..V-1; a space-time state (cell c, step t) is the
integer key t * V + c, and a move u -> v arriving at step t the key (t * V + u) * V + v.

Constraints forbid an agent a vertex (cell, t) or a move (u -> v arriving at t). The agent's cost
is its arrival step (the MovingAI convention): it must be able to stay at its goal forever, so a
state (goal, t) ends the search only when t is later than every vertex constraint at the goal.
The heuristic max(dist(c), last goal constraint + 1 - t) is admissible and consistent.

The search is a focal search (ECBS's low level, Barer et al. 2014): FOCAL holds the states whose
f = t + h is within w of the least f, ordered by the number of conflicts with the other agents'
current paths (the conflict-avoidance table). With w = 1 it is A* that breaks f ties by fewest
conflicts, then by the deeper state, as CBS implementations do. It returns the path and the lower
bound it proved on the agent's optimal cost (with w = 1, the cost itself).

Termination without a horizon: every state is generated once per step; after the last
constraint the agent moves freely, and the goal is reachable from every cell of the start's
component (checked beforehand), so either the search dies out before the last constraint or it
finds a path.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from planner.geometry.jit import njit
from planner.mapf.cbs.focal import FocalQueue
from worlds.grid import Grid

# Above this many (goal, cell) pairs the distance tables come from a compiled BFS. A Python BFS costs
# 1.5-6 us per pair here (load 2-16) and checks the budget after each goal; loading numba's cached
# kernel costs 1-8 s once per process and cannot be interrupted, so it is kept for the big tables.
COMPILED_BFS_CELLS = 2_000_000


class SearchTimeout(Exception):
    """The wall-clock budget ran out inside a search."""


@dataclass(frozen=True, eq=False)
class CellGraph:
    """The 4-connected graph of a grid's free cells; each cell's neighbours list starts with itself (wait)."""

    cells: np.ndarray  # (V, 2) 1-indexed (i, j) of cell id v, row by row from the bottom
    index: np.ndarray  # (H + 2, W + 2) id of cell (i, j) at [j, i]; -1 where blocked or off the grid
    neighbours: tuple  # tuple of tuples of ids, the wait first
    moves: np.ndarray  # (V, 4) the neighbours' ids, -1 where none (for the compiled BFS)

    @classmethod
    def from_grid(cls, grid: Grid) -> CellGraph:
        free = ~grid.blocked  # [j - 1, i - 1]
        index = np.full((grid.height + 2, grid.width + 2), -1, dtype=np.int64)
        rows, cols = np.nonzero(free)  # row-major: row by row from the bottom
        index[rows + 1, cols + 1] = np.arange(rows.size)
        cells = np.stack([cols + 1, rows + 1], axis=1).astype(np.int64)
        steps = [index[rows + 1 + dj, cols + 1 + di] for di, dj in ((1, 0), (0, 1), (-1, 0), (0, -1))]
        nb = np.stack(steps, axis=1)  # (V, 4), -1 where no neighbour
        nbrs = tuple((v, *(u for u in row if u >= 0)) for v, row in enumerate(nb.tolist()))
        nb = np.ascontiguousarray(nb)
        for a in (cells, index, nb):
            a.setflags(write=False)
        return cls(cells=cells, index=index, neighbours=nbrs, moves=nb)

    @property
    def size(self) -> int:
        return int(self.cells.shape[0])

    def id_of(self, i: int, j: int) -> int:
        return int(self.index[j, i])

    def distances_to(self, goals: list[int], budget: Budget | None = None) -> list[list[int]]:
        """Per goal, the BFS steps from every cell to it (-1 where unreachable)."""
        if len(goals) * self.size > COMPILED_BFS_CELLS:
            return _bfs_from(self.moves, np.asarray(goals, dtype=np.int64)).tolist()
        out = []
        for g in goals:
            out.append(self._bfs(g))
            if budget is not None:
                budget.check()
        return out

    def _bfs(self, goal: int) -> list[int]:
        dist = [-1] * self.size
        dist[goal] = 0
        todo = deque([goal])
        nbrs = self.neighbours
        while todo:
            u = todo.popleft()
            du = dist[u] + 1
            for v in nbrs[u][1:]:
                if dist[v] < 0:
                    dist[v] = du
                    todo.append(v)
        return dist


@njit(cache=True)
def _bfs_from(moves: np.ndarray, sources: np.ndarray) -> np.ndarray:
    """(K, V) breadth-first steps from each source to every cell (-1 where unreachable)."""
    v_count = moves.shape[0]
    out = np.full((sources.shape[0], v_count), -1, dtype=np.int64)
    queue = np.empty(v_count, dtype=np.int64)
    for k in range(sources.shape[0]):
        dist = out[k]
        dist[sources[k]] = 0
        queue[0] = sources[k]
        head, tail = 0, 1
        while head < tail:
            u = queue[head]
            head += 1
            for m in range(4):
                w = moves[u, m]
                if w >= 0 and dist[w] < 0:
                    dist[w] = dist[u] + 1
                    queue[tail] = w
                    tail += 1
    return out


class Budget:
    """The wall-clock deadline and the low-level expansion counter shared by every search of a solve."""

    def __init__(self, deadline_s: float) -> None:
        self.deadline_s = deadline_s
        self.low_expanded = 0
        self.low_searches = 0

    def check(self) -> None:
        if time.perf_counter() > self.deadline_s:
            raise SearchTimeout


@dataclass(frozen=True)
class AvoidTable:
    """Conflict-avoidance table: where the other agents are, for counting a move's conflicts."""

    vertex: dict  # state key -> agents there at that step (before they arrive for good)
    edge: dict  # move key u -> v at t -> agents making it
    sits: dict  # cell -> the step from which an agent stays there (its goal)

    @classmethod
    def from_paths(cls, pos: np.ndarray, arrive: np.ndarray, size: int, skip: int) -> AvoidTable:
        """From the padded paths `pos` (N, T + 1) and arrival steps `arrive` (N,) of all agents but `skip`."""
        n, span = pos.shape
        others = np.arange(n) != skip
        steps = np.arange(span)[None, :]
        moving = (steps < arrive[:, None]) & others[:, None]  # before its arrival for good
        vertex = _counts((steps * size + pos)[moving])
        if span > 1:
            moved = moving[:, :-1] & (pos[:, 1:] != pos[:, :-1])
            keys = ((steps[:, 1:] * size + pos[:, :-1]) * size + pos[:, 1:])[moved]
            edge = _counts(keys)
        else:
            edge = {}
        idx = np.flatnonzero(others)
        sits = dict(zip(pos[idx, arrive[idx]].tolist(), arrive[idx].tolist(), strict=True))
        return cls(vertex, edge, sits)


def _counts(keys: np.ndarray) -> dict:
    values, counts = np.unique(keys, return_counts=True)
    return dict(zip(values.tolist(), counts.tolist(), strict=True))


def plan_path(graph: CellGraph, dist: list[int], start: int, goal: int, vertex_cons: set, edge_cons: set,
              goal_last: int, avoid: AvoidTable | None, w: float, budget: Budget) -> tuple[tuple, int] | None:
    """One agent's path start -> goal (cell ids, one per step, ending on its arrival at the goal)
    avoiding `vertex_cons` (state keys) and `edge_cons` (move keys), and the lower bound proved on
    its cost; None when no path satisfies the constraints. `goal_last` is the last step of a vertex
    constraint at the goal (-1 if none). Cost within w of optimal (focal search)."""
    size = graph.size
    nbrs = graph.neighbours
    if start in vertex_cons:  # the key of (start, 0)
        return None
    if avoid is not None:
        a_vertex, a_edge, a_sits = avoid.vertex, avoid.edge, avoid.sits
    else:
        a_vertex, a_edge, a_sits = {}, {}, {}
    never = 1 << 62
    q = FocalQueue(w)
    best = {start: 0}  # state key -> fewest conflicts on a path to it
    parent = {start: -1}
    closed: set[int] = set()
    f0 = max(dist[start], goal_last + 1)
    q.push(f0, f0, (0, f0, 0), start)
    budget.low_searches += 1
    budget.check()
    while q.size:
        key = q.pop()
        if key in closed:  # a stale entry: the state was reached again with fewer conflicts
            continue
        closed.add(key)
        budget.low_expanded += 1
        if (budget.low_expanded & 255) == 0:
            budget.check()
        t, c = divmod(key, size)
        if c == goal and t > goal_last:
            path = []
            while key >= 0:
                path.append(key % size)
                key = parent[key]
            path.reverse()
            return tuple(path), int(q.lower_bound)
        conf = best[key]
        t2 = t + 1
        base = t2 * size
        rest = goal_last + 1 - t2
        for nb in nbrs[c]:
            k2 = base + nb
            if k2 in closed or k2 in vertex_cons:
                continue
            move = (base + c) * size + nb
            if edge_cons and move in edge_cons:
                continue
            c2 = conf
            if a_vertex:
                c2 += a_vertex.get(k2, 0) + a_edge.get((base + nb) * size + c, 0)
            if a_sits.get(nb, never) <= t2:
                c2 += 1
            old = best.get(k2)
            if old is not None and old <= c2:
                continue
            best[k2] = c2
            parent[k2] = key
            d = dist[nb]
            f2 = t2 + (d if d >= rest else rest)
            q.push(f2, f2, (c2, f2, -t2), k2)
    return None
