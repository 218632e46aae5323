"""The exact geometry kernel: is a straight segment valid against blocked cells grown by a clearance?

DESIGN.md: the configuration-space obstacle of a blocked cell is the cell grown by `c` on every
side (a square of side s + 2c). A segment is valid when it does not enter the open interior of
any grown cell and stays at least `c` inside the map border. Touching is allowed with a
tolerance of 1e-9 m. The obstacle is the union of the grown cells (outside the grid counts as
blocked), so at c = 0 a segment lying exactly on the shared edge of two blocked cells, which is
in neither cell's open interior, is a passage through a wall and invalid too (`_seam_hit`).
This replaces the paper's circle test of Eq. 8-9, which leaves gaps between cells or closes
corridors.

The test per (segment, grown cell) is a strict Liang-Barsky clip against the grown square shrunk
by the tolerance: the segment is invalid when the clipped parameter interval has positive length.

    y ^     grown cell (open)         the segment enters the open square
      |   +-----------------+         iff t_enter < t_exit after clipping
      |   |   +---------+   |         x and y slabs; a segment that only
      |   |   | blocked |   |  c      touches an edge or a corner gives
      |   |   +---------+   |         t_enter == t_exit and is valid.
      |   +-----------------+
      +------------------------> x

Candidate cells are visited column by column along the segment (the x-slab of each column
grown by c, and the y-range the segment covers inside it), so the cost grows with the
segment's length in cells, not with the map's area. Compiled with numba; a plain-numpy
reference (`segments_valid_reference`, all segments x all blocked cells) is kept for tests.
"""

from __future__ import annotations

import math

import numpy as np

from planner.geometry.jit import njit
from worlds.grid import Grid

TOUCH_TOL_M = 1e-9  # touching a grown obstacle is allowed up to this penetration [m]


@njit(cache=True, inline="always")
def _clip_axis(p0, dp, lo, hi, t0, t1):
    """Liang-Barsky on one axis: narrow [t0, t1] to where p0 + t dp lies in (lo, hi)."""
    if dp == 0.0:
        if lo < p0 < hi:
            return t0, t1
        return 1.0, 0.0  # empty
    ta = (lo - p0) / dp
    tb = (hi - p0) / dp
    if ta > tb:
        ta, tb = tb, ta
    return max(t0, ta), min(t1, tb)


@njit(cache=True, inline="always")
def _hits_open_box(x0, y0, dx, dy, xlo, xhi, ylo, yhi):
    """True when segment (x0, y0) + t (dx, dy), t in [0, 1], meets the open box's interior."""
    t0, t1 = _clip_axis(x0, dx, xlo, xhi, 0.0, 1.0)
    t0, t1 = _clip_axis(y0, dy, ylo, yhi, t0, t1)
    return t0 < t1


@njit(cache=True, inline="always")
def _closed_off(blocked, row, col):
    """Blocked, counting every cell outside the grid as blocked."""
    h, w = blocked.shape
    if row < 0 or col < 0 or row >= h or col >= w:
        return True
    return blocked[row, col]


@njit(cache=True)
def _seam_hit(blocked, s, tol, x0, y0, dx, dy, row, col):
    """At clearance 0 only: does the segment run along a seam of the blocked cell [row, col]?

    Two edge-adjacent blocked cells (or a blocked cell and the outside) share an edge that lies
    inside the obstacle although it belongs to neither cell's open interior; likewise a vertex
    whose four cells are all blocked. Each such edge or vertex is covered by an open box that
    lies inside the union of the cells around it, so only true passages through the wall are
    caught. (At clearance > 0 neighbouring grown cells overlap and cover their seams.)
    """
    h = 0.5 * s
    xl, xr, yb, yt = col * s, (col + 1) * s, row * s, (row + 1) * s
    for side in range(4):  # right, left, top, bottom edge
        if side == 0 and _closed_off(blocked, row, col + 1):
            if _hits_open_box(x0, y0, dx, dy, xr - h, xr + h, yb + tol, yt - tol):
                return True
        elif side == 1 and _closed_off(blocked, row, col - 1):
            if _hits_open_box(x0, y0, dx, dy, xl - h, xl + h, yb + tol, yt - tol):
                return True
        elif side == 2 and _closed_off(blocked, row + 1, col):
            if _hits_open_box(x0, y0, dx, dy, xl + tol, xr - tol, yt - h, yt + h):
                return True
        elif side == 3 and _closed_off(blocked, row - 1, col):
            if _hits_open_box(x0, y0, dx, dy, xl + tol, xr - tol, yb - h, yb + h):
                return True
    for vr in range(row, row + 2):  # the cell's four vertices, (vr, vc) in lattice units
        for vc in range(col, col + 2):
            if (
                _closed_off(blocked, vr - 1, vc - 1)
                and _closed_off(blocked, vr - 1, vc)
                and _closed_off(blocked, vr, vc - 1)
                and _closed_off(blocked, vr, vc)
            ):
                xv, yv = vc * s, vr * s
                if _hits_open_box(x0, y0, dx, dy, xv - h, xv + h, yv - h, yv + h):
                    return True
    return False


@njit(cache=True)
def _hits_blocked(blocked, s, c, tol, x0, y0, x1, y1, seam_pass):
    """Does the segment enter a grown blocked cell (or, with `seam_pass`, a seam box of one)?

    Visits the columns the segment's x-range reaches, and in each the rows of its y-range over
    that column's slab: the grown slab [col s - c, (col + 1) s + c] for the cells; for the
    seams, whose boxes reach half a cell beyond their cell, the slab widened by half a cell.
    """
    height, width = blocked.shape
    dx = x1 - x0
    dy = y1 - y0
    reach = 0.5 * s if seam_pass else c  # how far beyond its cell a box extends
    xmin = min(x0, x1)
    xmax = max(x0, x1)
    col_lo = max(int(math.floor((xmin - reach) / s)), 0)
    col_hi = min(int(math.floor((xmax + reach) / s)), width - 1)
    for col in range(col_lo, col_hi + 1):
        bxlo = col * s - reach + tol
        bxhi = (col + 1) * s + reach - tol
        if dx == 0.0:
            ya = y0
            yb = y1
        else:  # y-range of the segment over this column's slab
            ta = (max(bxlo, xmin) - x0) / dx
            tb = (min(bxhi, xmax) - x0) / dx
            ta = min(max(ta, 0.0), 1.0)
            tb = min(max(tb, 0.0), 1.0)
            ya = y0 + ta * dy
            yb = y0 + tb * dy
        row_lo = max(int(math.floor((min(ya, yb) - reach) / s)), 0)
        row_hi = min(int(math.floor((max(ya, yb) + reach) / s)), height - 1)
        for row in range(row_lo, row_hi + 1):
            if not blocked[row, col]:
                continue
            if seam_pass:
                if _seam_hit(blocked, s, tol, x0, y0, dx, dy, row, col):
                    return True
            elif _hits_open_box(x0, y0, dx, dy, bxlo, bxhi, row * s - c + tol, (row + 1) * s + c - tol):
                return True
    return False


@njit(cache=True, inline="always")
def _inside_border(blocked, s, c, tol, x0, y0, x1, y1):
    """Both endpoints at least c - tol inside the map's border: the map shrunk by c is convex,
    so then the whole segment is."""
    height, width = blocked.shape
    lo = c - tol
    hix = width * s - c + tol
    hiy = height * s - c + tol
    return lo <= x0 <= hix and lo <= x1 <= hix and lo <= y0 <= hiy and lo <= y1 <= hiy


@njit(cache=True)
def _segment_valid(blocked, s, c, tol, x0, y0, x1, y1):
    if not _inside_border(blocked, s, c, tol, x0, y0, x1, y1):
        return False
    if not (math.isfinite(x0) and math.isfinite(y0) and math.isfinite(x1) and math.isfinite(y1)):
        return False
    if _hits_blocked(blocked, s, c, tol, x0, y0, x1, y1, False):
        return False
    # At c = 0 the grown cells do not overlap: a segment that enters no cell can still run
    # along (within tol of) the seam between two of them, through the wall. Such a segment may
    # be far from axis-parallel over its whole length (a long one, |dx| of a few tol), so every
    # segment that passed the cells is tested against the seam boxes too.
    if c <= tol and _hits_blocked(blocked, s, c, tol, x0, y0, x1, y1, True):
        return False
    return True


@njit(cache=True)
def _segments_valid(blocked, s, c, tol, a, b):
    n = a.shape[0]
    out = np.empty(n, dtype=np.bool_)
    for k in range(n):
        out[k] = _segment_valid(blocked, s, c, tol, a[k, 0], a[k, 1], b[k, 0], b[k, 1])
    return out


@njit(cache=True)
def _polylines_valid(blocked, s, c, tol, pts):
    """pts: (m, n, 2) polylines; True where every segment of polyline k is valid."""
    m, n = pts.shape[0], pts.shape[1]
    out = np.empty(m, dtype=np.bool_)
    for k in range(m):
        ok = True
        for q in range(n - 1):
            if not _segment_valid(
                blocked, s, c, tol, pts[k, q, 0], pts[k, q, 1], pts[k, q + 1, 0], pts[k, q + 1, 1]
            ):
                ok = False
                break
        out[k] = ok
    return out


# For other compiled (numba) callers: (blocked, s, c, tol, x0, y0, x1, y1) -> bool.
segment_valid_compiled = _segment_valid

_SAT_CHUNK = 16  # rows of a column range counted at once in `_hits_blocked_sat`


@njit(cache=True, inline="always")
def _column_count(sat, col, row_lo, row_hi):
    """Blocked cells of column `col`, rows row_lo..row_hi, from a summed-area table."""
    return sat[row_hi + 1, col + 1] - sat[row_lo, col + 1] - sat[row_hi + 1, col] + sat[row_lo, col]


@njit(cache=True)
def _hits_blocked_sat(blocked, sat, s, c, tol, x0, y0, x1, y1):
    """`_hits_blocked` (the grown cells, not the seams) testing the same blocked cells with the
    same arithmetic, but skipping, by the summed-area table `sat` of `blocked`
    (`planner.geometry.grown.summed_area`), every column range and every run of `_SAT_CHUNK`
    rows that holds no blocked cell. Its answer is the kernel's: a cell that is not blocked is
    never tested, and the order of the tests does not change whether one of them hits. It saves
    the reads of free cells, one cache line each down a column."""
    height, width = blocked.shape
    dx = x1 - x0
    dy = y1 - y0
    xmin = min(x0, x1)
    xmax = max(x0, x1)
    col_lo = max(int(math.floor((xmin - c) / s)), 0)
    col_hi = min(int(math.floor((xmax + c) / s)), width - 1)
    for col in range(col_lo, col_hi + 1):
        bxlo = col * s - c + tol
        bxhi = (col + 1) * s + c - tol
        if dx == 0.0:
            ya = y0
            yb = y1
        else:
            ta = (max(bxlo, xmin) - x0) / dx
            tb = (min(bxhi, xmax) - x0) / dx
            ta = min(max(ta, 0.0), 1.0)
            tb = min(max(tb, 0.0), 1.0)
            ya = y0 + ta * dy
            yb = y0 + tb * dy
        row_lo = max(int(math.floor((min(ya, yb) - c) / s)), 0)
        row_hi = min(int(math.floor((max(ya, yb) + c) / s)), height - 1)
        if row_lo > row_hi or _column_count(sat, col, row_lo, row_hi) == 0:
            continue
        for first in range(row_lo, row_hi + 1, _SAT_CHUNK):
            last = min(first + _SAT_CHUNK - 1, row_hi)
            if _column_count(sat, col, first, last) == 0:
                continue
            for row in range(first, last + 1):
                if blocked[row, col] and _hits_open_box(
                    x0, y0, dx, dy, bxlo, bxhi, row * s - c + tol, (row + 1) * s + c - tol
                ):
                    return True
    return False


@njit(cache=True)
def segment_valid_sat(blocked, sat, s, c, tol, x0, y0, x1, y1):
    """`segment_valid_compiled`, the same answer, faster near few obstacles given the
    summed-area table `sat` of `blocked` ((H + 1, W + 1); `_hits_blocked_sat`). At c <= tol
    (the seam test) or without a table of that shape it is the plain kernel."""
    height, width = blocked.shape
    if c <= tol or sat.shape[0] != height + 1 or sat.shape[1] != width + 1:
        return _segment_valid(blocked, s, c, tol, x0, y0, x1, y1)
    lo = c - tol
    hix = width * s - c + tol
    hiy = height * s - c + tol
    if not (lo <= x0 <= hix and lo <= x1 <= hix and lo <= y0 <= hiy and lo <= y1 <= hiy):
        return False
    if not (math.isfinite(x0) and math.isfinite(y0) and math.isfinite(x1) and math.isfinite(y1)):
        return False
    return not _hits_blocked_sat(blocked, sat, s, c, tol, x0, y0, x1, y1)


class Collision:
    """The exact kernel bound to one grid and one clearance (arrays prepared once)."""

    def __init__(self, grid: Grid, clearance_m: float, tol_m: float = TOUCH_TOL_M) -> None:
        if not (math.isfinite(clearance_m) and clearance_m >= 0):
            raise ValueError(f"clearance must be a finite number >= 0, got {clearance_m!r}")
        self.grid = grid
        self.clearance_m = float(clearance_m)
        self.tol_m = float(tol_m)
        self._blocked = np.ascontiguousarray(grid.blocked, dtype=np.bool_)
        self._s = float(grid.cell_size_m)

    @property
    def arrays(self) -> tuple[np.ndarray, float, float, float]:
        """(blocked, s, c, tol): the arguments `segment_valid_compiled` takes first."""
        return self._blocked, self._s, self.clearance_m, self.tol_m

    def segments_valid(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Validity of the segments a[k] -> b[k]; a, b are (m, 2) arrays in metres."""
        a = np.ascontiguousarray(a, dtype=np.float64).reshape(-1, 2)
        b = np.ascontiguousarray(b, dtype=np.float64).reshape(-1, 2)
        if a.shape != b.shape:
            raise ValueError(f"segment endpoint arrays differ in shape: {a.shape} vs {b.shape}")
        return _segments_valid(self._blocked, self._s, self.clearance_m, self.tol_m, a, b)

    def segment_valid(self, a, b) -> bool:
        return bool(
            _segment_valid(
                self._blocked,
                self._s,
                self.clearance_m,
                self.tol_m,
                float(a[0]),
                float(a[1]),
                float(b[0]),
                float(b[1]),
            )
        )

    def points_valid(self, p: np.ndarray) -> np.ndarray:
        """Validity of points (zero-length segments), (m, 2) in metres."""
        return self.segments_valid(p, p)

    def polylines_valid(self, pts: np.ndarray) -> np.ndarray:
        """(m, n, 2) batch of polylines -> (m,) bool, every segment valid."""
        pts = np.ascontiguousarray(pts, dtype=np.float64)
        return _polylines_valid(self._blocked, self._s, self.clearance_m, self.tol_m, pts)

    def path_valid(self, waypoints: np.ndarray) -> bool:
        """True when every segment of the polyline is valid (a single point: the point is)."""
        w = np.asarray(waypoints, dtype=np.float64).reshape(-1, 2)
        if len(w) == 1:
            return bool(self.points_valid(w)[0])
        return bool(self.segments_valid(w[:-1], w[1:]).all())

    def first_invalid_segment(self, waypoints: np.ndarray) -> int | None:
        """Index of the first invalid segment of a polyline, or None when all are valid."""
        w = np.asarray(waypoints, dtype=np.float64).reshape(-1, 2)
        bad = np.flatnonzero(~self.segments_valid(w[:-1], w[1:]))
        return int(bad[0]) if len(bad) else None


def obstacle_boxes(grid: Grid, clearance_m: float, tol_m: float = TOUCH_TOL_M) -> np.ndarray:
    """(k, 4) open boxes [xlo, xhi, ylo, yhi] whose union is the kernel's obstacle interior.

    The grown blocked cells shrunk by the tolerance; at clearance <= tolerance also the seam
    boxes of `_seam_hit` (shared edges between blocked cells or with the outside, and vertices
    with four blocked cells around them). Plain numpy, for the reference and for drawing.
    """
    s, c, tol = grid.cell_size_m, clearance_m, tol_m
    ij = grid.blocked_index.astype(np.float64)  # (k, 2) 0-based (col, row)
    boxes = [
        np.column_stack(
            [
                ij[:, 0] * s - c + tol,
                (ij[:, 0] + 1) * s + c - tol,
                ij[:, 1] * s - c + tol,
                (ij[:, 1] + 1) * s + c - tol,
            ]
        )
    ]
    if c <= tol and len(ij):
        pad = np.ones((grid.height + 2, grid.width + 2), dtype=bool)  # outside is blocked
        pad[1:-1, 1:-1] = grid.blocked
        h = 0.5 * s
        # vertical seams x = k s between horizontally adjacent closed cells (k = 0 .. W)
        r, k = np.nonzero(pad[1:-1, :-1] & pad[1:-1, 1:])  # cells (r, k-1) and (r, k)
        boxes.append(np.column_stack([k * s - h, k * s + h, r * s + tol, (r + 1) * s - tol]))
        # horizontal seams y = k s
        k, cc = np.nonzero(pad[:-1, 1:-1] & pad[1:, 1:-1])
        boxes.append(np.column_stack([cc * s + tol, (cc + 1) * s - tol, k * s - h, k * s + h]))
        # vertices with all four cells closed
        vr, vc = np.nonzero(pad[:-1, :-1] & pad[:-1, 1:] & pad[1:, :-1] & pad[1:, 1:])
        boxes.append(np.column_stack([vc * s - h, vc * s + h, vr * s - h, vr * s + h]))
    return np.concatenate(boxes).astype(np.float64)


def segments_valid_reference(
    grid: Grid, clearance_m: float, a: np.ndarray, b: np.ndarray, tol_m: float = TOUCH_TOL_M
) -> np.ndarray:
    """Plain-numpy statement of the same rule: every segment against every obstacle box.

    Memory is O(segments x boxes); meant for tests and small maps, not for planning.
    """
    a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 2)
    c = clearance_m
    w_m, h_m = grid.size_m
    pts = np.concatenate([a, b], axis=0)
    inside = (pts[:, 0] >= c - tol_m) & (pts[:, 0] <= w_m - c + tol_m)
    inside &= (pts[:, 1] >= c - tol_m) & (pts[:, 1] <= h_m - c + tol_m)
    inside &= np.isfinite(pts).all(axis=1)
    border_ok = inside[: len(a)] & inside[len(a) :]
    boxes = obstacle_boxes(grid, c, tol_m)
    if len(boxes) == 0:
        return border_ok
    lo = boxes[:, [0, 2]]  # (k, 2)
    hi = boxes[:, [1, 3]]
    p0 = a[:, None, :]  # (m, 1, 2)
    d = (b - a)[:, None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        ta = (lo[None] - p0) / d
        tb = (hi[None] - p0) / d
    t_near = np.where(d == 0, -np.inf, np.minimum(ta, tb))
    t_far = np.where(d == 0, np.inf, np.maximum(ta, tb))
    parallel_out = (d == 0) & ~((lo[None] < p0) & (p0 < hi[None]))
    t0 = np.maximum(0.0, t_near.max(axis=2))
    t1 = np.minimum(1.0, t_far.min(axis=2))
    hit = (t0 < t1) & ~parallel_out.any(axis=2)
    return border_ok & ~hit.any(axis=1)
