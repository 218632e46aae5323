"""Typed planning failures (after Nav2's planner exceptions): one class per way a request fails."""

from __future__ import annotations


class PlanningError(Exception):
    """Base of every failure a planner or a problem definition raises."""


class InvalidProblem(PlanningError, ValueError):
    """A parameter of the request is not a usable number (negative, NaN, ...)."""


class OutOfBounds(PlanningError):
    """Start or goal lies outside the grid (or closer to its border than the clearance)."""

    def __init__(self, which: str, point: tuple[float, float], message: str) -> None:
        super().__init__(message)
        self.which = which
        self.point = point


class StartOutOfBounds(OutOfBounds):
    def __init__(self, point: tuple[float, float], message: str) -> None:
        super().__init__("start", point, message)


class GoalOutOfBounds(OutOfBounds):
    def __init__(self, point: tuple[float, float], message: str) -> None:
        super().__init__("goal", point, message)


class StartBlocked(PlanningError):
    """The start is inside a (clearance-grown) obstacle."""


class GoalBlocked(PlanningError):
    """The goal is inside a (clearance-grown) obstacle."""


class NoPathFound(PlanningError):
    """Start and goal are both free but no valid path connects them."""


class PlannerTimedOut(PlanningError):
    """The planner used its whole time or iteration budget without a path."""


class InvalidPath(PlanningError):
    """A planner returned a path that fails the exact geometry check (a bug, never expected)."""
