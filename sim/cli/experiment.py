"""`apso experiment`: run a (world or scenario row) x algorithm x seed batch to a results file,
and report it.

    apso experiment --worlds A,B --algorithms X,Y --seeds N --out FILE
                    [--start i,j --goal i,j | --start-m x,y --goal-m x,y | --scen FILE --rows A:B]
                    [--cell-size M] [--clearance M] [--objective eq33|executed]
                    [--execute [--rrd-dir DIR] [--time-limit S] [--wall-limit S]]
                    [--limits A_MAX,ALPHA_MAX]
                    [--executor local|ray] [--address ADDR] [--workers N]
                    [--start-method auto|fork|spawn] [--report DIR] [--json]
    apso experiment report FILE [--report DIR] [--no-figures] [--json]

The first form runs what FILE does not hold yet (a killed run resumes) and, with --report,
writes the report too; the second only reports (with the physics tables when rows have an
execution).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import sim.cli.batchargs as ba
from planner.defaults import DEFAULT_CLEARANCE_M, OBJECTIVES
from sim.batch.bounds import MAX_RUNS, MAX_SEEDS
from sim.cli.args import (
    add_robot_argument,
    cell_size_type,
    clearance_from_args,
    clearance_type,
    robot_from_args,
)
from sim.cli.types import acceleration_pair, cell, given, names, number, point

COMMAND = "apso experiment"


def rows_slice(text: str) -> tuple[int | None, int | None]:
    """'A:B' (either end may be left out, negatives count from the end) or 'N' (row N alone)."""
    try:
        if ":" not in text:
            n = int(text)
            return (n, n + 1 if n != -1 else None)
        a, b = text.split(":")
        return (int(a) if a.strip() else None, int(b) if b.strip() else None)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--rows must be A:B (0-based, Python slice semantics, e.g. 0:10, 5:, :20) or N, got {text!r}"
        ) from None


# 'A_MAX,ALPHA_MAX': linear [m/s^2] and angular [rad/s^2] acceleration limits, within bounds.
limits_pair = acceleration_pair("--limits")


def _execution_summary(results: str) -> dict | None:
    """The physics acceptance of a results file (None when no row has an execution)."""
    from sim.batch.results_file import scan, unique_rows
    from sim.reports.execution import build_execution_report

    rep = build_execution_report(unique_rows(scan(results).rows))  # warned once, by the report
    return None if rep is None else rep.summary


def _report(results: str, outdir, figures: bool) -> dict:
    from sim.reports.experiment import build_report

    rep = build_report(results, outdir, figures=figures)
    out = {"report": rep.to_dict()}
    physics = _execution_summary(results)
    if physics is not None:
        out["execution_report"] = physics
    return out


def _spec(args: argparse.Namespace):
    from sim.batch.experiment import Endpoints, ExperimentSpec

    profile = robot_from_args(args)  # a bad profile is one error naming the file and key
    ends = Endpoints(args.start, args.goal, args.start_m, args.goal_m, args.scen, args.rows)
    limits = None if args.limits is None else profile.limits.with_accelerations(*args.limits)
    return ExperimentSpec(
        args.worlds or (),
        args.algorithms,
        tuple(range(args.seeds)),
        clearance_from_args(args, profile),
        objective=args.objective,
        limits=limits,
        endpoints=ends,
        cell_size_m=args.cell_size,
        execute=args.execute,
        rrd_dir=args.rrd_dir,
        time_limit_s=args.time_limit,
        wall_limit_s=args.wall_limit,
        robot=args.robot,
    )


def experiment(args: argparse.Namespace) -> dict:
    from sim.batch.experiment import run_experiment

    ba.log_to_stderr(COMMAND)
    if args.mode == "report":
        results, outdir = ba.report_mode(args, COMMAND)
        report = _report(results, outdir, not args.no_figures)
        return {"results": str(results), "report_dir": str(outdir), **report}
    ba.refuse_results_in_run_mode(args, "experiment report FILE")
    ba.refuse_report_file(args)
    needs = ("algorithms", "out") if args.scen is not None else ("worlds", "algorithms", "out")
    ba.require(args, COMMAND, needs)  # a --scen file may name the map itself
    import time

    from sim.provenance import provenance, record_provenance

    spec = _spec(args)
    # taken before any row is written, so this run's own output cannot make the tree dirty
    prov = provenance(clearance_m=spec.clearance_m, objective=spec.objective, command="apso experiment",
                      worlds=args.worlds, scen=args.scen, algorithms=args.algorithms, seeds=args.seeds,
                      execute=args.execute or None)
    t0 = time.perf_counter()
    summary = run_experiment(spec, args.out, **ba.executor_options(args))
    if summary.ran:  # the sidecar the report reads back ("Rows: made by ...")
        record_provenance(args.out, prov, runs_added=summary.ran, wall_time_s=time.perf_counter() - t0)
    result = {"experiment": summary.to_dict()}
    if args.report is not None:
        outdir = args.report or ba.default_report_dir(args.out)
        result["report_dir"] = str(outdir)
        result.update(_report(args.out, outdir, not args.no_figures))
    ba.fail_on_errors(result, summary.errors)
    return result


def human(result: dict) -> str:
    lines = []
    if "experiment" in result:
        e = result["experiment"]
        outcomes = f"{e['failed']} found no path, {e['invalid']} invalid" + (
            f"; {e['executed']} executed, {e['execution_failed']} of them failed" if e["executed"] else ""
        )
        lines.append(ba.summary_line(e, "runs", outcomes))
    if "report" in result:
        rep = result["report"]
        for t in rep["table6"]:
            gap = t.get("gap_to_reference_median_pct")
            med = t["motion_time_s_median"]
            lines.append(
                f"  {t['world']:10} {t['algorithm']:14} median motion time "
                f"{'-' if med is None else f'{med:8.3f}'} s  gap to the reference "
                f"{'-' if gap is None else f'{gap:+7.2f}'} %  valid {t['valid']}/{t['runs']}"
            )
        x = result.get("execution_report")
        if x is not None:
            lines.append(f"  physics: {x['passed']}/{x['runs']} runs pass, {x['collisions']} contacts, "
                         f"{x['execution_failed']} executions failed")
            if "executed_prediction" in x:
                ep = x["executed_prediction"]
                lines.append(
                    f"  closed-form executed time vs simulated: max {100 * ep['max_rel_error']:.3f} %, mean "
                    f"{100 * ep['mean_rel_error']:.3f} % (target {100 * ep['target']:.1f} %: "
                    f"{'met' if ep['within_target'] else 'missed'})"
                )
        where = result.get("report_dir")
        files = ", ".join(
            Path(f).name if where and Path(f).parent == Path(where) else f for f in rep["outputs"].values()
        )
        lines.append(f"report written to {where}/: {files}" if where else f"report: {files}")
    elif "experiment" in result:
        out = result["experiment"]["out"]
        lines.append(f"tables and figures: apso experiment report {out} (writes "
                     f"{ba.default_report_dir(out)}/; or add --report [DIR])")
    return "\n".join(lines)


def register(sub) -> None:
    p = sub.add_parser(
        "experiment",
        help="run a world x algorithm x seed batch (resumable) and report it",
        description=__doc__.split("\n\n")[0] + " One JSON line per run is appended to --out as it "
        "finishes; rerunning the same command resumes and never duplicates a run. A run locks "
        "FILE (the real file: a symlink to it meets the same lock) while it writes: a second run on "
        "it is refused. FILE must be a regular file or a new name (not a device, FIFO or directory).",
    )
    ba.add_mode_arguments(p)
    p.add_argument("--worlds", type=names, metavar="A,B",
                   help="worlds, comma-separated: shipped names or MovingAI .map / ROS .yaml files")
    p.add_argument("--algorithms", type=names, metavar="A,B", help="algorithms, comma-separated")
    p.add_argument(
        "--seeds",
        type=number("--seeds", int, at_least=1, at_most=MAX_SEEDS),
        default=20,
        metavar="N",
        help=f"seeds 0..N-1, N at most {MAX_SEEDS} (default 20); a batch (cases x algorithms x seeds) "
        f"holds at most {MAX_RUNS:,} runs",
    )
    ba.add_out_argument(p)
    for flag in ("start", "goal"):
        p.add_argument(f"--{flag}", type=cell(f"--{flag}"), metavar="i,j",
                       help=f"{flag} cell of every world, 1-indexed (default: a shipped world's own; a "
                       "map file needs one)")
        p.add_argument(f"--{flag}-m", type=point(f"--{flag}-m"), metavar="x,y",
                       help=f"{flag} as a point in metres in each map's frame")
    p.add_argument("--scen", metavar="FILE", type=given("--scen"),
                   help="MovingAI .scen file: one case per row of --rows (the map: --worlds, or the file "
                   "its map column names next to FILE)")
    p.add_argument("--rows", type=rows_slice, metavar="A:B",
                   help="scenario rows, 0-based, Python slice semantics (0:10, 5:, :20; write --rows=-5: "
                   "for a negative start)")
    p.add_argument("--cell-size", type=cell_size_type, default=None, metavar="M",
                   help="cell size in metres for map files (a ROS map is resampled to it)")
    p.add_argument("--objective", choices=OBJECTIVES, default="eq33",
                   help="what the planners minimise: eq33 (default) or executed")
    p.add_argument("--execute", action="store_true",
                   help="also drive every found path headless in PyBullet; the row gets its execution")
    p.add_argument("--rrd-dir", metavar="DIR", type=given("--rrd-dir"),
                   help="with --execute: one rerun recording per row in DIR")
    p.add_argument("--time-limit", type=number("--time-limit", above=0), metavar="S",
                   help="with --execute: simulated seconds an execution may take before it is recorded as "
                   "ExecutionTimeout (default: 1.5 x the trajectory + 10 s)")
    p.add_argument("--wall-limit", type=number("--wall-limit", above=0), metavar="S",
                   help="with --execute: wall-clock seconds an execution may take before it is recorded as "
                   "a timeout (default: its simulated limit + 300, at most 3600)")
    p.add_argument("--limits", type=limits_pair, metavar="A_MAX,ALPHA_MAX",
                   help="robot acceleration limits, m/s^2 and rad/s^2 (jerks scale with them; default "
                   "1.5,6.283; at least 1e-3 of those)")
    ba.add_executor_arguments(
        p, workers="workers", start_method="how local workers start: fork this warmed-up process (auto, "
        "on Linux) or spawn fresh ones",
    )
    add_robot_argument(p)
    p.add_argument(
        "--clearance",
        type=clearance_type,
        default=None,
        metavar="M",
        help="robot radius + margin in metres (default: the robot profile's footprint + margin, "
        f"{DEFAULT_CLEARANCE_M} for the default robot)",
    )
    ba.add_output_arguments(
        p, report="write the report (Markdown, CSV, PNG) to DIR; without DIR (and for `experiment report "
        "FILE`) to FILE's stem + _report beside it (runs/b.jsonl -> runs/b_report/)",
        figures="report without PNG figures",
    )
    p.set_defaults(func=experiment, human=human)
