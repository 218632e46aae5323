"""The reference for `controller.fleet.predict`: the event propagation in plain Python, as it was
before the numba kernel (`controller.fleet.propagate`), plus `snapshot_at` to stop the
propagation at an instant and return the fleet's state there (states to re-predict from).

Prediction without physics: events propagated through the ADG with closed-form durations.

Every robot follows its actions (`actions.py`) at its own limits; every drive is the
time-optimal rest-to-rest S-curve (`scurve.py`) to the end of its run, and a robot holds before
a cell whose dependencies have not been met, exactly as the executing robots do
(`follower.py`):

- A drive starts as soon as the action before it ends, towards the end of the run.
- For each cell of the run not yet released when the move starts, a *check* falls at the
  instant a move to the stop before that cell would first differ from the move under way
  (`scurve.deviation_s`). If the cell is released by then, the robot goes on at full speed;
  otherwise it brakes to that stop (a shorter rest-to-rest move from the same start, identical
  until then), holds until the release, and starts a new rest-to-rest move from there.
- A release is the instant the last robot the cell waits for has left it (its predicted leave
  event).

Events are processed in time order (a heap, releases before checks at equal times), so each
check sees exactly the releases that precede it. The same code re-predicts from the state of a
running fleet (`FleetState`): what each robot has left, the action it is in and how it started.
A run that ends with robots still waiting and no event left is a deadlock (`Prediction.deadlock`).
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass, field

import numpy as np

from controller.fleet.actions import DRIVE, PAUSE, ROTATE, Action, Geometry, fleet_actions
from controller.fleet.adg import ActionGraph
from controller.fleet.scurve import SCurve, deviation_s, scurve
from planner.motion import RobotLimits

# The same moves recur all over a fleet (runs of a few cells, stops before them): their curves,
# crossing times and deviation instants are computed once. Same inputs, same floats: the
# prediction is unchanged, only faster.
_curves: dict[tuple[float, float, float, float], SCurve] = {}
_times: dict[tuple[int, float], tuple[SCurve, float]] = {}  # holds the curve: its id stays its own
_CACHE_MAX = 200_000


def _curve(distance: float, v_max: float, a_max: float, j_max: float) -> SCurve:
    """`scurve(...)`, memoised; both tables are cleared together when either is full."""
    key = (distance, v_max, a_max, j_max)
    c = _curves.get(key)
    if c is None:
        if len(_curves) > _CACHE_MAX or len(_times) > _CACHE_MAX:
            _curves.clear()
            _times.clear()
        c = scurve(distance, v_max, a_max, j_max)
        _curves[key] = c
    return c


def _time_at(curve: SCurve, x: float) -> float:
    """`curve.time_at(x)`, memoised."""
    key = (id(curve), x)
    hit = _times.get(key)
    if hit is not None and hit[0] is curve:
        return hit[1]
    t = curve.time_at(x)
    _times[key] = (curve, t)
    return t


# Item kinds within a robot's current action, in the order they are processed at equal times.
RELEASE, LEAVE, END, DECIDE, CHECK = -1, 0, 1, 2, 3


@dataclass
class RobotState:
    """Where one robot is in its actions: action `index`, started at `start_s`.

    For a drive, the current move runs from `x0_m` to `target_m` along the run (rest to rest);
    `hold` is the cell index it is holding before (or -1). For a rotate, `x0_m` is the angle
    already turned; for a pause, the time already paused."""

    index: int = 0
    start_s: float = 0.0
    x0_m: float = 0.0
    target_m: float = math.nan  # nan: the end of the run
    hold: int = -1
    left: int = 0  # cells 0 .. left-1 of its path are left
    done_s: float = math.nan  # the instant its final pause ended


@dataclass
class FleetState:
    """A snapshot of the fleet at `now_s`, to predict from (`predict(..., state=...)`)."""

    now_s: float
    robots: list[RobotState]


@dataclass
class Prediction:
    """Predicted arrivals (end of the final pause), events and holds; nan: never (deadlock)."""

    arrival_s: np.ndarray  # (N,)
    enter_s: list[np.ndarray]  # per robot, per cell index (nan for cell 0)
    leave_s: list[np.ndarray]
    holds: np.ndarray  # (N,) times the robot braked to hold before a cell
    hold_s: np.ndarray  # (N,) total time held
    deadlock: bool
    waiting: list[tuple[int, int]]  # (robot, cell index) still waiting at a deadlock
    compute_s: float = 0.0
    events: int = 0

    @property
    def makespan_s(self) -> float:
        return float(np.max(self.arrival_s)) if self.arrival_s.size else 0.0

    @property
    def sum_of_arrivals_s(self) -> float:
        return float(np.sum(self.arrival_s))


@dataclass
class _Robot:
    actions: tuple[Action, ...]
    limits: RobotLimits
    st: RobotState
    items: list = field(default_factory=list)  # (time, kind, cell index) of the current action
    pos: int = 0
    curve: SCurve | None = None
    waiting_on: int = -1


class Propagator:
    """The event propagation of the module docstring, over one ADG."""

    def __init__(
        self, adg: ActionGraph, limits: list[RobotLimits], geometry: Geometry, tick_s: float = 0.0
    ) -> None:
        if len(limits) != adg.agents:
            raise ValueError(f"{len(limits)} robot limits for {adg.agents} robots")
        self.adg = adg
        self.limits = limits
        self.geo = geometry
        self.actions = fleet_actions(adg)
        # The executing followers notice a release at their next control tick and decide a
        # check at the last tick before it: with tick_s > 0 the prediction does the same.
        self.tick = float(tick_s)

    # -- one robot's current action ---------------------------------------------------------
    def _released(self, left: list[int], r: int, m: int) -> bool:
        return self._remaining[r][m] == 0

    def _plan_drive(self, rb: _Robot, r: int, left: list[int], now: float) -> None:
        """Items of the drive move from (start_s, x0) to the target, skipping those before now."""
        st = rb.st
        run = self.adg.robots[r].runs[rb.actions[st.index].run]
        geo = self.geo
        length = (run.b - run.a) * geo.cell_size_m
        target = length if math.isnan(st.target_m) else st.target_m
        lim = rb.limits
        full = _curve(target - st.x0_m, lim.v_m_mps, lim.a_max_mps2, lim.j_max_mps3)
        rb.curve = full
        t0, x0 = st.start_s, st.x0_m
        items = []
        for m in range(run.a, run.b + 1):
            k = m - run.a
            if m < run.b and m >= left[r]:
                xl = geo.x_leave(k)
                if xl <= target + 1e-12:
                    items.append((t0 + _time_at(full, xl - x0), LEAVE, m))
            if m > run.a:
                xi = geo.x_in(k)
                if xi > x0 and xi <= target + 1e-12:  # recorded, not queued: nobody waits on it
                    te = t0 + _time_at(full, xi - x0)
                    if te >= now - 1e-12:
                        self._enter[r][m] = te
                xs = geo.x_stop(k)
                if xi > x0 and xs < target - 1e-12 and not self._released(left, r, m):
                    short = _curve(max(xs - x0, 0.0), lim.v_m_mps, lim.a_max_mps2, lim.j_max_mps3)
                    tc = t0 + deviation_s(short, full)
                    if self.tick > 0:
                        tc = math.floor(tc / self.tick + 1e-9) * self.tick
                    items.append((max(tc, now), CHECK, m))
        items.append((t0 + full.duration_s, END, -1))
        items.sort()
        rb.items = [it for it in items if it[0] >= now - 1e-12 or it[1] == END]
        rb.pos = 0

    def _plan_action(self, rb: _Robot, r: int, left: list[int], now: float) -> None:
        st = rb.st
        act = rb.actions[st.index]
        lim = rb.limits
        if act.kind == DRIVE:
            self._plan_drive(rb, r, left, now)
            return
        if act.kind == PAUSE:
            dur = max(lim.t_p_s - st.x0_m, 0.0)
        else:
            angle = abs(self.adg.robots[r].runs[act.run].turn_rad) - st.x0_m
            dur = _curve(max(angle, 0.0), lim.v_i_radps, lim.alpha_max_radps2, lim.jerk_ang_radps3).duration_s
        rb.items = [(st.start_s + dur, END, -1)]
        rb.pos = 0

    # -- the propagation ---------------------------------------------------------------------
    def snapshot_at(self, stop_s: float, state: FleetState | None = None) -> FleetState:
        """The fleet's state once every event before `stop_s` is processed."""
        return self.run(state, stop_s)

    def run(self, state: FleetState | None = None, stop_s: float | None = None):
        t_wall = time.perf_counter()
        n = self.adg.agents
        robots_adg = self.adg.robots
        if state is None:
            state = FleetState(0.0, [RobotState() for _ in range(n)])
        now0 = state.now_s
        left = [s.left for s in state.robots]
        enter = [np.full(ra.moves + 1, np.nan) for ra in robots_adg]
        leave = [np.full(ra.moves + 1, np.nan) for ra in robots_adg]
        arrival = np.full(n, np.nan)
        holds = np.zeros(n, dtype=np.int64)
        hold_s = np.zeros(n)
        waiting_for: dict[tuple[int, int], int] = {}  # (robot, cell) -> robot index holding for it
        remaining = [
            [sum(1 for q, i in self.adg.deps[r][m] if left[q] <= i) for m in range(ra.moves + 1)]
            for r, ra in enumerate(robots_adg)
        ]
        self._remaining = remaining
        self._enter = enter
        heap: list = []
        rbs: list[_Robot] = []
        seq = 0
        for r in range(n):
            st = RobotState(**vars(state.robots[r]))
            rb = _Robot(self.actions[r], self.limits[r], st)
            rbs.append(rb)
            if not rb.actions:
                arrival[r] = 0.0
                continue
            if st.index >= len(rb.actions):
                arrival[r] = st.done_s
                continue
            if st.hold >= 0 and remaining[r][st.hold] > 0:
                rb.waiting_on = st.hold
                waiting_for[(r, st.hold)] = r
                continue
            if st.hold >= 0:  # released already: go on from here, now
                st.start_s = max(st.start_s, now0)
                st.x0_m, st.target_m = st.target_m, math.nan
                st.hold = -1
            self._plan_action(rb, r, left, now0)
            heapq.heappush(heap, (rb.items[0][0], rb.items[0][1], seq, r, -2))
            seq += 1
        events = 0

        def next_seq() -> int:
            nonlocal seq
            seq += 1
            return seq - 1

        def push(r: int) -> None:
            nonlocal seq
            rb = rbs[r]
            it = rb.items[rb.pos]
            heapq.heappush(heap, (it[0], it[1], seq, r, -2))
            seq += 1

        def start_next(r: int, t: float) -> None:
            rb = rbs[r]
            st = rb.st
            st.index += 1
            if st.index >= len(rb.actions):
                arrival[r] = t
                st.done_s = t
                return
            st.start_s, st.x0_m, st.target_m, st.hold = t, 0.0, math.nan, -1
            act = rb.actions[st.index]
            if self.tick > 0 and act.kind == DRIVE and rb.actions[st.index - 1].kind == ROTATE:
                # the follower starts this drive at the tick it sees the turn end, with what it
                # knows then (its start time stays the turn's end)
                t_k = math.ceil(t / self.tick - 1e-9) * self.tick
                if t_k > t:
                    heapq.heappush(heap, (t_k, DECIDE, next_seq(), r, -3))
                    return
            self._plan_action(rb, r, left, t)
            push(r)

        def resume(r: int, t: float) -> None:  # a held robot's cell is released: move on from the stop
            rb = rbs[r]
            st = rb.st
            if st.start_s > t:  # stalled while holding: decide at the stall's end
                rb.waiting_on = -1
                heapq.heappush(heap, (st.start_s, DECIDE, next_seq(), r, st.hold))
                return
            hold_s[r] += t - st.start_s
            st.start_s, st.x0_m, st.target_m, st.hold = t, st.target_m, math.nan, -1
            rb.waiting_on = -1
            self._plan_drive(rb, r, left, t)
            push(r)

        while heap:
            if stop_s is not None and heap[0][0] >= stop_s:
                out = []
                for r, rb in enumerate(rbs):
                    rs = RobotState(**vars(rb.st))
                    rs.left = left[r]
                    if not rb.actions:
                        rs.done_s = 0.0
                    out.append(rs)
                return FleetState(stop_s, out)
            t, kind, _, r, m = heapq.heappop(heap)
            events += 1
            if kind == RELEASE:
                for rr, j in self.adg.dependents[r].get(m, ()):
                    remaining[rr][j] -= 1
                    if remaining[rr][j] == 0 and (rr, j) in waiting_for:
                        del waiting_for[(rr, j)]
                        resume(rr, t)
                continue
            if kind == DECIDE:  # the tick at which the follower acts on an action's end
                rb = rbs[r]
                st = rb.st
                if m == -3:  # a drive after a turn: planned with the releases seen by now
                    self._plan_action(rb, r, left, t)
                    push(r)
                elif remaining[r][m] > 0:  # at the stop, still not released: hold
                    rb.waiting_on = m
                    waiting_for[(r, m)] = r
                else:  # released by the tick it stopped at: on from the stop, as if at once
                    st.x0_m, st.target_m, st.hold = st.target_m, math.nan, -1
                    self._plan_drive(rb, r, left, t)
                    push(r)
                continue
            rb = rbs[r]
            st = rb.st
            _, _, m = rb.items[rb.pos]
            rb.pos += 1
            if kind == LEAVE:
                leave[r][m] = t
                left[r] = m + 1
                if self.tick > 0:
                    t_eff = math.ceil(t / self.tick - 1e-9) * self.tick
                    if t_eff > t:
                        heapq.heappush(heap, (t_eff, RELEASE, seq, r, m))
                        seq += 1
                        if rb.pos < len(rb.items):
                            push(r)
                        continue
                for rr, j in self.adg.dependents[r].get(m, ()):
                    remaining[rr][j] -= 1
                    if remaining[rr][j] == 0 and (rr, j) in waiting_for:
                        del waiting_for[(rr, j)]
                        resume(rr, t)
            elif kind == CHECK:
                if remaining[r][m] > 0:  # not released: brake to the stop before cell m
                    run = robots_adg[r].runs[rb.actions[st.index].run]
                    st.target_m = self.geo.x_stop(m - run.a)
                    holds[r] += 1
                    self._plan_drive(rb, r, left, t)
                    push(r)
                    continue
            else:  # END of the action (or of a move to a hold)
                act = rb.actions[st.index]
                if act.kind == DRIVE and not math.isnan(st.target_m):
                    run = robots_adg[r].runs[act.run]
                    k = next(
                        k for k in range(1, run.b - run.a + 1) if abs(self.geo.x_stop(k) - st.target_m) < 1e-9
                    )
                    hm = run.a + k
                    st.hold, st.start_s = hm, t
                    t_k = math.ceil(t / self.tick - 1e-9) * self.tick if self.tick > 0 else t
                    if t_k > t:  # the follower sees it has stopped at its next tick
                        heapq.heappush(heap, (t_k, DECIDE, seq, r, hm))
                        seq += 1
                        continue
                    if remaining[r][hm] > 0:
                        rb.waiting_on = hm
                        waiting_for[(r, hm)] = r
                    else:
                        resume(r, t)
                    continue
                start_next(r, t)
                continue
            if rb.pos < len(rb.items):
                push(r)
        waiting = sorted(waiting_for)
        return Prediction(
            arrival_s=arrival,
            enter_s=enter,
            leave_s=leave,
            holds=holds,
            hold_s=hold_s,
            deadlock=bool(waiting) or bool(np.isnan(arrival).any()),
            waiting=waiting,
            compute_s=time.perf_counter() - t_wall,
            events=events,
        )


def predict(
    adg: ActionGraph,
    limits: RobotLimits | list[RobotLimits],
    geometry: Geometry,
    state: FleetState | None = None,
    tick_s: float = 0.0,
) -> Prediction:
    """Predicted arrivals of every robot of `adg` (from t = 0, or from `state`); `tick_s`: the
    followers' control period (0: continuous time)."""
    if isinstance(limits, RobotLimits):
        limits = [limits] * adg.agents
    return Propagator(adg, list(limits), geometry, tick_s).run(state)


__all__ = ["FleetState", "Prediction", "Propagator", "RobotState", "predict", "PAUSE", "ROTATE", "DRIVE"]
