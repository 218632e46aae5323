"""The batch driver both batch kinds share: check the executor and workers, take the results
file's lock, mend a cut last line, skip the keys already done, run the rest on the local pool or
on Ray, append one row per finished task, count a task that failed on a node as an error (no row:
a rerun retries it), and show progress.

What differs between `apso experiment` (`sim.batch.experiment`) and `apso fleet batch`
(`sim.batch.fleet`) is a `BatchKind`: the row schema and key, how one task runs, how the workers
warm up, how the pool is chunked, what refuses a results file, and how the progress bar starts.
"""

from __future__ import annotations

import contextlib
import logging
import os
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sim.batch.results_file import (
    Appender,
    ResultsLock,
    Scan,
    encode_row,
    repair_tail,
    results_path,
    scan,
    validate_row,
    warn_malformed,
)
from sim.batch.task_failure import TaskFailure

LOCAL_WORKERS_PER_CPU = 4  # local pool processes per CPU at most


@dataclass(frozen=True)
class BatchKind:
    """One kind of batch, as the driver needs it.

    `run_line(task)` gives (the row's JSON line, its outcome) for the local pool; `run_row(task)`
    gives the row dict on Ray, and `outcome(row)` what `run_line` gives beside the line.
    `refuse(out, path, found, tasks)` raises for a results file this batch must not resume; it
    runs before malformed lines are warned about, `check(out, rows, tasks)` after.
    `bar_after_first_row`: start the progress bar only once a row is in (the pool has forked by
    then); else it starts at once, without tqdm's monitor thread, and `postfix()` is shown.
    """

    desc: str  # the progress bar's label
    command: str  # who writes such results files (the lock's refusal message)
    log: logging.Logger
    row_key: Callable[[dict], tuple]
    run_line: Callable[[Any], tuple[bytes, Any]]
    run_row: Callable[[Any], dict]
    outcome: Callable[[dict], Any]
    warm: Callable[[Any], None]
    warm_arg: Callable[[list], Any]
    describe: Callable[[Any], str]
    refuse: Callable[[Path, Path, Scan, list], None]
    validate: Callable[[Any], dict] = validate_row
    check: Callable[[Path, list[dict], list], None] | None = None
    chunksize: int = 1
    depth: int = 1
    bar_after_first_row: bool = False
    postfix: Callable[[], str] | None = None


@dataclass(frozen=True)
class BatchRun:
    """What one call to `drive` did (each kind's summary is built from it)."""

    out: Path
    tasks: int
    ran: int
    malformed_lines: int
    wall_time_s: float
    executor: str
    workers: int
    start_method: str
    first_row_s: float | None
    error_keys: tuple

    @property
    def already_done(self) -> int:
        return self.tasks - self.ran

    def summary_fields(self) -> dict:
        """The fields both kinds' summaries share, by their names there."""
        return dict(
            out=str(self.out), tasks=self.tasks, already_done=self.already_done, ran=self.ran,
            malformed_lines=self.malformed_lines, wall_time_s=self.wall_time_s, executor=self.executor,
            workers=self.workers, start_method=self.start_method, errors=len(self.error_keys),
            error_keys=self.error_keys,
        )


def check_executor(executor: str, workers: int | None) -> int:
    """The executor's name checked, and the worker count (default: one per CPU) in its bounds."""
    if executor not in ("local", "ray"):
        raise ValueError(f"executor must be 'local' or 'ray', got {executor!r}")
    workers = workers or os.cpu_count() or 1
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    most = LOCAL_WORKERS_PER_CPU * (os.cpu_count() or 1)
    if executor == "local" and workers > most:  # each one a process: beyond, only thrashing
        raise ValueError(f"local workers must be <= {most} ({LOCAL_WORKERS_PER_CPU} per CPU), got {workers}")
    return workers


def drive(
    kind: BatchKind,
    out: str | os.PathLike,
    plan: Callable[[], list],
    on_row: Callable[[Any], None],
    executor: str = "local",
    workers: int | None = None,
    address: str | None = None,
    progress: bool = False,
    start_method: str = "auto",
    prepare: Callable[[], None] | None = None,
) -> BatchRun:
    """Run every task of `plan()` whose key is not yet in `out`, appending one row per task and
    passing each row's outcome to `on_row`.

    Everything (`plan()` included) is checked before `out` is created or locked; `prepare()` runs
    first under the lock. A second run on the same `out` raises `ResultsLocked`."""
    workers = check_executor(executor, workers)
    out = Path(out)
    results_path(out)  # a device, FIFO or directory is refused before anything is made
    t0 = time.perf_counter()
    tasks = plan()
    errors: list[tuple] = []
    first_row_s = None
    with ResultsLock(out, kind.command) as lock:  # makes a missing parent folder
        if prepare is not None:
            prepare()
        cut = repair_tail(lock.path)
        if cut:
            kind.log.warning(
                "%s: cut a last line of %d bytes without its newline (a write cut short)", out, cut
            )
        found = scan(lock.path, kind.validate)
        kind.refuse(out, lock.path, found, tasks)
        warn_malformed(out, found)
        if kind.check is not None:
            kind.check(out, found.rows, tasks)
        done = {kind.row_key(r) for r in found.rows}
        todo = [t for t in tasks if t.key not in done]
        used = min(workers, max(len(todo), 1))
        if executor == "ray":
            method = "ray"
        else:
            from sim.batch.local_pool import start_method as resolve

            method = "in-process" if used == 1 else resolve(start_method)
        appender = Appender(lock.path)
        bar = None
        try:
            if progress and todo and not kind.bar_after_first_row:
                bar = _bar(kind, len(todo), monitor=False)
            if not todo:
                rows: Iterator = _nothing()
            elif executor == "local":
                rows = _local(kind, todo, used, method, (lock.fileno(), appender.fileno()))
            else:
                rows = _ray(kind, todo, workers, address)
            with contextlib.closing(rows):
                for item in rows:
                    if progress and bar is None:  # after the first row: the pool has forked by now
                        bar = _bar(kind, len(todo), monitor=True)
                    if isinstance(item, TaskFailure):  # one line on stderr; no row: a rerun retries it
                        kind.log.warning("%s", item.line())
                        errors.append(item.key)
                    else:
                        line, outcome = item
                        appender.write_line(line)
                        if first_row_s is None:
                            first_row_s = time.perf_counter() - t0
                        on_row(outcome)
                    if bar is not None:
                        bar.update(1)
                        if kind.postfix is not None:
                            bar.set_postfix_str(kind.postfix())
        finally:
            appender.close()
            if bar is not None:
                bar.close()
    return BatchRun(
        out=out,
        tasks=len(tasks),
        ran=len(todo),
        malformed_lines=len(found.malformed),
        wall_time_s=time.perf_counter() - t0,
        executor=executor,
        workers=workers,
        start_method=method,
        first_row_s=first_row_s,
        error_keys=tuple(errors),
    )


def _nothing() -> Iterator:
    yield from ()


def _bar(kind: BatchKind, total: int, monitor: bool):
    from tqdm import tqdm

    if not monitor:
        tqdm.monitor_interval = 0  # no monitor thread: the pool may still fork
    return tqdm(total=total, desc=kind.desc, unit="run", dynamic_ncols=True)


def _local(
    kind: BatchKind, tasks: list, workers: int, start: str, close_in_child: Sequence[int]
) -> Iterator[tuple[bytes, Any]]:
    """Rows from the local pool (`sim.batch.local_pool`); one worker runs in this process."""
    from sim.batch.local_pool import run_pool

    if workers == 1:
        kind.warm(kind.warm_arg(tasks))
        for t in tasks:
            yield kind.run_line(t)
        return
    yield from run_pool(
        tasks, kind.run_line, workers, initializer=kind.warm, init_arg=kind.warm_arg(tasks),
        chunksize=kind.chunksize, depth=kind.depth, start=start, close_in_child=close_in_child,
        label=kind.describe,
    )


def _ray(
    kind: BatchKind, tasks: list, workers: int, address: str | None
) -> Iterator[tuple[bytes, Any] | TaskFailure]:
    """Rows from Ray (`sim.batch.ray.executor`): warm actors on every node, the package shipped; a
    task that fails on a node comes back as a `TaskFailure`, not a row."""
    from sim.batch.ray.executor import run_on_ray

    for item in run_on_ray(tasks, kind.run_row, workers, address):
        yield item if isinstance(item, TaskFailure) else (encode_row(item, kind.validate), kind.outcome(item))
