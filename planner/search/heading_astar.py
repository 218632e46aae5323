"""A* over (cell, heading) that charges every turn: a grid path of few bends, for APSO's start.

Plain A* (paper Sec. II-A) minimises length only, so between two routes of nearly the same
length it may pick one with many more bends, and APSO's window moves cannot cross an obstacle
to reach the other. This search runs over states (cell, heading of the last move) with the moves
and the no-corner-cutting rule of `planner.search.astar`, and charges

    drive:  |move| s / v_m per step                              (Eq. 33's D / v_m)
    turn:   turn_cost(45 deg * steps between the two headings)   when the heading changes

where `turn_cost` is what one more node costs in the problem's objective: t_p + theta / v_i for
Eq. 33, and under "executed" also the extra acceleration and braking of one more drive. The
start state has no heading (the robot turns before it moves, free). The heuristic is the
straight-line distance / v_m, admissible, so the result is the cheapest path of the 8-connected
grid under these costs. On a grid an oblique line is a staircase whose every step is charged as
a turn, so this search favours axis- and diagonal-aligned routes; APSO uses it as a second
candidate next to plain A*, not instead of it. Deterministic: ties are broken by h, then by
insertion (the order of the heapq tuples this search first used, so its paths are the same);
the heap is a binary heap over arrays, as in `planner.search.astar`.
"""

from __future__ import annotations

import math

import numpy as np

from planner.errors import NoPathFound
from planner.geometry.jit import njit
from planner.motion import RobotLimits
from planner.problem import Problem
from planner.search.astar import MOVES, _less, _pop_root, _swap, move_table

NO_HEADING = 8  # the start state's heading index


def turn_costs(limits: RobotLimits, executed: bool) -> np.ndarray:
    """(9, 8): cost of moving along MOVES[e] after a move along MOVES[d] (row 8: the start)."""
    out = np.zeros((NO_HEADING + 1, 8))
    ramp = 0.0
    if executed:  # one more drive: its acceleration and braking beyond L / v_m
        far = 1e3 * limits.v_m_mps
        ramp = limits.drive_time_s(far) - far / limits.v_m_mps
    for d in range(8):
        for e in range(8):
            steps = min(abs(d - e), 8 - abs(d - e))
            if steps == 0:
                continue
            theta = steps * math.pi / 4
            turn = limits.turn_time_s(theta) if executed else theta / limits.v_i_radps
            out[d, e] = limits.t_p_s + turn + ramp
    return out


@njit(cache=True)
def _search(ok, moves, step_s, turn_s, start, goal, s_over_v, bound):
    """Cells (row * W + col) of the cheapest path, or an empty array when unreachable or when
    no path costs at most `bound`. A binary heap over arrays keyed (f, h, insertion), as
    `planner.search.astar`'s, grown on demand."""
    h, w = ok.shape[0], ok.shape[1]
    nh = NO_HEADING + 1
    n = h * w * nh
    g = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    closed = np.zeros(n, dtype=np.bool_)
    cap = 1024
    hf = np.empty(cap)
    hh = np.empty(cap)
    hc = np.empty(cap, dtype=np.int64)
    hv = np.empty(cap, dtype=np.int64)
    gr, gc = goal // w, goal % w
    s0 = start * nh + NO_HEADING
    g[s0] = 0.0
    sr, sc = start // w, start % w
    h0 = math.sqrt((sr - gr) ** 2 + (sc - gc) ** 2) * s_over_v
    hf[0], hh[0], hc[0], hv[0] = h0, h0, 0, s0
    size = 1
    counter = 1
    found = -1
    while size > 0:
        if hf[0] > bound:
            break
        state = hv[0]
        size -= 1
        _pop_root(hf, hh, hc, hv, size)
        if closed[state]:
            continue
        closed[state] = True
        cell, d = state // nh, state % nh
        if cell == goal:
            found = state
            break
        r, c = cell // w, cell % w
        for e in range(8):
            if not ok[r, c, e]:
                continue
            nr, nc = r + moves[e, 1], c + moves[e, 0]
            nxt = (nr * w + nc) * nh + e
            if closed[nxt]:
                continue
            ng = g[state] + step_s[e] + turn_s[d, e]
            if ng < g[nxt]:
                g[nxt] = ng
                parent[nxt] = state
                hn = math.sqrt((nr - gr) ** 2 + (nc - gc) ** 2) * s_over_v
                if size == cap:  # grow the heap
                    cap *= 2
                    hf2, hh2 = np.empty(cap), np.empty(cap)
                    hc2, hv2 = np.empty(cap, dtype=np.int64), np.empty(cap, dtype=np.int64)
                    hf2[:size] = hf[:size]
                    hh2[:size] = hh[:size]
                    hc2[:size] = hc[:size]
                    hv2[:size] = hv[:size]
                    hf, hh, hc, hv = hf2, hh2, hc2, hv2
                j = size
                hf[j], hh[j], hc[j], hv[j] = ng + hn, hn, counter, nxt
                size += 1
                counter += 1
                while j > 0:
                    q = (j - 1) // 2
                    if _less(hf, hh, hc, j, q):
                        _swap(hf, hh, hc, hv, j, q)
                        j = q
                    else:
                        break
    if found < 0:
        return np.empty(0, dtype=np.int64)
    length = 1
    k = found
    while parent[k] >= 0:
        k = parent[k]
        length += 1
    out = np.empty(length, dtype=np.int64)
    k = found
    for q in range(length - 1, -1, -1):
        out[q] = k // nh
        k = parent[k]
    return out


def heading_grid_path(
    problem: Problem, executed: bool | None = None, bound_s: float = math.inf,
    moves_ok: np.ndarray | None = None,
) -> np.ndarray | None:
    """The cheapest 8-connected chain of 1-indexed cells (k, 2) under the module's costs.

    `executed` defaults to the problem's objective. With a finite `bound_s` the search stops
    (and returns None) once every remaining path costs more than it (pauses at start and goal
    not counted). `moves_ok`: the problem's `move_table`, when the caller has it. Raises
    NoPathFound when the goal is unreachable."""
    if executed is None:
        executed = problem.objective == "executed"
    ok = move_table(problem) if moves_ok is None else moves_ok
    s, v = problem.grid.cell_size_m, problem.limits.v_m_mps
    w = problem.grid.width
    (si, sj), (gi, gj) = problem.start_cell, problem.goal_cell
    start, goal = (sj - 1) * w + (si - 1), (gj - 1) * w + (gi - 1)
    step_s = np.hypot(MOVES[:, 0], MOVES[:, 1]) * s / v
    nodes = _search(ok, MOVES, step_s, turn_costs(problem.limits, executed), start, goal, s / v, bound_s)
    if len(nodes) == 0 and math.isfinite(bound_s):
        return None
    if len(nodes) == 0:
        raise NoPathFound(
            f"no path from cell ({si}, {sj}) to cell ({gi}, {gj}) at clearance {problem.clearance_m:g} m"
        )
    return np.stack([nodes % w + 1, nodes // w + 1], axis=1)
