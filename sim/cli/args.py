"""The flags every planning subcommand takes (DESIGN.md's `apso plan` contract) and what they
resolve to: the world, the robot profile (its limits and default clearance), the start and goal
(cells, map-frame points, or a MovingAI scenario row), the `Problem`, and the plan.

Heavy modules (numba through the planner, scipy) are imported inside the functions, so
building the parser for `--help` stays cheap.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from planner.defaults import DEFAULT_CLEARANCE_M, OBJECTIVES
from planner.registry import algorithm_names
from sim.cli.types import cell, given, number, point

if TYPE_CHECKING:
    from controller.profile import RobotProfile
    from planner.base import Plan
    from planner.motion import RobotLimits
    from planner.problem import Problem
    from worlds.catalog import World
    from worlds.movingai import Scenario

clearance_type = number("clearance", at_least=0)
seed_type = number("seed", int, at_least=0)
# Beyond a kilometre a "cell" is no warehouse floor, and products with the map size overflow.
cell_size_type = number("cell size", above=0, at_most=1000)


def add_world_arguments(parser: argparse.ArgumentParser, *, positional: bool = False) -> None:
    """The world (shipped name or map file) and the optional cell size of a file map."""
    if positional:
        parser.add_argument("world", metavar="WORLD", type=given("WORLD"),
                            help="a shipped world or a .map / ROS .yaml file")
    else:
        parser.add_argument(
            "--world",
            type=given("--world"),
            default=None,
            metavar="NAME|FILE",
            help="a shipped world (see `apso worlds`) or a MovingAI .map / ROS map_server .yaml file "
            "(default: map1, or the map a --scen file names)",
        )
    parser.add_argument(
        "--cell-size",
        type=cell_size_type,
        default=None,
        metavar="M",
        help="cell size in metres for a map file (a ROS map is resampled to it, conservatively)",
    )


def add_plan_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of `apso plan`, shared by every subcommand that plans first."""
    add_world_arguments(parser)
    parser.add_argument(
        "--algorithm",
        type=given("--algorithm"),
        default="apso",
        metavar="NAME",
        help=f"planner: {', '.join(algorithm_names())} (default: apso)",
    )
    parser.add_argument(
        "--seed", type=seed_type, default=0, help="random seed; same seed, same path (default: 0)"
    )
    add_robot_argument(parser)
    parser.add_argument(
        "--clearance",
        type=clearance_type,
        default=None,
        metavar="M",
        help="robot radius + safety margin in metres; 0 = the paper's point robot "
        f"(default: the robot profile's footprint + margin, {DEFAULT_CLEARANCE_M:g} for the default robot)",
    )
    for flag in ("start", "goal"):
        parser.add_argument(
            f"--{flag}", type=cell(f"--{flag}"), metavar="i,j",
            help=f"{flag} cell, 1-indexed, i the column from the left, j the row from the bottom "
            "(default: the world's)",
        )
        parser.add_argument(
            f"--{flag}-m", type=point(f"--{flag}-m"), metavar="x,y",
            help=f"{flag} as an exact point in metres, in the map's frame (a ROS map's origin applied)",
        )
    parser.add_argument(
        "--scen", metavar="FILE", type=given("--scen"),
        help="MovingAI .scen file: take start and goal from its row --row (and the map it names)",
    )
    parser.add_argument(
        "--row", type=number("--row", int, at_least=0), metavar="N",
        help="scenario row, counted from 0 (the first line after 'version')",
    )
    parser.add_argument(
        "--objective", choices=OBJECTIVES, default="eq33",
        help="what the planner minimises: eq33 (the paper's Eq. 33, infinite acceleration) or "
        "executed (the time the robot really takes: rest-to-rest drives and turns) (default: eq33)",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def shipped_profile_names() -> list[str]:
    """The shipped robot profiles, listed without importing them (numba) for --help."""
    from importlib import resources

    return sorted(
        f.name[: -len(".toml")]
        for f in (resources.files("controller") / "profiles").iterdir()
        if f.name.endswith(".toml")
    )


def add_robot_argument(parser: argparse.ArgumentParser) -> None:
    """--robot NAME|FILE: the robot profile (controller.profile)."""
    parser.add_argument(
        "--robot",
        type=given("--robot"),
        default=None,
        metavar="NAME|FILE",
        help=f"robot profile: a shipped name ({', '.join(shipped_profile_names())}) or a .toml "
        "file; its limits time every prediction and its footprint + margin is the default "
        "clearance (default: apso_diff_drive)",
    )


def robot_from_args(args: argparse.Namespace) -> RobotProfile:
    """The profile of --robot (the default robot without it)."""
    from controller.profile import load_profile

    return load_profile(getattr(args, "robot", None))


def clearance_from_args(args: argparse.Namespace, profile: RobotProfile) -> float:
    """--clearance, or the profile's footprint + margin."""
    return profile.clearance_m if args.clearance is None else args.clearance


@dataclass(frozen=True)
class PlanRequest:
    """What `plan_from_args` resolved from the flags, and what it planned."""

    world: World
    problem: Problem
    plan: Plan
    seed: int
    scenario: Scenario | None = None

    @property
    def reference_length_m(self) -> float | None:
        """The scenario's published optimal length in metres (8-connected, point robot)."""
        if self.scenario is None:
            return None
        return self.scenario.optimal_length * self.problem.grid.cell_size_m


def _scenario(args: argparse.Namespace) -> Scenario | None:
    from worlds.errors import MapFormatError
    from worlds.movingai import load_scenarios

    if args.scen is None:
        if args.row is not None:
            raise ValueError("--row needs --scen FILE")
        return None
    if args.row is None:
        raise ValueError(f"--scen {args.scen} needs --row N (0-based)")
    path = Path(args.scen).expanduser()
    if path.is_dir():
        raise MapFormatError(f"scenario file {args.scen!r} is a directory")
    rows = load_scenarios(path)
    if args.row >= len(rows):
        raise ValueError(f"--row {args.row} is past the end of {args.scen} (rows 0..{len(rows) - 1})")
    for flag in ("start", "goal", "start_m", "goal_m"):
        if getattr(args, flag) is not None:
            raise ValueError(f"--scen gives the start and goal: drop --{flag.replace('_', '-')}")
    return rows[args.row]


def load_request_world(args: argparse.Namespace, scenario: Scenario | None) -> World:
    """The world of `--world` (default map1), or the map the scenario names next to its file."""
    from worlds.catalog import load_world

    if args.world is None and scenario is not None:
        world = load_world(str(Path(args.scen).expanduser().parent / scenario.map), args.cell_size)
    else:
        world = load_world("map1" if args.world is None else args.world, cell_size_m=args.cell_size)
    if scenario is not None and (world.grid.width, world.grid.height) != (scenario.width, scenario.height):
        raise ValueError(
            f"scenario {args.scen} row {args.row} is for a {scenario.width} x {scenario.height} map, "
            f"but {world.name} is {world.grid.width} x {world.grid.height}"
        )
    return world


def _endpoint(world: World, which: str, ij, xy, scenario_ij) -> tuple[float, float]:
    """The grid-frame point of --{which} (cell), --{which}-m (map-frame point) or the default."""
    from planner.errors import GoalOutOfBounds, StartOutOfBounds

    grid = world.grid
    if ij is not None and xy is not None:
        raise ValueError(f"give --{which} or --{which}-m, not both")
    if xy is not None:
        return tuple(float(v) for v in grid.from_frame(xy))
    default = world.start_cell if which == "start" else world.goal_cell
    ij = ij or scenario_ij or default
    if ij is None:
        raise ValueError(
            f"world {world.name!r} names no {which}: pass --start i,j and --goal i,j (or "
            f"--start-m/--goal-m x,y, or --scen FILE --row N); `apso map {world.path}` suggests pairs"
        )
    if not grid.in_bounds(*ij):
        err = StartOutOfBounds if which == "start" else GoalOutOfBounds
        raise err(
            grid.cell_centre(*ij),
            f"{which} cell ({ij[0]}, {ij[1]}) is outside the {grid.width} x {grid.height} grid "
            f"(cells 1..{grid.width}, 1..{grid.height})",
        )
    return grid.cell_centre(*ij)


def problem_from_args(
    args: argparse.Namespace, limits: RobotLimits | None = None
) -> tuple[World, Problem, Scenario | None]:
    """Load the world and build the problem, raising one clear error for any bad flag.

    `limits` default to the --robot profile's; the clearance to its footprint + margin.
    """
    from planner.problem import Problem

    profile = robot_from_args(args)
    scenario = _scenario(args)
    world = load_request_world(args, scenario)
    h = world.grid.height
    start = _endpoint(world, "start", args.start, args.start_m, scenario and scenario.start_cell(h))
    goal = _endpoint(world, "goal", args.goal, args.goal_m, scenario and scenario.goal_cell(h))
    problem = Problem(
        world.grid,
        start,
        goal,
        clearance_from_args(args, profile),
        limits=limits or profile.limits,
        objective=args.objective,
    )
    return world, problem, scenario


def plan_from_args(args: argparse.Namespace, limits: RobotLimits | None = None) -> PlanRequest:
    """Resolve the flags and plan; the algorithm name is checked before any map is loaded."""
    import numpy as np

    from planner.base import solve
    from planner.geometry.kernels import announce_compilation
    from planner.registry import make_planner

    planner = make_planner(args.algorithm)
    with announce_compilation(_say_compiling):
        world, problem, scenario = problem_from_args(args, limits)
        plan = solve(planner, problem, np.random.default_rng(args.seed))
    return PlanRequest(world, problem, plan, args.seed, scenario)


def _say_compiling() -> None:
    print(
        "apso: compiling the planning kernels once (the first run after an install or upgrade, "
        "a minute or two); later runs load them ahead of time",
        file=sys.stderr,
        flush=True,
    )


def plan_json(req: PlanRequest) -> dict:
    """DESIGN.md's `apso plan --json` object, key for key, poses in the map's frame."""
    grid = req.problem.grid
    out = {
        "world": req.world.name,
        "algorithm": req.plan.algorithm,
        "seed": req.seed,
        "clearance_m": req.problem.clearance_m,
        "cell_size_m": grid.cell_size_m,
        "frame": grid.frame,
        "origin_m": list(grid.origin_m),
        "start": grid.to_frame(req.problem.start).tolist(),
        "goal": grid.to_frame(req.problem.goal).tolist(),
        "path": grid.to_frame(req.plan.path.waypoints).tolist(),
        "metrics": req.plan.metrics.to_dict(),
    }
    if req.scenario is not None:
        out["reference_length_m"] = req.reference_length_m
    return out
