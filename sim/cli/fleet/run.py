"""`apso fleet run`: plan a MAPF scenario (or load a plan), coordinate it with the ADG, predict
the makespan, execute it with N robots in one PyBullet world, record, and gate.

JSON: the plan summary (`solved, agents, solver, model, planning_time_s, makespan_steps,
sum_of_costs_steps, lower_bound_steps`), then `predicted` {makespan_s, arrival_s, ...},
`execution` {status, simulated_makespan_s, arrival_s, contacts_robot_robot,
contacts_robot_world, deadlock, waits_s, ...}, `prediction_error`, `naive` (the predictions
users get today and their errors), `faults`, `coordination`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from sim.cli.fleet.flags import (
    add_delay_span_argument,
    add_fleet_robot_argument,
    add_refine_argument,
    add_tick_argument,
)
from sim.cli.output import CommandFailed
from sim.cli.types import number

EXIT_FAILED = 1
EXIT_GATE_FAILED = 3
_percent = number("--max-error", at_least=0)

EPILOG = f"""\
exit status:
  0  every robot arrived with no contact (and the gate passed, if --max-error was given)
  1  an error (bad flags or files, an unsolved plan, a plan with a rotation cycle), or a run
     with a contact, a deadlock or a timeout (the report is still printed)
  2  a usage error
  {EXIT_GATE_FAILED}  --max-error PCT: |predicted - simulated| / simulated makespan exceeded PCT %

What is guaranteed and what is predicted: docs/fleet.md.
"""


def _int(what: str, low: int):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what} must be an integer, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"{what} must be >= {low}, got {value}")
        return value

    return parse


def _slow(text: str) -> tuple[int, float]:
    try:
        r, f = text.split(":")
        robot, factor = int(r), float(f)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--slow must be ROBOT:FACTOR (e.g. 3:0.5), got {text!r}"
        ) from None
    if robot < 0 or not (0 < factor <= 1):
        raise argparse.ArgumentTypeError(f"--slow needs a robot >= 0 and a factor in (0, 1], got {text!r}")
    return (robot, factor)


def register(sub) -> None:
    parser = sub.add_parser(
        "run",
        help="plan (or load a plan), coordinate with the ADG, predict, execute N robots in PyBullet",
        description=(
            "Plan the first N agents of a MovingAI scenario (or load a plan with --plan), build the "
            "Action Dependency Graph, predict every robot's arrival and the makespan without physics, "
            "execute the fleet headless in one PyBullet world (dependencies released from measured "
            "progress), and report contacts, waits, deadlocks and the prediction's error."
        ),
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--scen",
        metavar="FILE",
        help="MovingAI .scen file; its map is read from beside it unless --map is given",
    )
    parser.add_argument(
        "--map", metavar="FILE", help="the MovingAI .map file (default: the one the scenario names)"
    )
    parser.add_argument(
        "--agents", type=_int("--agents", 1), metavar="N", help="the first N rows are the robots"
    )
    parser.add_argument(
        "--plan",
        metavar="FILE",
        help="execute this plan (apso fleet plan --json) instead of "
        "planning; needs --map or --scen for the map",
    )
    parser.add_argument("--solver", choices=("lacam", "pibt", "cbs"), default="lacam",
                        help="MAPF solver, as in apso fleet plan, always with its --no-cycles (lacam, "
                        "pibt): no robots round a rotation cycle, which the ADG cannot execute; cbs "
                        "has no such option, and its plans with a cycle are refused (default: lacam)")
    add_refine_argument(parser, _int("--refine-iterations", 0))
    add_tick_argument(parser)
    parser.add_argument(
        "--model", default="grid", choices=("grid", "rotations"), help="MAPF model (default: grid)"
    )
    parser.add_argument(
        "--time-limit",
        type=number("--time-limit", above=0),
        default=10.0,
        metavar="S",
        help="planning budget [s] (default: 10)",
    )
    parser.add_argument(
        "--seed", type=_int("--seed", 0), default=0, help="seed of the solver and the faults"
    )
    add_fleet_robot_argument(parser)
    parser.add_argument(
        "--delays",
        type=_int("--delays", 0),
        default=0,
        metavar="K",
        help="K random robots stall once each (default: 0)",
    )
    add_delay_span_argument(parser)
    parser.add_argument(
        "--slow",
        type=_slow,
        default=None,
        metavar="ROBOT:FACTOR",
        help="one robot runs with every speed/acceleration/jerk limit times FACTOR",
    )
    parser.add_argument(
        "--time-step",
        type=number("--time-step", above=0),
        default=None,
        metavar="S",
        help="physics step [s] (default: 1/120)",
    )
    parser.add_argument(
        "--control-hz",
        type=number("--control-hz", above=0),
        default=None,
        metavar="HZ",
        help="follower rate [Hz] (default: 60)",
    )
    parser.add_argument(
        "--rrd", metavar="FILE", help="recording file (default: runs/fleet_<scen>_n<N>_seed<S>.rrd)"
    )
    parser.add_argument("--no-rrd", action="store_true", help="do not write a recording")
    parser.add_argument(
        "--max-error",
        type=_percent,
        default=None,
        metavar="PCT",
        help=f"exit {EXIT_GATE_FAILED} when the makespan prediction is off by more than PCT %%",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    parser.set_defaults(func=run_json, human=run_text)


def _scenario_problem(args):
    from planner.mapf import MapfProblem
    from worlds.movingai import load_movingai_map, load_scenarios

    if args.scen is None and args.map is None:
        raise ValueError("give --scen FILE (and --agents N), or --plan FILE with --map FILE")
    rows = None
    map_file = Path(args.map) if args.map else None
    if args.scen is not None:
        scen = Path(args.scen)
        if not scen.is_file():
            raise ValueError(f"--scen {args.scen!r} is not a readable file")
        rows = load_scenarios(scen)
        if map_file is None:
            map_file = scen.parent / rows[0].map if rows else None
    if map_file is None or not map_file.is_file():
        raise ValueError(f"map file {str(map_file)!r} not found (give --map FILE)")
    grid = load_movingai_map(map_file)
    problem = None
    if rows is not None and args.agents is not None:
        if args.agents > len(rows):
            raise ValueError(f"--agents {args.agents} exceeds the {len(rows)} rows of {args.scen}")
        sel = rows[: args.agents]
        problem = MapfProblem(
            grid, [s.start_cell(grid.height) for s in sel], [s.goal_cell(grid.height) for s in sel]
        )
    return map_file, grid, problem


def _solve(args, map_file) -> dict:
    """Plan exactly as `apso fleet plan` does (its command, on the same flags)."""
    from sim.cli.fleet.plan import plan_command

    plan_args = argparse.Namespace(
        solver=args.solver, model=args.model, seed=args.seed, time_limit=args.time_limit,
        refine_iterations=args.refine_iterations, tick=args.tick, robot=args.robot, scen=args.scen,
        agents=args.agents, world=str(map_file), cell_size=None, tasks=None, out=None,
        no_cycles=args.solver != "cbs",  # the ADG cannot execute a rotation cycle
    )
    return plan_command(plan_args)


def run_json(args: argparse.Namespace) -> dict:
    from dataclasses import replace

    import numpy as np

    from controller.profile import load_profile
    from sim.fleet.execute import FleetConfig
    from sim.fleet.run import Faults, check_paths_on_grid, read_plan_file, run_fleet

    profile = load_profile(args.robot)
    map_file, grid, problem = _scenario_problem(args)
    if args.plan is not None:
        plan = read_plan_file(args.plan)
        paths = plan["paths"]
        check_paths_on_grid(grid, paths)
        if args.agents is not None and args.agents != len(paths):
            raise ValueError(f"--agents {args.agents} but the plan has {len(paths)} agents")
    else:
        if problem is None:
            raise ValueError("give --agents N with --scen (the first N rows are the robots)")
        plan = _solve(args, map_file)
        paths = np.asarray(plan["paths"], dtype=np.int64)
    config = FleetConfig()
    if args.time_step is not None:
        config = replace(config, time_step_s=args.time_step)
    if args.control_hz is not None:
        config = replace(config, control_hz=args.control_hz)
    faults = Faults(args.delays, args.delay_s, args.seed, args.slow)
    stem = Path(args.scen).stem if args.scen else Path(map_file).stem
    rrd = (
        None
        if args.no_rrd
        else (args.rrd or str(Path("runs") / f"fleet_{stem}_n{len(paths)}_seed{args.seed}.rrd"))
    )
    props = {
        "map": str(map_file),
        "scen": args.scen,
        "agents": len(paths),
        "seed": args.seed,
        "delays": args.delays,
    }
    summary = {k: v for k, v in plan.items() if k != "paths"}
    summary.update(world=str(map_file), scen=args.scen, seed=args.seed)
    run = run_fleet(
        grid, paths, profile, plan_summary=summary, faults=faults, config=config, rrd=rrd, properties=props
    )
    out = run.report
    ex = out["execution"]
    if ex["status"] != "ok":
        raise CommandFailed(
            out,
            EXIT_FAILED,
            f"fleet run {ex['status']}: {ex['contacts_robot_robot']} robot-robot "
            f"and {ex['contacts_robot_world']} robot-world contacts, unfinished {ex['unfinished'][:10]}",
        )
    err = out["prediction_error"]["makespan_pct"]
    if args.max_error is not None:
        out["gate"] = {
            "max_error_pct": args.max_error,
            "makespan_error_pct": err,
            "passed": err is not None and abs(err) <= args.max_error,
        }
        if not out["gate"]["passed"]:
            raise CommandFailed(
                out,
                EXIT_GATE_FAILED,
                f"makespan prediction off by {err:.2f} % (> --max-error {args.max_error:g} %)",
            )
    return out


def run_text(out: dict) -> str:
    if "execution" not in out:  # the planning failed: what apso fleet plan prints
        from sim.cli.fleet.plan import plan_text

        return plan_text(out)
    ex, pr, pe = out["execution"], out["predicted"], out["prediction_error"]
    sim = ex["simulated_makespan_s"] if ex["simulated_makespan_s"] is not None else float("nan")
    lines = [
        f"fleet of {out['agents']} robots ({out.get('solver')}, {out.get('model')} model, "
        f"{out.get('makespan_steps')} steps)",
        f"  predicted makespan  {pr['makespan_s']:.3f} s  (sum of arrivals {pr['sum_of_arrivals_s']:.1f} s)",
        f"  simulated makespan  {sim:.3f} s"
        f"  status {ex['status']}",
    ]
    if pe["makespan_pct"] is not None:
        a = pe["arrival_s"]
        lines.append(
            f"  prediction error    {pe['makespan_pct']:+.2f} % makespan, arrival |error| p95 "
            f"{a['p95']:.3f} s, max {a['max']:.3f} s"
        )
    for name, nv in out["naive"].items():
        e = nv["makespan_error_pct"]
        lines.append(
            f"  naive {name:<16} {nv['makespan_s']:9.3f} s" + ("" if e is None else f"  ({e:+.1f} %)")
        )
    lines.append(
        f"  contacts robot-robot {ex['contacts_robot_robot']}, robot-world {ex['contacts_robot_world']}, "
        f"deadlock {ex['deadlock']}, total wait {ex['total_wait_s']:.1f} s"
    )
    for rp in pe["repredictions"]:
        e = rp["error_pct"]
        lines.append(
            f"  stall of robot {rp['robot']} at {rp['t_s']:.1f} s for {rp['stall_s']:.1f} s: "
            f"re-predicted {rp['predicted_makespan_s']:.2f} s" + ("" if e is None else f" ({e:+.2f} %)")
        )
    lines.append(f"  real-time factor {ex['real_time_factor']:.2f} (wall {ex['wall_time_s']:.1f} s)")
    if ex.get("rrd"):
        lines.append(f"  recording {ex['rrd']}")
    return "\n".join(lines)


__all__ = ["register", "run_json", "run_text"]
