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

import numpy as np

from planner.geometry import Collision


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


def remove_collinear_points(points: np.ndarray, rel_tol: float = 1e-9) -> np.ndarray:
    """Real-valued version: drop a node when |u x v| <= rel_tol |u| |v| and u . v > 0.

    Also drops a node that coincides with its predecessor (a zero-length segment).
    """
    p = np.asarray(points, dtype=np.float64)
    out = [p[0]]
    for k in range(1, len(p) - 1):
        u = p[k] - out[-1]
        v = p[k + 1] - p[k]
        nu, nv = np.hypot(*u), np.hypot(*v)
        if nu <= 1e-12:
            continue
        if nv > 1e-12 and abs(u[0] * v[1] - u[1] * v[0]) <= rel_tol * nu * nv and u @ v > 0:
            continue
        out.append(p[k])
    out.append(p[-1])
    return np.array(out)


def remove_transitions(points: np.ndarray, collision: Collision) -> np.ndarray:
    """Greedy line-of-sight pass of Fig. 3; keeps the first and last node, never adds a collision.

    Assumes the input polyline is valid; every segment of the output is then valid too.
    """
    p = np.asarray(points, dtype=np.float64)
    n = len(p)
    if n <= 2:
        return p.copy()
    keep = [0]
    anchor = 0
    while anchor < n - 1:
        targets = np.arange(anchor + 1, n)
        ok = collision.segments_valid(np.repeat(p[anchor : anchor + 1], len(targets), 0), p[targets])
        # the node after the last consecutive visible one is the first blocked (SIT.1)
        bad = np.flatnonzero(~ok)
        nxt = n - 1 if len(bad) == 0 else max(int(targets[bad[0]]) - 1, anchor + 1)
        keep.append(nxt)
        anchor = nxt
    return p[keep]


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
        snapped = p[k].copy()
        for axis in range(2):
            v = p[k, axis]
            cands = [np.round((v - c) / s) * s + c, np.round((v + c) / s) * s - c]
            best = min(cands, key=lambda q: abs(q - v))
            if abs(best - v) <= snap_m:
                snapped[axis] = best
        if np.array_equal(snapped, p[k]) or np.hypot(*(snapped - p[k])) > snap_m:
            continue
        ok = collision.segments_valid(np.array([p[k - 1], snapped]), np.array([snapped, p[k + 1]]))
        if ok.all():
            p[k] = snapped
    return p


def prune(points: np.ndarray, collision: Collision) -> np.ndarray:
    """Both passes of Sec. III-A on a valid polyline in metres."""
    return remove_transitions(remove_collinear_points(points), collision)
