"""The kernels without numba at start-up (planner/geometry/jit.py, aot.py): the ahead-of-time
module gives the jit's results bit for bit, a missing or stale module falls back to the jit, and
`apso plan` on map1 then imports no numba."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from contextlib import contextmanager
from pathlib import Path

import numba
import numpy as np
import pytest

from planner.base import solve
from planner.geometry import aot, jit
from planner.problem import Problem
from planner.registry import make_planner
from worlds.catalog import load_world

ROOT = Path(__file__).resolve().parents[3]
PAPER_MAPS = ("map1", "map2", "map3", "map4", "map5", "map6")


@contextmanager
def jit_only():
    """Every kernel on numba's jit for the duration (the ahead-of-time tables set aside)."""
    saved = {name: k._aot for name, k in jit.REGISTRY.items()}
    for k in jit.REGISTRY.values():
        k._aot = {}
    try:
        yield
    finally:
        for name, k in jit.REGISTRY.items():
            k._aot = saved.get(name)


def aot_kernels() -> dict[str, dict]:
    """The core group's tables (the suite builds only that group: tests/conftest.py)."""
    manifest = aot.read_manifest()
    tables = {e["kernel"]: aot.table(e["kernel"]) for e in manifest["kernels"] if e["group"] == "core"}
    if not any(tables.values()):
        if shutil.which("cc") is None and shutil.which("gcc") is None:
            pytest.skip("no C compiler: the ahead-of-time module cannot be built (the jit runs)")
        pytest.fail(f"the ahead-of-time module did not load: {aot._messages}")
    return tables


def test_arg_key_is_numbas_typeof():
    a = np.zeros((3, 4))
    ro = np.zeros((2, 2), bool)
    ro.flags.writeable = False
    values = [a, a.T, a[:, ::2], a[0], ro, np.zeros(3, np.int32), 1.5, 2, True, np.float64(1.0),
              np.int64(3), np.int32(3), np.bool_(False)]
    for v in values:
        key = jit.arg_key(v)
        assert aot.numba_type(key) == numba.typeof(v), (v, key)
    assert jit.arg_key(2**70) is None and jit.arg_key((1, 2)) is None and jit.arg_key(None) is None


def test_manifest_lists_every_kernel_module_and_only_known_kernels():
    manifest = aot.read_manifest()
    import scripts.aot_manifest as gen

    assert manifest["modules"] == gen.kernel_modules()
    names = {e["kernel"] for e in manifest["kernels"]}
    assert names <= set(jit.REGISTRY) and "planner.swarm.window:window_fitness" in names


def test_ahead_of_time_kernels_equal_the_jit_bit_for_bit_on_small_inputs():
    tables = aot_kernels()
    from planner.geometry.collision import _segment_valid
    from planner.motion import rest_to_rest_duration_s, turn_duration_s

    assert tables["planner.geometry.collision:_segment_valid"]
    rng = np.random.default_rng(3)
    blocked = rng.random((9, 11)) < 0.3
    blocked.flags.writeable = False  # the key the manifest has (the grid's readonly occupancy)
    for _ in range(200):
        x0, y0, x1, y1 = rng.uniform(-0.5, 11.5, 4)
        args = (blocked, 1.0, float(rng.choice([0.0, 0.25, 0.5])), 1e-9, x0, y0, x1, y1)
        assert jit.arg_key(args[0]) == ("|b1", 2, "C", False, True)
        assert _segment_valid(*args) == _segment_valid.dispatcher()(*args)
    for _ in range(200):
        d, v, a, j = rng.uniform(0.01, 5.0, 4)
        for k in (rest_to_rest_duration_s, turn_duration_s):
            assert tables[k.name]
            assert k(d, v, a, j) == k.dispatcher()(d, v, a, j)  # == on floats: bit for bit


@pytest.mark.parametrize("name", PAPER_MAPS)
def test_apso_paths_on_the_paper_maps_are_the_jits(name):
    aot_kernels()
    w = load_world(name)
    problem = Problem.from_cells(w.grid, w.start_cell, w.goal_cell, 0.25)
    fast = solve(make_planner("apso"), problem, np.random.default_rng(0))
    with jit_only():
        slow = solve(make_planner("apso"), problem, np.random.default_rng(0))
    assert np.array_equal(fast.path.waypoints, slow.path.waypoints)
    assert fast.metrics.to_dict()["motion_time_s"] == slow.metrics.to_dict()["motion_time_s"]


def _plan_map1(env: dict) -> subprocess.CompletedProcess:
    code = (
        "import io, json, sys\nfrom contextlib import redirect_stdout\nimport sim.cli\n"
        "buf = io.StringIO()\nwith redirect_stdout(buf):\n"
        "    code = sim.cli.main(['plan', '--world', 'map1', '--json'])\n"
        "out = json.loads(buf.getvalue())\n"
        "for key in ('planning_time_s', 'objective_s'):  # measured times (objective_s adds it)\n"
        "    out['metrics'].pop(key)\n"
        "print(json.dumps({'code': code, 'numba': 'numba' in sys.modules, 'plan': out}))\n"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT), **env}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=600)


def test_apso_plan_imports_no_numba_and_a_missing_module_falls_back_to_the_same_plan(tmp_path):
    aot_kernels()  # built (or found) in this checkout's cache
    fast = _plan_map1({})
    assert fast.returncode == 0, fast.stderr[-2000:]
    f = json.loads(fast.stdout)
    # An empty cache directory and no building: the module is missing, the jit plans.
    slow = _plan_map1({"APSO_AOT_DIR": str(tmp_path), "APSO_AOT_BUILD": "0"})
    assert slow.returncode == 0, slow.stderr[-2000:]
    s = json.loads(slow.stdout)
    assert f["code"] == s["code"] == 0
    assert not f["numba"] and s["numba"]
    assert f["plan"] == s["plan"]
    assert list(tmp_path.iterdir()) == []  # nothing built, nothing half-written


def test_a_failed_build_is_not_retried_and_the_jit_runs(tmp_path):
    name = aot.module_name(aot.read_manifest(), "core")
    (tmp_path / (name + ".failed")).write_text("no compiler\n")
    done = _plan_map1({"APSO_AOT_DIR": str(tmp_path)})
    assert done.returncode == 0, done.stderr[-2000:]
    assert json.loads(done.stdout)["numba"]
    assert sorted(p.name for p in tmp_path.iterdir()) == [name + ".failed"]


def test_the_tag_changes_with_a_kernel_source_or_the_manifest(tmp_path, monkeypatch):
    text = aot.read_manifest()["text"]
    mods = ["planner.motion"]
    monkeypatch.setattr(aot, "ROOT", tmp_path)
    src = (ROOT / "planner" / "motion.py").read_bytes()
    (tmp_path / "planner").mkdir()
    (tmp_path / "planner" / "motion.py").write_bytes(src)
    before = aot.tag(text, mods)
    assert aot.tag(text, mods) == before  # deterministic
    (tmp_path / "planner" / "motion.py").write_bytes(src + b"\n# edited\n")
    assert aot.tag(text, mods) != before  # a stale module is never loaded: its name differs
    (tmp_path / "planner" / "motion.py").write_bytes(src)
    assert aot.tag(text + b" ", mods) != before


def test_a_library_caller_never_builds_it_loads_or_runs_the_jit(tmp_path):
    code = (
        "import sys, numpy as np\nfrom planner.base import solve\nfrom planner.problem import Problem\n"
        "from planner.registry import make_planner\nfrom worlds.catalog import load_world\n"
        "w = load_world('map1')\np = Problem.from_cells(w.grid, w.start_cell, w.goal_cell, 0.25)\n"
        "solve(make_planner('apso'), p, np.random.default_rng(0))\nprint('numba' in sys.modules)\n"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT), "APSO_AOT_DIR": str(tmp_path), "APSO_AOT_BUILD": "1"}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "True" and list(tmp_path.iterdir()) == []


def test_every_manifest_entry_has_its_kernels_number_of_arguments():
    # a kernel whose signature changed without `python scripts/aot_manifest.py` would fail the
    # ahead-of-time build on every user's first run (and fall back to the jit): caught here
    import inspect

    import scripts.aot_manifest as gen

    gen.kernel_modules()  # imports every kernel module, filling the registry
    for e in aot.read_manifest()["kernels"]:
        params = inspect.signature(jit.REGISTRY[e["kernel"]].py_func).parameters
        assert len(e["args"]) == len(params), e["kernel"]
