"""Fleet benchmark: ADG coordination and prediction at N robots, and physics where asked.

For each map x scenario type x N: plan the first N rows with LaCAM (seeded, --budget s; every
plan validated), build the ADG and predict (the coordination + prediction step, timed: median
of --repeats), and, for N <= --physics-max-n, execute the fleet in PyBullet without delays and
with delays on --delay-frac of the robots (--delay-s A:B each): contacts, deadlocks, the
prediction's error and the naive predictions' errors, the real-time factor (wall and CPU).

Prints one JSON object; writes docs/results/fleet.json, docs/results/fleet.md and
docs/results/fleet.png (prediction error and coordination time against N).

    nice -n 10 python scripts/bench_fleet.py --agents 10,25,50,100 --physics-max-n 10
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "tests" / "data" / "movingai"
RESULTS = ROOT / "docs" / "results"
MAPS = ["warehouse-10-20-10-2-1", "room-64-64-8", "warehouse-20-40-10-2-2"]


def _plan(map_name: str, scen: str, n: int, seed: int, budget: float):
    from planner.mapf.instances import problem_from_scen
    from planner.mapf.solvers import solve
    from planner.mapf.validate import validate_plan
    from worlds.movingai import load_movingai_map

    grid = load_movingai_map(DATA / f"{map_name}.map")
    problem = problem_from_scen(DATA / f"{map_name}-{scen}-1.scen", n, grid)
    res = solve("lacam", problem, np.random.default_rng(seed), budget, refine_iterations=0,
                no_cycles=True)  # as apso fleet run plans: the ADG cannot execute a rotation cycle
    if res.solved:
        validate_plan(problem, res.plan)
    return grid, problem, res


def _coordination(paths, profile, repeats: int) -> dict:
    from controller.fleet.actions import Geometry
    from controller.fleet.adg import build_adg, find_cycle
    from controller.fleet.predict import predict

    times, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        adg = build_adg(paths)
        cycle = find_cycle(adg)
        pred = predict(adg, profile.limits, Geometry(1.0, profile.clearance_m), tick_s=1.0 / 60.0)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return {
        "coordination_s": float(np.median(times)),
        "coordination_cpu_s": float(np.median(cpu)),
        "events": pred.events,
        "edges": adg.edges,
        "edges_before_reduction": adg.edges_before_reduction,
        "cycle": cycle is not None,
        "predicted_makespan_s": pred.makespan_s,
    }


def _coordination_only(args, profile) -> dict:
    """Time build_adg, find_cycle and predict apart (wall and CPU, median of --repeats) on
    --maps x --scens x --agents, one LaCAM plan per seed of --seeds; no report is written."""
    from controller.fleet.actions import Geometry
    from controller.fleet.adg import build_adg, find_cycle
    from controller.fleet.predict import predict

    def loadavg() -> str:
        return " ".join(open("/proc/loadavg").read().split()[:3]) if os.path.exists("/proc/loadavg") else "?"

    rows = []
    load_before = loadavg()
    for m in args.maps.split(","):
        for scen in args.scens.split(","):
            for n in (int(v) for v in args.agents.split(",")):
                for seed in (int(v) for v in args.seeds.split(",")):
                    _, _, res = _plan(m, scen, n, seed, args.budget)
                    row = {"map": m, "scen": scen, "agents": n, "seed": seed, "plan_status": res.status}
                    if res.solved:
                        paths = res.plan.paths
                        parts = {"build_adg": [], "find_cycle": [], "predict": [], "total": []}
                        cpu = {k: [] for k in parts}
                        for _ in range(args.repeats):
                            w0, c0 = time.perf_counter(), time.process_time()
                            adg = build_adg(paths)
                            w1, c1 = time.perf_counter(), time.process_time()
                            find_cycle(adg)
                            w2, c2 = time.perf_counter(), time.process_time()
                            pred = predict(adg, profile.limits, Geometry(1.0, profile.clearance_m),
                                           tick_s=1.0 / 60.0)
                            w3, c3 = time.perf_counter(), time.process_time()
                            for k, (a, b, ca, cb) in (("build_adg", (w0, w1, c0, c1)),
                                                      ("find_cycle", (w1, w2, c1, c2)),
                                                      ("predict", (w2, w3, c2, c3)),
                                                      ("total", (w0, w3, c0, c3))):
                                parts[k].append(b - a)
                                cpu[k].append(cb - ca)
                        row.update({f"{k}_s": float(np.median(v)) for k, v in parts.items()})
                        row.update({f"{k}_cpu_s": float(np.median(v)) for k, v in cpu.items()})
                        row.update(events=pred.events, edges=adg.edges, makespan_s=pred.makespan_s)
                    rows.append(row)
                    print(json.dumps(row), file=sys.stderr)
    return {"rows": rows, "repeats": args.repeats, "loadavg_before": load_before, "loadavg_after": loadavg()}


def _physics(grid, paths, profile, plan_summary, delays: int, span, seed: int,
             prefix_check: bool = False) -> dict:
    """One physics run; with `prefix_check`, also the same run with only its first k stalls for
    each k below their count: the re-prediction made at stall k knew stalls 1..k only, so it is
    checked against the makespan simulated with those alone (physics is deterministic, so that
    run equals this one until stall k + 1 begins, and its last re-prediction is this one's k-th)."""
    from sim.fleet.faults import Stall
    from sim.fleet.run import Faults, run_fleet

    run = run_fleet(grid, paths, profile, plan_summary=plan_summary, faults=Faults(delays, span, seed))
    r = run.report
    ex, pe = r["execution"], r["prediction_error"]
    informed = None
    if pe["after_last_stall"] is not None:
        informed = [pe["after_last_stall"]["makespan_pct"]]
        stalls = [Stall(**d) for d in r["faults"]["stalls"]]
        if prefix_check:
            for k in range(len(stalls) - 1, 0, -1):
                sub = run_fleet(grid, paths, profile, plan_summary=plan_summary,
                                faults=Faults(k, span, seed, stalls=tuple(stalls[:k])))
                after = sub.report["prediction_error"]["after_last_stall"]
                informed.insert(0, None if after is None else after["makespan_pct"])
    return {
        "delays": delays,
        "status": ex["status"],
        "contacts_robot_robot": ex["contacts_robot_robot"],
        "contacts_robot_world": ex["contacts_robot_world"],
        "deadlock": ex["deadlock"],
        "violations": ex["release_violations"],
        "predicted_makespan_s": r["predicted"]["makespan_s"],
        "simulated_makespan_s": ex["simulated_makespan_s"],
        "makespan_error_pct": pe["makespan_pct"],
        "arrival_error_s": pe["arrival_s"],
        "reprediction_error_pct": [rp["error_pct"] for rp in pe["repredictions"]],
        # re-prediction k against the run with stalls 1..k only (the last: this run); without
        # --prefix-check only the last, which knew every stall
        "reprediction_error_pct_informed": informed,
        "total_wait_s": ex["total_wait_s"],
        "naive_error_pct": {k: v["makespan_error_pct"] for k, v in r["naive"].items()},
        "real_time_factor": ex["real_time_factor"],
        "cpu_real_time_factor": ex["cpu_real_time_factor"],
        "wall_time_s": ex["wall_time_s"],
        "cpu_time_s": ex["cpu_time_s"],
        "sim_time_s": ex["sim_time_s"],
        "time_step_s": ex["time_step_s"],
    }


def targets(rows: list[dict]) -> dict:
    """Each figure issue 19's targets name, from the rows of this run (None: not measured)."""
    def agg(vals, f):
        vals = [v for v in vals if v is not None and math.isfinite(v)]
        return f(vals) if vals else None

    coord = [r["coordination"]["coordination_cpu_s"] for r in rows
             if r.get("agents") == 100 and r.get("coordination")]
    free = [(r, ph) for r in rows for ph in r.get("physics", []) if ph["delays"] == 0]
    delayed = [ph for r in rows for ph in r.get("physics", []) if ph["delays"] > 0]
    errs = [abs(ph["makespan_error_pct"]) for _, ph in free if ph["makespan_error_pct"] is not None]
    return {
        "coordination_cpu_ms_n100": {
            "target": 50.0,
            "max": agg(coord, lambda v: 1e3 * max(v)),
            "median": agg(coord, lambda v: 1e3 * float(np.median(v))),
        },
        "makespan_error_pct_no_delays": {"target_median": 1.0, "target_max": 3.0,
                                         "median": agg(errs, lambda v: float(np.median(v))),
                                         "max": agg(errs, max)},
        "arrival_error_p95_s_no_delays": {
            "target": 0.5, "max": agg([ph["arrival_error_s"]["p95"] for _, ph in free], max)},
        "reprediction_error_pct_after_stalls": {
            "target": 3.0,
            # each re-prediction against the run with only the stalls it knew of (the last one
            # of a run: that run; earlier ones: with --prefix-check)
            "max": agg([abs(e) for ph in delayed
                        for e in (ph.get("reprediction_error_pct_informed") or []) if e is not None],
                       max),
            "checked": sum(1 for ph in delayed
                           for e in (ph.get("reprediction_error_pct_informed") or []) if e is not None),
            # against this run's makespan, which later stalls (unknown then) also delayed
            "max_against_the_full_run": agg(
                [abs(e) for ph in delayed for e in ph["reprediction_error_pct"] if e is not None], max)},
        "safety": {
            "runs": len(free) + len(delayed),
            "ok": sum(ph["status"] == "ok" for _, ph in free) + sum(ph["status"] == "ok" for ph in delayed),
            "contacts": sum(ph["contacts_robot_robot"] + ph["contacts_robot_world"] for _, ph in free)
            + sum(ph["contacts_robot_robot"] + ph["contacts_robot_world"] for ph in delayed),
        },
        "real_time_factor": [
            {"map": r["map"], "scen": r["scen"], "agents": r["agents"], "wall": ph["real_time_factor"],
             "cpu": ph["cpu_real_time_factor"], "sim_s": ph["sim_time_s"], "cpu_s": ph["cpu_time_s"],
             "wall_s": ph["wall_time_s"]}
            for r, ph in free
        ],
        "real_time_factor_target": 1.0,
    }


def _fmt(v, spec=".2f"):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return format(v, spec)


def write_report(rows: list[dict], load: str) -> None:
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "fleet.json").write_text(json.dumps(rows, indent=1))
    lines = [
        "# Fleet: ADG coordination, prediction and physics",
        "",
        "Generated by `scripts/bench_fleet.py` (LaCAM first solutions, seed 0; robot apso_diff_drive;",
        f"physics 1/60 s, followers at 60 Hz). Load average while it ran: {load}.",
        "",
        "## Coordination + prediction step (ADG build, cycle check, event propagation)",
        "",
        "| map | scen | N | plan | coordination [ms] | CPU [ms] | events | ADG edges (before reduction) | predicted makespan [s] |",  # noqa: E501
        "|---|---|---:|---|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        c = r.get("coordination") or {}
        lines.append(
            f"| {r['map']} | {r['scen']} | {r['agents']} | {r['plan_status']} | {_fmt(c.get('coordination_s', None) and 1e3 * c['coordination_s'], '.1f')} "  # noqa: E501
            f"| {_fmt(c.get('coordination_cpu_s', None) and 1e3 * c['coordination_cpu_s'], '.1f')} | {c.get('events', '-')} "  # noqa: E501
            f"| {c.get('edges', '-')} ({c.get('edges_before_reduction', '-')}) | {_fmt(c.get('predicted_makespan_s'))} |"  # noqa: E501
        )
    lines += [
        "",
        "## Physics (N robots in one PyBullet world)",
        "",
        "| map | scen | N | delays | status | contacts r-r / r-w | deadlock | predicted [s] | simulated [s] | error % | arrival p95 [s] | re-prediction error %, max: vs the stalls it knew (checked) / vs the full run | MAPF steps % | Eq. 33 % | executed alone % | RTF wall / CPU |",  # noqa: E501
        "|---|---|---:|---:|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        for ph in r.get("physics", []):
            rp = [abs(e) for e in ph["reprediction_error_pct"] if e is not None]
            known = [abs(e) for e in (ph.get("reprediction_error_pct_informed") or []) if e is not None]
            rp_cell = "-" if not rp else (
                f"{_fmt(max(known) if known else None)} ({len(known)} of {len(rp)}) / {_fmt(max(rp))}")
            ne = ph["naive_error_pct"]
            lines.append(
                f"| {r['map']} | {r['scen']} | {r['agents']} | {ph['delays']} | {ph['status']} "
                f"| {ph['contacts_robot_robot']} / {ph['contacts_robot_world']} | {ph['deadlock']} "
                f"| {_fmt(ph['predicted_makespan_s'])} | {_fmt(ph['simulated_makespan_s'])} | {_fmt(ph['makespan_error_pct'])} "  # noqa: E501
                f"| {_fmt(ph['arrival_error_s']['p95'], '.3f')} | {rp_cell} "
                f"| {_fmt(ne.get('mapf_steps'), '.1f')} | {_fmt(ne.get('eq33'), '.1f')} | {_fmt(ne.get('executed_alone'), '.1f')} "  # noqa: E501
                f"| {_fmt(ph['real_time_factor'])} / {_fmt(ph['cpu_real_time_factor'])} |"
            )
    lines += ["", "![prediction error and coordination time against N](fleet.png)", ""]
    (RESULTS / "fleet.md").write_text("\n".join(lines))
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
        colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        for k, m in enumerate(sorted({r["map"] for r in rows})):
            colour = colours[k % len(colours)]
            for scen, style in (("random", "o-"), ("even", "o--")):
                pts = sorted(
                    (r["agents"], 1e3 * r["coordination"]["coordination_cpu_s"])
                    for r in rows
                    if r["map"] == m and r["scen"] == scen and r.get("coordination")
                )
                if pts:
                    a.plot(*zip(*pts, strict=True), style, color=colour, label=f"{m}, {scen}")
            err = [
                (r["agents"], abs(ph["makespan_error_pct"]))
                for r in rows
                if r["map"] == m
                for ph in r.get("physics", [])
                if ph["delays"] == 0 and ph["makespan_error_pct"] is not None
            ]
            if err:
                b.plot(*zip(*sorted(err), strict=True), "s", color=colour, label=m)
        a.axhline(50, color="grey", ls="--", lw=0.8, label="target 50 ms")
        a.set_xlabel("robots N")
        a.set_ylabel("coordination + prediction, CPU [ms]")
        a.set_title("ADG + cycle check + prediction (one plan each)", fontsize=9)
        a.legend(fontsize=7)
        b.set_xlabel("robots N")
        b.set_ylabel("|predicted - simulated| makespan [%]")
        b.set_title("prediction error in PyBullet, no delays", fontsize=9)
        b.axhline(1, color="grey", ls="--", lw=0.8, label="target 1 %")
        b.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(RESULTS / "fleet.png", dpi=110)
    except Exception as exc:  # a report without its figure is still a report
        print(f"bench_fleet: figure not drawn: {exc}", file=sys.stderr)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--maps", default=",".join(MAPS))
    ap.add_argument("--scens", default="random,even")
    ap.add_argument("--agents", default="10,25,50,100")
    ap.add_argument("--physics-max-n", type=int, default=10)
    ap.add_argument("--physics-scens", default="random")
    ap.add_argument("--delay-frac", type=float, default=0.1,
                    help="fraction of the robots stalled in the second physics run (0: no such run)")
    ap.add_argument("--delay-s", default="5:20")
    ap.add_argument("--prefix-check", action="store_true",
                    help="check each re-prediction after a stall against the same run with only "
                    "the stalls before it (one more physics run per stall but the last)")
    ap.add_argument("--budget", type=float, default=30.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-report", action="store_true")
    ap.add_argument("--merge", action="store_true",
                    help="keep the rows of docs/results/fleet.json that this run does not redo")
    ap.add_argument("--skip-coordination", action="store_true", help="physics rows only (with --merge)")
    ap.add_argument("--report-only", action="store_true", help="redraw the report from fleet.json")
    ap.add_argument("--coordination-only", action="store_true",
                    help="time the ADG, the cycle check and the prediction apart on one plan per "
                    "--seeds seed; print JSON, write no report")
    ap.add_argument("--seeds", default="0", help="with --coordination-only: comma-separated seeds")
    args = ap.parse_args(argv)
    if args.report_only:
        rows = json.loads((RESULTS / "fleet.json").read_text())
        load = " ".join(open("/proc/loadavg").read().split()[:3]) if os.path.exists("/proc/loadavg") else "?"
        write_report(rows, load + " (when the report was redrawn)")
        print(json.dumps({"rows": len(rows)}))
        return 0
    from controller.profile import load_profile

    profile = load_profile(None)
    if args.coordination_only:
        print(json.dumps(_coordination_only(args, profile)))
        return 0
    span = tuple(float(v) for v in args.delay_s.split(":"))
    rows = []
    for m in args.maps.split(","):
        for scen in args.scens.split(","):
            for n in (int(v) for v in args.agents.split(",")):
                grid, problem, res = _plan(m, scen, n, args.seed, args.budget)
                row = {
                    "map": m,
                    "scen": scen,
                    "agents": n,
                    "seed": args.seed,
                    "plan_status": res.status,
                    "planning_time_s": res.planning_time_s,
                }
                if res.solved:
                    paths = res.plan.paths
                    row["makespan_steps"] = res.plan.makespan_steps
                    if not args.skip_coordination:
                        row["coordination"] = _coordination(paths, profile, args.repeats)
                    if n <= args.physics_max_n and scen in args.physics_scens.split(","):
                        summary = {
                            "solved": True,
                            "agents": n,
                            "solver": "lacam",
                            "model": "grid",
                            "planning_time_s": res.planning_time_s,
                            "makespan_steps": res.plan.makespan_steps,
                        }
                        k = max(1, round(args.delay_frac * n))
                        row["physics"] = [
                            _physics(grid, paths, profile, summary, d, span, args.seed,
                                     args.prefix_check)
                            for d in ((0, k) if args.delay_frac > 0 else (0,))
                        ]
                rows.append(row)
                print(json.dumps(row), file=sys.stderr)
    load = " ".join(open("/proc/loadavg").read().split()[:3]) if os.path.exists("/proc/loadavg") else "?"
    if args.merge and (RESULTS / "fleet.json").exists():
        old = json.loads((RESULTS / "fleet.json").read_text())
        key = lambda r: (r["map"], r["scen"], r["agents"])  # noqa: E731
        new = {key(r): r for r in rows}
        for r in old:
            if key(r) in new:
                if "physics" not in new[key(r)] and "physics" in r:
                    new[key(r)]["physics"] = r["physics"]
                if new[key(r)].get("coordination") is None and r.get("coordination"):
                    new[key(r)]["coordination"] = r["coordination"]
            else:
                new[key(r)] = r
        rows = sorted(new.values(), key=lambda r: (MAPS.index(r["map"]) if r["map"] in MAPS else 9,
                                                    r["scen"], r["agents"]))
    if not args.no_report:
        write_report(rows, load)
    print(json.dumps({"rows": rows, "loadavg": load, "targets": targets(rows)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
