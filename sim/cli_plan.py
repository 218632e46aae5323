"""`apso worlds` and `apso plan`: list the shipped maps; plan one path and print its metrics.

`add_plan_arguments` and `plan_from_args` are shared with the subcommands that plan first
(`apso run`), so every one of them takes the same flags and reports the same errors.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import numpy as np

from planner.base import Plan, solve
from planner.problem import DEFAULT_CLEARANCE_M, Problem
from planner.registry import algorithm_names, make_planner
from sim.cli_types import number
from worlds.catalog import World, list_worlds, load_world


@dataclass(frozen=True)
class PlanRequest:
    """What `plan_from_args` resolved from the flags, and what it planned."""

    world: World
    problem: Problem
    plan: Plan
    seed: int


def _cell(text: str) -> tuple[int, int]:
    try:
        i, j = (int(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a cell 'i,j' of two integers, got {text!r}") from None
    return (i, j)


_clearance = number("clearance", at_least=0)
_seed = number("seed", int, at_least=0)


def add_plan_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags every planning subcommand takes (DESIGN.md's `apso plan` contract)."""
    parser.add_argument(
        "--world",
        default="map1",
        metavar="NAME|FILE",
        help="a shipped world (see `apso worlds`) or a MovingAI .map / ROS .yaml file (default: map1)",
    )
    parser.add_argument(
        "--algorithm",
        default="apso",
        metavar="NAME",
        help=f"planner: {', '.join(algorithm_names())} (default: apso)",
    )
    parser.add_argument(
        "--seed", type=_seed, default=0, help="random seed; same seed, same path (default: 0)"
    )
    parser.add_argument(
        "--clearance",
        type=_clearance,
        default=DEFAULT_CLEARANCE_M,
        metavar="M",
        help="robot radius + safety margin in metres; 0 = the paper's point robot "
        f"(default: {DEFAULT_CLEARANCE_M})",
    )
    for flag in ("start", "goal"):
        parser.add_argument(
            f"--{flag}", type=_cell, metavar="i,j", help=f"{flag} cell, 1-indexed (default: the world's)"
        )
    parser.add_argument(
        "--cell-size",
        type=number("cell size", above=0),
        default=None,
        metavar="M",
        help="cell size in metres for a map file (a ROS map is resampled to it, conservatively)",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def plan_from_args(args: argparse.Namespace) -> PlanRequest:
    """Load the world, build the problem and plan, raising a clear error for any bad flag."""
    planner = make_planner(args.algorithm)
    world = load_world(args.world, cell_size_m=args.cell_size)
    start = args.start or world.start_cell
    goal = args.goal or world.goal_cell
    if start is None or goal is None:
        raise ValueError(f"world {args.world!r} names no start/goal: pass --start i,j and --goal i,j")
    problem = Problem.from_cells(world.grid, start, goal, args.clearance)
    plan = solve(planner, problem, np.random.default_rng(args.seed))
    return PlanRequest(world, problem, plan, args.seed)


def plan_json(req: PlanRequest) -> dict:
    """DESIGN.md's `apso plan --json` object, key for key."""
    return {
        "world": req.world.name,
        "algorithm": req.plan.algorithm,
        "seed": req.seed,
        "clearance_m": req.problem.clearance_m,
        "cell_size_m": req.problem.grid.cell_size_m,
        "start": list(req.problem.start),
        "goal": list(req.problem.goal),
        "path": req.plan.path.tolist(),
        "metrics": req.plan.metrics.to_dict(),
    }


def plan_text(result: dict) -> str:
    m = result["metrics"]
    lines = [
        f"{result['algorithm']} on {result['world']} (seed {result['seed']}, clearance "
        f"{result['clearance_m']:g} m): {m['nodes']} nodes",
        f"  path length    {m['length_m']:9.3f} m      (Eq. 28)",
        f"  turning        {m['turn_rad']:9.3f} rad    (Eq. 30)",
        f"  planning time  {m['planning_time_s']:9.4f} s      (Eq. 32)",
        f"  motion time    {m['motion_time_s']:9.3f} s      (Eq. 33 without planning)",
        f"  objective      {m['objective_s']:9.3f} s      (Eq. 33)",
        "  nodes: " + " ".join(f"({x:.3f}, {y:.3f})" for x, y in result["path"]),
    ]
    return "\n".join(lines)


def worlds_json(_args: argparse.Namespace) -> dict:
    out = []
    for w in list_worlds():
        out.append(
            {
                "name": w.name,
                "path": str(w.path),
                "width": w.grid.width,
                "height": w.grid.height,
                "cell_size_m": w.grid.cell_size_m,
                "start": list(w.start_cell),
                "goal": list(w.goal_cell),
                "blocked_cells": w.grid.blocked_cells,
                "coverage": w.grid.coverage,
            }
        )
    return {"worlds": out}


def worlds_text(result: dict) -> str:
    rows = [f"{'name':8} {'size':>7} {'blocked':>8} {'coverage':>9}  start -> goal  file"]
    for w in result["worlds"]:
        rows.append(
            f"{w['name']:8} {w['width']:>3}x{w['height']:<3} {w['blocked_cells']:>8} "
            f"{100 * w['coverage']:8.2f}%  {tuple(w['start'])} -> {tuple(w['goal'])}  {w['path']}"
        )
    return "\n".join(rows)


def register(sub) -> None:
    p = sub.add_parser("worlds", help="list the shipped worlds", description="List the shipped worlds.")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=worlds_json, human=worlds_text)

    p = sub.add_parser(
        "plan",
        help="plan a path and print its Eq. 28-33 metrics",
        description=(
            "Plan a path on a world with one algorithm and report its metrics: length (Eq. 28), "
            "nodes (Eq. 29), turning (Eq. 30), planning time (Eq. 32), motion time and "
            "objective (Eq. 33). Coordinates are metres in the world frame."
        ),
    )
    add_plan_arguments(p)
    p.set_defaults(func=lambda a: plan_json(plan_from_args(a)), human=plan_text)
