"""The local pool: every item once, initializer once per process that needs it, errors and dead
workers named, and workers that die with a SIGKILLed parent (fork and spawn)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sim.batch.local_pool import WorkerError, _fork_unsafe, run_pool
from tests.sim.batch import pool_targets as targets
from tests.sim.batch.procs import children_of, cmdline, wait_gone
from tests.sim.deadline import deadline

ROOT = Path(__file__).resolve().parents[3]


@pytest.mark.parametrize("start", ["fork", "spawn"])
def test_every_item_once_and_the_initializer_where_it_belongs(start):
    targets.STATE.clear()
    items = list(range(23))
    unsafe = _fork_unsafe()  # before the run: threads of earlier tests (Ray's) may end meanwhile
    results = list(run_pool(items, targets.square, 2, initializer=targets.remember_init, init_arg=7,
                            chunksize=4, start=start))
    assert sorted(r[0] for r in results) == [x * x for x in items]
    pids = {r[1] for r in results}
    assert len(pids) == 2 and os.getpid() not in pids  # both workers took items
    assert {r[3] for r in results} == {7}
    if start == "fork" and not unsafe:  # the parent warmed up once, the workers inherited it
        assert {r[2] for r in results} == {os.getpid()}
    else:  # each spawned worker ran the initializer itself (also fork's fallback, once rerun is loaded)
        assert all(r[2] == r[1] for r in results)
    assert children_of(os.getpid()) == []


def test_a_failing_item_is_named_and_the_workers_are_reaped():
    with pytest.raises(WorkerError, match=r"failed on item-3: ValueError: three is not allowed"):
        list(run_pool(list(range(8)), targets.fail_on_three, 2, label=lambda x: f"item-{x}", start="fork"))
    assert children_of(os.getpid()) == []


def test_a_worker_that_dies_is_named():
    with pytest.raises(WorkerError, match=r"died \(killed by signal 9\) while running item-2"):
        list(run_pool(list(range(6)), targets.die_on_two, 2, label=lambda x: f"item-{x}", start="fork"))
    assert children_of(os.getpid()) == []


_PARENT = """
import json, sys
from sim.batch.local_pool import run_pool
from tests.sim.batch import pool_targets
if sys.argv[2] == "nap":
    for _ in run_pool(list(range(4)), pool_targets.nap, 2, start=sys.argv[1]):
        pass
else:
    rows = list(run_pool(list(range(5)), pool_targets.noisy_square, 2, start=sys.argv[1]))
    print(json.dumps(sorted(r[0] for r in rows)))
"""


@pytest.mark.parametrize("start", ["fork", "spawn"])
def test_workers_die_with_a_sigkilled_parent(start):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    parent = subprocess.Popen([sys.executable, "-c", _PARENT, start, "nap"], cwd=ROOT, env=env,
                              start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while len(children_of(parent.pid)) < 2 and time.monotonic() < deadline:
            time.sleep(0.02)
        workers = children_of(parent.pid)
        time.sleep(0.3)  # let them reach their task
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait(timeout=10)
        left = wait_gone(parent.pid, timeout_s=10)
    finally:
        try:
            os.killpg(parent.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    assert len(workers) == 2, [cmdline(p) for p in workers]
    assert not any("resource_tracker" in cmdline(p) for p in workers)
    assert left == [], [cmdline(p) for p in left]


@pytest.mark.parametrize("start", ["fork", "spawn"])
def test_worker_output_stays_off_the_parents_stdout(start):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-c", _PARENT, start, "square"], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout) == [0, 1, 4, 9, 16]
    assert done.stderr.count("worker chatter on stdout") == 5


# Every relation between items and workers: none, one, fewer, as many (issue 21 row 1: 2 items on
# 2 workers never ended: the second worker got no task and was never told to stop), one more,
# many more.
_RELATIONS = [(w, n) for w in range(1, 6) for n in sorted({0, 1, max(w - 1, 0), w, w + 1, 4 * w + 3})]


@pytest.mark.parametrize(("workers", "n"), _RELATIONS, ids=[f"{n}-on-{w}" for w, n in _RELATIONS])
def test_a_pool_ends_for_every_relation_of_items_and_workers(workers, n):
    with deadline(20, f"{n} items on {workers} workers"):
        results = list(run_pool(list(range(n)), targets.square, workers, chunksize=4, start="fork"))
    assert sorted(r[0] for r in results) == [x * x for x in range(n)]
    assert len({r[1] for r in results}) == min(workers, n)  # every started worker took an item
    assert children_of(os.getpid()) == []


def test_a_spawned_pool_with_as_many_items_as_workers_ends():
    n = 2
    with deadline(60, f"{n} items on {n} spawned workers"):
        results = list(run_pool(list(range(n)), targets.square, n, start="spawn"))
    assert sorted(r[0] for r in results) == [x * x for x in range(n)]
    assert children_of(os.getpid()) == []


@pytest.mark.parametrize("start", ["fork", "spawn"])
def test_the_pool_reports_where_its_time_went(start):
    """`last_stats`: every item counted once on the worker that ran it, the workers' CPU inside
    `target` (20 ms an item) within their own CPU, and the parent's share measured."""
    from sim.batch.local_pool import last_stats, start_method

    n = 12
    with deadline(60, f"{n} items on 2 {start}ed workers"):
        for _ in run_pool(list(range(n)), targets.spin, 2, chunksize=2, start=start):
            time.sleep(0.005)  # the consumer holds the generator: counted as the parent's
    st = last_stats()
    # fork falls back to spawn when an earlier test in this process loaded rerun, say
    assert st is not None and st.start_method == start_method(start) and st.workers == 2
    assert sum(st.items) == n and all(k > 0 for k in st.items)
    assert all(r >= 0.02 * k * 0.9 for r, k in zip(st.run_cpu_s, st.items, strict=True))
    assert all(r <= c + 1e-9 for r, c in zip(st.run_cpu_s, st.cpu_s, strict=True))
    assert all(0 <= s <= f <= e <= st.wall_s for s, f, e in
               zip(st.started_s, st.first_result_s, st.last_result_s, strict=True))
    assert st.parent_consumer_s >= 0.005 * n * 0.9
    assert 0 <= st.parent_wait_s <= st.wall_s and st.parent_cpu_s >= 0
    assert set(st.to_dict()) >= {"items", "cpu_s", "parent_wait_s"}
