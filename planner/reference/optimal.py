"""The reference planners: the best corner-bend path, refined ("optimal"), the corner-graph
optimum itself ("optimal_graph"), and the shortest corner path ("optimal_length").

`OptimalGraph` minimises the problem's objective (Eq. 33's motion time, or the executed
time; planning time excluded) over polygonal paths whose bends lie on corners of the grown
blocked cells (`planner.reference.visibility`: every valid one not on a straight wall), by lazy A* over
directed-edge states (`planner.reference.cornergraph`).

`Optimal` then moves the bends off the corners and deletes nodes where that lowers the cost
(`planner.reference.refine`): with a pause per node, a bend in free space can save a node that the
corners cannot. The refinement is local, so it also starts from the pruned 8-connected A* path
(the key nodes APSO starts from), which may pass obstacles on the other side, and keeps the
cheaper result. It is the best corner-bend path, refined; not a proven optimum over all paths.

`ShortestLength` is the shortest corner path (Eq. 28 only), the classic reference.

All are deterministic; they ignore the generator. `corner_graph_reference` and
`shortest_path_reference` are the former implementations (every pair tested, Dijkstra over
every edge state), kept to check the search against.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from planner.errors import NoPathFound
from planner.geometry.jit import njit
from planner.motion import rest_to_rest_duration_s, turn_duration_s
from planner.problem import Path, Problem
from planner.reference import cornergraph, refine
from planner.reference.visibility import VisibilityGraph, visibility_graph
from planner.search.astar import cells_to_path, grid_path, move_table, warm_up_kernels
from planner.search.coarse import Coarse, coarse_problem, coarsening, fine_route
from planner.search.prune import prune, remove_collinear_cells


def _trivial(problem: Problem) -> Path | None:
    if np.allclose(problem.start, problem.goal, atol=1e-12):
        return Path(np.array([problem.start, problem.goal]))
    return None


def _no_path(problem: Problem) -> NoPathFound:
    return NoPathFound(
        f"no valid path from {problem.start} to {problem.goal} at clearance {problem.clearance_m:g} m"
    )


def corner_path(problem: Problem, objective: str | None = None) -> Path:
    """The best corner-bend path for `objective` (default: the problem's), `NoPathFound` if none."""
    trivial = _trivial(problem)
    if trivial is not None:
        return trivial
    found = cornergraph.search(problem, objective)
    if found is None:
        raise _no_path(problem)
    return Path(found.waypoints)


def fastest_path(problem: Problem) -> Path:
    """The best corner-bend path for the problem's objective (Eq. 33 or executed)."""
    return corner_path(problem)


def shortest_path(problem: Problem) -> Path:
    """The shortest corner-bend path (Eq. 28)."""
    return corner_path(problem, "length")


class OptimalGraph:
    """The corner-graph optimum: the best path whose bends lie on grown-cell corners."""

    name = "optimal_graph"

    def warm_up(self, problem: Problem) -> None:
        """Compile the numba search and kernels outside the timed call."""
        warm_up_kernels()
        cornergraph.warm_up()

    def plan(self, problem: Problem, rng: np.random.Generator) -> Path:
        return fastest_path(problem)


class Optimal(OptimalGraph):
    """The best corner-bend path, refined: the reference every report measures against."""

    name = "optimal"

    def warm_up(self, problem: Problem) -> None:
        super().warm_up(problem)
        refine.warm_up()

    def plan(self, problem: Problem, rng: np.random.Generator) -> Path:
        best = refine.refine(problem, fastest_path(problem))
        if best.nodes == 2:  # the straight line: nothing is cheaper
            return best
        for seed in route_key_nodes(problem):
            other = refine.refine(problem, Path(seed))
            if problem.cost_s(other) < problem.cost_s(best):
                best = other
        return best


def grid_key_nodes(problem: Problem, cells: np.ndarray | None = None) -> np.ndarray:
    """The pruned 8-connected A* path (APSO's key nodes), (n, 2) metres; `NoPathFound` if none.

    `cells` is another grid chain to prune instead of A*'s."""
    cells = remove_collinear_cells(grid_path(problem) if cells is None else cells)
    return prune(cells_to_path(problem, cells), problem.collision)


def route_key_nodes(problem: Problem) -> list[np.ndarray]:
    """Grid routes for the refinement to start from besides the corner path: A*'s pruned path
    and, on fine maps (cells smaller than the clearance), the few-bend route of
    `planner.search.heading_astar`, which goes round clusters of small obstacles that A* threads
    between, and whose bends the refinement can then move off the corners.

    On a large fine grid (`planner.search.coarse.coarsening` > 1) both routes are searched on
    the conservatively coarsened grid, A* at k and the few-bend route at 2 k cells per side, as
    APSO's start routes are; the fine grid is searched only for a route the coarsening loses. The
    routes are only starting points of the refinement, so this changes which local optimum it
    may reach, never the validity of the result (every route is checked by the fine kernel)."""
    k = coarsening(problem)
    if k > 1:
        seeds = _coarse_route_key_nodes(problem, k)
        if seeds is not None:
            return seeds
    return _fine_route_key_nodes(problem)


def _fine_route_key_nodes(problem: Problem) -> list[np.ndarray]:
    """`route_key_nodes` searched on the problem's own grid."""
    from planner.search.heading_astar import heading_grid_path

    ok = move_table(problem)  # both searches read it
    try:
        seeds = [grid_key_nodes(problem, grid_path(problem, ok))]
    except NoPathFound:  # the corners pass where the 8-connected grid cannot
        return []
    if problem.grid.cell_size_m < problem.clearance_m:
        cells = heading_grid_path(problem, moves_ok=ok)
        if cells is not None:
            seeds.append(grid_key_nodes(problem, cells))
    return seeds


def _coarse_seed(problem: Problem, coarse: Coarse | None, cells_of) -> np.ndarray | None:
    """The fine key nodes of a route `cells_of(route problem)` on `coarse`, or None when there is
    no coarse problem, no route or the fine kernel rejects it."""
    if coarse is None:
        return None
    try:
        cells = cells_of(coarse.problem)
    except NoPathFound:  # a corridor the coarsening closed
        return None
    if cells is None:
        return None
    centres = cells_to_path(coarse.problem, remove_collinear_cells(cells))
    pts = fine_route(problem, coarse, centres)
    return None if pts is None else prune(pts, problem.collision)


def _coarse_route_key_nodes(problem: Problem, k: int) -> list[np.ndarray] | None:
    """`route_key_nodes` on the grids coarsened k and 2 k times; None when A*'s coarse route fails."""
    from planner.search.heading_astar import heading_grid_path

    first = _coarse_seed(problem, coarse_problem(problem, k), grid_path)
    if first is None:
        return None
    seeds = [first]
    other = _coarse_seed(problem, coarse_problem(problem, 2 * k), heading_grid_path)
    if other is not None:
        seeds.append(other)
    return seeds


class ShortestLength(OptimalGraph):
    """The shortest-length corner path (ignores turns and nodes)."""

    name = "optimal_length"

    def plan(self, problem: Problem, rng: np.random.Generator) -> Path:
        return shortest_path(problem)


# --- the former implementation, kept as the reference the search is tested against ----------


@njit(cache=True)
def _fastest_edge_path(indptr, tails, heads, lengths, headings, start, goal, lim, executed):
    """Dijkstra over every directed edge; returns the edge ids of the best path (empty if none)."""
    v_m, t_p, v_i = lim[0], lim[6], lim[3]
    m = heads.shape[0]
    dist = np.full(m, np.inf)
    prev = np.full(m, -1, dtype=np.int64)
    done = np.zeros(m, dtype=np.bool_)
    heap = [(0.0, np.int64(0))]
    heap.pop()
    for e in range(indptr[start], indptr[start + 1]):
        drive = rest_to_rest_duration_s(lengths[e], v_m, lim[1], lim[2]) if executed else lengths[e] / v_m
        d = t_p + drive + t_p
        if d < dist[e]:
            dist[e] = d
            heapq.heappush(heap, (d, np.int64(e)))
    best = -1
    while len(heap) > 0:
        d, e = heapq.heappop(heap)
        if done[e]:
            continue
        done[e] = True
        v = heads[e]
        if v == goal:
            best = e
            break
        for f in range(indptr[v], indptr[v + 1]):
            if done[f]:
                continue
            turn = abs(headings[f] - headings[e]) % (2.0 * math.pi)
            if turn > math.pi:
                turn = 2.0 * math.pi - turn
            if executed:
                nd = d + (rest_to_rest_duration_s(lengths[f], v_m, lim[1], lim[2]) + t_p
                          + turn_duration_s(turn, v_i, lim[4], lim[5]))
            else:
                nd = d + lengths[f] / v_m + t_p + turn / v_i
            if nd < dist[f]:
                dist[f] = nd
                prev[f] = e
                heapq.heappush(heap, (nd, np.int64(f)))
    out = []
    e = best
    while e >= 0:
        out.append(e)
        e = prev[e]
    res = np.empty(len(out), dtype=np.int64)
    for k in range(len(out)):
        res[k] = out[len(out) - 1 - k]
    return res


def _directed(graph: VisibilityGraph):
    """CSR arrays of the directed edges (both directions of every visibility edge)."""
    n = len(graph.points)
    tails = np.concatenate([graph.edges[:, 0], graph.edges[:, 1]])
    heads = np.concatenate([graph.edges[:, 1], graph.edges[:, 0]])
    order = np.lexsort((heads, tails))
    tails, heads = tails[order].astype(np.int64), heads[order].astype(np.int64)
    d = graph.points[heads] - graph.points[tails]
    lengths = np.hypot(d[:, 0], d[:, 1])
    headings = np.arctan2(d[:, 1], d[:, 0])
    indptr = np.searchsorted(tails, np.arange(n + 1)).astype(np.int64)
    return indptr, tails, heads, lengths, headings


def corner_graph_reference(problem: Problem, objective: str | None = None) -> Path:
    """The former `fastest_path`: full visibility graph, Dijkstra over every edge state.

    Memory and time grow with the square of the corner count; for tests on small maps.
    """
    trivial = _trivial(problem)
    if trivial is not None:
        return trivial
    objective = objective or problem.objective
    graph = visibility_graph(problem)
    indptr, tails, heads, lengths, headings = _directed(graph)
    edges = _fastest_edge_path(
        indptr, tails, heads, lengths, headings, 0, 1, problem.limits.as_array(), objective == "executed"
    )
    if len(edges) == 0:
        raise _no_path(problem)
    nodes = np.concatenate([[tails[edges[0]]], heads[edges]])
    return Path(graph.points[nodes])


def shortest_path_reference(problem: Problem) -> Path:
    """The former `shortest_path`: scipy Dijkstra over the full visibility graph."""
    trivial = _trivial(problem)
    if trivial is not None:
        return trivial
    graph = visibility_graph(problem)
    n = len(graph.points)
    e = graph.edges
    # Offset zero-length edges so the sparse matrix keeps them (never happens off tests).
    w = np.maximum(graph.lengths_m, 1e-15)
    mat = coo_matrix((w, (e[:, 0], e[:, 1])), shape=(n, n)).tocsr()
    dist, pred = dijkstra(mat, directed=False, indices=0, return_predecessors=True)
    if not np.isfinite(dist[1]):
        raise _no_path(problem)
    nodes = [1]
    while nodes[-1] != 0:
        nodes.append(int(pred[nodes[-1]]))
    return Path(graph.points[nodes[::-1]])
