"""Full-resolution polish of an any-angle path found on a coarsened grid (Theta* on large maps).

Theta* on Nav2's warehouse map (1.7 million cells of 0.03 m) grew with the cell count: 0.8-0.9 s
per far-apart pair. On such a map `planner.search.thetastar` searches the conservatively
coarsened grid of `planner.search.coarse` instead (k x k fine cells per coarse cell, every
coarse-valid segment valid on the fine grid), which puts the vertices on coarse cell centres
and keeps them up to about k fine cells further from the corners than the fine search would.
This module takes them back, on the fine grid and with the fine exact kernel:

1. drop every interior vertex whose two neighbours see each other (string pulling);
2. move each interior vertex to the fine cell centre within `radius` cells of it that makes its
   two segments shortest while both stay valid;

and repeats both until nothing changes (at most `passes` times). Every step keeps every
segment valid for the exact kernel (`segment_valid_sat`, the same answer), so the path stays
valid; each step only shortens it. The start and goal stay where they are.
"""

from __future__ import annotations

import math

import numpy as np

from planner.geometry.collision import segment_valid_sat
from planner.geometry.jit import njit


@njit(cache=True, inline="always")
def _dist(ax, ay, bx, by):
    return math.sqrt((ax - bx) ** 2 + (ay - by) ** 2)


@njit(cache=True, inline="always")
def _next_kept(keep, i):
    """The first kept vertex after vertex i (the goal, the last one, is always kept)."""
    nxt = i + 1
    while not keep[nxt]:
        nxt += 1
    return nxt


@njit(cache=True)
def _pull(pts, keep, blocked, sat, s, c, tol):
    """Drop interior vertices whose neighbours (among the kept ones) see each other; True when
    one was dropped."""
    changed = False
    prev, i = 0, _next_kept(keep, 0)
    while i < pts.shape[0] - 1:
        nxt = _next_kept(keep, i)
        if segment_valid_sat(blocked, sat, s, c, tol, pts[prev, 0], pts[prev, 1], pts[nxt, 0], pts[nxt, 1]):
            keep[i] = False
            changed = True
        else:
            prev = i
        i = nxt
    return changed


@njit(cache=True)
def _shift(pts, keep, blocked, sat, s, c, tol, radius):
    """Move each kept interior vertex to its best valid fine cell centre within `radius` cells;
    True when one moved."""
    changed = False
    h, w = blocked.shape
    side = 2 * radius + 1
    cand = np.empty((side * side, 3))
    prev, i = 0, _next_kept(keep, 0)
    while i < pts.shape[0] - 1:
        nxt = _next_kept(keep, i)
        ax, ay, bx, by = pts[prev, 0], pts[prev, 1], pts[nxt, 0], pts[nxt, 1]
        now = _dist(ax, ay, pts[i, 0], pts[i, 1]) + _dist(pts[i, 0], pts[i, 1], bx, by)
        ci, cj = int(pts[i, 0] / s), int(pts[i, 1] / s)
        m = 0
        for dj in range(-radius, radius + 1):
            for di in range(-radius, radius + 1):
                q, r = ci + di, cj + dj
                if q < 0 or r < 0 or q >= w or r >= h or blocked[r, q]:
                    continue
                x, y = (q + 0.5) * s, (r + 0.5) * s
                length = _dist(ax, ay, x, y) + _dist(x, y, bx, by)
                if length < now * (1.0 - 1e-12):
                    cand[m, 0], cand[m, 1], cand[m, 2] = length, x, y
                    m += 1
        if m > 0:
            order = np.argsort(cand[:m, 0])
            for t in order:
                x, y = cand[t, 1], cand[t, 2]
                if segment_valid_sat(blocked, sat, s, c, tol, ax, ay, x, y) and segment_valid_sat(
                    blocked, sat, s, c, tol, x, y, bx, by
                ):
                    pts[i, 0], pts[i, 1] = x, y
                    changed = True
                    break
        prev, i = i, nxt
    return changed


def polish(pts: np.ndarray, arrays: tuple, sat: np.ndarray, radius: int, passes: int = 4) -> np.ndarray:
    """The polished copy of the valid polyline `pts` (module docstring); `arrays` is the exact
    kernel's (blocked, s, c, tol) and `sat` the summed-area table of its blocked cells."""
    blocked, s, c, tol = arrays
    out = np.array(pts, dtype=np.float64)
    if len(out) < 3:  # no interior vertex
        return out
    keep = np.ones(len(out), dtype=np.bool_)
    for _ in range(passes):
        pulled = _pull(out, keep, blocked, sat, s, c, tol)
        shifted = _shift(out, keep, blocked, sat, s, c, tol, radius)
        if not (pulled or shifted):
            break
    _pull(out, keep, blocked, sat, s, c, tol)
    return out[keep]
