"""Theta*: any-angle A* over the cell centres (the search behind Nav2's Theta* planner).

Theta* expands the same 8-connected graph as A* (DESIGN.md: Euclidean step costs, no corner
cutting), but when a neighbour `n` of the expanded cell `s` is in line of sight of `s`'s
parent, it is linked to that parent directly:

    if LOS(parent(s), n):  g(n) = g(parent(s)) + |parent(s) n|,  parent(n) = parent(s)
    else:                  g(n) = g(s) + |s n|,                  parent(n) = s

so paths bend only where an obstacle forces them to. Line of sight is the exact kernel at the
problem's clearance (`planner.geometry.collision.segment_valid_sat`); a cell is a vertex when its
centre is a valid point (`planner.geometry.grown.centres_valid`), and the start and goal cells stand
for the exact start and goal points. The heuristic is the Euclidean distance to the goal.
Nav2 adds a costmap term to the cost; with a binary grid it vanishes. Deterministic; the
generator is not used.

The search is compiled with numba: a binary heap over arrays keyed (f, g, x, y), smallest
first, which is the order Python's heapq gave the (f, g, (x, y)) tuples of the first,
pure-Python version; distances are `hypot_py` (CPython's math.hypot, bit for bit), so ties
break the same way and the paths are the same. Two things make line of sight cheap without
changing an answer: each node remembers its last query's parent and answer (about half the
queries repeat one), and a segment whose grown bounding boxes, over pieces of about a cell, hold
no blocked cell is valid without asking the kernel (`_certainly_clear`). A neighbour that a
plain square root shows cannot improve (with a margin far beyond rounding) is skipped before
any line-of-sight test or exact distance.

When start and goal share a cell the path is [start, goal] (via the cell centre if the
direct segment is not valid), as every other planner answers.

On a large fine map (`planner.search.coarse.coarsening` > 1: more than 250,000 cells and a
clearance of at least 4 cells) the search runs on the conservatively coarsened grid, k x k fine
cells per coarse cell, and the route, joined to the exact start and goal and checked by the fine
kernel, is polished on the fine grid (`planner.search.polish`); when the coarse grid has no route
the fine grid is searched as above. The paper maps and the small fine maps never take this path,
so their paths are unchanged.
"""

from __future__ import annotations

import math

import numpy as np

from planner.errors import NoPathFound
from planner.geometry.collision import segment_valid_sat
from planner.geometry.grown import centres_valid, summed_area
from planner.geometry.jit import njit
from planner.problem import Path, Problem
from planner.search.astar import trace_parents, warm_up_kernels
from planner.search.coarse import coarse_problem, coarsening, fine_route
from planner.search.polish import polish

# (dx, dy) neighbour order of the expansion; it fixes which equal-cost update comes first.
STEPS = np.array([(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)], dtype=np.int64)
_VELTKAMP = 134217729.0  # 2**27 + 1: splits a double into two 26-bit halves


@njit(cache=True, inline="always")
def _split(x):
    t = x * _VELTKAMP
    hi = t - (t - x)
    return hi, x - hi


@njit(cache=True, inline="always")
def _add(total, frac, q):
    """Neumaier step: total + q with the rounding error added to frac (|total| >= |q|)."""
    t = total + q
    return t, frac + ((total - t) + q)


@njit(cache=True)
def hypot_py(dx, dy):
    """sqrt(dx^2 + dy^2) as CPython 3.11's math.hypot computes it, bit for bit.

    The value is almost always correctly rounded; matching it exactly (numba's libm hypot
    differs in the last bit on ~0.5 % of inputs) keeps the tie-breaking of the pure-Python
    Theta*. The algorithm: scale by a power of two to [0.5, 1); square exactly through
    Veltkamp-Dekker splitting; add the squares to 1.0 with Neumaier compensation in three
    accumulators; take the square root, subtract its exact square the same way, and correct
    it by the residual over 2h (one Newton step).
    """
    a, b = abs(dx), abs(dy)
    m = max(a, b)
    if m == 0.0 or not math.isfinite(m):
        return m
    _, e = math.frexp(m)
    scale = math.ldexp(1.0, -e)
    total, f1, f2, f3 = 1.0, 0.0, 0.0, 0.0
    for x in (a * scale, b * scale):
        hi, lo = _split(x)
        total, f1 = _add(total, f1, hi * hi)
        total, f2 = _add(total, f2, 2.0 * hi * lo)
        f3 += lo * lo
    h = math.sqrt(total - 1.0 + (f1 + f2 + f3))
    hi, lo = _split(h)
    total, f1 = _add(total, f1, -hi * hi)
    total, f2 = _add(total, f2, -2.0 * hi * lo)
    total, f3 = _add(total, f3, -lo * lo)
    return (h + (total - 1.0 + (f1 + f2 + f3)) / (2.0 * h)) / scale


@njit(cache=True, inline="always")
def _before(hf, hg, hv, i, j):
    """Heap order: f, then g, then the node code x * H + y (Python's tuple order)."""
    if hf[i] != hf[j]:
        return hf[i] < hf[j]
    if hg[i] != hg[j]:
        return hg[i] < hg[j]
    return hv[i] < hv[j]


@njit(cache=True, inline="always")
def _swap(hf, hg, hv, i, j):
    hf[i], hf[j] = hf[j], hf[i]
    hg[i], hg[j] = hg[j], hg[i]
    hv[i], hv[j] = hv[j], hv[i]


@njit(cache=True, inline="always")
def _box_clear(sat, s, c, x0, y0, x1, y1):
    """No blocked cell among the cells the kernel could test for the segment (x0, y0)-(x1, y1):
    the columns and rows of its bounding box grown by c, rounded outwards by 1e-6 cells (far
    above the float error of the kernel's own ranges and of the halving midpoints)."""
    h, w = sat.shape[0] - 1, sat.shape[1] - 1
    c_lo = max(int(math.floor((min(x0, x1) - c) / s - 1e-6)), 0)
    c_hi = min(int(math.floor((max(x0, x1) + c) / s + 1e-6)), w - 1)
    r_lo = max(int(math.floor((min(y0, y1) - c) / s - 1e-6)), 0)
    r_hi = min(int(math.floor((max(y0, y1) + c) / s + 1e-6)), h - 1)
    if c_lo > c_hi or r_lo > r_hi:
        return True
    return sat[r_hi + 1, c_hi + 1] - sat[r_lo, c_hi + 1] - sat[r_hi + 1, c_lo] + sat[r_lo, c_lo] == 0


@njit(cache=True)
def _certainly_clear(sat, s, c, x0, y0, x1, y1):
    """True only when the exact kernel surely finds the segment valid (between valid points).

    The kernel tests the blocked cells of each column's grown slab over the rows the segment
    spans there, grown by c. Cut the segment in pieces (halving, down to about a cell); the
    pieces' grown bounding boxes together hold every cell the kernel could test, so when none
    holds a blocked cell the kernel has nothing to hit. Otherwise the kernel decides.
    """
    stack = np.empty((64, 4))
    stack[0] = (x0, y0, x1, y1)
    top = 1
    while top > 0:
        top -= 1
        ax, ay, bx, by = stack[top, 0], stack[top, 1], stack[top, 2], stack[top, 3]
        if _box_clear(sat, s, c, ax, ay, bx, by):
            continue
        if max(abs(bx - ax), abs(by - ay)) <= s or top + 2 > stack.shape[0]:
            return False
        mx, my = ax + 0.5 * (bx - ax), ay + 0.5 * (by - ay)
        stack[top] = (mx, my, bx, by)  # the far half below the near one: near first
        stack[top + 1] = (ax, ay, mx, my)
        top += 2
    return True


@njit(cache=True, inline="always")
def _point(code, hgt, s, start, goal, start_xy, goal_xy):
    """Where node `code` = x * H + y stands: the exact start or goal, or its cell centre."""
    if code == start:
        return start_xy[0], start_xy[1]
    if code == goal:
        return goal_xy[0], goal_xy[1]
    return (code // hgt + 0.5) * s, (code % hgt + 0.5) * s


@njit(cache=True)
def _search(usable, blocked, sat, s, c, tol, steps, start, goal, start_xy, goal_xy):
    """Node codes from start to goal (x * H + y), or an empty array when the goal is unreachable."""
    hgt, wid = blocked.shape
    n = hgt * wid
    g = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    closed = np.zeros(n, dtype=np.bool_)
    cap = 1024
    hf = np.empty(cap)  # heap keys f, g; value node code
    hg = np.empty(cap)
    hv = np.empty(cap, dtype=np.int64)
    los_from = np.full(n, -1, dtype=np.int64)  # per node: the parent of its last LOS query ...
    los_val = np.zeros(n, dtype=np.bool_)  # ... and the answer (LOS is a pure function)
    h_to_goal = np.full(n, np.nan)  # heuristic per node, computed once
    quick = c > tol  # at c <= tol the kernel also tests seams one cell further out
    gx, gy = _point(goal, hgt, s, start, goal, start_xy, goal_xy)
    g[start] = 0.0
    parent[start] = start
    hf[0] = hypot_py(start_xy[0] - gx, start_xy[1] - gy)
    hg[0] = 0.0
    hv[0] = start
    size = 1
    found = False
    while size > 0:
        node, g_s = hv[0], hg[0]
        size -= 1  # pop: the last item to the root, sift down
        hf[0], hg[0], hv[0] = hf[size], hg[size], hv[size]
        i = 0
        while True:
            child = 2 * i + 1
            if child >= size:
                break
            if child + 1 < size and _before(hf, hg, hv, child + 1, child):
                child += 1
            if not _before(hf, hg, hv, child, i):
                break
            _swap(hf, hg, hv, i, child)
            i = child
        if closed[node]:
            continue
        closed[node] = True
        if node == goal:
            found = True
            break
        x, y = node // hgt, node % hgt
        p_node = parent[node]
        px, py = _point(p_node, hgt, s, start, goal, start_xy, goal_xy)
        hx, hy = _point(node, hgt, s, start, goal, start_xy, goal_xy)
        for k in range(steps.shape[0]):
            dx, dy = steps[k, 0], steps[k, 1]
            nx, ny = x + dx, y + dy
            if nx < 0 or ny < 0 or nx >= wid or ny >= hgt:
                continue
            nn = nx * hgt + ny
            if closed[nn] or not (usable[ny, nx] or nn == goal):
                continue
            if dx != 0 and dy != 0 and (blocked[y, nx] or blocked[ny, x]):
                continue  # no corner cutting (DESIGN.md)
            qx, qy = _point(nn, hgt, s, start, goal, start_xy, goal_xy)
            thr = g[nn] - 1e-12
            if thr < np.inf:  # reached before: skip n when neither link can improve it
                low = g_s + math.sqrt((hx - qx) ** 2 + (hy - qy) ** 2)
                if p_node != node:
                    low = min(low, g[p_node] + math.sqrt((px - qx) ** 2 + (py - qy) ** 2))
                if low * (1.0 - 1e-13) >= thr:  # far beyond hypot's and sqrt's rounding
                    continue
            los = False
            if p_node != node:  # LOS(parent(s), n); n's last answer is kept (s often share p)
                if los_from[nn] == p_node:
                    los = los_val[nn]
                else:
                    los = (quick and _certainly_clear(sat, s, c, px, py, qx, qy)) or (
                        segment_valid_sat(blocked, sat, s, c, tol, px, py, qx, qy)
                    )
                    los_from[nn] = p_node
                    los_val[nn] = los
            if los:
                cand = g[p_node] + hypot_py(px - qx, py - qy)
                par = p_node
            elif segment_valid_sat(blocked, sat, s, c, tol, hx, hy, qx, qy):
                cand = g_s + hypot_py(hx - qx, hy - qy)
                par = node
            else:
                continue
            if cand < g[nn] - 1e-12:
                g[nn] = cand
                parent[nn] = par
                if size == cap:  # grow the heap
                    cap *= 2
                    hf2, hg2, hv2 = np.empty(cap), np.empty(cap), np.empty(cap, dtype=np.int64)
                    hf2[:size], hg2[:size], hv2[:size] = hf[:size], hg[:size], hv[:size]
                    hf, hg, hv = hf2, hg2, hv2
                j = size  # push and sift up
                if np.isnan(h_to_goal[nn]):
                    h_to_goal[nn] = hypot_py(qx - gx, qy - gy)
                hf[j] = cand + h_to_goal[nn]
                hg[j] = cand
                hv[j] = nn
                size += 1
                while j > 0:
                    p = (j - 1) // 2
                    if not _before(hf, hg, hv, j, p):
                        break
                    _swap(hf, hg, hv, j, p)
                    j = p
    if not found:
        return np.empty(0, dtype=np.int64)
    return trace_parents(parent, start, goal)


class ThetaStar:
    """Any-angle A* on cell centres with exact line of sight at the clearance."""

    name = "thetastar"

    def warm_up(self, problem: Problem) -> None:
        warm_up_kernels()
        warm_up_theta()

    def plan(self, problem: Problem, rng: np.random.Generator) -> Path:
        k = coarsening(problem) if problem.start_cell != problem.goal_cell else 1
        if k > 1:  # a large fine map: the coarse search, then the fine polish (module docstring)
            pts = coarse_path(problem, k)
            if pts is not None:
                return Path(pts)
        return Path(fine_path(problem))


def fine_path(problem: Problem) -> np.ndarray:
    """Theta*'s waypoints on the problem's own grid, start and goal included."""
    grid, col = problem.grid, problem.collision
    start, goal = np.array(problem.start), np.array(problem.goal)
    (si, sj), (gi, gj) = problem.start_cell, problem.goal_cell
    if (si, sj) == (gi, gj):  # one cell holds both: the direct segment, else via its centre
        centre = np.array(grid.cell_centre(si, sj))
        for pts in ([start, goal], [start, centre, goal]):
            if col.path_valid(np.array(pts)):
                return np.array(pts)
        raise NoPathFound(f"thetastar: no valid path from {problem.start} to {problem.goal} in one cell")
    usable = centres_valid(problem.collision) & ~grid.blocked
    blocked, s, c, tol = col.arrays
    h = grid.height
    sat = summed_area(blocked, np.int64)
    first, last = (si - 1) * h + (sj - 1), (gi - 1) * h + (gj - 1)
    codes = _search(usable, blocked, sat, s, c, tol, STEPS, first, last, start, goal)
    if len(codes) == 0:
        raise NoPathFound(
            f"thetastar: no valid path from {problem.start} to {problem.goal} at clearance "
            f"{problem.clearance_m:g} m"
        )
    pts = np.stack([(codes // h + 0.5) * s, (codes % h + 0.5) * s], axis=1)
    pts[0], pts[-1] = start, goal
    return pts


def coarse_path(problem: Problem, k: int) -> np.ndarray | None:
    """Theta* on the k-times coarser grid (`planner.search.coarse`), joined to the exact start and
    goal, checked by the fine kernel and polished on the fine grid (`planner.search.polish`, k
    cells around each vertex); None when the coarse grid has no route or the check fails."""
    coarse = coarse_problem(problem, k)
    if coarse is None:
        return None
    try:
        route = fine_path(coarse.problem)
    except NoPathFound:  # a corridor the coarsening closed
        return None
    pts = fine_route(problem, coarse, route)
    if pts is None:
        return None
    arrays = problem.collision.arrays
    out = polish(pts, arrays, summed_area(arrays[0], np.int64), k)
    return out if problem.collision.path_valid(out) else pts


_WARM = False


def warm_up_theta() -> None:
    """Compile (or load from cache) the search once per process, outside timed calls."""
    global _WARM
    if _WARM:
        return
    from worlds.grid import Grid

    blocked = np.zeros((5, 5), dtype=bool)
    blocked[2, 1:4] = True
    problem = Problem.from_cells(Grid(blocked), (1, 1), (5, 5), 0.25)
    ThetaStar().plan(problem, np.random.default_rng(0))
    big = Problem.from_cells(Grid(np.kron(blocked, np.ones((2, 2), dtype=bool))), (1, 1), (10, 10), 0.25)
    coarse_path(big, 2)  # the large-map branch: coarsening, anchors, polish
    _WARM = True
