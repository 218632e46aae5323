"""Headless execution: step PyBullet at a fixed rate, track the trajectory, watch for contacts.

`execute` builds a fresh `p.DIRECT` client, the warehouse of the grid and the robot at the
path's start facing its first segment, then loops

    every control tick (control_hz):  measure pose -> Tracker.step -> wheel speeds -> record
    every physics step (time_step_s): stepSimulation -> contacts robot vs shelves / walls

until the tracker reports that the final pause at the goal has ended. The sim clock, not the
wall clock, drives everything, so the same inputs give a bit-identical run. A run still going at
`time_limit_s` raises `ExecutionTimeout`, which says where the robot stopped.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from controller.timing import Trajectory
from controller.tracking import Tolerances, Tracker, TrackingGains
from sim.bullet import p
from sim.robot import Robot, RobotSpec
from sim.world import World, build_world
from worlds.grid import Grid

SAMPLE_FIELDS = (
    "t_s",
    "x_m",
    "y_m",
    "theta_rad",
    "v_cmd_mps",
    "omega_cmd_radps",
    "left_radps",
    "right_radps",
    "cross_track_m",
    "segment",
)


CONTACT_TOL_M = 0.0  # a manifold point counts as a contact at distance <= this [m]


class ExecutionError(RuntimeError):
    """The robot did not complete the trajectory."""


class ExecutionTimeout(ExecutionError):
    """The run hit its time limit: robot stuck or goal never reached."""

    def __init__(
        self,
        message: str,
        sim_time_s: float,
        pose: tuple[float, float, float],
        segment: int,
        node: int,
        kind: str,
    ) -> None:
        super().__init__(message)
        self.sim_time_s = sim_time_s
        self.pose = pose
        self.segment = segment
        self.node = node
        self.kind = kind


@dataclass(frozen=True)
class ExecutionConfig:
    """Fixed physics step, control rate and the run's time limit."""

    time_step_s: float = 1.0 / 240.0  # physics step [s]
    control_hz: float = 80.0  # tracker rate [Hz]; rounded to a whole number of physics steps
    time_limit_s: float | None = None  # default: 1.5 x trajectory duration + 10 s
    settle_steps: int = 48  # physics steps with the wheels held before t = 0 (robot settles)
    # Contact points farther apart than this are dropped from a manifold [m]. Bullet's default
    # (0.02 m) keeps ~4 stale points per rolling wheel, which halves the step rate of a moving
    # robot; 1 mm keeps one point per wheel and leaves the trajectory unchanged. Bullet keeps
    # this value process-wide, so `configure_engine` sets it before every run.
    contact_breaking_threshold_m: float = 0.001
    gains: TrackingGains = field(default_factory=TrackingGains)
    tolerances: Tolerances = field(default_factory=Tolerances)
    spec: RobotSpec = field(default_factory=RobotSpec)

    def __post_init__(self) -> None:
        for name in ("time_step_s", "control_hz", "contact_breaking_threshold_m"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"ExecutionConfig.{name} must be a finite number > 0, got {value!r}")
        if self.time_limit_s is not None and not (self.time_limit_s > 0):
            raise ValueError(f"ExecutionConfig.time_limit_s must be > 0, got {self.time_limit_s!r}")

    @property
    def steps_per_tick(self) -> int:
        return max(1, round(1.0 / (self.control_hz * self.time_step_s)))

    @property
    def control_dt_s(self) -> float:
        return self.steps_per_tick * self.time_step_s


@dataclass(frozen=True, eq=False)
class Execution:
    """What happened: sim times, per-node arrivals, contacts, and per-tick samples."""

    simulated_s: float  # from t = 0 until the final pause at the goal ended
    node_arrival_s: np.ndarray  # sim time each node was reached (node 0 at 0)
    collisions: int  # contact episodes robot vs shelves/walls (onsets)
    contact_steps: int  # physics steps with such a contact
    samples: dict[str, np.ndarray]  # one entry per control tick, keys SAMPLE_FIELDS
    final_pose: tuple[float, float, float]
    final_position_error_m: float
    max_cross_track_m: float
    physics_steps: int
    wall_time_s: float  # stepping loop only
    cpu_time_s: float  # the same loop in process CPU time (robust to load from other processes)
    build_time_s: float  # world + robot
    body_count: int
    shelf_boxes: int

    @property
    def real_time_factor(self) -> float:
        return self.simulated_s / self.wall_time_s if self.wall_time_s > 0 else math.inf


def execute(grid: Grid, trajectory: Trajectory, config: ExecutionConfig | None = None) -> Execution:
    """Drive `trajectory` on `grid` in a new headless PyBullet client; raise on timeout."""
    config = config or ExecutionConfig()
    client = p.connect(p.DIRECT)
    try:
        return _run(client, grid, trajectory, config)
    finally:
        p.disconnect(physicsClientId=client)


def configure_engine(client: int, cfg: ExecutionConfig) -> None:
    """Fixed time step, deterministic pair order, the contact breaking threshold."""
    p.setPhysicsEngineParameter(
        fixedTimeStep=cfg.time_step_s,
        deterministicOverlappingPairs=1,
        contactBreakingThreshold=cfg.contact_breaking_threshold_m,
        physicsClientId=client,
    )


def _run(client: int, grid: Grid, trajectory: Trajectory, cfg: ExecutionConfig) -> Execution:
    t_build = time.perf_counter()
    configure_engine(client, cfg)
    world: World = build_world(client, grid)
    start = trajectory.segments[0].start_pose
    first_heading = trajectory.path.headings_rad[0]
    robot = Robot(client, (start[0], start[1], float(first_heading)), cfg.spec)
    for _ in range(cfg.settle_steps):
        p.stepSimulation(physicsClientId=client)
    build_time = time.perf_counter() - t_build

    tracker = Tracker(trajectory, cfg.spec.drive, cfg.control_dt_s, cfg.gains, cfg.tolerances)
    limit_s = cfg.time_limit_s if cfg.time_limit_s is not None else 1.5 * trajectory.duration_s + 10.0
    dt = cfg.control_dt_s
    spt = cfg.steps_per_tick
    obstacles = world.obstacle_bodies
    body = robot.body
    step = p.stepSimulation
    contacts = p.getContactPoints
    arrivals = np.full(trajectory.path.nodes, np.nan)
    rows: list[tuple] = []
    collisions = contact_steps = 0
    in_contact = False
    k = 0
    t0 = time.perf_counter()
    c0 = time.process_time()
    while True:
        t = k * dt
        pose = robot.pose()
        cmd = tracker.step(t, pose)
        if cmd.arrived_node >= 0:
            arrivals[cmd.arrived_node] = t
        rows.append(
            (
                t,
                pose[0],
                pose[1],
                pose[2],
                cmd.v_mps,
                cmd.omega_radps,
                cmd.left_radps,
                cmd.right_radps,
                cmd.cross_track_m,
                cmd.segment,
            )
        )
        if cmd.done:
            break
        if t >= limit_s:
            seg = trajectory.segments[cmd.segment]
            raise ExecutionTimeout(
                f"robot did not finish within the {limit_s:.1f} s time limit: stopped at "
                f"({pose[0]:.3f}, {pose[1]:.3f}) m, heading {math.degrees(pose[2]):.1f} deg, in segment "
                f"{cmd.segment} ({seg.kind} at node {seg.node}), {collisions} contact(s) with obstacles",
                t,
                pose,
                cmd.segment,
                seg.node,
                seg.kind,
            )
        robot.set_wheel_speeds(cmd.left_radps, cmd.right_radps)
        for _ in range(spt):
            step(physicsClientId=client)
            touching = False
            for ob in obstacles:
                points = contacts(bodyA=body, bodyB=ob, physicsClientId=client)
                if points and min(cp[8] for cp in points) <= CONTACT_TOL_M:
                    touching = True
            if touching:
                contact_steps += 1
                if not in_contact:
                    collisions += 1
            in_contact = touching
        k += 1
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    samples = {name: np.array([r[i] for r in rows]) for i, name in enumerate(SAMPLE_FIELDS)}
    samples["segment"] = samples["segment"].astype(np.int64)
    final = rows[-1][1:4]
    goal = trajectory.path.waypoints[-1]
    return Execution(
        simulated_s=rows[-1][0],
        node_arrival_s=arrivals,
        collisions=collisions,
        contact_steps=contact_steps,
        samples=samples,
        final_pose=(float(final[0]), float(final[1]), float(final[2])),
        final_position_error_m=float(math.hypot(final[0] - goal[0], final[1] - goal[1])),
        max_cross_track_m=float(np.max(samples["cross_track_m"])),
        physics_steps=k * spt,
        wall_time_s=wall,
        cpu_time_s=cpu,
        build_time_s=build_time,
        body_count=world.body_count,
        shelf_boxes=len(world.shelf_boxes),
    )
