"""One run of a fleet batch: plan N robots of a MovingAI scenario, then coordinate, predict and
execute them (`sim.fleet.run.run_fleet`), and return its results row.

A row is keyed by `FLEET_ROW_KEY`: map, scenario file, N, MAPF model, solver, seed and delays
(K stalled robots and their span A:B in seconds; the span is null when K = 0, so a run without
delays is one row whatever --delay-s says). It holds the plan summary, the predicted and the
simulated makespan and the error, contacts robot-robot and robot-world, deadlock, waits, the
status, wall time and real-time factor (`FLEET_ROW_FIELDS`).

`run_fleet_task` never raises for a run that fails. Its `status` says how it failed:

- `ok`, `collision`, `deadlock`, `timeout` (simulated time): the physics run's own status;
- `plan_timeout`, `plan_unsolvable`: the MAPF solver found no plan;
- `not_executable`: the plan moves robots round a rotation cycle (cbs only; lacam and pibt
  plan without cycles here, as `apso fleet run` does);
- `wall_timeout`: the row took longer than the batch's wall limit (SIGALRM, in the main thread
  of a worker process only: the local pool's workers and an in-process run);
- `crash`: anything else raised; `error` holds its class and message.

Such a row counts as done, as a single-robot row with a failed execution does: a rerun does not
run it again.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import threading
import time
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from sim.batch.results_file import RowError, encode_row

FLEET_ROW_KEY = ("map", "scen", "agents", "model", "solver", "seed", "delays", "delay_s")
FLEET_ROW_FIELDS = (
    *FLEET_ROW_KEY,
    "scen_type",
    "robot",
    "refine_iterations",
    "plan_time_limit_s",
    "status",
    "error",
    "plan",
    "predicted_makespan_s",
    "simulated_makespan_s",
    "makespan_error_pct",
    "arrival_error_s",
    "contacts_robot_robot",
    "contacts_robot_world",
    "deadlock",
    "unfinished",
    "release_violations",
    "waits",
    "repredictions",
    "naive",
    "stalls",
    "coordination",
    "sim_time_s",
    "execution_wall_s",
    "real_time_factor",
    "cpu_real_time_factor",
    "wall_time_s",
    "load_avg_1min",
)
PLAN_STATUSES = ("plan_timeout", "plan_unsolvable")
RUN_STATUSES = ("ok", "collision", "deadlock", "timeout")
STATUSES = (*RUN_STATUSES, *PLAN_STATUSES, "not_executable", "wall_timeout", "crash")
SOLVERS = ("lacam", "pibt", "cbs")
MODELS = ("grid", "rotations")


class WallTimeout(Exception):
    """The row's wall-clock limit passed."""


@dataclass(frozen=True)
class FleetCase:
    """A map and one of its scenario files."""

    map: str  # as the user named it (a name, or a .map file as given)
    map_file: str  # absolute path
    scen: str  # the scenario file's name (the key)
    scen_file: str  # absolute path
    scen_type: str  # "random", "even", ... (the report groups by it)


@dataclass(frozen=True)
class FleetSettings:
    """What every run of a fleet batch shares."""

    robot: str | None = None  # robot profile name or .toml file (None: the default robot)
    refine_iterations: int = 2000  # lacam: LaCAM* iterations after the first solution
    plan_time_limit_s: float = 10.0  # MAPF planning budget [s]
    tick_s: float = 0.1  # rotations model: time resolution of action durations [s]
    time_limit_s: float | None = None  # simulated-time limit (None: sim.fleet's default)
    wall_limit_s: float | None = None  # wall-clock limit of a row (None: none)


@dataclass(frozen=True)
class FleetTask:
    """One run: `agents` robots of `case`, planned by `solver` in `model`, `delays` of them
    stalled for `delay_s` (A, B) seconds, all drawn from `seed`."""

    case: FleetCase
    agents: int
    model: str
    solver: str
    seed: int
    delays: int
    delay_s: tuple[float, float] | None  # None when delays == 0
    settings: FleetSettings

    @property
    def key(self) -> tuple:
        span = None if self.delay_s is None else tuple(float(v) for v in self.delay_s)
        return (
            self.case.map,
            self.case.scen,
            self.agents,
            self.model,
            self.solver,
            self.seed,
            self.delays,
            span,
        )


def fleet_row_key(row: dict) -> tuple:
    """A row's key as `FleetTask.key` gives it (the span as a tuple)."""
    span = row["delay_s"]
    return (*(row[k] for k in FLEET_ROW_KEY[:-1]), None if span is None else tuple(float(v) for v in span))


def describe(task: FleetTask) -> str:
    span = (
        "" if task.delay_s is None else f" delays {task.delays} x {task.delay_s[0]:g}-{task.delay_s[1]:g} s"
    )
    c = task.case
    return f"{c.map} {c.scen_type} N={task.agents} {task.solver}/{task.model} seed {task.seed}{span}"


@lru_cache(maxsize=16)
def load_grid(map_file: str):
    from worlds.movingai import load_movingai_map

    return load_movingai_map(map_file)


@contextlib.contextmanager
def wall_limit(seconds: float | None):
    """Raise `WallTimeout` in this thread after `seconds` of wall time (main thread only)."""
    usable = (
        seconds is not None
        and hasattr(signal, "setitimer")
        and threading.current_thread() is threading.main_thread()
    )
    if not usable:
        yield
        return

    def ring(signum, frame):
        raise WallTimeout(f"the row took longer than its wall limit of {seconds:g} s")

    old = signal.signal(signal.SIGALRM, ring)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def _empty_row(task: FleetTask, robot: str) -> dict:
    s = task.settings
    row = dict.fromkeys(FLEET_ROW_FIELDS)
    row.update(
        map=task.case.map,
        scen=task.case.scen,
        agents=task.agents,
        model=task.model,
        solver=task.solver,
        seed=task.seed,
        delays=task.delays,
        delay_s=None if task.delay_s is None else list(task.delay_s),
        scen_type=task.case.scen_type,
        robot=robot,
        refine_iterations=s.refine_iterations,
        plan_time_limit_s=s.plan_time_limit_s,
        status="crash",
    )
    return row


def _plan(task: FleetTask, grid, profile) -> tuple[dict, np.ndarray | None, str]:
    """(plan summary, paths or None, status): planned as `apso fleet run` plans."""
    from planner.mapf.durations import ActionDurations
    from planner.mapf.instances import problem_from_scen
    from planner.mapf.solvers import solve
    from planner.mapf.space import lower_bound_steps
    from planner.mapf.validate import validate_plan
    from sim.fleet.run import PLAN_KEYS

    s = task.settings
    problem = problem_from_scen(task.case.scen_file, task.agents, grid)
    ticks = (
        ActionDurations.of(profile.limits, grid.cell_size_m, s.tick_s).ticks
        if task.model == "rotations"
        else (1, 1, 1)
    )
    result = solve(
        task.solver,
        problem,
        np.random.default_rng(task.seed),
        s.plan_time_limit_s,
        model=task.model,
        ticks=ticks,
        refine_iterations=s.refine_iterations,
        no_cycles=task.solver != "cbs",
    )
    summary = dict.fromkeys(PLAN_KEYS)
    summary.update(
        solved=bool(result.solved),
        agents=problem.agents,
        solver=task.solver,
        model=task.model,
        planning_time_s=float(result.planning_time_s),
        lower_bound_steps=int(lower_bound_steps(problem)),
    )
    if not result.solved:
        return summary, None, "plan_timeout" if result.status == "timeout" else "plan_unsolvable"
    validate_plan(problem, result.plan)  # a solver's invalid plan is a crash row, not a run
    summary.update(
        makespan_steps=int(result.plan.makespan_steps),
        sum_of_costs_steps=int(result.plan.sum_of_costs_steps()),
    )
    return summary, np.asarray(result.plan.paths, dtype=np.int64), "ok"


def _fill(row: dict, report: dict) -> None:
    """The row's physics fields from `run_fleet`'s report."""
    ex, pe = report["execution"], report["prediction_error"]
    waits = np.asarray(ex["waits_s"], dtype=float)
    errs = [abs(r["error_pct"]) for r in pe["repredictions"] if r["error_pct"] is not None]
    row.update(
        status=ex["status"],
        predicted_makespan_s=report["predicted"]["makespan_s"],
        simulated_makespan_s=_finite(ex["simulated_makespan_s"]),
        makespan_error_pct=pe["makespan_pct"],
        arrival_error_s=pe["arrival_s"],
        contacts_robot_robot=int(ex["contacts_robot_robot"]),
        contacts_robot_world=int(ex["contacts_robot_world"]),
        deadlock=bool(ex["deadlock"]),
        unfinished=len(ex["unfinished"]),
        release_violations=int(ex["release_violations"]),
        waits={
            "total_s": float(waits.sum()),
            "max_s": float(waits.max()) if waits.size else 0.0,
            "robots": int((waits > 0).sum()),
            "holds": int(ex["holds"]),
        },
        repredictions={
            "count": len(pe["repredictions"]),
            "max_abs_error_pct": max(errs) if errs else None,
            # the one that knew every stall (the earlier ones could not know the later stalls)
            "after_last_stall_error_pct": (pe["after_last_stall"] or {}).get("makespan_pct"),
        },
        naive={name: v["makespan_error_pct"] for name, v in report["naive"].items()},
        stalls=report["faults"]["stalls"],
        coordination={
            k: report["coordination"][k] for k in ("adg_edges", "events", "adg_build_s", "predict_s")
        },
        sim_time_s=ex["sim_time_s"],
        execution_wall_s=ex["wall_time_s"],
        real_time_factor=ex["real_time_factor"],
        cpu_real_time_factor=ex["cpu_real_time_factor"],
    )
    if ex["status"] != "ok":
        row["error"] = (
            f"{ex['status']}: {ex['contacts_robot_robot']} robot-robot and "
            f"{ex['contacts_robot_world']} robot-world contacts, {len(ex['unfinished'])} robots unfinished"
        )


def _finite(x):
    return x if x is not None and math.isfinite(x) else None


def run_fleet_task(task: FleetTask) -> dict:
    """Plan and execute one fleet run and return its row; a failure is the row's status."""
    from dataclasses import replace

    from controller.fleet.adg import PlanNotExecutable
    from controller.profile import load_profile
    from sim.fleet.execute import FleetConfig
    from sim.fleet.run import Faults, run_fleet

    t0 = time.perf_counter()
    s = task.settings
    profile = load_profile(s.robot)
    row = _empty_row(task, profile.name)
    try:
        with wall_limit(s.wall_limit_s):
            grid = load_grid(task.case.map_file)
            summary, paths, status = _plan(task, grid, profile)
            row["plan"] = summary
            row["status"] = status
            if paths is not None:
                config = FleetConfig()
                if s.time_limit_s is not None:
                    config = replace(config, time_limit_s=s.time_limit_s)
                faults = Faults(task.delays, task.delay_s or (0.0, 0.0), task.seed)
                run = run_fleet(grid, paths, profile, plan_summary=summary, faults=faults, config=config)
                _fill(row, run.report)
    except PlanNotExecutable as exc:
        row.update(status="not_executable", error=str(exc))
    except WallTimeout as exc:
        row.update(status="wall_timeout", error=str(exc))
    except Exception as exc:  # noqa: BLE001 - a crash is a row with its status, never a lost key
        row.update(status="crash", error=f"{type(exc).__name__}: {exc}")
    row["wall_time_s"] = time.perf_counter() - t0
    row["load_avg_1min"] = _load()  # beside every wall time and RTF (a shared machine)
    return row


def _load() -> float | None:
    try:
        return os.getloadavg()[0]
    except OSError:
        return None


def run_fleet_task_line(task: FleetTask) -> tuple[bytes, str]:
    """`run_fleet_task`, encoded and checked where it ran, and its status."""
    row = run_fleet_task(task)
    return encode_row(row, validate_fleet_row), row["status"]


def _need(ok: bool, name: str, value, expected: str) -> None:
    if not ok:
        text = repr(value)
        raise RowError(f"{name} must be {expected}, got {text[:60] + '...' if len(text) > 60 else text}")


def _num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _int(v, low: int = 0) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= low


def validate_fleet_row(obj) -> dict:
    """`obj` as a fleet results row, or `RowError` saying what is wrong."""
    if not isinstance(obj, dict):
        raise RowError(f"a row must be a JSON object, got {type(obj).__name__}")
    missing = [k for k in FLEET_ROW_FIELDS if k not in obj]
    if missing:
        raise RowError(f"missing {', '.join(missing)}")
    for k in ("map", "scen", "scen_type", "robot"):
        _need(isinstance(obj[k], str) and bool(obj[k]), k, obj[k], "a non-empty string")
    _need(obj["model"] in MODELS, "model", obj["model"], " or ".join(MODELS))
    _need(obj["solver"] in SOLVERS, "solver", obj["solver"], " or ".join(SOLVERS))
    _need(_int(obj["agents"], 1), "agents", obj["agents"], "an integer >= 1")
    _need(_int(obj["seed"]), "seed", obj["seed"], "an integer >= 0")
    _need(_int(obj["delays"]), "delays", obj["delays"], "an integer >= 0")
    span = obj["delay_s"]
    if obj["delays"] == 0:
        _need(span is None, "delay_s", span, "null when delays is 0")
    else:
        _need(
            isinstance(span, list)
            and len(span) == 2
            and all(_num(v) and v >= 0 for v in span)
            and span[0] <= span[1],
            "delay_s",
            span,
            "[A, B] with 0 <= A <= B",
        )
    _need(obj["status"] in STATUSES, "status", obj["status"], "one of " + ", ".join(STATUSES))
    _need(obj["error"] is None or isinstance(obj["error"], str), "error", obj["error"], "a string or null")
    _need(
        obj["wall_time_s"] is None or (_num(obj["wall_time_s"]) and obj["wall_time_s"] >= 0),
        "wall_time_s",
        obj["wall_time_s"],
        "a number >= 0",
    )
    load = obj["load_avg_1min"]
    _need(load is None or (_num(load) and load >= 0), "load_avg_1min", load, "a number >= 0 or null")
    if obj["status"] in RUN_STATUSES:
        _need(
            isinstance(obj["plan"], dict) and obj["plan"].get("solved") is True,
            "plan",
            obj["plan"],
            "a solved plan's summary",
        )
        _need(
            _num(obj["predicted_makespan_s"]),
            "predicted_makespan_s",
            obj["predicted_makespan_s"],
            "a finite number",
        )
        for k in ("contacts_robot_robot", "contacts_robot_world", "unfinished", "release_violations"):
            _need(_int(obj[k]), k, obj[k], "an integer >= 0")
        _need(isinstance(obj["deadlock"], bool), "deadlock", obj["deadlock"], "true or false")
        _need(
            isinstance(obj["waits"], dict) and _num(obj["waits"].get("total_s")),
            "waits",
            obj["waits"],
            "an object with total_s",
        )
    if obj["status"] == "ok":
        _need(
            _num(obj["simulated_makespan_s"]),
            "simulated_makespan_s",
            obj["simulated_makespan_s"],
            "a finite number when status is 'ok'",
        )
        _need(
            obj["makespan_error_pct"] is None or _num(obj["makespan_error_pct"]),
            "makespan_error_pct",
            obj["makespan_error_pct"],
            "a number or null",
        )
    return dict(obj)


__all__ = [
    "FLEET_ROW_FIELDS",
    "FLEET_ROW_KEY",
    "FleetCase",
    "FleetSettings",
    "FleetTask",
    "STATUSES",
    "describe",
    "fleet_row_key",
    "run_fleet_task",
    "run_fleet_task_line",
    "validate_fleet_row",
]
