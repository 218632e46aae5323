"""Which points might a point see? A cheap superset of the exact kernel's line of sight.

The corner-graph search needs, for each vertex it expands, the vertices it can see. Testing
every pair with the exact kernel costs a walk along each segment; this module instead sweeps
the grid once outward from the vertex and returns every point it cannot rule out. The exact
kernel then decides each pair the search actually uses (`planner.reference.cornergraph`).

The sweep works per octant, column by column away from the origin, keeping the set of slopes
(dy/dx in the octant's frame, 0..1) not yet shadowed:

      slope 1 /                  column k is [p_lo, p_hi] away from the origin o;
            /  ####              a blocked cell in it shadows, for every later column,
           /   ####  shadow      the open slope range of its occluder; points in free
        o ------------- slope 0  cells of column k are kept when their slope lies in a
          p_lo  p_hi             slope interval still open when the sweep reaches k.

The occluder of a blocked cell is a subset of its grown obstacle: the cell's own column
extent along the sweep axis, grown by the clearance across it, and shrunk by `DELTA_M` on
every side. A segment the kernel accepts stays out of every grown cell (up to its 1e-9 m
tolerance, far below `DELTA_M`), so its direction is never inside an occluder's open range:
the result is a superset of the points the kernel lets the origin see. The sweep ignores
seams, the map border and the origin's own partial column; the kernel catches those.
"""

from __future__ import annotations

import math

import numpy as np

from planner.geometry.jit import njit

DELTA_M = 1e-7  # occluders are shrunk by this much [m]; >> the kernel's 1e-9 m tolerance
_EPS = 1e-12  # slack on slope comparisons of kept points
_LINE_EPS = 1e-9  # a point this close to a grid line (in cells) is registered on both sides
STACK = 4096  # open slope intervals a sweep holds at once before it starts merging them


@njit(cache=True)
def register_points(blocked, s, pts):
    """CSR (ptr, idx) from cells (row * W + column) to the points in each free closed cell.

    A point on a grid line or vertex belongs to every free cell around it (up to four).
    """
    h, w = blocked.shape
    n = pts.shape[0]
    cells = np.full((n, 4), -1, dtype=np.int64)
    count = np.zeros(h * w + 1, dtype=np.int64)
    for t in range(n):
        xs = pts[t, 0] / s
        ys = pts[t, 1] / s
        qa = int(math.floor(xs + _LINE_EPS))
        ra = int(math.floor(ys + _LINE_EPS))
        k = 0
        for dq in range(2):
            if dq == 1 and abs(xs - qa) > _LINE_EPS:
                continue
            q = qa - dq
            for dr in range(2):
                if dr == 1 and abs(ys - ra) > _LINE_EPS:
                    continue
                r = ra - dr
                if 0 <= q < w and 0 <= r < h and not blocked[r, q]:
                    cells[t, k] = r * w + q
                    count[r * w + q + 1] += 1
                    k += 1
    for i in range(h * w):
        count[i + 1] += count[i]
    fill = count[:-1].copy()
    idx = np.empty(count[-1], dtype=np.int64)
    for t in range(n):
        for m in range(4):
            cell = cells[t, m]
            if cell >= 0:
                idx[fill[cell]] = t
                fill[cell] += 1
    return count, idx


@njit(cache=True, inline="always")
def _local(pts, t, swap, ps, qs, p0, q0):
    """Point t in the octant's frame: (distance along the sweep axis, across it)."""
    if swap:
        return ps * (pts[t, 1] - p0), qs * (pts[t, 0] - q0)
    return ps * (pts[t, 0] - p0), qs * (pts[t, 1] - q0)


@njit(cache=True)
def _runs(lines, step, holds):
    """run[k, j]: how many sweep columns from k on (in direction `step`) keep lines[., j] as at
    k and hold no registered point; 0 where cell (k, j) holds a point (`holds[k, j]`, in the
    layout of `lines`, so both are read in memory order).

    A stretch of such columns shadows exactly what one column from its near edge to its far
    edge shadows (each blocked row's slope range only widens toward the near edge and toward
    the far edge), so `_octant` crosses it in one step.
    """
    n_p, n_q = lines.shape
    run = np.empty((n_p, n_q), dtype=np.int32)
    for kk in range(n_p):
        k = n_p - 1 - kk if step > 0 else kk
        for j in range(n_q):
            if holds[k, j]:
                run[k, j] = 0
                continue
            nk = k + step
            if 0 <= nk < n_p and run[nk, j] > 0 and lines[nk, j] == lines[k, j]:
                run[k, j] = run[nk, j] + 1
            else:
                run[k, j] = 1
    return run


@njit(cache=True, inline="always")
def _rows(a, b, pl, ph, qs, q0, c, inv_s, n_q):
    """Cross rows a slope interval [a, b] meets between depths pl and ph, grown by c."""
    if qs > 0:
        lo_q, hi_q = q0 + a * pl, q0 + b * ph
    else:
        lo_q, hi_q = q0 - b * ph, q0 - a * pl
    jlo = max(int(math.floor((lo_q - c) * inv_s - _LINE_EPS)), 0)
    jhi = min(int(math.floor((hi_q + c) * inv_s + _LINE_EPS)), n_q - 1)
    return jlo, jhi


@njit(cache=True, inline="always")
def _push(stack, top, k, a, b, step):
    """Push an open interval [a, b] to sweep from column k; when full, widen the top entry to
    cover it too (from the earlier column), which only adds points."""
    if top < stack.shape[0]:
        stack[top, 0] = k
        stack[top, 1] = a
        stack[top, 2] = b
        return top + 1
    t = top - 1
    stack[t, 0] = min(stack[t, 0] * step, k * step) * step
    stack[t, 1] = min(stack[t, 1], a)
    stack[t, 2] = max(stack[t, 2], b)
    return top


@njit(cache=True)
def _octant(lines, run, w, swap, ps, qs, p0, q0, s, c, pts, reg_ptr, reg_idx, v, stamp, mark, out, nout,
            stack, max_depth):
    """Sweep one octant, no deeper than `max_depth` along it; `lines[k, j]` is blocked at sweep
    column k, cross row j."""
    n_p, n_q = lines.shape
    inv_s = 1.0 / s
    step = 1 if ps > 0 else -1
    kf = int(math.floor(p0 * inv_s))
    on_line = kf * s == p0
    if not on_line and 0 <= kf < n_p:  # the origin's own partial column: nothing shadows
        ph = (kf + 1) * s - p0 if ps > 0 else p0 - kf * s
        if qs > 0:
            jlo, jhi = int(math.floor(q0 * inv_s)) - 1, int(math.floor((q0 + ph) * inv_s)) + 1
        else:
            jlo, jhi = int(math.floor((q0 - ph) * inv_s)) - 1, int(math.floor(q0 * inv_s)) + 1
        for j in range(max(jlo, 0), min(jhi, n_q - 1) + 1):
            cell = (j * w + kf) if not swap else (kf * w + j)
            for e in range(reg_ptr[cell], reg_ptr[cell + 1]):
                t = reg_idx[e]
                if mark[t] == stamp or t == v:
                    continue
                pt, qt = _local(pts, t, swap, ps, qs, p0, q0)
                if pt >= 0.0 and -_EPS <= qt <= pt + _EPS:
                    mark[t] = stamp
                    out[nout] = t
                    nout += 1
    k0 = (kf if on_line else kf + 1) if ps > 0 else kf - 1
    top = _push(stack, 0, k0, 0.0, 1.0, step)
    while top > 0:
        top -= 1
        k = int(stack[top, 0])
        a = stack[top, 1]
        b = stack[top, 2]
        if not (0 <= k < n_p):
            continue
        pl = k * s - p0 if ps > 0 else p0 - (k + 1) * s
        if pl > max_depth:
            continue
        jlo, jhi = _rows(a, b, pl, pl + s, qs, q0, c, inv_s, n_q)
        span = n_p
        for j in range(jlo, jhi + 1):
            span = min(span, run[k, j])
        while span >= 2:  # a wider stretch may meet more rows: shrink until consistent
            jlo2, jhi2 = _rows(a, b, pl, pl + span * s, qs, q0, c, inv_s, n_q)
            shorter = span
            for j in range(jlo2, jhi2 + 1):
                shorter = min(shorter, run[k, j])
            if shorter == span:
                jlo, jhi = jlo2, jhi2
                break
            span = shorter
        depth = max(span, 1)
        ph = pl + depth * s
        ip1 = 1.0 / (pl + DELTA_M)
        ip2 = 1.0 / (ph - DELTA_M)
        row = lines[k]
        cur = a  # slopes below `cur` in [a, b] are shadowed by this stretch already
        nxt = k + depth * step
        for jj in range(jhi - jlo + 1):
            j = jlo + jj if qs > 0 else jhi - jj  # ascending across the octant
            if row[j]:
                if qs > 0:
                    q1 = j * s - c + DELTA_M - q0
                else:
                    q1 = q0 - (j + 1) * s - c + DELTA_M
                q2 = q1 + s + 2.0 * c - 2.0 * DELTA_M
                lo = min(q1 * ip1, q1 * ip2)
                if lo > cur:
                    top_b = lo if lo < b else b
                    if top_b > cur:
                        top = _push(stack, top, nxt, cur, top_b, step)
                hi = max(q2 * ip1, q2 * ip2)
                if hi > cur:
                    cur = hi
                    if cur >= b:
                        break
            elif span == 0:  # a single column holding points: keep the ones in [a, b]
                cell = (j * w + k) if not swap else (k * w + j)
                for e in range(reg_ptr[cell], reg_ptr[cell + 1]):
                    t = reg_idx[e]
                    if mark[t] == stamp or t == v:
                        continue
                    pt, qt = _local(pts, t, swap, ps, qs, p0, q0)
                    if pt >= 0.0 and a * pt - _EPS <= qt <= b * pt + _EPS:
                        mark[t] = stamp
                        out[nout] = t
                        nout += 1
        if b > cur:
            top = _push(stack, top, nxt, cur, b, step)
    return nout


@njit(cache=True)
def might_see(blocked, blocked_t, run_xf, run_xb, run_yf, run_yb, s, c, pts, reg_ptr, reg_idx, v, stamp, mark,
              out, stack, gx, gy, reach):
    """Write to `out` the indices of every point that pts[v] might see; returns their count.

    `blocked_t` is `blocked.T` (contiguous), `run_xf, run_xb, run_yf, run_yb` the four `_runs`
    tables (x forward, x backward, y forward, y backward; four arrays, not a tuple, so the call
    has argument types the ahead-of-time module lists), `reg_ptr, reg_idx` come from
    `register_points`, `mark` is a per-point scratch array (a point is reported once per
    distinct `stamp`) and `stack` a (k, 3) scratch array. Only points t with |v t| + |t g| <=
    `reach` for the point g = (gx, gy) are wanted (inf: all): a sweep along an axis stops where
    even the distance along that axis exceeds it. Never misses a wanted point the exact kernel
    lets pts[v] see (module docstring); may report some it does not.
    """
    w = blocked.shape[1]
    x0 = pts[v, 0]
    y0 = pts[v, 1]
    nout = 0
    for octant in range(8):
        ps = 1.0 if octant % 2 == 0 else -1.0
        qs = 1.0 if (octant // 2) % 2 == 0 else -1.0
        # |v t| + |t g| >= p + |p - p_g| >= 2 p - p_g at depth p along the sweep axis
        p_g = ps * ((gy - y0) if octant >= 4 else (gx - x0))
        max_depth = 0.5 * (reach + p_g)
        if octant >= 4:  # sweep along y
            run = run_yf if octant % 2 == 0 else run_yb
            nout = _octant(blocked, run, w, True, ps, qs, y0, x0, s, c, pts, reg_ptr,
                           reg_idx, v, stamp, mark, out, nout, stack, max_depth)
        else:  # sweep along x
            run = run_xf if octant % 2 == 0 else run_xb
            nout = _octant(blocked_t, run, w, False, ps, qs, x0, y0, s, c, pts, reg_ptr,
                           reg_idx, v, stamp, mark, out, nout, stack, max_depth)
    return nout


@njit(cache=True)
def run_tables(blocked, blocked_t, reg_ptr):
    """The four `_runs` tables `might_see` takes."""
    h, w = blocked.shape
    holds = np.empty((h, w), dtype=np.bool_)  # cell (r, q) holds a registered point
    holds_t = np.empty((w, h), dtype=np.bool_)
    for r in range(h):
        for q in range(w):
            cell = r * w + q
            holds[r, q] = reg_ptr[cell + 1] > reg_ptr[cell]
    for q in range(w):
        for r in range(h):
            holds_t[q, r] = holds[r, q]
    return (
        _runs(blocked_t, 1, holds_t),
        _runs(blocked_t, -1, holds_t),
        _runs(blocked, 1, holds),
        _runs(blocked, -1, holds),
    )


class Sightlines:
    """`might_see` bound to one grid, clearance and point set, with its scratch arrays."""

    def __init__(self, blocked: np.ndarray, cell_size_m: float, clearance_m: float, points: np.ndarray):
        self.blocked = np.ascontiguousarray(blocked, dtype=np.bool_)
        self.blocked_t = np.ascontiguousarray(self.blocked.T)
        self.s = float(cell_size_m)
        self.c = float(clearance_m)
        self.points = np.ascontiguousarray(points, dtype=np.float64)
        self.reg_ptr, self.reg_idx = register_points(self.blocked, self.s, self.points)
        self.runs = run_tables(self.blocked, self.blocked_t, self.reg_ptr)
        n = len(self.points)
        self._mark = np.full(n, -1, dtype=np.int64)
        self._out = np.empty(n, dtype=np.int64)
        self._stack = np.empty((STACK, 3))
        self._stamp = 0

    def of(self, v: int, goal: tuple[float, float] = (0.0, 0.0), reach: float = np.inf) -> np.ndarray:
        """Indices of the points pts[v] might see (a superset of what the kernel accepts),
        among those t with |v t| + |t goal| <= reach."""
        self._stamp += 1
        m = might_see(self.blocked, self.blocked_t, *self.runs, self.s, self.c, self.points, self.reg_ptr,
                      self.reg_idx, v, self._stamp, self._mark, self._out, self._stack, float(goal[0]),
                      float(goal[1]), float(reach))
        return self._out[:m].copy()
