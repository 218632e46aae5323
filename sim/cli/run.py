"""`apso run`: plan (same flags as `apso plan`) or load a path (--path), time-parameterise,
execute headless, record, and optionally gate on the simulated vs predicted time.

Prints the plan JSON plus DESIGN.md's `execution` object; the text form puts Eq. 33's time, the
ruckig trajectory's and the simulated one side by side and says where they differ. With
--max-error the run fails with exit status 3 when they disagree by more than that.
"""

from __future__ import annotations

import argparse
import functools
import hashlib
import sys
from pathlib import Path as FsPath

from sim.cli.args import (
    add_plan_arguments,
    clearance_from_args,
    load_request_world,
    plan_from_args,
    plan_json,
    robot_from_args,
)
from sim.cli.output import CommandFailed
from sim.cli.plan import plan_text
from sim.cli.types import given, number, robot_limit

EXIT_GATE_FAILED = 3  # --max-error tripped: simulated and predicted times disagree
GATE_AGAINST = ("executed", "eq33")  # sim.validation.GATE_AGAINST, here without its imports
_percent = number("--max-error", at_least=0)
# Flags that choose what to plan; with --path the file gives the path, so they must stay unset.
_PLANNING_FLAGS = ("algorithm", "seed", "objective", "start", "goal", "start_m", "goal_m", "scen", "row")

EPILOG = f"""\
exit status:
  0  the run completed (and passed the gate, if --max-error was given)
  1  an error: bad flags or files, no path, an external path refused (its first invalid
     segment is named); or a run that collided or did not finish within the time limit
     or --wall-limit (the result is still printed, with execution.status and where the
     robot stopped)
  2  a usage error
  {EXIT_GATE_FAILED}  --max-error PCT: |simulated - predicted| / predicted exceeded PCT %; the
     result is printed as usual, with the per-node table (node, predicted and simulated
     arrival, lag) and execution.gate in the JSON

See docs/validation.md for robot profiles, external paths and the gate.
"""


def _world_stem(world) -> str:
    """The world's part of a recording name; a map file's also carries a digest of its path,
    so two files with the same stem (every ROS map is `map.yaml`) never share a recording."""
    if world.start_cell is not None and world.path.parent.name == "maps":  # a shipped world
        return world.name
    digest = hashlib.sha1(str(world.path).encode()).hexdigest()[:6]
    return f"{world.name}-{digest}"


def recording_name(world, algorithm: str, seed: int, robot: str | None = None) -> str:
    """`<world>_<algorithm>_seed<N>[_<robot>].rrd`; the robot only when it is not the default."""
    suffix = "" if robot is None else f"_{robot}"
    return f"{_world_stem(world)}_{algorithm}_seed{seed}{suffix}.rrd"


def external_recording_name(world, path_file: str, robot: str | None = None) -> str:
    """`<world>_external-<path file stem>[_<robot>].rrd`."""
    suffix = "" if robot is None else f"_{robot}"
    return f"{_world_stem(world)}_external-{FsPath(path_file).stem}{suffix}.rrd"


def register(sub) -> None:
    parser = sub.add_parser(
        "run",
        help="plan (or load a path), time it with ruckig, execute headless in PyBullet, record",
        description=(
            "Plan a path (same flags as `apso plan`) or load one (--path), time it with ruckig, "
            "drive the simulated differential-drive robot (--robot) along it headless in "
            "PyBullet, write a rerun recording and compare Eq. 33's motion time with the "
            "trajectory's and the simulated one; --max-error turns the comparison into a gate."
        ),
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_plan_arguments(parser)
    # None marks "not given", so --path can refuse planning flags; planning uses the defaults
    # the help states (apso, seed 0, eq33).
    parser.set_defaults(algorithm=None, seed=None, objective=None)
    parser.add_argument(
        "--path", metavar="FILE", type=given("--path"),
        help="execute this path instead of planning: CSV or JSON of (x, y), or a nav_msgs/Path "
        "YAML/JSON (what `apso plan --out` writes), in the map's frame; checked exactly at the "
        "clearance first",
    )
    parser.add_argument(
        "--rrd", metavar="FILE", type=given("--rrd"),
        help="recording file (default: runs/<world>_<algorithm>_seed<N>[_<robot>].rrd)",
    )
    parser.add_argument("--no-rrd", action="store_true", help="do not write a recording")
    parser.add_argument(
        "--a-max",
        type=robot_limit("--a-max", "a_max_mps2"),
        default=None,
        metavar="M/S2",
        help="linear acceleration limit (default: the robot profile's, 1.5 for the default robot; "
        "jerk scales with it; at least 0.0015; inf allowed)",
    )
    parser.add_argument(
        "--alpha-max",
        type=robot_limit("--alpha-max", "alpha_max_radps2"),
        default=None,
        metavar="RAD/S2",
        help="angular acceleration limit (default: the robot profile's, 2 pi for the default "
        "robot; jerk scales; at least 0.00628; inf allowed)",
    )
    parser.add_argument(
        "--wall-limit",
        type=number("--wall-limit", above=0),
        default=None,
        metavar="S",
        help="wall-clock seconds the physics run may take before it ends as a timeout (default: its "
        "simulated-time limit, 1.5 x the trajectory + 10 s, plus 300, at most 3600)",
    )
    parser.add_argument(
        "--max-error",
        type=_percent,
        default=None,
        metavar="PCT",
        help=f"validation gate: exit with status {EXIT_GATE_FAILED} when |simulated - predicted| / "
        "predicted exceeds PCT %% (default: off)",
    )
    parser.add_argument(
        "--gate-against",
        choices=GATE_AGAINST,
        default="executed",
        help="the prediction the gate compares with: executed (the trajectory's duration = the "
        "closed-form executed time) or eq33 (Eq. 33, infinite acceleration) (default: executed)",
    )
    parser.set_defaults(func=run_json, human=run_text)


def _limits(args: argparse.Namespace, profile):
    lim = profile.limits
    if args.a_max is None and args.alpha_max is None:
        return lim
    a = lim.a_max_mps2 if args.a_max is None else args.a_max
    alpha = lim.alpha_max_radps2 if args.alpha_max is None else args.alpha_max
    from controller.bounds import check_limits

    return check_limits(lim.with_accelerations(a, alpha), "--a-max / --alpha-max")


def _external(args: argparse.Namespace, profile, limits):
    """(world, plan, plan JSON) of --path: the file's path, checked at the clearance."""
    from planner.pathfile import read_path
    from sim.validation import external_plan

    given = [f"--{f.replace('_', '-')}" for f in _PLANNING_FLAGS if getattr(args, f) is not None]
    if given:
        raise ValueError(f"--path gives the path: drop {', '.join(given)}")
    world = load_request_world(args, None)
    grid = world.grid
    clearance = clearance_from_args(args, profile)
    plan = external_plan(grid, read_path(args.path, grid), clearance, limits)
    path = plan.path.waypoints
    out = {
        "world": world.name,
        "algorithm": plan.algorithm,
        "seed": None,
        "clearance_m": clearance,
        "cell_size_m": grid.cell_size_m,
        "frame": grid.frame,
        "origin_m": list(grid.origin_m),
        "start": grid.to_frame(path[0]).tolist(),
        "goal": grid.to_frame(path[-1]).tolist(),
        "path": grid.to_frame(path).tolist(),
        "metrics": plan.metrics.to_dict(),
        "path_file": str(args.path),
    }
    return world, plan, out


def run_json(args: argparse.Namespace) -> dict:
    from controller.profile import DEFAULT_PROFILE
    from sim.execute import ExecutionConfig
    from sim.validation import run_plan

    profile = robot_from_args(args)
    limits = _limits(args, profile)
    robot_tag = None if profile.name == DEFAULT_PROFILE else profile.name
    if args.path is not None:
        world, plan, out = _external(args, profile, limits)
        default_rrd = external_recording_name(world, args.path, robot_tag)
        rec_id = f"{world.name}-external-{profile.name}"
        props = {"world_file": str(world.path), "path_file": str(args.path)}
    else:
        args.algorithm = args.algorithm or "apso"
        args.seed = 0 if args.seed is None else args.seed
        args.objective = args.objective or "eq33"
        req = plan_from_args(args, limits)
        world, plan, out = req.world, req.plan, plan_json(req)
        default_rrd = recording_name(world, plan.algorithm, req.seed, robot_tag)
        rec_id = f"{world.name}-{plan.algorithm}-seed{req.seed}"
        props = {"world_file": str(world.path), "seed": req.seed, "objective": req.problem.objective}
        args.human = functools.partial(run_text, objective=req.problem.objective)
        if req.scenario is not None:
            props.update(scenario=str(args.scen), scenario_row=args.row)
    note = profile.wheel_speed_shortfall  # said once: in the error line, or as a note after a good run
    rrd = None if args.no_rrd else (args.rrd or str(FsPath("runs") / default_rrd))
    result = run_plan(
        world.name,
        world.grid,
        plan,
        profile,
        limits=limits,
        clearance_m=out["clearance_m"],
        max_error_pct=args.max_error,
        against=args.gate_against,
        rrd=rrd,
        recording_id=rec_id,
        properties=props,
        config=None if args.wall_limit is None else ExecutionConfig(wall_limit_s=args.wall_limit),
        fork_recording=True,  # rerun's import on the other core, during the run (sim/pipeline.py)
    )
    execution = dict(result.run.report)
    execution["robot"] = profile.to_dict()
    if args.max_error is not None:
        execution["gate"] = result.gate_dict()
    out["execution"] = execution
    why = f" (note: {note})" if note else ""
    if result.status != "ok":
        raise CommandFailed(
            out, 1, f"error: the run ended with {result.status}: {execution.get('message') or ''}".strip()
            + why,
        )
    if result.passed is False:
        raise CommandFailed(
            out,
            EXIT_GATE_FAILED,
            f"validation gate failed: simulated {result.simulated_s:.3f} s vs {result.against} "
            f"{result.predicted_s:.3f} s, |error| {result.error_pct:.2f} % > {args.max_error:g} %{why}",
        )
    if note:
        print(f"apso run: note: {note}", file=sys.stderr)
    return out


def run_text(result: dict, objective: str = "eq33") -> str:
    from sim.run_report import execution_text
    from sim.validation import node_table

    e = result["execution"]
    robot = e.get("robot")
    head = plan_text(result if result["seed"] is not None else {**result, "seed": "-"}, objective)
    if "path_file" in result:
        head += f"\n  path file: {result['path_file']}"
    if robot is not None:
        head += f"\n  robot: {robot['name']}" + (f" ({robot['file']})" if robot.get("file") else "")
    text = head + "\n" + execution_text(e)
    if "gate" in e:  # the table above compares with the trajectory already
        text += "\n" + node_table(e["gate"], nodes=e["gate"]["against"] != "executed")
    return text
