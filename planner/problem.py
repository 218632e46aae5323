"""The planning request (`Problem`) and answer (`Path`) types, and the checks a request must pass."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from planner.errors import (
    GoalBlocked,
    GoalOutOfBounds,
    InvalidProblem,
    StartBlocked,
    StartOutOfBounds,
)
from planner.geometry import Collision
from worlds.grid import Grid

DEFAULT_CLEARANCE_M = 0.25  # robot radius + safety margin of the simulated robot [m]


def _point(value, name: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in value)
    except (TypeError, ValueError) as exc:
        raise InvalidProblem(f"{name} must be a pair of numbers, got {value!r}") from exc
    if not (math.isfinite(x) and math.isfinite(y)):
        raise InvalidProblem(f"{name} must be finite, got ({x}, {y})")
    return (x, y)


@dataclass(frozen=True, eq=False)
class Problem:
    """Plan from `start` to `goal` (metres, world frame) on `grid` at clearance `clearance_m`.

    Construction validates the request and raises the matching typed error: a start or goal
    off the grid (`StartOutOfBounds`/`GoalOutOfBounds`), inside a grown obstacle
    (`StartBlocked`/`GoalBlocked`), or a clearance that is negative or not a number.
    """

    grid: Grid
    start: tuple[float, float]
    goal: tuple[float, float]
    clearance_m: float = DEFAULT_CLEARANCE_M
    _collision: Collision = field(init=False, repr=False)

    def __post_init__(self) -> None:
        c = self.clearance_m
        if not isinstance(c, (int, float)) or not math.isfinite(c) or c < 0:
            raise InvalidProblem(f"clearance must be a finite number >= 0 m, got {c!r}")
        if 2 * c >= min(self.grid.size_m):
            raise InvalidProblem(
                f"clearance {c} m leaves no room on a {self.grid.size_m[0]} x "
                f"{self.grid.size_m[1]} m map"
            )
        start = _point(self.start, "start")
        goal = _point(self.goal, "goal")
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "goal", goal)
        object.__setattr__(self, "clearance_m", float(c))
        w, h = self.grid.size_m
        for name, p, out_err in (("start", start, StartOutOfBounds), ("goal", goal, GoalOutOfBounds)):
            if not (0 <= p[0] <= w and 0 <= p[1] <= h):
                raise out_err(p, f"{name} ({p[0]:g}, {p[1]:g}) m is outside the {w:g} x {h:g} m grid")
        col = Collision(self.grid, self.clearance_m)
        object.__setattr__(self, "_collision", col)
        for name, p, err in (("start", start, StartBlocked), ("goal", goal, GoalBlocked)):
            if not col.points_valid(np.array([p]))[0]:
                i, j = self.grid.cell_of(*p)
                raise err(
                    f"{name} ({p[0]:g}, {p[1]:g}) m, cell ({i}, {j}), is blocked at clearance "
                    f"{self.clearance_m:g} m"
                )

    @classmethod
    def from_cells(
        cls,
        grid: Grid,
        start_ij: tuple[int, int],
        goal_ij: tuple[int, int],
        clearance_m: float = DEFAULT_CLEARANCE_M,
    ) -> Problem:
        """Problem between the centres of two 1-indexed cells."""
        for name, ij, err in (("start", start_ij, StartOutOfBounds), ("goal", goal_ij, GoalOutOfBounds)):
            i, j = int(ij[0]), int(ij[1])
            if not grid.in_bounds(i, j):
                raise err(
                    grid.cell_centre(i, j),
                    f"{name} cell ({i}, {j}) is outside the {grid.width} x {grid.height} grid",
                )
        return cls(grid, grid.cell_centre(*start_ij), grid.cell_centre(*goal_ij), clearance_m)

    @property
    def collision(self) -> Collision:
        """The exact kernel bound to this grid and clearance."""
        return self._collision

    @property
    def start_cell(self) -> tuple[int, int]:
        return self.grid.cell_of(*self.start)

    @property
    def goal_cell(self) -> tuple[int, int]:
        return self.grid.cell_of(*self.goal)


@dataclass(frozen=True, eq=False)
class Path:
    """Nodes from start to goal, both included, in metres: an (n, 2) float array."""

    waypoints: np.ndarray

    def __post_init__(self) -> None:
        w = np.array(self.waypoints, dtype=np.float64).reshape(-1, 2)
        if len(w) < 2:
            raise ValueError(f"a path needs at least 2 nodes (start and goal), got {len(w)}")
        w.setflags(write=False)
        object.__setattr__(self, "waypoints", w)

    @property
    def nodes(self) -> int:
        """Eq. 29: the node count, start and goal included."""
        return int(len(self.waypoints))

    @cached_property
    def segment_lengths_m(self) -> np.ndarray:
        return np.hypot(*np.diff(self.waypoints, axis=0).T)

    @property
    def length_m(self) -> float:
        """Eq. 28: total Euclidean length."""
        return float(self.segment_lengths_m.sum())

    @cached_property
    def headings_rad(self) -> np.ndarray:
        """atan2 heading of each segment."""
        d = np.diff(self.waypoints, axis=0)
        return np.arctan2(d[:, 1], d[:, 0])

    @cached_property
    def turns_rad(self) -> np.ndarray:
        """|heading change| at each interior node, wrapped to [0, pi] (replaces Eq. 31)."""
        return turn_angles(self.waypoints)

    @property
    def turn_rad(self) -> float:
        """Eq. 30: the sum of the turning angles."""
        return float(self.turns_rad.sum())

    def tolist(self) -> list[list[float]]:
        return self.waypoints.tolist()

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Path) and np.array_equal(self.waypoints, other.waypoints)

    __hash__ = None  # type: ignore[assignment]


def turn_angles(waypoints: np.ndarray) -> np.ndarray:
    """|heading change| at each interior node of a polyline, in [0, pi].

    Uses atan2 of cross and dot product of consecutive segments, which is the wrapped heading
    difference and stays defined on vertical segments (the paper's Eq. 31 does not).
    """
    d = np.diff(np.asarray(waypoints, dtype=np.float64), axis=0)
    if len(d) < 2:
        return np.zeros(0)
    u, v = d[:-1], d[1:]
    cross = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    dot = (u * v).sum(axis=1)
    return np.abs(np.arctan2(cross, dot))
