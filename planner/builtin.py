"""Registers the planners that ship with the package under their CLI names."""

from __future__ import annotations

from planner.apso import APSO, APSOParams
from planner.astar import AStar
from planner.optimal import Optimal, ShortestLength
from planner.registry import register
from planner.sampling import PRM, RRT, BiRRT
from planner.thetastar import ThetaStar

# One line per planner, in the order the CLI lists them.
register("astar", AStar)
register("apso", APSO)
register("apso_length", lambda: APSO(APSOParams(fitness="length"), name="apso_length"))
register("prm", lambda: PRM())
register("rrt", lambda: RRT())
register("birrt", lambda: BiRRT())
register("thetastar", ThetaStar)
register("optimal", Optimal)
register("optimal_length", ShortestLength)
