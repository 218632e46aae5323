"""Reproduce the paper's Table 6/7 setting and write docs/results/.

Six maps x (our APSO, the paper's literal APSO `apso_paper`, A*, PRM, RRT, Bi-RRT, Theta*, the
reference `optimal`, the shortest-length reference `optimal_length`) x 20 seeds, on the local
process pool, then the report: Table 6 with Eq. 33's motion time and the executed time and
their gaps to the reference, Table 7 (the paper's paired Wilcoxon signed-rank test) and the
rank-sum test, Friedman ranks, one path figure per map and box plots. The report opens with
its provenance (commit, dirty tree, machine, versions, clearance, objective), taken before
anything is written; the same goes to `results.jsonl.provenance.jsonl` beside the results
file and into the JSON printed on stdout.

    python scripts/reproduce_table6.py [--out-dir docs/results] [--seeds 20] [--clearance 0]
                                       [--objective eq33|executed] [--workers N] [--fresh]

Clearance 0 is the paper's point robot (its Sec. V-A assumption 3); the results file is kept
(`results.jsonl`) so a killed run resumes, and `--fresh` starts over. `--objective executed`
plans every planner for the executed time instead of Eq. 33's.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from sim.batch.experiment import ExperimentSpec, run_experiment
from sim.provenance import provenance, record_provenance
from sim.reports.experiment import build_report

MAPS = ("map1", "map2", "map3", "map4", "map5", "map6")
ALGORITHMS = ("apso", "apso_paper", "astar", "prm", "rrt", "birrt", "thetastar", "optimal")
REFERENCES = ("optimal_length",)  # the shortest-length path, a second reference column
OBJECTIVES = ("eq33", "executed")


def header(args, summary, wall_s: float) -> str:
    return "\n".join(
        [
            "# Table 6 / Table 7 reproduction",
            "",
            f"Command: `python scripts/reproduce_table6.py --seeds {args.seeds} --clearance "
            f"{args.clearance:g} --objective {args.objective}`; {len(MAPS)} maps x {len(ALGORITHMS)} "
            f"algorithms (+ the shortest-length reference `optimal_length`) x {args.seeds} seeds = "
            f"{summary.tasks} runs, clearance {args.clearance:g} m, objective {args.objective}, "
            "start (1,1) -> goal (20,20).",
            "",
            f"Wall time of this invocation: {wall_s:.1f} s on {summary.workers} local worker(s) "
            f"({summary.ran} runs executed, {summary.already_done} taken from an earlier partial run).",
            "",
            "Motion time is Eq. 33 without the planning time; the executed time is the rest-to-rest "
            "pause / rotate / drive sequence at the robot's default limits. The reference `optimal` is "
            "the best path bending only at grown-cell corners (visibility graph + Dijkstra over edge "
            "states, then a continuous refinement of its bends and nodes): the reference of every gap, not "
            "a proven optimum. Gaps use medians over the seeds and keep their sign.",
            "",
            "Settings: APSO, the paper's literal APSO and A* with their defaults (`planner.swarm.apso`, "
            "`planner.search.astar`); RRT and "
            "RRT-Connect (Bi-RRT) are OMPL's, range 0.07 of the map diagonal (1.98 cells on 20 x 20) "
            "but at most half the mean free run, a cap floored at 2 cells (so 1.98 cells on all six maps), "
            "stop at the first exact solution (budget 50 000 iterations or 50 per free cell / 10 s); "
            "PRM grows OMPL's roadmap (150 milestones or 0.01 per free cell, then doubling; k-nearest "
            "connections) and is queried by Dijkstra; Theta* runs on cell centres. Every "
            "validity test is the exact kernel at the clearance. Raw paths, no smoothing. At clearance "
            "0 a path may touch obstacle corners (DESIGN.md), so straight lines through corner-to-corner "
            "diagonals are valid; lines along the seam between two blocked cells are not.",
        ]
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out-dir", default="docs/results", help="where to write (default docs/results)")
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--clearance", type=float, default=0.0, help="metres (default 0: point robot)")
    ap.add_argument("--objective", choices=OBJECTIVES, default="eq33",
                    help="what the planners minimise (default eq33)")
    ap.add_argument("--workers", type=int, default=None, help="default: CPU count")
    ap.add_argument("--fresh", action="store_true", help="discard an existing results file first")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)

    out_dir = Path(args.out_dir)
    spec = ExperimentSpec(MAPS, ALGORITHMS + REFERENCES, tuple(range(args.seeds)), args.clearance,
                          objective=args.objective)
    command = " ".join(["python scripts/reproduce_table6.py", *(argv if argv is not None else sys.argv[1:])])
    prov = provenance(ignore=(out_dir,), clearance_m=args.clearance, objective=args.objective,
                      command=command)  # before anything is written
    out_dir.mkdir(parents=True, exist_ok=True)
    results = out_dir / "results.jsonl"
    if args.fresh:
        for f in (results, results.with_name(results.name + ".provenance.jsonl")):
            f.unlink(missing_ok=True)
    t0 = time.perf_counter()
    summary = run_experiment(spec, results, workers=args.workers, progress=not args.no_progress)
    wall = time.perf_counter() - t0
    record_provenance(results, prov, runs_added=summary.ran, wall_time_s=wall)
    rep = build_report(results, out_dir, header=header(args, summary, wall), prov=prov)
    doc = {
        "experiment": summary.to_dict(),
        "wall_time_s": wall,
        "provenance": prov.to_dict(),
        "outputs": rep.outputs,
        "validity": rep.validity,
    }
    print(json.dumps(doc))
    return 0


if __name__ == "__main__":
    sys.exit(main())
