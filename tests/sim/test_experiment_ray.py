"""The Ray executor runs a real batch on a local 2-CPU Ray."""

from __future__ import annotations

import pytest

from sim.experiment import ExperimentSpec, read_rows, run_experiment

ray = pytest.importorskip("ray")


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def test_small_batch_through_ray(tmp_path, local_ray):
    out = tmp_path / "ray.jsonl"
    spec = ExperimentSpec(("map1",), ("optimal", "birrt"), (0, 1), 0.25)
    s = run_experiment(spec, out, executor="ray")
    assert s.executor == "ray" and s.ran == 4
    rows = read_rows(out)
    assert sorted((r["algorithm"], r["seed"]) for r in rows) == [
        ("birrt", 0), ("birrt", 1), ("optimal", 0), ("optimal", 1)
    ]
    assert all(r["status"] == "ok" and r["valid"] for r in rows)
    # Ray and the local pool give the same rows for the same seeds (paths, not timings).
    local = tmp_path / "local.jsonl"
    run_experiment(spec, local, workers=1)
    by_key = {(r["algorithm"], r["seed"]): r["path"] for r in read_rows(local)}
    assert all(by_key[(r["algorithm"], r["seed"])] == r["path"] for r in rows)
