"""The ADG's construction (`adg.build_adg`) as two numba kernels over flat arrays.

- `robot_tables`: every robot's cells with the plan's waits dropped, the step it enters each,
  and its straight runs (first and last cell index, heading, signed turn before it), all robots
  at once, CSR by robot (`cell_off`, `run_off`); the same values as `adg.robot_actions` one
  robot at a time.
- `dependencies`: the visits of every cell in plan order, (cell, entry step, robot, index),
  by two stable counting sorts (the visits are made in (robot, index) order, so sorting by
  step, then by cell, gives lexsort's order; cells too far apart are renumbered first).
  Each visitor waits for the visitor before it, and an edge leave(q, i) -> enter(r, j) is
  dropped when r already waits for a later cell of q at an earlier cell of its own (the
  per-pair reduction of Hönig et al., RA-L 2019, Sec. IV).
  A visit has at most one predecessor, so each (r, j) has at most one edge.

Replaces about 60 numpy calls and 100 objects per plan (~10 ms at N = 100) by two passes.
"""

from __future__ import annotations

import math

import numpy as np

from planner.geometry.jit import njit


@njit(cache=True)
def _heading(dx, dy):
    """The direction of travel of a 4-neighbour move (adg.DIRS)."""
    if dx == 1:
        return 0.0
    if dy == 1:
        return math.pi / 2
    if dx == -1:
        return math.pi
    return -math.pi / 2


@njit(cache=True)
def robot_tables(paths):
    """(cell_off, cells, steps, run_off, run_a, run_b, heading, turn, bad) of `paths` (N, T + 1,
    2) int64; `bad` is the first global cell index whose move to the next is not a 4-neighbour
    step (-1: none; the other tables are then incomplete)."""
    n, t1 = paths.shape[0], paths.shape[1]
    cell_off = np.zeros(n + 1, dtype=np.int64)
    for r in range(n):
        c = 1 if t1 > 0 else 0
        for t in range(1, t1):
            if paths[r, t, 0] != paths[r, t - 1, 0] or paths[r, t, 1] != paths[r, t - 1, 1]:
                c += 1
        cell_off[r + 1] = cell_off[r] + c
    total = cell_off[n]
    cells = np.empty((total, 2), dtype=np.int64)
    steps = np.empty(total, dtype=np.int64)
    for r in range(n):
        g = cell_off[r]
        for t in range(t1):
            if t == 0 or paths[r, t, 0] != paths[r, t - 1, 0] or paths[r, t, 1] != paths[r, t - 1, 1]:
                cells[g, 0], cells[g, 1] = paths[r, t, 0], paths[r, t, 1]
                steps[g] = t
                g += 1
    run_off = np.zeros(n + 1, dtype=np.int64)
    run_a = np.empty(total, dtype=np.int64)
    run_b = np.empty(total, dtype=np.int64)
    heading = np.empty(total)
    turn = np.empty(total)
    k = 0
    for r in range(n):
        g0, g1 = cell_off[r], cell_off[r + 1]
        pdx, pdy = 0, 0
        for g in range(g0, g1 - 1):
            dx, dy = cells[g + 1, 0] - cells[g, 0], cells[g + 1, 1] - cells[g, 1]
            if abs(dx) + abs(dy) != 1:
                return cell_off, cells, steps, run_off, run_a, run_b, heading, turn, g
            if g == g0 or dx != pdx or dy != pdy:  # a run starts with this move
                if g > g0:
                    run_b[k - 1] = g - g0
                h = _heading(dx, dy)
                heading[k] = h
                run_a[k] = g - g0
                if g == g0:
                    turn[k] = 0.0
                else:
                    w = (h - heading[k - 1] + math.pi) % (2 * math.pi) - math.pi
                    if abs(abs(w) - math.pi) < 1e-9:
                        w = math.pi  # a reversal: left by half a revolution
                    turn[k] = w
                k += 1
            pdx, pdy = dx, dy
        if g1 - g0 > 1:
            run_b[k - 1] = g1 - 1 - g0
        run_off[r + 1] = k
    return (cell_off, cells, steps, run_off, run_a[:k].copy(), run_b[:k].copy(),
            heading[:k].copy(), turn[:k].copy(), -1)


@njit(cache=True)
def _stable_by(key, order, lo, span):
    """`order` stably sorted by key[order] (a counting sort over lo .. lo + span - 1)."""
    count = np.zeros(span + 1, dtype=np.int64)
    for g in order:
        count[key[g] - lo + 1] += 1
    for v in range(span):
        count[v + 1] += count[v]
    out = np.empty_like(order)
    for g in order:
        v = key[g] - lo
        out[count[v]] = g
        count[v] += 1
    return out


@njit(cache=True)
def dependencies(cell_off, cells, steps):
    """(r, q, i, j, before): robot r may enter its cell j only after robot q has left its cell
    i, reduced, sorted by (r, q, j); `before`: the edges before the reduction, or -1 (and no
    edges) when the cells' bounding box is too large for a counting sort: call again with the
    cells renumbered (`adg.build_adg` does)."""
    n = len(cell_off) - 1
    total = len(steps)
    robot = np.empty(total, dtype=np.int64)
    for r in range(n):
        robot[cell_off[r]:cell_off[r + 1]] = r
    order = np.arange(total)
    if total:
        s_lo, s_hi = steps.min(), steps.max()
        order = _stable_by(steps, order, s_lo, s_hi - s_lo + 1)
        i_lo, j_lo = cells[:, 0].min(), cells[:, 1].min()
        span_i, span_j = cells[:, 0].max() - i_lo + 1, cells[:, 1].max() - j_lo + 1
        if float(span_i) * float(span_j) >= 4.0 * total + float(1 << 22):  # renumber them first
            return (np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64),
                    np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), -1)
        key = (cells[:, 0] - i_lo) * span_j + (cells[:, 1] - j_lo)  # the cell, row-major
        order = _stable_by(key, order, 0, span_i * span_j)
    inc = np.full(total, -1, dtype=np.int64)  # per visit (global cell) the visit it waits for
    before = 0
    for p in range(1, total):
        g, h = order[p], order[p - 1]
        if cells[g, 0] == cells[h, 0] and cells[g, 1] == cells[h, 1] and robot[g] != robot[h]:
            inc[g] = h
            before += 1
    er = np.empty(before, dtype=np.int64)
    eq = np.empty(before, dtype=np.int64)
    ei = np.empty(before, dtype=np.int64)
    ej = np.empty(before, dtype=np.int64)
    best = np.full(n, -1, dtype=np.int64)  # per q: the latest cell of q that r waits for so far
    seen = np.full(n, -1, dtype=np.int64)  # the robot r whose scan set best[q]
    count = np.zeros(n + 1, dtype=np.int64)
    kept_g = np.empty(total, dtype=np.int64)
    k = 0
    for r in range(n):
        nk = 0
        for g in range(cell_off[r], cell_off[r + 1]):
            h = inc[g]
            if h < 0:
                continue
            q, i = robot[h], h - cell_off[robot[h]]
            if seen[q] != r:
                seen[q], best[q] = r, -1
            if i > best[q]:
                best[q] = i
                kept_g[nk] = g
                nk += 1
        # r's kept edges (in j order) by q, stably: the order (r, q, j)
        count[:] = 0
        for p in range(nk):
            count[robot[inc[kept_g[p]]] + 1] += 1
        for q in range(n):
            count[q + 1] += count[q]
        for p in range(nk):
            g = kept_g[p]
            h = inc[g]
            q = robot[h]
            at = k + count[q]
            count[q] += 1
            er[at], eq[at], ei[at], ej[at] = r, q, h - cell_off[q], g - cell_off[r]
        k += nk
    return er[:k].copy(), eq[:k].copy(), ei[:k].copy(), ej[:k].copy(), before


@njit(cache=True)
def flat_tables(cell_off, run_off, run_turn, er, eq, ei, ej):
    """The propagation's action and dependency arrays (`propagate.flatten`): (act_off, act_kind,
    act_run, dep_ptr, dep_q, dep_i, dnt_ptr, dnt_r, dnt_j). Per robot its actions as
    `actions.action_list` lists them (kinds 0 pause, 1 rotate, 2 drive; a run's drive and the
    pause after it name the run, a rotate only where the run turns); per global cell the (q, i)
    it waits for and the (r, j) its leave releases, each in the edges' order."""
    n = len(cell_off) - 1
    total = cell_off[n]
    act_off = np.zeros(n + 1, dtype=np.int64)
    for r in range(n):
        k0, k1 = run_off[r], run_off[r + 1]
        c = 1 if k1 > k0 else 0
        for k in range(k0, k1):
            c += 3 if k > k0 and run_turn[k] != 0.0 else 2
        act_off[r + 1] = act_off[r] + c
    kinds = np.zeros(act_off[n], dtype=np.int64)
    act_run = np.full(act_off[n], -1, dtype=np.int64)
    for r in range(n):
        p = act_off[r] + 1  # after the first pause
        for k in range(run_off[r], run_off[r + 1]):
            if k > run_off[r] and run_turn[k] != 0.0:
                kinds[p], act_run[p] = 1, k
                p += 1
            kinds[p], act_run[p] = 2, k
            act_run[p + 1] = k  # the pause after the drive
            p += 2
    dep_ptr, dep_at = _csr(cell_off, total, er, ej)
    dnt_ptr, dnt_at = _csr(cell_off, total, eq, ei)
    return (act_off, kinds, act_run, dep_ptr, eq[dep_at], ei[dep_at], dnt_ptr, er[dnt_at],
            ej[dnt_at])


@njit(cache=True)
def _csr(cell_off, total, robot, index):
    """Pointers per global cell `cell_off[robot] + index` and the edges in that order, stably."""
    ptr = np.zeros(total + 1, dtype=np.int64)
    for e in range(len(robot)):
        ptr[cell_off[robot[e]] + index[e] + 1] += 1
    for g in range(total):
        ptr[g + 1] += ptr[g]
    fill = ptr[:total].copy()
    at = np.empty(len(robot), dtype=np.int64)
    for e in range(len(robot)):
        g = cell_off[robot[e]] + index[e]
        at[fill[g]] = e
        fill[g] += 1
    return ptr, at
