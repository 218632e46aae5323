"""N robots in one PyBullet world: the ADG keeps a late robot's neighbours off it; the same plan
executed by the clock collides. Stalls never cause a contact, and the re-prediction after a
stall lands on the simulated makespan."""

from __future__ import annotations

import numpy as np
import pytest

from controller.fleet.actions import Geometry
from controller.fleet.adg import build_adg
from controller.fleet.predict import predict
from planner.mapf import MapfPlan, MapfProblem, validate_plan
from planner.motion import RobotLimits
from sim.fleet.execute import FleetConfig, execute_fleet
from sim.fleet.faults import Stall, draw_delays
from worlds.grid import Grid

LIM = RobotLimits()
GEO = Geometry(1.0, 0.25)
GRID = Grid(np.zeros((8, 8), dtype=bool))


def plan(*paths):
    t = max(len(p) for p in paths)
    return np.array([list(p) + [p[-1]] * (t - len(p)) for p in paths])


FOLLOW = plan([(2, 1), (3, 1), (4, 1), (5, 1), (6, 1)], [(1, 1), (2, 1), (3, 1), (4, 1), (5, 1)])
CROSS = plan([(1, 2), (2, 2), (3, 2), (4, 2)], [(2, 1), (2, 1), (2, 2), (2, 3), (2, 4)])
# a crossroads: two robots along row 4 (one following), two down columns 4 and 5 after them
PLUS = plan(
    [(2, 4), (3, 4), (4, 4), (5, 4), (6, 4), (7, 4)],
    [(1, 4), (2, 4), (3, 4), (4, 4), (5, 4), (6, 4)],
    [(4, 1), (4, 1), (4, 2), (4, 3), (4, 4), (4, 5), (4, 6), (4, 7)],
    [(5, 7), (5, 7), (5, 7), (5, 6), (5, 5), (5, 4), (5, 3), (5, 2), (5, 1)],
)


def valid(paths):
    problem = MapfProblem(GRID, paths[:, 0], paths[:, -1])
    validate_plan(problem, MapfPlan(paths))
    return paths


def clock(adg, pred):
    """Enter a cell at the instant the predicted schedule releases it: executing the plan by
    the clock (a timetable), not by the others' measured progress."""
    out = []
    for r, ra in enumerate(adg.robots):
        times = np.zeros(ra.moves + 1)
        for m in range(1, ra.moves + 1):
            times[m] = max([pred.leave_s[q][i] for q, i in adg.deps[r][m]], default=0.0)
        out.append(times)
    return out


@pytest.mark.parametrize(
    "name, paths, stall",
    [
        ("follow", FOLLOW, Stall(0, 1.5, 4.0)),
        ("crossing", CROSS, Stall(0, 1.4, 4.0)),
    ],
)
def test_clock_collides_adg_does_not(name, paths, stall):
    adg = build_adg(valid(paths))
    pred = predict(adg, LIM, GEO)
    by_clock = execute_fleet(
        GRID,
        adg,
        [LIM] * 2,
        GEO,
        FleetConfig(time_limit_s=30.0),
        (stall,),
        pred.makespan_s,
        clock_driven=clock(adg, pred),
    )
    assert by_clock.contacts_robot_robot >= 1, name
    ex = execute_fleet(GRID, adg, [LIM] * 2, GEO, FleetConfig(), (stall,), pred.makespan_s)
    assert ex.status == "ok" and ex.finished, name
    assert ex.contacts_robot_robot == 0 and ex.contacts_robot_world == 0 and ex.violations == 0
    assert ex.waits_s[1] > stall.duration_s / 2  # robot 1 waited for the stalled robot
    # re-predicted at the stall's onset, from the fleet's state: within 3 % of what happened
    (rp,) = ex.repredictions
    assert abs(rp["predicted_makespan_s"] / ex.simulated_makespan_s - 1) < 0.03
    assert abs(pred.makespan_s / ex.simulated_makespan_s - 1) > 0.1  # the first prediction did not know


def test_prediction_matches_physics_without_delays():
    adg = build_adg(valid(PLUS))
    pred = predict(adg, LIM, GEO, tick_s=FleetConfig().control_dt_s)
    ex = execute_fleet(GRID, adg, [LIM] * 4, GEO, FleetConfig(), (), pred.makespan_s)
    assert ex.status == "ok" and ex.violations == 0
    assert pred.holds.sum() >= 1  # somebody holds: the test is not a set of lone robots
    err = np.abs(pred.arrival_s - ex.arrival_s)
    assert err.max() < 0.05, err
    assert abs(pred.makespan_s / ex.simulated_makespan_s - 1) < 0.01


@pytest.mark.parametrize("seed", [0])
def test_delays_never_cause_a_contact(seed):
    adg = build_adg(valid(PLUS))
    pred = predict(adg, LIM, GEO)
    stalls = draw_delays(3, (1.0, 4.0), pred.arrival_s, np.random.default_rng(seed))
    ex = execute_fleet(GRID, adg, [LIM] * 4, GEO, FleetConfig(), stalls, pred.makespan_s)
    assert ex.status == "ok" and ex.finished
    assert ex.contacts_robot_robot == 0 and ex.contacts_robot_world == 0 and ex.violations == 0
    assert len(ex.repredictions) == 3
    last = ex.repredictions[-1]["predicted_makespan_s"]
    assert abs(last / ex.simulated_makespan_s - 1) < 0.03


def test_a_stall_of_a_robot_that_holds_is_re_predicted():
    # robot 1 holds behind the stalled robot 0, then stalls itself while it holds, past the
    # instant robot 0 releases its cell: it goes at its own stall's end, not at the release
    first, second = Stall(0, 1.5, 4.0), Stall(1, 4.0, 6.0)
    adg = build_adg(valid(FOLLOW))
    pred = predict(adg, LIM, GEO, tick_s=FleetConfig().control_dt_s)
    ex = execute_fleet(GRID, adg, [LIM] * 2, GEO, FleetConfig(), (first, second), pred.makespan_s)
    assert ex.status == "ok" and ex.contacts_robot_robot == 0 and ex.violations == 0
    assert len(ex.repredictions) == 2
    last = ex.repredictions[-1]
    # robot 1 was holding when its stall began (the case the re-prediction once ignored)
    assert ex.holds[1] >= 1
    assert abs(last["predicted_arrival_s"][1] - ex.arrival_s[1]) < 0.1
    assert abs(last["predicted_makespan_s"] / ex.simulated_makespan_s - 1) < 0.01
    assert ex.simulated_makespan_s > ex.repredictions[0]["predicted_makespan_s"] + 1.5


def test_a_half_turn_turns_once_and_keeps_to_the_cells():
    # out along row 2, back the same way (a pi turn in place), then up: alone, so its time is known
    paths = valid(plan([(2, 2), (3, 2), (4, 2), (3, 2), (2, 2), (2, 3), (2, 4)]))
    adg = build_adg(paths)
    pred = predict(adg, LIM, GEO, tick_s=FleetConfig().control_dt_s)
    ex = execute_fleet(GRID, adg, [LIM], GEO, FleetConfig(), (), pred.makespan_s)
    assert ex.status == "ok" and ex.violations == 0
    assert abs(ex.arrival_s[0] - pred.arrival_s[0]) < 0.05
    xy = ex.sample_pose[:, 0, :2]
    on_row = xy[:, 0] > 1.55  # east of column 2: on row 2, out and back
    assert xy[:, 0].max() > 3.4  # it did reach (4, 2)
    assert np.abs(xy[on_row, 1] - 1.5).max() < 0.03  # no swing off the row while turning round


def test_a_side_step_lets_the_other_pass_and_counts_no_violation():
    # robot 0 steps aside into (3, 3) and back while robot 1 passes through (3, 2)
    paths = valid(plan(
        [(3, 2), (3, 3), (3, 3), (3, 2)],
        [(1, 2), (2, 2), (3, 2), (4, 2), (5, 2)],
    ))
    adg = build_adg(paths)
    pred = predict(adg, LIM, GEO, tick_s=FleetConfig().control_dt_s)
    ex = execute_fleet(GRID, adg, [LIM] * 2, GEO, FleetConfig(), (), pred.makespan_s)
    assert ex.status == "ok" and ex.contacts_robot_robot == 0
    assert ex.violations == 0
    assert abs(ex.simulated_makespan_s / pred.makespan_s - 1) < 0.01


def test_given_stalls_are_used_and_a_prefix_run_repeats_the_first_re_prediction():
    from controller.profile import load_profile
    from sim.fleet.run import Faults, run_fleet

    stalls = (Stall(0, 1.5, 4.0), Stall(1, 4.0, 6.0))
    full = run_fleet(GRID, FOLLOW, load_profile(None), faults=Faults(2, stalls=stalls)).report
    assert full["faults"]["stalls"] == [s.to_dict() for s in stalls]
    rps = full["prediction_error"]["repredictions"]
    assert [rp["stalls_after"] for rp in rps] == [1, 0]
    first = run_fleet(GRID, FOLLOW, load_profile(None), faults=Faults(1, stalls=stalls[:1])).report
    # the same physics until the second stall begins: the same re-prediction at the first
    (only,) = first["prediction_error"]["repredictions"]
    assert only["predicted_makespan_s"] == rps[0]["predicted_makespan_s"]
    # which knew only the first stall: right for the run that had only that one
    assert abs(first["prediction_error"]["after_last_stall"]["makespan_pct"]) < 1.0
    assert full["execution"]["simulated_makespan_s"] > first["execution"]["simulated_makespan_s"] + 1.0
