"""The paper's path metrics, Eq. 28-33, as DESIGN.md defines them."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from planner.problem import Path


@dataclass(frozen=True)
class MotionModel:
    """Eq. 33's robot: constant speed v_m, pause t_p at each node, in-place turns at v_i."""

    v_m_mps: float = 1.0  # linear speed [m/s]
    t_p_s: float = 0.2  # pause ("judgment time") at every node [s]
    v_i_radps: float = math.pi  # turning speed [rad/s]

    def __post_init__(self) -> None:
        for name in ("v_m_mps", "t_p_s", "v_i_radps"):
            value = getattr(self, name)
            ok = math.isfinite(value) and (value >= 0 if name == "t_p_s" else value > 0)
            if not ok:
                kind = "non-negative" if name == "t_p_s" else "positive"
                raise ValueError(f"{name} must be a finite {kind} number, got {value!r}")

    def motion_time_s(self, length_m: float, nodes: int, turn_rad: float) -> float:
        """Eq. 33 without C(a): D / v_m + n * t_p + I / v_i."""
        return length_m / self.v_m_mps + nodes * self.t_p_s + turn_rad / self.v_i_radps


@dataclass(frozen=True)
class Metrics:
    """The six numbers of DESIGN.md's `metrics` object, in its key order."""

    length_m: float  # Eq. 28
    nodes: int  # Eq. 29
    turn_rad: float  # Eq. 30 with atan2 turning angles
    planning_time_s: float  # Eq. 32, C(a): wall time of the planner call
    motion_time_s: float  # Eq. 33 without C(a)
    objective_s: float  # Eq. 33: motion_time_s + planning_time_s

    def to_dict(self) -> dict:
        return asdict(self)


def path_metrics(path: Path, planning_time_s: float, model: MotionModel | None = None) -> Metrics:
    """Eq. 28-33 of a path; `planning_time_s` is the measured wall time of its planner."""
    model = model or MotionModel()
    length, nodes, turn = path.length_m, path.nodes, path.turn_rad
    motion = model.motion_time_s(length, nodes, turn)
    return Metrics(
        length_m=length,
        nodes=nodes,
        turn_rad=turn,
        planning_time_s=float(planning_time_s),
        motion_time_s=motion,
        objective_s=motion + float(planning_time_s),
    )
