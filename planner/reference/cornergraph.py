"""The best corner-bend path: lazy A* over directed-edge states of the corner visibility graph.

Vertices are the start (0), the goal (1) and the bend corners of the grown blocked cells
(`planner.reference.visibility.graph_points`); an edge joins two vertices the exact kernel lets see each
other. Turning makes a move's cost depend on the move before it, so a search state is a
directed edge u -> v ("at v, arrived from u", heading theta_uv), with the costs

    start -> v            t_p + D(|sv|) + t_p                   (pause at start and at v)
    (u -> v) then v -> w  D(|vw|) + t_p + R(turn(theta_uv, theta_vw))

where D and R are the drive and turn times of the problem's objective: |vw| / v_m and
angle / v_i for Eq. 33, the rest-to-rest durations of `planner.motion` for "executed" (and for
the plain length objective D = |vw|, t_p = 0, R = 0). D and R are non-decreasing and
subadditive (splitting a drive or a turn only adds ramps; tests check it), which is all the
search relies on: they are not concave (R's slope jumps up where the cruise speed is reached).

- A* with h(v) = D(|v goal|) + t_p (0 at the goal): admissible and consistent, because
  h(v) <= D(|vw|) + t_p + h(w) for every move. The first goal state popped is optimal.
- Lazy visibility. A vertex's successors are the points `planner.geometry.sightlines` cannot rule out
  (a superset of what it sees); the exact kernel decides a state only when it is popped.
- Dominance at a vertex. States into v pop in order of cost g (h depends on v only). A
  popped state (g_B, theta_B) is dropped, untested, when an expanded one satisfies

      g_A + R(|theta_A - theta_B|) <= g_B

  since then every continuation of B costs at least as much from A (triangle inequality of
  the turn angle, R non-decreasing and subadditive). On the warehouse maps ~1.4 states per
  vertex survive under Eq. 33 (more under "executed", whose R is steep near 0).
- A surviving later state B improves a successor only where it turns less than every earlier
  state A at its vertex (g_B >= g_A): its Voronoi arc among their headings

        theta_A1      theta_B      theta_A2       only successors with headings in
           |<-- d1/2 -->|<-- d2/2 -->|            (theta_B - d1/2, theta_B + d2/2) are
                                                  relaxed from B (headings kept sorted)
- A bound. A first pass ordered by the grid distance to the goal (`planner.geometry.gridfield`, a few
  milliseconds) finds a good corner path; its exact cost C bounds the exact pass: a move with
  g + h >= C is neither made into a state nor relaxed, and a vertex's sweep stops where
  |v t| + |t goal| exceeds what is left of C.
- The open list has two levels: each vertex queues its states in a linked list, and an
  indexed heap of vertices (keyed by their cheapest queued f) picks the next one; after an
  expansion the vertex's list drops every state the new one dominates.

Nothing else is pruned: with a cost per node a bend that is not taut (the path turns away
from the corner's obstacle) can be the best the corners offer, so edges that are not
bitangent stay in (`tests/planner/reference/test_cornergraph.py` has a case). The result has the same
cost as the former full Dijkstra over every edge state of the full visibility graph
(`planner.reference.optimal.corner_graph_reference`), which tests check to 1e-9 s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.geometry.clearcells import sat_table, segment_valid_quick, tables
from planner.geometry.gridfield import cell_field, point_distances
from planner.geometry.jit import njit
from planner.geometry.sightlines import STACK, Sightlines, might_see
from planner.motion import rest_to_rest_duration_s, turn_duration_s
from planner.problem import Problem
from planner.reference.visibility import graph_points
from planner.search.coarse import coarsen, coarsening

MODE_LENGTH, MODE_EQ33, MODE_EXECUTED = 0, 1, 2
GUIDED_WEIGHT = 1.1  # weight of the grid-distance order of the first, bounding pass
GREEDY_WEIGHT = 2.0  # weight of the straight-line order when the grid cannot guide it
BOUND_SLACK = 1e-9  # the exact pass keeps moves up to this much above the greedy cost [s]
_MODES = {"length": MODE_LENGTH, "eq33": MODE_EQ33, "executed": MODE_EXECUTED}


@dataclass(frozen=True)
class SearchStats:
    """What the exact pass did: states popped, expanded (survived dominance and the kernel),
    vertices swept for successors, exact-kernel tests, states created; and the cost of the
    greedy pass's path, which bounded it."""

    popped: int
    expanded: int
    swept: int
    kernel_tests: int
    states: int
    greedy_cost: float = math.inf


@dataclass(frozen=True, eq=False)
class CornerPath:
    """The best corner-bend path: vertex indices into `points`, its cost [s] (or m), stats."""

    points: np.ndarray
    vertices: np.ndarray
    cost: float
    stats: SearchStats

    @property
    def waypoints(self) -> np.ndarray:
        return self.points[self.vertices]


@njit(cache=True, inline="always")
def _drive(length, mode, lim):
    if mode == MODE_EXECUTED:
        return rest_to_rest_duration_s(length, lim[0], lim[1], lim[2])
    if mode == MODE_EQ33:
        return length / lim[0]
    return length


@njit(cache=True, inline="always")
def _turn_cost(turn, mode, lim):
    if mode == MODE_EXECUTED:
        return turn_duration_s(turn, lim[3], lim[4], lim[5])
    if mode == MODE_EQ33:
        return turn / lim[3]
    return 0.0


@njit(cache=True, inline="always")
def _turn(theta_in, theta_out):
    """|heading change| in [0, pi], the same arithmetic as the reference search."""
    # Headings come from atan2, so the difference lies in [0, 2 pi] and the reference's
    # `% (2 pi)` only maps 2 pi to 0, which the fold below does too.
    t = abs(theta_out - theta_in)
    if t > math.pi:
        t = 2.0 * math.pi - t
    return t


TURN_TABLE = 4096  # turn-time table resolution over [0, pi]


@njit(cache=True)
def _turn_table(mode, lim):
    """R(i pi / N), i = 0..N: R is non-decreasing, so neighbouring entries bound R from both sides."""
    tab = np.empty(TURN_TABLE + 1)
    for i in range(TURN_TABLE + 1):
        tab[i] = _turn_cost(i * (math.pi / TURN_TABLE), mode, lim)
    return tab


@njit(cache=True, inline="always")
def _turn_bounds(turn, tab):
    """(lower, upper) bounds on R(turn) from the table, with a cell of slack for rounding."""
    i = min(int(turn * (TURN_TABLE / math.pi)), TURN_TABLE)  # beyond pi: R(pi) bounds it above
    return tab[max(i - 1, 0)], tab[min(i + 2, TURN_TABLE)]


@njit(cache=True, inline="always")
def _reaches(g_from, theta_from, theta, g, mode, lim, tab):
    """g_from + R(turn(theta_from, theta)) <= g, evaluating R exactly only when the bounds straddle."""
    turn = _turn(theta_from, theta)
    if mode != MODE_EXECUTED:
        return g_from + _turn_cost(turn, mode, lim) <= g
    lo, hi = _turn_bounds(turn, tab)
    if g_from + hi <= g:
        return True
    if g_from + lo > g:
        return False
    return g_from + _turn_cost(turn, mode, lim) <= g


@njit(cache=True, inline="always")
def _dominated(k, k_theta, k_g, k_next, theta, g, mode, lim, tab):
    """Does an expanded state of the list starting at k reach (theta, g) at no more cost?"""
    while k >= 0:
        if k_g[k] <= g and _reaches(k_g[k], k_theta[k], theta, g, mode, lim, tab):
            return True
        k = k_next[k]
    return False


@njit(cache=True, inline="always")
def _valid(blocked, sat, clear, deep, s, c, tol, pts, u, w):
    """The exact kernel on u-w, in the reference's orientation (lower index first), so every
    decision is bit-for-bit the one the full visibility graph makes."""
    a, b = (u, w) if u < w else (w, u)
    return segment_valid_quick(blocked, sat, clear, deep, s, c, tol,
                               pts[a, 0], pts[a, 1], pts[b, 0], pts[b, 1])


@njit(cache=True)
def _voronoi_arc(theta, k, k_theta, k_next):
    """(cw, ccw) half-distances from heading theta to its nearest expanded neighbours k, ... .

    A state B expanded after states A (so g_B >= g_A) improves a successor only where it turns
    less than every A (R is non-decreasing): headings strictly closer to theta_B than to every
    theta_A, one arc around theta_B. The arc is widened by 1e-12 rad against rounding.
    """
    cw = math.pi
    ccw = math.pi
    while k >= 0:
        d = (k_theta[k] - theta) % (2.0 * math.pi)  # counter-clockwise distance in [0, 2 pi)
        ccw = min(ccw, 0.5 * d)
        cw = min(cw, 0.5 * (2.0 * math.pi - d))
        k = k_next[k]
    return cw + 1e-12, ccw + 1e-12


@njit(cache=True, inline="always")
def _lower_bound(a, lo, hi, x):
    """First index in a[lo:hi] (sorted) whose value is >= x."""
    while lo < hi:
        mid = (lo + hi) >> 1
        if a[mid] < x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True)
def _arc_ranges(sorted_theta, lo, hi, a, b):
    """Index ranges of sorted_theta[lo:hi] (headings in [-pi, pi]) inside the arc [a, b],
    a < b, b - a < 2 pi, given in (-3 pi, 3 pi): at most two ranges when the arc wraps."""
    two_pi = 2.0 * math.pi
    if a < -math.pi:
        a += two_pi
        b += two_pi
    if b <= math.pi:
        return _lower_bound(sorted_theta, lo, hi, a), _upper(sorted_theta, lo, hi, b), 0, 0
    # wraps past pi: [a, pi] and [-pi, b - 2 pi]
    return _lower_bound(sorted_theta, lo, hi, a), hi, lo, _upper(sorted_theta, lo, hi, b - two_pi)


@njit(cache=True, inline="always")
def _upper(a, lo, hi, x):
    """First index in a[lo:hi] (sorted) whose value is > x."""
    while lo < hi:
        mid = (lo + hi) >> 1
        if a[mid] <= x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True)
def _grown(a, cap):
    out = np.empty(cap, dtype=a.dtype)
    out[: a.shape[0]] = a
    return out


@njit(cache=True, inline="always")
def _heading(st_theta, st_head, st_tail, pts, t):
    """Heading of state t (tail -> head), computed on first use: atan2 is the dearest part of
    making a state, and most states are dropped by cheaper tests first."""
    th = st_theta[t]
    if th != th:
        a, b = st_tail[t], st_head[t]
        th = math.atan2(pts[b, 1] - pts[a, 1], pts[b, 0] - pts[a, 0])
        st_theta[t] = th
    return th


@njit(cache=True)
def _sift_up(heap, pos, key, i):
    v = heap[i]
    while i > 0:
        up = (i - 1) >> 1
        if key[heap[up]] <= key[v]:
            break
        heap[i] = heap[up]
        pos[heap[i]] = i
        i = up
    heap[i] = v
    pos[v] = i


@njit(cache=True)
def _sift_down(heap, pos, key, i, hn):
    v = heap[i]
    while True:
        ch = 2 * i + 1
        if ch >= hn:
            break
        if ch + 1 < hn and key[heap[ch + 1]] < key[heap[ch]]:
            ch += 1
        if key[heap[ch]] >= key[v]:
            break
        heap[i] = heap[ch]
        pos[heap[i]] = i
        i = ch
    heap[i] = v
    pos[v] = i


@njit(cache=True, inline="always")
def _heap_lowered(heap, pos, key, hn, v):
    """v's key went down (or v is new): restore the heap; returns its size."""
    if pos[v] < 0:
        heap[hn] = v
        pos[v] = hn
        hn += 1
    _sift_up(heap, pos, key, pos[v])
    return hn


@njit(cache=True, inline="always")
def _heap_pop(heap, pos, key, hn):
    """Remove the vertex with the least key (read heap[0] first); returns the new size."""
    pos[heap[0]] = -1
    hn -= 1
    if hn > 0:
        heap[0] = heap[hn]
        _sift_down(heap, pos, key, 0, hn)
    return hn


@njit(cache=True)
def _search(pts, goal, blocked, blocked_t, sat, clear, deep, run_xf, run_xb, run_yf, run_yb, s, c, tol,
            reg_ptr, reg_idx, mode, lim, hv, hq, weight, bound):
    """A* over directed-edge states (module docstring). Returns (vertices, cost, stats).

    States are queued by g + weight * hq (hq[v] per vertex); moves with g + hv >= bound are
    dropped, so hv must be admissible. The exact pass has hq = hv and weight 1.

    The open list is two-level: each vertex keeps its queued states in a linked list, and a
    small heap orders the vertices by their cheapest queued state (f = g + h). Popping a vertex
    takes its cheapest state; after an expansion there, the list drops every state the new
    expanded one dominates, so lists stay short and the heap holds vertices, not states.
    """
    n = pts.shape[0]
    t_p = lim[6] if mode != MODE_LENGTH else 0.0
    gx, gy = pts[goal, 0], pts[goal, 1]
    r_max = _turn_cost(math.pi, mode, lim)  # the dearest turn
    tab = _turn_table(mode, lim)
    cand_off = np.full(n, -1, dtype=np.int64)
    cand_end = np.zeros(n, dtype=np.int64)
    is_sorted = np.zeros(n, dtype=np.bool_)
    sorted_ids = np.empty(4096, dtype=np.int64)  # per vertex, its states in heading order
    sorted_theta = np.empty(4096)
    # states: directed edges tail -> head out of every swept vertex
    cap = 4096
    st_head = np.empty(cap, dtype=np.int64)
    st_tail = np.empty(cap, dtype=np.int64)
    st_theta = np.empty(cap)
    st_edge = np.empty(cap)
    st_dist = np.empty(cap)
    st_par = np.empty(cap, dtype=np.int64)
    st_closed = np.empty(cap, dtype=np.bool_)
    nst = 0
    # expanded states per vertex (linked lists) and the cheapest of them
    kcap = 1024
    k_theta = np.empty(kcap)
    k_g = np.empty(kcap)
    k_next = np.empty(kcap, dtype=np.int64)
    kept_first = np.full(n, -1, dtype=np.int64)
    kept_min_g = np.full(n, np.inf)
    nk = 0
    # queued states per vertex (linked lists) and their cheapest f
    qcap = 4096
    q_state = np.empty(qcap, dtype=np.int64)
    q_f = np.empty(qcap)
    q_next = np.empty(qcap, dtype=np.int64)
    q_free = -1  # recycled list nodes
    nq = 0
    queue_first = np.full(n, -1, dtype=np.int64)
    queue_f = np.full(n, np.inf)
    # indexed heap of the vertices with queued states, keyed by queue_f
    heap = np.empty(n, dtype=np.int64)
    heap_pos = np.full(n, -1, dtype=np.int64)
    hn = 0
    # sweep scratch
    mark = np.full(n, -1, dtype=np.int64)
    out = np.empty(n, dtype=np.int64)
    stack = np.empty((STACK, 3))
    popped = expanded = swept = tests = 0
    best = -1
    v = 0  # the start: expand it with no incoming heading
    pending = True
    g_in = t_p
    theta_in = 0.0
    sid_in = -1
    while True:
        if pending:  # expand the state sid_in, which ends at v
            pending = False
            if cand_off[v] < 0:  # successors of v: every point it might see
                swept += 1
                # only points t with g + D(|v t|) + t_p + h(t) < bound are wanted; D(x) >= x / v_m
                reach = (bound - g_in - t_p) * (lim[0] if mode != MODE_LENGTH else 1.0)
                m = might_see(blocked, blocked_t, run_xf, run_xb, run_yf, run_yb, s, c, pts, reg_ptr, reg_idx,
                              v, swept, mark, out, stack, gx, gy, reach)
                if nst + m > cap:
                    cap = max(2 * cap, nst + m)
                    st_head = _grown(st_head, cap)
                    st_tail = _grown(st_tail, cap)
                    st_theta = _grown(st_theta, cap)
                    st_edge = _grown(st_edge, cap)
                    st_dist = _grown(st_dist, cap)
                    st_par = _grown(st_par, cap)
                    st_closed = _grown(st_closed, cap)
                cand_off[v] = nst
                for q in range(m):
                    t = out[q]
                    dx = pts[t, 0] - pts[v, 0]
                    dy = pts[t, 1] - pts[v, 1]
                    edge = _drive(math.hypot(dx, dy), mode, lim) + t_p
                    if g_in + edge + hv[t] >= bound:
                        continue  # even from v's cheapest state this move cannot beat the bound
                    st_head[nst] = t
                    st_tail[nst] = v
                    st_theta[nst] = np.nan  # computed when first needed (`_heading`)
                    st_edge[nst] = edge
                    st_dist[nst] = np.inf
                    st_par[nst] = -1
                    st_closed[nst] = False
                    nst += 1
                cand_end[v] = nst
            off = cand_off[v]
            m = cand_end[v] - off
            seg_lo0, seg_hi0, seg_lo1, seg_hi1 = off, off + m, 0, 0
            use_sorted = False
            other = k_next[kept_first[v]] if sid_in >= 0 else -1
            if other >= 0:  # not the first expansion at v: only its angular Voronoi arc can gain
                if not is_sorted[v]:
                    if off + m > sorted_ids.shape[0]:
                        sorted_ids = _grown(sorted_ids, max(2 * sorted_ids.shape[0], off + m))
                        sorted_theta = _grown(sorted_theta, sorted_ids.shape[0])
                    for i in range(off, off + m):
                        _heading(st_theta, st_head, st_tail, pts, i)
                    order = np.argsort(st_theta[off : off + m])
                    for i in range(m):
                        sorted_ids[off + i] = off + order[i]
                        sorted_theta[off + i] = st_theta[off + order[i]]
                    is_sorted[v] = True
                left, right = _voronoi_arc(theta_in, other, k_theta, k_next)
                if left + right < 2.0 * math.pi:
                    use_sorted = True
                    seg_lo0, seg_hi0, seg_lo1, seg_hi1 = _arc_ranges(
                        sorted_theta, off, off + m, theta_in - left, theta_in + right
                    )
            for seg in range(2):
                a_i, b_i = (seg_lo0, seg_hi0) if seg == 0 else (seg_lo1, seg_hi1)
                for ii in range(a_i, b_i):
                    t = sorted_ids[ii] if use_sorted else ii
                    w = st_head[t]
                    if st_closed[t] or w == 0:  # a state back into the start never helps
                        continue
                    d = g_in + st_edge[t]
                    if d + hv[w] >= bound:
                        continue
                    limit = min(st_dist[t], kept_min_g[w] + r_max)  # d must stay below both
                    if d >= limit:
                        continue
                    theta_t = _heading(st_theta, st_head, st_tail, pts, t)
                    if sid_in >= 0:
                        turn = _turn(theta_in, theta_t)
                        if mode == MODE_EXECUTED:
                            lo, hi = _turn_bounds(turn, tab)
                            if d + lo >= limit:
                                continue
                        d += _turn_cost(turn, mode, lim)
                        if d >= limit:
                            continue
                    if _dominated(kept_first[w], k_theta, k_g, k_next, theta_t, d, mode, lim, tab):
                        continue  # beaten at its head already: never expanded, no need to queue it
                    st_dist[t] = d
                    st_par[t] = sid_in
                    f = d + weight * hq[w]
                    if q_free >= 0:
                        node = q_free
                        q_free = q_next[node]
                    else:
                        if nq == qcap:
                            qcap *= 2
                            q_state = _grown(q_state, qcap)
                            q_f = _grown(q_f, qcap)
                            q_next = _grown(q_next, qcap)
                        node = nq
                        nq += 1
                    q_state[node] = t
                    q_f[node] = f
                    q_next[node] = queue_first[w]
                    queue_first[w] = node
                    if f < queue_f[w]:
                        queue_f[w] = f
                        hn = _heap_lowered(heap, heap_pos, queue_f, hn, w)
        if hn == 0:
            break
        w = heap[0]
        hn = _heap_pop(heap, heap_pos, queue_f, hn)
        # take w's cheapest live queued state; drop stale nodes on the way
        sid = -1
        best_f = np.inf
        prev = -1
        best_prev = -1
        node = queue_first[w]
        while node >= 0:
            nxt = q_next[node]
            t = q_state[node]
            if st_closed[t] or q_f[node] > st_dist[t] + weight * hq[w]:  # done, or queued again cheaper
                if prev >= 0:
                    q_next[prev] = nxt
                else:
                    queue_first[w] = nxt
                q_next[node] = q_free
                q_free = node
            else:
                if q_f[node] < best_f:
                    best_f = q_f[node]
                    sid = t
                    best_prev = prev
                prev = node
            node = nxt
        if sid < 0:
            queue_f[w] = np.inf
            continue
        node = queue_first[w] if best_prev < 0 else q_next[best_prev]  # unlink the chosen node
        if best_prev >= 0:
            q_next[best_prev] = q_next[node]
        else:
            queue_first[w] = q_next[node]
        q_next[node] = q_free
        q_free = node
        st_closed[sid] = True
        popped += 1
        g = st_dist[sid]
        theta = st_theta[sid]
        live = not _dominated(kept_first[w], k_theta, k_g, k_next, theta, g, mode, lim, tab)
        if live:
            tests += 1
            live = _valid(blocked, sat, clear, deep, s, c, tol, pts, st_tail[sid], w)
        if live and w == goal:
            best = sid
            break
        if live:
            expanded += 1
            if nk == kcap:
                kcap *= 2
                k_theta = _grown(k_theta, kcap)
                k_g = _grown(k_g, kcap)
                k_next = _grown(k_next, kcap)
            k_theta[nk] = theta
            k_g[nk] = g
            k_next[nk] = kept_first[w]
            kept_first[w] = nk
            kept_min_g[w] = min(kept_min_g[w], g)
            nk += 1
        # requeue w by its next cheapest state, dropping what the new expansion dominates
        queue_f[w] = np.inf
        prev = -1
        node = queue_first[w]
        while node >= 0:
            nxt = q_next[node]
            t = q_state[node]
            drop = st_closed[t] or q_f[node] > st_dist[t] + weight * hq[w]
            if not drop and live:
                drop = _reaches(g, theta, st_theta[t], st_dist[t], mode, lim, tab)
                if drop:
                    st_closed[t] = True
            if drop:
                if prev >= 0:
                    q_next[prev] = nxt
                else:
                    queue_first[w] = nxt
                q_next[node] = q_free
                q_free = node
            else:
                if q_f[node] < queue_f[w]:
                    queue_f[w] = q_f[node]
                prev = node
            node = nxt
        if queue_f[w] < np.inf:
            hn = _heap_lowered(heap, heap_pos, queue_f, hn, w)
        if live:
            v = w
            g_in = g
            theta_in = theta
            sid_in = sid
            pending = True
    stats = np.array([popped, expanded, swept, tests, nst], dtype=np.int64)
    if best < 0:
        return np.empty(0, dtype=np.int64), np.inf, stats
    count = 1
    e = best
    while e >= 0:
        count += 1
        e = st_par[e]
    verts = np.empty(count, dtype=np.int64)
    e = best
    i = count - 1
    while e >= 0:
        verts[i] = st_head[e]
        i -= 1
        e = st_par[e]
    verts[0] = 0
    return verts, st_dist[best], stats


@njit(cache=True)
def _heuristic(dists, goal, mode, lim):
    """D(distance to the goal) + t_p per vertex (0 at the goal)."""
    t_p = lim[6] if mode != MODE_LENGTH else 0.0
    out = np.empty(dists.shape[0])
    for v in range(dists.shape[0]):
        out[v] = 0.0 if v == goal else _drive(dists[v], mode, lim) + t_p
    return out


def _guide_distances(problem: Problem, sight: Sightlines) -> np.ndarray:
    """Each vertex's grid distance to the goal [m], the first pass's order (`planner.geometry.gridfield`).

    On a large fine grid (`planner.search.coarse.coarsening` k > 1) the field is taken over the
    k-times coarsened occupancy (a coarse cell is blocked when any of its fine cells is): k^2
    times fewer cells, and a guide need not be exact, since it only orders the pass that finds
    the bound (any corner path's cost bounds the exact pass). A corner lies at least c from
    every blocked cell and a coarse cell is at most c / 2 wide, so the coarse cell holding it is
    free. Falls back to the fine field when the goal's coarse cell is blocked."""
    s = problem.grid.cell_size_m
    k = coarsening(problem)
    if k > 1:
        blocked, size = coarsen(sight.blocked, k), k * s
        blocked.setflags(write=False)  # the argument types the ahead-of-time module lists
        row = min(int(problem.goal[1] / size), blocked.shape[0] - 1)
        col = min(int(problem.goal[0] / size), blocked.shape[1] - 1)
        if not blocked[row, col]:
            return point_distances(cell_field(blocked, row, col), blocked, size, sight.points)
    gi, gj = problem.grid.cell_of(*problem.goal)
    return point_distances(cell_field(sight.blocked, gj - 1, gi - 1), sight.blocked, s, sight.points)


def search(problem: Problem, objective: str | None = None) -> CornerPath | None:
    """The best corner-bend path for `objective` ("eq33", "executed", "length"; default the
    problem's), or None when the corners do not connect start and goal.

    Two passes over the same graph. The first is ordered by the drive time of the grid distance
    to the goal (`planner.geometry.gridfield`, weighted by `GUIDED_WEIGHT`): it follows the right aisles
    and finds a corner path within a few tenths of a percent of the optimum on the warehouse
    maps, in milliseconds. That path's exact cost bounds the second, exact pass: a move whose
    cost so far plus the straight-line heuristic reaches it can never lead to the optimum, so it
    is neither made into a state nor queued. If the grid cannot reach the goal (the corners can
    pass a diagonal pinch the 8-connected grid cannot), the first pass is ordered by the
    straight-line heuristic weighted by `GREEDY_WEIGHT` instead.
    """
    mode = _MODES[objective or problem.objective]
    points = graph_points(problem)
    blocked, s, c, tol = problem.collision.arrays
    sight = Sightlines(blocked, s, c, points)
    lim = problem.limits.as_array()
    hv = _heuristic(np.hypot(*(sight.points - sight.points[1]).T), 1, mode, lim)
    clear, deep = tables(problem.collision)
    sat = sat_table(problem.collision)
    args = (sight.points, 1, sight.blocked, sight.blocked_t, sat, clear, deep, *sight.runs, s, c, tol,
            sight.reg_ptr, sight.reg_idx, mode, lim, hv)
    hq = _heuristic(_guide_distances(problem, sight), 1, mode, lim)
    verts, first, _ = _search(*args, hq, GUIDED_WEIGHT, np.inf)
    if len(verts) == 0 or not np.isfinite(first):
        verts, first, _ = _search(*args, hv, GREEDY_WEIGHT, np.inf)
        if len(verts) == 0:  # weighted A* is complete: no corner path at all
            return None
    verts, cost, st = _search(*args, hv, 1.0, first + BOUND_SLACK)
    stats = SearchStats(*(int(x) for x in st), greedy_cost=float(first))
    return CornerPath(points, verts, float(cost), stats)


def warm_up() -> None:
    """Compile (or load from numba's cache) the search for every objective."""
    from worlds.grid import Grid

    blocked = np.zeros((4, 4), dtype=bool)
    blocked[1, 1] = True
    for objective in _MODES:
        search(Problem.from_cells(Grid(blocked), (1, 1), (4, 4), 0.1), objective)
