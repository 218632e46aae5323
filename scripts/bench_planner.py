"""Planning-time benchmark: median and p90 per algorithm per paper world, and A* on a large map.

    python scripts/bench_planner.py [--seeds 20] [--algorithms astar,apso] [--clearance 0.25]

Prints one JSON object. Kernels are compiled (or loaded from numba's cache) before timing;
each figure is the wall time of the planner call alone, as `planning_time_s` reports it.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from planner.astar import AStar
from planner.base import solve
from planner.problem import Problem
from planner.registry import make_planner
from worlds.catalog import list_worlds
from worlds.movingai import load_movingai_map, load_scenarios

ROOT = Path(__file__).resolve().parents[1]
LARGE = ROOT / "tests" / "data" / "movingai" / "warehouse-20-40-10-2-2.map"


def stats(ts: list[float]) -> dict:
    a = np.asarray(ts) * 1000
    return {"median_ms": round(float(np.median(a)), 3), "p90_ms": round(float(np.percentile(a, 90)), 3)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--algorithms", default="astar,apso")
    parser.add_argument("--clearance", type=float, default=0.25)
    parser.add_argument("--large-rows", type=int, default=50, help="scenario rows timed on the large map")
    args = parser.parse_args(argv)
    out: dict = {
        "machine": {
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "platform": platform.platform(),
        },
        "clearance_m": args.clearance,
        "seeds": args.seeds,
        "paper_worlds": {},
    }
    for world in list_worlds():
        problem = Problem.from_cells(world.grid, world.start_cell, world.goal_cell, args.clearance)
        row = {}
        for name in args.algorithms.split(","):
            times = []
            for seed in range(args.seeds):
                planner = make_planner(name)
                times.append(solve(planner, problem, np.random.default_rng(seed)).metrics.planning_time_s)
            row[name] = stats(times)
        out["paper_worlds"][world.name] = row
    if LARGE.exists():
        grid = load_movingai_map(LARGE)
        rows = load_scenarios(LARGE.with_name(LARGE.stem + "-random-1.scen"))[: args.large_rows]
        times = []
        for r in rows:
            problem = Problem.from_cells(grid, r.start_cell(grid.height), r.goal_cell(grid.height), 0.0)
            t0 = time.perf_counter()
            AStar().plan(problem, np.random.default_rng(0))
            times.append(time.perf_counter() - t0)
        out["astar_large"] = {
            "map": LARGE.name,
            "size": [grid.width, grid.height],
            "rows": len(rows),
            **stats(times),
        }
    json.dump(out, sys.stdout, indent=1)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
