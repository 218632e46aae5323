"""Start-up of `apso plan`: numba's target initialised without scipy.linalg (sim/cli/startup.py),
and the plan the same as with it."""

from __future__ import annotations

import json
import subprocess
import sys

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
