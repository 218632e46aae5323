"""Registers the planners that ship with the package under their CLI names."""

from __future__ import annotations

from planner.apso import APSO, APSOParams
from planner.astar import AStar
from planner.registry import register

# One line per planner, in the order the CLI lists them.
register("astar", AStar)
register("apso", APSO)
register("apso_length", lambda: APSO(APSOParams(fitness="length"), name="apso_length"))
