"""Fingerprints of headless runs, to show that a change to the physics side leaves them bit for bit.

    python scripts/run_fingerprints.py [--maps map1,...,map6,nav2_warehouse] [--solver-iterations N]

For each map: APSO (seed 0) plans the map's pair (the shipped worlds' start and goal; Nav2's
warehouse: issue 17's pair (771,135) -> (634,1566)), ruckig times it, `execute` drives it, and
one JSON object is printed: simulated time (repr), contacts, physics steps, the steps whose
contact query was skipped, a SHA-256 over every per-tick sample array and the node arrivals,
the largest cross-track error, the largest |robot - reference| (tracking deviation), the final
position error, and the stepping loop's CPU per step. Run
it on two trees (PYTHONPATH=an older tree for the other) and compare the hashes.
`--solver-iterations N` runs with `ExecutionConfig(solver_iterations=N)` instead of the default
(20; pybullet's own is 50), to see what another count would change.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
from pathlib import Path

import numpy as np

import sim.execute as execute_module
from controller.limits import RobotLimits
from controller.timing import parameterise
from planner.base import solve
from planner.problem import Problem
from planner.registry import make_planner
from worlds.catalog import load_world

ROOT = Path(__file__).resolve().parents[1]
NAV2 = ROOT / "tests" / "data" / "rosmaps" / "nav2_warehouse" / "warehouse.yaml"


def fingerprint(name: str, config: execute_module.ExecutionConfig) -> dict:
    if name == "nav2_warehouse":
        world, start, goal = load_world(NAV2), (771, 135), (634, 1566)
    else:
        world = load_world(name)
        start, goal = world.start_cell, world.goal_cell
    plan = solve(make_planner("apso"), Problem.from_cells(world.grid, start, goal), np.random.default_rng(0))
    ex = execute_module.execute(world.grid, parameterise(plan.path, RobotLimits()), config)
    s = ex.samples
    h = hashlib.sha256()
    for key in sorted(ex.samples):
        h.update(key.encode())
        h.update(np.ascontiguousarray(ex.samples[key]).tobytes())
    h.update(np.ascontiguousarray(ex.node_arrival_s).tobytes())
    return {
        "map": name,
        "simulated_s": repr(ex.simulated_s),
        "collisions": ex.collisions,
        "contact_steps": ex.contact_steps,
        "physics_steps": ex.physics_steps,
        "unqueried_steps": getattr(ex, "unqueried_steps", None),  # None: a tree without the gate
        "samples_sha256": h.hexdigest(),
        "max_cross_track_m": ex.max_cross_track_m,
        # the largest |robot - reference| over the ticks: the tracking deviation
        "max_position_error_m": float(np.max(np.hypot(s["x_m"] - s["ref_x_m"], s["y_m"] - s["ref_y_m"]))),
        "final_position_error_m": ex.final_position_error_m,
        "loop_cpu_us_per_step": 1e6 * ex.cpu_time_s / ex.physics_steps,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", default="map1,map2,map3,map4,map5,map6,nav2_warehouse")
    ap.add_argument("--solver-iterations", type=int, default=None, metavar="N")
    args = ap.parse_args(argv)
    config = execute_module.ExecutionConfig()
    if args.solver_iterations is not None:
        if args.solver_iterations < 1:
            print(f"--solver-iterations must be >= 1, got {args.solver_iterations}", file=sys.stderr)
            return 2
        config = execute_module.ExecutionConfig(solver_iterations=args.solver_iterations)
    runs = [fingerprint(name, config) for name in args.maps.split(",") if name]
    load = os.getloadavg()[0]
    out = {"solver_iterations": config.solver_iterations, "runs": runs, "load_average_1min": load}
    json.dump(out, sys.stdout, indent=1)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
