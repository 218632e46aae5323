"""A* on the grid (paper Sec. II-A): 8-connected, Euclidean costs and heuristic, no corner cutting.

Moves (DESIGN.md): straight steps cost 1 cell, diagonal steps sqrt(2) cells, and a diagonal
step needs both orthogonal neighbours free. At a clearance above half a cell a move must also
pass the exact geometry kernel between the two cell centres; at or below half a cell every
allowed move is provably valid (its segment stays >= s/2 from any blocked cell), so the kernel
is skipped there. Above it the moves are decided from the Chebyshev distance to the blocked
cells, read as box counts of their summed-area table (`planner.geometry.grown`), with the
kernel's answers.

Ties on f = g + h (Eq. 1-3) are broken by the smaller h, then by first insertion, so a search is
deterministic. The returned path is the raw chain of cell centres, which is what the paper
reports as A*'s node count. The search is compiled with numba (a binary heap over arrays).

On a grid of more than `JUMP_MIN_CELLS` cells (Nav2's warehouse map has 1.7 million) `AStar`
searches the same move table, packed one byte per cell, with jump point search
(`planner.search.jump`): the same moves and the same optimal length, but another chain of
equal length may be returned. Smaller grids, the six 20 x 20 paper maps among them, keep the
search above and its exact paths (Table 6). `grid_path`, which APSO and the reference use for
their routes, is unchanged.
"""

from __future__ import annotations

import math

import numpy as np

from planner.errors import NoPathFound
from planner.geometry.grown import decidable, moves_mask, moves_table
from planner.geometry.jit import njit
from planner.problem import Path, Problem
from planner.search.jump import jump_path, pack_moves

# (d_col, d_row) of the 8 moves; index order fixes neighbour order and so tie-breaking.
MOVES = np.array(
    [(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1)], dtype=np.int64
)
MOVE_COST = np.hypot(MOVES[:, 0], MOVES[:, 1]).astype(np.float64)
JUMP_MIN_CELLS = 250_000  # grids above this many cells: jump point search (module docstring)


def _allowed_moves(blocked: np.ndarray) -> np.ndarray:
    """(H, W, 8) bool: both cells free and, for a diagonal, both side cells free (no corner cut)."""
    h, w = blocked.shape
    free = ~blocked
    pad = np.zeros((h + 2, w + 2), dtype=bool)  # off-grid counts as blocked
    pad[1:-1, 1:-1] = free

    def free_at(dc: int, dr: int) -> np.ndarray:
        return pad[1 + dr : 1 + dr + h, 1 + dc : 1 + dc + w]

    ok = np.zeros((h, w, 8), dtype=bool)
    for d, (dc, dr) in enumerate(MOVES):
        m = free & free_at(dc, dr)
        if dc != 0 and dr != 0:  # no corner cutting
            m &= free_at(dc, 0) & free_at(0, dr)
        ok[:, :, d] = m
    return ok


def move_table(problem: Problem) -> np.ndarray:
    """(H, W, 8) bool: may the robot step from cell [row, col] along MOVES[d]?

    Above half a cell of clearance the moves are read from the grown-occupancy image
    (`planner.geometry.grown`), which asks the exact kernel only about moves within its float margin;
    the table equals `move_table_reference`, one kernel call per move.
    """
    if problem.clearance_m <= 0.5 * problem.grid.cell_size_m:
        return _allowed_moves(problem.grid.blocked)  # every allowed move is valid (see above)
    if not decidable(problem.collision):  # cells below ~1e-8 m: one kernel call per move
        return move_table_reference(problem)
    return moves_table(problem.collision, MOVES, True)[0]


def move_mask(problem: Problem) -> np.ndarray:
    """`move_table(problem)` packed into an (H, W) uint8 image, bit d for MOVES[d]."""
    if problem.clearance_m <= 0.5 * problem.grid.cell_size_m:
        return pack_moves(_allowed_moves(problem.grid.blocked))
    if not decidable(problem.collision):
        return pack_moves(move_table_reference(problem))
    return moves_mask(problem.collision, MOVES)[0]


def move_table_reference(problem: Problem) -> np.ndarray:
    """`move_table` with one exact-kernel call per allowed move (slow; kept for tests)."""
    ok = _allowed_moves(problem.grid.blocked)
    s = problem.grid.cell_size_m
    if problem.clearance_m > 0.5 * s:
        rows, cols, dirs = np.nonzero(ok)
        a = np.stack([(cols + 0.5) * s, (rows + 0.5) * s], axis=1)
        b = a + MOVES[dirs] * s
        ok[rows, cols, dirs] = problem.collision.segments_valid(a, b)
    return ok


@njit(cache=True, inline="always")
def _less(hf, hh, hc, i, j):
    if hf[i] != hf[j]:
        return hf[i] < hf[j]
    if hh[i] != hh[j]:
        return hh[i] < hh[j]
    return hc[i] < hc[j]


@njit(cache=True, inline="always")
def _swap(hf, hh, hc, hv, i, j):
    hf[i], hf[j] = hf[j], hf[i]
    hh[i], hh[j] = hh[j], hh[i]
    hc[i], hc[j] = hc[j], hc[i]
    hv[i], hv[j] = hv[j], hv[i]


@njit(cache=True, inline="always")
def _pop_root(hf, hh, hc, hv, size):
    """Drop the heap's root: move item `size` (the last, after the caller's decrement) to the
    root and sift it down through the first `size` items."""
    hf[0], hh[0], hc[0], hv[0] = hf[size], hh[size], hc[size], hv[size]
    i = 0
    while True:
        left = 2 * i + 1
        if left >= size:
            break
        child = left
        if left + 1 < size and _less(hf, hh, hc, left + 1, left):
            child = left + 1
        if _less(hf, hh, hc, child, i):
            _swap(hf, hh, hc, hv, i, child)
            i = child
        else:
            break


@njit(cache=True)
def trace_parents(parent, start, goal):
    """The node chain start -> goal read back from the parent pointers (goal reached)."""
    length = 1
    k = goal
    while k != start:
        k = parent[k]
        length += 1
    out = np.empty(length, dtype=np.int64)
    k = goal
    for q in range(length - 1, -1, -1):
        out[q] = k
        k = parent[k]
    return out


@njit(cache=True)
def _search(ok, moves, cost, start, goal):
    """Cell indices (row * W + col) from start to goal, or an empty array when unreachable."""
    h, w = ok.shape[0], ok.shape[1]
    n = h * w
    g = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    closed = np.zeros(n, dtype=np.bool_)
    cap = 8 * n + 1
    hf = np.empty(cap)  # heap keys: f, h, insertion counter; value: node
    hh = np.empty(cap)
    hc = np.empty(cap, dtype=np.int64)
    hv = np.empty(cap, dtype=np.int64)
    gr, gc = goal // w, goal % w
    size = 0
    counter = 0
    g[start] = 0.0
    sr, sc = start // w, start % w
    h0 = math.sqrt((sr - gr) ** 2 + (sc - gc) ** 2)
    hf[0], hh[0], hc[0], hv[0] = h0, h0, 0, start
    size = 1
    counter = 1
    while size > 0:
        node = hv[0]
        # pop: move the last item to the root and sift down
        size -= 1
        _pop_root(hf, hh, hc, hv, size)
        if closed[node]:
            continue
        closed[node] = True
        if node == goal:
            break
        r, c = node // w, node % w
        for d in range(8):
            if not ok[r, c, d]:
                continue
            nr = r + moves[d, 1]
            nc = c + moves[d, 0]
            nn = nr * w + nc
            if closed[nn]:
                continue
            ng = g[node] + cost[d]
            if ng < g[nn]:
                g[nn] = ng
                parent[nn] = node
                hn = math.sqrt((nr - gr) ** 2 + (nc - gc) ** 2)
                # push and sift up
                j = size
                hf[j], hh[j], hc[j], hv[j] = ng + hn, hn, counter, nn
                size += 1
                counter += 1
                while j > 0:
                    p = (j - 1) // 2
                    if _less(hf, hh, hc, j, p):
                        _swap(hf, hh, hc, hv, j, p)
                        j = p
                    else:
                        break
    if not closed[goal]:
        return np.empty(0, dtype=np.int64)
    return trace_parents(parent, start, goal)


def grid_path(problem: Problem, moves_ok: np.ndarray | None = None) -> np.ndarray:
    """The A* chain of 1-indexed cells (k, 2) [(i, j), ...] from the start cell to the goal cell."""
    ok = move_table(problem) if moves_ok is None else moves_ok
    w = problem.grid.width
    (si, sj), (gi, gj) = problem.start_cell, problem.goal_cell
    start = (sj - 1) * w + (si - 1)
    goal = (gj - 1) * w + (gi - 1)
    nodes = _search(ok, MOVES, MOVE_COST, start, goal)
    if len(nodes) == 0:
        raise NoPathFound(
            f"no path from cell ({si}, {sj}) to cell ({gi}, {gj}) at clearance {problem.clearance_m:g} m"
        )
    return np.stack([nodes % w + 1, nodes // w + 1], axis=1)


def jump_grid_path(problem: Problem) -> np.ndarray:
    """An optimal chain of 1-indexed cells like `grid_path`'s (the same length, not always the same
    cells), found by jump point search over `move_mask`."""
    w = problem.grid.width
    (si, sj), (gi, gj) = problem.start_cell, problem.goal_cell
    nodes = jump_path(move_mask(problem), (sj - 1) * w + (si - 1), (gj - 1) * w + (gi - 1))
    if len(nodes) == 0:
        raise NoPathFound(
            f"no path from cell ({si}, {sj}) to cell ({gi}, {gj}) at clearance {problem.clearance_m:g} m"
        )
    return np.stack([nodes % w + 1, nodes // w + 1], axis=1)


def astar_cells(problem: Problem) -> np.ndarray:
    """A*'s chain of cells: `grid_path` up to `JUMP_MIN_CELLS` cells, `jump_grid_path` above."""
    if problem.grid.width * problem.grid.height > JUMP_MIN_CELLS:
        return jump_grid_path(problem)
    return grid_path(problem)


def cells_to_path(problem: Problem, cells: np.ndarray) -> np.ndarray:
    """Cell centres in metres of a 1-indexed cell chain, with the exact start and goal at the ends.

    When the start (goal) is not its cell's centre, it is added before (after) the centre.
    """
    s = problem.grid.cell_size_m
    pts = (np.asarray(cells, dtype=np.float64) - 0.5) * s
    start, goal = np.array(problem.start), np.array(problem.goal)
    if not np.allclose(pts[0], start, atol=1e-12):
        pts = np.vstack([start, pts])
    if not np.allclose(pts[-1], goal, atol=1e-12):
        pts = np.vstack([pts, goal])
    if len(pts) == 1:  # start == goal: a zero-length two-node path
        pts = np.vstack([pts, pts])
    return pts


class AStar:
    """The paper's A* baseline: the raw grid path, every cell centre a node."""

    name = "astar"

    def plan(self, problem: Problem, rng: np.random.Generator) -> Path:
        return Path(cells_to_path(problem, astar_cells(problem)))

    def warm_up(self, problem: Problem) -> None:
        warm_up_kernels()


_WARM = False


def warm_up_kernels() -> None:
    """Compile (or load from cache) the numba kernels once per process, outside timed calls."""
    global _WARM
    if _WARM:
        return
    from worlds.grid import Grid

    grid = Grid(np.zeros((5, 5), dtype=bool))
    problem = Problem.from_cells(grid, (2, 2), (4, 4), 0.6)
    grid_path(problem)
    jump_grid_path(problem)
    problem.collision.polylines_valid(np.zeros((1, 3, 2)) + 1.5)
    _WARM = True
