"""Simulation speed: the robot alone on a floor (the physical limit) vs a full paper-map run.

    PYTHONPATH=. python scripts/bench_sim.py [--world map1] [--algorithm apso] [--seed 0] [--repeats 5]

Prints one JSON object. Measured side by side in one process, interleaved (limit, run without
logging, run with logging, limit, ...) so that load from other processes hits all three alike;
the figures are medians over the repeats, both in wall-clock time (`wall`) and in this process's
CPU time (`cpu`, which other processes on a busy machine disturb much less).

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
from sim.execute import ExecutionConfig, configure_engine, execute
from sim.recording import write_recording
from sim.robot import Robot
from worlds.catalog import load_world


def robot_alone_steps_per_s(
    config: ExecutionConfig, steps: int, wheels: tuple[float, float]
) -> tuple[float, float]:
    """(steps per wall second, steps per CPU second) of the robot alone on a plane."""
    client = p.connect(p.DIRECT)
    try:
        configure_engine(client, config)  # the run's engine settings
        p.setGravity(0, 0, -9.81, physicsClientId=client)
        plane = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=client)
        p.createMultiBody(0.0, plane, physicsClientId=client)
        robot = Robot(client, (0.0, 0.0, 0.0), config.spec)
        robot.set_wheel_speeds(*wheels)
        for _ in range(48):
            p.stepSimulation(physicsClientId=client)
        t0 = time.perf_counter()
        c0 = time.process_time()
        for _ in range(steps):
            p.stepSimulation(physicsClientId=client)
        return (steps / (time.perf_counter() - t0), steps / (time.process_time() - c0))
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

    dt = config.time_step_s
    # samples[clock][name]: real-time factors per repeat, clock "wall" or "cpu"
    samples = {
        clock: {k: [] for k in ("limit_driving", "limit_idle", "run", "run_with_rrd")}
        for clock in ("wall", "cpu")
    }
    rec_wall = []
    with tempfile.TemporaryDirectory() as tmp:
        rrd = Path(tmp) / "bench.rrd"
        execute(world.grid, trajectory, config)  # warm caches once
        for _ in range(args.repeats):
            for name, wheels in (("limit_driving", (12.0, 14.0)), ("limit_idle", (0.0, 0.0))):
                wall_sps, cpu_sps = robot_alone_steps_per_s(config, args.limit_steps, wheels)
                samples["wall"][name].append(wall_sps * dt)
                samples["cpu"][name].append(cpu_sps * dt)
            ex = execute(world.grid, trajectory, config)
            samples["wall"]["run"].append(ex.simulated_s / ex.wall_time_s)
            samples["cpu"]["run"].append(ex.simulated_s / ex.cpu_time_s)
            ex = execute(world.grid, trajectory, config)
            t0, c0 = time.perf_counter(), time.process_time()
            write_recording(rrd, world.grid, trajectory, ex)
            rec, rec_cpu = time.perf_counter() - t0, time.process_time() - c0
            rec_wall.append(rec)
            samples["wall"]["run_with_rrd"].append(ex.simulated_s / (ex.wall_time_s + rec))
            samples["cpu"]["run_with_rrd"].append(ex.simulated_s / (ex.cpu_time_s + rec_cpu))
    med = statistics.median
    figures = {}
    for clock, rows in samples.items():
        m = {k: med(v) for k, v in rows.items()}
        figures[clock] = {
            "limit_driving_rtf": m["limit_driving"],
            "limit_driving_steps_per_s": m["limit_driving"] / dt,
            "limit_idle_rtf": m["limit_idle"],
            "limit_idle_steps_per_s": m["limit_idle"] / dt,
            "run_rtf": m["run"],
            "run_steps_per_s": ex.physics_steps / ex.simulated_s * m["run"],
            "run_with_rrd_rtf": m["run_with_rrd"],
            "ratio_run_to_driving_limit": m["run"] / m["limit_driving"],
            "ratio_run_with_rrd_to_driving_limit": m["run_with_rrd"] / m["limit_driving"],
            "ratio_run_to_idle_limit": m["run"] / m["limit_idle"],
            "ratio_run_with_rrd_to_idle_limit": m["run_with_rrd"] / m["limit_idle"],
        }
    out = {
        "world": args.world,
        "algorithm": args.algorithm,
        "seed": args.seed,
        "repeats": args.repeats,
        "time_step_s": dt,
        "control_hz": 1.0 / config.control_dt_s,
        "simulated_s": ex.simulated_s,
        "physics_steps": ex.physics_steps,
        "shelf_boxes": ex.shelf_boxes,
        "body_count": ex.body_count,
        "recording_wall_s": med(rec_wall),
        "goal": {"ratio_run_to_limit": 0.6, "ratio_run_with_rrd_to_limit": 0.45},
        "wall": figures["wall"],
        "cpu": figures["cpu"],
        "samples": samples,
        "machine": {
            "cpus": os.cpu_count(),
            "load_average_1min": os.getloadavg()[0],
            "python": sys.version.split()[0],
            "platform": platform.platform(),
        },
    }
    json.dump(out, sys.stdout, indent=1)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
