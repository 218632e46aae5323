"""Jump point search over A*'s own move table: the same graph, the same optimal cost, far fewer heap nodes.

A* (`planner.search.astar`) searches the 8-connected cell graph whose moves are the entries of its
move table (no corner cutting, the clearance decided by the exact kernel), straight steps
costing 1 cell and diagonal ones sqrt(2). On a large map most of that graph is a uniform grid,
and A* spends its time on the many equal-cost orderings of the same moves. Jump point search
(Harabor & Grastien, AAAI 2011) expands only the nodes where an optimal path may have to turn,
and scans straight and diagonal runs between them without touching the heap.

Its pruning rules usually read free and blocked cells. Here they read the move table itself,
so they hold for whatever the clearance makes of a move. A node `y` entered by a move `d` from
`p` keeps its natural successors (straight d: d alone; diagonal d: d and its two straight
parts); any other move `y -> m` is pruned only when the table holds the alternative that makes
it unnecessary:

    straight d (m beside or ahead-beside):  p -> m directly (diagonal), or p -> (y's side) -> m,
                                            equal in cost but taking the diagonal first;
    straight d (m behind-beside):           p -> m, one straight step;
    diagonal d:                             p -> (y's side) [-> m], strictly shorter.

A move that is not pruned is forced: `y` becomes a jump point. Why that is exact: all optimal
paths have the same numbers of straight and diagonal moves (1 and sqrt(2) are rationally
independent). Take the optimal path whose sequence of move kinds is lexicographically largest,
diagonals first. At each of its nodes the next move is natural, or forced, or the alternative
above would give a shorter path or a larger sequence of the same cost, a contradiction. Each
cell keeps the union of the successor sets of every entry that reached it at the best cost
(the best cost kept as exact integer counts of straight and diagonal moves), so no arrival
direction of an optimal path is lost. The heuristic is the octile distance, consistent on this
graph. The path is another optimal chain of cell centres than A*'s own tie-breaking picks, of
the same length.
"""

from __future__ import annotations

import math

import numpy as np

from planner.geometry.jit import njit

# (d_col, d_row) in A*'s order (`planner.search.astar.MOVES`): even indices straight, odd diagonal
_DC = np.array([1, 1, 0, -1, -1, -1, 0, 1], dtype=np.int64)
_DR = np.array([0, 1, 1, 1, 0, -1, -1, -1], dtype=np.int64)
SQRT2 = math.sqrt(2.0)


@njit(cache=True)
def pack_moves(ok):
    """(H, W) uint8: bit k set when ok[row, col, k] (A*'s (H, W, 8) bool move table)."""
    h, w = ok.shape[0], ok.shape[1]
    out = np.zeros((h, w), dtype=np.uint8)
    for r in range(h):
        for c in range(w):
            m = 0
            for k in range(8):
                if ok[r, c, k]:
                    m |= 1 << k
            out[r, c] = m
    return out


@njit(cache=True, inline="always")
def _has(mask, cell, k):
    return (mask[cell] >> k) & 1


@njit(cache=True, inline="always")
def _forced(mask, w, y, d):
    """Moves of y that are not pruned, entered by move d from p = y - d (module docstring)."""
    step = _DR[d] * w + _DC[d]
    p = y - step
    if d % 2 == 0:  # every alternative is there when p and the two cells beside y have all moves
        s2, s6 = (d + 2) % 8, (d + 6) % 8
        if (mask[p] & mask[y + _DR[s2] * w + _DC[s2]] & mask[y + _DR[s6] * w + _DC[s6]]) == 255:
            return 0
    else:  # ... or when p and its two neighbours beside y have all moves
        a1, a7 = (d + 1) % 8, (d + 7) % 8
        if (mask[p] & mask[p + _DR[a1] * w + _DC[a1]] & mask[p + _DR[a7] * w + _DC[a7]]) == 255:
            return 0
    out = 0
    if d % 2 == 0:  # straight
        for side in (2, 6):  # the two perpendicular directions, d + 2 and d - 2
            s = (d + side) % 8
            diag_fwd = (d + 1) % 8 if side == 2 else (d + 7) % 8  # between d and s
            diag_back = (d + 3) % 8 if side == 2 else (d + 5) % 8  # between s and -d
            p_diag = _has(mask, p, diag_fwd)
            if _has(mask, y, s) and not p_diag:
                out |= 1 << s
            if _has(mask, y, diag_fwd):
                ys = y + _DR[s] * w + _DC[s]
                if not (p_diag and _has(mask, ys, d)):
                    out |= 1 << diag_fwd
            if _has(mask, y, diag_back) and not _has(mask, p, s):
                out |= 1 << diag_back
    else:  # diagonal: its straight parts a = d - 1, b = d + 1
        for part in (1, 7):
            a = (d + part) % 8  # the part whose side cell p + a is y's neighbour
            beside = (d + 2) % 8 if part == 1 else (d + 6) % 8  # the other diagonal through p + a
            behind = (d + 3) % 8 if part == 1 else (d + 5) % 8  # y -> p + a, the reverse of the other part
            pa = _has(mask, p, a)
            if _has(mask, y, behind) and not pa:
                out |= 1 << behind
            if _has(mask, y, beside):
                side = p + _DR[a] * w + _DC[a]
                if not (pa and _has(mask, side, a)):
                    out |= 1 << beside
    return out


@njit(cache=True, inline="always")
def _octile(r, c, gr, gc):
    dr, dc = abs(r - gr), abs(c - gc)
    lo, hi = min(dr, dc), max(dr, dc)
    return (hi - lo) + lo * SQRT2


@njit(cache=True, inline="always")
def _before(hf, hg, i, j):
    """Heap order: entry i before entry j (f ascending, then g descending)."""
    return hf[i] < hf[j] or (hf[i] == hf[j] and hg[i] > hg[j])


@njit(cache=True, inline="always")
def _swap(hf, hg, hv, hm, ha, hb, i, j):
    for fa in (hf, hg):
        fa[i], fa[j] = fa[j], fa[i]
    for ia in (hv, hm, ha, hb):
        ia[i], ia[j] = ia[j], ia[i]


@njit(cache=True, inline="always")
def _move(hf, hg, hv, hm, ha, hb, src, dst):
    hf[dst], hg[dst] = hf[src], hg[src]
    hv[dst], hm[dst], ha[dst], hb[dst] = hv[src], hm[src], ha[src], hb[src]


@njit(cache=True, inline="always")
def _sift_down(hf, hg, hv, hm, ha, hb, size):
    """Restore the heap order of the first `size` entries after the root was replaced."""
    i = 0
    while True:
        child = 2 * i + 1
        if child >= size:
            break
        if child + 1 < size and _before(hf, hg, child + 1, child):
            child += 1
        if not _before(hf, hg, child, i):
            break
        _swap(hf, hg, hv, hm, ha, hb, i, child)
        i = child


@njit(cache=True, inline="always")
def _sift_up(hf, hg, hv, hm, ha, hb, j):
    """Restore the heap order after entry j was added at the end."""
    while j > 0:
        p = (j - 1) // 2
        if not _before(hf, hg, j, p):
            break
        _swap(hf, hg, hv, hm, ha, hb, j, p)
        j = p


@njit(cache=True, inline="always")
def _grown(a, size):
    """A copy of `a` twice as long, its first `size` entries kept."""
    b = np.empty(2 * len(a), dtype=a.dtype)
    b[:size] = a[:size]
    return b


@njit(cache=True, inline="always")
def _reached(where, ids, reached, y):
    """Cell y is among the first `reached` cells of the sparse set (`where` may hold anything
    at the other cells: the check reads only entries that were written)."""
    k = where[y]
    return 0 <= k < reached and ids[k] == y


@njit(cache=True)
def _scan_straight(mask, w, y, d, goal):
    """From y (not itself tested) along straight d: (the first jump point or the goal, steps),
    or (-1, 0) at a dead end."""
    step = _DR[d] * w + _DC[d]
    n = 0
    while _has(mask, y, d):
        y += step
        n += 1
        if y == goal or _forced(mask, w, y, d) != 0:
            return y, n
    return -1, 0


@njit(cache=True)
def _search(mask, start, goal):
    """Jump points from start to goal (cell indices row * W + col), or an empty array.

    Per cell: the best cost so far as straight moves `na` and diagonal moves `nb`, the parent
    jump point, and the successor directions already expanded (`done`). None of these arrays is
    initialised (on Nav2's warehouse map zeroing them cost more than a third of the search):
    a cell's entries are valid once it is in the sparse set (`where`, `ids`, `_reached`), which
    holds the few cells the search reaches, so only their pages are ever written."""
    h, w = mask.shape
    flat = mask.ravel()
    n = h * w
    na = np.empty(n, dtype=np.int64)
    nb = np.empty(n, dtype=np.int64)
    parent = np.empty(n, dtype=np.int64)
    done = np.empty(n, dtype=np.uint8)
    where = np.empty(n, dtype=np.int64)
    ids = np.empty(1024, dtype=np.int64)
    cap = 1024  # the heap: keys f and g (`_before`); entry: cell, successor mask, its (a, b)
    hf = np.empty(cap)
    hg = np.empty(cap)
    hv = np.empty(cap, dtype=np.int64)
    hm = np.empty(cap, dtype=np.int64)
    ha = np.empty(cap, dtype=np.int64)
    hb = np.empty(cap, dtype=np.int64)
    gr, gc = goal // w, goal % w
    where[start], ids[0], reached = 0, start, 1
    na[start], nb[start], done[start] = 0, 0, 0
    parent[start] = start
    hf[0] = _octile(start // w, start % w, gr, gc)
    hg[0] = 0.0
    hv[0], hm[0], ha[0], hb[0] = start, 255, 0, 0
    size = 1
    found = False
    while size > 0:
        node, m_in, a0, b0 = hv[0], hm[0], ha[0], hb[0]
        size -= 1
        _move(hf, hg, hv, hm, ha, hb, size, 0)
        _sift_down(hf, hg, hv, hm, ha, hb, size)
        if a0 != na[node] or b0 != nb[node]:
            continue  # a better entry reached this cell
        todo = m_in & ~done[node] & flat[node]
        if node == goal:
            found = True
            break
        if todo == 0:
            continue
        done[node] |= todo
        for d in range(8):
            if not (todo >> d) & 1:
                continue
            if d % 2 == 0:
                y, steps = _scan_straight(flat, w, node, d, goal)
                if y < 0:
                    continue
                ya, yb = a0 + steps, b0
                ymask = (1 << d) | _forced(flat, w, y, d)
            else:
                step = _DR[d] * w + _DC[d]
                y = node
                steps = 0
                hit = False
                while _has(flat, y, d):
                    y += step
                    steps += 1
                    if y == goal or _forced(flat, w, y, d) != 0:
                        hit = True
                        break
                    if _scan_straight(flat, w, y, (d + 7) % 8, goal)[0] >= 0:
                        hit = True
                        break
                    if _scan_straight(flat, w, y, (d + 1) % 8, goal)[0] >= 0:
                        hit = True
                        break
                if not hit:
                    continue
                ya, yb = a0, b0 + steps
                ymask = (1 << d) | (1 << ((d + 7) % 8)) | (1 << ((d + 1) % 8)) | _forced(flat, w, y, d)
            g = ya + yb * SQRT2
            if _reached(where, ids, reached, y):
                if ya == na[y] and yb == nb[y]:
                    if (ymask & ~done[y]) == 0:
                        continue
                elif g >= na[y] + nb[y] * SQRT2:
                    continue
                else:  # a better cost: forget what was expanded
                    done[y] = 0
                    na[y], nb[y] = ya, yb
                    parent[y] = node
            else:
                if reached == len(ids):
                    ids = _grown(ids, reached)
                where[y], ids[reached] = reached, y
                reached += 1
                na[y], nb[y], done[y] = ya, yb, 0
                parent[y] = node
            if size == len(hf):
                hf, hg = _grown(hf, size), _grown(hg, size)
                hv, hm, ha, hb = _grown(hv, size), _grown(hm, size), _grown(ha, size), _grown(hb, size)
            hf[size] = g + _octile(y // w, y % w, gr, gc)
            hg[size] = g
            hv[size], hm[size], ha[size], hb[size] = y, ymask, ya, yb
            _sift_up(hf, hg, hv, hm, ha, hb, size)
            size += 1
    if not found:
        return np.empty(0, dtype=np.int64)
    return _unfold(parent, start, goal, w)


@njit(cache=True, inline="always")
def _sign(x):
    return 1 if x > 0 else (-1 if x < 0 else 0)


@njit(cache=True)
def _unfold(parent, start, goal, w):
    """Every cell from start to goal: the jump points' chain with the straight or diagonal runs
    between them filled in."""
    length = 1
    k = goal
    while k != start:
        p = parent[k]
        length += max(abs(k // w - p // w), abs(k % w - p % w))
        k = p
    out = np.empty(length, dtype=np.int64)
    q = length - 1
    k = goal
    out[q] = k
    while k != start:
        p = parent[k]
        dr = _sign(p // w - k // w)
        dc = _sign(p % w - k % w)
        while k != p:
            k += dr * w + dc
            q -= 1
            out[q] = k
    return out


def jump_path(moves: np.ndarray, start: int, goal: int) -> np.ndarray:
    """Cell indices (row * W + col) of an optimal path in the (H, W) packed move table `moves`
    (`pack_moves`), start and goal included; empty when the goal cannot be reached."""
    if start == goal:
        return np.array([start], dtype=np.int64)
    return _search(np.ascontiguousarray(moves, dtype=np.uint8), int(start), int(goal))
