"""A quick certificate in front of the exact kernel: cells far from every grown obstacle.

On a fine map the exact kernel (`planner.geometry.collision`) visits, for each column a segment
crosses, every row within the clearance of it: about 2 c / s + 1 cells per column, 17 on Nav2's
warehouse (0.03 m cells, c = 0.25 m). Most segments the references test run through open
floor. This module marks the cells that no grown cell comes near:

    clear[r, q]  <=>  no blocked cell (r', q') with |r' - r| <= K and |q' - q| <= K,
                      K = ceil(c / s) + 1

A grown cell is the blocked cell widened by c, so it reaches ceil(c / s) cells beyond it; one
more cell of margin means every point within one cell of a clear cell is outside every grown
cell by at least a cell width, far beyond the kernel's 1e-9 m tolerance and any rounding of
where a segment crosses a column. A segment whose endpoints pass the kernel's border test and
whose every crossed cell is clear is therefore valid, and `segment_valid_quick` answers True
without the kernel; in every other case it asks the kernel. Its answer is always the kernel's,
so a search or refinement using it makes bit-for-bit the same decisions, only faster. Its
last resort is the kernel variant that skips blocked-free stretches by a summed-area table
(`planner.geometry.collision.segment_valid_sat`), the same answer again.

`deep[r, q]` is the converse: some blocked cell within floor(c / s) - 1 cells, so the whole
closed cell lies at least one cell width inside that cell's grown square and no point in it is
valid. Below one cell of clearance no cell is deep. At c <= tol (seams count as walls there) no
cell is clear either, and the kernel decides everything.
"""

from __future__ import annotations

import math
import weakref

import numpy as np

from planner.geometry.collision import Collision, segment_valid_sat
from planner.geometry.jit import njit


@njit(cache=True)
def summed_area(blocked):
    """(H + 1, W + 1) int64: sat[r, q] = blocked cells in rows < r and columns < q."""
    h, w = blocked.shape
    sat = np.zeros((h + 1, w + 1), dtype=np.int64)
    for r in range(h):
        run = 0
        for q in range(w):
            run += 1 if blocked[r, q] else 0
            sat[r + 1, q + 1] = sat[r, q + 1] + run
    return sat


@njit(cache=True, inline="always")
def blocked_in(sat, r0, r1, q0, q1):
    """Blocked cells in rows r0..r1 and columns q0..q1 (inclusive, clipped to the grid)."""
    h, w = sat.shape[0] - 1, sat.shape[1] - 1
    r0, r1, q0, q1 = max(r0, 0), min(r1, h - 1), max(q0, 0), min(q1, w - 1)
    if r0 > r1 or q0 > q1:
        return 0
    return sat[r1 + 1, q1 + 1] - sat[r0, q1 + 1] - sat[r1 + 1, q0] + sat[r0, q0]


@njit(cache=True)
def _window_counts(sat, k):
    """Blocked cells in the (2k + 1)^2 window around each cell (clipped at the grid), from the
    summed-area table of the blocked cells."""
    h, w = sat.shape[0] - 1, sat.shape[1] - 1
    out = np.empty((h, w), dtype=np.int64)
    for r in range(h):
        r0, r1 = max(r - k, 0), min(r + k + 1, h)
        for q in range(w):
            q0, q1 = max(q - k, 0), min(q + k + 1, w)
            out[r, q] = sat[r1, q1] - sat[r0, q1] - sat[r1, q0] + sat[r0, q0]
    return out


def clear_cells(
    blocked: np.ndarray, s: float, c: float, tol: float, sat: np.ndarray | None = None
) -> np.ndarray:
    """(H, W) bool, `clear` of the module docstring (all False at c <= tol); `sat`, the
    blocked cells' summed-area table, when the caller has it."""
    if c <= tol or blocked.size == 0:
        return np.zeros(blocked.shape, dtype=np.bool_)
    k = int(math.ceil(c / s)) + 1
    if sat is None:
        sat = summed_area(np.ascontiguousarray(blocked, dtype=np.bool_))
    return np.ascontiguousarray(_window_counts(sat, k) == 0)


def deep_cells(blocked: np.ndarray, s: float, c: float, sat: np.ndarray | None = None) -> np.ndarray:
    """(H, W) bool, `deep` of the module docstring (all False below one cell of clearance)."""
    k = int(math.floor(c / s)) - 1
    if k < 0 or blocked.size == 0:
        return np.zeros(blocked.shape, dtype=np.bool_)
    if sat is None:
        sat = summed_area(np.ascontiguousarray(blocked, dtype=np.bool_))
    return np.ascontiguousarray(_window_counts(sat, k) > 0)


_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _cached(collision: Collision) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    got = _CACHE.get(collision)
    if got is None:
        blocked, s, c, tol = collision.arrays
        sat = summed_area(np.ascontiguousarray(blocked, dtype=np.bool_))
        got = (clear_cells(blocked, s, c, tol, sat), deep_cells(blocked, s, c, sat), sat)
        _CACHE[collision] = got
    return got


def tables(collision: Collision) -> tuple[np.ndarray, np.ndarray]:
    """(clear, deep) for this kernel's grid and clearance, computed once per `Collision`."""
    clear, deep, _ = _cached(collision)
    return clear, deep


def sat_table(collision: Collision) -> np.ndarray:
    """The summed-area table of the kernel's blocked cells ((H + 1, W + 1) int64, `summed_area`)
    that `segment_valid_quick` hands to `segment_valid_sat`, computed once per `Collision`."""
    return _cached(collision)[2]


@njit(cache=True, inline="always")
def segment_clear(clear, s, c, tol, x0, y0, x1, y1):
    """True only when the segment is certainly valid: finite, endpoints inside the map shrunk
    by c (the kernel's border test), and every cell it crosses clear. False says nothing."""
    height, width = clear.shape
    if not (math.isfinite(x0) and math.isfinite(y0) and math.isfinite(x1) and math.isfinite(y1)):
        return False
    lo = c - tol
    hix = width * s - c + tol
    hiy = height * s - c + tol
    if not (lo <= x0 <= hix and lo <= x1 <= hix and lo <= y0 <= hiy and lo <= y1 <= hiy):
        return False
    xmin = min(x0, x1)
    xmax = max(x0, x1)
    col_lo = int(math.floor(xmin / s))
    col_hi = int(math.floor(xmax / s))
    if col_lo < 0 or col_hi >= width:
        return False
    dx = x1 - x0
    dy = y1 - y0
    for col in range(col_lo, col_hi + 1):
        if dx == 0.0:
            ya = y0
            yb = y1
        else:  # y-range of the segment over this column
            ta = min(max((max(col * s, xmin) - x0) / dx, 0.0), 1.0)
            tb = min(max((min((col + 1) * s, xmax) - x0) / dx, 0.0), 1.0)
            ya = y0 + ta * dy
            yb = y0 + tb * dy
        row_lo = int(math.floor(min(ya, yb) / s))
        row_hi = int(math.floor(max(ya, yb) / s))
        if row_lo < 0 or row_hi >= height:
            return False
        for row in range(row_lo, row_hi + 1):
            if not clear[row, col]:
                return False
    return True


@njit(cache=True, inline="always")
def point_deep(deep, s, x, y):
    """True only when the point is certainly invalid (it lies in a deep cell)."""
    height, width = deep.shape
    if not (math.isfinite(x) and math.isfinite(y)):
        return False
    q = int(math.floor(x / s))
    r = int(math.floor(y / s))
    return 0 <= q < width and 0 <= r < height and deep[r, q]


@njit(cache=True)
def segment_deep(deep, s, x0, y0, x1, y1):
    """True only when the segment is certainly invalid: a point sampled on it (at most a cell
    apart, ends included) lies in a deep cell. False says nothing."""
    if not (math.isfinite(x0) and math.isfinite(y0) and math.isfinite(x1) and math.isfinite(y1)):
        return False
    dx = x1 - x0
    dy = y1 - y0
    n = int(max(abs(dx), abs(dy)) / s) + 1
    if n > 4 * (deep.shape[0] + deep.shape[1]):  # longer than the map: leave it to the kernel
        return False
    for i in range(n + 1):
        t = i / n
        if point_deep(deep, s, x0 + t * dx, y0 + t * dy):
            return True
    return False


@njit(cache=True)
def segment_valid_quick(blocked, sat, clear, deep, s, c, tol, x0, y0, x1, y1):
    """The exact kernel's answer: True when `segment_clear` certifies the segment, False when
    `segment_deep` does, else the kernel's, by `segment_valid_sat` with the summed-area table
    `sat` of `blocked` (which skips the blocked-free stretches and tests the same cells with
    the same arithmetic; `sat_table`). A `sat` of another shape means the plain kernel."""
    if segment_clear(clear, s, c, tol, x0, y0, x1, y1):
        return True
    if segment_deep(deep, s, x0, y0, x1, y1):
        return False
    return segment_valid_sat(blocked, sat, s, c, tol, x0, y0, x1, y1)
