"""Distance to the goal over the grid's cells: a guide for a quick first corner path.

A backward Dijkstra from the goal's cell over free cells, 8-connected (1 and sqrt 2 cells, no
corner cutting, as `planner.search.astar`), gives every cell its grid distance to the goal. Unlike the
straight-line distance it knows which way round the obstacles lie, so a search ordered by it
heads down the right aisles at once. It is not a lower bound of the any-angle distance (a
diagonal grid path is up to 8 % longer than the straight line), so it only orders the search
that finds a first path; the exact search keeps the straight-line heuristic.

    point_distances(field, ...) for a point p: min over the free cells c around p of
                                field[c] + |p - centre(c)|   (inf where no free cell is near)
"""

from __future__ import annotations

import math

import numpy as np

from planner.geometry.jit import njit


@njit(cache=True)
def _grown(a, cap):
    out = np.empty(cap, dtype=a.dtype)
    out[: a.shape[0]] = a
    return out


@njit(cache=True)
def cell_field(blocked, goal_row, goal_col):
    """(H * W,) grid distance [cells] from cell (goal_row, goal_col) to every cell; inf where
    no 8-connected free path leads (row-major, blocked[row, col])."""
    h, w = blocked.shape
    dist = np.full(h * w, np.inf)
    cap = h * w + 8  # grows if a cell is queued more than once on average
    heap_d = np.empty(cap)
    heap_c = np.empty(cap, dtype=np.int64)
    src = goal_row * w + goal_col
    dist[src] = 0.0
    heap_d[0] = 0.0
    heap_c[0] = src
    n = 1
    diag = math.sqrt(2.0)
    while n > 0:
        d, cell = heap_d[0], heap_c[0]
        n -= 1
        if n > 0:  # sift the last entry down from the root
            ld, lc = heap_d[n], heap_c[n]
            i = 0
            while True:
                ch = 2 * i + 1
                if ch >= n:
                    break
                if ch + 1 < n and heap_d[ch + 1] < heap_d[ch]:
                    ch += 1
                if heap_d[ch] >= ld:
                    break
                heap_d[i], heap_c[i] = heap_d[ch], heap_c[ch]
                i = ch
            heap_d[i], heap_c[i] = ld, lc
        if d > dist[cell]:
            continue
        r, q = cell // w, cell % w
        for dr in range(-1, 2):
            for dq in range(-1, 2):
                rr, qq = r + dr, q + dq
                if (dr == 0 and dq == 0) or not (0 <= rr < h and 0 <= qq < w) or blocked[rr, qq]:
                    continue
                if dr != 0 and dq != 0 and (blocked[r, qq] or blocked[rr, q]):
                    continue  # no corner cutting
                nd = d + (diag if dr != 0 and dq != 0 else 1.0)
                if nd < dist[rr * w + qq]:
                    dist[rr * w + qq] = nd
                    if n == cap:
                        cap *= 2
                        heap_d = _grown(heap_d, cap)
                        heap_c = _grown(heap_c, cap)
                    i = n  # sift up
                    n += 1
                    while i > 0:
                        up = (i - 1) >> 1
                        if heap_d[up] <= nd:
                            break
                        heap_d[i], heap_c[i] = heap_d[up], heap_c[up]
                        i = up
                    heap_d[i], heap_c[i] = nd, rr * w + qq
    return dist


@njit(cache=True)
def point_distances(field, blocked, s, pts):
    """Grid distance to the goal [m] of each point: through the best free cell within one cell."""
    h, w = blocked.shape
    out = np.empty(pts.shape[0])
    for v in range(pts.shape[0]):
        best = np.inf
        q0 = int(math.floor(pts[v, 0] / s))
        r0 = int(math.floor(pts[v, 1] / s))
        for r in range(r0 - 1, r0 + 2):
            for q in range(q0 - 1, q0 + 2):
                if 0 <= r < h and 0 <= q < w and not blocked[r, q]:
                    off = math.hypot(pts[v, 0] - (q + 0.5) * s, pts[v, 1] - (r + 0.5) * s)
                    best = min(best, field[r * w + q] * s + off)
        out[v] = best
    return out
