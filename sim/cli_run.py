"""`apso run`: plan (same flags as `apso plan`), time-parameterise, execute headless, record.

Prints the plan JSON plus DESIGN.md's `execution` object; the text form puts Eq. 33's time, the
ruckig trajectory's and the simulated one side by side and says where they differ.
"""

from __future__ import annotations

import argparse
from pathlib import Path as FsPath

from controller.limits import RobotLimits
from sim.cli_plan import add_plan_arguments, plan_from_args, plan_json, plan_text
from sim.cli_types import number
from sim.pipeline import run_path
from sim.run_report import execution_text

_positive = number("acceleration limit", above=0, allow_inf=True)


def register(sub) -> None:
    parser = sub.add_parser(
        "run",
        help="plan, time-parameterise with ruckig, execute headless in PyBullet, record to rerun",
        description=(
            "Plan a path (same flags as `apso plan`), time it with ruckig, drive the simulated "
            "differential-drive robot along it headless in PyBullet, write a rerun recording and "
            "compare Eq. 33's motion time with the trajectory's and the simulated one."
        ),
    )
    add_plan_arguments(parser)
    parser.add_argument(
        "--rrd", metavar="FILE", help="recording file (default: runs/<world>_<algorithm>_seed<N>.rrd)"
    )
    parser.add_argument("--no-rrd", action="store_true", help="do not write a recording")
    d = RobotLimits()
    parser.add_argument(
        "--a-max",
        type=_positive,
        default=d.a_max_mps2,
        metavar="M/S2",
        help=f"linear acceleration limit (default: {d.a_max_mps2:g}; jerk scales with it)",
    )
    parser.add_argument(
        "--alpha-max",
        type=_positive,
        default=d.alpha_max_radps2,
        metavar="RAD/S2",
        help=f"angular acceleration limit (default: {d.alpha_max_radps2:g}; jerk scales)",
    )
    parser.set_defaults(func=run_json, human=run_text)


def run_json(args: argparse.Namespace) -> dict:
    req = plan_from_args(args)
    out = plan_json(req)
    if args.no_rrd:
        rrd = None
    else:
        rrd = args.rrd or str(FsPath("runs") / f"{req.world.name}_{req.plan.algorithm}_seed{req.seed}.rrd")
    limits = RobotLimits().with_accelerations(args.a_max, args.alpha_max)
    result = run_path(
        req.problem.grid,
        req.plan.path,
        limits,
        rrd=rrd,
        recording_id=f"{req.world.name}-{req.plan.algorithm}-seed{req.seed}",
    )
    out["execution"] = result.report
    return out


def run_text(result: dict) -> str:
    return plan_text(result) + "\n" + execution_text(result["execution"])
