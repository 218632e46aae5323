"""Execution-time validation: plan (or load) a path, time it, drive it in PyBullet, compare.

    result = validate("map3", "apso", robot="turtlebot3_burger", max_error_pct=1.0)
    assert result.passed and result.collisions == 0

`validate` takes a world (shipped name, map file or `World`), what to drive (a planner name or
object, a path file, a `Path` or an (n, 2) array of map-frame points), and a robot profile
(`controller.profile`: name, TOML file or `RobotProfile`). The profile gives the planning
clearance (footprint + margin, unless `clearance_m` is given), the limits of every prediction
(Eq. 33 and the executed time) and the simulated robot.

An external path is checked exactly at the clearance before anything runs: start and goal free
(`StartBlocked` / `GoalBlocked`), then every segment (`ExternalPathRejected`, which names the
first bad segment and its endpoints in the map frame).

The gate compares the simulated time with one prediction, `against`:

    "executed"  the trajectory's duration = the closed-form executed time (default)
    "eq33"      Eq. 33's motion time (infinite acceleration)

    error_pct = 100 |simulated - predicted| / predicted;   passed = error_pct <= max_error_pct
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, replace
from pathlib import Path as FsPath
from typing import Any

import numpy as np

from controller.limits import RobotLimits
from controller.profile import RobotProfile, load_profile
from planner.base import Plan
from planner.metrics import path_metrics
from planner.pathfile import arrival_times
from planner.problem import Path, Problem
from sim.execute import ExecutionConfig
from sim.pipeline import RunResult, run_path
from worlds.catalog import World, load_world
from worlds.grid import Grid

GATE_AGAINST = ("executed", "eq33")
EXTERNAL = "external"  # the algorithm name of a path that came from elsewhere


class ExternalPathRejected(ValueError):
    """An external path that is not valid at the clearance: nothing was run."""

    def __init__(self, message: str, segment: int) -> None:
        super().__init__(message)
        self.segment = segment  # 0-based index of the first bad segment


@dataclass(frozen=True)
class NodeTiming:
    """When one node was reached: predicted and simulated [s] (the node's pause starts)."""

    node: int  # 1-based, as in the text report
    predicted_s: float
    simulated_s: float | None  # None: never reached

    @property
    def lag_s(self) -> float | None:
        return None if self.simulated_s is None else self.simulated_s - self.predicted_s

    def to_dict(self) -> dict:
        return {"node": self.node, "predicted_s": self.predicted_s, "simulated_s": self.simulated_s,
                "lag_s": self.lag_s}


@dataclass(frozen=True, eq=False)
class ValidationResult:
    """One validated run: what was driven, by which robot, and how its times compare."""

    world: str
    robot: RobotProfile
    limits: RobotLimits  # the limits every prediction used (the profile's unless overridden)
    clearance_m: float
    plan: Plan  # algorithm ("external" for a given path), path (grid frame), metrics
    run: RunResult  # trajectory, execution, report (DESIGN.md's `execution` object)
    against: str  # "executed" or "eq33"
    predicted_s: float  # the prediction compared
    simulated_s: float
    max_error_pct: float | None
    nodes: tuple[NodeTiming, ...]

    @property
    def error_pct(self) -> float:
        """100 |simulated - predicted| / predicted."""
        return 100.0 * abs(self.simulated_s - self.predicted_s) / self.predicted_s

    @property
    def lag_s(self) -> float:
        """simulated - predicted [s]: positive when the robot is late."""
        return self.simulated_s - self.predicted_s

    @property
    def passed(self) -> bool | None:
        """The gate's verdict; None when no `max_error_pct` was set. A run that collided or did
        not finish never passes."""
        if self.max_error_pct is None:
            return None
        return self.status == "ok" and self.error_pct <= self.max_error_pct

    @property
    def eq33_s(self) -> float:
        return self.plan.metrics.motion_time_s

    @property
    def executed_s(self) -> float:
        """The closed-form executed time (planner.motion)."""
        return self.plan.metrics.executed_time_s

    @property
    def trajectory_s(self) -> float:
        """The ruckig trajectory's duration (equals `executed_s` to rounding)."""
        return self.run.trajectory.duration_s

    @property
    def status(self) -> str:
        """The run's status ("ok" unless the executor reports a failed run)."""
        return str(self.run.report.get("status", "ok"))

    @property
    def collisions(self) -> int:
        return self.run.execution.collisions

    @property
    def final_position_error_m(self) -> float:
        return self.run.execution.final_position_error_m

    @property
    def max_cross_track_m(self) -> float:
        return self.run.execution.max_cross_track_m

    def gate_dict(self) -> dict:
        """The gate's part of `apso run --json` (execution.gate)."""
        return {
            "against": self.against,
            "predicted_s": self.predicted_s,
            "simulated_s": self.simulated_s,
            "lag_s": self.lag_s,
            "error_pct": self.error_pct,
            "max_error_pct": self.max_error_pct,
            "passed": self.passed,
            "verdict": {None: "off", True: "pass", False: "fail"}[self.passed],
            "nodes": [n.to_dict() for n in self.nodes],
        }

    def table(self) -> str:
        """The per-node table: node, predicted arrival, simulated arrival, lag."""
        return node_table(self.gate_dict())


def node_table(gate: dict, nodes: bool = True) -> str:
    """Text of a gate dict: the verdict line and (with `nodes`) one line per node."""
    what = "executed time (trajectory)" if gate["against"] == "executed" else "Eq. 33"
    limit = gate["max_error_pct"]
    verdict = ""
    if limit is not None:
        verdict = f" {'<=' if gate['passed'] else '>'} {limit:g} %: {gate['verdict'].upper()}"
    lines = [
        f"  gate: simulated {gate['simulated_s']:.3f} s vs {what} {gate['predicted_s']:.3f} s, "
        f"|error| {gate['error_pct']:.2f} %{verdict}",
    ]
    if not nodes:
        return lines[0]
    lines.append(f"  node  predicted [s]  simulated [s]   lag [s]   ({gate['against']})")
    for n in gate["nodes"]:
        sim = "            -" if n["simulated_s"] is None else f"{n['simulated_s']:13.3f}"
        lag = "" if n["lag_s"] is None else f"{n['lag_s']:+9.3f}"
        lines.append(f"  {n['node']:4d}  {n['predicted_s']:13.3f}  {sim}  {lag}")
    return "\n".join(lines)


def check_against(against: str) -> str:
    if against not in GATE_AGAINST:
        raise ValueError(f"unknown gate prediction {against!r} (known: {', '.join(GATE_AGAINST)})")
    return against


def check_max_error(max_error_pct: float | None) -> float | None:
    if max_error_pct is None:
        return None
    ok = isinstance(max_error_pct, (int, float)) and not isinstance(max_error_pct, bool)
    if not (ok and math.isfinite(max_error_pct) and max_error_pct >= 0):
        raise ValueError(f"max_error_pct must be a finite number >= 0 %, got {max_error_pct!r}")
    return float(max_error_pct)


def external_plan(grid: Grid, waypoints: np.ndarray, clearance_m: float, limits: RobotLimits) -> Plan:
    """A path from elsewhere (grid-frame waypoints), checked exactly at `clearance_m`.

    Start and goal must be free (`Problem` raises `StartBlocked` / `GoalBlocked` and the
    out-of-bounds errors), no segment may have zero length, and every segment must be valid
    (`ExternalPathRejected` names the first bad one). The metrics have planning time 0.
    """
    w = np.asarray(waypoints, dtype=np.float64).reshape(-1, 2)
    problem = Problem(grid, tuple(w[0]), tuple(w[-1]), clearance_m, limits=limits)
    n = len(w) - 1
    for k in np.flatnonzero(np.hypot(*np.diff(w, axis=0).T) == 0.0):
        raise ExternalPathRejected(
            f"external path: segment {k + 1} of {n} (node {k + 1} -> {k + 2}) has zero length at "
            f"{grid.format_point(w[k])}: remove the repeated point",
            int(k),
        )
    bad = problem.collision.first_invalid_segment(w)
    if bad is not None:
        raise ExternalPathRejected(
            f"external path: segment {bad + 1} of {n} (node {bad + 1} -> {bad + 2}, "
            f"{grid.format_point(w[bad])} -> {grid.format_point(w[bad + 1])}) enters an obstacle "
            f"or the border at clearance {clearance_m:g} m",
            bad,
        )
    path = Path(w)
    return Plan(EXTERNAL, path, path_metrics(path, 0.0, limits))


def _config_for(profile: RobotProfile, config: ExecutionConfig | None) -> ExecutionConfig:
    config = config or ExecutionConfig()
    if config.spec.profile == profile:
        return config
    return replace(config, spec=replace(config.spec, profile=profile))


def run_plan(
    world: str,
    grid: Grid,
    plan: Plan,
    robot: RobotProfile,
    *,
    limits: RobotLimits | None = None,
    clearance_m: float | None = None,
    max_error_pct: float | None = None,
    against: str = "executed",
    config: ExecutionConfig | None = None,
    rrd: str | os.PathLike | None = None,
    recording_id: str = "apso-run",
    properties: dict | None = None,
    fork_recording: bool = False,
) -> ValidationResult:
    """Time `plan`'s path at `limits` (default: the robot's), drive it with `robot`, compare.

    `properties` (the run's parameters: world, algorithm, seed, objective, ...) go into the
    recording, beside the robot and the clearance added here. `fork_recording`: see `run_path`.
    """
    check_against(against)
    max_error_pct = check_max_error(max_error_pct)
    limits = limits or robot.limits
    clearance = robot.clearance_m if clearance_m is None else float(clearance_m)
    props = {"world": world, "algorithm": plan.algorithm, **(properties or {}), "robot": robot.name}
    run = run_path(grid, plan.path, limits, config=_config_for(robot, config), rrd=rrd,
                   recording_id=recording_id, clearance_m=clearance, properties=props,
                   fork_recording=fork_recording)
    report = run.report
    if against == "executed":
        predicted = float(report["predicted_trajectory_s"])
        node_pred = run.trajectory.node_arrival_s
    else:
        predicted = float(report["predicted_eq33_s"])
        node_pred = arrival_times(plan.path, limits)[0]
    node_sim = run.execution.node_arrival_s
    nodes = tuple(
        NodeTiming(k + 1, float(node_pred[k]), None if not math.isfinite(node_sim[k]) else float(node_sim[k]))
        for k in range(plan.path.nodes)
    )
    return ValidationResult(
        world=world,
        robot=robot,
        limits=limits,
        clearance_m=clearance,
        plan=plan,
        run=run,
        against=against,
        predicted_s=predicted,
        simulated_s=float(report["simulated_s"]),
        max_error_pct=max_error_pct,
        nodes=nodes,
    )


def _world(world: str | os.PathLike | World) -> World:
    return world if isinstance(world, World) else load_world(os.fspath(world))


def _is_path_file(value: Any) -> bool:
    if isinstance(value, os.PathLike):
        return True
    return isinstance(value, str) and FsPath(value).suffix.lower() in (".csv", ".json", ".yaml", ".yml")


def validate(
    world: str | os.PathLike | World,
    path_or_planner: Any = "apso",
    *,
    robot: str | os.PathLike | RobotProfile | None = None,
    max_error_pct: float | None = None,
    against: str = "executed",
    seed: int = 0,
    clearance_m: float | None = None,
    start: tuple[float, float] | None = None,
    goal: tuple[float, float] | None = None,
    objective: str = "eq33",
    config: ExecutionConfig | None = None,
    rrd: str | os.PathLike | None = None,
) -> ValidationResult:
    """Plan or load a path on `world`, time it, execute it headless with `robot`, compare.

    `path_or_planner`: a planner name ("apso", "astar", ...) or object (`plan(problem, rng)`),
    planned from `start` to `goal` (map-frame points [m]; default the world's cells) with
    `seed` and `objective`; or a path file (.csv / .json / .yaml: `planner.pathfile`), an
    (n, 2) array of map-frame points, or a `planner.problem.Path` (grid frame), which is checked
    exactly first (module docstring). `robot`: a profile name, TOML file or `RobotProfile`
    (default: the stack's robot). `clearance_m` defaults to the profile's footprint + margin.
    `max_error_pct` sets the gate (None: compare, no verdict); `against` picks the prediction.
    """
    check_against(against)
    max_error_pct = check_max_error(max_error_pct)
    profile = load_profile(robot)
    w = _world(world)
    grid = w.grid
    clearance = profile.clearance_m if clearance_m is None else float(clearance_m)
    limits = profile.limits
    given: np.ndarray | None = None
    if isinstance(path_or_planner, Path):
        given = path_or_planner.waypoints
    elif _is_path_file(path_or_planner):
        from planner.pathfile import read_path

        given = read_path(path_or_planner, grid)
    elif isinstance(path_or_planner, (np.ndarray, list, tuple)):
        given = grid.from_frame(np.asarray(path_or_planner, dtype=np.float64).reshape(-1, 2))
    if given is not None:
        if start is not None or goal is not None:
            raise ValueError("a given path has its own start and goal: drop start/goal")
        plan = external_plan(grid, given, clearance, limits)
    else:
        plan = _plan(w, path_or_planner, clearance, limits, seed, start, goal, objective)
    rec_id = f"{w.name}-{plan.algorithm}-{profile.name}"
    props = {"seed": seed if given is None else None, "objective": objective if given is None else None}
    return run_plan(w.name, grid, plan, profile, clearance_m=clearance, max_error_pct=max_error_pct,
                    against=against, config=config, rrd=rrd, recording_id=rec_id, properties=props)


def _plan(w: World, planner: Any, clearance: float, limits: RobotLimits, seed: int, start, goal,
          objective: str) -> Plan:
    from planner.base import solve
    from planner.registry import make_planner

    if isinstance(planner, str):
        planner = make_planner(planner)
    elif not callable(getattr(planner, "plan", None)):
        raise TypeError(
            "path_or_planner must be a planner name or object, a path file, a Path or an (n, 2) "
            f"array, got {type(planner).__name__}"
        )
    grid = w.grid

    def endpoint(which: str, xy, cell) -> tuple[float, float]:
        if xy is not None:
            return tuple(float(v) for v in grid.from_frame(xy))
        if cell is None:
            raise ValueError(f"world {w.name!r} names no {which}: pass {which}=(x, y) in metres")
        return grid.cell_centre(*cell)

    problem = Problem(
        grid,
        endpoint("start", start, w.start_cell),
        endpoint("goal", goal, w.goal_cell),
        clearance,
        limits=limits,
        objective=objective,
    )
    return solve(planner, problem, np.random.default_rng(seed))
