"""The event propagation of `predict.py` as one numba kernel over flat arrays.

Same events, same order, same floats as the plain-Python propagation it replaced (kept as the
reference in tests/controller/fleet/predict_reference.py; equal to 1e-9 s on random ADGs):

- the ADG as CSR arrays: per robot its cells at `cell_off[r] ..`, its runs and actions at
  `run_off[r] ..`, `act_off[r] ..`; per global cell the dependencies (q, i) it waits for and the
  dependents (r, j) a leave of it may release, in the ADG's order;
- a binary heap of (t, kind, seq, robot, cell), ordered by (t, kind, seq) like the tuples of
  `heapq` (seq is unique);
- per robot the items of its current move, walked lazily: its leaves and its checks are each
  in time order along the run, so the next item is the least of the two streams' heads and the
  move's end (the order the reference gets by sorting them all). A move cut short by a brake
  costs only the cells it reached; entry times (no events) are written once at the end from a
  log of the moves, each cell from the last move planned over it;
- leaves of cells no robot waits for are done when they become the robot's next item, off the
  heap, and counted as the events they were (the leave and its deferred release).

The S-curve of `scurve.py` is repeated as njit functions in `timing.py` (same closed forms,
same operations); `controller.fleet.scurve` stays the one the followers use.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controller.fleet import visits
from controller.fleet.adg import ActionGraph
from controller.fleet.timing import sc_deviation, sc_duration, sc_make, sc_prep, sc_time_at_p
from planner.geometry.jit import njit

RELEASE, LEAVE, END, DECIDE, CHECK = -1, 0, 1, 2, 3
PAUSE, ROTATE, DRIVE = 0, 1, 2


# -- the heap of (t, kind, seq, robot, cell) ---------------------------------------------------
@njit(cache=True, inline="always")
def _less(ht, hk, hs, a, b):
    if ht[a] != ht[b]:
        return ht[a] < ht[b]
    if hk[a] != hk[b]:
        return hk[a] < hk[b]
    return hs[a] < hs[b]


@njit(cache=True, inline="always")
def _swap(ht, hk, hs, hr, hm, a, b):
    ht[a], ht[b] = ht[b], ht[a]
    hk[a], hk[b] = hk[b], hk[a]
    hs[a], hs[b] = hs[b], hs[a]
    hr[a], hr[b] = hr[b], hr[a]
    hm[a], hm[b] = hm[b], hm[a]


@njit(cache=True, inline="always")
def _push(ht, hk, hs, hr, hm, size, t, kind, seq, r, m):
    k = size
    ht[k], hk[k], hs[k], hr[k], hm[k] = t, kind, seq, r, m
    while k > 0:
        parent = (k - 1) // 2
        if _less(ht, hk, hs, k, parent):
            _swap(ht, hk, hs, hr, hm, k, parent)
            k = parent
        else:
            break
    return size + 1


@njit(cache=True, inline="always")
def _pop(ht, hk, hs, hr, hm, size):
    """Move the least entry to index size - 1 (read it there); the new size."""
    last = size - 1
    _swap(ht, hk, hs, hr, hm, 0, last)
    k = 0
    while True:
        c = 2 * k + 1
        if c >= last:
            break
        if c + 1 < last and _less(ht, hk, hs, c + 1, c):
            c += 1
        if _less(ht, hk, hs, c, k):
            _swap(ht, hk, hs, hr, hm, c, k)
            k = c
        else:
            break
    return last


# -- the propagation ---------------------------------------------------------------------------
# A robot's current move, per robot: pf[r] (floats) and pk[r] (ints), by these columns.
T0, X0, TGT, NOW, CURVE, LT, CT, ET, QT, PREP = 0, 1, 2, 3, 4, 10, 11, 12, 13, 14  # pf: CURVE ..
# CURVE + 5 the move's curve, PREP .. PREP + 12 its sc_prep
RA, RB, CLK, LCUR, CCUR, LM, CM, QK, QM, BAD, FRESH, CLS = 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11  # pk
NEVER = 1 << 62  # zero_at of a cell not released yet
GO_NONE, GO_EMIT, GO_ACTION, GO_DRIVE, GO_RESUME = 0, 1, 2, 3, 4  # what a robot does after an event


@njit(cache=True, inline="always")
def _curve(pf, r):
    return (pf[r, CURVE], pf[r, CURVE + 1], pf[r, CURVE + 2], pf[r, CURVE + 3], pf[r, CURVE + 4],
            pf[r, CURVE + 5])


@njit(cache=True, inline="always")
def _prep(pf, r):
    return (pf[r, PREP], pf[r, PREP + 1], pf[r, PREP + 2], pf[r, PREP + 3], pf[r, PREP + 4],
            pf[r, PREP + 5], pf[r, PREP + 6], pf[r, PREP + 7], pf[r, PREP + 8], pf[r, PREP + 9],
            pf[r, PREP + 10], pf[r, PREP + 11], pf[r, PREP + 12])


@njit(cache=True, inline="always")
def _before(t1, k1, m1, t2, k2, m2):
    """(t1, k1, m1) < (t2, k2, m2), as Python compares the tuples."""
    return t1 < t2 or (t1 == t2 and (k1 < k2 or (k1 == k2 and m1 < m2)))


@njit(cache=True, inline="always")
def _next_leave(r, pf, pk, memo, geo):
    """The move's next leave item (pf LT, pk LM; LM = -1: none left), walking its cells on from
    the cursor: a leave of each cell not yet left whose exit point the move reaches."""
    a, b = pk[r, RA], pk[r, RB]
    c, rho = geo[0], geo[1]
    t0, x0, target, now = pf[r, T0], pf[r, X0], pf[r, TGT], pf[r, NOW]
    m = pk[r, LCUR]
    fresh, cls = pk[r, FRESH], pk[r, CLS]
    while m < b:
        xl = (m - a + 0.5) * c + rho
        if not xl <= target + 1e-12:
            break
        # a whole run from rest (fresh >= 0): the same curve and point as every such run's
        v = memo[cls, fresh, m - a, 0] if fresh >= 0 else math.nan
        if math.isnan(v):
            v = sc_time_at_p(_prep(pf, r), xl - x0)
            if fresh >= 0:
                memo[cls, fresh, m - a, 0] = v
        t = t0 + v
        m += 1
        if t >= now - 1e-12:
            if t < pf[r, LT]:
                pk[r, BAD] += 1  # (a crossing earlier than the cell's before it: cannot happen)
            pk[r, LCUR], pk[r, LM], pf[r, LT] = m, m - 1, t
            return
    pk[r, LCUR], pk[r, LM] = m, -1


@njit(cache=True, inline="always")
def _next_check(r, pf, pk, geo, tick, lim, cell_off, zero_at):
    """The move's next check item (pf CT, pk CM; CM = -1: none left): the deviation instant of
    each cell ahead, within the move, that was not released when the move was planned."""
    a, b = pk[r, RA], pk[r, RB]
    c, rho, margin = geo[0], geo[1], geo[2]
    t0, x0, target, now = pf[r, T0], pf[r, X0], pf[r, TGT], pf[r, NOW]
    base = cell_off[r]
    m = pk[r, CCUR]
    while m <= b:
        xi = (m - a - 0.5) * c - rho
        if xi > x0:
            xs = xi - margin
            if not xs < target - 1e-12:
                break
            if zero_at[base + m] >= pk[r, CLK]:  # not released at the plan's instant
                short = sc_make(max(xs - x0, 0.0), lim[r, 0], lim[r, 1], lim[r, 2])
                tc = t0 + sc_deviation(short, _curve(pf, r))
                if tick > 0:
                    tc = math.floor(tc / tick + 1e-9) * tick
                t = max(tc, now)
                if t < pf[r, CT]:
                    pk[r, BAD] += 1  # (an earlier deviation for a farther stop: cannot happen)
                pk[r, CCUR], pk[r, CM], pf[r, CT] = m + 1, m, t
                return
        m += 1
    pk[r, CCUR], pk[r, CM] = m, -1


@njit(cache=True, inline="always")
def _emit(r, pf, pk):
    """The robot's next item (pf QT, pk QK, QM): the least of its end and the two streams'
    heads, by (t, kind, cell). Each stream is in time order, so this merge is the sort of all
    the move's items at once (the plain reference's)."""
    t, k, m = pf[r, ET], END, -1
    if pk[r, LM] >= 0 and _before(pf[r, LT], LEAVE, pk[r, LM], t, k, m):
        t, k, m = pf[r, LT], LEAVE, pk[r, LM]
    if pk[r, CM] >= 0 and _before(pf[r, CT], CHECK, pk[r, CM], t, k, m):
        t, k, m = pf[r, CT], CHECK, pk[r, CM]
    pf[r, QT], pk[r, QK], pk[r, QM] = t, k, m


@njit(cache=True, inline="always")
def _free_leaves(r, pf, pk, memo, geo, tick, cell_off, dnt_ptr, leave, left, ctr):
    """Leaves of cells no robot waits for, while they are the robot's next item: done here,
    off the heap (they release nobody, and only the robot's own items, which come after them,
    read them). Counted as the events (the leave and its deferred release) they would be."""
    while pk[r, QK] == LEAVE:
        m = pk[r, QM]
        g = cell_off[r] + m
        if dnt_ptr[g] != dnt_ptr[g + 1]:
            return
        t = pf[r, QT]
        leave[g] = t
        left[r] = m + 1
        ctr[2] += 1
        if tick > 0 and math.ceil(t / tick - 1e-9) * tick > t:
            ctr[2] += 1
        _next_leave(r, pf, pk, memo, geo)
        _emit(r, pf, pk)


@njit(cache=True, inline="always")
def _plan_drive(r, now, geo, tick, lim, cell_off, run_a, run_b, act_run, act_off, st_index,
                st_start, st_x0, st_target, left, zero_at, ctr, lg, pf, pk, memo):
    """A new rest-to-rest move of the drive under way, from (st_start, st_x0) to st_target (nan:
    the run's end), planned at `now`. Its items are walked lazily (`_next_leave`,
    `_next_check`): a move cut short by a brake costs only the cells it reached. Its entry
    times are written from the log `lg` at the end (`_write_enters`)."""
    ci = act_off[r] + st_index[r]
    ru = act_run[ci]
    a, b = run_a[ru], run_b[ru]
    target = (b - a) * geo[0] if math.isnan(st_target[r]) else st_target[r]
    x0, t0 = st_x0[r], st_start[r]
    full = sc_make(target - x0, lim[r, 0], lim[r, 1], lim[r, 2])
    pf[r, T0], pf[r, X0], pf[r, TGT], pf[r, NOW] = t0, x0, target, now
    for q in range(6):
        pf[r, CURVE + q] = full[q]
    prep = sc_prep(full)
    for q in range(13):
        pf[r, PREP + q] = prep[q]
    pf[r, LT], pf[r, CT], pf[r, ET] = -math.inf, -math.inf, t0 + sc_duration(full)
    pk[r, RA], pk[r, RB], pk[r, CLK] = a, b, ctr[0]
    pk[r, LCUR], pk[r, CCUR] = max(a, left[r]), a + 1
    fresh = x0 == 0.0 and target == (b - a) * geo[0] and b - a < memo.shape[1]
    pk[r, FRESH] = b - a if fresh else -1
    p = ctr[1]
    lg[p, 0], lg[p, 1], lg[p, 2], lg[p, 3], lg[p, 4], lg[p, 5] = r, t0, x0, target, now, ru
    ctr[1] = p + 1
    _next_leave(r, pf, pk, memo, geo)
    _next_check(r, pf, pk, geo, tick, lim, cell_off, zero_at)
    _emit(r, pf, pk)


@njit(cache=True)
def _write_enters(lg, count, geo, lim, cell_off, run_a, run_b, enter, pk, memo):
    """Each cell's entry time from the last move that was planned over it and entered it after
    its plan's instant (the moves of the log, latest first; a move's entry times rise along
    the run, so each stops at its first entry before its instant)."""
    c, rho = geo[0], geo[1]
    done = np.zeros(len(enter), dtype=np.bool_)
    for p in range(count - 1, -1, -1):
        r, ru = int(lg[p, 0]), int(lg[p, 5])
        t0, x0, target, now = lg[p, 1], lg[p, 2], lg[p, 3], lg[p, 4]
        a, b = run_a[ru], run_b[ru]
        prep = sc_prep(sc_make(target - x0, lim[r, 0], lim[r, 1], lim[r, 2]))
        fresh = b - a if x0 == 0.0 and target == (b - a) * c and b - a < memo.shape[1] else -1
        cls = pk[r, CLS]
        # the last k in 1 .. b - a whose entry point (k - 1/2) c - rho is within the move
        k = min(max(int(math.floor((target + 1e-12 + rho) / c + 0.5)), 0), b - a)
        while k < b - a and (k + 0.5) * c - rho <= target + 1e-12:
            k += 1
        while k >= 1 and not (k - 0.5) * c - rho <= target + 1e-12:
            k -= 1
        g0 = cell_off[r] + a
        while k >= 1:
            xi = (k - 0.5) * c - rho
            if not xi > x0:
                break
            if not done[g0 + k]:
                if fresh < 0:
                    te = t0 + sc_time_at_p(prep, xi - x0)
                else:  # a whole run from rest (memo as in _next_leave)
                    v = memo[cls, fresh, k, 1]
                    if math.isnan(v):
                        v = sc_time_at_p(prep, xi - x0)
                        memo[cls, fresh, k, 1] = v
                    te = t0 + v
                if te < now - 1e-12:
                    break
                enter[g0 + k] = te
                done[g0 + k] = True
            k -= 1


@njit(cache=True)
def propagate(now0, geo, tick, lim, cell_off, run_off, run_a, run_b, run_turn, act_off, act_kind,
              act_run, dep_ptr, dep_q, dep_i, dnt_ptr, dnt_r, dnt_j, st_index, st_start, st_x0,
              st_target, st_hold, left, st_done, lim_cls):
    """Propagate from the state arrays (changed in place); returns (arrival, enter, leave, holds,
    hold_s, waiting_on, events, bad). `lim[r]`: v, a, j, t_p, v_i, alpha, jerk_ang; `lim_cls[r]`
    numbers robot r's limits (bitwise-equal rows, one number); `bad` counts items out of time
    order within a stream (0, or the result is not the sort's)."""
    n = len(cell_off) - 1
    total = cell_off[n]
    enter = np.full(total, np.nan)
    leave = np.full(total, np.nan)
    arrival = np.full(n, np.nan)
    holds = np.zeros(n, dtype=np.int64)
    hold_s = np.zeros(n)
    waiting_on = np.full(n, -1, dtype=np.int64)
    remaining = np.zeros(total, dtype=np.int64)
    zero_at = np.full(total, -1, dtype=np.int64)  # when (ctr[0]) its count reached 0
    for g in range(total):
        cnt = 0
        for e in range(dep_ptr[g], dep_ptr[g + 1]):
            if left[dep_q[e]] <= dep_i[e]:
                cnt += 1
        remaining[g] = cnt
        if cnt:
            zero_at[g] = NEVER
    cap = n + total + 1
    ht = np.empty(cap)
    hk = np.empty(cap, dtype=np.int64)
    hs = np.empty(cap, dtype=np.int64)
    hr = np.empty(cap, dtype=np.int64)
    hm = np.empty(cap, dtype=np.int64)
    size = 0
    pf = np.zeros((n, PREP + 13))
    pk = np.zeros((n, 12), dtype=np.int64)
    pk[:, CLS] = lim_cls
    # Times along whole runs from rest, per class of equal limits (lim_cls), run length and
    # cell: computed once, read by every such move (nan: not yet).
    longest = 0
    for ru in range(len(run_a)):
        longest = max(longest, run_b[ru] - run_a[ru])
    classes = lim_cls.max() + 1 if n else 1
    top = min(longest, 128, int(math.sqrt(2e6 / classes)))
    memo = np.full((classes, top + 1, top + 1, 2), np.nan)
    ctr = np.zeros(3, dtype=np.int64)  # the release clock, the moves logged, events off the heap
    lg = np.empty((4 * n + 64, 6))  # the moves planned: r, t0, x0, target, now, run
    seq = 0
    for r in range(n):
        nact = act_off[r + 1] - act_off[r]
        if nact == 0:
            arrival[r] = 0.0
            continue
        if st_index[r] >= nact:
            arrival[r] = st_done[r]
            continue
        h = st_hold[r]
        if h >= 0 and remaining[cell_off[r] + h] > 0:
            waiting_on[r] = h
            continue
        if h >= 0:
            st_start[r] = max(st_start[r], now0)
            st_x0[r], st_target[r] = st_target[r], math.nan
            st_hold[r] = -1
        _plan_action(r, now0, geo, tick, lim, cell_off, run_a, run_b, run_turn, act_off, act_kind,
                     act_run, st_index, st_start, st_x0, st_target, left, zero_at, ctr, lg, pf, pk, memo)
        _free_leaves(r, pf, pk, memo, geo, tick, cell_off, dnt_ptr, leave, left, ctr)
        size = _push(ht, hk, hs, hr, hm, size, pf[r, QT], pk[r, QK], seq, r, -2)
        seq += 1
    events = 0
    # Deferred releases come in time order (each at the tick after a leave, and leaves are
    # popped in time order): a queue of their own, merged with the heap by (t, kind, seq).
    qt = np.empty(total + 1)
    qs = np.empty(total + 1, dtype=np.int64)
    qr = np.empty(total + 1, dtype=np.int64)
    qm = np.empty(total + 1, dtype=np.int64)
    q_head, q_tail = 0, 0
    while size > 0 or q_head < q_tail:
        if ctr[1] + n + 2 > lg.shape[0]:  # room for the moves one event can plan
            grown = np.empty((2 * lg.shape[0], 6))
            grown[:ctr[1]] = lg[:ctr[1]]
            lg = grown
        if q_head < q_tail and (size == 0 or _before(qt[q_head], RELEASE, qs[q_head], ht[0], hk[0],
                                                     hs[0])):
            t, kind, r, mm = qt[q_head], RELEASE, qr[q_head], qm[q_head]
            q_head += 1
        else:
            size = _pop(ht, hk, hs, hr, hm, size)
            t, kind, r, mm = ht[size], hk[size], hr[size], hm[size]
        events += 1
        # What robot r does next, at the end of the loop (each helper has one call site there,
        # so the inlined code is not repeated per branch), and a cell whose leave releases its
        # dependents now (-1: none).
        then, g_rel = GO_EMIT, -1
        if kind == RELEASE:
            then, g_rel = GO_NONE, cell_off[r] + mm
        elif kind == DECIDE:  # the tick at which the follower acts on an action's end
            if mm == -3:  # a drive after a turn: planned with the releases seen by now
                then = GO_ACTION
            elif remaining[cell_off[r] + mm] > 0:  # at the stop, still not released: hold
                waiting_on[r] = mm
                then = GO_NONE
            else:  # released by the tick it stopped at: on from the stop, as if at once
                st_x0[r], st_target[r], st_hold[r] = st_target[r], math.nan, -1
                then = GO_DRIVE
        else:
            m = pk[r, QM]
            base = cell_off[r]
            if kind == LEAVE:
                leave[base + m] = t
                left[r] = m + 1
                t_eff = math.ceil(t / tick - 1e-9) * tick if tick > 0 else t
                if t_eff <= t:
                    g_rel = base + m
                elif q_tail < len(qt) and (q_head == q_tail or t_eff >= qt[q_tail - 1]):
                    qt[q_tail], qs[q_tail], qr[q_tail], qm[q_tail] = t_eff, seq, r, m
                    q_tail += 1
                    seq += 1
                else:  # (out of time order: cannot happen; the heap keeps it exact anyway)
                    size = _push(ht, hk, hs, hr, hm, size, t_eff, RELEASE, seq, r, m)
                    seq += 1
            elif kind == CHECK:
                if remaining[base + m] > 0:  # not released: brake to the stop before cell m
                    st_target[r] = (m - pk[r, RA] - 0.5) * geo[0] - geo[1] - geo[2]
                    holds[r] += 1
                    then = GO_DRIVE
                else:
                    _next_check(r, pf, pk, geo, tick, lim, cell_off, zero_at)
            elif kind == END:
                then = GO_NONE
                ci = act_off[r] + st_index[r]
                if act_kind[ci] == DRIVE and not math.isnan(st_target[r]):
                    a, b = pk[r, RA], pk[r, RB]
                    hm_ = -1
                    for k in range(1, b - a + 1):
                        if abs((k - 0.5) * geo[0] - geo[1] - geo[2] - st_target[r]) < 1e-9:
                            hm_ = a + k
                            break
                    st_hold[r] = hm_
                    st_start[r] = t
                    t_k = math.ceil(t / tick - 1e-9) * tick if tick > 0 else t
                    if t_k > t:  # the follower sees it has stopped at its next tick
                        size = _push(ht, hk, hs, hr, hm, size, t_k, DECIDE, seq, r, hm_)
                        seq += 1
                    elif remaining[base + hm_] > 0:
                        waiting_on[r] = hm_
                    else:
                        then = GO_RESUME
                else:  # the next action
                    st_index[r] += 1
                    if st_index[r] >= act_off[r + 1] - act_off[r]:
                        arrival[r] = t
                        st_done[r] = t
                    else:
                        st_start[r], st_x0[r], st_target[r], st_hold[r] = t, 0.0, math.nan, -1
                        ci = act_off[r] + st_index[r]
                        t_k = math.ceil(t / tick - 1e-9) * tick if tick > 0 else t
                        if act_kind[ci] == DRIVE and act_kind[ci - 1] == ROTATE and t_k > t:
                            # the follower starts this drive at the tick it sees the turn end,
                            # with what it knows then (its start time stays the turn's end)
                            size = _push(ht, hk, hs, hr, hm, size, t_k, DECIDE, seq, r, -3)
                            seq += 1
                        else:
                            then = GO_ACTION
        if g_rel >= 0:  # the dependents of the cell left: those now free to enter go on
            for e in range(dnt_ptr[g_rel], dnt_ptr[g_rel + 1]):
                rr, j = dnt_r[e], dnt_j[e]
                gj = cell_off[rr] + j
                remaining[gj] -= 1
                if remaining[gj] == 0:
                    zero_at[gj] = ctr[0]
                    ctr[0] += 1
                    if waiting_on[rr] == j:
                        size, seq = _resume(rr, t, size, seq, ht, hk, hs, hr, hm, geo, tick, lim,
                                            cell_off, run_a, run_b, act_run, act_off, st_index,
                                            st_start, st_x0, st_target, st_hold, left, zero_at, ctr,
                                            lg, pf, pk, memo, waiting_on, hold_s, leave, dnt_ptr)
        if kind == LEAVE:
            _next_leave(r, pf, pk, memo, geo)
        if then == GO_NONE:
            continue
        if then == GO_RESUME:
            size, seq = _resume(r, t, size, seq, ht, hk, hs, hr, hm, geo, tick, lim, cell_off,
                                run_a, run_b, act_run, act_off, st_index, st_start, st_x0,
                                st_target, st_hold, left, zero_at, ctr, lg, pf, pk, memo, waiting_on,
                                hold_s, leave, dnt_ptr)
            continue
        if then == GO_ACTION:
            _plan_action(r, t, geo, tick, lim, cell_off, run_a, run_b, run_turn, act_off, act_kind,
                         act_run, st_index, st_start, st_x0, st_target, left, zero_at, ctr, lg,
                         pf, pk, memo)
        elif then == GO_DRIVE:
            _plan_drive(r, t, geo, tick, lim, cell_off, run_a, run_b, act_run, act_off, st_index,
                        st_start, st_x0, st_target, left, zero_at, ctr, lg, pf, pk, memo)
        else:  # after a leave or a check passed: the robot's next item
            _emit(r, pf, pk)
        _free_leaves(r, pf, pk, memo, geo, tick, cell_off, dnt_ptr, leave, left, ctr)
        size = _push(ht, hk, hs, hr, hm, size, pf[r, QT], pk[r, QK], seq, r, -2)
        seq += 1
    _write_enters(lg, ctr[1], geo, lim, cell_off, run_a, run_b, enter, pk, memo)
    return (arrival, enter, leave, holds, hold_s, waiting_on, events + ctr[2],
            int(pk[:, BAD].sum()))


@njit(cache=True, inline="always")
def _plan_action(r, now, geo, tick, lim, cell_off, run_a, run_b, run_turn, act_off, act_kind,
                 act_run, st_index, st_start, st_x0, st_target, left, zero_at, ctr, lg, pf, pk, memo):
    ci = act_off[r] + st_index[r]
    kind = act_kind[ci]
    if kind == DRIVE:
        _plan_drive(r, now, geo, tick, lim, cell_off, run_a, run_b, act_run, act_off, st_index,
                    st_start, st_x0, st_target, left, zero_at, ctr, lg, pf, pk, memo)
        return
    if kind == PAUSE:
        dur = max(lim[r, 3] - st_x0[r], 0.0)
    else:
        angle = abs(run_turn[act_run[ci]]) - st_x0[r]
        dur = sc_duration(sc_make(max(angle, 0.0), lim[r, 4], lim[r, 5], lim[r, 6]))
    pk[r, LM], pk[r, CM] = -1, -1
    pf[r, ET] = pf[r, QT] = st_start[r] + dur
    pk[r, QK], pk[r, QM] = END, -1


@njit(cache=True)
def _resume(r, t, size, seq, ht, hk, hs, hr, hm, geo, tick, lim, cell_off, run_a, run_b, act_run,
            act_off, st_index, st_start, st_x0, st_target, st_hold, left, zero_at, ctr, lg, pf, pk, memo,
            waiting_on, hold_s, leave, dnt_ptr):
    """A held robot's cell is released: on from the stop, now; or, for a robot stalled while it
    held (a re-prediction's snapshot starts it at the stall's end, `st_start` > t), at the tick
    the stall ends, deciding then with the releases seen by then."""
    if st_start[r] > t:
        waiting_on[r] = -1
        size = _push(ht, hk, hs, hr, hm, size, st_start[r], DECIDE, seq, r, st_hold[r])
        return size, seq + 1
    hold_s[r] += t - st_start[r]
    st_start[r], st_x0[r], st_target[r], st_hold[r] = t, st_target[r], math.nan, -1
    waiting_on[r] = -1
    _plan_drive(r, t, geo, tick, lim, cell_off, run_a, run_b, act_run, act_off, st_index,
                st_start, st_x0, st_target, left, zero_at, ctr, lg, pf, pk, memo)
    _free_leaves(r, pf, pk, memo, geo, tick, cell_off, dnt_ptr, leave, left, ctr)
    size = _push(ht, hk, hs, hr, hm, size, pf[r, QT], pk[r, QK], seq, r, -2)
    return size, seq + 1


@dataclass(frozen=True, eq=False)
class FlatGraph:
    """An ADG and its robots' actions as the kernel's CSR arrays (module docstring)."""

    cell_off: np.ndarray  # (N + 1,) robot r's cells are global cells cell_off[r] ..
    run_off: np.ndarray  # (N + 1,) its runs run_off[r] .. (a, b indices into its own cells)
    run_a: np.ndarray
    run_b: np.ndarray
    run_turn: np.ndarray
    act_off: np.ndarray  # (N + 1,) its actions act_off[r] ..; act_run: global run index
    act_kind: np.ndarray
    act_run: np.ndarray
    dep_ptr: np.ndarray  # per global cell: the (q, i) it waits for
    dep_q: np.ndarray
    dep_i: np.ndarray
    dnt_ptr: np.ndarray  # per global cell: the (r, j) its leave may release, in the ADG's order
    dnt_r: np.ndarray
    dnt_j: np.ndarray


def flatten(adg: ActionGraph) -> FlatGraph:
    """The flat arrays of `adg` (computed once per graph and kept on it)."""
    cached = adg.__dict__.get("_flat")
    if cached is not None:
        return cached
    tb = adg.tables
    cell_off, run_off = tb.cell_off, tb.run_off
    run_a, run_b, run_turn = tb.run_a, tb.run_b, tb.turn
    (act_off, kinds, act_run, dep_ptr, dep_q, dep_i, dnt_ptr, dnt_r,
     dnt_j) = visits.flat_tables(cell_off, run_off, run_turn, *adg.dep_edges)
    flat = FlatGraph(cell_off, run_off, run_a, run_b, run_turn, act_off, kinds, act_run, dep_ptr,
                     dep_q, dep_i, dnt_ptr, dnt_r, dnt_j)
    adg.__dict__["_flat"] = flat
    return flat
