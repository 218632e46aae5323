"""`apso fleet batch`: run a map x scenario type x N x seed x delays batch of fleet runs to a
resumable results file, and report it.

    apso fleet batch --maps A,B --out FILE [--scens random,even] [--agents 10,25,50]
                     [--seeds N | --seeds A:B] [--delays 0,10%] [--delay-s 5:20]
                     [--solver lacam] [--model grid] [--map-dir DIR] [--robot R]
                     [--refine-iterations K] [--plan-time-limit S] [--time-limit S] [--wall-limit S]
                     [--executor local|ray] [--address ADDR] [--workers N] [--start-method M]
                     [--report [DIR]] [--no-figures] [--no-progress] [--json]
    apso fleet batch report FILE [--report DIR] [--no-figures] [--json]

Each run plans the first N rows of `<map>-<type>-1.scen` as `apso fleet run` does (lacam and
pibt without rotation cycles), predicts, executes it in PyBullet and appends one row. A rerun of
the same command runs only the rows FILE does not hold yet.
"""

from __future__ import annotations

import argparse
import signal
from pathlib import Path

import sim.cli.batchargs as ba
from sim.cli.fleet.flags import (
    add_delay_span_argument,
    add_fleet_robot_argument,
    add_refine_argument,
    add_tick_argument,
)
from sim.cli.types import names, number

COMMAND = "apso fleet batch"

EPILOG = """\
rows and keys:
  one JSON line per run, keyed by map, scenario file, N, model, solver, seed, delays (K) and
  delay span (A:B; null without delays). status: ok, collision, deadlock, timeout (simulated
  time), plan_timeout, plan_unsolvable, not_executable (a rotation cycle), wall_timeout, crash.
  A row that failed is a row with its status: a rerun does not repeat it.
  Ctrl-C or `kill PID` (SIGTERM) stops a batch: the rows written stay, the runs under way are
  dropped, and the same command later runs only what is missing.

exit status:
  0  the batch ran (whatever its rows' statuses; the report counts them)
  1  an error (bad values, missing files: one line, before FILE is touched), or tasks that
     failed on a Ray node or lost their worker (no row: a rerun retries them)
  2  a usage error

What is guaranteed and what is predicted, and how to read the report: docs/fleet.md.
"""


def _ints(flag: str, low: int):
    def parse(text: str) -> tuple[int, ...]:
        out = []
        for part in text.split(","):
            try:
                v = int(part)
            except ValueError:
                raise argparse.ArgumentTypeError(
                    f"{flag} takes integers A,B,..., got {part.strip()!r}"
                ) from None
            if v < low:
                raise argparse.ArgumentTypeError(f"{flag} values must be >= {low}, got {v}")
            out.append(v)
        return tuple(out)

    return parse


def seeds_type(text: str) -> tuple[int, ...]:
    """'N' (seeds 0..N-1, as `apso experiment --seeds`) or 'A:B' (seeds A..B-1)."""
    from sim.batch.bounds import MAX_SEEDS

    try:
        if ":" in text:
            a, b = (int(v) for v in text.split(":"))
        else:
            a, b = 0, int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--seeds must be N (seeds 0..N-1) or A:B (A..B-1), got {text!r}"
        ) from None
    if a < 0 or b <= a:
        raise argparse.ArgumentTypeError(f"--seeds {text!r} selects no seed (needs 0 <= A < B)")
    if b - a > MAX_SEEDS:
        raise argparse.ArgumentTypeError(f"--seeds {text!r}: at most {MAX_SEEDS} seeds")
    return tuple(range(a, b))


def delays_type(text: str):
    from sim.batch.fleet import Delays

    try:
        return tuple(Delays.parse(p) for p in text.split(","))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _stop(signum, frame):
    raise KeyboardInterrupt


def _lines(path: str) -> int:
    try:
        with open(path, "rb") as fh:
            return fh.read().count(b"\n")
    except OSError:
        return 0


def _load() -> str | None:
    import os

    try:
        return " ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:
        return None


def _report(results: str, outdir, figures: bool) -> dict:
    from sim.reports.fleet import build_fleet_report

    rep = build_fleet_report(results, outdir, figures=figures)
    return {"report_dir": str(outdir), "report": rep.to_dict()}


def _spec(args: argparse.Namespace):
    from sim.batch.fleet import FleetBatchSpec
    from sim.batch.fleet_task import FleetSettings

    if args.robot is not None:
        from controller.profile import load_profile

        load_profile(args.robot)  # a bad profile is one error naming it, before anything runs
    settings = FleetSettings(
        robot=args.robot,
        refine_iterations=args.refine_iterations,
        plan_time_limit_s=args.plan_time_limit,
        tick_s=args.tick,
        time_limit_s=args.time_limit,
        wall_limit_s=args.wall_limit,
    )
    return FleetBatchSpec(
        maps=args.maps,
        scens=args.scens,
        agents=args.agents,
        seeds=args.seeds,
        delays=args.delays,
        delay_s=args.delay_s,
        solvers=args.solver,
        models=args.model,
        map_dir=args.map_dir,
        settings=settings,
    )


def batch_command(args: argparse.Namespace) -> dict:
    ba.log_to_stderr(COMMAND)
    if args.mode == "report":
        results, outdir = ba.report_mode(args, COMMAND)
        return {"results": str(results), **_report(results, outdir, not args.no_figures)}
    ba.refuse_results_in_run_mode(args, "fleet batch report FILE")
    ba.require(args, COMMAND, ("maps", "out"))
    ba.refuse_report_file(args)
    import time

    from sim.batch.fleet import run_fleet_batch
    from sim.provenance import provenance, record_provenance

    spec = _spec(args)
    # taken before any row is written, so this run's own output cannot make the tree dirty
    prov = provenance(
        command=COMMAND,
        maps=args.maps,
        scens=args.scens,
        agents=list(args.agents),
        delays=[str(d) for d in args.delays],
        delay_s=list(args.delay_s),
        solver=args.solver,
        model=args.model,
        load_avg=_load(),
    )
    t0 = time.perf_counter()
    before = _lines(args.out)
    old_term = signal.signal(signal.SIGTERM, _stop)  # `kill PID` stops it as Ctrl-C does
    try:
        summary = run_fleet_batch(spec, args.out, **ba.executor_options(args))
    except (KeyboardInterrupt, SystemExit):  # stopped by hand: the rows it added still need their sidecar
        added = _lines(args.out) - before
        if added > 0:
            record_provenance(
                args.out, prov, runs_added=added, wall_time_s=time.perf_counter() - t0, interrupted=True
            )
        raise
    finally:
        signal.signal(signal.SIGTERM, old_term)
    if summary.ran:  # the sidecar the report reads back ("Rows: made by ...")
        record_provenance(args.out, prov, runs_added=summary.ran, wall_time_s=time.perf_counter() - t0)
    result = {"fleet_batch": summary.to_dict()}
    if args.report is not None:
        result.update(_report(args.out, args.report or ba.default_report_dir(args.out), not args.no_figures))
    ba.fail_on_errors(result, summary.errors)
    return result


def human(result: dict) -> str:
    lines = []
    if "fleet_batch" in result:
        e = result["fleet_batch"]
        statuses = ", ".join(f"{k} {v}" for k, v in sorted(e["statuses"].items())) or "none"
        lines.append(ba.summary_line(e, "fleet runs", f"statuses of the new rows: {statuses}"))
    if "report" in result:
        rep = result["report"]
        for g in rep["groups"]:
            err = g["makespan_error_pct_median"]
            lines.append(
                f"  {g['map']:24} {g['scen_type']:7} N={g['agents']:<4} "
                f"delays {'yes' if g['delayed'] else 'no ':3} ok {g['ok']}/{g['runs']}  "
                f"contacts {g['contacts_robot_robot']}/{g['contacts_robot_world']}  "
                f"deadlocks {g['deadlocks']}  median |error| {'-' if err is None else f'{err:.3f}'} %"
            )
        lines.append(
            f"report written to {result['report_dir']}/: "
            + ", ".join(Path(f).name for f in rep["outputs"].values())
        )
    elif "fleet_batch" in result:
        out = result["fleet_batch"]["out"]
        lines.append(
            f"report: apso fleet batch report {out} (writes {ba.default_report_dir(out)}/; "
            "or add --report [DIR])"
        )
    return "\n".join(lines)


def register(sub) -> None:
    p = sub.add_parser(
        "batch",
        help="run many fleet runs (maps x scenarios x N x seeds x delays) to a resumable results file",
        description=__doc__.split("\n\n")[0].replace("\n", " ") + " One JSON line per run is appended to "
        "--out as it finishes; rerunning the same command resumes and never repeats a run. The file is "
        "locked while a run writes it (the same lock as apso experiment).",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ba.add_mode_arguments(p)
    p.add_argument(
        "--maps",
        type=names,
        metavar="A,B",
        help="MovingAI maps: names looked up in --map-dir (warehouse-10-20-10-2-1) or .map files",
    )
    p.add_argument(
        "--map-dir",
        default="tests/data/movingai",
        metavar="DIR",
        help="where a map given by name is (default: tests/data/movingai, the checkout's copy "
        "of the MovingAI benchmark)",
    )
    p.add_argument(
        "--scens",
        type=names,
        default=("random",),
        metavar="T,U",
        help="scenario types: random, even (the file <map>-<type>-1.scen beside the map), or "
        "e.g. random-2 for <map>-random-2.scen (default: random)",
    )
    p.add_argument(
        "--agents",
        type=_ints("--agents", 1),
        default=(10,),
        metavar="N,M",
        help="fleet sizes: the first N rows of each scenario file (default: 10)",
    )
    p.add_argument(
        "--seeds",
        type=seeds_type,
        default=(0,),
        metavar="N|A:B",
        help="seeds 0..N-1, or A..B-1 with A:B; each seeds the solver and the stalls (default: 1, seed 0)",
    )
    p.add_argument(
        "--delays",
        type=delays_type,
        default="0",
        metavar="K|P%,...",
        help="how many robots stall once each: K robots, or P%% of N rounded up; a list runs each "
        "(e.g. 0,10%%) (default: 0)",
    )
    add_delay_span_argument(p)
    p.add_argument(
        "--solver",
        type=names,
        default=("lacam",),
        metavar="S,T",
        help="MAPF solvers: lacam, pibt (both without rotation cycles), cbs (default: lacam)",
    )
    p.add_argument(
        "--model",
        type=names,
        default=("grid",),
        metavar="M,N",
        help="MAPF models: grid, rotations (default: grid)",
    )
    add_refine_argument(p, number("--refine-iterations", int, at_least=0))
    p.add_argument(
        "--plan-time-limit",
        type=number("--plan-time-limit", above=0),
        default=10.0,
        metavar="S",
        help="planning budget per run [s] (default: 10)",
    )
    add_tick_argument(p)
    p.add_argument(
        "--time-limit",
        type=number("--time-limit", above=0),
        default=None,
        metavar="S",
        help="simulated seconds a run may take before it is a timeout (default: 2 x the predicted "
        "makespan + the stalls + 60 s)",
    )
    p.add_argument(
        "--wall-limit",
        type=number("--wall-limit", above=0),
        default=None,
        metavar="S",
        help="wall-clock seconds a run may take before it is a wall_timeout row (local executor; "
        "default: none)",
    )
    add_fleet_robot_argument(p)
    ba.add_out_argument(p)
    ba.add_executor_arguments(p, workers="runs", start_method="how local workers start (as apso experiment)")
    ba.add_output_arguments(
        p, report="write the report (Markdown, CSV, PNG) to DIR; without DIR to FILE's stem + _report",
        figures="report without the PNG figure",
    )
    p.set_defaults(func=batch_command, human=human)


__all__ = ["batch_command", "human", "register"]
