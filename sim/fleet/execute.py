"""N robots executing an ADG in one headless PyBullet world.

One `p.DIRECT` client: the warehouse of the grid (`sim.world.build_world`, one static mesh),
and one robot of the profile's URDF (`sim.robot.Robot`) at each start cell, facing its first
run. Then, every control tick:

    measure every pose -> report the cells each measured disc has left (releases)
    -> every `Follower.step` -> wheel speeds
    every physics step: stepSimulation, contacts robot vs shelves/walls (one query per mesh),
    robot vs robot for the pairs within reach (their centres closer than 2 r + margin, found
    once per tick with numpy)

Dependencies are released from measured progress only. A stall (fault) holds a robot's wheels;
at its onset the arrivals are re-predicted from the fleet's state (`controller.fleet.predict`).
Deadlock: no robot left a cell or finished an action for `deadlock_s` while some have actions
left and none is stalled.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from controller.fleet.actions import Geometry, fleet_actions
from controller.fleet.adg import ActionGraph
from controller.fleet.follower import Follower
from controller.fleet.predict import FleetState, Propagator
from planner.motion import RobotLimits
from sim.bullet import p
from sim.execute import ExecutionConfig, configure_engine
from sim.fleet.faults import Stall
from sim.robot import Robot, RobotSpec
from sim.world import build_world
from worlds.grid import Grid

STATUSES = ("ok", "collision", "deadlock", "timeout")


@dataclass(frozen=True)
class FleetConfig:
    """Physics and control rates, limits of the run, and how often a pose is kept."""

    time_step_s: float = 1.0 / 60.0  # physics step [s]
    control_hz: float = 60.0  # follower rate [Hz]; rounded to whole physics steps
    solver_iterations: int = 10  # Bullet's constraint solver iterations (its default is 50)
    deadlock_s: float = 30.0  # no progress for this long with actions left: deadlock [s]
    time_limit_s: float | None = None  # default: 2 x predicted makespan + stalls + 60 s
    pair_margin_m: float = 0.2  # robot pairs closer than 2 r + this are checked for contact [m]
    sample_hz: float = 10.0  # poses kept for the recording [Hz]
    settle_steps: int = 48
    spec: RobotSpec = field(default_factory=RobotSpec)

    @property
    def steps_per_tick(self) -> int:
        return max(1, round(1.0 / (self.control_hz * self.time_step_s)))

    @property
    def control_dt_s(self) -> float:
        return self.steps_per_tick * self.time_step_s


@dataclass(frozen=True, eq=False)
class FleetExecution:
    """What happened to the fleet."""

    status: str
    arrival_s: np.ndarray  # (N,) end of each robot's final pause (nan: never)
    contacts_robot_robot: int  # contact episodes (onsets) between two robots
    contacts_robot_world: int  # contact episodes between a robot and a shelf or wall
    first_contacts: list[dict]
    deadlock: bool
    waiting: list[int]  # robots with actions left at a deadlock or timeout
    waits_s: np.ndarray  # (N,) time each robot held before an unreleased cell
    holds: np.ndarray  # (N,) times each robot braked to hold
    violations: int  # a measured disc overlapped a cell not yet released (should be 0)
    repredictions: list[dict]  # at each stall onset: time, predicted makespan
    sample_t: np.ndarray  # (K,)
    sample_pose: np.ndarray  # (K, N, 3)
    sample_waiting: np.ndarray  # (K, N) bool
    sample_action: np.ndarray  # (K, N) int: the action index (len(actions): done)
    sim_time_s: float
    wall_time_s: float
    cpu_time_s: float
    build_time_s: float
    physics_steps: int
    leave_s: list[np.ndarray] = field(default_factory=list)  # per robot, per cell: tick its leave was seen

    @property
    def finished(self) -> bool:
        return bool(np.isfinite(self.arrival_s).all())

    @property
    def simulated_makespan_s(self) -> float:
        return float(np.max(self.arrival_s)) if self.arrival_s.size else 0.0

    @property
    def real_time_factor(self) -> float:
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else math.inf


def execute_fleet(
    grid: Grid,
    adg: ActionGraph,
    limits: list[RobotLimits],
    geometry: Geometry,
    config: FleetConfig | None = None,
    stalls: tuple[Stall, ...] = (),
    predicted_makespan_s: float | None = None,
    clock_driven: np.ndarray | None = None,
) -> FleetExecution:
    """Execute `adg` on `grid` in a new headless PyBullet client; failed runs return too.

    `clock_driven` (tests and the comparison only): per robot the instant each of its cells may
    be entered, from a schedule, instead of the ADG's releases: what executing a plan by the
    clock does."""
    cfg = config or FleetConfig()
    client = p.connect(p.DIRECT)
    try:
        return _run(client, grid, adg, limits, geometry, cfg, stalls, predicted_makespan_s, clock_driven)
    finally:
        p.disconnect(physicsClientId=client)


def _run(client, grid, adg, limits, geo, cfg: FleetConfig, stalls, predicted_makespan_s, clock_driven):
    t_build = time.perf_counter()
    engine = ExecutionConfig(time_step_s=cfg.time_step_s, solver_iterations=cfg.solver_iterations)
    configure_engine(client, engine)
    world = build_world(client, grid)
    n = adg.agents
    dt = cfg.control_dt_s
    actions = fleet_actions(adg)
    followers: list[Follower] = []
    clock_now = [0.0]

    def released_fn(r: int):
        deps = adg.deps[r]
        if clock_driven is not None:
            times = clock_driven[r]
            return lambda m: clock_now[0] >= times[m]
        return lambda m: all(followers[q].st.left > i for q, i in deps[m])

    for r in range(n):
        followers.append(
            Follower(adg.robots[r], actions[r], limits[r], geo, cfg.spec.drive, released_fn(r), dt)
        )
    robots = [Robot(client, f.start_pose(), cfg.spec) for f in followers]
    for rb in robots:  # a robot at rest sleeps (Bullet skips it): ~8x cheaper than an awake one
        p.changeDynamics(
            rb.body, -1, activationState=p.ACTIVATION_STATE_ENABLE_SLEEPING, physicsClientId=client
        )
    idle = [True] * n
    wake = p.ACTIVATION_STATE_WAKE_UP
    wake_every = max(1, int(0.5 / dt))  # ticks: a quarter of Bullet's 2 s deactivation time
    for _ in range(cfg.settle_steps):
        p.stepSimulation(physicsClientId=client)
    for s in stalls:
        followers[s.robot].stall(s.start_s, s.end_s)
    build = time.perf_counter() - t_build

    bodies = [rb.body for rb in robots]
    body_index = {b: k for k, b in enumerate(bodies)}
    obstacles = world.obstacle_bodies
    reach = 2.0 * cfg.spec.footprint_radius_m + cfg.pair_margin_m
    stall_total = sum(s.duration_s for s in stalls)
    if cfg.time_limit_s is not None:
        limit_s = cfg.time_limit_s
    else:
        limit_s = 2.0 * (predicted_makespan_s or 60.0) + stall_total + 60.0
    every = max(1, round(1.0 / (cfg.sample_hz * dt)))
    spt = cfg.steps_per_tick
    step = p.stepSimulation
    contacts = p.getContactPoints
    rr_pairs_in_contact: set[tuple[int, int]] = set()
    rw_in_contact: set[int] = set()
    rr_count = rw_count = 0
    first_contacts: list[dict] = []
    pending_stalls = sorted(stalls, key=lambda s: s.start_s)
    repredictions: list[dict] = []
    propagator = Propagator(adg, limits, geo, dt)
    samples_t, samples_pose, samples_wait, samples_act = [], [], [], []
    last_progress = 0.0
    progress_key = [(-1, -1)] * n
    status = None
    poses = np.zeros((n, 3))
    leave_s = [np.full(ra.moves + 1, np.nan) for ra in adg.robots]  # the tick each cell's leave was seen
    k = 0
    t0 = time.perf_counter()
    c0 = time.process_time()
    while True:
        t = k * dt
        clock_now[0] = t
        for r, rb in enumerate(robots):
            poses[r] = rb.pose()
        for r, f in enumerate(followers):
            if not f.done:
                for m in f.left_cells(poses[r, 0], poses[r, 1]):
                    leave_s[r][m] = t
        waiting = np.zeros(n, dtype=bool)
        for r, f in enumerate(followers):
            cmd = f.step(t, tuple(poses[r]))
            waiting[r] = cmd.waiting
            rb = robots[r]
            moving = cmd.left_radps != 0.0 or cmd.right_radps != 0.0
            # A sleeping body ignores its motors: wake it when it starts to move, and again
            # every `wake_every` ticks while it moves (Bullet puts a body to sleep after 2 s
            # below its sleeping speeds, which a slow turn or a creep can be: a wake-up resets
            # that clock, so a commanded body never sleeps).
            if moving and (idle[r] or k % wake_every == 0):
                p.changeDynamics(rb.body, -1, activationState=wake, physicsClientId=client)
            if moving or not idle[r]:
                rb.set_wheel_speeds(cmd.left_radps, cmd.right_radps)
            idle[r] = not moving
            key = (f.st.index, f.st.left)
            if key != progress_key[r]:
                progress_key[r] = key
                last_progress = t
        while pending_stalls and pending_stalls[0].start_s < t + dt:
            s = pending_stalls.pop(0)
            state = FleetState(t, [f.snapshot(t) for f in followers])
            pred = propagator.run(state)
            repredictions.append(
                {
                    "t_s": t,
                    "robot": s.robot,
                    "stall_s": s.duration_s,
                    "predicted_makespan_s": pred.makespan_s,
                    "compute_s": pred.compute_s,
                    "predicted_arrival_s": pred.arrival_s.tolist(),
                }
            )
        if k % every == 0:
            samples_t.append(t)
            samples_pose.append(poses.copy())
            samples_wait.append(waiting)
            samples_act.append([f.st.index for f in followers])
        if all(f.done for f in followers):
            status = "ok"
            if k % every:
                samples_t.append(t)
                samples_pose.append(poses.copy())
                samples_wait.append(waiting)
                samples_act.append([f.st.index for f in followers])
            break
        if t >= limit_s:
            status = "timeout"
            break
        if t - last_progress > cfg.deadlock_s and not any(f.stalled for f in followers):
            status = "deadlock"
            break
        near = _near_pairs(poses, reach)
        for _ in range(spt):
            step(physicsClientId=client)
            touching_w: set[int] = set()
            for ob in obstacles:
                for cp in contacts(bodyA=ob, physicsClientId=client):
                    if cp[8] <= 0.0 and cp[2] in body_index:
                        touching_w.add(body_index[cp[2]])
            for r in touching_w - rw_in_contact:
                rw_count += 1
                if len(first_contacts) < 10:
                    first_contacts.append(
                        {"kind": "robot-world", "t_s": t, "robot": r, "xy": poses[r, :2].tolist()}
                    )
            rw_in_contact = touching_w
            touching_rr: set[tuple[int, int]] = set()
            for a, b in near:
                pts = contacts(bodyA=bodies[a], bodyB=bodies[b], physicsClientId=client)
                if pts and min(cp[8] for cp in pts) <= 0.0:
                    touching_rr.add((a, b))
            for pair in touching_rr - rr_pairs_in_contact:
                rr_count += 1
                if len(first_contacts) < 10:
                    first_contacts.append({"kind": "robot-robot", "t_s": t, "robots": list(pair)})
            rr_pairs_in_contact = touching_rr
        k += 1
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    arrival = np.array([f.finished_s if f.done else math.nan for f in followers])
    if status == "ok" and (rr_count or rw_count):
        status = "collision"
    elif status != "ok" and (rr_count or rw_count):
        status = "collision"
    waiting_robots = [r for r, f in enumerate(followers) if not f.done]
    return FleetExecution(
        status=status,
        arrival_s=arrival,
        contacts_robot_robot=rr_count,
        contacts_robot_world=rw_count,
        first_contacts=first_contacts,
        deadlock=status == "deadlock"
        or (status == "collision" and bool(waiting_robots) and t - last_progress > cfg.deadlock_s),
        waiting=waiting_robots,
        waits_s=np.array([f.hold_s for f in followers]),
        holds=np.array([f.holds for f in followers]),
        violations=sum(f.violations for f in followers),
        repredictions=repredictions,
        sample_t=np.array(samples_t),
        sample_pose=np.array(samples_pose).reshape(len(samples_t), n, 3),
        sample_waiting=np.array(samples_wait).reshape(len(samples_t), n),
        sample_action=np.array(samples_act).reshape(len(samples_t), n),
        sim_time_s=t,
        wall_time_s=wall,
        cpu_time_s=cpu,
        build_time_s=build,
        physics_steps=k * spt,
        leave_s=leave_s,
    )


def _near_pairs(poses: np.ndarray, reach: float) -> list[tuple[int, int]]:
    """Robot pairs (a < b) whose centres are closer than `reach` (all pairs at once with numpy:
    100 robots are 4950 distances, cheaper than a Python sweep)."""
    n = len(poses)
    if n < 2:
        return []
    xy = poses[:, :2]
    d = xy[:, None, :] - xy[None, :, :]
    close = np.triu((d * d).sum(axis=2) < reach * reach, 1)
    a, b = np.nonzero(close)
    return list(zip(a.tolist(), b.tolist(), strict=True))
