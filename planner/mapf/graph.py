"""The state graph the solvers search: which states an agent may take next, in which cell, at what cost.

Two models share one layout, so PIBT and LaCAM run unchanged on either:

    grid       state = free cell v                 successors: wait, +i, +j, -i, -j  (MOVES order)
    rotations  state = 4 v + h, h the heading      successors: wait, then for each direction d the
               (h = 0 +i east, 1 +j north,          move "turn in place to face d, drive one cell",
                2 -i west, 3 -j south)              arriving in state 4 u + d (u the cell ahead)

A move of the rotations model is the robot's actions rotate (0, 1 or 2 quarter turns, the
half turn as one rest-to-rest turn of pi) and forward folded into one step, costing the sum of
their ticks. Folding keeps one move per step, as in the grid model, so turning never holds up
the robots behind for a step of its own, while the costs (and so PIBT's preferences and
LaCAM*'s edge costs) count the turns: a plan that goes straight is cheaper.

`succ[s, k]` is the k-th successor of state s (-1 when blocked), `succ[s, 0] == s` always (the
wait); `cost[s, k]` its duration in ticks (all 1 in the grid model); `loc[s]` the compact cell
index of s, by which conflicts are judged (two states in one cell conflict whatever their
headings). Cells are compacted to the free ones (`cell_of[j - 1, i - 1]`, -1 when blocked), so
tables scale with the free area, not the map's bounding box.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.geometry.jit import njit
from worlds.grid import Grid

MODELS = ("grid", "rotations")
HEADING_MOVES = np.array([(1, 0), (0, 1), (-1, 0), (0, -1)], dtype=np.int64)  # heading h -> (di, dj)


@njit(cache=True)
def _neighbours(cell_of: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """(V, 4) compact index of the neighbour in each heading's direction, -1 when blocked or off-grid."""
    h_rows, w_cols = cell_of.shape
    v_count = cells.shape[0]
    out = -np.ones((v_count, 4), dtype=np.int32)
    di = (1, 0, -1, 0)
    dj = (0, 1, 0, -1)
    for v in range(v_count):
        c, r = cells[v, 0] - 1, cells[v, 1] - 1
        for h in range(4):
            cc, rr = c + di[h], r + dj[h]
            if 0 <= cc < w_cols and 0 <= rr < h_rows:
                out[v, h] = cell_of[rr, cc]
    return out


@dataclass(frozen=True, eq=False)
class StateGraph:
    """The successor table of one model on one grid (module docstring)."""

    model: str
    cells: np.ndarray  # (V, 2) int64 1-indexed (i, j) of each free cell
    cell_of: np.ndarray  # (H, W) int32 compact index of cell (i, j) at [j - 1, i - 1], -1 blocked
    nbr: np.ndarray  # (V, 4) int32 neighbour per heading, -1 blocked
    succ: np.ndarray  # (S, K) int32
    cost: np.ndarray  # (S, K) int32 ticks
    loc: np.ndarray  # (S,) int32 compact cell of each state
    ticks: tuple[int, int, int, int]  # (wait, quarter turn, forward, half turn) in ticks

    @property
    def states(self) -> int:
        return int(self.succ.shape[0])

    def cell_index(self, ij) -> np.ndarray:
        """(N,) compact indices of the 1-indexed cells `ij` (N, 2); -1 for a blocked cell."""
        ij = np.asarray(ij, dtype=np.int64).reshape(-1, 2)
        return self.cell_of[ij[:, 1] - 1, ij[:, 0] - 1].astype(np.int32)

    def goal_states(self, goal_cell: int) -> np.ndarray:
        """The states that count as being at `goal_cell` (every heading in the rotations model)."""
        if self.model == "grid":
            return np.array([goal_cell], dtype=np.int32)
        return (4 * goal_cell + np.arange(4)).astype(np.int32)


def build_graph(grid: Grid, model: str = "grid", ticks: tuple[int, ...] = (1, 1, 1)) -> StateGraph:
    """The state graph of `model` on `grid`; `ticks` = (wait, quarter turn, forward one cell[,
    half turn]); the half turn defaults to two quarter turns."""
    if model not in MODELS:
        raise ValueError(f"unknown MAPF model {model!r} (known: {', '.join(MODELS)})")
    if any(int(t) < 1 for t in ticks):
        raise ValueError(f"action durations must be >= 1 tick, got {ticks}")
    free = ~grid.blocked
    rows, cols = np.nonzero(free)  # row-major: (j - 1, i - 1)
    cells = np.stack([cols + 1, rows + 1], axis=1).astype(np.int64)
    cell_of = -np.ones(grid.blocked.shape, dtype=np.int32)
    cell_of[rows, cols] = np.arange(len(rows), dtype=np.int32)
    nbr = _neighbours(cell_of, cells)
    v_count = len(cells)
    wait, rot, fwd = (int(t) for t in ticks[:3])
    half = int(ticks[3]) if len(ticks) > 3 else 2 * rot
    if model == "grid":
        succ = np.empty((v_count, 5), dtype=np.int32)
        succ[:, 0] = np.arange(v_count)
        succ[:, 1:] = nbr
        cost = np.ones((v_count, 5), dtype=np.int32)
        loc = np.arange(v_count, dtype=np.int32)
    else:
        s = np.arange(4 * v_count, dtype=np.int32)
        v, h = s // 4, s % 4
        succ = np.empty((4 * v_count, 5), dtype=np.int32)
        cost = np.empty_like(succ)
        succ[:, 0], cost[:, 0] = s, wait
        turn = np.array([0, rot, half, rot], dtype=np.int32)  # by (d - h) mod 4
        for d in range(4):
            ahead = nbr[v, d]
            succ[:, 1 + d] = np.where(ahead >= 0, 4 * ahead + d, -1)
            cost[:, 1 + d] = turn[(d - h) % 4] + fwd
        loc = v.astype(np.int32)
    for a in (cells, cell_of, nbr, succ, cost, loc):
        a.setflags(write=False)
    return StateGraph(model, cells, cell_of, nbr, succ, cost, loc, (wait, rot, fwd, half))
