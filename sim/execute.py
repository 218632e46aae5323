"""Headless execution: step PyBullet at a fixed rate, track the trajectory, watch for contacts.

`execute` builds a fresh `p.DIRECT` client, the warehouse of the grid and the robot at the
path's start facing its first segment, then loops

    every control tick (control_hz):  measure pose -> Tracker.step -> wheel speeds -> record
    every physics step (time_step_s): stepSimulation -> contacts robot vs shelves / walls

until the tracker reports that the final pause at the goal has ended. The sim clock, not the
wall clock, drives everything, so the same inputs give a bit-identical run.

Node arrivals and the end are the tracker's continuous instants (see controller/tracking.py), so
`simulated_s` is not rounded to a control tick: it equals the trajectory's duration when the
robot keeps up, and exceeds it by the sum of the late arrivals otherwise.

Every run returns an `Execution`, failed ones too: `status` is "ok", "collision" (the robot
touched a shelf or wall, whether or not it then finished: see `finished`; the first contact is
kept) or "timeout" (no contact, but still going at `time_limit_s` of simulated time, or after
`wall_limit_s` of wall time: `wall_limited`; a heavily loaded machine or an absurd robot can
make a run slow, never endless). `stop` says where the run
ended; `raise_for_status()` turns a failure into an exception.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from controller.timing import Trajectory
from controller.tracking import Tolerances, Tracker, TrackingGains
from sim.bullet import p
from sim.eta import eta_series
from sim.robot import Robot, RobotSpec
from sim.world import World, build_world, obstacle_proximity, occupied_tiles, tile_cells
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
    "ref_x_m",
    "ref_y_m",
    "ref_v_mps",
    "ref_omega_radps",
    "segment_end_s",
)
STATUSES = ("ok", "collision", "timeout")
WALL_LIMIT_MARGIN_S = 300.0  # default wall limit: the simulated limit in wall seconds + this...
WALL_LIMIT_MAX_S = 3600.0  # ...but at most this [s]
# One physics step is not interruptible: a step of 1,000 iterations takes about 1.5 ms here, and
# a billion would never end, so larger counts are refused.
MAX_SOLVER_ITERATIONS = 1000


CONTACT_TOL_M = 0.0  # a manifold point counts as a contact at distance <= this [m]
# The contact query of a physics step is skipped while every obstacle is farther from the robot
# than its extent + the contact threshold + this margin + its travel in one control tick at
# TRAVEL_SPEED_BOUND_MPS (faster than any wheel here can drive it: 1.5 m/s for the default).
PROXIMITY_MARGIN_M = 0.05
TRAVEL_SPEED_BOUND_MPS = 10.0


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


class ExecutionCollision(ExecutionError):
    """The robot touched a shelf or a wall."""


@dataclass(frozen=True)
class Stop:
    """Where the run ended: time, measured pose, and the segment it was in."""

    sim_time_s: float
    pose: tuple[float, float, float]
    segment: int
    node: int  # the segment's node (0-based)
    kind: str  # the segment's kind: pause, rotate, drive

    def to_dict(self) -> dict:
        return {
            "sim_time_s": self.sim_time_s,
            "x_m": self.pose[0],
            "y_m": self.pose[1],
            "theta_rad": self.pose[2],
            "segment": self.segment,
            "node": self.node + 1,  # 1-based, like the path's node labels
            "kind": self.kind,
        }


@dataclass(frozen=True)
class Contact:
    """The first contact of the robot with a shelf or wall."""

    sim_time_s: float
    robot_xy: tuple[float, float]  # the robot's base position then [m]
    point_xyz: tuple[float, float, float]  # the contact point on the obstacle [m]

    def to_dict(self) -> dict:
        return {"sim_time_s": self.sim_time_s, "robot": list(self.robot_xy), "point": list(self.point_xyz)}


@dataclass(frozen=True)
class ExecutionConfig:
    """Fixed physics step, control rate and the run's time limit."""

    time_step_s: float = 1.0 / 240.0  # physics step [s]
    control_hz: float = 80.0  # tracker rate [Hz]; rounded to a whole number of physics steps
    time_limit_s: float | None = None  # default: 1.5 x trajectory duration + 10 s
    # Wall-clock limit of the stepping loop [s]; default min(time limit + 300 s, 3600 s).
    wall_limit_s: float | None = None
    settle_steps: int = 48  # physics steps with the wheels held before t = 0 (robot settles)
    # Bullet's constraint-solver iterations per step (pybullet's default is 50). The solver is
    # two thirds of a step's time. Fewer iterations leave the wheels' friction a little short of
    # converged, so a wheel slips a little more. The tracker makes that up while the motors have
    # speed in reserve: on the paper maps and Nav2's warehouse 20 iterations give the same
    # simulated times as 50 to 400, paths within the 1-9 mm band those spread over (the tracker
    # amplifies rounding), final position errors <= 1.1 mm (0.1 mm at 50). A robot whose motors
    # saturate cannot make it up: 8 m at a Burger's 12 V servo speed lags 37.5 ms more than with
    # 100-400 iterations (0.097 %; 50: 12.5 ms, 30: 25 ms, 10: 112.5 ms), three ticks of the
    # 80 Hz control, a tenth of the 1 % a validation gate allows. 30 iterations cost a
    # quarter more time per step. The fleet world uses 10.
    solver_iterations: int = 20
    # Contact points farther apart than this are dropped from a manifold [m]. Bullet's default
    # (0.02 m) keeps ~4 points per rolling wheel, two of them stale, which halves the step rate
    # of a moving robot; 1 mm keeps the two where the tread's edges touch the floor and leaves
    # the trajectory unchanged. Bullet keeps this value process-wide, so `configure_engine` sets
    # it before every run.
    contact_breaking_threshold_m: float = 0.001
    # Skip a physics step's contact query while no obstacle is within the robot's reach
    # (sim.world.ObstacleProximity): the same contacts, fewer queries on a big, open map.
    skip_far_contact_queries: bool = True
    gains: TrackingGains = field(default_factory=TrackingGains)
    tolerances: Tolerances = field(default_factory=Tolerances)
    spec: RobotSpec = field(default_factory=RobotSpec)

    def __post_init__(self) -> None:
        for name in ("time_step_s", "control_hz", "contact_breaking_threshold_m"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"ExecutionConfig.{name} must be a finite number > 0, got {value!r}")
        for name in ("time_limit_s", "wall_limit_s"):
            value = getattr(self, name)
            if value is not None and not (value > 0):
                raise ValueError(f"ExecutionConfig.{name} must be > 0, got {value!r}")
        n = self.solver_iterations
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_SOLVER_ITERATIONS:
            top = MAX_SOLVER_ITERATIONS
            raise ValueError(f"ExecutionConfig.solver_iterations must be an integer in 1..{top}, got {n!r}")

    @property
    def steps_per_tick(self) -> int:
        return max(1, round(1.0 / (self.control_hz * self.time_step_s)))

    @property
    def control_dt_s(self) -> float:
        return self.steps_per_tick * self.time_step_s


@dataclass(frozen=True, eq=False)
class Execution:
    """What happened: status, sim times, per-node arrivals, contacts, and per-tick samples."""

    status: str  # "ok", "collision" or "timeout" (STATUSES)
    finished: bool  # the final pause at the goal ended (a run with contacts may still finish)
    simulated_s: float  # from t = 0 until the final pause ended (until the stop, unfinished)
    node_arrival_s: np.ndarray  # sim instant each node was reached (node 0 at 0; nan: never)
    collisions: int  # contact episodes robot vs shelves/walls (onsets)
    contact_steps: int  # physics steps with such a contact
    first_contact: Contact | None
    stop: Stop  # where the run ended
    samples: dict[str, np.ndarray]  # one entry per control tick: SAMPLE_FIELDS and the ETAs
    final_pose: tuple[float, float, float]
    final_position_error_m: float
    max_cross_track_m: float
    physics_steps: int
    replans: int  # tracker re-plans from the measured state (disturbances)
    wall_time_s: float  # stepping loop only
    cpu_time_s: float  # the same loop in process CPU time (robust to load from other processes)
    build_time_s: float  # world + robot
    body_count: int
    shelf_boxes: int
    wall_limited: bool = False  # stopped by the wall-clock limit, not the simulated one
    # physics steps whose contact query was skipped: every obstacle provably out of reach
    # (sim.world.ObstacleProximity)
    unqueried_steps: int = 0
    wall_limit_s: float = math.inf  # that limit [s]

    @property
    def real_time_factor(self) -> float:
        return self.simulated_s / self.wall_time_s if self.wall_time_s > 0 else math.inf

    @property
    def message(self) -> str:
        """One line saying how the run ended."""
        st = self.stop
        where = (
            f"({st.pose[0]:.3f}, {st.pose[1]:.3f}) m, heading {math.degrees(st.pose[2]):.1f} deg, in segment "
            f"{st.segment} ({st.kind} at node {st.node + 1})"
        )
        contacts = f"{self.collisions} contact(s) with obstacles"
        if self.first_contact is not None:
            fc = self.first_contact
            x, y, _ = fc.point_xyz
            contacts += f", the first at {fc.sim_time_s:.3f} s at ({x:.3f}, {y:.3f}) m"
        if not self.finished:
            limit = (
                f"the wall-time limit ({self.wall_limit_s:g} s of wall time, {self.wall_time_s:.1f} s used)"
                if self.wall_limited else "the time limit"
            )
            return (
                f"robot did not finish within {limit}: stopped at {st.sim_time_s:.1f} s at {where}, "
                f"{contacts}"
            )
        return f"robot finished at {self.simulated_s:.3f} s at {where}, {contacts}"

    def raise_for_status(self) -> Execution:
        """Raise ExecutionTimeout or ExecutionCollision for a failed run; return self otherwise."""
        if not self.finished:
            st = self.stop
            raise ExecutionTimeout(self.message, st.sim_time_s, st.pose, st.segment, st.node, st.kind)
        if self.status == "collision":
            raise ExecutionCollision(self.message)
        return self


def execute(grid: Grid, trajectory: Trajectory, config: ExecutionConfig | None = None) -> Execution:
    """Drive `trajectory` on `grid` in a new headless PyBullet client; failed runs return too."""
    config = config or ExecutionConfig()
    occupied_tiles(grid, tile_cells(grid))  # its map-sized temporary before the client's memory
    client = p.connect(p.DIRECT)
    try:
        return _run(client, grid, trajectory, config)
    finally:
        p.disconnect(physicsClientId=client)
        release_free_heap()


_MALLOC_TRIM = None  # glibc's malloc_trim, False where there is none; looked up once


def release_free_heap() -> None:
    """Give the C heap's free pages back to the OS (glibc's `malloc_trim(0)`; elsewhere nothing).

    A client's world and buffers (~40 MB on Nav2's warehouse: `p.connect` alone holds 28 MB)
    are freed at `p.disconnect`, but glibc keeps the pages. rerun and arrow, which write the
    recording next, allocate through their own allocators and never reuse them, so a recorded
    run's peak memory carried both.
    """
    global _MALLOC_TRIM
    if _MALLOC_TRIM is None:
        import ctypes

        try:
            _MALLOC_TRIM = ctypes.CDLL(None).malloc_trim
        except (OSError, AttributeError):  # not glibc (musl, macOS)
            _MALLOC_TRIM = False
    if _MALLOC_TRIM:
        _MALLOC_TRIM(0)


def configure_engine(client: int, cfg: ExecutionConfig) -> None:
    """Fixed time step, deterministic pair order, the contact breaking threshold, the solver's
    iteration count."""
    p.setPhysicsEngineParameter(
        fixedTimeStep=cfg.time_step_s,
        deterministicOverlappingPairs=1,
        contactBreakingThreshold=cfg.contact_breaking_threshold_m,
        numSolverIterations=cfg.solver_iterations,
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
    travel = max(TRAVEL_SPEED_BOUND_MPS, 2.0 * cfg.spec.max_wheel_speed_radps * cfg.spec.wheel_radius_m)
    reach = (
        robot.extent_m()
        + cfg.contact_breaking_threshold_m
        + CONTACT_TOL_M
        + PROXIMITY_MARGIN_M
        + travel * cfg.control_dt_s
    )
    proximity = obstacle_proximity(grid, reach)
    gate = cfg.skip_far_contact_queries
    build_time = time.perf_counter() - t_build

    tracker = Tracker(trajectory, cfg.spec.drive, cfg.control_dt_s, cfg.gains, cfg.tolerances)
    limit_s = cfg.time_limit_s if cfg.time_limit_s is not None else 1.5 * trajectory.duration_s + 10.0
    wall_limit = cfg.wall_limit_s
    if wall_limit is None:
        wall_limit = min(limit_s + WALL_LIMIT_MARGIN_S, WALL_LIMIT_MAX_S)
    wall_limited = False
    clock = time.perf_counter
    dt = cfg.control_dt_s
    spt = cfg.steps_per_tick
    obstacles = world.obstacle_bodies
    body = robot.body
    step = p.stepSimulation
    contacts = p.getContactPoints
    arrivals = np.full(trajectory.path.nodes, np.nan)
    rows: list[tuple] = []
    collisions = contact_steps = skipped_ticks = 0
    first_contact: Contact | None = None
    in_contact = False
    k = 0
    t0 = time.perf_counter()
    c0 = time.process_time()
    while True:
        t = k * dt
        pose = robot.pose()
        cmd = tracker.step(t, pose)
        if cmd.arrived_node >= 0:
            arrivals[cmd.arrived_node] = cmd.arrived_at_s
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
                cmd.ref_x_m,
                cmd.ref_y_m,
                cmd.ref_v_mps,
                cmd.ref_omega_radps,
                cmd.segment_end_s,
            )
        )
        if cmd.done or t >= limit_s:
            break
        if clock() - t0 > wall_limit:
            wall_limited = True
            break
        robot.set_wheel_speeds(cmd.left_radps, cmd.right_radps)
        if gate and not proximity.is_near(pose[0], pose[1]):  # no obstacle within reach this tick
            for _ in range(spt):
                step(physicsClientId=client)
            in_contact = False
            skipped_ticks += 1
            k += 1
            continue
        for i in range(spt):
            step(physicsClientId=client)
            touching = None
            for ob in obstacles:
                points = contacts(bodyA=body, bodyB=ob, physicsClientId=client)
                if points:
                    closest = min(points, key=lambda cp: cp[8])
                    if closest[8] <= CONTACT_TOL_M:
                        touching = closest
            if touching is not None:
                contact_steps += 1
                if not in_contact:
                    collisions += 1
                if first_contact is None:
                    at = robot.pose()
                    first_contact = Contact(t + (i + 1) * cfg.time_step_s, (at[0], at[1]), tuple(touching[6]))
            in_contact = touching is not None
        k += 1
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    samples = {name: np.array([r[i] for r in rows]) for i, name in enumerate(SAMPLE_FIELDS)}
    samples["segment"] = samples["segment"].astype(np.int64)
    finished = tracker.done
    simulated = tracker.finished_s if finished else rows[-1][0]
    samples.update(eta_series(trajectory, samples, simulated if finished else math.nan))
    final = rows[-1][1:4]
    final_pose = (float(final[0]), float(final[1]), float(final[2]))
    seg = trajectory.segments[rows[-1][9]]
    goal = trajectory.path.waypoints[-1]
    status = "collision" if collisions else ("ok" if finished else "timeout")
    return Execution(
        status=status,
        finished=finished,
        simulated_s=simulated,
        node_arrival_s=arrivals,
        collisions=collisions,
        contact_steps=contact_steps,
        first_contact=first_contact,
        stop=Stop(rows[-1][0], final_pose, int(rows[-1][9]), seg.node, seg.kind),
        samples=samples,
        final_pose=final_pose,
        final_position_error_m=float(math.hypot(final[0] - goal[0], final[1] - goal[1])),
        max_cross_track_m=float(np.max(samples["cross_track_m"])),
        physics_steps=k * spt,
        replans=tracker.replans,
        wall_time_s=wall,
        cpu_time_s=cpu,
        build_time_s=build_time,
        body_count=world.body_count,
        shelf_boxes=len(world.shelf_boxes),
        wall_limited=wall_limited,
        wall_limit_s=float(wall_limit),
        unqueried_steps=skipped_ticks * spt,
    )
