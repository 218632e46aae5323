"""Planning-time benchmark: paper worlds, large MovingAI and ROS maps, random 400 x 400 warehouses.

    python scripts/bench_planner.py [--only paper,astar_large,astar_aws,scen_rows,sampling_large,
                                     sampling_paper,fine_maps] [--seeds 20] [--algorithms astar,apso]
                                    [--clearance 0.25] [--maps 10]
                                    [--fine-maps nav2_warehouse,...] [--pairs 4] [--fine-seeds 3]

Prints one JSON object with one key per section run (all sections unless `--only`):

- `paper_worlds`: median and p90 planning time per algorithm per paper world (`--algorithms`,
  `--seeds`), and `astar_large`: A* on the first `--large-rows` rows of warehouse-20-40-10-2-2
  at clearance 0 (section `paper` and `astar_large`);
- `astar_aws`: A* on the ROS map aws_small_warehouse at 0.02 m, clearance 0.25 m, between two
  far-apart cells (`worlds.generate.far_apart_cells`, seed 0): median of 5 of the whole call,
  the move table and the search alone;
- `scen_rows`: thetastar, optimal and apso on the 10 longest rows of
  warehouse-20-40-10-2-2-random-1.scen at the clearance: median and max per algorithm, and the
  path lengths;
- `sampling_large`: rrt, birrt and prm on `--maps` random 400 x 400 warehouses per floor
  (`worlds.generate.random_warehouse`, map k from seed k, planner seed k; floors `default`,
  ~30 % blocked, and `dense`, ~33-35 % with 5 % pallets): the share solved within the
  budget against the 95 % target, wall and CPU time per call;
- `sampling_paper`: rrt, birrt and prm on the six paper maps: median nodes and motion time
  over `--seeds` seeds;
- `fine_maps`: `--fine-algorithms` on the fine ROS maps (`--fine-maps`: Nav2's warehouse and
  depot, turtlebot3, aws at 0.02 and 0.05 m), `--pairs` far-apart pairs x `--fine-seeds`
  seeds: times and every planner's cost gap to `optimal` per pair (see `fine_maps_section`);
  `sim.reports.finemaps` turns this section into docs/results/fine_maps.md.

Kernels are compiled (or loaded from numba's cache) and every planner warmed up before timing;
each figure is the wall time of the planner call alone, as `planning_time_s` reports it.
Timings are medians because the machine may be shared.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from planner.base import solve
from planner.errors import PlanningError
from planner.problem import Path as PlanPath
from planner.problem import Problem
from planner.registry import make_planner
from planner.search.astar import AStar, cells_to_path, grid_path, move_table, warm_up_kernels
from planner.search.sampling import SamplingParams
from worlds.catalog import list_worlds, load_world
from worlds.generate import WarehouseParams, far_apart_cells, random_warehouse
from worlds.movingai import load_movingai_map, load_scenarios

ROOT = Path(__file__).resolve().parents[1]
LARGE = ROOT / "tests" / "data" / "movingai" / "warehouse-20-40-10-2-2.map"
AWS = ROOT / "tests" / "data" / "rosmaps" / "aws_small_warehouse" / "map.yaml"
ROSMAPS = ROOT / "tests" / "data" / "rosmaps"
FINE_MAPS = {  # name: (yaml, cell size [m]; None keeps the image resolution)
    "nav2_warehouse": (ROSMAPS / "nav2_warehouse" / "warehouse.yaml", None),
    "nav2_depot": (ROSMAPS / "nav2_depot" / "depot.yaml", None),
    "turtlebot3_world": (ROSMAPS / "turtlebot3_world" / "map.yaml", None),
    "aws_0.02": (AWS, None),
    "aws_0.05": (AWS, 0.05),
}
FINE_ALGORITHMS = ("astar", "thetastar", "optimal", "apso", "rrt", "birrt", "prm")
SECTIONS = (
    "paper", "astar_large", "astar_aws", "scen_rows", "sampling_large", "sampling_paper", "fine_maps",
    "fine_search",
)
SAMPLING = ("rrt", "birrt", "prm")


def stats(ts: list[float]) -> dict:
    a = np.asarray(ts) * 1000
    return {"median_ms": round(float(np.median(a)), 3), "p90_ms": round(float(np.percentile(a, 90)), 3)}


def med_max(ts: list[float]) -> dict:
    a = np.asarray(ts) * 1000
    return {"median_ms": round(float(np.median(a)), 3), "max_ms": round(float(np.max(a)), 3)}


def paper_section(args) -> dict:
    out = {}
    for world in list_worlds():
        problem = Problem.from_cells(world.grid, world.start_cell, world.goal_cell, args.clearance)
        row = {}
        for name in args.algorithms.split(","):
            times = []
            for seed in range(args.seeds):
                planner = make_planner(name)
                times.append(solve(planner, problem, np.random.default_rng(seed)).metrics.planning_time_s)
            row[name] = stats(times)
        out[world.name] = row
    return out


def astar_large_section(args) -> dict:
    grid = load_movingai_map(LARGE)
    rows = load_scenarios(LARGE.with_name(LARGE.stem + "-random-1.scen"))[: args.large_rows]
    times = []
    warm_up_kernels()
    for r in rows:
        problem = Problem.from_cells(grid, r.start_cell(grid.height), r.goal_cell(grid.height), 0.0)
        t0 = time.perf_counter()
        AStar().plan(problem, np.random.default_rng(0))
        times.append(time.perf_counter() - t0)
    return {"map": LARGE.name, "size": [grid.width, grid.height], "rows": len(rows), **stats(times)}


def astar_aws_section(args, repeats: int = 5) -> dict:
    grid = load_world(AWS).grid
    clearance = 0.25
    start, goal = far_apart_cells(grid, np.random.default_rng(0), clearance)
    problem = Problem.from_cells(grid, start, goal, clearance)
    warm_up_kernels()
    whole, table, search = [], [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        path = AStar().plan(problem, np.random.default_rng(0))
        whole.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        ok = move_table(problem)
        table.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        grid_path(problem, ok)
        search.append(time.perf_counter() - t0)
    ms = lambda ts: round(float(np.median(ts)) * 1000, 3)  # noqa: E731
    return {
        "map": "aws_small_warehouse",
        "size": [grid.width, grid.height],
        "cell_size_m": grid.cell_size_m,
        "clearance_m": clearance,
        "start": list(start),
        "goal": list(goal),
        "repeats": repeats,
        "whole_ms": ms(whole),
        "move_table_ms": ms(table),
        "search_ms": ms(search),
        "nodes": path.nodes,
        "length_m": round(path.length_m, 9),
    }


def scen_rows_section(args, n_rows: int = 10) -> dict:
    grid = load_movingai_map(LARGE)
    rows = load_scenarios(LARGE.with_name(LARGE.stem + "-random-1.scen"))
    rows = sorted(rows, key=lambda r: -r.optimal_length)[:n_rows]
    out: dict = {"map": LARGE.name, "clearance_m": args.clearance, "rows": n_rows}
    for name in ("thetastar", "optimal", "apso"):
        times, lengths = [], []
        for r in rows:
            s, g = r.start_cell(grid.height), r.goal_cell(grid.height)
            problem = Problem.from_cells(grid, s, g, args.clearance)
            plan = solve(make_planner(name), problem, np.random.default_rng(0))
            times.append(plan.metrics.planning_time_s)
            lengths.append(round(plan.path.length_m, 9))
        out[name] = {**med_max(times), "lengths_m": lengths}
    return out


SAMPLING_FLOORS = {  # floor name: the random warehouse's layout
    "default": WarehouseParams(),  # ~30 % blocked
    "dense": WarehouseParams(clutter=0.05),  # 5 % of the free cells one-cell pallets: ~33-35 % blocked
}
SAMPLING_TARGET = 0.95  # issue 17: a path in >= 95 % of the seeds, each within its budget


def sampling_large_section(args, size: int = 400) -> dict:
    """rrt, birrt and prm on `--maps` random `size` x `size` warehouses per floor of
    `--sampling-floors` (map k from seed k, its far-apart pair from seed k, planner seed k), at
    their default `SamplingParams`: per planner the share of seeds solved within the wall-time
    budget (the issue's measure), wall and CPU time (`time.process_time`, which a shared
    machine disturbs less) per call, and the share solved within the budget in CPU time.
    `--sampling-time-limit` runs them with a longer wall budget, to see on a loaded machine
    the CPU each seed needs; the shares still count against the planners' own budget."""
    budget = SamplingParams().time_limit_s
    params = SamplingParams(time_limit_s=args.sampling_time_limit or budget)
    out: dict = {"size": [size, size], "maps": args.maps, "clearance_m": args.clearance,
                 "time_limit_s": budget, "run_time_limit_s": params.time_limit_s,
                 "target_share": SAMPLING_TARGET}
    for floor in args.sampling_floors.split(","):
        problems, share = [], []
        for k in range(args.maps):
            grid = random_warehouse(size, size, np.random.default_rng(k), SAMPLING_FLOORS[floor])
            start, goal = far_apart_cells(grid, np.random.default_rng(k), args.clearance)
            problems.append(Problem.from_cells(grid, start, goal, args.clearance))
            share.append(grid.blocked_cells / (size * size))
        row: dict = {"blocked_share": [round(b, 4) for b in share]}
        for name in SAMPLING:
            make_planner(name).warm_up(problems[0])  # an internal problem, never this one
            times, cpu, ok = [], [], []
            for k, problem in enumerate(problems):
                planner = type(make_planner(name))(params)
                t0, c0 = time.perf_counter(), time.process_time()
                try:
                    path = planner.plan(problem, np.random.default_rng(k))
                    ok.append(bool(problem.collision.path_valid(path.waypoints)))
                except PlanningError:
                    ok.append(False)
                times.append(time.perf_counter() - t0)
                cpu.append(time.process_time() - c0)
            t, good = np.asarray(times), np.asarray(ok)
            within = float(np.mean(good & (t <= budget)))
            row[name] = {
                "success_rate": round(float(np.mean(good)), 3),
                "success_within_budget": round(within, 3),
                "target_met": within >= SAMPLING_TARGET,
                # what a quiet machine would see: the CPU each call used within the budget
                "success_within_budget_cpu": round(float(np.mean(good & (np.asarray(cpu) <= budget))), 3),
                "solved": [bool(v) for v in good],
                "wall_s": [round(v, 3) for v in times],
                "cpu_s": [round(v, 3) for v in cpu],
                **med_max(times),
                "cpu_median_ms": round(float(np.median(cpu)) * 1000, 3),
                "cpu_max_ms": round(float(np.max(cpu)) * 1000, 3),
                "load_1min": round(os.getloadavg()[0], 2),
            }
            print(json.dumps({floor: {name: row[name]}}), file=sys.stderr, flush=True)
        out[floor] = row
    return out


def sampling_paper_section(args) -> dict:
    out = {}
    for world in list_worlds():
        problem = Problem.from_cells(world.grid, world.start_cell, world.goal_cell, args.clearance)
        row = {}
        for name in SAMPLING:
            nodes, motion, fails = [], [], 0
            for seed in range(args.seeds):
                try:
                    m = solve(make_planner(name), problem, np.random.default_rng(seed)).metrics
                except PlanningError:
                    fails += 1
                    continue
                nodes.append(m.nodes)
                motion.append(m.motion_time_s)
            row[name] = {
                "median_nodes": float(np.median(nodes)) if nodes else None,
                "median_motion_time_s": round(float(np.median(motion)), 3) if motion else None,
                "failures": fails,
            }
        out[world.name] = row
    return out


def fine_maps_section(args) -> dict:
    """Every planner of `--fine-algorithms` on `--fine-maps` at the clearance: `--pairs` far-apart
    pairs (`far_apart_cells`, pair k from seed k) x `--fine-seeds` planner seeds. Per map and
    planner: the median over pairs of each pair's median time, and the max; per pair the median
    cost (Eq. 33 / the problem's objective) and, for every planner but `optimal`, its gap to
    `optimal`'s cost on that pair in per cent. A planner that gives up (a sampling planner out
    of its budget) counts as a miss: `pair_solved` says how many runs of each pair found a
    path, and its costs and gaps come from those runs (None when none did). `median_cpu_s`: the
    same medians of the process (CPU) time of `solve` after a warm-up (the plan and solve's exact
    path check), which a shared machine disturbs less than wall time. Nothing is cached between
    calls: every plan builds its own move table, distance transform and summed-area table."""
    out: dict = {
        "clearance_m": args.clearance, "pairs": args.pairs, "seeds": args.fine_seeds,
        "once": [a for a in args.once.split(",") if a],
        "load_average": list(os.getloadavg()),
    }
    for name in args.fine_maps.split(","):
        path, cell = FINE_MAPS[name]
        grid = load_world(path, cell).grid
        problems = []
        for k in range(args.pairs):
            s, g = far_apart_cells(grid, np.random.default_rng(k), args.clearance)
            problems.append(Problem.from_cells(grid, s, g, args.clearance))
        row: dict = {"size": [grid.width, grid.height], "cell_size_m": grid.cell_size_m}
        costs: dict = {}
        for alg in args.fine_algorithms.split(","):
            pair_times, pair_cpu, pair_costs, pair_solved = [], [], [], []
            once = alg in args.once.split(",")
            runs = 1 if once else args.fine_seeds
            for problem in problems:
                ts, cpus, cs = [], [], []
                for seed in range(runs):
                    planner = make_planner(alg)
                    warm = getattr(planner, "warm_up", None)
                    if warm is not None:  # solve warms up again, at no cost
                        warm(problem)
                    t0, c0 = time.perf_counter(), time.process_time()
                    try:
                        plan = solve(planner, problem, np.random.default_rng(seed))
                    except PlanningError:  # a sampling planner out of budget: a miss, not a crash
                        ts.append(time.perf_counter() - t0)
                        cpus.append(time.process_time() - c0)
                        continue
                    cpus.append(time.process_time() - c0)
                    ts.append(plan.metrics.planning_time_s)
                    cs.append(problem.cost_s(plan.path))
                pair_times.append(float(np.median(ts)))
                pair_cpu.append(float(np.median(cpus)))
                pair_costs.append(float(np.median(cs)) if cs else None)
                pair_solved.append(len(cs))
            costs[alg] = pair_costs
            row[alg] = {
                "median_s": round(float(np.median(pair_times)), 4),
                "max_s": round(float(np.max(pair_times)), 4),
                "pair_median_s": [round(t, 4) for t in pair_times],
                "median_cpu_s": round(float(np.median(pair_cpu)), 4),
                "pair_median_cpu_s": [round(t, 4) for t in pair_cpu],
                "pair_cost_s": [None if c is None else round(c, 6) for c in pair_costs],
                "runs_per_pair": runs,
                "pair_solved": pair_solved,
            }
            if alg in SAMPLING:
                row[alg]["time_limit_s"] = SamplingParams().time_limit_s
        if "optimal" in costs:
            for alg, cs in costs.items():
                if alg != "optimal":
                    gaps = [None if c is None or o is None else 100 * (c / o - 1)
                            for c, o in zip(cs, costs["optimal"], strict=True)]
                    known = [g for g in gaps if g is not None]
                    row[alg]["gap_pct"] = [None if g is None else round(g, 4) for g in gaps]
                    row[alg]["median_gap_pct"] = round(float(np.median(known)), 4) if known else None
                    row[alg]["max_gap_pct"] = round(float(np.max(known)), 4) if known else None
        row["load_1min"] = round(os.getloadavg()[0], 2)
        out[name] = row
        print(json.dumps({name: row}), file=sys.stderr, flush=True)
    out["load_average_end"] = list(os.getloadavg())
    return out


def cells_m(problem: Problem, cells: np.ndarray) -> np.ndarray:
    """A* chain of cells as AStar's waypoints (metres, exact ends)."""
    return cells_to_path(problem, cells)


def _cpu(fn, repeats: int):
    """(the median CPU time of `repeats` calls of fn, its last result)."""
    ts, out = [], None
    for _ in range(repeats):
        c0 = time.process_time()
        out = fn()
        ts.append(time.process_time() - c0)
    return float(np.median(ts)), out


def fine_search_section(args, repeats: int = 3) -> dict:
    """See the module docstring: before (full grid) and after (scaled) per pair, one process."""
    from planner.search.astar import astar_cells
    from planner.search.thetastar import ThetaStar, fine_path, warm_up_theta

    warm_up_kernels()
    warm_up_theta()
    out: dict = {"clearance_m": args.clearance, "pairs": args.pairs, "repeats": repeats,
                 "load_average": list(os.getloadavg())}
    theta = ThetaStar()
    for name in args.fine_maps.split(","):
        path, cell = FINE_MAPS[name]
        grid = load_world(path, cell).grid
        row: dict = {"size": [grid.width, grid.height], "cell_size_m": grid.cell_size_m, "pairs": []}
        for k in range(args.pairs):
            s, g = far_apart_cells(grid, np.random.default_rng(k), args.clearance)
            problem = Problem.from_cells(grid, s, g, args.clearance)
            t_old, old = _cpu(lambda p=problem: grid_path(p), repeats)
            t_new, new = _cpu(lambda p=problem: astar_cells(p), repeats)
            l_old = float(np.hypot(*np.diff(old, axis=0).T).sum())
            l_new = float(np.hypot(*np.diff(new, axis=0).T).sum())
            tt_old, th_old = _cpu(lambda p=problem: fine_path(p), repeats)
            tt_new, th_new = _cpu(lambda p=problem: theta.plan(p, np.random.default_rng(0)).waypoints,
                                  repeats)
            c_old = problem.cost_s(PlanPath(th_old))
            c_new = problem.cost_s(PlanPath(th_new))
            row["pairs"].append({
                "astar_cpu_s": [round(t_old, 4), round(t_new, 4)],
                "astar_length_cells": [round(l_old, 9), round(l_new, 9)],
                "astar_length_rel_diff": abs(l_new - l_old) / l_old,
                "astar_same_cells": bool(np.array_equal(old, new)),
                "astar_cost_s": [round(problem.cost_s(PlanPath(cells_m(problem, old))), 6),
                                 round(problem.cost_s(PlanPath(cells_m(problem, new))), 6)],
                "thetastar_cpu_s": [round(tt_old, 4), round(tt_new, 4)],
                "thetastar_cost_s": [round(c_old, 6), round(c_new, 6)],
                "thetastar_cost_change_pct": round(100 * (c_new / c_old - 1), 4),
                "thetastar_valid": bool(problem.collision.path_valid(th_new)),
            })
        for key in ("astar_cpu_s", "thetastar_cpu_s"):
            pairs = row["pairs"]
            row[f"median_{key}"] = [round(float(np.median([p[key][i] for p in pairs])), 4) for i in (0, 1)]
        row["max_astar_length_rel_diff"] = max(p["astar_length_rel_diff"] for p in row["pairs"])
        row["load_1min"] = round(os.getloadavg()[0], 2)
        out[name] = row
        print(json.dumps({name: row}), file=sys.stderr, flush=True)
    out["load_average_end"] = list(os.getloadavg())
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", default=",".join(SECTIONS), help=f"sections, of {', '.join(SECTIONS)}")
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--algorithms", default="astar,apso")
    parser.add_argument("--clearance", type=float, default=0.25)
    parser.add_argument("--large-rows", type=int, default=50, help="scenario rows timed on the large map")
    parser.add_argument("--maps", type=int, default=10, help="400 x 400 maps per floor (sampling_large)")
    parser.add_argument("--sampling-time-limit", type=float, default=None,
                        help="run sampling_large with this wall budget [s] (default: the planners' own; "
                        "a shared machine's load makes wall time run out first)")
    parser.add_argument("--sampling-floors", default=",".join(SAMPLING_FLOORS), help="default,dense")
    parser.add_argument("--fine-maps", default=",".join(FINE_MAPS), help=f"of {', '.join(FINE_MAPS)}")
    parser.add_argument("--fine-algorithms", default=",".join(FINE_ALGORITHMS))
    parser.add_argument("--pairs", type=int, default=4, help="far-apart pairs per fine map")
    parser.add_argument("--fine-seeds", type=int, default=3, help="planner seeds per pair on fine maps")
    parser.add_argument("--once", default="", help="fine-map planners run once per pair (deterministic ones)")
    args = parser.parse_args(argv)
    only = [s.strip() for s in args.only.split(",") if s.strip()]
    unknown = sorted(set(only) - set(SECTIONS))
    if unknown:
        parser.error(f"unknown section(s) {', '.join(unknown)} (known: {', '.join(SECTIONS)})")
    floors = sorted(set(args.sampling_floors.split(",")) - set(SAMPLING_FLOORS))
    if floors:
        parser.error(f"unknown floor(s) {', '.join(floors)} (known: {', '.join(SAMPLING_FLOORS)})")
    limit = args.sampling_time_limit
    if limit is not None and not (math.isfinite(limit) and limit > 0):
        parser.error(f"--sampling-time-limit must be a finite number > 0 s, got {limit!r}")
    maps = sorted(set(args.fine_maps.split(",")) - set(FINE_MAPS))
    if maps:
        parser.error(f"unknown fine map(s) {', '.join(maps)} (known: {', '.join(FINE_MAPS)})")
    out: dict = {
        "machine": {
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "platform": platform.platform(),
        },
        "clearance_m": args.clearance,
        "seeds": args.seeds,
    }
    if "paper" in only:
        out["paper_worlds"] = paper_section(args)
    if "astar_large" in only and LARGE.exists():
        out["astar_large"] = astar_large_section(args)
    if "astar_aws" in only:
        out["astar_aws"] = astar_aws_section(args)
    if "scen_rows" in only:
        out["scen_rows"] = scen_rows_section(args)
    if "sampling_large" in only:
        out["sampling_large"] = sampling_large_section(args)
    if "sampling_paper" in only:
        out["sampling_paper"] = sampling_paper_section(args)
    if "fine_maps" in only:
        out["fine_maps"] = fine_maps_section(args)
    if "fine_search" in only:
        out["fine_search"] = fine_search_section(args)
    json.dump(out, sys.stdout, indent=1)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
