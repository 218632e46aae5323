"""Sampling-based baselines from OMPL: RRT, RRT-Connect (the paper's Bi-RRT) and PRM.

The robot is a point in the real vector space [c, W s - c] x [c, H s - c]. OMPL asks our exact
kernel (`problem.collision`) for both validity tests, never its own sampled resolution:

- state validity: `Collision.segment_valid(p, p)` (the point is outside every grown cell);
- motion validity: a Python `ompl.base.MotionValidator` whose `checkMotion` is the exact
  segment test.

Scale (documented, per call): the maps run from the paper's 20 x 20 to ROS maps of millions of
cells, so nothing is a fixed number of cells. The RRT extension step (OMPL's `range`) is
`range_fraction` of the map's diagonal, 0.07 (1.98 cells on a 20 x 20 map, the 2 cells used
before; 40 cells on 400 x 400), but at most `free_run_fraction` (0.5) of the grid's mean free
run (`mean_free_run_m`: the mean length of the free stretches of its rows and columns, how far
a straight step gets before it meets an obstacle), and that cap never below `min_range_cells`
(2, the paper's step). OMPL's RRT tries one step toward each sample and drops it whole when the
motion is invalid, so on a floor cluttered with one-cell pallets a 40-cell step almost always
fails: on dense 400 x 400 warehouses (35 % blocked) RRT found 1 path in 5 seeds and RRT-Connect
1 in 5 within 10 s. Half the free run, 2.7-4.1 cells there, solved all 10 seeds of both floors
(`scripts/bench_planner.py --only sampling_large`) in at most 3.9 s of CPU; the whole free run
(5.4-8.2 cells) still left one dense map unsolved after 7-14 s of CPU. On the six paper maps
the cap (2-3.1 cells) is above 1.98 cells, so their step, and every path of Table 6, is
unchanged. OMPL's own validity resolution (`setStateValidityCheckingResolution`) is unused:
every motion is the exact test.

The budgets grow with the free area F (free cells):
RRT and RRT-Connect stop at the first exact solution, or after max(`max_iterations`,
`iterations_per_free_cell` x F) planner iterations, or after `time_limit_s` of wall time from
the call's start (the OMPL set-up included), whichever comes first; running out raises
`PlannerTimedOut`. A run that finishes inside the iteration budget is reproducible: OMPL's RNG
is seeded (`ompl.util.RNG.setSeed`) from the numpy generator before the planner is built, and
OMPL's console output is silenced. A start equal to the goal is the two-node path [start,
goal], as every planner answers.

PRM: OMPL's `PRM.solve` grows the roadmap in one thread while another thread polls it for a
solution every millisecond, so the roadmap it answers from (and hence the path) depends on
thread timing and cannot be reproduced from a seed. We therefore use OMPL for the roadmap only
(`PRM.growRoadmapPtc`, single-threaded, stopped at a milestone count, connected by OMPL's
k-nearest strategy through our motion validator) and answer the query ourselves: start and
goal join their `query_neighbours` nearest visible milestones, then Dijkstra on the roadmap
(scipy). The roadmap grows to max(`milestones`, `milestones_per_free_cell` x F) milestones,
then doubles until the query succeeds, up to max(`max_milestones`, `max_milestones_per_free_cell`
x F) or the wall-time cap.

Paths are raw by default, as in the paper (its node counts show no smoothing); `simplify=True`
applies OMPL's `PathSimplifier.simplifyMax` (shortcutting through our motion validator).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from planner.errors import InvalidProblem, PlannerTimedOut, PlanningError
from planner.geometry.collision import Collision, segment_valid_compiled
from planner.problem import Path, Problem


def _ompl():
    """Import OMPL lazily (it is heavy) and silence its console output."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)
    return ob, og, ou


@dataclass(frozen=True)
class SamplingParams:
    """Budget and tuning of the OMPL planners (see the module docstring); F = free cells."""

    time_limit_s: float = 10.0  # wall-time cap per plan call [s]
    range_fraction: float = 0.07  # RRT / RRT-Connect extension step, share of the map diagonal
    range_cells: float | None = None  # the step in cells instead, when given
    free_run_fraction: float | None = 0.5  # the step at most this share of the mean free run ...
    min_range_cells: float = 2.0  # ... but that cap never below this many cells (None: no cap)
    max_iterations: int = 50_000  # RRT / RRT-Connect iterations, at least ...
    iterations_per_free_cell: float = 50.0  # ... and this many per free cell
    goal_bias: float = 0.05  # RRT only (OMPL's default)
    milestones: int = 150  # PRM first roadmap size, at least ...
    milestones_per_free_cell: float = 0.01  # ... and this many per free cell; then it doubles
    max_milestones: int = 1500  # PRM budget, at least ...
    max_milestones_per_free_cell: float = 1.0  # ... and this many per free cell
    query_neighbours: int = 10  # PRM: start/goal link to this many nearest visible milestones
    simplify: bool = False  # apply OMPL's PathSimplifier to the raw path

    def __post_init__(self) -> None:
        for name in ("time_limit_s", "range_fraction"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InvalidProblem(f"{name} must be a positive number, got {v!r}")
        for name in ("range_cells", "free_run_fraction"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and v > 0):
                raise InvalidProblem(f"{name} must be a positive number, got {v!r}")
        if not (math.isfinite(self.min_range_cells) and self.min_range_cells >= 0):
            raise InvalidProblem(f"min_range_cells must be a number >= 0, got {self.min_range_cells!r}")
        for name in ("max_iterations", "milestones", "max_milestones", "query_neighbours"):
            if getattr(self, name) < 1:
                raise InvalidProblem(f"{name} must be >= 1, got {getattr(self, name)!r}")
        for name in ("iterations_per_free_cell", "milestones_per_free_cell", "max_milestones_per_free_cell"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise InvalidProblem(f"{name} must be a number >= 0, got {v!r}")
        if not 0 <= self.goal_bias <= 1:
            raise InvalidProblem(f"goal_bias must be in [0, 1], got {self.goal_bias!r}")


@dataclass(frozen=True)
class Budget:
    """The parameters resolved for one problem: step [m] and the scaled budgets."""

    range_m: float
    iterations: int
    milestones: int
    max_milestones: int

    @classmethod
    def of(cls, params: SamplingParams, problem: Problem) -> Budget:
        grid = problem.grid
        free = int(grid.width * grid.height - grid.blocked_cells)
        if params.range_cells is not None:
            range_m = params.range_cells * grid.cell_size_m
        else:
            range_m = params.range_fraction * math.hypot(*grid.size_m)
            if params.free_run_fraction is not None:
                floor_m = params.min_range_cells * grid.cell_size_m
                cap = max(params.free_run_fraction * mean_free_run_m(grid), floor_m)
                range_m = min(range_m, cap)
        return cls(
            range_m=range_m,
            iterations=max(params.max_iterations, round(params.iterations_per_free_cell * free)),
            milestones=max(params.milestones, round(params.milestones_per_free_cell * free)),
            max_milestones=max(params.max_milestones, round(params.max_milestones_per_free_cell * free)),
        )


def mean_free_run_m(grid) -> float:
    """Mean length [m] of the maximal runs of free cells along the rows and the columns: how far
    a straight step typically gets before it meets an obstacle (inf on an empty grid)."""
    lengths = []
    for b in (grid.blocked, grid.blocked.T):
        edges = np.diff(np.pad(~b, ((0, 0), (1, 1))).astype(np.int8), axis=1)
        lengths.append(np.flatnonzero(edges.ravel() == -1) - np.flatnonzero(edges.ravel() == 1))
    runs = np.concatenate(lengths)
    return float(runs.mean()) * grid.cell_size_m if len(runs) else math.inf


def _seed_from(rng: np.random.Generator) -> int:
    return int(rng.integers(1, 2**31 - 1))


class _Space:
    """An OMPL space information bound to one problem, with the exact kernel as validators."""

    def __init__(self, problem: Problem, seed: int) -> None:
        ob, og, ou = _ompl()
        ou.RNG.setSeed(seed)  # before any OMPL object that owns an RNG is built
        self.ob, self.og = ob, og
        w, h = problem.grid.size_m
        c = problem.clearance_m
        space = ob.RealVectorStateSpace(2)
        bounds = ob.RealVectorBounds(2)
        bounds.setLow(0, c)
        bounds.setHigh(0, w - c)
        bounds.setLow(1, c)
        bounds.setHigh(1, h - c)
        space.setBounds(bounds)
        self.space = space
        self.si = ob.SpaceInformation(space)
        # The compiled kernel called directly: these callbacks run once per sample and edge.
        kernel = segment_valid_compiled
        blocked, s, clear, tol = problem.collision.arrays
        self.si.setStateValidityChecker(lambda st: kernel(blocked, s, clear, tol, st[0], st[1], st[0], st[1]))

        class ExactMotion(ob.MotionValidator):
            def checkMotion(self, a, b) -> bool:  # noqa: N802  (OMPL's name)
                return kernel(blocked, s, clear, tol, a[0], a[1], b[0], b[1])

        self.motion = ExactMotion(self.si)
        self.si.setMotionValidator(self.motion)
        self.si.setup()
        self.pdef = ob.ProblemDefinition(self.si)
        self.start = self.state(problem.start)
        self.goal = self.state(problem.goal)
        self.pdef.setStartAndGoalStates(self.start, self.goal)

    def state(self, p):
        s = self.space.allocState()
        s[0], s[1] = float(p[0]), float(p[1])
        return s

    def waypoints(self, path) -> np.ndarray:
        return np.array([(path.getState(i)[0], path.getState(i)[1]) for i in range(path.getStateCount())])

    def simplify(self, path) -> None:
        self.og.PathSimplifier(self.si).simplifyMax(path)


def _deadline(iterations: int, t_end: float):
    """A termination callable: the iteration cap or the wall clock past `t_end`
    (`time.perf_counter`), whichever comes first."""
    count = [0]

    def stop() -> bool:
        count[0] += 1
        return count[0] > iterations or time.perf_counter() > t_end

    return stop


def _same_point(problem: Problem) -> Path | None:
    """Start = goal: the two-node path every planner returns (the start is a valid point)."""
    if problem.start == problem.goal:
        return Path(np.array([problem.start, problem.goal]))
    return None


_WARMED: set[type] = set()


class _OMPLPlanner:
    """What the OMPL-backed planners share: their parameters and the one-time OMPL import."""

    name = ""

    def __init__(self, params: SamplingParams | None = None) -> None:
        self.params = params or SamplingParams()

    def warm_up(self, problem: Problem) -> None:
        """Import OMPL and solve a tiny internal problem (`warm_up_problem`) once per process and
        planner type, untimed: OMPL's first solve carries one-time set-up that would otherwise
        land in Eq. 32. The user's `problem` is never solved here, so a timed call after it does
        all of its own work (and `apso plan`'s wall time is start-up plus the reported time)."""
        _ompl()
        if type(self) in _WARMED:
            return
        _WARMED.add(type(self))
        try:
            self.plan(warm_up_problem(), np.random.default_rng(2**63 - 1))
        except PlanningError:
            pass


def warm_up_problem() -> Problem:
    """A 6 x 6 grid of 1 m cells with a wall the path has to go around, at clearance 0.3 m."""
    from worlds.grid import Grid

    blocked = np.zeros((6, 6), dtype=bool)
    blocked[1:5, 2] = True
    return Problem.from_cells(Grid(blocked, source="warm_up"), (1, 3), (6, 3), 0.3)


class _TreePlanner(_OMPLPlanner):
    """RRT-family planner run through OMPL's `solve` with our budget (see module doc)."""

    _cls = ""

    def plan(self, problem: Problem, rng: np.random.Generator) -> Path:
        p = self.params
        t_end = time.perf_counter() + p.time_limit_s  # the budget covers the set-up too
        same = _same_point(problem)
        if same is not None:
            return same
        budget = Budget.of(p, problem)
        sp = _Space(problem, _seed_from(rng))
        planner = getattr(sp.og, self._cls)(sp.si)
        planner.setRange(budget.range_m)
        if hasattr(planner, "setGoalBias"):
            planner.setGoalBias(p.goal_bias)
        planner.setProblemDefinition(sp.pdef)
        planner.setup()
        stop = _deadline(budget.iterations, t_end)
        status = planner.solve(sp.ob.PlannerTerminationCondition(stop))
        if not sp.pdef.hasExactSolution():
            raise PlannerTimedOut(
                f"{self.name}: no exact solution within {budget.iterations} iterations or "
                f"{p.time_limit_s:g} s (OMPL status: {status})"
            )
        path = sp.pdef.getSolutionPath()
        if p.simplify:
            sp.simplify(path)
        return Path(sp.waypoints(path))


class RRT(_TreePlanner):
    """OMPL's RRT with the exact kernel; raw path."""

    name = "rrt"
    _cls = "RRT"


class BiRRT(_TreePlanner):
    """OMPL's RRT-Connect (bidirectional RRT, the paper's Bi-RRT) with the exact kernel."""

    name = "birrt"
    _cls = "RRTConnect"


class PRM(_OMPLPlanner):
    """PRM: OMPL's roadmap (single-threaded growth) and our seeded Dijkstra query."""

    name = "prm"

    def plan(self, problem: Problem, rng: np.random.Generator) -> Path:
        p = self.params
        t_end = time.perf_counter() + p.time_limit_s  # the budget covers the set-up too
        col = problem.collision
        budget = Budget.of(p, problem)
        sp = _Space(problem, _seed_from(rng))
        prm = sp.og.PRM(sp.si)
        prm.setProblemDefinition(sp.pdef)
        prm.setup()
        start, goal = np.array(problem.start), np.array(problem.goal)
        if col.segment_valid(start, goal):  # also start = goal: the two-node path
            return Path(np.array([start, goal]))
        target = budget.milestones
        while True:
            prm.growRoadmapPtc(
                sp.ob.PlannerTerminationCondition(
                    lambda t=target: prm.milestoneCount() >= t or time.perf_counter() > t_end
                )
            )
            found = self._query(sp, prm, col, start, goal)
            if found is not None:
                path = found
                if p.simplify:
                    og_path = sp.og.PathGeometric(sp.si)
                    for q in path:
                        og_path.append(sp.state(q))
                    sp.simplify(og_path)
                    path = sp.waypoints(og_path)
                return Path(path)
            if time.perf_counter() > t_end or target >= budget.max_milestones:
                break
            target = min(2 * target, budget.max_milestones)
        raise PlannerTimedOut(
            f"prm: start and goal not connected by a roadmap of {prm.milestoneCount()} milestones "
            f"(budget {budget.max_milestones} milestones, {p.time_limit_s:g} s)"
        )

    def _query(self, sp: _Space, prm, col: Collision, start, goal) -> np.ndarray | None:
        data = sp.ob.PlannerData(sp.si)
        prm.getPlannerData(data)
        n = data.numVertices()
        if n == 0:
            return None
        pts = np.array([(data.getVertex(i).getState()[0], data.getVertex(i).getState()[1]) for i in range(n)])
        rows, cols = [], []
        for i in range(n):
            for j in data.getEdges(i):
                if j > i:
                    rows.append(i)
                    cols.append(j)
        # Vertices n and n+1 are start and goal, each joined to its nearest visible milestones.
        all_pts = np.vstack([pts, start, goal])
        for v, q in ((n, start), (n + 1, goal)):
            near = _nearest_visible(col, q, pts, self.params.query_neighbours)
            rows.extend([v] * len(near))
            cols.extend(near.tolist())
        if not rows:
            return None
        r, c = np.array(rows), np.array(cols)
        w = np.hypot(*(all_pts[r] - all_pts[c]).T) + 1e-15
        mat = coo_matrix((w, (r, c)), shape=(n + 2, n + 2)).tocsr()
        dist, pred = dijkstra(mat, directed=False, indices=n, return_predecessors=True)
        if not np.isfinite(dist[n + 1]):
            return None
        nodes = [n + 1]
        while nodes[-1] != n:
            nodes.append(int(pred[nodes[-1]]))
        return all_pts[nodes[::-1]]


def _nearest_visible(col: Collision, q: np.ndarray, pts: np.ndarray, k: int) -> np.ndarray:
    """Indices of the `k` points nearest to `q` (stable order by distance) that `q` sees.

    The same answer as testing every point and keeping the first `k` visible ones, but the
    segments are tested in growing batches from the nearest on and stop once `k` are found:
    on a roadmap of 10^4 milestones most far segments are never tested (each costs its length
    in cell reads)."""
    order = np.argsort(np.hypot(*(pts - q).T), kind="stable")
    found: list[np.ndarray] = []
    count, lo, batch = 0, 0, max(4 * k, 16)
    while lo < len(order) and count < k:
        idx = order[lo : lo + batch]
        ok = col.segments_valid(np.tile(q, (len(idx), 1)), pts[idx])
        found.append(idx[ok])
        count += int(ok.sum())
        lo, batch = lo + len(idx), 2 * batch
    if not found:
        return order[:0]
    return np.concatenate(found)[:k]
