"""Results files written by the batch runners before they shared `sim.batch.driver`
(tests/data/resume/README.md) resume with today's code: every old key counts as done, nothing
is rewritten, and only the keys a larger batch adds run and are appended."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from sim.batch.experiment import ExperimentSpec, read_rows, run_experiment
from sim.batch.fleet import Delays, FleetBatchSpec, run_fleet_batch
from sim.batch.fleet_task import fleet_row_key, validate_fleet_row
from sim.batch.results_file import row_key

DATA = Path(__file__).resolve().parents[2] / "data" / "resume"
EXPERIMENT_KEYS = {
    "out", "tasks", "already_done", "ran", "failed", "invalid", "executed", "execution_failed",
    "malformed_lines", "wall_time_s", "executor", "workers", "start_method", "first_row_s", "errors",
    "error_keys",
}
FLEET_KEYS = {
    "out", "tasks", "already_done", "ran", "statuses", "failed", "malformed_lines", "wall_time_s",
    "executor", "workers", "start_method", "errors", "error_keys",
}


@pytest.fixture
def old(tmp_path) -> Path:
    d = tmp_path / "old"
    shutil.copytree(DATA, d)
    return d


def test_old_experiment_rows_resume(old):
    out = old / "experiment.jsonl"
    before = out.read_bytes()
    same = run_experiment(ExperimentSpec(("map1",), ("astar", "thetastar"), (0, 1), 0.25), out, workers=1)
    assert (same.tasks, same.already_done, same.ran, same.malformed_lines) == (4, 4, 0, 0)
    assert same.first_row_s is None and out.read_bytes() == before
    assert set(same.to_dict()) == EXPERIMENT_KEYS
    more = run_experiment(ExperimentSpec(("map1",), ("astar", "thetastar"), (0, 1, 2), 0.25), out, workers=1)
    assert (more.tasks, more.already_done, more.ran, more.failed, more.invalid) == (6, 4, 2, 0, 0)
    assert more.start_method == "in-process" and more.first_row_s is not None
    after = out.read_bytes()
    assert after.startswith(before)
    keys = [row_key(r) for r in read_rows(out)]
    assert len(keys) == len(set(keys)) == 6
    assert {k for k in keys if k[3] == 2} == {("map1", None, "astar", 2), ("map1", None, "thetastar", 2)}


def test_old_fleet_rows_resume(old):
    base = dict(maps=("tiny",), map_dir=str(old), agents=(2,), delay_s=(1.0, 2.0))
    out = old / "fleet.jsonl"
    before = out.read_bytes()
    same = run_fleet_batch(FleetBatchSpec(**base, delays=(Delays(count=0), Delays(count=1))), out, workers=1)
    assert (same.tasks, same.already_done, same.ran, same.statuses, same.malformed_lines) == (2, 2, 0, {}, 0)
    assert out.read_bytes() == before
    assert set(same.to_dict()) == FLEET_KEYS
    more = run_fleet_batch(
        FleetBatchSpec(**base, delays=(Delays(count=0), Delays(count=1), Delays(count=2))), out, workers=1
    )
    assert (more.tasks, more.already_done, more.ran, more.failed) == (3, 2, 1, 0)
    assert more.statuses == {"ok": 1}
    assert out.read_bytes().startswith(before)
    keys = [fleet_row_key(r) for r in read_rows(out, validate_fleet_row)]
    assert len(keys) == len(set(keys)) == 3


def test_an_old_file_of_the_other_kind_is_still_refused(old):
    with pytest.raises(ValueError, match="holds apso fleet batch rows, not experiment rows"):
        run_experiment(ExperimentSpec(("map1",), ("astar",), (0,), 0.25), old / "fleet.jsonl", workers=1)
    with pytest.raises(ValueError, match="holds apso experiment rows, not fleet rows"):
        spec = FleetBatchSpec(maps=("tiny",), map_dir=str(old), agents=(2,))
        run_fleet_batch(spec, old / "experiment.jsonl", workers=1)
