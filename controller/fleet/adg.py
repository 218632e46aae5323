"""The Action Dependency Graph of a MAPF plan (Hönig et al., RA-L 2019, Sec. IV).

Per robot, the plan's cells with the waits dropped, `cells[0..M]`, and the robot's actions
(DESIGN.md's execution semantics for one robot, per straight run):

    pause(start)  drive(run 1)  pause  rotate  drive(run 2)  pause ...  drive(run K)  pause(goal)

A run is a maximal straight sequence of cells and one ruckig drive: the robot does not stop at
every cell. The robot starts facing its first run. The plan's waits are not executed: the
plan is a promise of order, not of time (DESIGN.md, "The fleet").

Events. The robot's body, a disc of radius `rho` (the profile's clearance: footprint plus
safety margin), *enters* its m-th cell when the disc first overlaps it, and *leaves* it when
the disc no longer does. With rho < cell / 2 each robot's events come in the order

    enter(1) leave(0) enter(2) leave(1) ... enter(M) leave(M-1)

Dependencies. For every cell, the plan's visits in step order give: robot r may enter the cell
(its disc may overlap it) only after the robot that visited it before r has left it. A robot's
disc then only ever overlaps cells it holds, and the cells are disjoint squares: two discs can
never overlap, whatever the delays. An edge leave(q, i) -> enter(r, j) is redundant when another
edge leave(q, i') -> enter(r, j') has i' >= i and j' <= j (r waited for a later event of q at
an earlier step of its own): dropped, as in the paper's transitive reduction per robot pair.

Cycles. A plan may move agents round a cycle in one step (allowed in the MovingAI model, which
forbids only swaps); every robot of it would wait for the next to leave first. `find_cycle`
names such a cycle; execution refuses a plan that has one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from controller.fleet.cycles import unordered_events

DIRS = {(1, 0): 0.0, (0, 1): math.pi / 2, (-1, 0): math.pi, (0, -1): -math.pi / 2}


_HEADING = np.full(9, np.nan)  # by (dx + 1) * 3 + (dy + 1)
for (_dx, _dy), _h in DIRS.items():
    _HEADING[(_dx + 1) * 3 + _dy + 1] = _h


class PlanNotExecutable(ValueError):
    """The plan cannot be executed by dependencies: a cycle of robots each waiting for the next."""


@dataclass(frozen=True)
class Run:
    """A straight drive from `cells[a]` to `cells[b]` (indices into the robot's cells)."""

    a: int
    b: int
    heading_rad: float  # direction of travel
    turn_rad: float  # signed in-place turn before it (0 for the first run)


@dataclass(frozen=True, eq=False)
class RobotActions:
    """One robot's cells (waits dropped), the plan step it first reaches each, and its runs
    (`run_table`: the arrays a, b, heading, turn of its runs; `runs`: the same as `Run`s)."""

    cells: np.ndarray  # (M + 1, 2) int64, 1-indexed (i, j)
    steps: np.ndarray  # (M + 1,) the plan step it enters each cell
    run_table: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]

    @cached_property
    def runs(self) -> tuple[Run, ...]:
        return tuple(Run(*row) for row in zip(*(c.tolist() for c in self.run_table), strict=True))

    @property
    def moves(self) -> int:
        return len(self.cells) - 1

    @property
    def start_heading_rad(self) -> float:
        return self.runs[0].heading_rad if self.runs else 0.0


@dataclass(frozen=True, eq=False)
class ActionGraph:
    """The ADG: per robot its actions, and per robot and cell index the events it waits for.

    `dep_edges` = (r, q, i, j) arrays: robot r may enter its cell j only after robot q has left
    its cell i (reduced), sorted by (r, q, j). `deps[r][m]` lists the (q, i) of r's cell m;
    `dependents[q][i]` is the inverse, (r, j) in that order: who may go on once q leaves cell i.
    Both are built from the arrays on first use (the prediction reads the arrays only)."""

    robots: tuple[RobotActions, ...]
    dep_edges: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    cell_size_m: float
    edges_before_reduction: int

    @property
    def agents(self) -> int:
        return len(self.robots)

    @property
    def edges(self) -> int:
        return len(self.dep_edges[0])

    @cached_property
    def deps(self) -> tuple[tuple[tuple[tuple[int, int], ...], ...], ...]:
        out: list[list[list[tuple[int, int]]]] = [[[] for _ in range(ra.moves + 1)] for ra in self.robots]
        for rr, qq, ii, jj in zip(*(a.tolist() for a in self.dep_edges), strict=True):
            out[rr][jj].append((qq, ii))
        return tuple(tuple(tuple(d) for d in per) for per in out)

    @cached_property
    def dependents(self) -> tuple[dict[int, tuple[tuple[int, int], ...]], ...]:
        out: list[dict[int, list[tuple[int, int]]]] = [dict() for _ in range(self.agents)]
        for rr, qq, ii, jj in zip(*(a.tolist() for a in self.dep_edges), strict=True):
            out[qq].setdefault(ii, []).append((rr, jj))
        return tuple({k: tuple(v) for k, v in d.items()} for d in out)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def robot_actions(path: np.ndarray) -> RobotActions:
    """The cells (waits dropped), entry steps and straight runs of one agent's plan path."""
    path = np.asarray(path, dtype=np.int64)
    keep = np.ones(len(path), dtype=bool)
    keep[1:] = (path[1:] != path[:-1]).any(axis=1)
    cells = path[keep]
    steps = np.flatnonzero(keep)
    moves = cells[1:] - cells[:-1]
    bad = np.flatnonzero(np.abs(moves).sum(axis=1) != 1)
    if len(bad):
        m = int(bad[0])
        raise ValueError(
            f"path jumps from {tuple(cells[m].tolist())} to {tuple(cells[m + 1].tolist())} "
            "(not a 4-neighbour)"
        )
    # a run starts where the move changes; its heading is its move's direction
    turns = np.concatenate([[True], (moves[1:] != moves[:-1]).any(axis=1)]) if len(moves) else []
    bounds = [int(v) for v in np.flatnonzero(turns)] + [len(moves)]
    runs: list[Run] = []
    heading = None
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        h = DIRS[(int(moves[a, 0]), int(moves[a, 1]))]
        turn = 0.0 if heading is None else _wrap(h - heading)
        if heading is not None and abs(abs(turn) - math.pi) < 1e-9:
            turn = math.pi  # a reversal: turn left by half a revolution
        runs.append(Run(a, b, h, turn))
        heading = h
    return RobotActions(cells, steps, (
        np.array([run.a for run in runs], dtype=np.int64), np.array([run.b for run in runs], dtype=np.int64),
        np.array([run.heading_rad for run in runs]), np.array([run.turn_rad for run in runs]),
    ))


def fleet_robot_actions(paths: np.ndarray) -> tuple[RobotActions, ...]:
    """`robot_actions` of every agent of `paths` (N, T + 1, 2) at once (the same values)."""
    paths = np.asarray(paths, dtype=np.int64)
    n = len(paths)
    if n == 0:
        return ()
    keep = np.ones(paths.shape[:2], dtype=bool)
    keep[:, 1:] = (paths[:, 1:] != paths[:, :-1]).any(axis=2)
    owner, steps = np.nonzero(keep)  # row-major: robot by robot, steps in order
    cells = paths[owner, steps]
    sizes = keep.sum(axis=1)
    off = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(sizes, out=off[1:])
    moves = cells[1:] - cells[:-1]  # moves[g] from global cell g to g + 1 (across robots: unused)
    is_move = np.ones(len(moves), dtype=bool)
    is_move[off[1:-1] - 1] = False  # the last cell of a robot to the first of the next
    bad = np.flatnonzero(is_move & (np.abs(moves).sum(axis=1) != 1))
    if len(bad):
        g = int(bad[0])
        raise ValueError(
            f"path jumps from {tuple(cells[g].tolist())} to {tuple(cells[g + 1].tolist())} "
            "(not a 4-neighbour)"
        )
    starts = is_move.copy()
    starts[1:] &= ~(is_move[:-1] & (moves[1:] == moves[:-1]).all(axis=1))  # a run starts here
    run_g = np.flatnonzero(starts)
    run_robot = np.searchsorted(off, run_g, side="right") - 1
    run_a = run_g - off[run_robot]
    run_end = np.empty(len(run_g), dtype=np.int64)  # where the next run starts, or the last cell
    run_end[:-1] = run_g[1:]
    if len(run_g):
        run_end[-1] = off[-1] - 1
    last = np.r_[run_robot[1:] != run_robot[:-1], True] if len(run_g) else run_g.astype(bool)
    run_end[last] = off[run_robot[last] + 1] - 1
    run_b = run_end - off[run_robot]
    code = (moves[run_g, 0] + 1) * 3 + (moves[run_g, 1] + 1)
    heading = _HEADING[code]
    first = np.r_[True, run_robot[1:] != run_robot[:-1]] if len(run_g) else run_g.astype(bool)
    prev = np.r_[0.0, heading[:-1]] if len(run_g) else heading
    turn = (heading - prev + math.pi) % (2 * math.pi) - math.pi  # _wrap, elementwise
    turn[np.abs(np.abs(turn) - math.pi) < 1e-9] = math.pi  # a reversal: left by half a revolution
    turn[first] = 0.0
    roff = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(run_robot, minlength=n), out=roff[1:])
    return tuple(
        RobotActions(cells[off[r]:off[r + 1]], steps[off[r]:off[r + 1]],
                     (run_a[roff[r]:roff[r + 1]], run_b[roff[r]:roff[r + 1]],
                      heading[roff[r]:roff[r + 1]], turn[roff[r]:roff[r + 1]]))
        for r in range(n)
    )


def _order(*keys: np.ndarray) -> np.ndarray:
    """The order of `np.lexsort(keys[::-1])` (the first key primary), as one argsort of the keys
    packed into one int64 when they fit (about 5x faster), else lexsort. Rows equal in every key
    are equal rows, so any sort gives lexsort's sorted values."""
    if not len(keys[0]):
        return np.zeros(0, dtype=np.int64)
    lows = [int(k.min()) for k in keys]
    spans = [int(k.max()) - lo + 1 for k, lo in zip(keys, lows, strict=True)]
    if math.prod(spans) >= 1 << 62:
        return np.lexsort(keys[::-1])
    packed = keys[0] - lows[0]
    for k, lo, sp in zip(keys[1:], lows[1:], spans[1:], strict=True):
        packed = packed * sp + (k - lo)
    return np.argsort(packed)


def build_adg(paths: np.ndarray, cell_size_m: float = 1.0) -> ActionGraph:
    """The ADG of a MAPF plan's `paths` (N, T + 1, 2): actions, dependencies, reduced."""
    paths = np.asarray(paths, dtype=np.int64)
    robots = fleet_robot_actions(paths)
    n = len(robots)
    # Visits of every cell in plan order (cell, entry step, robot, index of the cell on its path);
    # each visitor waits for the previous visitor to leave (its own earlier visits aside).
    sizes = [len(ra.cells) for ra in robots]
    cells = np.concatenate([ra.cells for ra in robots]) if n else np.zeros((0, 2), dtype=np.int64)
    step = np.concatenate([ra.steps for ra in robots]) if n else np.zeros(0, dtype=np.int64)
    robot = np.repeat(np.arange(n, dtype=np.int64), sizes)
    index = np.concatenate([np.arange(k, dtype=np.int64) for k in sizes]) if n else step
    span = int(cells[:, 1].max()) + 2 if len(cells) else 1
    cell = cells[:, 0] * span + cells[:, 1]
    o = _order(cell, step, robot, index)
    cell, robot, index = cell[o], robot[o], index[o]
    pair = (cell[1:] == cell[:-1]) & (robot[1:] != robot[:-1])
    q, i = robot[:-1][pair], index[:-1][pair]
    r, j = robot[1:][pair], index[1:][pair]
    before = int(pair.sum())
    # Transitive reduction per robot pair (r waits for q): by r's cell, q's latest event first,
    # an edge is implied by one into an earlier cell of r from a later event of q (Hönig et al.).
    o = _order(r, q, j, -i)
    r, q, i, j = r[o], q[o], i[o], j[o]
    big = int(i.max()) + 2 if len(i) else 1
    key = (r * n + q) * big + i  # groups (r, q) in increasing order, i within
    prev = np.concatenate([[-1], np.maximum.accumulate(key)[:-1]])
    keep = key > prev  # i above the running maximum of its group (the first of a group always)
    r, q, i, j = r[keep], q[keep], i[keep], j[keep]
    return ActionGraph(robots, (r, q, i, j), float(cell_size_m), before)


def find_cycle(adg: ActionGraph) -> list[tuple[int, int]] | None:
    """A cycle of waits, as (robot, cell index) entries, or None when the graph is acyclic.

    Kahn's algorithm over the events enter(r, m) (m >= 1) and leave(r, m) (m < M), with each
    robot's own order and the dependencies as edges (`cycles.unordered_events`)."""
    # Event ids: per robot 2 M events in order e1 l0 e2 l1 ... eM l(M-1): enter(m) = 2(m-1),
    # leave(m) = 2m + 1 (both offset by the robot's base).
    base = np.zeros(adg.agents + 1, dtype=np.int64)
    np.cumsum([2 * ra.moves for ra in adg.robots], out=base[1:])
    total = int(base[-1])
    r, q, i, j = adg.dep_edges
    src = base[q] + 2 * i + 1
    dst = base[r] + 2 * (j - 1)
    o = np.argsort(src, kind="stable")
    ptr = np.zeros(total + 1, dtype=np.int64)
    np.cumsum(np.bincount(src, minlength=total)[:total], out=ptr[1:])
    stuck = np.flatnonzero(unordered_events(base, ptr, dst[o]))
    if not len(stuck):
        return None
    owners = np.searchsorted(base, stuck, side="right") - 1
    result = []
    for e, r in zip(stuck.tolist(), owners.tolist(), strict=False):
        k = e - base[r]
        if k % 2 == 0:
            result.append((int(r), int(k // 2 + 1)))
    return result[:16]
