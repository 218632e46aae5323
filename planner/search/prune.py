"""Redundant-node removal (paper Sec. III-A): collinear nodes, then transition nodes.

1. Collinear ("redundant path") nodes, Fig. 2: a node on the straight line through its two
   neighbours, going on in the same direction, is dropped. Grid paths are tested with the
   integer cross product of the two steps (Eq. 6-7's slopes divide by zero on vertical moves);
   real-valued paths with a relative tolerance.
2. Transition nodes, Fig. 3: from an anchor node, the next turning point is dropped while the
   straight segment from the anchor to the node after it is valid (SIT.2); at the first blocked
   segment the turning point is kept and becomes the anchor (SIT.1). Validity is the exact
   kernel at the problem's clearance (replacing Eq. 8-9's circles).
"""

from __future__ import annotations

import math

import numpy as np

from planner.geometry.collision import Collision, segment_valid_compiled
from planner.geometry.jit import njit


def remove_collinear_cells(cells: np.ndarray) -> np.ndarray:
    """Drop interior cells whose two steps are parallel and point the same way (exact, integer)."""
    c = np.asarray(cells, dtype=np.int64)
    if len(c) < 3:
        return c.copy()
    u, v = c[1:-1] - c[:-2], c[2:] - c[1:-1]
    cross = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    dot = (u * v).sum(axis=1)
    keep = np.ones(len(c), dtype=bool)
    keep[1:-1] = ~((cross == 0) & (dot > 0))
    return c[keep]


@njit(cache=True)
def _collinear_keep(p, rel_tol):
    """Indices of the nodes `remove_collinear_points` keeps."""
    n = p.shape[0]
    keep = np.empty(n, dtype=np.int64)
    keep[0] = 0
    m = 1
    for k in range(1, n - 1):
        last = keep[m - 1]
        ux, uy = p[k, 0] - p[last, 0], p[k, 1] - p[last, 1]
        vx, vy = p[k + 1, 0] - p[k, 0], p[k + 1, 1] - p[k, 1]
        nu, nv = math.hypot(ux, uy), math.hypot(vx, vy)
        if nu <= 1e-12:
            continue
        if nv > 1e-12 and abs(ux * vy - uy * vx) <= rel_tol * nu * nv and ux * vx + uy * vy > 0:
            continue
        keep[m] = k
        m += 1
    keep[m] = n - 1
    return keep[: m + 1]


def remove_collinear_points(points: np.ndarray, rel_tol: float = 1e-9) -> np.ndarray:
    """Real-valued version: drop a node when |u x v| <= rel_tol |u| |v| and u . v > 0.

    Also drops a node that coincides with its predecessor (a zero-length segment).
    """
    p = np.ascontiguousarray(points, dtype=np.float64)
    if len(p) < 2:
        return p.copy()
    return p[_collinear_keep(p, rel_tol)]


@njit(cache=True)
def _transitions_keep(blocked, s, c, tol, p):
    """Indices of the nodes `remove_transitions` keeps: from each anchor, the node before the
    first one it does not see (SIT.1), or the last node."""
    n = p.shape[0]
    keep = np.empty(n, dtype=np.int64)
    keep[0] = 0
    m = 1
    anchor = 0
    while anchor < n - 1:
        nxt = n - 1
        for t in range(anchor + 1, n):
            if not segment_valid_compiled(blocked, s, c, tol, p[anchor, 0], p[anchor, 1], p[t, 0], p[t, 1]):
                nxt = max(t - 1, anchor + 1)
                break
        keep[m] = nxt
        m += 1
        anchor = nxt
    return keep[:m]


def remove_transitions(points: np.ndarray, collision: Collision) -> np.ndarray:
    """Greedy line-of-sight pass of Fig. 3; keeps the first and last node, never adds a collision.

    Assumes the input polyline is valid; every segment of the output is then valid too.
    """
    p = np.ascontiguousarray(points, dtype=np.float64)
    if len(p) <= 2:
        return p.copy()
    return p[_transitions_keep(*collision.arrays, p)]


def snap_point(point: np.ndarray, cell_m: float, clearance_m: float, snap_m: float) -> np.ndarray:
    """`point` with each coordinate within `snap_m` of a grown-cell edge line (k s +- c) moved
    onto it; unchanged when the move would exceed `snap_m` in distance."""
    q = np.array(point, dtype=np.float64)
    s, c = cell_m, clearance_m
    for axis in range(2):
        v = q[axis]
        cands = (np.round((v - c) / s) * s + c, np.round((v + c) / s) * s - c)
        best = min(cands, key=lambda t: abs(t - v))
        if abs(best - v) <= snap_m:
            q[axis] = best
    return q if np.hypot(*(q - point)) <= snap_m else np.array(point, dtype=np.float64)


def _sorted_distinct(a: np.ndarray) -> np.ndarray:
    """`np.unique` of a 1-D array of finite floats, the same values in the same order (the same
    sort), without `np.unique`: numpy imports `numpy.ma` on its first call, ~30 ms of `apso run`."""
    a = np.sort(a)
    return a[np.concatenate(([True], a[1:] != a[:-1]))] if len(a) else a


def lattice_points(point: np.ndarray, cell_m: float, clearance_m: float, radius_cells: int) -> np.ndarray:
    """(m, 2) points of the grown-cell corner lattice within `radius_cells` cells of `point`.

    Grown cells have their edges on the lines k s + c and k s - c of each axis, so every corner
    of the clearance-grown obstacles, where optimal paths bend, is such a point."""
    s, c, r = cell_m, clearance_m, radius_cells
    axes = []
    for v in point:
        k = np.arange(np.floor(v / s) - r, np.ceil(v / s) + r + 1)
        lines = np.concatenate([k * s + c, k * s - c])
        axes.append(_sorted_distinct(lines[np.abs(lines - v) <= r * s]))
    gx, gy = np.meshgrid(axes[0], axes[1], indexing="ij")
    return np.column_stack([gx.ravel(), gy.ravel()])


def snap_to_corners(points: np.ndarray, collision: Collision, snap_m: float) -> np.ndarray:
    """Move each interior node that lies within `snap_m` of a grown-cell corner onto it.

    Grown-cell corners sit at k s +- c on each axis. A node the PSO has pushed against a corner
    converges to it only to ~1e-6 m, and a chain of such nodes along one line cannot be merged
    by `remove_transitions` (the merged segment would clip the corners by more than the 1e-9 m
    tolerance). On the corner exactly, it can. A node moves only if both of its segments stay
    valid.
    """
    p = np.array(points, dtype=np.float64)
    if snap_m <= 0 or len(p) <= 2:
        return p
    s, c = collision.grid.cell_size_m, collision.clearance_m
    for k in range(1, len(p) - 1):
        snapped = snap_point(p[k], s, c, snap_m)
        if np.array_equal(snapped, p[k]):
            continue
        arrays = collision.arrays
        if segment_valid_compiled(*arrays, *p[k - 1], *snapped) and segment_valid_compiled(
            *arrays, *snapped, *p[k + 1]
        ):
            p[k] = snapped
    return p


def prune(points: np.ndarray, collision: Collision) -> np.ndarray:
    """Both passes of Sec. III-A on a valid polyline in metres."""
    return remove_transitions(remove_collinear_points(points), collision)
