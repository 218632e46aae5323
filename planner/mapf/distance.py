"""Distance tables: per agent, the cost-to-go from every state to its goal (any heading there).

One backward search per agent from its goal: breadth-first over the 4-neighbour table in the
grid model (its moves are undirected), Dijkstra with a binary heap over the reversed state graph
in the rotations model (its ticks differ; a forward move is not reversible).
The table is compact, `int32[N, S]` over the free cells' states only:
1000 agents on warehouse-20-40-10-2-2 (38,756 free cells) take 155 MB in the grid model, four
times that with headings. `UNREACHABLE` marks states that cannot reach the goal.
"""

from __future__ import annotations

import time

import numpy as np

from planner.geometry.jit import njit
from planner.mapf.graph import StateGraph

UNREACHABLE = np.int32(2**30)
CHUNK = 32  # agents per compiled call, between deadline checks


@njit(cache=True)
def _reverse_csr(succ: np.ndarray, cost: np.ndarray):
    """Predecessor lists of every state as CSR (start, pred, pred_cost); waits left out."""
    s_count, k_count = succ.shape
    deg = np.zeros(s_count + 1, dtype=np.int64)
    for s in range(s_count):
        for k in range(1, k_count):
            t = succ[s, k]
            if t >= 0 and t != s:
                deg[t + 1] += 1
    for s in range(s_count):
        deg[s + 1] += deg[s]
    pred = np.empty(deg[s_count], dtype=np.int32)
    pcost = np.empty(deg[s_count], dtype=np.int32)
    fill = deg[:-1].copy()
    for s in range(s_count):
        for k in range(1, k_count):
            t = succ[s, k]
            if t >= 0 and t != s:
                pred[fill[t]] = s
                pcost[fill[t]] = cost[s, k]
                fill[t] += 1
    return deg, pred, pcost


@njit(cache=True)
def _bfs(start: np.ndarray, pred: np.ndarray, sources: np.ndarray, out: np.ndarray) -> None:
    out[:] = UNREACHABLE
    queue = np.empty(out.shape[0], dtype=np.int32)
    head, tail = 0, 0
    for s in sources:
        out[s] = 0
        queue[tail] = s
        tail += 1
    while head < tail:
        s = queue[head]
        head += 1
        d = out[s] + 1
        for e in range(start[s], start[s + 1]):
            p = pred[e]
            if out[p] == UNREACHABLE:
                out[p] = d
                queue[tail] = p
                tail += 1


@njit(cache=True)
def _dijkstra(start: np.ndarray, pred: np.ndarray, pcost: np.ndarray, sources: np.ndarray,
              out: np.ndarray) -> None:
    out[:] = UNREACHABLE
    cap = pred.shape[0] + sources.shape[0] + 1
    hk = np.empty(cap, dtype=np.int64)  # binary min-heap of (distance, state), lazy deletion
    hv = np.empty(cap, dtype=np.int32)
    n = 0
    for s in sources:
        out[s] = 0
        hk[n], hv[n] = 0, s
        n += 1  # all keys 0: already a heap
    while n > 0:
        d, s = hk[0], hv[0]
        n -= 1
        hk[0], hv[0] = hk[n], hv[n]
        i = 0
        while True:  # sift down
            c = 2 * i + 1
            if c >= n:
                break
            if c + 1 < n and hk[c + 1] < hk[c]:
                c += 1
            if hk[c] >= hk[i]:
                break
            hk[i], hk[c] = hk[c], hk[i]
            hv[i], hv[c] = hv[c], hv[i]
            i = c
        if d > out[s]:
            continue
        for e in range(start[s], start[s + 1]):
            p = pred[e]
            nd = d + pcost[e]
            if nd < out[p]:
                out[p] = nd
                i = n  # sift up
                hk[n], hv[n] = nd, p
                n += 1
                while i > 0:
                    par = (i - 1) // 2
                    if hk[par] <= hk[i]:
                        break
                    hk[i], hk[par] = hk[par], hk[i]
                    hv[i], hv[par] = hv[par], hv[i]
                    i = par


@njit(cache=True)
def _grid_tables(nbr: np.ndarray, goals: np.ndarray) -> np.ndarray:
    """Breadth-first from each goal cell over the 4-neighbour table (undirected: no reversal)."""
    v_count = nbr.shape[0]
    out = np.empty((goals.shape[0], v_count), dtype=np.int32)
    queue = np.empty(v_count, dtype=np.int32)
    for a in range(goals.shape[0]):
        d = out[a]
        d[:] = UNREACHABLE
        d[goals[a]] = 0
        queue[0] = goals[a]
        head, tail = 0, 1
        while head < tail:
            s = queue[head]
            head += 1
            nd = d[s] + 1
            for h in range(4):
                p = nbr[s, h]
                if p >= 0 and d[p] > nd:
                    d[p] = nd
                    queue[tail] = p
                    tail += 1
    return out


@njit(cache=True)
def _tables(succ, cost, goal_sources: np.ndarray, unit: bool) -> np.ndarray:
    start, pred, pcost = _reverse_csr(succ, cost)
    n_agents = goal_sources.shape[0]
    out = np.empty((n_agents, succ.shape[0]), dtype=np.int32)
    for a in range(n_agents):
        if unit:
            _bfs(start, pred, goal_sources[a], out[a])
        else:
            _dijkstra(start, pred, pcost, goal_sources[a], out[a])
    return out


def distance_tables(graph: StateGraph, goal_cells: np.ndarray, deadline: float | None = None) -> np.ndarray:
    """(N, S) int32: cost-to-go in ticks from every state to agent a's goal cell `goal_cells[a]`.

    Built in chunks of agents; TimeoutError when `time.perf_counter()` passes `deadline`."""
    goal_cells = np.ascontiguousarray(goal_cells, dtype=np.int32)
    n = len(goal_cells)
    out = np.empty((n, graph.states), dtype=np.int32)
    unit = bool((graph.cost == 1).all())
    for lo in range(0, n, CHUNK):
        if deadline is not None and time.perf_counter() > deadline:
            raise TimeoutError(f"distance tables: {lo} of {n} agents done at the deadline")
        chunk = goal_cells[lo: lo + CHUNK]
        if graph.model == "grid":
            out[lo: lo + len(chunk)] = _grid_tables(graph.nbr, chunk)
        else:
            sources = np.stack([graph.goal_states(int(g)) for g in chunk])
            out[lo: lo + len(chunk)] = _tables(graph.succ, graph.cost, np.ascontiguousarray(sources), unit)
    return out
