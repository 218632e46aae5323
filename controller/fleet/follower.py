"""One robot of the fleet executing its actions: one wheel-speed command per control tick.

The follower works through the robot's actions (`actions.py`) like `controller.tracking.Tracker`
works through one trajectory's segments, with the same law: the speed that lands the measured
robot on the reference at the next tick, v = (s(t + dt) - s_measured) / dt, plus heading and
cross-track feedback on a drive and a position hold while turning. What is new is the fleet:

- A drive's reference is a ruckig rest-to-rest profile from where the move starts to the end of
  the run: one move per straight run, not a stop at every cell.
- Before each cell of the run not yet released, a check falls at the last control tick before
  the instant a move to the stop before that cell would part from the move under way
  (`scurve.deviation_s`). If the cell is still not released, the move gets a new target, the
  stop: the ruckig profile to it from the same start, identical to the old one until now, so
  the robot brakes within its limits and its disc never reaches the cell. It holds there until
  the release and then drives on with a new rest-to-rest move.
- Releases come from *measured* progress: the robot reports `left(m)` when its measured disc
  (radius rho) no longer overlaps its m-th cell, never from a clock.
- A stall (a fault: a person in the aisle) holds the wheels; afterwards the action resumes from
  the measured state with a new rest-to-rest move.

Pure Python: the caller (sim/fleet) measures poses and applies wheel speeds.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from controller.fleet.actions import PAUSE, ROTATE, Action, Geometry
from controller.fleet.adg import RobotActions
from controller.fleet.predict import RobotState
from controller.fleet.scurve import deviation_s, scurve
from controller.timing import rest_to_rest
from controller.tracking import DriveGeometry, Tolerances, TrackingGains
from planner.motion import RobotLimits


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _turned(theta: float, target: float, angle: float) -> float:
    """How far a turn by `angle` towards heading `target` has come at heading `theta`, unwrapped
    about the turn's middle (a half turn of pi would otherwise read as 2 pi at its start)."""
    start = target - angle
    return _wrap(theta - start - 0.5 * angle) + 0.5 * angle


@dataclass
class FollowerCommand:
    left_radps: float
    right_radps: float
    waiting: bool  # holding before an unreleased cell, or waiting to start into one


class Follower:
    """Executes one robot's actions; `released(m)` says whether its cell m may be entered."""

    def __init__(
        self,
        robot: RobotActions,
        actions: tuple[Action, ...],
        limits: RobotLimits,
        geometry: Geometry,
        drive: DriveGeometry,
        released: Callable[[int], bool],
        control_dt_s: float,
        gains: TrackingGains | None = None,
        tolerances: Tolerances | None = None,
    ) -> None:
        self.ra = robot
        self._cells = robot.cells.tolist()  # plain ints: numpy scalars are slow one at a time
        self._moves = robot.moves
        # per run: its start cell's centre, the cosine and sine of its heading, its length
        c = geometry.cell_size_m
        self._run_frame = [
            ((self._cells[run.a][0] - 0.5) * c, (self._cells[run.a][1] - 0.5) * c,
             math.cos(run.heading_rad), math.sin(run.heading_rad), (run.b - run.a) * c)
            for run in robot.runs
        ]
        self.actions = actions
        self.lim = limits
        self.geo = geometry
        self.drive = drive
        self.released = released
        self.dt = control_dt_s
        self.gains = gains or TrackingGains()
        self.tol = tolerances or Tolerances()
        self.st = RobotState()
        self.done = not actions
        self.finished_s = 0.0 if self.done else math.nan
        self._stall: tuple[float, float] | None = None
        self.stalled = False
        self.holds = 0
        self.hold_s = 0.0
        self.violations = 0  # times the measured disc overlapped a cell not yet released
        self.violation_log: list[dict] = []  # the first few, for the report
        self.entered = 0  # the furthest cell index the measured disc has overlapped
        self._late_s = 0.0
        self._profile = None
        self._checks: list[tuple[float, int]] = []
        self._begin(0.0)

    # -- geometry -----------------------------------------------------------------------------
    def _run(self):
        return self.ra.runs[self.actions[self.st.index].run]

    def _cell_gap(self, m: int, x: float, y: float) -> float:
        """Distance from (x, y) to the square of the robot's cell m [m]."""
        c = self.geo.cell_size_m
        i, j = self._cells[m]
        dx = max((i - 1) * c - x, 0.0, x - i * c)
        dy = max((j - 1) * c - y, 0.0, y - j * c)
        return math.hypot(dx, dy)

    def centre(self, m: int) -> tuple[float, float]:
        c = self.geo.cell_size_m
        i, j = self._cells[m]
        return ((i - 0.5) * c, (j - 0.5) * c)

    def start_pose(self) -> tuple[float, float, float]:
        x, y = self.centre(0)
        return (x, y, self.ra.start_heading_rad)

    # -- actions ------------------------------------------------------------------------------
    def _begin(self, t: float, x0: float = 0.0, target: float = math.nan) -> None:
        """Start (or restart, from x0) the current action at the instant t."""
        st = self.st
        if st.index >= len(self.actions):
            self.done = True
            self.finished_s = t
            return
        act = self.actions[st.index]
        st.start_s, st.x0_m, st.target_m = t, x0, target
        self._late_s = 0.0
        lim = self.lim
        if act.kind == PAUSE:
            self._profile = None
            self._end_s = t + max(lim.t_p_s - x0, 0.0)
            return
        if act.kind == ROTATE:
            angle = self.ra.runs[act.run].turn_rad
            self._profile = rest_to_rest(angle - x0, lim.v_i_radps, lim.alpha_max_radps2, lim.jerk_ang_radps3)
            self._end_s = t + self._profile.duration
            return
        run = self._run()
        length = (run.b - run.a) * self.geo.cell_size_m
        goal = length if math.isnan(target) else target
        self._profile = rest_to_rest(goal - x0, lim.v_m_mps, lim.a_max_mps2, lim.j_max_mps3)
        self._end_s = t + self._profile.duration
        self._checks = []
        if math.isnan(target):
            full = scurve(goal - x0, lim.v_m_mps, lim.a_max_mps2, lim.j_max_mps3)
            for m in range(run.a + 1, run.b + 1):
                k = m - run.a
                if self.geo.x_in(k) > x0 + 1e-9 and not self.released(m):
                    xs = self.geo.x_stop(k)
                    short = scurve(max(xs - x0, 0.0), lim.v_m_mps, lim.a_max_mps2, lim.j_max_mps3)
                    # the control tick the check falls on: the last one at or before the
                    # deviation instant, with the prediction's tolerance (`predict.py`): an
                    # instant within 1e-9 ticks below a tick is that tick. Without it, a check
                    # that lands on a release's tick (a robot following another at cruise
                    # speed does) fell one tick earlier here than predicted, on float error,
                    # and braked for a cell released at the next tick (~0.9 s lost).
                    tc = t + deviation_s(short, full)
                    self._checks.append((math.floor(tc / self.dt + 1e-9) * self.dt, m))

    def _next(self, t: float) -> None:
        self.st.index += 1
        self._begin(t)

    def stall(self, t_from: float, t_to: float) -> None:
        """Hold the wheels from t_from to t_to (a fault)."""
        self._stall = (t_from, t_to)

    # -- one tick -----------------------------------------------------------------------------
    def left_cells(self, x: float, y: float) -> list[int]:
        """Cells the measured disc has left since the last call (in order); updates `st.left`."""
        out = []
        st = self.st
        rho = self.geo.rho_m
        moves = self._moves
        while st.left < moves and st.left < self.entered and self._cell_gap(st.left, x, y) >= rho:
            out.append(st.left)
            st.left += 1
        # e(m + 1) follows l(m - 1): a robot that steps aside and back is still in the cell it
        # will re-enter, which is not an entry until it has left the cell in between.
        while (self.entered < moves and st.left >= self.entered
               and self._cell_gap(self.entered + 1, x, y) < rho):
            self.entered += 1
            if not self.released(self.entered):
                self.violations += 1
                if len(self.violation_log) < 5:
                    st = self.st
                    kind = self.actions[st.index].name if st.index < len(self.actions) else "done"
                    self.violation_log.append({
                        "cell_index": self.entered, "cell": self._cells[self.entered], "action": st.index,
                        "kind": kind, "hold": st.hold, "target_m": st.target_m, "x0_m": st.x0_m,
                        "start_s": st.start_s, "xy": [x, y], "gap_m": self._cell_gap(self.entered, x, y),
                    })
        return out

    def step(self, t: float, pose: tuple[float, float, float]) -> FollowerCommand:
        """Wheel speeds for the period starting at t, from the measured pose."""
        x, y, th = pose
        if self.done:
            return FollowerCommand(0.0, 0.0, False)
        stall = self._stall
        if stall is not None and stall[0] <= t:
            if t < stall[1]:
                self.stalled = True
                return FollowerCommand(0.0, 0.0, False)
            held, self._stall, self.stalled = self.stalled, None, False
            if held:  # a stall shorter than a tick never held the wheels: nothing to resume
                self._resume(t, pose)
        for _ in range(4 + len(self.actions)):
            st = self.st
            if st.index >= len(self.actions):
                self.done = True
                return FollowerCommand(0.0, 0.0, False)
            act = self.actions[st.index]
            if act.kind == PAUSE:
                if self._end_s < t + self.dt:
                    if st.index == len(self.actions) - 1 and t < self._end_s - 1e-9:
                        return FollowerCommand(0.0, 0.0, False)
                    self._next(self._end_s)
                    continue
                return FollowerCommand(0.0, 0.0, False)
            if act.kind == ROTATE:
                sx, sy = self.centre(self._run().a)
                run = self._run()
                target = run.heading_rad
                angle = run.turn_rad
                measured = _turned(th, target, angle)
                if t >= self._end_s - 1e-9 and abs(angle - measured) <= self.tol.heading_tol_rad:
                    self._next(self._end_s if self._late_s == 0.0 else t)
                    continue
                if t >= self._end_s:
                    self._late_s += self.dt
                    if self._late_s > 0.5:  # not settling: the rest of the turn again, from here
                        self._begin(t, measured)
                        self._late_s = self.dt
                q = self._ref(t + self.dt) + self.st.x0_m
                rate = (q - measured) / self.dt
                g = self.gains
                along = (sx - x) * math.cos(th) + (sy - y) * math.sin(th)
                v = max(-g.max_hold_speed_mps, min(g.max_hold_speed_mps, g.k_hold_per_s * along))
                left, right = self.drive.wheel_speeds(v, rate)
                return FollowerCommand(left, right, False)
            return self._drive(t, pose)
        raise RuntimeError("follower did not settle on an action")  # pragma: no cover

    def _ref(self, t: float) -> float:
        prof = self._profile
        tau = min(max(t - self.st.start_s, 0.0), prof.duration)
        return prof.at_time(tau)[0][0]

    def _drive(self, t: float, pose) -> FollowerCommand:
        x, y, th = pose
        st = self.st
        k_run = self.actions[st.index].run
        run = self.ra.runs[k_run]
        sx, sy, c, s, length = self._run_frame[k_run]
        h = run.heading_rad
        progress = (x - sx) * c + (y - sy) * s
        e_y = -(x - sx) * s + (y - sy) * c
        holding = st.hold >= 0
        if holding:
            if self.released(st.hold):
                self.hold_s += t - st.start_s
                x0 = st.target_m
                st.hold = -1
                self._begin(t, x0)
                holding = False
        if not holding:
            while self._checks and self._checks[0][0] < t + 0.5 * self.dt:
                _, m = self._checks.pop(0)
                if not self.released(m):  # brake: a new target, the stop before cell m
                    xs = self.geo.x_stop(m - run.a)
                    t0, x0 = st.start_s, st.x0_m
                    self._begin(t0, x0, xs)
                    self._hold_cell = m
                    self.holds += 1
                    break
            goal = length if math.isnan(st.target_m) else st.target_m
            if t >= self._end_s - 1e-9 and abs(goal - progress) <= self.tol.position_tol_m:
                end = self._end_s if self._late_s == 0.0 else t
                if math.isnan(st.target_m):
                    self._next(end)
                    return self.step(t, pose)
                st.hold = self._hold_cell
                st.start_s = end
                if self.released(st.hold):  # released while braking: on from the stop at once
                    st.hold = -1
                    self._begin(end, st.target_m)
                return self._drive(t, pose)
            if t >= self._end_s:
                self._late_s += self.dt
                if self._late_s > 0.5:  # not settling: the rest of the move again, from here
                    self._begin(t, min(progress, goal), st.target_m)
                    self._late_s = self.dt
        if holding:
            q_next = st.target_m
        else:
            q_next = self._ref(t + self.dt) + st.x0_m
        v = (q_next - progress) / self.dt
        if holding:  # at rest before the unreleased cell: wheels held (the body may sleep)
            return FollowerCommand(0.0, 0.0, True)
        g = self.gains
        e_th = _wrap(th - h)
        omega = -g.k_theta_per_s * math.sin(e_th) - g.k_y_per_m2 * v * e_y
        w_max = self.lim.v_i_radps
        omega = max(-w_max, min(w_max, omega))
        left, right = self.drive.wheel_speeds(v, omega)
        return FollowerCommand(left, right, holding)

    def _resume(self, t: float, pose) -> None:
        """After a stall: restart the current action from the measured state, now."""
        st = self.st
        if st.index >= len(self.actions):
            return
        act = self.actions[st.index]
        x, y, th = pose
        if act.kind == PAUSE:
            self._begin(t)
            return
        if act.kind == ROTATE:
            run = self._run()
            measured = _turned(th, run.heading_rad, run.turn_rad)
            self._begin(t, measured)
            return
        if st.hold >= 0:
            st.start_s = t
            return
        run = self._run()
        sx, sy = self.centre(run.a)
        progress = (x - sx) * math.cos(run.heading_rad) + (y - sy) * math.sin(run.heading_rad)
        if not math.isnan(st.target_m):
            progress = min(progress, st.target_m)
        self._begin(t, progress)

    def _holds(self, now: float) -> bool:
        """Whether the pending stall will hold the wheels: a control tick (now, or the next one)
        falls within it. A stall shorter than a tick may fall between two, and `step` ignores it."""
        t_from, t_to = self._stall
        return (t_from <= now < t_to) or now + self.dt < t_to

    def _resume_tick(self, t_to: float) -> float:
        """The control tick a stall ending at t_to releases the wheels at: the first k * dt not
        before t_to (`step` holds them while t < t_to), so a re-prediction starts the robot
        where the execution does, on a tick."""
        dt = self.dt
        k = math.ceil(t_to / dt)
        while k > 0 and (k - 1) * dt >= t_to:
            k -= 1
        while k * dt < t_to:
            k += 1
        return k * dt

    def snapshot(self, now: float) -> RobotState:
        """This robot's state for a re-prediction at `now` (a stalled one as it will resume)."""
        st = self.st
        out = RobotState(st.index, st.start_s, st.x0_m, st.target_m, st.hold, st.left, self.finished_s)
        if self.done:
            out.index = len(self.actions)
            return out
        act = self.actions[st.index]
        if act.kind == ROTATE:
            out.x0_m = abs(st.x0_m)
        if self._stall is not None and self._stall[0] < now + self.dt and self._holds(now):
            t_to = self._resume_tick(self._stall[1])
            out.start_s = t_to
            if act.kind == PAUSE:
                out.x0_m = 0.0
            elif act.kind == ROTATE:
                out.x0_m = abs(self._ref(now) + st.x0_m) if self._profile is not None else out.x0_m
            elif st.hold < 0:
                out.x0_m = self._ref(now) + st.x0_m
                if not math.isnan(st.target_m):
                    out.x0_m = min(out.x0_m, st.target_m)
                out.target_m = math.nan
        return out
