"""Fleet batches: map x scenario type x N x solver x model x seed x delays fleet runs to a
resumable results file, on the experiment runner's executors.

One row per run (`sim.batch.fleet_task` has the schema and the key), appended the moment it
finishes, under the same lock as single-robot batches (`ResultsLock`). A run killed at any point
resumes from the rows it has: only the missing keys run again. Before the results file is
touched, every map, scenario file, N (the file must have that many rows, and they must fit the
map), solver, model, seed and delay is checked (`plan_fleet_tasks`); one error names the first
bad one.

Tasks are ordered N outermost (then seed, delays, map, scenario, solver, model), so a batch
cut short has its small fleets done on every map first.

Executors: the local pool (`sim.batch.local_pool`, one task per chunk; one worker runs in this
process) or Ray (`sim.batch.ray.executor.run_on_ray`), exactly as `apso experiment` uses them.
One results file holds one robot, one refinement budget and one planning budget; resuming with
another is refused, naming both. A results file of `apso experiment` rows is refused too.
"""

from __future__ import annotations

import logging
import math
import os
import re
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from sim.batch.driver import BatchKind, drive
from sim.batch.fleet_task import (
    MODELS,
    SOLVERS,
    FleetCase,
    FleetSettings,
    FleetTask,
    describe,
    fleet_row_key,
    run_fleet_task,
    run_fleet_task_line,
    validate_fleet_row,
)
from sim.batch.results_file import Scan, scan

log = logging.getLogger("sim.fleet_batch")

MAX_FLEET_RUNS = 100_000
MAX_AGENTS = 10_000
COMMAND = "apso fleet batch"
_SCEN_TYPE = re.compile(r"[A-Za-z]+(-\d+)?")


@dataclass(frozen=True)
class Delays:
    """How many robots stall: `count` of them, or `percent` % of N (rounded up)."""

    count: int | None = None
    percent: float | None = None

    @classmethod
    def parse(cls, text: str) -> Delays:
        t = text.strip()
        try:
            if t.endswith("%"):
                pct = float(t[:-1])
                if not (math.isfinite(pct) and 0 <= pct <= 100):
                    raise ValueError
                return cls(percent=pct)
            k = int(t)
            if k < 0:
                raise ValueError
            return cls(count=k)
        except ValueError:
            raise ValueError(f"--delays {text!r}: give K (robots, >= 0) or P% (0-100 % of N)") from None

    def of(self, agents: int) -> int:
        if self.count is not None:
            return self.count
        return math.ceil(self.percent * agents / 100.0 - 1e-9)

    def __str__(self) -> str:
        return str(self.count) if self.count is not None else f"{self.percent:g}%"


@dataclass(frozen=True)
class FleetBatchSpec:
    """The batch: every map x scenario type x N x solver x model x seed x delays."""

    maps: tuple[str, ...]
    scens: tuple[str, ...] = ("random",)
    agents: tuple[int, ...] = (10,)
    seeds: tuple[int, ...] = (0,)
    delays: tuple[Delays, ...] = (Delays(count=0),)
    delay_s: tuple[float, float] = (5.0, 20.0)
    solvers: tuple[str, ...] = ("lacam",)
    models: tuple[str, ...] = ("grid",)
    map_dir: str = "tests/data/movingai"  # where a map given by name is looked up
    settings: FleetSettings = field(default_factory=FleetSettings)

    def __post_init__(self) -> None:
        for name in ("maps", "scens", "agents", "seeds", "delays", "solvers", "models"):
            values = getattr(self, name)
            if not values:
                raise ValueError(f"a fleet batch needs at least one of --{name}")
            if len(set(values)) != len(values):
                raise ValueError(f"--{name} lists a value twice: {', '.join(str(v) for v in values)}")
        bad = [a for a in self.agents if not (1 <= a <= MAX_AGENTS)]
        if bad:
            raise ValueError(f"--agents must be 1..{MAX_AGENTS}, got {bad[0]}")
        if any(s < 0 for s in self.seeds):
            raise ValueError(f"--seeds must be >= 0, got {min(self.seeds)}")
        for name, known, values in (("solver", SOLVERS, self.solvers), ("model", MODELS, self.models)):
            for v in values:
                if v not in known:
                    raise ValueError(f"unknown {name} {v!r} (known: {', '.join(known)})")
        if "cbs" in self.solvers and "rotations" in self.models:
            raise ValueError("--solver cbs plans in the grid model only (drop rotations from --model)")
        for t in self.scens:
            if not _SCEN_TYPE.fullmatch(t):
                raise ValueError(f"--scens {t!r}: a scenario type (random, even, or e.g. random-2)")
        a, b = self.delay_s
        if not (math.isfinite(a) and math.isfinite(b) and 0 <= a <= b):
            raise ValueError(f"--delay-s {a:g}:{b:g}: needs 0 <= A <= B seconds")
        s = self.settings
        if not (isinstance(s.refine_iterations, int) and s.refine_iterations >= 0):
            raise ValueError(f"--refine-iterations must be an integer >= 0, got {s.refine_iterations!r}")
        for name, v in (
            ("--plan-time-limit", s.plan_time_limit_s),
            ("--tick", s.tick_s),
            ("--time-limit", s.time_limit_s),
            ("--wall-limit", s.wall_limit_s),
        ):
            if v is not None and not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number > 0 s, got {v!r}")


def _map_file(name: str, map_dir: str) -> Path:
    if name.endswith(".map") or os.sep in name:
        path = Path(name).expanduser()
    else:
        path = Path(map_dir).expanduser() / f"{name}.map"
    if not path.is_file():
        raise ValueError(
            f"--maps {name!r}: no map file {str(path)!r}"
            + ("" if name.endswith(".map") or os.sep in name else " (look-up folder: --map-dir)")
        )
    return path.resolve()


def resolve_fleet_cases(spec: FleetBatchSpec) -> list[FleetCase]:
    """Every map x scenario type, each map loaded and each scenario file checked to hold the
    largest N's rows on that map (one error naming the first bad one)."""
    from planner.mapf.instances import MapfInputError, problem_from_scen
    from sim.batch.fleet_task import load_grid
    from worlds.errors import MapFormatError

    cases = []
    for name in spec.maps:
        path = _map_file(name, spec.map_dir)
        try:
            grid = load_grid(str(path))
        except (MapFormatError, OSError, UnicodeDecodeError) as exc:
            raise ValueError(f"--maps {name!r}: {exc}") from None
        for t in spec.scens:
            kind = t if re.search(r"-\d+$", t) else f"{t}-1"
            scen = path.with_name(f"{path.stem}-{kind}.scen")
            if not scen.is_file():
                raise ValueError(f"--scens {t!r}: no scenario file {str(scen)!r} beside {path.name}")
            try:
                problem_from_scen(scen, max(spec.agents), grid)
            except (MapfInputError, MapFormatError, OSError, UnicodeDecodeError) as exc:
                raise ValueError(f"--scens {t!r} on {name}: {exc}") from None
            cases.append(FleetCase(name, str(path), scen.name, str(scen), re.sub(r"-\d+$", "", t)))
    return cases


def plan_fleet_tasks(spec: FleetBatchSpec) -> list[FleetTask]:
    """Every task of `spec`, checked, N outermost (module docstring)."""
    cases = resolve_fleet_cases(spec)
    for d in spec.delays:
        for n in spec.agents:
            if d.of(n) > n:
                raise ValueError(f"--delays {d}: {d.of(n)} stalled robots exceed N = {n}")
    runs = (
        len(cases)
        * len(spec.agents)
        * len(spec.seeds)
        * len(spec.delays)
        * len(spec.solvers)
        * len(spec.models)
    )
    if runs > MAX_FLEET_RUNS:
        raise ValueError(
            f"a fleet batch holds at most {MAX_FLEET_RUNS:,} runs, got {runs:,}: split it over "
            "several --out files"
        )
    tasks, seen = [], set()
    for n in spec.agents:
        for seed in spec.seeds:
            for d in spec.delays:
                k = d.of(n)
                span = None if k == 0 else tuple(float(v) for v in spec.delay_s)
                for case in cases:
                    for solver in spec.solvers:
                        for model in spec.models:
                            task = FleetTask(case, n, model, solver, seed, k, span, spec.settings)
                            if task.key not in seen:  # 0 and 0% are one run
                                seen.add(task.key)
                                tasks.append(task)
    return tasks


@dataclass(frozen=True)
class FleetBatchSummary:
    """What a call to `run_fleet_batch` did."""

    out: str
    tasks: int
    already_done: int
    ran: int
    statuses: dict  # status -> rows run now
    failed: int  # rows run now whose status is not "ok"
    malformed_lines: int
    wall_time_s: float
    executor: str
    workers: int
    start_method: str
    errors: int = 0  # tasks that raised on a node or lost their worker: no row, a rerun retries them
    error_keys: tuple = ()

    def to_dict(self) -> dict:
        d = dict(self.__dict__)
        d["error_keys"] = [list(k) for k in self.error_keys]
        return d


def check_fleet_compatible(out: Path, path: Path, found: Scan, tasks: list[FleetTask]) -> None:
    """Refuse to resume `out` when its rows were made under other settings, or are not fleet rows."""
    rows = found.rows
    if not rows and scan(path).rows:
        raise ValueError(f"{out} holds apso experiment rows, not fleet rows: use another --out")
    if not rows or not tasks:
        return
    from controller.profile import load_profile

    s = tasks[0].settings
    for name, want, flag in (
        ("robot", load_profile(s.robot).name, "--robot"),
        ("refine_iterations", s.refine_iterations, "--refine-iterations"),
        ("plan_time_limit_s", s.plan_time_limit_s, "--plan-time-limit"),
    ):
        for row in rows:
            if row[name] != want:
                raise ValueError(
                    f"{out} holds rows with {name} {row[name]!r}, not {want!r} ({flag}): one "
                    "results file holds one value; use another --out"
                )


def run_fleet_batch(
    spec: FleetBatchSpec,
    out: str | os.PathLike,
    executor: str = "local",
    workers: int | None = None,
    address: str | None = None,
    progress: bool = False,
    start_method: str = "auto",
) -> FleetBatchSummary:
    """Run every task of `spec` whose key is not yet in `out`, appending one row per task.

    Everything is checked before `out` is created or locked; a second run on the same `out`
    raises `ResultsLocked`. `progress=True` shows a tqdm bar on stderr (with the statuses so far)."""
    statuses: Counter = Counter()

    def on_row(status: str) -> None:
        statuses[status] += 1

    kind = BatchKind(
        desc="fleet batch", command=COMMAND, log=log, row_key=fleet_row_key, run_line=run_fleet_task_line,
        run_row=run_fleet_task, outcome=_status, warm=_warm, warm_arg=_no_arg, describe=describe,
        refuse=check_fleet_compatible, validate=validate_fleet_row,
        postfix=lambda: ", ".join(f"{k} {v}" for k, v in sorted(statuses.items())),
    )
    run = drive(kind, out, lambda: plan_fleet_tasks(spec), on_row, executor, workers, address, progress,
                start_method)
    return FleetBatchSummary(
        **run.summary_fields(),
        statuses=dict(statuses),
        failed=sum(v for k, v in statuses.items() if k != "ok"),
    )


def _status(row: dict) -> str:
    return row["status"]


def _no_arg(_tasks: list[FleetTask]) -> None:
    return None


def _warm(_arg) -> None:
    """Load the MAPF solvers' kernels once (before the fork, or in each spawned worker)."""
    from planner.mapf.solvers import warm_up

    warm_up()


__all__ = [
    "Delays",
    "FleetBatchSpec",
    "FleetBatchSummary",
    "plan_fleet_tasks",
    "resolve_fleet_cases",
    "run_fleet_batch",
]
