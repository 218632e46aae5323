"""Differential-drive tracking of a `Trajectory`: one wheel-speed command per control tick.

Like a real robot's node logic (and Nav2's rotation shim) the tracker works through the
trajectory's segments in order, and a segment ends when the *measured* pose arrives, not when a
clock says so:

- drive: ends when the measured progress along the segment is within `position_tol_m` of its
  length and the online profile has finished (at the control tick nearest the profile's end,
  so the 80 Hz clock does not bias arrivals late); then the node's pause starts.
- rotate: ends when the measured heading is within `heading_tol_rad` of the next segment's
  heading and the online profile has finished.
- pause: holds the wheels for t_p, counted from the tick the node was reached.

Each tick of a drive or rotate advances the segment's profile with ruckig's online `update`
(control period passed as `delta_time`). When the measured position or heading is off the
profile by more than a threshold (`Tolerances.replan_*`: a push, wheel slip, a blocked robot)
the rest of the segment is re-planned from the measured coordinate, keeping the profile's own
velocity and acceleration (a sampled wheel-speed measurement lags by half a period). The speed
commanded for the next period is the one that lands the measured robot on the profile,

    v_ff = (s_next - s_measured) / dt

(the profile's mean speed over the period plus a dead-beat correction of the tracking error).
A drive adds feedback on the cross-track error e_y (left positive) and heading error e_th:

    omega = -k_theta * sin(e_th) - k_y * v * e_y        (clipped to +-v_i)

and the body command (v, omega) becomes wheel speeds through the wheel radius r and track b,
saturated at the motor limit with the ratio kept (the curvature is preserved):

    w_left = (v - omega b / 2) / r,   w_right = (v + omega b / 2) / r
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ruckig import InputParameter, OutputParameter, Result, Ruckig

from controller.timing import Segment, Trajectory


@dataclass(frozen=True)
class DriveGeometry:
    """Wheel radius, track width and wheel speed limit of a differential-drive base."""

    wheel_radius_m: float
    track_width_m: float
    max_wheel_speed_radps: float

    def __post_init__(self) -> None:
        for name in ("wheel_radius_m", "track_width_m", "max_wheel_speed_radps"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"DriveGeometry.{name} must be a finite number > 0, got {value!r}")

    def wheel_speeds(self, v_mps: float, omega_radps: float) -> tuple[float, float]:
        """(left, right) wheel speeds [rad/s] for a body command, saturated keeping curvature."""
        half = 0.5 * self.track_width_m * omega_radps
        left = (v_mps - half) / self.wheel_radius_m
        right = (v_mps + half) / self.wheel_radius_m
        peak = max(abs(left), abs(right))
        if peak > self.max_wheel_speed_radps:
            scale = self.max_wheel_speed_radps / peak
            left *= scale
            right *= scale
        return (left, right)


@dataclass(frozen=True)
class TrackingGains:
    """Feedback gains of the drive law and the position hold during turns."""

    k_theta_per_s: float = 6.0  # heading error -> yaw rate [1/s]
    k_y_per_m2: float = 8.0  # cross-track error x speed -> yaw rate [1/m^2]
    k_hold_per_s: float = 4.0  # along-heading position error while turning -> speed [1/s]
    max_hold_speed_mps: float = 0.05  # cap of that correction [m/s]


@dataclass(frozen=True)
class Tolerances:
    """When the measured pose counts as having arrived at a node (a real robot's goal checker)."""

    position_tol_m: float = 0.005  # along-track distance left on a drive [m]
    heading_tol_rad: float = 0.005  # heading error left after a turn [rad], ~0.3 deg
    replan_position_m: float = 0.002  # re-plan a drive when measured and planned differ by more [m]
    replan_heading_rad: float = 0.002  # re-plan a turn likewise [rad]


@dataclass(frozen=True)
class Command:
    """The tracker's output for one tick."""

    left_radps: float
    right_radps: float
    v_mps: float
    omega_radps: float
    segment: int  # index into trajectory.segments
    cross_track_m: float  # lateral offset from the active drive (distance to the node otherwise)
    arrived_node: int  # node reached at this tick, or -1
    done: bool  # the final pause at the goal has ended


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


class Tracker:
    """Stateful tracker: call `step` once per control period with the measured pose."""

    def __init__(
        self,
        trajectory: Trajectory,
        drive: DriveGeometry,
        control_dt_s: float,
        gains: TrackingGains | None = None,
        tolerances: Tolerances | None = None,
    ) -> None:
        if not (math.isfinite(control_dt_s) and control_dt_s > 0):
            raise ValueError(f"control_dt_s must be a finite number > 0, got {control_dt_s!r}")
        self.trajectory = trajectory
        self.drive = drive
        self.dt = float(control_dt_s)
        self.gains = gains or TrackingGains()
        self.tol = tolerances or Tolerances()
        self._otg = Ruckig(1, self.dt)
        self._inp = InputParameter(1)
        self._out = OutputParameter(1)
        self.index = 0
        self._pause_start_s = 0.0  # node 0's pause starts at t = 0
        self.done = False
        self._pending_arrival = 0
        self._finish_next = False
        self.replans = 0  # re-plans from the measured state (disturbances)

    @property
    def segment(self) -> Segment:
        return self.trajectory.segments[self.index]

    def _begin(self, t_s: float) -> None:
        """Enter segment self.index at time t_s."""
        seg = self.segment
        if seg.kind == "pause":
            self._pause_start_s = t_s
            self._pending_arrival = seg.node
            return
        lim = self.trajectory.limits
        if seg.kind == "drive":
            v, a, j = lim.v_m_mps, lim.a_max_mps2, lim.j_max_mps3
        else:
            v, a, j = lim.v_i_radps, lim.alpha_max_radps2, lim.jerk_ang_radps3
        self._otg = Ruckig(1, self.dt)
        inp = self._inp = InputParameter(1)
        inp.current_position = [0.0]
        inp.current_velocity = [0.0]
        inp.current_acceleration = [0.0]
        inp.target_position = [seg.amount]
        inp.max_velocity = [v]
        inp.max_acceleration = [a]
        inp.max_jerk = [j]
        self._out = OutputParameter(1)
        self._finish_next = False

    def _advance(self, t_s: float) -> None:
        self.index += 1
        if self.index >= len(self.trajectory.segments):
            self.index = len(self.trajectory.segments) - 1
            self.done = True
            return
        self._begin(t_s)

    def _replan(self, measured: float, threshold: float) -> tuple[float, bool]:
        """Online ruckig step; (mean rate over the next dt, profile finished).

        The profile is re-planned from the measured coordinate when it is more than `threshold`
        off the planned one (a disturbance: a push, wheel slip, a blocked robot); otherwise the
        online profile runs on, so a nominal run keeps the offline profile's timing.
        """
        inp, out = self._inp, self._out
        if self._finish_next:  # the profile ended within the last period
            self._finish_next = False
            return (0.0, True)
        if abs(inp.current_position[0] - measured) > threshold:
            inp.current_position = [measured]
            self.replans += 1
        result = self._otg.update(inp, out)
        if result not in (Result.Working, Result.Finished):
            raise RuntimeError(f"ruckig online update failed: {result}")
        out.pass_to_input(inp)
        rate = (out.new_position[0] - measured) / self.dt
        if result != Result.Finished:
            return (rate, False)
        # The profile ends within the coming period: count the arrival at the tick nearest its end.
        overshoot = out.time - out.trajectory.duration  # how long before the next tick it ends
        if overshoot >= 0.5 * self.dt:
            return (rate, True)
        self._finish_next = True
        return (rate, False)

    def step(self, t_s: float, pose: tuple[float, float, float]) -> Command:
        """Wheel speeds for the period starting at t_s, from the measured pose (x, y, theta)."""
        x, y, th = pose
        arrived = -1
        for _ in range(len(self.trajectory.segments) + 1):  # settle zero-length segments now
            if self.done:
                return Command(0.0, 0.0, 0.0, 0.0, self.index, 0.0, arrived, True)
            seg = self.segment
            sx, sy, sth = seg.start_pose
            if seg.kind == "pause":
                if self._pending_arrival >= 0:
                    arrived, self._pending_arrival = self._pending_arrival, -1
                if t_s - self._pause_start_s < self.trajectory.limits.t_p_s - 1e-9:
                    return Command(0.0, 0.0, 0.0, 0.0, self.index, math.hypot(x - sx, y - sy), arrived, False)
                self._advance(t_s)
                continue
            c, s = math.cos(sth), math.sin(sth)
            if seg.kind == "rotate":
                target = _wrap(sth + seg.amount)
                measured = seg.amount - _wrap(target - th)
                rate, finished = self._replan(measured, self.tol.replan_heading_rad)
                if finished and abs(seg.amount - measured) <= self.tol.heading_tol_rad:
                    self._advance(t_s)
                    continue
                g = self.gains
                along = (sx - x) * math.cos(th) + (sy - y) * math.sin(th)
                v = max(-g.max_hold_speed_mps, min(g.max_hold_speed_mps, g.k_hold_per_s * along))
                left, right = self.drive.wheel_speeds(v, rate)
                return Command(left, right, v, rate, self.index, math.hypot(x - sx, y - sy), arrived, False)
            # drive
            dx, dy = x - sx, y - sy
            progress = dx * c + dy * s
            e_y = -dx * s + dy * c
            v, finished = self._replan(progress, self.tol.replan_position_m)
            if finished and abs(seg.amount - progress) <= self.tol.position_tol_m:
                self._advance(t_s)
                continue
            g = self.gains
            e_th = _wrap(th - sth)
            omega = -g.k_theta_per_s * math.sin(e_th) - g.k_y_per_m2 * v * e_y
            w_max = self.trajectory.limits.v_i_radps
            omega = max(-w_max, min(w_max, omega))
            left, right = self.drive.wheel_speeds(v, omega)
            return Command(left, right, v, omega, self.index, abs(e_y), arrived, False)
        raise RuntimeError("tracker did not settle on a segment")  # pragma: no cover
