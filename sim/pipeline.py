"""Path -> ruckig trajectory -> headless execution -> (optional) rerun recording -> report.

Failed runs (a collision, a timeout) return a report too: its `status` says so. A recording
path that cannot be written fails first, before the run, with one `RecordingPathError`.

The `apso run` command has the recording written by a forked copy of this process
(`RecordingWriter`, `fork_recording=True`) when rerun is not loaded yet: the copy imports rerun
(about a second of CPU, most of the command's start-up) on the machine's other core while this
process drives the robot, then receives the execution through a pipe and makes the same
`write_recording` call as before.
Where there is no `os.fork`, or rerun is loaded already (its threads would not survive a fork),
or this process runs other Python threads, or `APSO_RECORD_FORK=0`, the recording is written in
this process, as before.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from dataclasses import dataclass
from multiprocessing.connection import Connection
from pathlib import Path as FsPath

from controller.limits import RobotLimits
from controller.timing import Trajectory, parameterise
from planner.problem import Path
from sim.execute import Execution, ExecutionConfig, execute
from sim.outfile import RecordingPathError, check_writable
from sim.run_report import execution_report
from worlds.grid import Grid


@dataclass(frozen=True, eq=False)
class RunResult:
    trajectory: Trajectory
    execution: Execution
    report: dict  # DESIGN.md's `execution` object (+ extra keys), JSON-safe

    @property
    def ok(self) -> bool:
        return self.execution.status == "ok"


def run_path(
    grid: Grid,
    path: Path,
    limits: RobotLimits | None = None,
    config: ExecutionConfig | None = None,
    rrd: str | FsPath | None = None,
    recording_id: str = "apso-run",
    *,
    clearance_m: float | None = None,
    properties: dict | None = None,
    fork_recording: bool = False,
) -> RunResult:
    """Time `path`, drive it on `grid` headless and, when `rrd` is given, record it there.

    `clearance_m` (the planning clearance) and `properties` (the run's parameters: world,
    algorithm, seed, objective, ...) go into the recording only. `fork_recording`: write the
    recording in a forked copy that imports rerun during the run (`RecordingWriter`; the `apso
    run` command's choice: a batch worker imports rerun once and keeps it, so it writes here).
    Never raises for a failed run: check `result.execution.status` or `result.report["status"]`.
    """
    limits = limits or RobotLimits()
    config = config or ExecutionConfig()
    if rrd is not None:
        check_writable(rrd)
    trajectory = parameterise(path, limits)
    if rrd is None:
        execution = execute(grid, trajectory, config)
        return RunResult(trajectory, execution, execution_report(trajectory, execution, None, config))
    options = dict(
        footprint_radius_m=config.spec.footprint_radius_m,
        recording_id=recording_id,
        clearance_m=clearance_m,
        properties=properties,
        tolerances=config.tolerances,
    )
    with RecordingWriter(rrd, grid, trajectory, options, fork=fork_recording) as writer:
        execution = execute(grid, trajectory, config)
        report = execution_report(trajectory, execution, str(rrd), config)
        t0 = time.perf_counter()
        writer.write(execution, report)
        report["recording_wall_s"] = time.perf_counter() - t0
    return RunResult(trajectory, execution, report)


def _write(rrd, grid: Grid, trajectory: Trajectory, execution: Execution, report: dict, options: dict):
    from sim.recording import write_recording  # rerun

    write_recording(rrd, grid, trajectory, execution, report=report, **options)


class RecordingWriter:
    """Writes one run's recording: in a forked copy of this process that imports rerun while the
    run goes on (module docstring), or here. `write` raises what `write_recording` raised
    (`RecordingPathError`, with its message); leaving the context ends the copy either way."""

    def __init__(self, rrd, grid: Grid, trajectory: Trajectory, options: dict, fork: bool = True) -> None:
        self.args = (rrd, grid, trajectory, options)
        self.fork = fork
        self.pid = 0
        self._to: Connection | None = None  # to the copy: the execution and the report
        self._back: Connection | None = None  # from the copy: its answer
        self.child_peak_rss_mb: float | None = None  # the copy's peak resident memory, when forked

    def __enter__(self) -> RecordingWriter:
        if (
            self.fork
            and hasattr(os, "fork")
            and "rerun" not in sys.modules
            and threading.active_count() == 1  # (a fork copies only this thread)
            and os.environ.get("APSO_RECORD_FORK") != "0"
        ):
            self._fork()
        return self

    def __exit__(self, *exc) -> None:
        self._close()

    def _fork(self) -> None:
        to_r, to_w = os.pipe()
        back_r, back_w = os.pipe()
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:  # the copy: never returns
            code = 1
            try:
                os.close(to_w)
                os.close(back_r)
                code = _serve(Connection(to_r, writable=False), Connection(back_w, readable=False), self.args)
            finally:
                sys.stderr.flush()
                os._exit(code)
        os.close(to_r)
        os.close(back_w)
        self.pid = pid
        self._to, self._back = Connection(to_w, readable=False), Connection(back_r, writable=False)

    def write(self, execution: Execution, report: dict) -> None:
        rrd, grid, trajectory, options = self.args
        reply = None
        if self.pid:
            try:
                self._to.send((execution, report))
                reply = self._back.recv()
            except (OSError, EOFError):  # the copy is gone (it could not import rerun, say): no answer
                pass
            self._close()
        if reply is None:  # not forked, or the copy failed before writing: write here
            _write(rrd, grid, trajectory, execution, report, options)
            return
        kind, message, self.child_peak_rss_mb = reply
        if kind == "ok":
            return
        if kind == "RecordingPathError":
            raise RecordingPathError(message)
        raise RuntimeError(f"writing the recording failed: {kind}: {message}")

    def _close(self) -> None:
        for conn in (self._to, self._back):
            if conn is not None:
                conn.close()
        self._to = self._back = None
        if self.pid:
            os.waitpid(self.pid, 0)
            self.pid = 0


def _serve(inbox: Connection, outbox: Connection, args: tuple) -> int:
    """The forked copy: import rerun and ask git for the recording's properties now, then write
    the run that arrives (nothing if none does)."""
    from sim.recording import software_properties  # the slow import, beside the parent's run

    software = software_properties()
    try:
        execution, report = inbox.recv()
    except EOFError:  # the parent's run failed or was interrupted: no recording
        return 0
    rrd, grid, trajectory, options = args
    options = {**options, "software": software}
    try:
        _write(rrd, grid, trajectory, execution, report, options)
        kind, message = "ok", ""
    except Exception as exc:  # handed to the parent, which raises it
        kind, message = type(exc).__name__, str(exc)
    import resource

    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KB on Linux
    outbox.send((kind, message, peak_mb))
    return 0
