"""The experiment runner: one row per key, independent validity, resume after SIGKILL, and no
process left behind by a killed run."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from sim.batch.experiment import ExperimentSpec, plan_tasks, read_rows, run_experiment, run_task
from sim.batch.local_pool import _fork_unsafe
from tests.sim.batch.procs import children_of, cmdline, kill_after_rows
from tests.sim.deadline import deadline

ROOT = Path(__file__).resolve().parents[3]
WORLD = "map1"


def _keys(rows):
    return [(r["world"], r["scenario_row"], r["algorithm"], r["seed"]) for r in rows]


def _task(world, algorithm, seed, clearance=0.25):
    return plan_tasks(ExperimentSpec((world,), (algorithm,), (seed,), clearance))[0]


def test_one_row_per_key_with_metrics_and_validity(tmp_path):
    out = tmp_path / "r.jsonl"
    spec = ExperimentSpec((WORLD,), ("optimal", "rrt"), (0, 1, 2), 0.25)
    s = run_experiment(spec, out, workers=2)
    rows = read_rows(out)
    assert sorted(_keys(rows)) == sorted(t.key for t in spec.tasks())
    assert s.ran == 6 and s.already_done == 0 and s.invalid == 0
    for r in rows:
        assert r["status"] == "ok" and r["valid"] is True
        assert r["scenario_row"] is None and r["reference_length_m"] is None and r["execution"] is None
        assert (r["objective"], r["robot"], r["frame"], r["origin_m"]) == ("eq33", "default", "grid", [0, 0])
        assert set(r["metrics"]) == {
            "length_m", "nodes", "turn_rad", "planning_time_s", "motion_time_s", "objective_s",
            "executed_time_s",
        }
        assert r["metrics"]["nodes"] == len(r["path"])
    # A second call finds everything done and appends nothing.
    s2 = run_experiment(spec, out, workers=2)
    assert s2.ran == 0 and s2.already_done == 6
    assert len(read_rows(out)) == 6


@pytest.mark.parametrize("workers", [2, 3])
def test_a_batch_of_as_many_runs_as_workers_ends(tmp_path, workers):
    """Issue 21 row 1: 2 runs on 2 workers wrote their rows, then waited forever."""
    out = tmp_path / "b.jsonl"
    spec = ExperimentSpec((WORLD,), ("astar",), tuple(range(workers)), 0.25)
    with deadline(60, f"{workers} runs on {workers} workers"):
        s = run_experiment(spec, out, workers=workers, start_method="fork")
    assert s.ran == workers and len(read_rows(out)) == workers
    assert children_of(os.getpid()) == []


def test_rows_reproduce_with_the_seed():
    a = run_task(_task(WORLD, "rrt", 3))
    b = run_task(_task(WORLD, "rrt", 3))
    assert a["path"] == b["path"]


def test_pool_rows_equal_in_process_rows(tmp_path):
    """Forked and spawned workers give the rows one in-process worker gives (timings aside)."""
    spec = ExperimentSpec((WORLD, "map5"), ("apso", "birrt", "thetastar"), (0, 1), 0.25)
    paths = {}
    for name, workers, start in (("one", 1, "auto"), ("fork", 2, "fork"), ("spawn", 2, "spawn")):
        s = run_experiment(spec, tmp_path / f"{name}.jsonl", workers=workers, start_method=start)
        fallback = start == "fork" and _fork_unsafe()  # another test imported rerun, say
        assert s.start_method == ("in-process" if workers == 1 else "spawn" if fallback else start)
        paths[name] = {k: r["path"] for k, r in zip(_keys(read_rows(s.out)), read_rows(s.out), strict=True)}
    assert len(paths["one"]) == 12
    assert paths["fork"] == paths["one"] == paths["spawn"]


def test_invalid_path_is_caught_independently():
    from planner.problem import Problem
    from sim.batch.experiment import _world, check_path

    w = _world(WORLD)
    p = Problem.from_cells(w.grid, w.start_cell, w.goal_cell, 0.25)
    assert not check_path(p, [p.start, p.goal]) or p.collision.segment_valid(p.start, p.goal)
    assert not check_path(p, [p.start, (p.goal[0] - 1, p.goal[1])])  # does not end at the goal


def test_torn_last_line_is_cut_and_the_run_completed(tmp_path):
    out = tmp_path / "r.jsonl"
    spec = ExperimentSpec((WORLD,), ("optimal",), (0, 1, 2), 0.25)
    row = run_task(_task(WORLD, "optimal", 0))
    text = json.dumps(row)
    out.write_text(text + "\n" + text[: len(text) // 2])  # a write cut short by a kill
    s = run_experiment(spec, out, workers=1)
    assert s.already_done == 1 and s.ran == 2
    rows = read_rows(out)
    assert sorted(_keys(rows)) == sorted(t.key for t in spec.tasks())
    assert out.read_bytes().endswith(b"\n")
    assert all(json.loads(line) for line in out.read_text().splitlines())


def test_other_clearance_in_the_file_is_refused(tmp_path):
    out = tmp_path / "r.jsonl"
    run_experiment(ExperimentSpec((WORLD,), ("optimal",), (0,), 0.25), out, workers=1)
    with pytest.raises(ValueError, match=r"clearance_m 0.25 m, not 0.0 m"):
        run_experiment(ExperimentSpec((WORLD,), ("optimal",), (1,), 0.0), out, workers=1)
    assert len(read_rows(out)) == 1


def test_unknown_names_fail_before_running(tmp_path):
    with pytest.raises(ValueError, match="nosuch"):
        run_experiment(ExperimentSpec((WORLD,), ("nosuch",), (0,), 0.25), tmp_path / "r.jsonl")
    assert not (tmp_path / "r.jsonl").exists()


SCEN = str(ROOT / "tests" / "data" / "movingai" / "room-32-32-4-random-1.scen")


@pytest.mark.parametrize(
    ("where", "cases"),
    [(["--worlds", WORLD], 1), (["--scen", SCEN, "--rows", "0:3"], 3)],  # a shipped map; a file map's rows
    ids=["shipped-map", "file-map-scenario-rows"],
)
def test_sigkill_mid_run_leaves_no_process_and_rerun_gives_exactly_one_row_per_key(tmp_path, where, cases):
    out = tmp_path / "r.jsonl"
    algorithms = ("apso", "prm", "rrt", "thetastar")
    seeds = 15
    cmd = [
        sys.executable, "-m", "sim.cli", "experiment", *where,
        "--algorithms", ",".join(algorithms), "--seeds", str(seeds), "--out", str(out),
        "--workers", "2", "--no-progress", "--json",
    ]
    proc, members, left = kill_after_rows(cmd, ROOT, out, rows=3, timeout_s=60, poll_s=0.005)
    workers = [p for p in members if p != proc.pid]
    assert len(workers) == 2, [cmdline(p) for p in workers]  # two workers, no resource tracker
    assert left == [], [cmdline(p) for p in left]
    total = cases * len(algorithms) * seeds
    before = len(read_rows(out))
    assert proc.returncode == -signal.SIGKILL
    assert 3 <= before < total, "the kill must land mid-run"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)["experiment"]
    assert summary["already_done"] == before and summary["ran"] == total - before
    keys = _keys(read_rows(out))
    assert len(keys) == len(set(keys)) == total


def test_independent_check_rejects_a_seam_through_a_wall():
    import numpy as np

    from planner.problem import Problem
    from sim.batch.experiment import check_path
    from worlds.grid import Grid

    blocked = np.zeros((5, 4), bool)
    blocked[2, :] = True  # a wall one cell thick across the map
    p = Problem(Grid(blocked), (2.0, 1.0), (2.0, 4.0), 0.0)
    assert not p.collision.path_valid(np.array([p.start, p.goal]))
    assert not check_path(p, [p.start, p.goal])
