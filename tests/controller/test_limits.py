import math

import pytest

from controller.limits import RobotLimits
from planner.metrics import MotionModel

FIELDS = ["v_m_mps", "a_max_mps2", "j_max_mps3", "v_i_radps", "alpha_max_radps2", "jerk_ang_radps3", "t_p_s"]


def test_defaults_match_eq33_speeds():
    lim = RobotLimits()
    assert lim.motion_model() == MotionModel()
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
    assert lim.motion_model() == MotionModel()


def test_with_accelerations_keeps_ramp_time():
    lim = RobotLimits().with_accelerations(3.0, 3 * math.pi)
    assert lim.a_max_mps2 / lim.j_max_mps3 == pytest.approx(
        RobotLimits().a_max_mps2 / RobotLimits().j_max_mps3
    )
    assert lim.alpha_max_radps2 / lim.jerk_ang_radps3 == pytest.approx(0.25)
    again = RobotLimits.unbounded().with_accelerations(1.0, math.pi)
    assert math.isfinite(again.j_max_mps3) and math.isfinite(again.jerk_ang_radps3)
