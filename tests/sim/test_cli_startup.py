"""Start-up of `apso plan`: numba's target initialised without scipy.linalg (sim/cli/startup.py),
and the plan the same as with it; `apso run`'s world build and plan without numba."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sim.cli.startup import hidden_imports

FRESH_PLAN = """
import io, json, sys
from contextlib import redirect_stdout
import sim.cli
buf = io.StringIO()
with redirect_stdout(buf):
    code = sim.cli.main(["plan", "--world", "map1", "--json"])
loaded = "scipy.linalg" in sys.modules
import scipy.linalg  # importable after start-up
print(json.dumps({"code": code, "plan": json.loads(buf.getvalue()), "scipy_linalg_loaded": loaded,
                  "norm": float(scipy.linalg.norm([3.0, 4.0]))}))
"""


def test_apso_plan_skips_scipy_linalg_and_plans_the_same_path():
    from planner.base import solve
    from planner.registry import make_planner
    from worlds.catalog import load_world

    done = subprocess.run([sys.executable, "-c", FRESH_PLAN], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    assert out["code"] == 0 and not out["scipy_linalg_loaded"] and out["norm"] == 5.0
    # This process has scipy.linalg (pytest imports it): the same plan, bit for bit.
    from planner.problem import Problem

    w = load_world("map1")
    problem = Problem.from_cells(w.grid, w.start_cell, w.goal_cell, out["plan"]["clearance_m"])
    plan = solve(make_planner("apso"), problem, np.random.default_rng(0))
    assert out["plan"]["path"] == w.grid.to_frame(plan.path.waypoints).tolist()
    m = plan.metrics.to_dict()
    for key in ("length_m", "nodes", "turn_rad", "motion_time_s", "executed_time_s"):
        assert out["plan"]["metrics"][key] == m[key], key


def test_hidden_imports_hide_only_modules_not_loaded_and_only_inside():
    name = "this_module_is_not_loaded_xyz"
    with hidden_imports(name, "json"):
        with pytest.raises(ModuleNotFoundError, match="hidden during start-up"):
            __import__(name)
        with pytest.raises(ModuleNotFoundError):
            __import__(name + ".sub")
        assert __import__("json") is json  # loaded already: untouched
    with pytest.raises(ModuleNotFoundError, match="No module named"):  # outside: the normal search
        __import__(name)
    assert not any(type(f).__name__ == "_Hidden" for f in sys.meta_path)


NAV2_WAREHOUSE = Path(__file__).resolve().parents[1] / "data" / "rosmaps" / "nav2_warehouse"
NAV2_WAREHOUSE = NAV2_WAREHOUSE / "warehouse.yaml"

# `apso run`'s world build and plan on the six paper maps and on issue 17's Nav2 pair
# (scripts/bench_sim.py's nav2_warehouse), in a fresh process: every kernel call is served ahead
# of time, so neither numba nor the scipy it imports is loaded.
FRESH_RUN = """
import json, sys
import numpy as np
from planner.base import solve
from planner.geometry import aot, jit
from planner.problem import Problem
from planner.registry import make_planner
from sim.bullet import p
from sim.world import build_world, obstacle_proximity
from worlds.catalog import load_world
cases = [(m, None, None) for m in ("map1", "map2", "map3", "map4", "map5", "map6")]
cases.append((sys.argv[1], (771, 135), (634, 1566)))
nodes = {}
with jit.record_calls() as seen:
    for name, start, goal in cases:
        w = load_world(name)
        problem = Problem.from_cells(w.grid, start or w.start_cell, goal or w.goal_cell, 0.25)
        plan = solve(make_planner("apso"), problem, np.random.default_rng(0))
        client = p.connect(p.DIRECT)
        try:
            world = build_world(client, w.grid)
        finally:
            p.disconnect(physicsClientId=client)
        obstacle_proximity(w.grid, 0.5)
        nodes[name] = [plan.path.nodes, len(world.shelf_boxes)]
missed = sorted({(k, repr(a)) for k, a in seen if a not in (jit.REGISTRY[k]._aot or {})})
print(json.dumps({"numba": "numba" in sys.modules, "scipy": "scipy" in sys.modules,
                  "numpy_ma": "numpy.ma" in sys.modules,
                  "kernels": len({k for k, _ in seen}), "missed": missed, "nodes": nodes,
                  "loaded": any(any(t.values()) for t in aot._tables.values())}))
"""


def test_apso_run_builds_the_world_and_plans_without_numba_on_the_paper_and_nav2_maps():
    """Issue 17: `apso run`'s world build and plan (the six paper maps, Nav2's warehouse at 0.03 m)
    call only kernels the ahead-of-time module has; neither numba nor scipy nor numpy.ma is imported."""
    from planner.geometry import aot

    done = subprocess.run(
        [sys.executable, "-c", FRESH_RUN, str(NAV2_WAREHOUSE)], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr[-2000:]
    out = json.loads(done.stdout)
    if not out["loaded"]:
        if shutil.which("cc") is None and shutil.which("gcc") is None:
            pytest.skip("no C compiler: the ahead-of-time module cannot be built (the jit runs)")
        pytest.fail(f"the ahead-of-time module did not load: {aot._messages}")
    assert out["missed"] == []
    assert out["kernels"] >= 10, out
    assert not out["numba"] and not out["scipy"], out
    assert not out["numpy_ma"], out  # np.unique's first call imports it: ~30 ms (planner/search/prune.py)
    assert out["nodes"]["map1"][1] > 0 and out["nodes"][str(NAV2_WAREHOUSE)][1] > 1000, out["nodes"]


BLAS_THREADS = """
import io, json, os, sys
from contextlib import redirect_stdout
import sim.cli
with redirect_stdout(io.StringIO()):
    code = sim.cli.main(["plan", "--world", "map1", "--json"])
print(json.dumps({"code": code, "setting": os.environ.get("OPENBLAS_NUM_THREADS"),
                  "threads": len(os.listdir("/proc/self/task"))}))
"""


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="counts threads in Linux's /proc")
@pytest.mark.parametrize("user", [None, "2"])
def test_the_command_starts_numpy_without_blas_threads_unless_the_user_asks(user):
    """`apso` sets OPENBLAS_NUM_THREADS=1 before numpy loads (its pool of spinning threads cost
    start-up time and competed with the physics); a user's own setting is kept."""
    import os

    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    if user is not None:
        env["OPENBLAS_NUM_THREADS"] = user
    done = subprocess.run([sys.executable, "-c", BLAS_THREADS], capture_output=True, text=True,
                          timeout=300, env=env)
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    assert out["code"] == 0
    if user is None:  # numpy and the planner loaded, no thread beside the main one
        assert out["setting"] == "1" and out["threads"] == 1
    else:
        assert out["setting"] == user and out["threads"] >= 2
