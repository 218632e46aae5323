"""The motion model: limits validated by name; the closed-form rest-to-rest duration equals
ruckig's (the reference) whether the limits are reached or not; executed time of a path."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from ruckig import InputParameter, Result, Ruckig, Trajectory

from planner.motion import RobotLimits, rest_to_rest_duration_s
from planner.problem import Path

FIELDS = ["v_m_mps", "a_max_mps2", "j_max_mps3", "v_i_radps", "alpha_max_radps2", "jerk_ang_radps3", "t_p_s"]


def test_defaults_match_eq33_speeds():
    lim = RobotLimits()
    assert (lim.v_m_mps, lim.t_p_s, lim.v_i_radps) == (1.0, 0.2, math.pi)
    assert 1.0 <= lim.a_max_mps2 <= 2.0
    assert lim.alpha_max_radps2 == pytest.approx(2 * math.pi)


@pytest.mark.parametrize("name", FIELDS)
@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan])
def test_bad_limits_rejected_by_name(name, bad):
    if name == "t_p_s" and bad == 0.0:
        RobotLimits(t_p_s=0.0)  # no pause is a valid robot
        return
    with pytest.raises(ValueError, match=name):
        RobotLimits(**{name: bad})


@pytest.mark.parametrize("name", ["v_m_mps", "v_i_radps", "t_p_s"])
def test_speeds_and_pause_must_be_finite(name):
    with pytest.raises(ValueError, match=name):
        RobotLimits(**{name: math.inf})


def test_non_numbers_rejected_by_name():
    with pytest.raises(ValueError, match="a_max_mps2"):
        RobotLimits(a_max_mps2="fast")


def test_unbounded_has_infinite_accelerations_only():
    lim = RobotLimits.unbounded()
    assert all(math.isinf(getattr(lim, n)) for n in FIELDS[1:3] + FIELDS[4:6])
    assert (lim.v_m_mps, lim.t_p_s, lim.v_i_radps) == (1.0, 0.2, math.pi)


def test_with_accelerations_keeps_ramp_time():
    lim = RobotLimits().with_accelerations(3.0, 3 * math.pi)
    assert lim.a_max_mps2 / lim.j_max_mps3 == pytest.approx(
        RobotLimits().a_max_mps2 / RobotLimits().j_max_mps3
    )
    assert lim.alpha_max_radps2 / lim.jerk_ang_radps3 == pytest.approx(0.25)
    again = RobotLimits.unbounded().with_accelerations(1.0, math.pi)
    assert math.isfinite(again.j_max_mps3) and math.isfinite(again.jerk_ang_radps3)


def _ruckig_duration(d: float, v: float, a: float, j: float) -> float:
    inp = InputParameter(1)
    inp.current_position = [0.0]
    inp.target_position = [d]
    inp.max_velocity = [v]
    inp.max_acceleration = [a]
    inp.max_jerk = [j]
    traj = Trajectory(1)
    assert Ruckig(1).calculate(inp, traj) == Result.Working
    return traj.duration


def _check_against_ruckig(d: float, v: float, a: float, j: float) -> None:
    assert rest_to_rest_duration_s(d, v, a, j) == pytest.approx(_ruckig_duration(d, v, a, j), abs=1e-9)


# Distances from 1 mm (no limit reached) to 50 m (both reached); limits around the robot's.
_DIST = st.floats(1e-3, 50.0)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(d=_DIST, v=st.floats(0.1, 3.0), a=st.floats(0.1, 8.0), ramp=st.floats(0.02, 1.0))
def test_drive_closed_form_equals_ruckig(d, v, a, ramp):
    """Random drives (ramp = a / j, the time to reach a_max), limits reached or not; hypothesis
    seeks the ends of the ranges, the sweep below covers their insides."""
    _check_against_ruckig(d, v, a, a / ramp)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(theta=st.floats(1e-3, math.pi), w=st.floats(0.3, 6.0), alpha=st.floats(0.3, 20.0),
       ramp=st.floats(0.02, 1.0))
def test_turn_closed_form_equals_ruckig(theta, w, alpha, ramp):
    """Random in-place turns up to pi (at the defaults, turns under ~2.4 rad never reach v_i)."""
    _check_against_ruckig(theta, w, alpha, alpha / ramp)


@pytest.mark.parametrize(
    ("kind", "n", "lows", "highs"),
    [
        ("drive", 6000, (1e-3, 0.1, 0.1, 0.02), (50.0, 3.0, 8.0, 1.0)),
        ("turn", 4000, (1e-3, 0.3, 0.3, 0.02), (math.pi, 6.0, 20.0, 1.0)),
    ],
)
def test_a_uniform_sweep_of_moves_equals_ruckig(kind, n, lows, highs):
    """The same ranges as the two tests above, n uniform draws each (seeded), without
    hypothesis's per-example overhead: (distance or angle, speed, acceleration, ramp = a / j)."""
    rng = np.random.default_rng(7 if kind == "drive" else 8)
    draws = rng.uniform(lows, highs, size=(n, 4))
    for d, v, a, ramp in draws:
        _check_against_ruckig(float(d), float(v), float(a), float(a / ramp))


def test_closed_form_cases_are_all_exercised():
    """One move per case of the docstring, each checked against ruckig."""
    cases = [(5.0, 1.0, 1.5, 6.0), (5.0, 1.0, 6.0, 6.0), (0.2, 1.0, 1.5, 60.0), (0.01, 1.0, 1.5, 6.0)]
    for d, v, a, j in cases:
        _check_against_ruckig(d, v, a, j)
    assert rest_to_rest_duration_s(5.0, 1.0, math.inf, math.inf) == 5.0
    assert rest_to_rest_duration_s(0.0, 1.0, 1.5, 6.0) == 0.0
    assert rest_to_rest_duration_s(-2.0, 1.0, 1.5, 6.0) == rest_to_rest_duration_s(2.0, 1.0, 1.5, 6.0)


def test_executed_time_of_a_path():
    """n pauses + one rest-to-rest drive per segment + one turn per interior node."""
    lim = RobotLimits()
    path = Path(np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 0.1], [5.0, 2.0]]))
    expected = path.nodes * lim.t_p_s
    expected += sum(lim.drive_time_s(L) for L in path.segment_lengths_m)
    expected += sum(lim.turn_time_s(t) for t in path.turns_rad)
    got = lim.executed_time_s(path.segment_lengths_m, path.turns_rad)
    assert got == pytest.approx(expected, abs=1e-12)
    # short segment (0.1 m) never reaches v_m: costs more than L / v_m + v/a + a/j would say
    assert lim.drive_time_s(0.1) > 0.1 / lim.v_m_mps
    ramps = lim.v_m_mps / lim.a_max_mps2 + lim.a_max_mps2 / lim.j_max_mps3
    assert lim.drive_time_s(0.1) < 0.1 / lim.v_m_mps + ramps
    # with infinite accelerations the executed time is Eq. 33's motion time
    unb = RobotLimits.unbounded()
    eq33 = unb.motion_time_s(path.length_m, path.nodes, path.turn_rad)
    assert unb.executed_time_s(path.segment_lengths_m, path.turns_rad) == pytest.approx(eq33, rel=1e-12)
    assert unb.path_time_s(path.segment_lengths_m, path.turns_rad, "eq33") == pytest.approx(eq33)
    with pytest.raises(ValueError, match="'fast'"):
        lim.path_time_s(path.segment_lengths_m, path.turns_rad, "fast")
