"""Shared helpers for the worlds tests: test-data paths and the A* move graph."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

DATA = Path(__file__).resolve().parent.parent / "data"


def move_graph_distances(blocked: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    """Shortest distances (cells) from 1-indexed `start` over DESIGN.md's A* move graph.

    8-connected, steps of 1 and sqrt(2), a diagonal step only when both orthogonal neighbours
    are free (no corner cutting). Returns an (H, W) array, inf where unreachable.
    """
    h, w = blocked.shape
    free = ~blocked
    idx = np.arange(h * w).reshape(h, w)
    rows, cols, costs = [], [], []
    for dr, dc in [(0, 1), (1, 0), (0, -1), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1)]:
        r0, r1 = max(0, -dr), h - max(0, dr)
        c0, c1 = max(0, -dc), w - max(0, dc)
        ok = free[r0:r1, c0:c1] & free[r0 + dr : r1 + dr, c0 + dc : c1 + dc]
        if dr and dc:
            ok &= free[r0 + dr : r1 + dr, c0:c1] & free[r0:r1, c0 + dc : c1 + dc]
        rows.append(idx[r0:r1, c0:c1][ok])
        cols.append(idx[r0 + dr : r1 + dr, c0 + dc : c1 + dc][ok])
        costs.append(np.full(int(ok.sum()), math.sqrt(2) if dr and dc else 1.0))
    graph = coo_matrix(
        (np.concatenate(costs), (np.concatenate(rows), np.concatenate(cols))), shape=(h * w, h * w)
    ).tocsr()
    i, j = start
    dist = dijkstra(graph, indices=(j - 1) * w + (i - 1))
    return dist.reshape(h, w)


@pytest.fixture
def data_dir() -> Path:
    return DATA


@pytest.fixture
def distances():
    return move_graph_distances
