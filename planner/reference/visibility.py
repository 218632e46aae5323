"""Visibility graph over the corners of the clearance-grown blocked cells where a path may bend.

The fastest polygonal path among the grown blocked cells (DESIGN.md) is sought among paths
that bend only at corners of grown cells. A corner itself is a valid point (the kernel allows
touching), so the vertices are the exact corners. Not every valid corner is kept: one in the
middle of a straight stretch of wall, where the free space around it is a half-plane, is
dropped (there are many of them and the corners where the wall ends serve instead). Every
other valid corner is a vertex: the convex corners of the obstacles, and the degenerate ones
where grown boundaries coincide (c = s/2, c = s, corners on the border band), where the free
space around a corner is made of quadrants and of rays between touching cells:

        free space around a corner p       kept?
        three quadrants                    yes (a convex corner)
        one quadrant, two rays             yes (a room corner: a path along both walls bends here)
        two opposite quadrants             yes (a pinch between diagonal cells)
        rays only (an L, a T, a cross)     yes (corridors of zero width at c = s/2)
        half-plane + the opposite ray      yes (a corridor of zero width ends in a wall)
        half-plane                         no  (a straight wall)

The free space around p is read off eight probes, segments from p of length `probe_m`
(quadrant diagonals and axis rays), tested by the exact kernel. The probe is shorter than any
gap between distinct lines of the corner lattice {k s - c, k s + c} (the map border lies on it
too), so it sees exactly the grown cells whose boundary passes through p, and far longer than
the kernel's tolerance; lines closer than a few tolerances are one line, as the kernel sees
them. `bend_corners` computes them compiled, with the kernel's answers by cheaper means (the
point test by the summed-area table, `point_valid_sat`; the probes against only the boxes near
the corner, `_is_wall_near`); `bend_corners_reference` is the plain-numpy statement of the same
rule, kept for tests.

`visibility_graph` joins every pair of vertices (start and goal included) that see each other:
the segment is valid for the exact kernel (`Collision.segments_valid`, one batch call for all
pairs), which also rejects a segment along the seam between two blocked cells at clearance 0.
It tests all V^2/2 pairs and is the reference the lazy search of `planner.reference.cornergraph` is
checked against; that search uses `graph_points` and tests only the pairs it needs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.geometry.clearcells import blocked_in, point_deep, sat_table, tables
from planner.geometry.collision import _hits_open_box, _inside_border, segment_valid_compiled
from planner.geometry.jit import njit
from planner.problem import Problem

QUICK_MIN_C = 1e-6  # below this clearance [m] every corner goes to the kernel
COINCIDENT_TOLS = 4.0  # lattice lines closer than this many kernel tolerances are one line


def probe_m(s: float, c: float, tol: float) -> float:
    """Probe length [m]: half the smallest gap between distinct corner-lattice lines, at most s / 4.

    Along an axis the lines k s - c and k s + c leave gaps of (2c mod s) and s - (2c mod s).
    """
    d1 = math.fmod(2.0 * c, s)
    gaps = [g for g in (d1, s - d1) if g > COINCIDENT_TOLS * tol]
    return min([0.25 * s] + [0.5 * g for g in gaps])


@dataclass(frozen=True, eq=False)
class VisibilityGraph:
    """Vertices (0 = start, 1 = goal, then corners) and the symmetric visibility edges.

    `points` is (V, 2) in metres; `edges` is (E, 2) vertex indices with i < j; `lengths_m` (E,).
    """

    points: np.ndarray
    edges: np.ndarray
    lengths_m: np.ndarray


@njit(cache=True, inline="always")
def _ok(blocked, s, c, tol, x0, y0, x1, y1):
    return segment_valid_compiled(blocked, s, c, tol, x0, y0, x1, y1)


@njit(cache=True, inline="always")
def _half_plane(quad, ray):
    """Two neighbouring free quadrants k, k + 1, the other two blocked, and the ray between
    those two (k + 3) blocked: the free space around the point is a half-plane."""
    for k in range(4):
        if (quad[k] and quad[(k + 1) % 4] and not quad[(k + 2) % 4] and not quad[(k + 3) % 4]
                and not ray[(k + 3) % 4]):
            return True
    return False


@njit(cache=True)
def _is_wall(blocked, s, c, tol, x, y, r):
    """Is the free space around the valid point (x, y) a half-plane (probes of length r)?

    Quadrant k lies between the rays k and k + 1 (ray k points at k * 90 degrees): a half-plane
    is two neighbouring free quadrants k, k + 1, the other two blocked, and the ray between
    those two (k + 3) blocked.
    """
    d = r / math.sqrt(2.0)
    quad = np.empty(4, dtype=np.bool_)
    ray = np.empty(4, dtype=np.bool_)
    for k in range(4):
        qx = d if k == 0 or k == 3 else -d
        qy = d if k < 2 else -d
        quad[k] = _ok(blocked, s, c, tol, x, y, x + qx, y + qy)
        rx = r if k == 0 else (-r if k == 2 else 0.0)
        ry = r if k == 1 else (-r if k == 3 else 0.0)
        ray[k] = _ok(blocked, s, c, tol, x, y, x + rx, y + ry)
    return _half_plane(quad, ray)


@njit(cache=True, inline="always")
def _first_above(x, s, c, tol, guess):
    """The least integer k >= guess with (k + 1) s + c - tol > x (guess must be below it)."""
    k = guess
    while (k + 1) * s + c - tol <= x:
        k += 1
    return k


@njit(cache=True, inline="always")
def _last_below(x, s, c, tol, guess):
    """The largest integer k <= guess with k s - c + tol < x (guess must be above it)."""
    k = guess
    while k * s - c + tol >= x:
        k -= 1
    return k


@njit(cache=True)
def point_valid_sat(blocked, sat, s, c, tol, x, y):
    """The exact kernel's answer on the point (x, y) (`segment_valid_compiled` from (x, y) to
    itself, c > tol), in O(1) by the summed-area table `sat` of `blocked`.

    The kernel rejects the point outside the map shrunk by c, or inside the open box
    (q s - c + tol, (q + 1) s + c - tol) x (r s - c + tol, (r + 1) s + c - tol) of a blocked
    cell (r, q). The columns whose box holds x are one run q_lo..q_hi, found by the same float
    comparisons (each bound is monotone in q), the rows likewise; the point is valid when that
    rectangle, clipped to the grid, holds no blocked cell."""
    height, width = blocked.shape
    lo = c - tol
    hix = width * s - c + tol
    hiy = height * s - c + tol
    if not (lo <= x <= hix and lo <= y <= hiy):
        return False
    if not (math.isfinite(x) and math.isfinite(y)):
        return False
    q_lo = _first_above(x, s, c, tol, int(math.floor((x - c) / s)) - 2)
    q_hi = _last_below(x, s, c, tol, int(math.floor((x + c) / s)) + 2)
    r_lo = _first_above(y, s, c, tol, int(math.floor((y - c) / s)) - 2)
    r_hi = _last_below(y, s, c, tol, int(math.floor((y + c) / s)) + 2)
    return blocked_in(sat, r_lo, r_hi, q_lo, q_hi) == 0


@njit(cache=True, inline="always")
def _probe_valid(blocked, s, c, tol, x0, y0, x1, y1, boxes, nb):
    """The exact kernel's answer on the probe (x0, y0)-(x1, y1) at c > tol, testing only the
    open boxes boxes[:nb] (`_is_wall_near` collects them): the same border test, and the same
    `_hits_open_box` on the same bounds, as `segment_valid_compiled`."""
    if not _inside_border(blocked, s, c, tol, x0, y0, x1, y1):
        return False
    dx = x1 - x0
    dy = y1 - y0
    for i in range(nb):
        if _hits_open_box(x0, y0, dx, dy, boxes[i, 0], boxes[i, 1], boxes[i, 2], boxes[i, 3]):
            return False
    return True


@njit(cache=True)
def _is_wall_near(blocked, s, c, tol, x, y, r, boxes):
    """`_is_wall` at c > tol, probing only the blocked cells whose open grown box comes within
    r + tol of (x, y) on both axes (a probe of length r cannot reach another box; the kernel's
    own cell walk visits a superset of these and no others can hold a probe point). Near a
    corner there are ~2 c / s + 1 of them, against the ~(2 c / s + 1)^2 cells each of the
    kernel's eight walks reads. `boxes` is scratch of (2 (c + r) / s + 5)^2 rows."""
    h, w = blocked.shape
    q0 = max(int(math.floor((x - r - c) / s)) - 1, 0)
    q1 = min(int(math.floor((x + r + c) / s)) + 1, w - 1)
    r0 = max(int(math.floor((y - r - c) / s)) - 1, 0)
    r1 = min(int(math.floor((y + r + c) / s)) + 1, h - 1)
    nb = 0
    for row in range(r0, r1 + 1):
        ylo = row * s - c + tol
        yhi = (row + 1) * s + c - tol
        if not (yhi > y - r - tol and ylo < y + r + tol):
            continue
        for col in range(q0, q1 + 1):
            if not blocked[row, col]:
                continue
            xlo = col * s - c + tol
            xhi = (col + 1) * s + c - tol
            if xhi > x - r - tol and xlo < x + r + tol:
                boxes[nb, 0] = xlo
                boxes[nb, 1] = xhi
                boxes[nb, 2] = ylo
                boxes[nb, 3] = yhi
                nb += 1
    d = r / math.sqrt(2.0)
    quad = np.empty(4, dtype=np.bool_)
    ray = np.empty(4, dtype=np.bool_)
    for k in range(4):
        qx = d if k == 0 or k == 3 else -d
        qy = d if k < 2 else -d
        quad[k] = _probe_valid(blocked, s, c, tol, x, y, x + qx, y + qy, boxes, nb)
        rx = r if k == 0 else (-r if k == 2 else 0.0)
        ry = r if k == 1 else (-r if k == 3 else 0.0)
        ray[k] = _probe_valid(blocked, s, c, tol, x, y, x + rx, y + ry, boxes, nb)
    return _half_plane(quad, ray)


@njit(cache=True)
def _bend_corners(blocked, deep, sat, s, c, tol, r):
    """Valid grown-cell corners that are not on a straight wall, in cell order (may repeat).

    Two cheap tests reject most corners before the kernel is asked, each only where the kernel
    would reject them too: the corner lies in a `deep` cell (`planner.geometry.clearcells`), or
    a blocked cell lies in the m x m block diagonally beyond the corner (offsets 1..m along both
    axes, m = max(1, floor(2 c / s - 1/2))), whose grown square then holds the corner strictly
    inside, by at least min(c, 1.5 s) >> tol on both axes. Skipped at c <= `QUICK_MIN_C`.
    `sat` is the summed-area table of `blocked` (`planner.geometry.clearcells.sat_table`); the
    point test (`point_valid_sat`) and the probes (`_is_wall_near`) give the kernel's answers."""
    h, w = blocked.shape
    out = np.empty((4 * int(blocked.sum()) + 1, 2))
    n = 0
    half = 0.5 * s + c
    quick = c > QUICK_MIN_C
    m = max(1, int(2.0 * c / s - 0.5))
    span = int(2.0 * (c + r) / s) + 5  # rows (columns) `_is_wall_near` scans, at most
    boxes = np.empty((span * span, 4))
    for row in range(h):
        for q in range(w):
            if not blocked[row, q]:
                continue
            cx = (q + 0.5) * s
            cy = (row + 0.5) * s
            for k in range(4):
                sx = -1.0 if k % 2 == 0 else 1.0
                sy = -1.0 if k < 2 else 1.0
                x = cx + sx * half
                y = cy + sy * half
                if quick:
                    rd, qd = row + int(sy), q + int(sx)  # the diagonal neighbour, the usual culprit
                    if 0 <= rd < h and 0 <= qd < w and blocked[rd, qd]:
                        continue
                    r0, r1 = (row + 1, row + m) if sy > 0 else (row - m, row - 1)
                    q0, q1 = (q + 1, q + m) if sx > 0 else (q - m, q - 1)
                    if blocked_in(sat, r0, r1, q0, q1) > 0 or point_deep(deep, s, x, y):
                        continue
                if quick:
                    if not point_valid_sat(blocked, sat, s, c, tol, x, y):
                        continue
                    if _is_wall_near(blocked, s, c, tol, x, y, r, boxes):
                        continue
                elif not _ok(blocked, s, c, tol, x, y, x, y) or _is_wall(blocked, s, c, tol, x, y, r):
                    continue
                out[n, 0] = x
                out[n, 1] = y
                n += 1
    return out[:n]


SAME_POINT_REL = 1e-12  # points closer than this times (1 + the map's extent) are one point


def _one_of_each(pts: np.ndarray, extent: float) -> np.ndarray:
    """Sorted points, one per cluster closer than SAME_POINT_REL: the cells around a corner
    compute it with different roundings (c = s/2: (q + 0.5) s + s/2 + c and (q + 2.5) s - s/2 - c)."""
    if len(pts) == 0:
        return np.zeros((0, 2))
    pts = np.unique(pts, axis=0)
    key = np.round(pts / (SAME_POINT_REL * (1.0 + extent)))
    _, first = np.unique(key, axis=0, return_index=True)
    return pts[np.sort(first)]


def bend_corners(problem: Problem) -> np.ndarray:
    """(k, 2) valid grown-cell corners where a path may bend (module docstring), sorted."""
    blocked, s, c, tol = problem.collision.arrays
    deep = tables(problem.collision)[1]
    pts = _bend_corners(blocked, deep, sat_table(problem.collision), s, c, tol, probe_m(s, c, tol))
    return _one_of_each(pts, max(problem.grid.size_m))


def graph_points(problem: Problem) -> np.ndarray:
    """The graph's vertices: start (0), goal (1), then the bend corners, read-only. A corner at
    the start or the goal (up to rounding) is left out: a segment of ~1e-17 m between them
    would have no heading to turn from."""
    ends = np.array([problem.start, problem.goal])
    corners = bend_corners(problem)
    near = SAME_POINT_REL * (1.0 + max(problem.grid.size_m))
    if len(corners):
        d = np.abs(corners[:, None, :] - ends[None]).max(axis=2).min(axis=1)
        corners = corners[d > near]
    points = np.vstack([ends, corners])
    points.setflags(write=False)
    return points


def bend_corners_reference(problem: Problem) -> np.ndarray:
    """`bend_corners` in plain numpy (every corner of every blocked cell probed); for tests."""
    grid, col = problem.grid, problem.collision
    s, c = grid.cell_size_m, problem.clearance_m
    ij = grid.blocked_index.astype(np.float64)  # 0-based (column, row)
    if len(ij) == 0:
        return np.zeros((0, 2))
    signs = np.array([(-1, -1), (1, -1), (-1, 1), (1, 1)], dtype=np.float64)
    centre = (ij + 0.5) * s  # (k, 2)
    half = 0.5 * s + c
    corners = (centre[:, None, :] + signs[None] * half).reshape(-1, 2)  # (4k, 2) exact corners
    corners = corners[col.points_valid(corners)]
    r = probe_m(s, c, col.tol_m)
    d = r / math.sqrt(2.0)
    quad_dirs = np.array([(d, d), (-d, d), (-d, -d), (d, -d)])  # quadrant k between rays k, k + 1
    ray_dirs = np.array([(r, 0.0), (0.0, r), (-r, 0.0), (0.0, -r)])
    m = len(corners)
    probe = lambda dirs: col.segments_valid(  # noqa: E731
        np.repeat(corners, 4, axis=0), (corners[:, None, :] + dirs[None]).reshape(-1, 2)
    ).reshape(m, 4)
    quad, ray = probe(quad_dirs), probe(ray_dirs)
    wall = np.zeros(m, dtype=bool)
    for k in range(4):
        wall |= (quad[:, k] & quad[:, (k + 1) % 4] & ~quad[:, (k + 2) % 4] & ~quad[:, (k + 3) % 4]
                 & ~ray[:, (k + 3) % 4])
    # Neighbouring cells share corners: keep one copy of each point.
    return _one_of_each(corners[~wall], max(grid.size_m))


def visibility_graph(problem: Problem) -> VisibilityGraph:
    """Build the graph over start, goal and the bend corners with exact-kernel line of sight."""
    points = np.array(graph_points(problem))
    n = len(points)
    i, j = np.triu_indices(n, k=1)
    visible = problem.collision.segments_valid(points[i], points[j])
    i, j = i[visible], j[visible]
    lengths = np.hypot(*(points[j] - points[i]).T)
    points.setflags(write=False)
    return VisibilityGraph(points, np.stack([i, j], axis=1), lengths)
