"""sim.validation: both shipped robots on the six paper maps, predictions at each robot's own
limits, external paths checked exactly before anything runs, and the gate."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from controller.profile import load_profile
from planner.errors import StartBlocked
from planner.problem import Path
from planner.registry import make_planner
from sim.validation import ExternalPathRejected, external_plan, validate
from worlds.catalog import load_world

BURGER = load_profile("turtlebot3_burger")
# The Burger with its XL430-W250 servos' datasheet no-load speed at 12 V: 61 rev/min = 6.39 rad/s,
# i.e. 0.211 m/s at the rim, below its own v_m of 0.22 m/s (and 2.84 rad/s in place needs 6.88).
BURGER_XL430 = dataclasses.replace(BURGER, name="burger_xl430_12v", max_wheel_speed_radps=61 * 2 * np.pi / 60)
SHORT = [(0.5, 0.5), (3.5, 0.5), (3.5, 1.5)]  # map1, valid at both robots' clearances


@pytest.mark.parametrize(
    ("world", "robot"),
    [(f"map{i}", "apso_diff_drive") for i in range(1, 7)]
    # The Burger's 0.22 m/s makes each map a 2-minute simulation: two maps here (map4 has the
    # most turns); `apso run --world mapN --robot turtlebot3_burger --max-error 1` runs the others.
    + [("map1", "turtlebot3_burger"), ("map4", "turtlebot3_burger")],
)
def test_shipped_robots_run_the_paper_maps_as_predicted(world, robot):
    r = validate(world, "apso", robot=robot, seed=0, max_error_pct=1.0)
    profile = load_profile(robot)
    assert r.clearance_m == profile.clearance_m and r.limits == profile.limits
    assert r.collisions == 0 and r.status == "ok"
    assert abs(r.simulated_s - r.trajectory_s) <= max(0.01 * r.trajectory_s, 0.1), r.table()
    assert r.final_position_error_m <= 0.02
    assert r.passed  # 1 % against the executed time
    assert r.trajectory_s == pytest.approx(r.executed_s, abs=1e-6)  # ruckig = the closed form
    assert r.eq33_s == pytest.approx(r.run.report["predicted_eq33_s"])


def test_burger_predictions_use_its_own_limits():
    w = load_world("map1")
    ten_metres = np.array([[0.5, 18.5], [10.5, 18.5]])  # the top row of map1 is free
    plan = external_plan(w.grid, ten_metres, BURGER.clearance_m, BURGER.limits)
    m = plan.metrics
    assert m.length_m == 10.0 and m.planning_time_s == 0.0
    assert m.motion_time_s == pytest.approx(10.0 / 0.22 + 2 * 0.2) and m.motion_time_s >= 45.0
    assert m.executed_time_s >= m.motion_time_s
    default = external_plan(w.grid, ten_metres, 0.25, load_profile().limits).metrics
    assert default.motion_time_s == pytest.approx(10.4)  # 1 m/s


def test_gate_fails_a_robot_whose_wheels_cannot_reach_its_limits_and_passes_the_real_one():
    assert BURGER_XL430.wheel_speed_shortfall and BURGER.wheel_speed_shortfall is None
    slow = validate("map1", SHORT, robot=BURGER_XL430, max_error_pct=1.0)
    ok = validate("map1", SHORT, robot=BURGER, max_error_pct=1.0)
    assert slow.predicted_s == ok.predicted_s  # same path, same limits: same prediction
    assert slow.passed is False and slow.error_pct > 1.0 and slow.lag_s > 0  # slower, not faster
    assert all(n.lag_s > 0.1 for n in slow.nodes[1:])  # late at every node after the start
    assert slow.collisions == 0
    assert ok.passed is True and ok.error_pct < 1.0
    gate = slow.gate_dict()
    assert gate["verdict"] == "fail" and gate["against"] == "executed"
    assert [n["node"] for n in gate["nodes"]] == [1, 2, 3]
    assert "FAIL" in slow.table() and "node" in slow.table()


def test_the_default_solver_iterations_keep_a_saturated_robot_within_0_15_percent_of_converged():
    """Fewer solver iterations let a wheel slip a little more (sim.execute's 20, chosen for
    speed); a robot with speed in reserve makes it up, a saturated one cannot. Measured on this
    8 m drive: 100-400 iterations lag the same, 50 by 12.5 ms more, 30 by 25 ms, 20 by 37.5 ms
    (0.097 %), 10 by 112.5 ms (0.29 %: more than this test allows)."""
    from sim.execute import ExecutionConfig

    path = [(0.5, 0.5), (8.5, 0.5)]  # map1's bottom row: 8 m at the saturated wheel speed
    default = validate("map1", path, robot=BURGER_XL430)
    converged = validate("map1", path, robot=BURGER_XL430, config=ExecutionConfig(solver_iterations=400))
    assert converged.lag_s > 1.0  # the motors saturate: the robot is late
    assert default.simulated_s >= converged.simulated_s  # slip makes it later, never earlier
    assert default.simulated_s - converged.simulated_s <= 0.0015 * converged.simulated_s


def test_gate_says_which_prediction_it_compared():
    ex = validate("map1", SHORT, max_error_pct=1.0)
    eq = validate("map1", SHORT, max_error_pct=1.0, against="eq33")
    assert ex.simulated_s == eq.simulated_s  # the same run
    assert ex.predicted_s == ex.trajectory_s and eq.predicted_s == eq.eq33_s
    assert ex.passed and not eq.passed  # Eq. 33 ignores the acceleration overhead
    assert eq.nodes[-1].predicted_s == pytest.approx(eq.eq33_s - 0.2)  # the goal's pause starts
    assert validate("map1", SHORT).passed is None  # no threshold, no verdict


def test_every_form_of_a_given_path_drives_the_same(tmp_path):
    w = load_world("map1")
    f = tmp_path / "short.csv"
    f.write_text("x,y\n" + "".join(f"{x},{y}\n" for x, y in SHORT))
    runs = [
        validate(w, SHORT),
        validate("map1", np.array(SHORT)),
        validate("map1", Path(np.array(SHORT))),
        validate("map1", f),
        validate("map1", str(f)),
    ]
    for r in runs:
        assert r.plan.algorithm == "external" and r.plan.metrics.planning_time_s == 0.0
        assert np.array_equal(r.plan.path.waypoints, np.array(SHORT))
        assert r.simulated_s == runs[0].simulated_s


def test_a_planner_object_and_endpoints_in_the_map_frame():
    r = validate("map1", make_planner("astar"), start=(0.5, 0.5), goal=(3.5, 1.5))
    assert r.plan.algorithm == "astar"
    assert tuple(r.plan.path.waypoints[0]) == (0.5, 0.5) and tuple(r.plan.path.waypoints[-1]) == (3.5, 1.5)
    with pytest.raises(TypeError, match="path_or_planner"):
        validate("map1", 42)


def test_an_invalid_external_path_is_refused_before_anything_runs():
    w = load_world("map3")  # cells (2, 5) and (3, 5) are a rack; rows 2-4 of columns 1-4 are free
    bad = [(0.5, 0.5), (0.5, 1.5), (2.5, 1.5), (3.5, 5.5)]
    with pytest.raises(ExternalPathRejected) as info:
        validate(w, bad)
    assert info.value.segment == 2  # the third segment clips the rack
    assert str(info.value).startswith(
        "external path: segment 3 of 3 (node 3 -> 4, (2.5, 1.5) m -> (3.5, 5.5) m) enters an obstacle"
    )
    with pytest.raises(StartBlocked):
        validate(w, [(1.5, 0.5), (0.5, 1.5)])  # cell (2, 1) is a rack
    with pytest.raises(ExternalPathRejected, match="zero length"):
        validate(w, [(0.5, 0.5), (0.5, 0.5), (0.75, 1.25)])
    with pytest.raises(ValueError, match="start/goal"):
        validate(w, SHORT, start=(0.5, 0.5))
