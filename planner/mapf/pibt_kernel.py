"""One PIBT step in compiled code: every agent's next state from the current configuration.

PIBT (Okumura et al., "Priority Inheritance with Backtracking for Iterative Multi-agent Path
Finding", AIJ 2022, Alg. 1) decides the agents one at a time in priority order. Agent i takes
the best free candidate among its successors (sorted by cost-to-go, ties broken at random); if
an undecided agent k stands in that cell, k inherits i's priority and must move away (it may
not take i's cell: no swap). If k cannot, it stays, and i backtracks to its next candidate. An
agent with no candidate left stays where it is and reports failure to its parent.

The recursion is written as an explicit stack (numba compiles loops better than recursion):

    frame = (agent, pusher, sorted candidates, index of the next candidate)
    push root -> try candidates -> cell held by undecided k? push (k, agent) -> ... -> pop valid
                                   child failed? try the next candidate; none left: stay, pop invalid

The swap rule of LaCAM* (Okumura, IJCAI-23, Sec. 4) fixes PIBT's classic failure, two agents
head-on in a corridor: when agent i's best cell holds an undecided agent j, and walking the
corridor shows that i would only push j ahead until a dead end (a swap is required) while
behind i a branching cell exists (a swap is possible), i takes its candidates in reverse order
(it backs off) and pulls j into the cell it leaves. Our addition, the side-step: an agent pushed
by p takes last the candidates from which p would again need to swap with it (p would push it
ahead through a corridor that p must traverse past the agent's goal), so it steps aside at the
junction instead of fleeing back into the corridor, a livelock we met on the warehouse maps.
Both rules walk cells with unit-step distances (`use_swap` turns them on).

LaCAM's constraints come in as `fixed[a]` (-1 or the state agent a must take): those agents are
placed first and never pushed; a configuration that cannot respect them is reported as failed.
PIBT itself runs on cells; `pibt_step` turns the chosen cells into states of the model.
"""

from __future__ import annotations

import numpy as np

from planner.geometry.jit import njit

_MASK53 = 1.0 / 9007199254740992.0  # 2**-53
# Rotations model: a candidate's extra time to go (in units of two quarter turns, capped at 1)
# weighs TIE_WEIGHT against random noise in [0, TIE_NOISE): both under one step, so the step
# count decides first; some randomness stays, as PIBT needs it to spread agents over equal routes.
TIE_WEIGHT = 0.49
TIE_NOISE = 0.5


@njit(cache=True, inline="always")
def _next_random(x: np.uint64) -> np.uint64:
    """xorshift64: cheap, deterministic tie-breaking noise from the caller's seed."""
    x ^= x << np.uint64(13)
    x ^= x >> np.uint64(7)
    x ^= x << np.uint64(17)
    return x


@njit(cache=True)
def _exits(v, v_from, nbr, occ, goal_cell) -> tuple:
    """Neighbours of cell v other than v_from and dead ends where an agent rests at its goal:
    their count (capped at 2) and the last one seen."""
    count = 0
    last = -1
    for h in range(4):
        u = nbr[v, h]
        if u < 0 or u == v_from:
            continue
        deg = 0
        for hh in range(4):
            if nbr[u, hh] >= 0:
                deg += 1
        a = occ[u]
        if deg == 1 and a != -1 and goal_cell[a] == u:
            continue
        count += 1
        last = u
    return count, last


@njit(cache=True)
def _swap_required(pusher, puller, v_pusher, v_puller, nbr, occ, goal_cell, dist) -> bool:
    """Would pusher only drive puller along a corridor into a dead end (LaCAM* Sec. 4)?"""
    limit = nbr.shape[0]
    steps = 0
    while dist[pusher, v_puller] < dist[pusher, v_pusher] and steps < limit:
        steps += 1
        count, last = _exits(v_puller, v_pusher, nbr, occ, goal_cell)
        if count >= 2:
            return False  # a branching cell: the puller can step aside
        if count == 0:
            break
        v_pusher, v_puller = v_puller, last
    return dist[puller, v_pusher] < dist[puller, v_puller] and (
        dist[pusher, v_pusher] == 0 or dist[pusher, v_puller] < dist[pusher, v_pusher])


@njit(cache=True)
def _swap_possible(v_pusher, v_puller, nbr, occ, goal_cell) -> bool:
    """Walking back from v_puller away from v_pusher, is there a branching cell to swap in?"""
    origin = v_pusher
    limit = nbr.shape[0]
    steps = 0
    while v_puller != origin and steps < limit:
        steps += 1
        count, last = _exits(v_puller, v_pusher, nbr, occ, goal_cell)
        if count >= 2:
            return True
        if count == 0:
            return False
        v_pusher, v_puller = v_puller, last
    return False


@njit(cache=True, inline="always")
def _pull(f, a, st_swap, st_next, p_from, p_to, res) -> None:
    """After a backing-off agent took its first candidate, pull its swap partner into its cell."""
    j = st_swap[f]
    if j == -1 or st_next[f] != 1 or p_to[j] != -1:
        return
    here_cell = p_from[a]
    if res[here_cell] != -1 or p_to[a] == p_from[j]:
        return
    p_to[j] = p_from[a]
    res[here_cell] = j


@njit(cache=True)
def _pibt_cells(p_from, order, fixed, csucc, keys0, cdist, nbr, goal_cell, occ, res, seed, use_swap,
                p_to, noise_scale) -> bool:
    """PIBT on cells: fill `p_to` (N,) with each agent's next cell; False when `fixed` fails.

    p_from (N,) current cells; order (N,) agents by decreasing priority; fixed (N,) -1 or a forced
    next cell; csucc (V, 5) the cell itself and its 4 neighbours (-1 blocked); keys0 (N, 5) the
    cost of each of those candidates for each agent (plus random noise of `noise_scale` for ties);
    cdist (N, V) unit-step distances, nbr (V, 4) and goal_cell (N,) for the swap rule; occ/res
    (V,) work arrays, all -1 on entry.
    """
    n = p_from.shape[0]
    k_count = csucc.shape[1]
    for a in range(n):
        p_to[a] = -1
        occ[p_from[a]] = a
    ok = True
    for a in range(n):  # the constrained agents first (LaCAM's low-level constraints)
        s = fixed[a]
        if s < 0:
            continue
        c = s
        k = occ[c]
        if res[c] != -1 or (k != -1 and k != a and fixed[k] >= 0 and fixed[k] == p_from[a]):
            ok = False
            break
        p_to[a] = s
        res[c] = a
    if ok:
        x = np.uint64(seed) | np.uint64(1)
        st_agent = np.empty(n, dtype=np.int64)
        st_pusher = np.empty(n, dtype=np.int64)
        st_next = np.empty(n, dtype=np.int64)
        st_cand = np.empty((n, k_count), dtype=np.int64)
        st_swap = np.empty(n, dtype=np.int64)
        st_tmp = np.empty(k_count, dtype=np.int64)
        st_late = np.empty(k_count, dtype=np.int64)
        keys = np.empty(k_count, dtype=np.float64)
        for idx in range(n):
            root = order[idx]
            if p_to[root] != -1:
                continue
            depth = 0
            returning = False
            child_ok = False
            pushed = True  # a new frame is on top: sort its candidates
            st_agent[0], st_pusher[0] = root, -1
            depth = 1
            while depth > 0:
                f = depth - 1
                a = st_agent[f]
                if pushed:
                    pushed = False
                    here = p_from[a]
                    for k in range(k_count):
                        t = csucc[here, k]
                        st_cand[f, k] = t
                        x = _next_random(x)
                        noise = np.float64(x >> np.uint64(11)) * _MASK53
                        keys[k] = np.inf if t < 0 else keys0[a, k] + noise_scale * noise
                    for k in range(1, k_count):  # insertion sort, K <= 5
                        kk, tt = keys[k], st_cand[f, k]
                        m = k - 1
                        while m >= 0 and keys[m] > kk:
                            keys[m + 1] = keys[m]
                            st_cand[f, m + 1] = st_cand[f, m]
                            m -= 1
                        keys[m + 1] = kk
                        st_cand[f, m + 1] = tt
                    st_next[f] = 0
                    st_swap[f] = -1
                    pusher = st_pusher[f]
                    if use_swap and pusher != -1:  # side-step: do not flee into the pusher's corridor
                        m = 0
                        late = 0
                        for k in range(k_count):  # keep the order; blocked (-1) stay last
                            t = st_cand[f, k]
                            if t >= 0 and t != here and _swap_required(
                                    pusher, a, here, t, nbr, occ, goal_cell, cdist):
                                st_late[late] = t
                                late += 1
                            elif t >= 0:
                                st_tmp[m] = t
                                m += 1
                        for k in range(late):
                            st_tmp[m] = st_late[k]
                            m += 1
                        for k in range(m):
                            st_cand[f, k] = st_tmp[k]
                        for k in range(m, k_count):
                            st_cand[f, k] = -1
                    if use_swap and st_cand[f, 0] >= 0:
                        j = occ[st_cand[f, 0]]
                        if (j != -1 and j != a and p_to[j] == -1
                                and _swap_required(a, j, here, st_cand[f, 0], nbr, occ, goal_cell, cdist)
                                and _swap_possible(st_cand[f, 0], here, nbr, occ, goal_cell)):
                            st_swap[f] = j
                            m = 0  # the valid candidates come first (blocked ones sort last)
                            while m < k_count and st_cand[f, m] >= 0:
                                m += 1
                            for k in range(m // 2):  # back off: the worst candidate first
                                tt = st_cand[f, k]
                                st_cand[f, k] = st_cand[f, m - 1 - k]
                                st_cand[f, m - 1 - k] = tt
                if returning:
                    returning = False
                    if child_ok:  # the pushed agent moved away: this frame is valid
                        _pull(f, a, st_swap, st_next, p_from, p_to, res)
                        depth -= 1
                        returning = True
                        continue
                pusher = st_pusher[f]
                here_cell = p_from[a]
                descended = False
                placed = False
                while st_next[f] < k_count:
                    t = st_cand[f, st_next[f]]
                    st_next[f] += 1
                    if t < 0:
                        continue
                    c = t
                    if res[c] != -1:
                        continue
                    if pusher != -1 and c == p_from[pusher]:
                        continue
                    k = occ[c]
                    if k != -1 and k != a and p_to[k] != -1 and p_to[k] == here_cell:
                        continue  # k already moves into our cell: that would be a swap
                    p_to[a] = t
                    res[c] = a
                    if k != -1 and k != a and p_to[k] == -1:
                        st_agent[depth], st_pusher[depth] = k, a
                        depth += 1
                        pushed = True
                        descended = True
                    else:
                        placed = True
                    break
                if descended:
                    continue
                if placed:
                    _pull(f, a, st_swap, st_next, p_from, p_to, res)
                    depth -= 1
                    returning = True
                    child_ok = True
                    continue
                # no candidate left: stay; a constrained agent moving in here cannot be honoured
                holder = res[here_cell]
                if holder != -1 and holder != a and fixed[holder] >= 0:
                    ok = False
                p_to[a] = p_from[a]
                res[here_cell] = a
                depth -= 1
                returning = True
                child_ok = False
            if not ok:
                break
    return ok


@njit(cache=True)
def _quarters(h_from, h_to) -> int:
    d = (h_to - h_from) % 4
    return 2 if d == 2 else (0 if d == 0 else 1)


@njit(cache=True, inline="always")
def _rot_to_go(a, v, h, cells, cdist, goal_cell, rot, fwd, half) -> float:
    """The rotations model's cost-to-go bound from cell v facing h (planner.mapf.space)."""
    g = goal_cell[a]
    di, dj = cells[g, 0] - cells[v, 0], cells[g, 1] - cells[v, 1]
    ai = 1 if h == 0 else (-1 if h == 2 else 0)
    aj = 1 if h == 1 else (-1 if h == 3 else 0)
    f = di * ai + dj * aj
    lateral = -di * aj + dj * ai
    turn = half if f < 0 else (rot if lateral != 0 else 0)
    return fwd * cdist[a, v] + turn


@njit(cache=True)
def pibt_step(q_from, order, fixed, loc, cells, cdist, csucc, nbr, goal_cell, ticks, rotations,
              occ, res, seed, use_swap, q_to) -> bool:
    """Fill `q_to` (N,) with each agent's next state; False when `fixed` cannot be respected.

    q_from (N,) states; fixed (N,) -1 or a forced next state; loc (S,) cell of a state; cells (V, 2)
    their (i, j); cdist (N, V) unit-step distances; ticks (wait, quarter turn, forward, half turn)
    for the rotations model's cost-to-go bound (planner.mapf.space); `rotations` selects the
    model. PIBT runs on cells: a candidate cell costs 1 + its distance in steps; in the rotations
    model ties among those are broken by the robot's time to go through it (the turn needed to
    face it, the drive, and the time to go from the state it arrives in, facing the way it moved),
    so a robot goes straight where that costs no step. A rotations-model agent arrives facing
    its move.
    """
    n = q_from.shape[0]
    p_from = np.empty(n, dtype=np.int64)
    p_fixed = np.empty(n, dtype=np.int64)
    keys0 = np.empty((n, 5), dtype=np.float64)
    wait, rot, fwd, half = ticks[0], ticks[1], ticks[2], ticks[3]
    for a in range(n):
        q = q_from[a]
        v = loc[q]
        p_from[a] = v
        p_fixed[a] = -1 if fixed[a] < 0 else loc[fixed[a]]
        low = np.inf
        for k in range(5):
            u = csucc[v, k]
            if u < 0:
                keys0[a, k] = np.inf
            elif not rotations:
                keys0[a, k] = 1.0 + cdist[a, u]
            elif k == 0:
                keys0[a, k] = wait + _rot_to_go(a, v, q % 4, cells, cdist, goal_cell, rot, fwd, half)
            else:
                h, d = q % 4, k - 1
                quarters = _quarters(h, d)
                turn = 0 if quarters == 0 else (rot if quarters == 1 else half)
                keys0[a, k] = turn + fwd + _rot_to_go(a, u, d, cells, cdist, goal_cell, rot, fwd, half)
            if rotations and u >= 0:
                low = min(low, keys0[a, k])
        if rotations:  # steps to go first; the robot's time to go (turns included) tips ties
            for k in range(5):
                u = csucc[v, k]
                if u >= 0:
                    extra = min(1.0, (keys0[a, k] - low) / (2.0 * rot))  # a quarter turn: 0.5
                    keys0[a, k] = 1.0 + cdist[a, u] + TIE_WEIGHT * extra
    p_to = np.empty(n, dtype=np.int64)
    ok = _pibt_cells(p_from, order, p_fixed, csucc, keys0, cdist, nbr, goal_cell, occ, res, seed,
                     use_swap, p_to, TIE_NOISE if rotations else 1.0)
    if ok and not rotations:
        for a in range(n):
            q_to[a] = p_to[a]
    elif ok:  # rotations: a move arrives facing its direction (the turn is folded in)
        for a in range(n):
            v, u = p_from[a], p_to[a]
            if fixed[a] >= 0:
                q_to[a] = fixed[a]
            elif u == v:
                q_to[a] = q_from[a]
            else:
                d = 0
                while nbr[v, d] != u:
                    d += 1
                q_to[a] = 4 * u + d
    for a in range(n):
        occ[p_from[a]] = -1
        if p_to[a] >= 0:
            res[p_to[a]] = -1
    return ok
