"""Simulation speed per map: a full run's real-time factor against the robot alone on a floor.

    PYTHONPATH=. python scripts/bench_sim.py [--maps map1,warehouse,racks400] [--repeats 5]

Prints one JSON object. For each map, measured side by side in one process and interleaved
(limit, run, run with recording, limit, ...) so that load from other processes hits them alike;
the figures are medians over the repeats, in wall-clock time (`wall`) and in this process's CPU
time (`cpu`, which other processes on a busy machine disturb much less).

- limit: `stepSimulation` of the robot alone on a plane at the same time step, wheels driving a
  wide circle (`limit_driving`) and standing still (`limit_idle`); real-time factor = steps/s x
  step. A rolling wheel keeps more contact points than a standing one, so the driving robot is
  the slower, and the honest, limit.
- run: `execute` of the planned path on the extruded map (control loop, tracker, contact
  checks), and the same plus `write_recording` of the rerun file.
- `ratio_run_to_driving_limit` = run / limit: the target is >= 0.55 on every map.
- `loop_cpu_us_per_step`: CPU of the stepping loop per physics step on the map and on an empty
  map of its size (floor and walls only), the same trajectory: what the shelves cost a step;
  `unqueried_steps`: steps whose contact query was skipped (no obstacle within reach).

Maps:
- `map1`: the paper's map 1 (20 x 20, 88 blocked cells), APSO seed 0, start (1,1) -> goal (20,20).
- `warehouse`: tests/data/movingai/warehouse-20-40-10-2-2.map (340 x 164, 1 m cells), the
  scenario row with the longest optimal length (row 233 of the random scenarios, 381 m), APSO.
- `nav2_warehouse`: Nav2's warehouse.yaml (1006 x 1674 cells of 0.03 m), cells (771, 135) ->
  (634, 1566), APSO; with `--cli-runs nav2_warehouse` also `apso run` with its recording as a
  fresh process: wall and CPU time, peak memory, and where the time goes by stage (imports,
  numba start, map load, problem set-up, kernel load, plan, world build, physics, recording,
  write, other; `scripts/run_phases.py`) against issue 17's target (3 s, 250 MB; with the
  recording in a forked copy, the memory checked is the sum of both processes' peaks). With
  `--before-tree DIR` (e.g. `git archive OLD | tar -x -C DIR`) the same for an older tree,
  interleaved, and the ratios after / before.
- `racks400`: a 400 x 400 warehouse built here (`rack_grid`): double-deep rack rows 10 cells
  long with 2-cell gaps, 3-cell picking aisles, a 5-cell cross aisle every 11 rack rows, a
  6-cell free margin; free corner (3,3) -> free corner (398,398), APSO.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controller.limits import RobotLimits
from controller.timing import Trajectory, parameterise
from planner.base import solve
from planner.problem import Problem
from planner.registry import make_planner
from sim.bullet import p
from sim.execute import ExecutionConfig, configure_engine, execute
from sim.recording import write_recording
from sim.robot import Robot
from worlds.catalog import load_world
from worlds.grid import Grid
from worlds.movingai import load_movingai_map, load_scenarios

ROOT = Path(__file__).resolve().parents[1]
MOVINGAI = ROOT / "tests" / "data" / "movingai"
GOAL_RATIO = 0.55
NAV2 = ROOT / "tests" / "data" / "rosmaps" / "nav2_warehouse" / "warehouse.yaml"
RUN_TARGET = {"wall_s": 3.0, "max_rss_mb": 250.0}  # issue 17: `apso run` on the Nav2 warehouse


# Starts the timed command and reports its wall time, CPU and peak memory. Linux keeps a process's
# peak RSS across exec, and a fork starts from its parent's: a command started straight from this
# script (~130 MB with the Nav2 map loaded) would report at least that. Started from this small
# process instead, its peak is its own.
_LAUNCHER = """
import json, os, subprocess, sys, time
t0 = time.perf_counter()
proc = subprocess.Popen(sys.argv[2:])
_, status, usage = os.wait4(proc.pid, 0)
wall = time.perf_counter() - t0
with open(sys.argv[1], "w") as f:
    json.dump([status, wall, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024], f)  # KB on Linux
"""


def _one_process(args: list[str], env: dict | None, cwd: str) -> tuple[float, float, float, dict]:
    """(wall s, CPU s, peak RSS MB, JSON) of one fresh process, run in `cwd` (not in a source
    tree: `python -m` would import the tree it starts in before PYTHONPATH's), started by a small
    launcher process (`_LAUNCHER`). CPU and peak memory include the processes it waited for (the
    recording's forked copy: the larger of the two peaks)."""
    usage_file = Path(cwd) / "usage.json"
    launcher = [sys.executable, "-S", "-c", _LAUNCHER, str(usage_file)]
    proc = subprocess.Popen(
        launcher + args, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, env=env, cwd=cwd
    )
    out = proc.stdout.read()
    proc.wait()
    status, wall, cpu, rss = json.loads(usage_file.read_text())
    if status != 0:
        raise SystemExit(f"failed (status {status}): {' '.join(args)}")
    return wall, cpu, rss, json.loads(out)


def cli_run(case: Case, repeats: int, before_tree: str | None = None) -> dict:
    """`apso run` as a user runs it (a fresh process, recording on): median wall time, CPU time
    and peak resident memory; and, from as many fresh processes of `scripts/run_phases.py` (the
    same command with timers around its stages, interleaved with the plain runs), where the time
    goes: imports, numba start, map load, problem set-up, kernel load, plan, world build, physics,
    recording, write, other (medians per stage, wall and CPU seconds).

    `before_tree` (a source tree of an older commit) also measures that tree the same way,
    interleaved (`python -m sim.cli` with PYTHONPATH=tree for both trees then)."""
    script = Path(sys.executable).with_name("apso")
    trees = {"after": (None, [str(script)] if script.exists() else [sys.executable, "-m", "sim.cli"])}
    if before_tree is not None:
        trees = {
            label: ({**os.environ, "PYTHONPATH": tree}, [sys.executable, "-m", "sim.cli"])
            for label, tree in (("before", str(Path(before_tree).resolve())), ("after", str(ROOT)))
        }
    phases_cmd = [sys.executable, str(ROOT / "scripts" / "run_phases.py")]
    grid = case.grid
    runs = {label: {"wall": [], "cpu": [], "rss": [], "phases": []} for label in trees}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeats):
            for label, (env, cmd) in trees.items():
                r = runs[label]
                wall, cpu, rss, _ = _one_process(cmd + _cli_args(case, str(Path(tmp) / "run.rrd")), env, tmp)
                r["wall"].append(wall)
                r["cpu"].append(cpu)
                r["rss"].append(rss)
                ph_args = phases_cmd + _cli_args(case, str(Path(tmp) / "ph.rrd"))
                wall, cpu, rss, ph = _one_process(ph_args, env, tmp)
                ph.update(process_wall_s=wall, process_cpu_s=cpu, process_max_rss_mb=rss)
                r["phases"].append(ph)
    med = statistics.median
    out = {"name": case.name, "cells": grid.width * grid.height, "repeats": repeats, "target": RUN_TARGET}
    for label, r in runs.items():
        ph = r["phases"]
        fig = {
            "wall_s": med(r["wall"]),
            "cpu_s": med(r["cpu"]),
            "max_rss_mb": med(r["rss"]),
            "phases_s": {k: med([q["phases_s"][k] for q in ph]) for k in ph[-1]["phases_s"]},
            "phases_cpu_s": {k: med([q["phases_cpu_s"][k] for q in ph]) for k in ph[-1]["phases_cpu_s"]},
            "phases_process_wall_s": med([q["process_wall_s"] for q in ph]),
            "phases_process_cpu_s": med([q["process_cpu_s"] for q in ph]),
            "phases_process_max_rss_mb": med([q["process_max_rss_mb"] for q in ph]),
            "peak_rss_mb_after": ph[-1]["peak_rss_mb_after"],
            "rss_mb_after": ph[-1]["rss_mb_after"],
            "samples_wall_s": r["wall"],
            "samples_cpu_s": r["cpu"],
            "samples_max_rss_mb": r["rss"],
        }
        # With the recording written by a forked copy (sim.pipeline.RecordingWriter), the process's
        # peak above is the larger of the two; their sum (pages they share counted twice) bounds
        # what the command holds at once, and that is what the target is checked against.
        copy = [q.get("recording_process_peak_rss_mb") for q in ph]
        if all(c is not None for c in copy):
            own = [max(q["peak_rss_mb_after"].values()) for q in ph]
            fig["phases_own_peak_rss_mb"] = med(own)
            fig["phases_recording_process_peak_rss_mb"] = med(copy)
            fig["peak_rss_mb_both_processes"] = med([a + b for a, b in zip(own, copy, strict=True)])
        rss_checked = fig.get("peak_rss_mb_both_processes", fig["max_rss_mb"])
        fig["meets_target"] = (
            fig["wall_s"] <= RUN_TARGET["wall_s"] and rss_checked <= RUN_TARGET["max_rss_mb"]
        )
        if before_tree is None:
            out.update(fig)
        else:
            out[label] = fig
    if before_tree is not None:
        out["before_tree"] = before_tree
        out["after_over_before"] = {
            k: med(runs["after"][k]) / med(runs["before"][k]) for k in ("wall", "cpu", "rss")
        }
    return out


def _cli_args(case: Case, rrd: str) -> list[str]:
    world = str(NAV2) if case.name == "nav2_warehouse" else case.name
    return ["run", "--world", world, "--start", "{},{}".format(*case.start),
            "--goal", "{},{}".format(*case.goal), "--rrd", rrd, "--json"]


def rack_grid(size: int = 400, margin: int = 6) -> Grid:
    """A deterministic size x size warehouse floor of rack rows (see the module docstring)."""
    b = np.zeros((size, size), bool)
    for y in range(margin, size - margin):
        row = (y - margin) % 5  # rows 0-1: a double-deep rack, rows 2-4: a picking aisle
        if row < 2 and (y - margin) % 55 < 50:  # every 11th rack row gives way to a cross aisle
            for x in range(margin, size - margin):
                if (x - margin) % 12 < 10:
                    b[y, x] = True
    return Grid(b)


@dataclass(frozen=True)
class Case:
    name: str
    source: str
    grid: Grid
    start: tuple[int, int]
    goal: tuple[int, int]
    algorithm: str = "apso"


def cases(names: list[str]) -> list[Case]:
    out = []
    for name in names:
        if name == "warehouse":
            stem = "warehouse-20-40-10-2-2"
            grid = load_movingai_map(MOVINGAI / f"{stem}.map")
            scen = load_scenarios(MOVINGAI / f"{stem}-random-1.scen")
            row = max(range(len(scen)), key=lambda k: (scen[k].optimal_length, -k))
            s = scen[row]
            source = f"{stem}.map, random scenario row {row}"
            out.append(Case(name, source, grid, s.start_cell(grid.height), s.goal_cell(grid.height)))
        elif name == "nav2_warehouse":  # issue 17's pair: far_apart_cells(seed 0) at 0.25 m
            grid = load_world(NAV2).grid
            out.append(Case(name, "Nav2 warehouse.yaml (0.03 m)", grid, (771, 135), (634, 1566)))
        elif name == "racks400":
            out.append(Case(name, "rack_grid(400)", rack_grid(400), (3, 3), (398, 398)))
        else:
            w = load_world(name)
            out.append(Case(name, f"shipped world {name}", w.grid, w.start_cell, w.goal_cell))
    return out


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


def bench_case(case: Case, trajectory: Trajectory, config: ExecutionConfig, repeats: int, limit_steps: int):
    dt = config.time_step_s
    # samples[clock][name]: real-time factors per repeat, clock "wall" or "cpu"
    samples = {
        clock: {k: [] for k in ("limit_driving", "limit_idle", "run", "run_with_rrd")}
        for clock in ("wall", "cpu")
    }
    rec_wall, build = [], []
    # CPU per physics step of the stepping loop, on the map and on an empty map of its size (the
    # floor and the four walls): what the map's shelves cost a step.
    empty = Grid(np.zeros_like(case.grid.blocked), cell_size_m=case.grid.cell_size_m)
    step_cpu_us: dict[str, list[float]] = {"map": [], "empty_map": []}
    unqueried = 0
    with tempfile.TemporaryDirectory() as tmp:
        rrd = Path(tmp) / "bench.rrd"
        execute(case.grid, trajectory, config)  # warm caches once
        for _ in range(repeats):
            for name, wheels in (("limit_driving", (12.0, 14.0)), ("limit_idle", (0.0, 0.0))):
                wall_sps, cpu_sps = robot_alone_steps_per_s(config, limit_steps, wheels)
                samples["wall"][name].append(wall_sps * dt)
                samples["cpu"][name].append(cpu_sps * dt)
            ex = execute(case.grid, trajectory, config)
            samples["wall"]["run"].append(ex.simulated_s / ex.wall_time_s)
            samples["cpu"]["run"].append(ex.simulated_s / ex.cpu_time_s)
            build.append(ex.build_time_s)
            step_cpu_us["map"].append(1e6 * ex.cpu_time_s / ex.physics_steps)
            unqueried = ex.unqueried_steps
            bare = execute(empty, trajectory, config)
            step_cpu_us["empty_map"].append(1e6 * bare.cpu_time_s / bare.physics_steps)
            ex = execute(case.grid, trajectory, config)
            t0, c0 = time.perf_counter(), time.process_time()
            write_recording(rrd, case.grid, trajectory, ex)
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
            "run_rtf": m["run"],
            "run_steps_per_s": ex.physics_steps / ex.simulated_s * m["run"],
            "run_with_rrd_rtf": m["run_with_rrd"],
            "ratio_run_to_driving_limit": m["run"] / m["limit_driving"],
            "ratio_run_with_rrd_to_driving_limit": m["run_with_rrd"] / m["limit_driving"],
            "ratio_run_to_idle_limit": m["run"] / m["limit_idle"],
        }
    return {
        "name": case.name,
        "source": case.source,
        "width": case.grid.width,
        "height": case.grid.height,
        "blocked_cells": case.grid.blocked_cells,
        "shelf_boxes": ex.shelf_boxes,
        "body_count": ex.body_count,  # floor, obstacle mesh bodies, robot
        "mesh_triangles": 10 * (ex.shelf_boxes + 4),  # five faces of every shelf and wall box
        "loop_cpu_us_per_step": {k: med(v) for k, v in step_cpu_us.items()},
        "loop_cpu_map_over_empty_map": med(step_cpu_us["map"]) / med(step_cpu_us["empty_map"]),
        "unqueried_steps": unqueried,  # contact queries skipped: no obstacle within reach
        "algorithm": case.algorithm,
        "start": list(case.start),
        "goal": list(case.goal),
        "nodes": trajectory.path.nodes,
        "length_m": trajectory.path.length_m,
        "simulated_s": ex.simulated_s,
        "collisions": ex.collisions,
        "physics_steps": ex.physics_steps,
        "build_time_s": med(build),
        "recording_wall_s": med(rec_wall),
        "wall": figures["wall"],
        "cpu": figures["cpu"],
        "samples": samples,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--maps", default="map1,warehouse,racks400", help="comma-separated: map1..map6, warehouse, racks400"
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--limit-steps", type=int, default=20000)
    ap.add_argument("--cli-runs", default="", help="maps also timed as `apso run` processes (nav2_warehouse)")
    ap.add_argument("--only-cli", action="store_true", help="skip the real-time-factor section")
    ap.add_argument("--before-tree", metavar="DIR", default=None,
                    help="with --cli-runs: also time a source tree of an older commit, interleaved")
    args = ap.parse_args(argv)

    config = ExecutionConfig()
    results = []
    cli_cases = cases([m for m in args.cli_runs.split(",") if m])
    cli = [cli_run(case, args.repeats, args.before_tree) for case in cli_cases]
    for case in ([] if args.only_cli else cases(args.maps.split(","))):
        problem = Problem.from_cells(case.grid, case.start, case.goal)
        plan = solve(make_planner(case.algorithm), problem, np.random.default_rng(args.seed))
        trajectory = parameterise(plan.path, RobotLimits())
        results.append(bench_case(case, trajectory, config, args.repeats, args.limit_steps))
        ratio = results[-1]["cpu"]["ratio_run_to_driving_limit"]
        print(f"{case.name}: ratio (cpu) {ratio:.3f}", file=sys.stderr)
    out = {
        "seed": args.seed,
        "repeats": args.repeats,
        "time_step_s": config.time_step_s,
        "control_hz": 1.0 / config.control_dt_s,
        "goal": {"ratio_run_to_driving_limit": GOAL_RATIO},
        "summary": {
            r["name"]: {
                "ratio_cpu": r["cpu"]["ratio_run_to_driving_limit"],
                "ratio_wall": r["wall"]["ratio_run_to_driving_limit"],
                "ratio_with_rrd_cpu": r["cpu"]["ratio_run_with_rrd_to_driving_limit"],
                "shelf_boxes": r["shelf_boxes"],
                "meets_goal_cpu": r["cpu"]["ratio_run_to_driving_limit"] >= GOAL_RATIO,
            }
            for r in results
        },
        "maps": results,
        "cli_run": cli,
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
