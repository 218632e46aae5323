"""Kahn's algorithm over an ADG's events, as a numba kernel (`adg.find_cycle` calls it).

Events per robot r, 2 M_r of them in the order the robot produces them,
e1 l0 e2 l1 ... eM l(M-1): enter(m) = base[r] + 2 (m - 1), leave(m) = base[r] + 2 m + 1.
Edges: each event to the robot's next one (implicit here), and leave(q, i) -> enter(r, j) for
every dependency (CSR `ptr`/`dst` over the leave events). The events Kahn cannot order are the
ones on or after a cycle; which they are does not depend on the order Kahn visits them.
"""

from __future__ import annotations

import numpy as np

from planner.geometry.jit import njit


@njit(cache=True)
def unordered_events(base, ptr, dst):
    """A mask of the events Kahn's algorithm leaves with a nonzero in-degree (none: acyclic)."""
    total = base[-1]
    n = len(base) - 1
    first = np.zeros(total, dtype=np.bool_)  # an event with no predecessor on its robot
    for r in range(n):
        if base[r + 1] > base[r]:
            first[base[r]] = True
    indeg = np.zeros(total, dtype=np.int64)
    for e in range(total):
        if not first[e]:
            indeg[e] = 1
    for k in range(len(dst)):
        indeg[dst[k]] += 1
    stack = np.empty(total, dtype=np.int64)
    top = 0
    for e in range(total):
        if indeg[e] == 0:
            stack[top] = e
            top += 1
    while top > 0:
        top -= 1
        e = stack[top]
        if e + 1 < total and not first[e + 1]:  # the robot's next event
            indeg[e + 1] -= 1
            if indeg[e + 1] == 0:
                stack[top] = e + 1
                top += 1
        for k in range(ptr[e], ptr[e + 1]):
            f = dst[k]
            indeg[f] -= 1
            if indeg[f] == 0:
                stack[top] = f
                top += 1
    return indeg > 0
