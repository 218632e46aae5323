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

from controller.fleet import visits
from controller.fleet.cycles import unordered_events

DIRS = {(1, 0): 0.0, (0, 1): math.pi / 2, (-1, 0): math.pi, (0, -1): -math.pi / 2}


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
class RobotTables:
    """Every robot's cells, entry steps and runs as flat arrays (`visits.robot_tables`): robot
    r's cells are `cells[cell_off[r]:cell_off[r + 1]]`, its runs `run_off[r] ..` (a and b index
    its own cells)."""

    cell_off: np.ndarray
    cells: np.ndarray
    steps: np.ndarray
    run_off: np.ndarray
    run_a: np.ndarray
    run_b: np.ndarray
    heading: np.ndarray
    turn: np.ndarray

    def robot(self, r: int) -> RobotActions:
        c0, c1, k0, k1 = self.cell_off[r], self.cell_off[r + 1], self.run_off[r], self.run_off[r + 1]
        return RobotActions(self.cells[c0:c1], self.steps[c0:c1], (
            self.run_a[k0:k1], self.run_b[k0:k1], self.heading[k0:k1], self.turn[k0:k1]))


@dataclass(frozen=True, eq=False)
class ActionGraph:
    """The ADG: per robot its actions, and per robot and cell index the events it waits for.

    `dep_edges` = (r, q, i, j) arrays: robot r may enter its cell j only after robot q has left
    its cell i (reduced), sorted by (r, q, j). `deps[r][m]` lists the (q, i) of r's cell m;
    `dependents[q][i]` is the inverse, (r, j) in that order: who may go on once q leaves cell i.
    Both, and the robots' `RobotActions`, are built from the arrays on first use (the
    prediction reads the arrays only)."""

    tables: RobotTables
    dep_edges: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    cell_size_m: float
    edges_before_reduction: int

    @cached_property
    def robots(self) -> tuple[RobotActions, ...]:
        return tuple(self.tables.robot(r) for r in range(self.agents))

    @property
    def agents(self) -> int:
        return len(self.tables.cell_off) - 1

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


def robot_tables(paths: np.ndarray) -> RobotTables:
    """The `RobotTables` of `paths` (N, T + 1, 2); ValueError naming the first move that is not
    a 4-neighbour step."""
    paths = np.ascontiguousarray(paths, dtype=np.int64)
    if paths.ndim != 3 and paths.size == 0:
        paths = paths.reshape(0, 1, 2)  # no robots
    if paths.ndim != 3 or paths.shape[2] != 2:
        raise ValueError(f"paths must have the shape (N, T + 1, 2), got {paths.shape}")
    if paths.shape[1] == 0 and paths.shape[0]:
        raise ValueError(f"paths must hold each robot's start (T + 1 >= 1), got the shape {paths.shape}")
    *tables, bad = visits.robot_tables(paths)
    if bad >= 0:
        cells = tables[1]
        raise ValueError(
            f"path jumps from {tuple(cells[bad].tolist())} to {tuple(cells[bad + 1].tolist())} "
            "(not a 4-neighbour)"
        )
    return RobotTables(*tables)


def fleet_robot_actions(paths: np.ndarray) -> tuple[RobotActions, ...]:
    """`robot_actions` of every agent of `paths` (N, T + 1, 2) at once (the same values)."""
    tables = robot_tables(paths)
    return tuple(tables.robot(r) for r in range(len(tables.cell_off) - 1))


def _dense(cells: np.ndarray) -> np.ndarray:
    """The grouping of `cells` as small numbers (the row of each distinct cell, column 0), for
    cells too far apart for `visits.dependencies`' counting sort."""
    ids = np.unique(cells, axis=0, return_inverse=True)[1].reshape(-1).astype(np.int64)
    return np.stack([ids, np.zeros_like(ids)], axis=1)


def build_adg(paths: np.ndarray, cell_size_m: float = 1.0) -> ActionGraph:
    """The ADG of a MAPF plan's `paths` (N, T + 1, 2): actions, dependencies, reduced
    (`visits.dependencies`: each visitor of a cell waits for the visitor before it)."""
    tables = robot_tables(paths)
    r, q, i, j, before = visits.dependencies(tables.cell_off, tables.cells, tables.steps)
    if before < 0:  # cells far apart: renumbered
        r, q, i, j, before = visits.dependencies(tables.cell_off, _dense(tables.cells), tables.steps)
    return ActionGraph(tables, (r, q, i, j), float(cell_size_m), int(before))


def find_cycle(adg: ActionGraph) -> list[tuple[int, int]] | None:
    """A cycle of waits, as (robot, cell index) entries, or None when the graph is acyclic.

    Kahn's algorithm over the events enter(r, m) (m >= 1) and leave(r, m) (m < M), with each
    robot's own order and the dependencies as edges (`cycles.unordered_events`)."""
    # Event ids: per robot 2 M events in order e1 l0 e2 l1 ... eM l(M-1): enter(m) = 2(m-1),
    # leave(m) = 2m + 1 (both offset by the robot's base).
    base = np.zeros(adg.agents + 1, dtype=np.int64)
    base[1:] = 2 * np.cumsum(np.diff(adg.tables.cell_off) - 1)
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
