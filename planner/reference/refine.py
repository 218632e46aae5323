"""Refinement of a valid path: bends moved off the corners, nodes merged or deleted.

The corner graph only bends at grown-cell corners. With a pause per node, a bend in free
space can do better: one free bend can replace two corner bends, and a bend the corners force
to one side can slide to a shorter place. Starting from a valid path, `refine` makes only moves
that keep every segment valid for the exact kernel and strictly lower the problem's cost:

    delete   a - k - b   ->  a - b          when a sees b
    merge    a - k - k' - b  ->  a - p - b  p where the lines a k and b k' meet (or k, k',
                                            their midpoint, or the cheapest valid grown-cell
                                            corner around the four: a free bend may lie on
                                            another side of an obstacle), then polished
    move     a - k - b   ->  a - k' - b     compass search: try k +- step along the axes and
                                            diagonals, halve the step when nothing helps,
                                            give up after 12 idle halvings

                 k ____ k'                         p
         a _____/        \\____ b    ->    a _____/ \\_____ b      (merge: one node less)

and repeats the three passes until a pass changes nothing. Deterministic, never worse than
its input, and a local method: it finds what these moves reach, not a global optimum.
"""

from __future__ import annotations

import math

import numpy as np

from planner.geometry.clearcells import point_deep, sat_table, tables
from planner.geometry.collision import segment_valid_sat
from planner.geometry.jit import njit
from planner.motion import rest_to_rest_duration_s, turn_duration_s
from planner.problem import Path, Problem

MODE_EQ33, MODE_EXECUTED = 1, 2
MIN_STEP_CELLS = 1e-10  # the compass search stops below this step [cells]
MAX_IDLE_HALVINGS = 12  # ... or after this many halvings in a row that found no move (a taut corner)
_GAIN = 1e-12  # a move must lower the cost by more than this [s]
# unit compass directions: axes then diagonals
_DIRS = np.array(
    [[1, 0], [-1, 0], [0, 1], [0, -1], [1, 1], [1, -1], [-1, 1], [-1, -1]], dtype=np.float64
) / np.array([[1.0], [1.0], [1.0], [1.0], [math.sqrt(2)], [math.sqrt(2)], [math.sqrt(2)], [math.sqrt(2)]])


@njit(cache=True, inline="always")
def _drive(length, mode, lim):
    if mode == MODE_EXECUTED:
        return rest_to_rest_duration_s(length, lim[0], lim[1], lim[2])
    return length / lim[0]


@njit(cache=True, inline="always")
def _turn_cost(ax, ay, bx, by, mode, lim):
    """Cost of turning from direction a to direction b (0 if either has no length)."""
    if (ax == 0.0 and ay == 0.0) or (bx == 0.0 and by == 0.0):
        return 0.0
    turn = abs(math.atan2(ax * by - ay * bx, ax * bx + ay * by))
    if mode == MODE_EXECUTED:
        return turn_duration_s(turn, lim[3], lim[4], lim[5])
    return turn / lim[3]


@njit(cache=True)
def path_cost(p, n, mode, lim):
    """The objective's time of the polyline p[:n] (Eq. 33 or executed, `planner.motion`)."""
    total = n * lim[6]
    for i in range(n - 1):
        total += _drive(math.hypot(p[i + 1, 0] - p[i, 0], p[i + 1, 1] - p[i, 1]), mode, lim)
    for i in range(1, n - 1):
        total += _turn_cost(p[i, 0] - p[i - 1, 0], p[i, 1] - p[i - 1, 1], p[i + 1, 0] - p[i, 0],
                            p[i + 1, 1] - p[i, 1], mode, lim)
    return total


@njit(cache=True)
def _near_cost(p, n, k, x, y, mode, lim):
    """Cost of the parts of p[:n] that depend on node k when it sits at (x, y): its two
    drives and the turns at k - 1, k and k + 1."""
    ax, ay = p[k - 1, 0], p[k - 1, 1]
    bx, by = p[k + 1, 0], p[k + 1, 1]
    total = _drive(math.hypot(x - ax, y - ay), mode, lim) + _drive(math.hypot(bx - x, by - y), mode, lim)
    total += _turn_cost(x - ax, y - ay, bx - x, by - y, mode, lim)
    if k >= 2:
        total += _turn_cost(ax - p[k - 2, 0], ay - p[k - 2, 1], x - ax, y - ay, mode, lim)
    if k + 2 < n:
        total += _turn_cost(bx - x, by - y, p[k + 2, 0] - bx, p[k + 2, 1] - by, mode, lim)
    return total


@njit(cache=True)
def _merge_local(p, n, k, x, y, mode, lim):
    """Cost of the parts of a - (x, y) - b, a = p[k - 1], b = p[k + 2], that depend on the
    merged node: its two drives and the turns at a, at it and at b."""
    ax, ay = p[k - 1, 0], p[k - 1, 1]
    bx, by = p[k + 2, 0], p[k + 2, 1]
    total = _drive(math.hypot(x - ax, y - ay), mode, lim) + _drive(math.hypot(bx - x, by - y), mode, lim)
    total += _turn_cost(x - ax, y - ay, bx - x, by - y, mode, lim)
    if k - 2 >= 0:
        total += _turn_cost(ax - p[k - 2, 0], ay - p[k - 2, 1], x - ax, y - ay, mode, lim)
    if k + 3 < n:
        total += _turn_cost(bx - x, by - y, p[k + 3, 0] - bx, p[k + 3, 1] - by, mode, lim)
    return total


MAX_LATTICE_AXIS = 48  # grown-cell corner lines per axis a merge window samples at most


@njit(cache=True)
def _axis_lattice(lo, hi, s, c):
    """Grown-cell corner coordinates k s -+ c in [lo, hi], thinned to MAX_LATTICE_AXIS."""
    first = int(math.floor(lo / s))
    last = int(math.ceil(hi / s))
    vals = np.empty(2 * (last - first + 1), dtype=np.float64)
    m = 0
    for i in range(first, last + 1):
        for v in (i * s - c, i * s + c):
            if lo <= v <= hi and (m == 0 or v != vals[m - 1]):
                vals[m] = v
                m += 1
    stride = max(1, (m + MAX_LATTICE_AXIS - 1) // MAX_LATTICE_AXIS)
    return vals[:m:stride]


@njit(cache=True)
def _lattice_merge(p, n, k, blocked, sat, deep, s, c, tol, mode, lim):
    """The cheapest grown-cell corner q around a, k, k', b with a - q - b valid, or NaNs."""
    lo_x = min(p[k - 1, 0], p[k, 0], p[k + 1, 0], p[k + 2, 0]) - s
    hi_x = max(p[k - 1, 0], p[k, 0], p[k + 1, 0], p[k + 2, 0]) + s
    lo_y = min(p[k - 1, 1], p[k, 1], p[k + 1, 1], p[k + 2, 1]) - s
    hi_y = max(p[k - 1, 1], p[k, 1], p[k + 1, 1], p[k + 2, 1]) + s
    xs = _axis_lattice(lo_x, hi_x, s, c)
    ys = _axis_lattice(lo_y, hi_y, s, c)
    cost = np.empty(xs.shape[0] * ys.shape[0])
    for i in range(xs.shape[0]):
        for j in range(ys.shape[0]):
            cost[i * ys.shape[0] + j] = _merge_local(p, n, k, xs[i], ys[j], mode, lim)
    ax, ay = p[k - 1, 0], p[k - 1, 1]
    bx, by = p[k + 2, 0], p[k + 2, 1]
    for q in np.argsort(cost):  # the first valid one in cost order
        qx, qy = xs[q // ys.shape[0]], ys[q % ys.shape[0]]
        # Most candidates are invalid (the window straddles an obstacle): rule them out by
        # the deep cells first, which only ever rejects what the kernel would reject.
        if point_deep(deep, s, qx, qy) or _crosses_deep(deep, s, ax, ay, qx, qy) or _crosses_deep(
            deep, s, qx, qy, bx, by
        ):
            continue
        if (_ok(blocked, sat, deep, s, c, tol, ax, ay, qx, qy)
                and _ok(blocked, sat, deep, s, c, tol, qx, qy, bx, by)):
            return qx, qy
    return math.nan, math.nan


@njit(cache=True, inline="always")
def _ok(blocked, sat, deep, s, c, tol, ax, ay, bx, by):
    """The exact kernel's answer, by the variant that skips blocked-free stretches with the
    summed-area table `sat` (`segment_valid_sat`). The clear-cell walk and the deep sampling
    of `planner.geometry.clearcells.segment_valid_quick` cost more than they save here: the
    refinement's segments graze obstacles, where neither certificate settles them."""
    return segment_valid_sat(blocked, sat, s, c, tol, ax, ay, bx, by)


DEEP_STEP_CELLS = 4.0  # spacing of `_crosses_deep`'s samples [cells]


@njit(cache=True)
def _crosses_deep(deep, s, x0, y0, x1, y1):
    """True only when the segment is certainly invalid: one of its points, sampled every
    DEEP_STEP_CELLS cells strictly between the ends, lies in a deep cell (no point of a deep
    cell is valid, `planner.geometry.clearcells`). Any spacing is sound; 4 cells is well
    inside the deep core of a grown wall (2 floor(c / s) - 1 cells thick), so a segment that
    crosses one is caught at a quarter of `segment_deep`'s reads. False says nothing."""
    dx = x1 - x0
    dy = y1 - y0
    n = int(math.hypot(dx, dy) / (DEEP_STEP_CELLS * s)) + 1
    for i in range(1, n):
        t = i / n
        if point_deep(deep, s, x0 + t * dx, y0 + t * dy):
            return True
    return False


@njit(cache=True)
def _polish(p, n, k, blocked, sat, deep, s, c, tol, mode, lim, dirs, step, min_step):
    """Compass search on node k (its segments stay valid); True if it moved.

    Besides the eight compass directions it tries sliding k along each of its two segments:
    a segment that grazes a corner, or passes exactly between two diagonal cells, stays valid
    only along its own line.
    """
    moved = False
    x, y = p[k, 0], p[k, 1]
    cur = _near_cost(p, n, k, x, y, mode, lim)
    ax, ay = p[k - 1, 0], p[k - 1, 1]
    bx, by = p[k + 1, 0], p[k + 1, 1]
    nd = dirs.shape[0]
    idle = 0  # halvings in a row without a move
    while step >= min_step and idle < MAX_IDLE_HALVINGS:
        better = False
        for d in range(nd + 4):
            if d < nd:
                ux, uy = dirs[d, 0], dirs[d, 1]
            else:  # along a -> k (d = nd, nd + 1) or k -> b, both ways
                ex, ey = (x - ax, y - ay) if d < nd + 2 else (bx - x, by - y)
                norm = math.hypot(ex, ey)
                if norm == 0.0:
                    continue
                sign = 1.0 if d % 2 == 0 else -1.0
                ux, uy = sign * ex / norm, sign * ey / norm
            qx = x + step * ux
            qy = y + step * uy
            cost = _near_cost(p, n, k, qx, qy, mode, lim)
            if cost < cur - _GAIN and _ok(blocked, sat, deep, s, c, tol, ax, ay, qx, qy) and _ok(
                blocked, sat, deep, s, c, tol, qx, qy, bx, by
            ):
                x, y, cur = qx, qy, cost
                p[k, 0], p[k, 1] = x, y
                better = moved = True
                break
        if not better:
            step *= 0.5
            idle += 1
        else:
            idle = 0
    return moved


@njit(cache=True)
def _delete(p, n, k):
    for i in range(k, n - 1):
        p[i, 0], p[i, 1] = p[i + 1, 0], p[i + 1, 1]
    return n - 1


@njit(cache=True)
def _drop(p, touched, n, k, now):
    """Delete node k of p[:n] (and its entry of `touched`); its neighbours changed `now`."""
    for i in range(k, n - 1):
        touched[i] = touched[i + 1]
    touched[k - 1] = touched[k] = now
    return _delete(p, n, k)


@njit(cache=True, inline="always")
def _stale(touched, n, lo, hi, since):
    """Did any node in [lo, hi] (clipped to the path) change in pass `since` or later?"""
    for i in range(max(lo, 0), min(hi, n - 1) + 1):
        if touched[i] >= since:
            return True
    return False


@njit(cache=True)
def _refine(p, blocked, sat, deep, s, c, tol, mode, lim, dirs, max_passes):
    """Refine the polyline p (modified in place); returns the new node count.

    A move is retried only when a node its cost depends on (two either side) changed since
    the move was last tried: `touched[i]` is the last pass that changed node i.
    """
    n = p.shape[0]
    step0 = 0.25 * s
    min_step = MIN_STEP_CELLS * s
    trial = np.empty_like(p)
    touched = np.zeros(n, dtype=np.int64)
    for now in range(max_passes):
        since = now - 1  # what changed in the last pass or this one
        changed = False
        # delete: a - k - b -> a - b
        k = 1
        while k < n - 1:
            if _stale(touched, n, k - 2, k + 2, since) and _ok(
                blocked, sat, deep, s, c, tol, p[k - 1, 0], p[k - 1, 1], p[k + 1, 0], p[k + 1, 1]
            ):
                trial[:n] = p[:n]
                m = _delete(trial, n, k)
                if path_cost(trial, m, mode, lim) < path_cost(p, n, mode, lim) - _GAIN:
                    n = _drop(p, touched, n, k, now)
                    changed = True
                    k = max(k - 1, 1)
                    continue
            k += 1
        # merge: a - k - k' - b -> a - q - b
        k = 1
        while k + 2 < n:
            if not _stale(touched, n, k - 2, k + 3, since):
                k += 1
                continue
            ax, ay = p[k - 1, 0], p[k - 1, 1]
            bx, by = p[k + 2, 0], p[k + 2, 1]
            base = path_cost(p, n, mode, lim)
            best = base - _GAIN
            best_x = best_y = 0.0
            for cand in range(5):
                if cand == 0:  # where the lines a -> k and b -> k' meet beyond both nodes
                    ux, uy = p[k, 0] - ax, p[k, 1] - ay
                    vx, vy = p[k + 1, 0] - bx, p[k + 1, 1] - by
                    den = ux * vy - uy * vx
                    if den == 0.0:
                        continue
                    t = ((bx - ax) * vy - (by - ay) * vx) / den
                    u = ((bx - ax) * uy - (by - ay) * ux) / den
                    if t < 1.0 or u < 1.0:
                        continue
                    qx, qy = ax + t * ux, ay + t * uy
                elif cand == 1:
                    qx, qy = p[k, 0], p[k, 1]
                elif cand == 2:
                    qx, qy = p[k + 1, 0], p[k + 1, 1]
                elif cand == 3:
                    qx, qy = 0.5 * (p[k, 0] + p[k + 1, 0]), 0.5 * (p[k, 1] + p[k + 1, 1])
                else:  # the cheapest valid grown-cell corner around the window
                    qx, qy = _lattice_merge(p, n, k, blocked, sat, deep, s, c, tol, mode, lim)
                    if qx != qx:  # NaN: none valid
                        continue
                if not (_ok(blocked, sat, deep, s, c, tol, ax, ay, qx, qy)
                        and _ok(blocked, sat, deep, s, c, tol, qx, qy, bx, by)):
                    continue
                trial[:n] = p[:n]
                m = _delete(trial, n, k + 1)
                trial[k, 0], trial[k, 1] = qx, qy
                _polish(trial, m, k, blocked, sat, deep, s, c, tol, mode, lim, dirs, step0, min_step)
                cost = path_cost(trial, m, mode, lim)
                if cost < best:
                    best, best_x, best_y = cost, trial[k, 0], trial[k, 1]
            if best < base - _GAIN:
                n = _drop(p, touched, n, k + 1, now)
                p[k, 0], p[k, 1] = best_x, best_y
                changed = True
                continue
            k += 1
        # move each bend
        for k in range(1, n - 1):
            if _stale(touched, n, k - 2, k + 2, since) and _polish(
                p, n, k, blocked, sat, deep, s, c, tol, mode, lim, dirs, step0, min_step
            ):
                touched[k] = now
                changed = True
        if not changed:
            break
    return n


def _without_repeats(p: np.ndarray) -> np.ndarray:
    """p without a node that repeats its predecessor: a zero-length segment has no heading, so
    the metrics would charge the turn there nothing (a merge can land a node on its neighbour)."""
    out = [p[0]]
    for q in p[1:]:
        if np.any(q != out[-1]):
            out.append(q)
    out[-1] = p[-1]
    if len(out) == 1:
        out.append(p[-1])
    return np.array(out)


def refine(problem: Problem, path: Path, max_passes: int = 8) -> Path:
    """`path` with the moves of the module docstring applied while they lower
    `problem.cost_s`; every segment of the result is valid for the exact kernel."""
    if problem.objective not in ("eq33", "executed"):
        raise ValueError(f"unknown objective {problem.objective!r}")
    mode = MODE_EXECUTED if problem.objective == "executed" else MODE_EQ33
    p = np.array(path.waypoints, dtype=np.float64)
    if len(p) <= 2:
        return path
    blocked, s, c, tol = problem.collision.arrays
    deep = tables(problem.collision)[1]
    sat = sat_table(problem.collision)
    n = _refine(p, blocked, sat, deep, s, c, tol, mode, problem.limits.as_array(), _DIRS, max_passes)
    out = Path(_without_repeats(p[:n]))
    # The compiled cost and `cost_s` round differently: keep the input unless it truly gained.
    return out if problem.cost_s(out) < problem.cost_s(path) else path


def warm_up() -> None:
    """Compile (or load from numba's cache) the refinement for both objectives."""
    from worlds.grid import Grid

    blocked = np.zeros((3, 5), dtype=bool)
    blocked[1, 2] = True
    for objective in ("eq33", "executed"):
        problem = Problem.from_cells(Grid(blocked), (1, 1), (5, 3), 0.0, objective=objective)
        refine(problem, Path(np.array([problem.start, [2.0, 1.0], [3.0, 1.0], problem.goal])))
