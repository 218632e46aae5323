"""Path -> ruckig trajectory -> headless execution -> (optional) rerun recording -> report."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path as FsPath

from controller.limits import RobotLimits
from controller.timing import Trajectory, parameterise
from planner.problem import Path
from sim.execute import Execution, ExecutionConfig, execute
from sim.recording import write_recording
from sim.run_report import execution_report
from worlds.grid import Grid


@dataclass(frozen=True, eq=False)
class RunResult:
    trajectory: Trajectory
    execution: Execution
    report: dict  # DESIGN.md's `execution` object (+ extra keys)


def run_path(
    grid: Grid,
    path: Path,
    limits: RobotLimits | None = None,
    config: ExecutionConfig | None = None,
    rrd: str | FsPath | None = None,
    recording_id: str = "apso-run",
) -> RunResult:
    """Time `path`, drive it on `grid` headless and, when `rrd` is given, record it there."""
    limits = limits or RobotLimits()
    config = config or ExecutionConfig()
    trajectory = parameterise(path, limits)
    execution = execute(grid, trajectory, config)
    rec_wall = 0.0
    if rrd is not None:
        t0 = time.perf_counter()
        write_recording(
            rrd,
            grid,
            trajectory,
            execution,
            footprint_radius_m=config.spec.footprint_radius_m,
            recording_id=recording_id,
        )
        rec_wall = time.perf_counter() - t0
    report = execution_report(trajectory, execution, None if rrd is None else str(rrd), config, rec_wall)
    return RunResult(trajectory, execution, report)
