import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controller.limits import RobotLimits
from controller.timing import (
    closed_form_overhead_s,
    limits_reached,
    move_overhead_s,
    parameterise,
    rest_to_rest,
    rest_to_rest_duration_s,
)
from planner.metrics import path_metrics
from planner.problem import Path

# A rectilinear tour: long legs and turns of 90 and 180 degrees.
TOUR = Path(np.array([[0.5, 0.5], [6.5, 0.5], [6.5, 7.5], [2.5, 7.5], [2.5, 2.5], [5.5, 2.5], [2.5, 2.5]]))
DIAGONAL = Path(np.array([[0.5, 0.5], [1.5, 1.5], [1.5, 2.5], [4.0, 2.9], [4.0, 3.0], [9.5, 9.5]]))


@pytest.mark.parametrize("path", [TOUR, DIAGONAL])
def test_unbounded_duration_is_eq33_motion_time(path):
    tr = parameterise(path, RobotLimits.unbounded())
    eq33 = path_metrics(path, 0.0).motion_time_s
    assert tr.duration_s == pytest.approx(eq33, rel=1e-6)
    assert abs(tr.overhead_s()) < 1e-6 * eq33


def test_segment_sequence_follows_design():
    tr = parameterise(TOUR)
    kinds = [s.kind for s in tr.segments]
    n = TOUR.nodes
    expected = ["pause", "drive"] + ["pause", "rotate", "drive"] * (n - 2) + ["pause"]
    assert kinds == expected
    starts = np.array([s.start_s for s in tr.segments])
    ends = np.array([s.end_s for s in tr.segments])
    assert np.allclose(starts[1:], ends[:-1])
    assert all(s.duration_s == pytest.approx(0.2) for s in tr.segments if s.kind == "pause")
    assert len(tr.node_arrival_s) == n


def test_overhead_is_v_over_a_plus_a_over_j_when_limits_reached():
    # angular limits high enough that a 90 degree turn reaches pi rad/s
    lim = RobotLimits(alpha_max_radps2=6 * math.pi, jerk_ang_radps3=48 * math.pi)
    for length in TOUR.segment_lengths_m:
        assert limits_reached(length, lim.v_m_mps, lim.a_max_mps2, lim.j_max_mps3)
    for turn in TOUR.turns_rad:
        assert limits_reached(turn, lim.v_i_radps, lim.alpha_max_radps2, lim.jerk_ang_radps3)
    tr = parameterise(TOUR, lim)
    eq33 = path_metrics(TOUR, 0.0).motion_time_s
    per_drive = lim.v_m_mps / lim.a_max_mps2 + lim.a_max_mps2 / lim.j_max_mps3
    per_turn = lim.v_i_radps / lim.alpha_max_radps2 + lim.alpha_max_radps2 / lim.jerk_ang_radps3
    expected = per_drive * (TOUR.nodes - 1) + per_turn * (TOUR.nodes - 2)
    assert tr.duration_s - eq33 == pytest.approx(expected, abs=1e-6)
    assert closed_form_overhead_s(TOUR, lim) == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize("path", [TOUR, DIAGONAL])
@pytest.mark.parametrize("a", [0.5, 1.0, 2.0, 3.0])
def test_trajectory_minus_eq33_is_closed_form_sum(path, a):
    lim = RobotLimits().with_accelerations(a, a * math.pi)
    tr = parameterise(path, lim)
    eq33 = path_metrics(path, 0.0).motion_time_s
    assert tr.duration_s - eq33 == pytest.approx(closed_form_overhead_s(path, lim), abs=1e-6)


@settings(max_examples=300, deadline=None)
@given(
    d=st.one_of(st.just(0.0), st.floats(1e-6, 30.0)),  # ruckig treats sub-1e-6 moves as done
    v=st.floats(0.05, 5.0),
    a=st.one_of(st.floats(0.05, 10.0), st.just(math.inf)),
    j=st.one_of(st.floats(0.05, 100.0), st.just(math.inf)),
)
def test_closed_form_duration_matches_ruckig(d, v, a, j):
    assert rest_to_rest(d, v, a, j).duration == pytest.approx(rest_to_rest_duration_s(d, v, a, j), abs=1e-7)


def test_overhead_constant_while_limits_reached():
    assert move_overhead_s(5.0, 1.0, 2.0, 10.0) == pytest.approx(0.5 + 0.2)
    assert move_overhead_s(9.0, 1.0, 2.0, 10.0) == pytest.approx(0.7)
    assert move_overhead_s(5.0, 1.0, 2.0, math.inf) == pytest.approx(0.5)
    assert move_overhead_s(5.0, 1.0, math.inf, math.inf) == 0.0


def test_at_time_reference_is_continuous_and_ends_at_goal():
    tr = parameterise(DIAGONAL)
    ts = np.linspace(0.0, tr.duration_s, 4001)
    states = [tr.at_time(t) for t in ts]
    xy = np.array([[s.x_m, s.y_m] for s in states])
    step = np.hypot(*np.diff(xy, axis=0).T)
    assert step.max() <= RobotLimits().v_m_mps * (ts[1] - ts[0]) + 1e-9
    assert np.allclose(xy[0], DIAGONAL.waypoints[0]) and np.allclose(xy[-1], DIAGONAL.waypoints[-1])
    assert max(abs(s.v_mps) for s in states) <= 1.0 + 1e-9
    assert max(abs(s.omega_radps) for s in states) <= math.pi + 1e-9
    # at each node's arrival time the reference stands on that node
    for k, t in enumerate(tr.node_arrival_s):
        s = tr.at_time(t + 1e-9)
        assert np.allclose([s.x_m, s.y_m], DIAGONAL.waypoints[k], atol=1e-6)
    # heading at the end of each turn is the next segment's heading
    for seg in tr.segments:
        if seg.kind == "drive":
            s = tr.at_time(seg.start_s + 0.5 * seg.duration_s)
            assert s.theta_rad == pytest.approx(seg.start_pose[2])
            assert s.segment == tr.segments.index(seg)
