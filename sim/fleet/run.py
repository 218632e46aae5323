"""The fleet pipeline: MAPF plan -> ADG -> prediction -> faults -> physics -> report (+ .rrd).

`run_fleet` never raises for a failed run (a contact, a deadlock, a timeout): the report's
`execution.status` says so. A plan the ADG cannot execute (a rotation cycle) raises
`PlanNotExecutable` before any physics.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controller.fleet.actions import Geometry, check_limits
from controller.fleet.adg import ActionGraph, PlanNotExecutable, build_adg, find_cycle
from controller.fleet.naive import naive_predictions
from controller.fleet.predict import Prediction, predict
from controller.profile import RobotProfile
from planner.mapf import MapfPlan, MapfProblem, validate_plan
from planner.motion import RobotLimits
from sim.fleet.execute import FleetConfig, FleetExecution, execute_fleet
from sim.fleet.faults import Stall, draw_delays, slow_limits
from sim.robot import RobotSpec
from worlds.grid import Grid

PLAN_KEYS = (
    "solved",
    "agents",
    "solver",
    "model",
    "planning_time_s",
    "makespan_steps",
    "sum_of_costs_steps",
    "lower_bound_steps",
)


@dataclass(frozen=True)
class Faults:
    """`--delays K --delay-s A:B --seed S` and `--slow ROBOT:FACTOR`."""

    delays: int = 0
    delay_span_s: tuple[float, float] = (5.0, 20.0)
    seed: int = 0
    slow: tuple[int, float] | None = None
    # These stalls exactly, instead of drawing `delays` of them (a re-prediction's check: the
    # same run with only its first k stalls, `scripts/bench_fleet.py --prefix-check`).
    stalls: tuple[Stall, ...] | None = None

    def to_dict(self) -> dict:
        return {
            "delays": self.delays,
            "delay_s": list(self.delay_span_s),
            "seed": self.seed,
            "slow": None if self.slow is None else {"robot": self.slow[0], "factor": self.slow[1]},
        }


@dataclass(frozen=True, eq=False)
class FleetRun:
    adg: ActionGraph
    prediction: Prediction
    execution: FleetExecution
    stalls: tuple[Stall, ...]
    report: dict


def read_plan_file(path: str | Path) -> dict:
    """A plan as `apso fleet plan --json` writes it; `paths` checked for shape (one line on error)."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"plan file {str(path)!r} is not a readable file")
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"plan file {str(path)!r} is not JSON: {exc}") from None
    if not isinstance(data, dict) or "paths" not in data:
        raise ValueError(f"plan file {str(path)!r} has no 'paths' (write it with apso fleet plan --json)")
    paths = data["paths"]
    if not isinstance(paths, list) or not paths:
        raise ValueError(f"plan file {str(path)!r}: 'paths' must be a non-empty list of agents' cell lists")
    lengths = {len(p) if isinstance(p, list) else -1 for p in paths}
    if len(lengths) != 1 or -1 in lengths or 0 in lengths:
        raise ValueError(
            f"plan file {str(path)!r}: every agent's path must be a list of [i, j] cells, "
            "all of one length (padded at the goal)"
        )
    try:
        arr = np.asarray(paths, dtype=np.int64)
    except (ValueError, TypeError):
        raise ValueError(f"plan file {str(path)!r}: cells must be [i, j] integer pairs") from None
    if arr.ndim != 3 or arr.shape[2] != 2:
        raise ValueError(f"plan file {str(path)!r}: cells must be [i, j] integer pairs")
    data["paths"] = arr
    return data


def check_paths_on_grid(grid: Grid, paths: np.ndarray) -> None:
    """Every cell on the grid and free, every step a wait or a 4-neighbour move."""
    for a, path in enumerate(paths):
        for t, (i, j) in enumerate(path.tolist()):
            if not grid.in_bounds(i, j) or grid.is_blocked(i, j):
                raise ValueError(f"agent {a} at step {t}: cell ({i}, {j}) is off the grid or blocked")
        step = np.abs(np.diff(path, axis=0)).sum(axis=1)
        if (step > 1).any():
            t = int(np.flatnonzero(step > 1)[0]) + 1
            raise ValueError(f"agent {a} jumps at step {t} (only a wait or a 4-neighbour move)")


def _stats(err: np.ndarray) -> dict:
    e = np.abs(err[np.isfinite(err)])
    if e.size == 0:
        return {"median": None, "p95": None, "max": None}
    return {"median": float(np.median(e)), "p95": float(np.percentile(e, 95)), "max": float(e.max())}


def _pct(pred: float, sim: float) -> float | None:
    if not (math.isfinite(pred) and math.isfinite(sim)) or sim <= 0:
        return None
    return 100.0 * (pred - sim) / sim


def run_fleet(
    grid: Grid,
    paths: np.ndarray,
    profile: RobotProfile,
    *,
    plan_summary: dict | None = None,
    faults: Faults | None = None,
    config: FleetConfig | None = None,
    rrd: str | Path | None = None,
    properties: dict | None = None,
) -> FleetRun:
    """Coordinate, predict and execute the plan `paths` (N, T + 1, 2) on `grid` (module docstring)."""
    faults = faults or Faults()
    spec = RobotSpec(profile)
    config = config or FleetConfig(spec=spec)
    if config.spec is not spec:
        from dataclasses import replace

        config = replace(config, spec=spec)
    paths = np.asarray(paths, dtype=np.int64)
    n = paths.shape[0]
    problem = MapfProblem(grid, paths[:, 0], paths[:, -1])
    validate_plan(problem, MapfPlan(paths))  # the ADG's guarantee holds for valid plans only
    geo = Geometry(grid.cell_size_m, profile.clearance_m)
    limits: list[RobotLimits] = [profile.limits] * n
    if faults.slow is not None:
        r, factor = faults.slow
        if not (0 <= r < n):
            raise ValueError(f"--slow robot {r} is not one of the {n} robots (0..{n - 1})")
        limits[r] = slow_limits(profile.limits, factor)
    check_limits(limits)
    t0 = time.perf_counter()
    adg = build_adg(paths, grid.cell_size_m)
    t_adg = time.perf_counter() - t0
    cycle = find_cycle(adg)
    if cycle is not None:
        shown = ", ".join(f"robot {r} into its cell {m}" for r, m in cycle[:4])
        raise PlanNotExecutable(
            f"the plan moves robots round a cycle in one step, which the ADG "
            f"cannot execute (each waits for the next): {shown}"
        )
    t1 = time.perf_counter()
    pred = predict(adg, limits, geo, tick_s=config.control_dt_s)
    t_pred = time.perf_counter() - t1
    plan_summary = dict(plan_summary or {})
    mplan = MapfPlan(paths)
    for key, value in (("solved", True), ("makespan_steps", mplan.makespan_steps),
                       ("sum_of_costs_steps", mplan.sum_of_costs_steps())):
        if plan_summary.get(key) is None:
            plan_summary[key] = value
    arrival_steps = np.array([int(ra.steps[-1]) for ra in adg.robots])
    naive = naive_predictions(adg, arrival_steps, limits)
    rng = np.random.default_rng(faults.seed)
    if faults.stalls is not None:
        stalls = tuple(sorted(faults.stalls, key=lambda s: (s.start_s, s.robot)))
    else:
        stalls = draw_delays(faults.delays, faults.delay_span_s, pred.arrival_s, rng)
    ex = execute_fleet(grid, adg, limits, geo, config, stalls, pred.makespan_s)
    sim_ms = ex.simulated_makespan_s if ex.finished else math.nan
    arr_err = pred.arrival_s - ex.arrival_s
    naive_report = {}
    for name, ms in naive.makespans().items():
        per = getattr(naive, name)
        naive_report[name.removesuffix("_s")] = {
            "makespan_s": ms,
            "makespan_error_pct": _pct(ms, sim_ms),
            "arrival_error_s": _stats(per - ex.arrival_s),
        }
    repred = []
    for k, rp in enumerate(ex.repredictions):
        # error_pct compares with this run's makespan, which the stalls still to come (unknown
        # when it was made) also delay: only the last re-prediction knew every stall
        repred.append(
            {
                "t_s": rp["t_s"],
                "robot": rp["robot"],
                "stall_s": rp["stall_s"],
                "stalls_after": len(ex.repredictions) - 1 - k,
                "predicted_makespan_s": rp["predicted_makespan_s"],
                "error_pct": _pct(rp["predicted_makespan_s"], sim_ms),
                "compute_s": rp["compute_s"],
            }
        )
    after = None
    if ex.repredictions:
        last = np.array(ex.repredictions[-1]["predicted_arrival_s"], dtype=float)
        after = {"makespan_pct": repred[-1]["error_pct"], "arrival_s": _stats(last - ex.arrival_s)}
    report = {k: plan_summary.get(k) for k in PLAN_KEYS}
    report["agents"] = n
    report.update(
        {
            "robot": profile.name,
            "cell_size_m": grid.cell_size_m,
            "clearance_m": profile.clearance_m,
            "coordination": {
                "adg_edges": adg.edges,
                "adg_edges_before_reduction": adg.edges_before_reduction,
                "adg_build_s": t_adg,
                "predict_s": t_pred,
                "events": pred.events,
            },
            "predicted": {
                "makespan_s": pred.makespan_s,
                "sum_of_arrivals_s": pred.sum_of_arrivals_s,
                "arrival_s": pred.arrival_s.tolist(),
                "holds": int(pred.holds.sum()),
                "hold_s": float(pred.hold_s.sum()),
            },
            "execution": {
                "status": ex.status,
                "simulated_makespan_s": sim_ms,
                "sum_of_arrivals_s": float(np.sum(ex.arrival_s)),
                "arrival_s": ex.arrival_s.tolist(),
                "contacts_robot_robot": ex.contacts_robot_robot,
                "contacts_robot_world": ex.contacts_robot_world,
                "first_contacts": ex.first_contacts,
                "deadlock": ex.deadlock,
                "unfinished": ex.waiting,
                "waits_s": ex.waits_s.tolist(),
                "total_wait_s": float(ex.waits_s.sum()),
                "holds": int(ex.holds.sum()),
                "release_violations": ex.violations,
                "sim_time_s": ex.sim_time_s,
                "wall_time_s": ex.wall_time_s,
                "cpu_time_s": ex.cpu_time_s,
                "real_time_factor": ex.real_time_factor,
                "cpu_real_time_factor": ex.sim_time_s / ex.cpu_time_s if ex.cpu_time_s > 0 else None,
                "physics_steps": ex.physics_steps,
                "time_step_s": config.time_step_s,
                "control_hz": 1.0 / config.control_dt_s,
                "rrd": None if rrd is None else str(rrd),
            },
            "prediction_error": {
                "makespan_pct": _pct(pred.makespan_s, sim_ms),
                "arrival_s": _stats(arr_err),
                "repredictions": repred,
                "after_last_stall": after,
            },
            "naive": naive_report,
            "faults": {**faults.to_dict(), "stalls": [s.to_dict() for s in stalls]},
        }
    )
    for k in ("world", "scen", "seed"):
        if k in plan_summary:
            report.setdefault(k, plan_summary[k])
    if rrd is not None:
        from sim.fleet.recording import write_fleet_recording

        t2 = time.perf_counter()
        write_fleet_recording(rrd, grid, adg, pred, ex, geo, spec.footprint_radius_m, properties or {})
        report["execution"]["recording_wall_s"] = time.perf_counter() - t2
    return FleetRun(adg, pred, ex, stalls, report)
