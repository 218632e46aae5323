"""Start routes on a conservatively coarsened grid, for maps with many fine cells.

APSO's start routes (A* and the few-bend route of `planner.search.heading_astar`) grow with the number
of cells: on Nav2's warehouse map (1006 x 1674 cells of 0.03 m, clearance 0.25 m) the few-bend
search alone took ~5 s. The route only has to lead the windows into the right corridors; the
windows, corner polish and pruning then work on the exact geometry at full resolution. So on a
large grid (more than `MIN_CELLS` cells, a clearance of at least 4 cells) both searches run on a
grid of k x k times larger cells, k = floor(clearance / (2 s)), the side of a coarse cell at most
half the clearance:

    coarse cell blocked  <=>  any fine cell it overlaps is blocked, or it runs past the map
                              (`worlds.rosmap.resample_blocked`, as Nav2's Smac planners
                              downsample their costmap)

The coarse blocked area contains the fine one, so a point's distance to it is never larger: a
segment valid at the clearance on the coarse grid is valid on the fine grid. The start and goal
are joined to the nearest coarse cell centre that is valid on the coarse grid and that they see
on the fine grid. Every route is checked once more with the fine exact kernel; when anything
fails (no coarse cell near an end, a corridor the coarsening closed, a failed check) the caller
searches the fine grid as before.

The price: a corridor narrower than 2 c + ~2 k s at the fine resolution may close on the coarse
grid, and the route then goes around. The paper maps (20 x 20 cells) and small fine maps never
take this path.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from planner.geometry.collision import Collision
from planner.geometry.jit import njit
from planner.problem import Problem
from worlds.grid import Grid

MIN_CELLS = 250_000  # fine grids at or below this many cells are searched as they are
MIN_FACTOR = 2  # coarsen only when k >= 2
_ANCHOR_RINGS = 3  # coarse cells searched around the start and goal for their anchor


def coarsening(problem: Problem) -> int:
    """k, the fine cells per coarse cell side (1: search the fine grid)."""
    g = problem.grid
    if g.width * g.height <= MIN_CELLS:
        return 1
    k = int(problem.clearance_m / (2 * g.cell_size_m) + 1e-9)
    return k if k >= MIN_FACTOR else 1


@dataclasses.dataclass(frozen=True)
class Coarse:
    """The coarse problem between the anchors of the fine start and goal."""

    problem: Problem
    k: int


def _anchor(fine: Collision, coarse: Collision, grid: Grid, p: tuple[float, float]) -> tuple[int, int] | None:
    """The coarse cell (1-indexed) nearest `p` whose centre is valid on the coarse grid and seen
    from `p` on the fine grid; None when no cell within `_ANCHOR_RINGS` qualifies."""
    s = grid.cell_size_m
    ci, cj = int(p[0] // s), int(p[1] // s)
    r = _ANCHOR_RINGS
    ii, jj = np.meshgrid(np.arange(ci - r, ci + r + 1), np.arange(cj - r, cj + r + 1))
    ii, jj = ii.ravel(), jj.ravel()
    inside = (ii >= 0) & (jj >= 0) & (ii < grid.width) & (jj < grid.height)
    ii, jj = ii[inside], jj[inside]
    centres = np.stack([(ii + 0.5) * s, (jj + 0.5) * s], axis=1)
    order = np.argsort(np.hypot(centres[:, 0] - p[0], centres[:, 1] - p[1]), kind="stable")
    ii, jj, centres = ii[order], jj[order], centres[order]
    ok = coarse.points_valid(centres)
    for k in np.flatnonzero(ok):
        if fine.segment_valid(np.asarray(p), centres[k]):
            return int(ii[k]) + 1, int(jj[k]) + 1
    return None


def coarsen(blocked: np.ndarray, k: int) -> np.ndarray:
    """`worlds.rosmap.resample_blocked(blocked, k)` for an integer k >= 1: a coarse cell is
    blocked when any of its k x k fine cells is, or when it runs past the grid. Compiled
    (`_coarsen`): numpy's `any` over a reshape took ~0.08 s on Nav2's warehouse map."""
    if k < 1:
        raise ValueError(f"coarsening factor must be >= 1, got {k}")
    return _coarsen(np.ascontiguousarray(blocked, dtype=np.bool_), k)


@njit(cache=True)
def _coarsen(blocked, k):
    h, w = blocked.shape
    ny, nx = -(-h // k), -(-w // k)
    out = np.zeros((ny, nx), dtype=np.bool_)
    for r in range(ny):  # a partial last row or column runs past the grid: blocked
        if (r + 1) * k > h:
            out[r, :] = True
    for c in range(nx):
        if (c + 1) * k > w:
            out[:, c] = True
    for r in range(h):
        rr = r // k
        for c in range(w):
            if blocked[r, c]:
                out[rr, c // k] = True
    return out


def coarse_problem(problem: Problem, k: int) -> Coarse | None:
    """The problem on the k-times coarser grid (module docstring), or None when an end has no
    anchor."""
    g = problem.grid
    grid = Grid(coarsen(g.blocked, k), cell_size_m=k * g.cell_size_m)
    coarse = Collision(grid, problem.clearance_m)
    ends = [_anchor(problem.collision, coarse, grid, p) for p in (problem.start, problem.goal)]
    if None in ends:
        return None
    try:
        sub = Problem.from_cells(
            grid, ends[0], ends[1], problem.clearance_m, limits=problem.limits, objective=problem.objective
        )
    except ValueError:
        return None
    return Coarse(sub, k)


def fine_route(problem: Problem, coarse: Coarse, centres: np.ndarray) -> np.ndarray | None:
    """The fine start, the coarse route's points (metres), the fine goal; None when the fine
    exact kernel rejects it."""
    pts = np.vstack([problem.start, centres, problem.goal])
    keep = np.ones(len(pts), dtype=bool)
    keep[1:] = np.any(np.abs(np.diff(pts, axis=0)) > 1e-12, axis=1)  # drop repeated points
    pts = pts[keep]
    if len(pts) == 1:
        pts = np.vstack([pts, pts])
    return pts if problem.collision.path_valid(pts) else None
