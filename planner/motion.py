"""The robot's motion model: Eq. 33's idealised time and the time the robot really takes.

Eq. 33 models the robot with three numbers (v_m, t_p, v_i) and infinite acceleration. A real
wheeled robot also has acceleration and jerk limits, linear and angular. Our execution
semantics (DESIGN.md) make every drive and every turn a rest-to-rest move, so the time a path
really takes is an exact sum of closed-form durations:

    executed = n t_p + sum_k T(L_k; v_m, a_max, j_max) + sum_k T(theta_k; v_i, alpha_max, jerk_ang)

where T is the duration of the time-optimal jerk-limited rest-to-rest move (what ruckig
computes; `rest_to_rest_duration_s`), and a turn of at most `NEGLIGIBLE_TURN_RAD` takes no
time (`turn_duration_s`, the rule the trajectory builder shares). With every acceleration
infinite T(L) = L / v_m and the sum is Eq. 33's motion time.

`RobotLimits` holds the seven numbers. The defaults are those of a small warehouse robot (a
~15 kg differential-drive base with a 0.3 m track):

    v_m       1.0 m/s          cruise speed, Eq. 33's v_m
    a_max     1.5 m/s^2        well below the ~5 m/s^2 at which rubber wheels (mu ~ 0.5-1) slip
    j_max     6.0 m/s^3        a_max reached in 0.25 s
    v_i       pi rad/s         in-place turning speed, Eq. 33's v_i
    alpha_max 2 pi rad/s^2     omega_max reached in 0.5 s
    jerk_ang  8 pi rad/s^3     alpha_max reached in 0.25 s
    t_p       0.2 s            pause ("judgment time") at every node, Eq. 33's t_p

The planners' objective is one of `OBJECTIVES`: "eq33" (the paper's) or "executed".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Literal

import numpy as np

from planner.defaults import OBJECTIVES
from planner.geometry.jit import njit

Objective = Literal["eq33", "executed"]


def check_objective(objective: str) -> str:
    """`objective` itself, or a ValueError naming it and the known ones."""
    if objective not in OBJECTIVES:
        raise ValueError(f"unknown objective {objective!r} (known: {', '.join(OBJECTIVES)})")
    return objective


@njit(cache=True)
def rest_to_rest_duration_s(distance: float, v_max: float, a_max: float, j_max: float) -> float:
    """Duration of the time-optimal rest-to-rest move over |distance| (what ruckig computes).

    Four cases, by which limits the move reaches:

        v ^   v_max and a_max         v_max, not a_max        neither
          |   ______________           ____________              /\\
          |  /              \\         /            \\            /  \\
          +-'----------------'->     '--------------'->        '----'->

    - v_max and a_max: d / v + v / a + a / j
    - v_max but not a_max (a^2 / j > v): d / v + 2 sqrt(v / j)
    - a_max but not v_max: 2 (u + a / j), u = (-a/j + sqrt((a/j)^2 + 4 d / a)) / 2
    - neither: 4 (d / 2j)^(1/3)

    Infinite limits drop their terms (both infinite: d / v, Eq. 33's constant-speed move).
    """
    d = abs(distance)
    if d == 0.0:
        return 0.0
    inv_j = 0.0 if math.isinf(j_max) else 1.0 / j_max
    if not math.isinf(a_max) and a_max * a_max * inv_j <= v_max:  # a_max reached on the way to v_max
        t_acc = v_max / a_max + a_max * inv_j
    else:  # pure jerk ramp up to v_max (instant when the jerk is infinite too)
        t_acc = 2.0 * math.sqrt(v_max * inv_j)
    if v_max * t_acc <= d:  # accelerating and braking cover v * t_acc: v_max is reached
        return d / v_max + t_acc
    if inv_j == 0.0:  # bang-bang in acceleration
        return 2.0 * math.sqrt(d / a_max)
    if not math.isinf(a_max):  # a_max reached, v_max not: u = time at a_max
        r = a_max * inv_j
        u = 0.5 * (-r + math.sqrt(r * r + 4.0 * d / a_max))
        if u >= r:
            return 2.0 * (u + r)
    return 4.0 * (d * inv_j / 2.0) ** (1.0 / 3.0)


NEGLIGIBLE_TURN_RAD = 1e-9  # a heading change at most this small is no turn [rad]


@njit(cache=True)
def turn_duration_s(angle: float, w_max: float, alpha_max: float, jerk_max: float) -> float:
    """Duration of the in-place turn through |angle|: the rest-to-rest move, or 0 when the turn is
    negligible (|angle| <= `NEGLIGIBLE_TURN_RAD`).

    The one rule for negligible turns, shared by the closed form here and the trajectory builder
    (`controller.timing`): a straight node's atan2 leaves ~1e-16 rad of float noise, which the
    cube-root law of a jerk-limited move would charge ~1e-5 s while ruckig times it as 0; and a
    bend of a nanoradian is nothing a robot can resolve either.
    """
    if abs(angle) <= NEGLIGIBLE_TURN_RAD:
        return 0.0
    return rest_to_rest_duration_s(angle, w_max, alpha_max, jerk_max)


@njit(cache=True)
def path_time_compiled(seg_lengths, turns, limits, executed: bool) -> float:
    """Eq. 33's motion time, or the executed time, of a polyline given its segment lengths and
    interior turning angles; `limits` is `RobotLimits.as_array()`. For compiled callers."""
    v, a, j, w, alpha, jerk, t_p = (
        limits[0], limits[1], limits[2], limits[3], limits[4], limits[5], limits[6]
    )
    total = (seg_lengths.shape[0] + 1) * t_p
    for k in range(seg_lengths.shape[0]):
        total += rest_to_rest_duration_s(seg_lengths[k], v, a, j) if executed else seg_lengths[k] / v
    for k in range(turns.shape[0]):
        total += turn_duration_s(turns[k], w, alpha, jerk) if executed else turns[k] / w
    return total


@dataclass(frozen=True)
class RobotLimits:
    """Velocity, acceleration and jerk limits (linear and angular) and the node pause."""

    v_m_mps: float = 1.0  # linear speed limit [m/s]
    a_max_mps2: float = 1.5  # linear acceleration limit [m/s^2]
    j_max_mps3: float = 6.0  # linear jerk limit [m/s^3]
    v_i_radps: float = math.pi  # turning speed limit [rad/s]
    alpha_max_radps2: float = 2 * math.pi  # angular acceleration limit [rad/s^2]
    jerk_ang_radps3: float = 8 * math.pi  # angular jerk limit [rad/s^3]
    t_p_s: float = 0.2  # pause at every node [s]

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"RobotLimits.{f.name} must be a number, got {value!r}")
            value = float(value)
            if math.isnan(value):
                raise ValueError(f"RobotLimits.{f.name} must not be NaN")
            if f.name == "t_p_s":
                if not (math.isfinite(value) and value >= 0):
                    raise ValueError(f"RobotLimits.t_p_s must be a finite number >= 0 s, got {value!r}")
            elif f.name in ("v_m_mps", "v_i_radps"):
                if not (math.isfinite(value) and value > 0):
                    raise ValueError(f"RobotLimits.{f.name} must be a finite number > 0, got {value!r}")
            elif not value > 0:  # accelerations and jerks may be +inf (Eq. 33's idealisation)
                raise ValueError(f"RobotLimits.{f.name} must be > 0 (or inf), got {value!r}")
            object.__setattr__(self, f.name, value)

    @classmethod
    def unbounded(cls, **speeds: float) -> RobotLimits:
        """Infinite accelerations and jerks: the robot Eq. 33 assumes."""
        inf = math.inf
        return cls(a_max_mps2=inf, j_max_mps3=inf, alpha_max_radps2=inf, jerk_ang_radps3=inf, **speeds)

    def with_accelerations(self, a_max_mps2: float, alpha_max_radps2: float) -> RobotLimits:
        """A copy with other acceleration limits, keeping the time to reach them (a/j) fixed."""
        default = RobotLimits()
        lin = self if math.isfinite(self.j_max_mps3 / self.a_max_mps2) else default
        ang = self if math.isfinite(self.jerk_ang_radps3 / self.alpha_max_radps2) else default
        return replace(
            self,
            a_max_mps2=a_max_mps2,
            j_max_mps3=a_max_mps2 * lin.j_max_mps3 / lin.a_max_mps2,
            alpha_max_radps2=alpha_max_radps2,
            jerk_ang_radps3=alpha_max_radps2 * ang.jerk_ang_radps3 / ang.alpha_max_radps2,
        )

    def as_array(self) -> np.ndarray:
        """(v_m, a_max, j_max, v_i, alpha_max, jerk_ang, t_p) for compiled callers."""
        return np.array([getattr(self, f.name) for f in fields(self)], dtype=np.float64)

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def motion_time_s(self, length_m: float, nodes: int, turn_rad: float) -> float:
        """Eq. 33 without C(a): D / v_m + n * t_p + I / v_i."""
        return length_m / self.v_m_mps + nodes * self.t_p_s + turn_rad / self.v_i_radps

    def drive_time_s(self, length_m: float) -> float:
        """Rest-to-rest drive over `length_m` at these limits."""
        return rest_to_rest_duration_s(float(length_m), self.v_m_mps, self.a_max_mps2, self.j_max_mps3)

    def turn_time_s(self, angle_rad: float) -> float:
        """Rest-to-rest in-place turn through |angle_rad| at these limits (0 if negligible)."""
        return turn_duration_s(
            float(angle_rad), self.v_i_radps, self.alpha_max_radps2, self.jerk_ang_radps3
        )

    def executed_time_s(self, segment_lengths_m: np.ndarray, turns_rad: np.ndarray) -> float:
        """Exact duration of the pause / rotate / drive sequence (module docstring)."""
        lengths = np.ascontiguousarray(segment_lengths_m, dtype=np.float64)
        turns = np.ascontiguousarray(turns_rad, dtype=np.float64)
        return float(path_time_compiled(lengths, turns, self.as_array(), True))

    def path_time_s(self, segment_lengths_m: np.ndarray, turns_rad: np.ndarray, objective: str) -> float:
        """The time a planner with `objective` minimises: Eq. 33's or the executed one."""
        if check_objective(objective) == "executed":
            return self.executed_time_s(segment_lengths_m, turns_rad)
        lengths = np.asarray(segment_lengths_m, dtype=np.float64)
        turns = np.asarray(turns_rad, dtype=np.float64)
        return self.motion_time_s(float(lengths.sum()), len(lengths) + 1, float(turns.sum()))
