"""Unit moves and cell centres checked from a grown-occupancy image, with the exact kernel's answers.

A* and Theta* ask the exact kernel (`planner.geometry.collision`) the same few questions at every cell:
is the centre a valid point, and is the unit move to a neighbour's centre a valid segment?
Those answers depend only on which cells near the move are blocked, and on integer offsets,
so they can be read off the Chebyshev (chessboard) distance D to the nearest blocked cell
instead: for the moves, as box counts of a summed-area table (`_fill_moves`); for the centres,
from a distance transform (`centres_valid`).

In cell units, with the move's start centre A at the origin and direction d (each component
-1, 0 or 1; d = 0 is the point test), a blocked cell at integer offset q has the open grown box
|x - q| < h per axis, h = half / s, half = s/2 + c - tol [m]. The segment t d, t in [0, 1],
enters it (Liang-Barsky, as the kernel clips) exactly when

    fixed axis (d_k = 0):      |q_k| s < half
    moving axis (d_k = +-1):   -q'_k s < half   and   q'_k s - s < half,   q'_k = d_k q_k
    two moving axes i, j:      (q'_i - q'_j) s < 2 half

    offsets q = (u, v) of the blocked cells that decide the diagonal A -> B = (1, 1) at c = 1.1 s:

        u: -2 -1  0  1  2  3     h  within Chebyshev radius `core` (here 1) of A or of B: always
    v =  2:  .  r  h  h  h  .        a hit, read from the distance transform D (D <= core);
    v =  1:  .  h  h  B  h  .     r  rim offsets that both Chebyshev balls miss but the segment's
    v =  0:  .  h  A  h  h  .        hexagon-shaped sweep catches (checked one by one);
    v = -1:  .  h  h  h  r  .     .  a miss.

Outside the grid counts as blocked; at a cell centre that is the kernel's border rule. Every
inequality above is decided with a margin `delta` [m] far above the kernel's floating-point
error (a few ulps of the map's extent) and below its touching tolerance, so a move that
touches a grown cell within the tolerance is decided here as the kernel decides it (valid).
An inequality inside the margin is ambiguous: those moves alone go to the exact kernel, with
the same segment endpoints A* used to pass. The result is identical to a kernel call per move
(tests/planner/geometry/test_grown.py checks it against `planner.search.astar.move_table_reference`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from planner.geometry.collision import Collision, segment_valid_compiled
from planner.geometry.jit import njit

_TRUE, _AMB, _FALSE = 1, 0, -1


def margin_m(col: Collision) -> float:
    """The decision margin `delta` [m]: a quarter of the touching tolerance, or 1e-13 of the
    map's extent (about 450 ulps of its largest coordinate) when that is larger."""
    w, h = col.grid.size_m
    extent = max(w, h) + 2 * col.clearance_m
    return max(0.25 * col.tol_m, 1e-13 * extent)


def decidable(col: Collision) -> bool:
    """The margin is far below a cell (always, short of cells under ~1e-8 m): the classes apply."""
    s, c, tol = col.grid.cell_size_m, col.clearance_m, col.tol_m
    delta = margin_m(col)
    return 2 * delta < s and 0.5 * s + c - tol > delta


def _lt(lhs: np.ndarray, rhs: float, delta: float) -> np.ndarray:
    """Tri-valued lhs < rhs: _TRUE beyond the margin, _FALSE beyond it the other way, else _AMB."""
    return np.where(lhs < rhs - delta, _TRUE, np.where(lhs > rhs + delta, _FALSE, _AMB))


@dataclass(frozen=True)
class OffsetClasses:
    """Which blocked-cell offsets decide one move (see the module docstring)."""

    core: int  # blocked within Chebyshev `core` of A or of B: certainly a hit
    ring_ambiguous: bool  # a blocked cell at Chebyshev core + 1 from A or B is ambiguous
    hit: np.ndarray  # (k, 2) further (col, row) offsets from A that are certainly a hit
    ambiguous: np.ndarray  # (k, 2) further offsets whose hit is within the margin


@functools.lru_cache(maxsize=256)
def classify_offsets(d: tuple[int, int], s: float, c: float, tol: float, delta: float) -> OffsetClasses:
    """Sort the integer offsets around a move along `d` (or a point, d = (0, 0)) into classes.

    A pure function of its numbers, cached (~5 ms for A*'s 8 moves at 8 cells of clearance, a
    twentieth of a plan on Nav2's warehouse map); the offset arrays are read-only."""
    half = 0.5 * s + c - tol
    if not (0 < 2 * delta < s and half > delta):  # see `decidable`
        raise ValueError(f"margin {delta:g} m too coarse for cells of {s:g} m at clearance {c:g} m")
    core = int(np.floor((half - delta) / s))
    while core * s >= half - delta:  # the largest integer with core * s < half - delta
        core -= 1
    while (core + 1) * s < half - delta:
        core += 1
    ring_amb = abs((core + 1) * s - half) <= delta
    r = core + 3
    u, v = np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1), indexing="ij")
    q = np.stack([u.ravel(), v.ravel()], axis=1)
    verdict = np.full(len(q), _TRUE)
    moving = [k for k in (0, 1) if d[k] != 0]
    for k in (0, 1):
        if d[k] == 0:
            verdict = np.minimum(verdict, _lt(np.abs(q[:, k]) * s, half, delta))
        else:
            qk = d[k] * q[:, k]
            verdict = np.minimum(verdict, _lt(-qk * s, half, delta))
            verdict = np.minimum(verdict, _lt(qk * s - s, half, delta))
    if len(moving) == 2:
        qi, qj = d[0] * q[:, 0], d[1] * q[:, 1]
        verdict = np.minimum(verdict, _lt(np.abs(qi - qj) * s, 2 * half, delta))
    norm_a = np.abs(q).max(axis=1)
    norm_b = np.abs(q - np.asarray(d)).max(axis=1)
    in_core = (norm_a <= core) | (norm_b <= core)
    if not (verdict[in_core] == _TRUE).all():  # the docstring's claim, kept honest
        raise AssertionError("a Chebyshev core offset is not a certain hit")
    rest = ~in_core
    if ring_amb:  # those are read from the distance transform (D == core + 1)
        rest &= (norm_a != core + 1) & (norm_b != core + 1)
    hit, ambiguous = q[rest & (verdict == _TRUE)], q[rest & (verdict == _AMB)]
    hit.setflags(write=False)
    ambiguous.setflags(write=False)
    return OffsetClasses(core=core, ring_ambiguous=bool(ring_amb), hit=hit, ambiguous=ambiguous)


def padded_distance(blocked: np.ndarray, pad: int) -> tuple[np.ndarray, np.ndarray]:
    """Blocked cells padded by `pad` blocked cells (the outside), and the Chebyshev distance in
    cells from every padded cell to the nearest blocked one (0 on blocked cells). Compiled
    (`_chessboard`), so a plan needs no scipy.ndimage (~0.2 s to import, half of `apso plan`'s
    start-up on a paper map)."""
    h, w = blocked.shape
    bpad = np.ones((h + 2 * pad, w + 2 * pad), dtype=bool)
    bpad[pad : pad + h, pad : pad + w] = blocked
    return bpad, _chessboard(bpad)


@njit(cache=True)
def _chessboard(blocked):
    """Two-pass chamfer transform with unit weights over the 8 neighbours: exactly the
    Chebyshev distance to the nearest True cell (scipy's `distance_transform_cdt(~blocked,
    "chessboard")`, -1 everywhere when nothing is blocked)."""
    h, w = blocked.shape
    big = h + w + 2
    d = np.empty((h, w), dtype=np.int32)
    for r in range(h):
        for c in range(w):
            if blocked[r, c]:
                d[r, c] = 0
                continue
            best = big
            if r > 0:
                for dc in (-1, 0, 1):
                    if 0 <= c + dc < w and d[r - 1, c + dc] + 1 < best:
                        best = d[r - 1, c + dc] + 1
            if c > 0 and d[r, c - 1] + 1 < best:
                best = d[r, c - 1] + 1
            d[r, c] = best
    for r in range(h - 1, -1, -1):
        for c in range(w - 1, -1, -1):
            best = d[r, c]
            if best == 0:
                continue
            if r < h - 1:
                for dc in (-1, 0, 1):
                    if 0 <= c + dc < w and d[r + 1, c + dc] + 1 < best:
                        best = d[r + 1, c + dc] + 1
            if c < w - 1 and d[r, c + 1] + 1 < best:
                best = d[r, c + 1] + 1
            d[r, c] = best
    if h > 0 and w > 0 and d[0, 0] >= big:  # nothing blocked
        d[:, :] = -1
    return d


def summed_area(blocked: np.ndarray, dtype=np.int32) -> np.ndarray:
    """(H + 1, W + 1) counts of blocked cells below and left of each lattice point (row 0 and
    column 0 zero): the summed-area table of Theta*'s and the windows' validity certificate.
    Compiled (`_fill_summed_area`): numpy's two cumsums of a bool image took ~0.1 s on Nav2's
    1006 x 1674 warehouse map."""
    sat = np.empty((blocked.shape[0] + 1, blocked.shape[1] + 1), dtype=dtype)
    _fill_summed_area(np.ascontiguousarray(blocked, dtype=np.bool_), sat)
    return sat


@njit(cache=True)
def _fill_summed_area(blocked, sat):
    """Fill every entry of `sat` (uninitialised: numpy's zeros would write it twice)."""
    h, w = blocked.shape
    sat[0, :] = 0
    for r in range(h):
        sat[r + 1, 0] = 0
        run = 0
        for c in range(w):
            run += blocked[r, c]
            sat[r + 1, c + 1] = sat[r, c + 1] + run


def _pack(arrays: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Concatenate (k_i, 2) offset lists into one array with start indices (len + 1,)."""
    at = np.zeros(len(arrays) + 1, dtype=np.int64)
    at[1:] = np.cumsum([len(a) for a in arrays])
    flat = np.concatenate([a.reshape(-1, 2) for a in arrays]).astype(np.int64)
    return flat.reshape(-1, 2), at


@njit(cache=True, inline="always")
def _any_within(sat, r, c, radius):
    """A blocked cell within Chebyshev distance `radius` of padded cell (r, c), read from the
    summed-area table `sat` of the padded image (the box must lie inside it)."""
    r0, r1, c0, c1 = r - radius, r + radius + 1, c - radius, c + radius + 1
    return sat[r1, c1] - sat[r0, c1] - sat[r1, c0] + sat[r0, c0] > 0


@njit(cache=True, inline="always")
def _cell_moves(bpad, sat, pr, pc, moves, check, core, low, ring, hit, hit_at, amb, amb_at):
    """(the certain move bits of free padded cell (pr, pc), the bits of the moves within the
    margin): the no-corner-cutting rules, then (when `check`) the offset classes of each move.
    With `check`, the cell has no blocked cell within the smallest core `low` (`_far_pass`)."""
    bits = 0
    unsure_bits = 0
    for k in range(moves.shape[0]):
        dc, dr = moves[k, 0], moves[k, 1]
        if bpad[pr + dr, pc + dc]:
            continue
        if dc != 0 and dr != 0 and (bpad[pr, pc + dc] or bpad[pr + dr, pc]):
            continue  # no corner cutting
        if check:
            ck = core[k]
            if (ck > low and _any_within(sat, pr, pc, ck)) or _any_within(sat, pr + dr, pc + dc, ck):
                continue  # D <= core at A or at B
            bad = False
            for q in range(hit_at[k], hit_at[k + 1]):
                if bpad[pr + hit[q, 1], pc + hit[q, 0]]:
                    bad = True
                    break
            if bad:
                continue
            unsure = ring[k] and (
                _any_within(sat, pr, pc, ck + 1) or _any_within(sat, pr + dr, pc + dc, ck + 1)
            )  # D == core + 1 at A or at B
            if not unsure:
                for q in range(amb_at[k], amb_at[k + 1]):
                    if bpad[pr + amb[q, 1], pc + amb[q, 0]]:
                        unsure = True
                        break
            if unsure:
                unsure_bits |= 1 << k
                continue
        bits |= 1 << k
    return bits, unsure_bits


@njit(cache=True)
def _kernel_moves(kblocked, s, c, tol, r, col, moves, unsure_bits):
    """The bits of the moves in `unsure_bits` from cell (r, col) that the exact kernel finds
    valid, on A*'s old endpoints (the cell centres), and how many it was asked."""
    bits = 0
    calls = 0
    ax = (col + 0.5) * s
    ay = (r + 0.5) * s
    for k in range(moves.shape[0]):
        if (unsure_bits >> k) & 1:
            calls += 1
            bx, by = ax + moves[k, 0] * s, ay + moves[k, 1] * s
            if segment_valid_compiled(kblocked, s, c, tol, ax, ay, bx, by):
                bits |= 1 << k
    return bits, calls


@njit(cache=True, inline="always")
def _put(ok, mask, packed, r, col, bits):
    """Write one cell's move bits into the packed image or the (H, W, n) table."""
    if packed:
        mask[r, col] = bits
    else:
        for k in range(ok.shape[2]):
            ok[r, col, k] = (bits >> k) & 1


@njit(cache=True)
def _far_pass(bpad, sat, pad, far, low, full, packed, ok, mask, todo):
    """`_fill_moves`' first pass: every move of a cell with no blocked cell within `far`; the
    free cells with none within `low` listed in `todo` (row * W + col) for the move-by-move
    pass; returns how many. Row by row, each cell's box count at both radii is the difference
    of two running column counts of the row band (two rows of the summed-area table)."""
    h = bpad.shape[0] - 2 * pad
    w = bpad.shape[1] - 2 * pad
    band_far = np.empty(bpad.shape[1] + 1, dtype=sat.dtype)  # blocked cells per column prefix in the band
    band_low = np.empty(bpad.shape[1] + 1, dtype=sat.dtype)
    m = 0
    for r in range(h):
        pr = r + pad
        top, bottom = sat[pr - far], sat[pr + far + 1]
        top_low, bottom_low = sat[pr - low], sat[pr + low + 1]
        for j in range(band_far.shape[0]):
            band_far[j] = bottom[j] - top[j]
            band_low[j] = bottom_low[j] - top_low[j]
        row = bpad[pr]
        for col in range(w):
            pc = col + pad
            if band_far[pc + far + 1] - band_far[pc - far] == 0:  # D > far
                if packed:
                    mask[r, col] = full
                else:
                    ok[r, col, :] = True
            elif not row[pc] and band_low[pc + low + 1] - band_low[pc - low] == 0:  # D > low
                todo[m] = r * w + col
                m += 1
    return m


@njit(cache=True)
def _fill_moves(
    bpad, sat, pad, moves, check, core, ring, hit, hit_at, amb, amb_at, kblocked, s, c, tol, far,
    packed=False,
):
    """The (H, W, n) move table: the no-corner-cutting rules, then (when `check`) the offset
    classes of `classify_offsets` per move (`_cell_moves`).

    The Chebyshev distance D of a cell to the nearest blocked one is only compared with a few
    radii (D <= core, D == core + 1, D > far), so each comparison is a box count of the
    summed-area table `sat` of the padded image `bpad` (`summed_area`): one pass to build
    instead of a two-pass distance transform. A cell with a blocked cell within the smallest core
    has no valid move; a cell with none within `far` (when `check`: beyond every move's step,
    core + 1 and every hit or ambiguous offset, plus one) has no blocked cell anywhere a move's
    classes look, so all its moves are valid without reading them (`_far_pass` settles both
    kinds in one sweep). Only the cells in between (2 % of Nav2's warehouse map at c = 0.25 m)
    are read move by move.

    `packed`: the same answers as an (H, W) uint8 image instead, bit k for move k (n <= 8), one
    byte per cell instead of n; the (H, W, n) table is then empty."""
    h = bpad.shape[0] - 2 * pad
    w = bpad.shape[1] - 2 * pad
    n = moves.shape[0]
    ok = np.zeros((0, 0, n) if packed else (h, w, n), dtype=np.bool_)
    mask = np.zeros((h, w) if packed else (0, 0), dtype=np.uint8)
    full = (1 << n) - 1
    low = core.min() if n > 0 else 0
    if not check:  # every free cell, the no-corner-cutting rules alone
        for r in range(h):
            for col in range(w):
                if not bpad[r + pad, col + pad]:
                    bits, _ = _cell_moves(
                        bpad, sat, r + pad, col + pad, moves, check, core, low, ring, hit, hit_at, amb, amb_at
                    )
                    _put(ok, mask, packed, r, col, bits)
        return ok, mask, 0
    todo = np.empty(h * w, dtype=np.int64)  # the cells left (only the pages used are touched)
    m = _far_pass(bpad, sat, pad, far, low, full, packed, ok, mask, todo)
    unsure = np.empty(m, dtype=np.int64)  # cells with moves within the margin, and those moves
    certain = np.empty(m, dtype=np.int64)
    u = 0
    for t in range(m):
        r, col = todo[t] // w, todo[t] % w
        bits, unsure_bits = _cell_moves(
            bpad, sat, r + pad, col + pad, moves, check, core, low, ring, hit, hit_at, amb, amb_at
        )
        if unsure_bits:  # decided below: the kernel's call kept out of this loop is 30 % faster
            todo[u], certain[u], unsure[u] = todo[t], bits, unsure_bits
            u += 1
        else:
            _put(ok, mask, packed, r, col, bits)
    kernel_calls = 0
    for t in range(u):
        r, col = todo[t] // w, todo[t] % w
        bits, calls = _kernel_moves(kblocked, s, c, tol, r, col, moves, unsure[t])
        kernel_calls += calls
        _put(ok, mask, packed, r, col, certain[t] | bits)
    return ok, mask, kernel_calls


def _prepare(col: Collision, moves: np.ndarray, check: bool) -> tuple:
    """bpad, its summed-area table, pad, then what `_fill_moves` takes after `moves` and `check`."""
    kblocked, s, c, tol = col.arrays
    if check and not decidable(col):
        raise ValueError(f"cells of {s:g} m are too small for the decision margin")
    if check:
        delta = margin_m(col)
        classes = [classify_offsets((int(dc), int(dr)), s, c, tol, delta) for dc, dr in moves]
        pad = max(cls.core for cls in classes) + 4
    else:  # the corner-cutting rules alone: no distances needed
        classes = [OffsetClasses(-1, False, np.zeros((0, 2), np.int64), np.zeros((0, 2), np.int64))]
        pad = 1
    bpad = np.ones((col.grid.height + 2 * pad, col.grid.width + 2 * pad), dtype=bool)
    bpad[pad:-pad, pad:-pad] = col.grid.blocked
    sat = summed_area(bpad) if check else np.zeros((1, 1), dtype=np.int32)
    hit, hit_at = _pack([cls.hit for cls in classes])
    amb, amb_at = _pack([cls.ambiguous for cls in classes])
    core = np.array([cls.core for cls in classes], dtype=np.int64)
    ring = np.array([cls.ring_ambiguous for cls in classes], dtype=np.bool_)
    far = _far_radius(moves, core, hit, amb)
    return bpad, sat, pad, core, ring, hit, hit_at, amb, amb_at, kblocked, s, c, tol, far


def moves_table(col: Collision, moves: np.ndarray, check: bool) -> tuple[np.ndarray, int]:
    """(H, W, n) bool move table and the number of kernel calls it took.

    A move needs both cells free and, for a diagonal, both side cells free (no corner cutting);
    with `check` its segment must also be valid for the exact kernel `col` (its grid and clearance).
    """
    moves = np.ascontiguousarray(moves, dtype=np.int64)
    bpad, sat, pad, *rest = _prepare(col, moves, check)
    ok, _, calls = _fill_moves(bpad, sat, pad, moves, check, *rest, False)
    return ok, calls


def moves_mask(col: Collision, moves: np.ndarray) -> tuple[np.ndarray, int]:
    """`moves_table(col, moves, True)` packed into an (H, W) uint8 image, bit k for move k (at
    most 8 moves), and the number of kernel calls: the same answers, an eighth of the memory."""
    moves = np.ascontiguousarray(moves, dtype=np.int64)
    if len(moves) > 8:
        raise ValueError(f"a packed move table holds at most 8 moves, got {len(moves)}")
    bpad, sat, pad, *rest = _prepare(col, moves, True)
    _, mask, calls = _fill_moves(bpad, sat, pad, moves, True, *rest, True)
    return mask, calls


def _far_radius(moves: np.ndarray, core: np.ndarray, hit: np.ndarray, amb: np.ndarray) -> int:
    """A Chebyshev distance from A beyond which no blocked cell can decide any move from A:
    every offset `_fill_moves` reads (the move's end and side cells, the hit and ambiguous
    offsets) and every cell within core + 1 of A or of B lies within it."""
    step = int(np.abs(moves).max(initial=0))
    reach = int(core.max(initial=-1)) + 1 + step  # Chebyshev balls of radius core + 1 around A and B
    for q in (hit, amb):
        if len(q):
            reach = max(reach, int(np.abs(q).max()))
    return max(reach, step)


def centres_valid(col: Collision) -> np.ndarray:
    """(H, W) bool: the cell centre is a valid point for the exact kernel `col` (its grid and
    clearance); used for Theta*'s vertices and for `planner.geometry.freespace`."""
    s, c, tol = col.grid.cell_size_m, col.clearance_m, col.tol_m
    if not decidable(col):  # extreme cell sizes: ask the kernel about every centre
        rows, cols = np.indices(col.grid.blocked.shape)
        p = np.stack([(cols.ravel() + 0.5) * s, (rows.ravel() + 0.5) * s], axis=1)
        return col.points_valid(p).reshape(rows.shape)
    cls = classify_offsets((0, 0), s, c, tol, margin_m(col))
    pad = cls.core + 4
    bpad, dist = padded_distance(col.grid.blocked, pad)
    h, w = col.grid.blocked.shape
    d = dist[pad : pad + h, pad : pad + w]
    invalid = d <= cls.core
    for du, dv in cls.hit:
        invalid |= bpad[pad + dv : pad + dv + h, pad + du : pad + du + w]
    amb = (d == cls.core + 1) if cls.ring_ambiguous else np.zeros_like(invalid)
    for du, dv in cls.ambiguous:
        amb |= bpad[pad + dv : pad + dv + h, pad + du : pad + du + w]
    amb &= ~invalid
    ok = ~invalid & ~amb
    rows, cols = np.nonzero(amb)
    if len(rows):
        p = np.stack([(cols + 0.5) * s, (rows + 0.5) * s], axis=1)
        ok[rows, cols] = col.points_valid(p)
    return ok
