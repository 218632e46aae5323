"""Prediction without physics: events propagated through the ADG with closed-form durations.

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

The loop itself is the numba kernel of `propagate.py` over the ADG's flat arrays (about 50x
faster than the plain-Python loop it replaced, which tests/controller/fleet keep as the
reference it must equal).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from controller.fleet.actions import DRIVE, PAUSE, ROTATE, Geometry
from controller.fleet.adg import ActionGraph
from controller.fleet.propagate import flatten, propagate
from planner.motion import RobotLimits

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


class Propagator:
    """The event propagation of the module docstring, over one ADG (the numba kernel of
    `propagate.py` on the ADG's flat arrays, built once here)."""

    def __init__(
        self, adg: ActionGraph, limits: list[RobotLimits], geometry: Geometry, tick_s: float = 0.0
    ) -> None:
        if len(limits) != adg.agents:
            raise ValueError(f"{len(limits)} robot limits for {adg.agents} robots")
        self.adg = adg
        self.limits = limits
        self.geo = geometry
        # The executing followers notice a release at their next control tick and decide a
        # check at the last tick before it: with tick_s > 0 the prediction does the same.
        self.tick = float(tick_s)
        self._geo = np.array([geometry.cell_size_m, geometry.rho_m, geometry.stop_margin_m])
        self._lim = np.array(
            [[lim.v_m_mps, lim.a_max_mps2, lim.j_max_mps3, lim.t_p_s, lim.v_i_radps,
              lim.alpha_max_radps2, lim.jerk_ang_radps3] for lim in limits],
            dtype=np.float64,
        ).reshape(len(limits), 7)
        # robots with bitwise-equal limits share the kernel's table of times along whole runs
        self._cls = (np.unique(self._lim.view(np.int64), axis=0, return_inverse=True)[1]
                     .reshape(-1).astype(np.int64) if len(limits) else np.zeros(0, dtype=np.int64))
        self._flat = flatten(adg)

    def run(self, state: FleetState | None = None) -> Prediction:
        t_wall = time.perf_counter()
        n = self.adg.agents
        f = self._flat
        if state is None:
            state = FleetState(0.0, [RobotState() for _ in range(n)])
        rs = state.robots
        st_index = np.array([s.index for s in rs], dtype=np.int64)
        st_start = np.array([s.start_s for s in rs], dtype=np.float64)
        st_x0 = np.array([s.x0_m for s in rs], dtype=np.float64)
        st_target = np.array([s.target_m for s in rs], dtype=np.float64)
        st_hold = np.array([s.hold for s in rs], dtype=np.int64)
        left = np.array([s.left for s in rs], dtype=np.int64)
        st_done = np.array([s.done_s for s in rs], dtype=np.float64)
        arrival, enter, leave, holds, hold_s, waiting_on, events, bad = propagate(
            float(state.now_s), self._geo, self.tick, self._lim, f.cell_off, f.run_off, f.run_a,
            f.run_b, f.run_turn, f.act_off, f.act_kind, f.act_run, f.dep_ptr, f.dep_q, f.dep_i,
            f.dnt_ptr, f.dnt_r, f.dnt_j, st_index, st_start, st_x0, st_target, st_hold, left,
            st_done, self._cls,
        )
        if bad:  # the lazy walk's merge would not be the sort of the items (propagate.py)
            raise RuntimeError(f"{bad} crossing or check instants out of time order along a move")
        cuts = f.cell_off[1:-1]
        waiting = [(int(r), int(waiting_on[r])) for r in np.flatnonzero(waiting_on >= 0)]
        return Prediction(
            arrival_s=arrival,
            enter_s=np.split(enter, cuts) if n else [],
            leave_s=np.split(leave, cuts) if n else [],
            holds=holds,
            hold_s=hold_s,
            deadlock=bool(waiting) or bool(np.isnan(arrival).any()),
            waiting=waiting,
            compute_s=time.perf_counter() - t_wall,
            events=int(events),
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
