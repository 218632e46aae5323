"""Visibility graph over the convex corners of the clearance-grown blocked cells.

The shortest (and, with turns costed, the fastest) polygonal path among polygonal obstacles
bends only at convex obstacle corners. Here the obstacles are the blocked cells grown by the
clearance `c` (DESIGN.md), so the candidate bends are their corners. A corner itself is a valid
point (the kernel allows touching), so the vertices are the exact corners: nudging them outward
would make the segment between two corners on one diagonal clip the corner between them, and
cost an extra node. The nudge `NUDGE_M` is only used to classify a corner:

        (-,+) | (+,+)        a corner of a grown cell pointing (+,+) is convex when, of the
     ---------+------        four points one nudge away around it, only the inward one (-,-)
        (-,-) | (+,-)        is blocked; a corner on a straight wall has two blocked, a
                             reflex one three.

Edges join every pair of vertices (start and goal included) that see each other: the segment
is valid for the exact kernel (`Collision.segments_valid`, one batch call for all pairs), which
also rejects a segment along the seam between two blocked cells at clearance 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.problem import Problem

NUDGE_M = 1e-6  # probe offset around a corner to classify it [m]


@dataclass(frozen=True, eq=False)
class VisibilityGraph:
    """Vertices (0 = start, 1 = goal, then corners) and the symmetric visibility edges.

    `points` is (V, 2) in metres; `edges` is (E, 2) vertex indices with i < j; `lengths_m` (E,).
    """

    points: np.ndarray
    edges: np.ndarray
    lengths_m: np.ndarray


def convex_corners(problem: Problem, nudge_m: float = NUDGE_M) -> np.ndarray:
    """(k, 2) convex corners of the grown blocked cells whose surroundings are free."""
    grid, col = problem.grid, problem.collision
    s, c = grid.cell_size_m, problem.clearance_m
    ij = grid.blocked_index.astype(np.float64)  # 0-based (column, row)
    if len(ij) == 0:
        return np.zeros((0, 2))
    signs = np.array([(-1, -1), (1, -1), (-1, 1), (1, 1)], dtype=np.float64)
    centre = (ij + 0.5) * s  # (k, 2)
    half = 0.5 * s + c
    corners = (centre[:, None, :] + signs[None] * half).reshape(-1, 2)  # (4k, 2) exact corners
    outward = np.tile(signs, (len(ij), 1))  # (4k, 2) the corner's diagonal direction
    # The four points one nudge away around each corner, the last one the inward quadrant.
    quadrants = np.stack(
        [
            corners + nudge_m * outward,
            corners + nudge_m * outward * np.array([-1.0, 1.0]),
            corners + nudge_m * outward * np.array([1.0, -1.0]),
            corners - nudge_m * outward,
        ],
        axis=1,
    )  # (4k, 4, 2)
    ok = col.points_valid(quadrants.reshape(-1, 2)).reshape(-1, 4)
    convex = ok[:, 0] & ok[:, 1] & ok[:, 2] & ~ok[:, 3]
    pts = corners[convex]
    pts = pts[col.points_valid(pts)]
    # Neighbouring cells share corners: keep one copy of each point.
    return np.unique(pts, axis=0)


def visibility_graph(problem: Problem, nudge_m: float = NUDGE_M) -> VisibilityGraph:
    """Build the graph over start, goal and the convex corners with exact-kernel line of sight."""
    corners = convex_corners(problem, nudge_m)
    points = np.vstack([np.array([problem.start, problem.goal]), corners])
    n = len(points)
    i, j = np.triu_indices(n, k=1)
    visible = problem.collision.segments_valid(points[i], points[j])
    i, j = i[visible], j[visible]
    lengths = np.hypot(*(points[j] - points[i]).T)
    points.setflags(write=False)
    return VisibilityGraph(points, np.stack([i, j], axis=1), lengths)
