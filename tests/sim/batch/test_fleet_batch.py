"""Fleet batches through the experiment runner: a tiny batch (N = 2-3 on a 7 x 5 map written
here), run in this process, then resumed on the local pool; its rows, keys and report; failing
runs as rows; bad input refused before the results file exists; the results-file lock."""

from __future__ import annotations

import json

import pytest

from sim.batch.fleet import Delays, FleetBatchSpec, plan_fleet_tasks, run_fleet_batch
from sim.batch.fleet_task import (
    FLEET_ROW_FIELDS,
    FLEET_ROW_KEY,
    FleetSettings,
    fleet_row_key,
    run_fleet_task,
    validate_fleet_row,
)
from sim.batch.results_file import ResultsLock, ResultsLocked, read_rows

# 7 x 5, two pairs of pillars; the robots cross in the middle rows and columns.
TINY_MAP = "type octile\nheight 5\nwidth 7\nmap\n.......\n.@...@.\n.......\n.@...@.\n.......\n"
ROWS = {  # (start x, y, goal x, y) per robot, MovingAI coordinates (x right, y down)
    "random": [(0, 0, 6, 0), (6, 4, 0, 4), (3, 0, 3, 4)],
    "even": [(0, 2, 6, 2), (6, 0, 0, 0), (3, 4, 3, 0)],
}


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    d = tmp_path_factory.mktemp("tiny")
    (d / "tiny.map").write_text(TINY_MAP)
    for kind, rows in ROWS.items():
        lines = ["version 1"] + [
            f"0\ttiny.map\t7\t5\t{a}\t{b}\t{c}\t{e}\t{abs(a - c) + abs(b - e)}" for a, b, c, e in rows
        ]
        (d / f"tiny-{kind}-1.scen").write_text("\n".join(lines) + "\n")
    return d


def spec(tiny, **kw) -> FleetBatchSpec:
    base = dict(maps=(str(tiny / "tiny.map"),), scens=("random",), agents=(2,), delay_s=(1.0, 2.0))
    return FleetBatchSpec(**{**base, **kw})


@pytest.fixture(scope="module")
def batch(tiny):
    """One row in this process, then a superset of three rows resumed on two pool workers."""
    out = tiny / "fleet.jsonl"
    first = run_fleet_batch(spec(tiny), out, workers=1)
    before = out.read_bytes()
    bigger = spec(tiny, agents=(2, 3), delays=(Delays(count=0), Delays(percent=50)))
    again = run_fleet_batch(bigger, out, workers=2)
    return out, first, before, again, bigger


def test_a_tiny_batch_runs_and_resumes_only_the_missing_rows(batch):
    out, first, before, again, bigger = batch
    assert (first.ran, first.already_done, first.statuses) == (1, 0, {"ok": 1})
    assert again.tasks == 4 and again.already_done == 1 and again.ran == 3 and again.errors == 0
    assert again.start_method in ("fork", "spawn")  # the local pool ran them
    assert out.read_bytes().startswith(before)  # the first row untouched, the others appended
    rows = read_rows(out, validate_fleet_row)
    assert sorted(map(fleet_row_key, rows), key=str) == sorted(
        (t.key for t in plan_fleet_tasks(bigger)), key=str
    )
    done = run_fleet_batch(bigger, out, workers=2)  # nothing left to run
    assert (done.ran, done.already_done) == (0, 4)
    assert len(read_rows(out, validate_fleet_row)) == 4


def test_rows_hold_the_plan_prediction_physics_and_are_keyed_as_documented(batch):
    out = batch[0]
    rows = read_rows(out, validate_fleet_row)
    assert all(list(r) == list(FLEET_ROW_FIELDS) for r in rows)
    assert FLEET_ROW_KEY == ("map", "scen", "agents", "model", "solver", "seed", "delays", "delay_s")
    for r in rows:
        assert r["status"] == "ok" and r["contacts_robot_robot"] == 0 and r["contacts_robot_world"] == 0
        assert not r["deadlock"] and r["unfinished"] == 0 and r["plan"]["solved"]
        assert r["scen"] == "tiny-random-1.scen" and r["scen_type"] == "random"
        assert r["wall_time_s"] > 0 and r["real_time_factor"] > 0
        if r["delays"] == 0:
            assert r["delay_s"] is None and r["stalls"] == []
            assert abs(r["makespan_error_pct"]) < 1.0  # the prediction, without delays
        else:  # 50 % of N, rounded up
            assert r["delays"] == -(-r["agents"] // 2) and r["delay_s"] == [1.0, 2.0]
            assert len(r["stalls"]) == r["delays"] and all(1.0 <= s["duration_s"] <= 2.0 for s in r["stalls"])
            assert r["repredictions"]["count"] == r["delays"]
            assert r["simulated_makespan_s"] > r["predicted_makespan_s"]  # the stall cost time


def test_the_report_counts_every_row_and_draws_the_figure(batch, tmp_path):
    from sim.reports.fleet import build_fleet_report

    rep = build_fleet_report(batch[0], tmp_path / "rep")
    assert rep.rows == 4 and rep.statuses == {"ok": 4}
    assert [(g["agents"], g["delayed"], g["runs"], g["ok"]) for g in rep.groups] == [
        (2, False, 1, 1),
        (3, False, 1, 1),
        (2, True, 1, 1),
        (3, True, 1, 1),
    ]
    md = (tmp_path / "rep" / "fleet_batch.md").read_text()
    assert "| tiny | random | 0 | 2 | 1 | 1 | 0 / 0 | 0 | 0 | - |" in md
    assert (tmp_path / "rep" / "fleet_batch.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (tmp_path / "rep" / "fleet_batch.csv").read_text().count("\n") == 5


def test_a_failing_run_is_a_row_with_its_status(tiny, tmp_path):
    [task] = plan_fleet_tasks(spec(tiny, settings=FleetSettings(time_limit_s=0.5)))
    row = run_fleet_task(task)
    assert row["status"] == "timeout" and row["unfinished"] == 2 and row["simulated_makespan_s"] is None
    validate_fleet_row(json.loads(json.dumps(row)))
    [task] = plan_fleet_tasks(spec(tiny, settings=FleetSettings(wall_limit_s=1e-4)))
    row = run_fleet_task(task)
    assert row["status"] == "wall_timeout" and "wall limit" in row["error"]
    out = tmp_path / "t.jsonl"  # counted as done: a rerun does not repeat it
    s = run_fleet_batch(spec(tiny, settings=FleetSettings(time_limit_s=0.5)), out, workers=1)
    assert s.statuses == {"timeout": 1} and s.failed == 1
    assert run_fleet_batch(spec(tiny, settings=FleetSettings(time_limit_s=0.5)), out, workers=1).ran == 0


def test_a_locked_results_file_is_refused(tiny, tmp_path):
    out = tmp_path / "locked.jsonl"
    with ResultsLock(out), pytest.raises(ResultsLocked, match="another apso fleet batch"):
        run_fleet_batch(spec(tiny), out, workers=1)


@pytest.mark.parametrize(
    "args, says",
    [
        (["--agents", "4"], "fewer than the 4 agents"),
        (["--agents", "0"], "--agents values must be >= 1, got 0"),
        (["--delays", "3", "--agents", "2"], "--delays 3: 3 stalled robots exceed N = 2"),
        (["--delays", "150%"], "--delays '150%'"),
        (["--delay-s", "9:3"], "--delay-s needs 0 <= A <= B"),
        (["--seeds", "2:2"], "--seeds '2:2' selects no seed"),
        (["--scens", "uneven"], "no scenario file"),
        (["--solver", "lacam,astar"], "unknown solver 'astar'"),
        (["--maps", "nosuch"], "--maps 'nosuch': no map file"),
        (["--agents", "2,2"], "--agents lists a value twice"),
    ],
)
def test_bad_values_are_one_line_and_nothing_is_written(tiny, tmp_path, capsys, args, says):
    from sim.cli import main

    out = tmp_path / "bad.jsonl"
    argv = ["fleet", "batch", "--maps", str(tiny / "tiny.map"), "--agents", "2", "--out", str(out)]
    try:
        code = main([*argv, *args])
    except SystemExit as exc:  # a usage error (argparse)
        code = exc.code
    err = capsys.readouterr().err
    assert code != 0 and says in err and err.count("\n") == 1 and not out.exists()


def test_the_cli_json_keys_and_resume(tiny, tmp_path, capsys):
    from sim.cli import main

    out = tmp_path / "cli.jsonl"
    base = [
        "fleet",
        "batch",
        "--maps",
        str(tiny / "tiny.map"),
        "--agents",
        "2",
        "--out",
        str(out),
        "--json",
        "--no-progress",
        "--workers",
        "1",
    ]
    assert main(base) == 0
    first = json.loads(capsys.readouterr().out)
    assert list(first) == ["fleet_batch"]
    assert list(first["fleet_batch"]) == [
        "out",
        "tasks",
        "already_done",
        "ran",
        "statuses",
        "failed",
        "malformed_lines",
        "wall_time_s",
        "executor",
        "workers",
        "start_method",
        "errors",
        "error_keys",
    ]
    assert main([*base, "--report", str(tmp_path / "rep"), "--no-figures"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert list(again) == ["fleet_batch", "report_dir", "report"]
    assert again["fleet_batch"]["ran"] == 0 and again["report"]["rows"] == 1
    assert (
        main(
            ["fleet", "batch", "report", str(out), "--report", str(tmp_path / "r2"), "--json", "--no-figures"]
        )
        == 0
    )
    rep = json.loads(capsys.readouterr().out)
    assert list(rep) == ["results", "report_dir", "report"] and "figure" not in rep["report"]["outputs"]


def test_a_stall_shorter_than_a_control_tick_is_safe_and_predicted(tiny, tmp_path):
    """--delay-s 0:0 (a hostile but valid input). A stall that falls between two control ticks
    never held the wheels, yet the follower restarted its drive from rest at full speed: one
    robot drove into a pillar (17 robot-world contacts). Now it is ignored, in the execution and
    in the re-prediction."""
    [task] = plan_fleet_tasks(spec(tiny, agents=(1,), delays=(Delays(count=1),), delay_s=(0.0, 0.0)))
    row = run_fleet_task(task)
    assert row["status"] == "ok" and row["contacts_robot_world"] == 0 and len(row["stalls"]) == 1
    assert abs(row["makespan_error_pct"]) < 1e-6 and row["repredictions"]["max_abs_error_pct"] < 1e-6


def test_experiment_and_fleet_batch_refuse_each_others_files(batch, tmp_path):
    import shutil

    from sim.batch.experiment import ExperimentSpec, run_experiment

    out = tmp_path / "fleet.jsonl"
    shutil.copy(batch[0], out)
    before = out.read_bytes()
    with pytest.raises(ValueError, match="holds apso fleet batch rows"):
        run_experiment(ExperimentSpec(("map1",), ("astar",), (0,), 0.25), out, workers=1)
    assert out.read_bytes() == before
