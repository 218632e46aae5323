"""`apso experiment --execute`: every row also drives its path in PyBullet; rows keep `apso
run`'s execution object, a failed execution is recorded, a killed run leaves no process behind
and resumes to exactly one row per key, and the report compares the four times."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from sim.batch.experiment import Endpoints, ExperimentSpec, read_rows, recording_name, run_experiment
from sim.batch.results_file import EXECUTION_KEYS, row_key
from sim.cli import main
from sim.reports.execution import (
    EXECUTED_TARGET,
    build_execution_report,
    executed_error,
    write_execution_report,
)
from tests.sim.batch.procs import cmdline, kill_after_rows

ROOT = Path(__file__).resolve().parents[3]
EMPTY = str(ROOT / "tests/data/movingai/empty-32-32.map")  # short runs: a few seconds of sim time
SPEC = dict(worlds=(EMPTY,), algorithms=("apso", "optimal"), seeds=(0, 1), clearance_m=0.25,
            endpoints=Endpoints(start_cell=(2, 2), goal_cell=(12, 7)))


@pytest.fixture(scope="module")
def executed(tmp_path_factory):
    d = tmp_path_factory.mktemp("exec")
    spec = ExperimentSpec(**SPEC, execute=True, rrd_dir=str(d / "rrd"))
    summary = run_experiment(spec, d / "e.jsonl", workers=2)
    return summary, d


def test_rows_carry_the_execution_object_and_one_recording_each(executed):
    summary, d = executed
    assert (summary.ran, summary.executed, summary.execution_failed) == (4, 4, 0)
    rows = read_rows(d / "e.jsonl")
    assert len(rows) == 4
    for r in rows:
        e = r["execution"]
        assert list(e)[: len(EXECUTION_KEYS)] == list(EXECUTION_KEYS)  # DESIGN.md's keys first
        assert (e["status"], e["error"], e["collisions"]) == ("ok", None, 0)
        assert e["rrd"] == str(d / "rrd" / recording_name(row_key(r)))
        assert os.path.getsize(e["rrd"]) > 0
        # The planner's closed form is the duration of the ruckig trajectory that was driven.
        assert r["metrics"]["executed_time_s"] == pytest.approx(e["predicted_trajectory_s"], rel=1e-9)
        assert e["predicted_eq33_s"] == pytest.approx(r["metrics"]["motion_time_s"], rel=1e-12)
        assert e["simulated_s"] > e["predicted_eq33_s"]
    assert sorted(os.listdir(d / "rrd")) == sorted(recording_name(row_key(r)) for r in rows)


def test_the_execution_report_matches_the_rows(executed, tmp_path, capsys):
    _, d = executed
    rows = read_rows(d / "e.jsonl")
    rep = build_execution_report(rows)
    s = rep.summary
    sim = [r["execution"]["simulated_s"] for r in rows]
    errors = [abs(t - r["metrics"]["executed_time_s"]) / t for t, r in zip(sim, rows, strict=True)]
    assert s["executed_prediction"]["max_rel_error"] == pytest.approx(max(errors))
    assert s["executed_prediction"]["mean_rel_error"] == pytest.approx(sum(errors) / 4)
    assert s["executed_prediction"]["within_target"] == (max(errors) <= EXECUTED_TARGET)
    assert max(executed_error(r) for r in rep.runs) == pytest.approx(max(errors))
    gaps = [r["execution"]["simulated_s"] - r["execution"]["predicted_trajectory_s"] for r in rows]
    assert s["simulated_ge_trajectory"]["runs_below"] == sum(g < 0 for g in gaps)
    assert s["simulated_ge_trajectory"]["min_sim_minus_trajectory_s"] == pytest.approx(min(gaps))
    (apso,) = [t for t in rep.table if t["algorithm"] == "apso"]
    sims = [r["execution"]["simulated_s"] for r in rows if r["algorithm"] == "apso"]
    assert apso["simulated_s_mean"] == pytest.approx(sum(sims) / 2) and apso["limits"] == "default"

    # (No figures here: the Table 6 path figures do not take map-file worlds yet.)
    assert main(["experiment", "report", str(d / "e.jsonl"), "--report", str(tmp_path), "--no-figures",
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["execution_report"]["runs"] == 4 and doc["execution_report"]["passed"] == s["passed"]
    outputs = doc["report"]["outputs"]
    for key in ("execution_markdown", "execution_csv", "execution_json"):
        assert os.path.getsize(outputs[key]) > 0
    assert "closed-form executed prediction" in (tmp_path / "execution.md").read_text()
    assert json.loads((tmp_path / "execution.json").read_text())["summary"] == json.loads(json.dumps(s))
    files = write_execution_report(rows, tmp_path / "fig", prefix="sweep")
    assert Path(files["execution_figure"]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_planning_rows_and_execute_rows_do_not_mix(executed):
    _, d = executed
    with pytest.raises(ValueError, match="holds --execute rows"):
        run_experiment(ExperimentSpec(**SPEC), d / "e.jsonl", workers=1)


def test_a_failed_execution_is_recorded_not_lost(tmp_path, capsys):
    out = tmp_path / "t.jsonl"
    assert main(["experiment", "--worlds", EMPTY, "--start", "2,2", "--goal", "12,7", "--algorithms", "astar",
                 "--seeds", "1", "--execute", "--time-limit", "2", "--out", str(out), "--workers", "1",
                 "--no-progress", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)["experiment"]
    assert (summary["executed"], summary["execution_failed"]) == (1, 1)
    (row,) = read_rows(out)
    e = row["execution"]
    assert row["status"] == "ok" and row["valid"]  # the plan is fine; its execution timed out
    assert e["status"] == "timeout" and "time limit" in e["error"] and not e["finished"]
    assert e["predicted_trajectory_s"] > 2
    assert math.isclose(e["stop"]["sim_time_s"], 2.0, abs_tol=0.05)  # where the robot stopped
    rep = build_execution_report([row]).summary
    assert (rep["runs"], rep["passed"], rep["execution_failed"]) == (1, 0, 1)
    assert rep["failures"][0]["status"] == "timeout"
    # Resuming does not run it again: the failure is its row.
    again = run_experiment(
        ExperimentSpec((EMPTY,), ("astar",), (0,), 0.25, endpoints=SPEC["endpoints"], execute=True,
                       time_limit_s=2.0),
        out, workers=1,
    )
    assert again.ran == 0


def test_sigkill_of_an_execute_run_leaves_no_process_and_resumes_exactly(tmp_path):
    out = tmp_path / "e.jsonl"
    cmd = [sys.executable, "-m", "sim.cli", "experiment", "--worlds", EMPTY, "--start", "2,2", "--goal",
           "12,7", "--algorithms", "apso,optimal", "--seeds", "3", "--execute", "--out", str(out),
           "--workers", "2", "--no-progress", "--json"]
    _, members, left = kill_after_rows(cmd, ROOT, out, rows=2, timeout_s=120, poll_s=0.01)
    assert len(members) == 3, [cmdline(p) for p in members]  # the runner and two workers
    assert left == [], [cmdline(p) for p in left]
    before = len(read_rows(out))
    assert 2 <= before < 6, "the kill must land mid-run"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)["experiment"]
    assert (summary["already_done"], summary["ran"]) == (before, 6 - before)
    rows = read_rows(out)
    keys = [row_key(r) for r in rows]
    assert len(keys) == len(set(keys)) == 6
    assert all(r["execution"]["status"] == "ok" for r in rows)
