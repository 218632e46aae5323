"""Simulation speed: the robot alone on a floor (the physical limit) vs a full paper-map run.

    PYTHONPATH=. python scripts/bench_sim.py [--world map1] [--algorithm apso] [--seed 0] [--repeats 5]

Prints one JSON object. Measured side by side in one process, interleaved (limit, run without
logging, run with logging, limit, ...) so that load from other processes hits all three alike;
the figures are medians over the repeats.

- limit: `stepSimulation` of the robot alone on a plane at the same time step, wheels driving a
  wide circle (`limit_*`) and standing still (`limit_idle_*`); real-time factor = steps/s x step.
  A rolling wheel keeps a 4-point contact manifold with the floor, a standing one 1 point, so
  the driving robot is the slower, and the honest, limit.
- run: `execute` of the planned path on the extruded map (control loop, tracker, contact
  checks), and the same plus `write_recording` of the rerun file.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from controller.limits import RobotLimits
from controller.timing import parameterise
from planner.base import solve
from planner.problem import Problem
from planner.registry import make_planner
from sim.bullet import p
from sim.execute import ExecutionConfig, execute
from sim.recording import write_recording
from sim.robot import Robot
from worlds.catalog import load_world


def robot_alone_steps_per_s(config: ExecutionConfig, steps: int, wheels: tuple[float, float]) -> float:
    client = p.connect(p.DIRECT)
    try:
        p.setPhysicsEngineParameter(
            fixedTimeStep=config.time_step_s, deterministicOverlappingPairs=1, physicsClientId=client
        )
        p.setGravity(0, 0, -9.81, physicsClientId=client)
        plane = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=client)
        p.createMultiBody(0.0, plane, physicsClientId=client)
        robot = Robot(client, (0.0, 0.0, 0.0), config.spec)
        robot.set_wheel_speeds(*wheels)
        for _ in range(48):
            p.stepSimulation(physicsClientId=client)
        t0 = time.perf_counter()
        for _ in range(steps):
            p.stepSimulation(physicsClientId=client)
        return steps / (time.perf_counter() - t0)
    finally:
        p.disconnect(physicsClientId=client)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="map1")
    ap.add_argument("--algorithm", default="apso")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--limit-steps", type=int, default=20000)
    args = ap.parse_args(argv)

    world = load_world(args.world)
    problem = Problem.from_cells(world.grid, world.start_cell, world.goal_cell)
    plan = solve(make_planner(args.algorithm), problem, np.random.default_rng(args.seed))
    config = ExecutionConfig()
    trajectory = parameterise(plan.path, RobotLimits())

    limit, idle, bare, logged, bare_sps = [], [], [], [], []
    rec_s = []
    with tempfile.TemporaryDirectory() as tmp:
        rrd = Path(tmp) / "bench.rrd"
        execute(world.grid, trajectory, config)  # warm caches once
        for _ in range(args.repeats):
            limit.append(robot_alone_steps_per_s(config, args.limit_steps, (12.0, 14.0)))  # circle, 0.65 m/s
            idle.append(robot_alone_steps_per_s(config, args.limit_steps, (0.0, 0.0)))  # standing
            ex = execute(world.grid, trajectory, config)
            bare.append(ex.simulated_s / ex.wall_time_s)
            bare_sps.append(ex.physics_steps / ex.wall_time_s)
            ex = execute(world.grid, trajectory, config)
            t0 = time.perf_counter()
            write_recording(rrd, world.grid, trajectory, ex)
            rec = time.perf_counter() - t0
            rec_s.append(rec)
            logged.append(ex.simulated_s / (ex.wall_time_s + rec))
    med = statistics.median
    limit_rtf = med(limit) * config.time_step_s
    out = {
        "world": args.world,
        "algorithm": args.algorithm,
        "seed": args.seed,
        "repeats": args.repeats,
        "time_step_s": config.time_step_s,
        "control_hz": 1.0 / config.control_dt_s,
        "simulated_s": ex.simulated_s,
        "physics_steps": ex.physics_steps,
        "shelf_boxes": ex.shelf_boxes,
        "body_count": ex.body_count,
        "limit_steps_per_s": med(limit),
        "limit_real_time_factor": limit_rtf,
        "limit_idle_steps_per_s": med(idle),
        "limit_idle_real_time_factor": med(idle) * config.time_step_s,
        "ratio_run_to_idle_limit": med(bare) / (med(idle) * config.time_step_s),
        "ratio_run_with_rrd_to_idle_limit": med(logged) / (med(idle) * config.time_step_s),
        "run_steps_per_s": med(bare_sps),
        "run_real_time_factor": med(bare),
        "run_with_rrd_real_time_factor": med(logged),
        "recording_wall_s": med(rec_s),
        "ratio_run_to_limit": med(bare) / limit_rtf,
        "ratio_run_with_rrd_to_limit": med(logged) / limit_rtf,
        "goal": {"ratio_run_to_limit": 0.6, "ratio_run_with_rrd_to_limit": 0.45},
        "samples": {
            "limit_steps_per_s": limit,
            "limit_idle_steps_per_s": idle,
            "run_rtf": bare,
            "run_with_rrd_rtf": logged,
        },
        "machine": {
            "cpus": os.cpu_count(),
            "python": sys.version.split()[0],
            "platform": platform.platform(),
        },
    }
    json.dump(out, sys.stdout, indent=1)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
