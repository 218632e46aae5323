import math

import numpy as np
import pytest

from controller.timing import parameterise
from planner.geometry.collision import Collision
from planner.problem import Path
from sim.execute import ExecutionCollision, ExecutionConfig, ExecutionTimeout, execute
from worlds.grid import Grid

BLOCKED = np.zeros((10, 10), bool)
BLOCKED[3:7, 3:7] = True  # a 4 x 4 m shelf block in the middle
GRID = Grid(BLOCKED)
LOOP = Path(np.array([[0.5, 0.5], [8.5, 0.5], [8.5, 8.5], [1.5, 8.5], [0.5, 2.5]]))


@pytest.fixture(scope="module")
def run():
    assert Collision(GRID, 0.25).first_invalid_segment(LOOP.waypoints) is None
    tr = parameterise(LOOP)
    return tr, execute(GRID, tr)


def test_execution_matches_trajectory(run):
    tr, ex = run
    assert ex.status == "ok" and ex.finished and ex.first_contact is None
    assert ex.collisions == 0 and ex.contact_steps == 0
    # never faster than the time-optimal profile, and within 0.5 % of it
    assert tr.duration_s <= ex.simulated_s <= 1.005 * tr.duration_s
    assert np.all(ex.node_arrival_s >= tr.node_arrival_s)
    assert ex.final_position_error_m <= 0.02
    assert not np.isnan(ex.node_arrival_s).any()
    assert np.all(np.diff(ex.node_arrival_s) > 0)
    assert np.max(ex.node_arrival_s - tr.node_arrival_s) < 0.1
    assert ex.max_cross_track_m < 0.05
    # final heading is the last segment's
    assert abs(math.remainder(ex.final_pose[2] - LOOP.headings_rad[-1], 2 * math.pi)) < 0.01
    assert ex.body_count == 3 and ex.shelf_boxes == 1  # floor, obstacle mesh, robot


def test_same_inputs_give_identical_runs(run):
    tr, ex = run
    again = execute(GRID, tr)
    assert again.simulated_s == ex.simulated_s
    assert again.final_pose == ex.final_pose
    assert np.array_equal(again.samples["x_m"], ex.samples["x_m"])


def test_samples_are_per_control_tick(run):
    _, ex = run
    t = ex.samples["t_s"]
    cfg = ExecutionConfig()
    assert np.allclose(np.diff(t), cfg.control_dt_s)
    assert ex.physics_steps == (len(t) - 1) * cfg.steps_per_tick


def test_path_through_a_shelf_stops_and_still_reports():
    through = Path(np.array([[1.5, 5.0], [8.5, 5.0]]))  # straight through the shelf block
    tr = parameterise(through)
    ex = execute(GRID, tr, ExecutionConfig(time_limit_s=12.0))
    assert ex.status == "collision" and not ex.finished
    assert ex.collisions >= 1 and ex.contact_steps > 0
    # pressed against the shelf face at x = 3 m, not through it (footprint radius 0.19 m)
    assert 2.7 < ex.final_pose[0] <= 3.0 - 0.19 + 0.002
    fc = ex.first_contact
    assert fc.point_xyz[0] == pytest.approx(3.0, abs=0.002) and 3.0 <= fc.point_xyz[1] <= 7.0
    assert 0 < fc.sim_time_s < 12.0 and fc.robot_xy[0] == pytest.approx(2.81, abs=0.01)
    st = ex.stop
    assert st.kind == "drive" and st.node == 0 and st.segment == 1
    assert st.sim_time_s == pytest.approx(12.0, abs=0.05) and ex.simulated_s == st.sim_time_s
    assert np.isnan(ex.node_arrival_s[1])
    assert np.isnan(ex.samples["eta_actual_s"]).all()  # no end, so no actual remaining time
    with pytest.raises(ExecutionTimeout, match=r"time limit.*stopped at.*contact") as info:
        ex.raise_for_status()
    assert info.value.kind == "drive" and info.value.pose == ex.final_pose


def test_a_touch_that_finishes_is_a_collision():
    # the goal puts the footprint (radius 0.19 m) 2 mm into the shelf face at x = 3 m: the robot
    # is held 3 mm short, within the 5 mm tolerance, comes to rest there and arrives
    short = Path(np.array([[1.5, 5.0], [2.812, 5.0]]))
    ex = execute(GRID, parameterise(short))
    assert ex.finished and ex.status == "collision" and ex.collisions == 1
    assert ex.first_contact.point_xyz[0] == pytest.approx(3.0, abs=0.002)
    assert 2.808 < ex.final_pose[0] < 2.81
    with pytest.raises(ExecutionCollision, match="finished at"):
        ex.raise_for_status()


@pytest.mark.parametrize(
    "kw",
    [
        dict(time_step_s=0.0),
        dict(control_hz=math.nan),
        dict(time_limit_s=-1.0),
        dict(solver_iterations=0),
        dict(solver_iterations=10**9),
        dict(solver_iterations=2.5),
        dict(solver_iterations=True),
    ],
)
def test_bad_config_rejected_by_name(kw):
    with pytest.raises(ValueError, match=next(iter(kw))):
        ExecutionConfig(**kw)


@pytest.mark.parametrize("iterations", [None, 7])
def test_the_engine_gets_the_configured_solver_iterations(iterations):
    """`configure_engine` hands Bullet the iteration count: 20 by default, not pybullet's 50."""
    from sim.bullet import p
    from sim.execute import configure_engine

    cfg = ExecutionConfig() if iterations is None else ExecutionConfig(solver_iterations=iterations)
    client = p.connect(p.DIRECT)
    try:
        assert p.getPhysicsEngineParameters(physicsClientId=client)["numSolverIterations"] == 50
        configure_engine(client, cfg)
        params = p.getPhysicsEngineParameters(physicsClientId=client)
    finally:
        p.disconnect(physicsClientId=client)
    assert params["numSolverIterations"] == (20 if iterations is None else iterations)
    assert params["fixedTimeStep"] == cfg.time_step_s


def test_release_free_heap_gives_freed_pages_back():
    """glibc keeps pages freed below a live block; `release_free_heap` (called after every run's
    disconnect) returns them: what PyBullet's freed world would otherwise keep."""
    import ctypes
    import sys

    from sim.execute import release_free_heap

    try:
        libc = ctypes.CDLL(None)
        libc.malloc_trim  # noqa: B018  (glibc only)
    except (OSError, AttributeError):
        pytest.skip("not glibc")
    if not sys.platform.startswith("linux"):
        pytest.skip("reads /proc")
    libc.malloc.restype = ctypes.c_void_p
    libc.free.argtypes = [ctypes.c_void_p]

    def rss_mb() -> float:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * 4096 / 2**20

    blocks = [libc.malloc(4096) for _ in range(16384)]  # 64 MB of small blocks, from the heap
    for b in blocks:
        ctypes.memset(b, 1, 4096)  # touched: resident
    pin = libc.malloc(64)  # a live block above them: the heap's top cannot shrink
    for b in blocks:
        libc.free(b)
    held = rss_mb()
    release_free_heap()
    released = held - rss_mb()
    libc.free(pin)
    assert released > 32, f"only {released:.1f} MB given back"


def test_skipped_contact_queries_find_the_same_contacts():
    # a fine open hall (0.05 m cells) with one shelf block: the robot crosses open floor, where
    # the loop skips its contact queries, then drives into the block's face at x = 3 m
    blocked = np.zeros((100, 100), bool)
    blocked[40:60, 60:80] = True
    grid = Grid(blocked, cell_size_m=0.05)
    loop = [[0.5, 2.5], [2.5, 2.5], [2.5, 0.5], [1.0, 0.5], [1.0, 2.5], [4.5, 2.5]]
    tr = parameterise(Path(np.array(loop)))
    gated = execute(grid, tr, ExecutionConfig(time_limit_s=25.0))
    full = execute(grid, tr, ExecutionConfig(time_limit_s=25.0, skip_far_contact_queries=False))
    assert gated.status == "collision" and gated.collisions >= 1
    assert 0 < gated.unqueried_steps < gated.physics_steps and full.unqueried_steps == 0
    assert (gated.collisions, gated.contact_steps, gated.first_contact) == (
        full.collisions, full.contact_steps, full.first_contact
    )
    assert gated.simulated_s == full.simulated_s
    for name, values in full.samples.items():
        assert np.array_equal(gated.samples[name], values, equal_nan=True), name
