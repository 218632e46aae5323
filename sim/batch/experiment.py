"""Batch experiments: (world or scenario row) x algorithm x seed runs to a resumable results file.

One row per run (`sim.batch.results_file` has the schema; `sim.batch.task.run_task` makes it),
keyed by (world, scenario_row, algorithm, seed) and appended the moment it finishes, so a run
killed at any point (even SIGKILL) resumes from the rows it has: only the missing keys run
again. Before anything touches the results file every name, map, cell and start/goal is
checked (`plan_tasks`); then the run takes the file's lock (`ResultsLock`), so a second run on
the same file is refused.

One results file holds one clearance, one objective, one robot (`robot` is "default" for the
default limits, else the limits that differ) and either only planning rows or only
`--execute` rows; resuming with other values is refused, naming both.

Executors: the local pool (`sim.batch.local_pool`: workers warm up once and take tasks in chunks;
one worker runs in this process) or Ray (`executor="ray"`, an optional extra); both run
`run_task`.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

from sim.batch.bounds import MAX_RUNS, MAX_SEEDS  # noqa: F401 (re-exported)
from sim.batch.cases import Case, Endpoints, load_case_world, resolve_cases
from sim.batch.driver import LOCAL_WORKERS_PER_CPU, BatchKind, drive  # noqa: F401 (re-exported)
from sim.batch.results_file import ROW_KEY, read_rows, row_key, scan, unique_rows
from sim.batch.task import (
    Outcome,
    Settings,
    Task,
    check_path,
    recording_name,
    robot_label,
    run_task,
    run_task_line,
    warm_up,
)

if TYPE_CHECKING:
    from planner.motion import RobotLimits

__all__ = [
    "ROW_KEY", "Case", "Endpoints", "ExperimentSpec", "ExperimentSummary", "Settings", "Task",
    "check_path", "plan_tasks", "read_rows", "recording_name", "robot_label", "run_experiment",
    "run_task", "unique_rows", "warm_up",
]

log = logging.getLogger("sim.experiment")


@dataclass(frozen=True)
class ExperimentSpec:
    """The batch: every case (world x endpoints, or scenario row) x algorithm x seed."""

    worlds: tuple[str, ...]
    algorithms: tuple[str, ...]
    seeds: tuple[int, ...]
    clearance_m: float
    objective: str = "eq33"
    limits: RobotLimits | None = None
    endpoints: Endpoints = Endpoints()
    cell_size_m: float | None = None
    execute: bool = False
    rrd_dir: str | None = None
    time_limit_s: float | None = None
    robot: str | None = None  # robot profile name or .toml file (None: the default robot)
    wall_limit_s: float | None = None  # wall seconds an execution may take (None: sim.execute's default)

    def __post_init__(self) -> None:
        for name in ("worlds", "algorithms", "seeds"):
            values = getattr(self, name)
            if not values and not (name == "worlds" and self.endpoints.scen is not None):
                raise ValueError(f"an experiment needs at least one of {name}")
            if len(set(values)) != len(values):
                raise ValueError(f"{name} lists a value twice: {list(values)}")
        if not (math.isfinite(self.clearance_m) and self.clearance_m >= 0):
            raise ValueError(f"clearance must be a finite number >= 0, got {self.clearance_m!r}")
        if len(self.seeds) > MAX_SEEDS:
            raise ValueError(f"a batch takes at most {MAX_SEEDS} seeds, got {len(self.seeds)}")
        if any(s < 0 for s in self.seeds):
            raise ValueError(f"seeds must be >= 0, got {list(self.seeds)}")
        if self.limits is not None:
            from controller.bounds import check_limits

            check_limits(self.limits)
        if self.objective not in ("eq33", "executed"):
            raise ValueError(f"unknown objective {self.objective!r} (known: eq33, executed)")
        if self.rrd_dir is not None and not self.execute:
            raise ValueError("--rrd-dir needs --execute (recordings are of physics runs)")
        if self.time_limit_s is not None and not self.execute:
            raise ValueError("--time-limit needs --execute (it limits physics runs)")
        if self.time_limit_s is not None and not (math.isfinite(self.time_limit_s) and self.time_limit_s > 0):
            raise ValueError(f"time limit must be a finite number > 0 s, got {self.time_limit_s!r}")
        if self.wall_limit_s is not None and not self.execute:
            raise ValueError("--wall-limit needs --execute (it limits physics runs)")
        if self.wall_limit_s is not None and not (math.isfinite(self.wall_limit_s) and self.wall_limit_s > 0):
            raise ValueError(f"wall limit must be a finite number > 0 s, got {self.wall_limit_s!r}")

    @property
    def settings(self) -> Settings:
        return Settings(
            self.clearance_m, self.objective, self.limits, self.execute, self.rrd_dir, self.time_limit_s,
            self.robot, self.wall_limit_s,
        )

    def tasks(self) -> list[Task]:
        """Every task, checked (`plan_tasks`)."""
        return plan_tasks(self)


def plan_tasks(spec: ExperimentSpec) -> list[Task]:
    """Every task, seeds outermost (a partial file covers every case a little), after checking
    every algorithm name, world, cell and start/goal (one error naming the first bad one)."""
    from planner.registry import algorithm_names

    known = algorithm_names()
    for a in spec.algorithms:
        if a not in known:
            raise ValueError(f"unknown algorithm {a!r} (known: {', '.join(known)})")
    s = spec.settings
    cases = resolve_cases(
        spec.worlds, spec.endpoints, spec.cell_size_m, s.clearance_m, s.robot_limits, s.objective
    )
    runs = len(cases) * len(spec.algorithms) * len(spec.seeds)
    if runs > MAX_RUNS:
        raise ValueError(
            f"a batch holds at most {MAX_RUNS:,} runs, got {runs:,} ({len(cases)} cases x "
            f"{len(spec.algorithms)} algorithms x {len(spec.seeds)} seeds): split it over several --out files"
        )
    return [Task(c, a, seed, s) for seed in spec.seeds for c in cases for a in spec.algorithms]


@dataclass(frozen=True)
class ExperimentSummary:
    """What a call to `run_experiment` did."""

    out: str
    tasks: int
    already_done: int
    ran: int
    failed: int  # rows whose planner raised a typed error
    invalid: int  # rows whose path failed the independent check
    executed: int  # rows run now whose path was driven in PyBullet
    execution_failed: int  # ... and whose execution did not complete (status != "ok")
    malformed_lines: int  # lines of the file skipped as malformed (their keys ran again)
    wall_time_s: float
    executor: str
    workers: int
    start_method: str  # "in-process", "fork", "spawn" or "ray"
    first_row_s: float | None = None  # from the call to the first row appended (set-up and warm-up)
    errors: int = 0  # tasks that raised on a node or lost their worker: no row, a rerun retries them
    error_keys: tuple = ()

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@lru_cache(maxsize=64)
def _world(name: str, cell_size_m: float | None = None):
    """A world by the name a row carries (a shipped name or a map file path)."""
    return load_case_world(name, cell_size_m)


def _describe(task: Task) -> str:
    world, sr, algorithm, seed = task.key
    return f"{world}{'' if sr is None else f' row {sr}'} {algorithm} seed {seed}"


def _samples(tasks: Sequence[Task]) -> list[Task]:
    first: dict[str, Task] = {}
    for t in tasks:
        first.setdefault(t.algorithm, t)
    return list(first.values())


def _same_point(a, b) -> bool:
    return all(abs(float(x) - float(y)) <= 1e-9 for x, y in zip(a, b, strict=True))


def check_compatible(out: Path, existing: list[dict], tasks: list[Task]) -> None:
    """Refuse to resume `out` when its rows were made under other settings (naming both)."""
    if not existing or not tasks:
        return
    s = tasks[0].settings
    for field, want, hint in (
        ("clearance_m", s.clearance_m, "--clearance"),
        ("objective", s.objective, "--objective"),
        ("robot", s.robot, "--robot / --limits"),
    ):
        for row in existing:
            have = row[field]
            same = math.isclose(have, want) if field == "clearance_m" else have == want
            if not same:
                unit = " m" if field == "clearance_m" else ""
                raise ValueError(
                    f"{out} holds rows with {field} {have!r}{unit}, not {want!r}{unit} ({hint}): "
                    "one results file holds one value; use another --out"
                )
    planned = next((r for r in existing if r["status"] == "ok" and r["execution"] is None), None)
    executed = next((r for r in existing if r["execution"] is not None), None)
    if s.execute and planned is not None:
        raise ValueError(
            f"{out} holds rows planned without --execute (e.g. {row_key(planned)}): use another --out"
        )
    if not s.execute and executed is not None:
        raise ValueError(f"{out} holds --execute rows (e.g. {row_key(executed)}): add --execute or use "
                         "another --out")
    by_key = {row_key(r): r for r in reversed(existing)}  # the first row of a key wins
    for t in tasks:
        row = by_key.get(t.key)
        if row is None:
            continue
        grid = load_case_world(t.case.source, t.case.cell_size_m).grid
        start, goal = grid.to_frame(t.case.start), grid.to_frame(t.case.goal)
        if not (_same_point(row["start"], start) and _same_point(row["goal"], goal)) or not math.isclose(
            row["cell_size_m"], grid.cell_size_m
        ):
            raise ValueError(
                f"{out} holds {_describe(t)} from {row['start']} to {row['goal']} (cells "
                f"{row['cell_size_m']:g} m), not from {start.tolist()} to {goal.tolist()} (cells "
                f"{grid.cell_size_m:g} m): use another --out"
            )


def _refuse_fleet_rows(out: Path, path: Path, found, tasks: list[Task]) -> None:
    """A file of `apso fleet batch` rows is not resumed as an experiment."""
    if found.malformed and not found.rows:
        from sim.batch.fleet_task import validate_fleet_row

        if scan(path, validate_fleet_row).rows:
            raise ValueError(f"{out} holds apso fleet batch rows, not experiment rows: use another --out")


def run_experiment(
    spec: ExperimentSpec,
    out: str | os.PathLike,
    executor: str = "local",
    workers: int | None = None,
    address: str | None = None,
    progress: bool = False,
    start_method: str = "auto",
) -> ExperimentSummary:
    """Run every task of `spec` whose key is not yet in `out`, appending one row per task.

    Everything is checked before `out` is created or locked; a second run on the same `out`
    raises `ResultsLocked`. `progress=True` shows a tqdm bar on stderr. `start_method`: how
    the local pool starts workers ("auto", "fork" or "spawn"; see `sim.batch.local_pool`).
    """
    counts = dict.fromkeys(("failed", "invalid", "executed", "execution_failed"), 0)

    def plan() -> list[Task]:
        if spec.rrd_dir is not None and Path(spec.rrd_dir).exists() and not Path(spec.rrd_dir).is_dir():
            raise ValueError(f"--rrd-dir {spec.rrd_dir!r} is not a directory")
        return plan_tasks(spec)

    def prepare() -> None:
        if spec.rrd_dir is not None:
            Path(spec.rrd_dir).mkdir(parents=True, exist_ok=True)

    def on_row(outcome: Outcome) -> None:
        counts["failed"] += outcome.status != "ok"
        counts["invalid"] += outcome.status == "ok" and not outcome.valid
        if outcome.execution_status is not None:
            counts["executed"] += 1
            counts["execution_failed"] += outcome.execution_status != "ok"

    kind = BatchKind(
        desc="experiment", command="apso experiment", log=log, row_key=row_key, run_line=run_task_line,
        run_row=run_task, outcome=Outcome.of, warm=warm_up, warm_arg=_samples, describe=_describe,
        refuse=_refuse_fleet_rows, check=check_compatible, chunksize=1 if spec.execute else 16,
        depth=1 if spec.execute else 2, bar_after_first_row=True,
    )
    run = drive(kind, out, plan, on_row, executor, workers, address, progress, start_method, prepare)
    return ExperimentSummary(**run.summary_fields(), **counts, first_row_s=run.first_row_s)
