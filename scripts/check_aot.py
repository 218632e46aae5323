"""Ahead-of-time kernels against numba's jit: the same paths, bit for bit.

    python scripts/check_aot.py [--algorithms apso,astar,thetastar,optimal] [--fine-pairs 3]

Plans every algorithm on the six paper maps (c = 0.25, seed 0) and on random far-apart pairs
of the turtlebot3 map (tests/data/rosmaps, 0.05 m cells), once with the ahead-of-time module
(planner/geometry/aot.py) and once with every kernel on the jit, in this process. Prints JSON:
per case whether waypoints and metrics (planning time aside) are identical, and how many
kernel calls the ahead-of-time module served. Exits 1 on any difference.
"""

from __future__ import annotations

import argparse
import json
import sys
from contextlib import contextmanager
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from planner.base import solve  # noqa: E402
from planner.geometry import jit  # noqa: E402
from planner.problem import Problem  # noqa: E402
from planner.registry import make_planner  # noqa: E402
from worlds.catalog import load_world  # noqa: E402
from worlds.rosmap import load_ros_map  # noqa: E402

FINE = ROOT / "tests" / "data" / "rosmaps" / "turtlebot3_world" / "map.yaml"


@contextmanager
def jit_only():
    saved = {k: v._aot for k, v in jit.REGISTRY.items()}
    for v in jit.REGISTRY.values():
        v._aot = {}
    try:
        yield
    finally:
        for k, v in jit.REGISTRY.items():
            v._aot = saved.get(k)


def same(problem: Problem, algorithm: str) -> dict:
    with jit.record_calls() as seen:
        a = solve(make_planner(algorithm), problem, np.random.default_rng(0))
    served = sum(1 for name, key in seen if key in (jit.REGISTRY[name]._aot or {}))
    with jit_only():
        b = solve(make_planner(algorithm), problem, np.random.default_rng(0))
    ma, mb = a.metrics.to_dict(), b.metrics.to_dict()
    for m in (ma, mb):
        m.pop("planning_time_s", None)
        m.pop("objective_s", None)
    return {"identical": bool(np.array_equal(a.path.waypoints, b.path.waypoints) and ma == mb),
            "kernel_types_called": len(seen), "served_ahead_of_time": served}


def fine_pairs(n: int) -> tuple:
    grid = load_ros_map(FINE)
    free = np.argwhere(~grid.blocked)
    rng = np.random.default_rng(7)
    pairs = []
    while len(pairs) < n:
        (j0, i0), (j1, i1) = free[rng.integers(len(free), size=2)]
        cells = ((int(i0) + 1, int(j0) + 1), (int(i1) + 1, int(j1) + 1))
        if abs(cells[0][0] - cells[1][0]) + abs(cells[0][1] - cells[1][1]) < 60:
            continue
        try:
            p = Problem.from_cells(grid, cells[0], cells[1], 0.1)
            solve(make_planner("astar"), p, np.random.default_rng(0))
        except Exception:  # noqa: BLE001 - blocked or unreachable at this clearance: draw again
            continue
        pairs.append((cells, p))
    return pairs


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--algorithms", default="apso,astar,thetastar,optimal")
    ap.add_argument("--fine-pairs", type=int, default=3)
    args = ap.parse_args(argv)
    from planner.geometry.aot import allow_build

    allow_build()  # build a missing module, as the CLI does
    cases = {}
    for name in ("map1", "map2", "map3", "map4", "map5", "map6"):
        w = load_world(name)
        p = Problem.from_cells(w.grid, w.start_cell, w.goal_cell, 0.25)
        for alg in args.algorithms.split(","):
            cases[f"{name}/{alg}"] = same(p, alg)
    for cells, p in fine_pairs(args.fine_pairs):
        for alg in args.algorithms.split(","):
            cases[f"turtlebot3 {cells}/{alg}"] = same(p, alg)
    ok = all(c["identical"] for c in cases.values())
    print(json.dumps({"all_identical": ok, "cases": cases}, indent=1))
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
