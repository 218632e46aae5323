"""`RobotLimits`: the kinematic limits that turn a path into a timed motion.

Eq. 33 models the robot with three numbers (v_m, t_p, v_i) and infinite acceleration. A real
wheeled robot also has acceleration and jerk limits, linear and angular; ruckig uses all of
them. The defaults are those of a small warehouse robot (a ~15 kg differential-drive base with
a 0.3 m track):

    v_m       1.0 m/s          cruise speed, Eq. 33's v_m
    a_max     1.5 m/s^2        well below the ~5 m/s^2 at which rubber wheels (mu ~ 0.5-1) slip
    j_max     6.0 m/s^3        a_max reached in 0.25 s
    v_i       pi rad/s         in-place turning speed, Eq. 33's v_i
    alpha_max 2 pi rad/s^2     omega_max reached in 0.5 s
    jerk_ang  8 pi rad/s^3     alpha_max reached in 0.25 s
    t_p       0.2 s            pause ("judgment time") at every node, Eq. 33's t_p

`RobotLimits.unbounded()` sets the four acceleration and jerk limits to +inf: ruckig then
plans constant-speed (first-order) profiles and a path takes exactly Eq. 33's motion time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

from planner.metrics import MotionModel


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

    @classmethod
    def from_motion_model(cls, model: MotionModel, **limits: float) -> RobotLimits:
        """Limits with Eq. 33's speeds and pause taken from `model`."""
        return cls(v_m_mps=model.v_m_mps, v_i_radps=model.v_i_radps, t_p_s=model.t_p_s, **limits)

    def motion_model(self) -> MotionModel:
        """The Eq. 33 model with these speeds and pause."""
        return MotionModel(v_m_mps=self.v_m_mps, t_p_s=self.t_p_s, v_i_radps=self.v_i_radps)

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
