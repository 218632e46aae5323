"""The vectorised ADG and the numba prediction change no result: the ADG equals a plain loop
over the cells' visits (the reference written here), and the kernel's propagation equals the
plain-Python one (predict_reference.py) on LaCAM plans of benchmark maps and of random grids."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from controller.fleet.actions import Geometry
from controller.fleet.adg import build_adg, robot_actions
from controller.fleet.predict import Propagator
from planner.mapf import MapfProblem
from planner.mapf.instances import problem_from_scen
from planner.mapf.solvers import solve
from planner.motion import RobotLimits
from worlds.grid import Grid
from worlds.movingai import load_movingai_map

DATA = Path(__file__).resolve().parents[2] / "data" / "movingai"


def reference_deps(paths):
    """r waits for q's leaving cell i before entering its cell j, reduced per robot pair."""
    cells, steps = [], []
    for p in np.asarray(paths).tolist():
        keep = [0] + [t for t in range(1, len(p)) if p[t] != p[t - 1]]
        cells.append([tuple(p[t]) for t in keep])
        steps.append(keep)
    visits = {}
    for r, (cs, ss) in enumerate(zip(cells, steps, strict=True)):
        for m, (c, s) in enumerate(zip(cs, ss, strict=True)):
            visits.setdefault(c, []).append((s, r, m))
    raw = {}
    for seq in visits.values():
        seq.sort()
        for (_, q, i), (_, r, j) in zip(seq, seq[1:], strict=False):
            if q != r:
                raw.setdefault((r, q), []).append((i, j))
    out = set()
    for (r, q), pairs in raw.items():
        best = -1
        for i, j in sorted(pairs, key=lambda e: (e[1], -e[0])):
            if i > best:
                out.add((r, j, q, i))
                best = i
    return out


def plans():
    out = []
    for name, scen, n in (("warehouse-10-20-10-2-1", "random", 30), ("room-64-64-8", "even", 30),
                          ("warehouse-10-20-10-2-1", "even", 20)):
        grid = load_movingai_map(DATA / f"{name}.map")
        problem = problem_from_scen(DATA / f"{name}-{scen}-1.scen", n, grid)
        res = solve("lacam", problem, np.random.default_rng(1), 20.0, refine_iterations=0,
                    no_cycles=True)  # an ADG executes cycle-free plans only
        assert res.solved
        out.append(res.plan.paths)
    return out


@pytest.fixture(scope="module")
def some_plans():
    return plans()


def test_adg_equals_the_plain_loop(some_plans):
    for paths in some_plans + [np.concatenate([p[:, :1].repeat(p.shape[1], 1), p]) for p in some_plans[:1]]:
        adg = build_adg(paths)  # (the last plan has robots that never move)
        for ra, p in zip(adg.robots, paths, strict=True):  # all robots at once = one by one
            one = robot_actions(p)
            assert ra.runs == one.runs
            assert (ra.cells == one.cells).all() and (ra.steps == one.steps).all()
        got = {(r, j, q, i) for r, per in enumerate(adg.deps) for j, d in enumerate(per) for q, i in d}
        assert got == reference_deps(paths)
        inverse = {(r, j, q, i) for q, d in enumerate(adg.dependents) for i, v in d.items() for r, j in v}
        assert inverse == got


def _reference():
    """tests/controller/fleet/predict_reference.py: the propagation in plain Python."""
    path = Path(__file__).with_name("predict_reference.py")
    spec = importlib.util.spec_from_file_location("fleet_predict_reference", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def random_plans(count: int, seed: int):
    """LaCAM plans on small random grids (10-16 cells a side, 15-30 % blocked, 4-14 agents)."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        w, h = (int(v) for v in rng.integers(10, 17, size=2))
        blocked = rng.random((h, w)) < rng.uniform(0.15, 0.3)
        free = np.argwhere(~blocked)
        n = int(rng.integers(4, 15))
        if len(free) < 2 * n:
            continue
        pick = rng.choice(len(free), size=2 * n, replace=False)
        cells = free[pick][:, ::-1] + 1  # (row, col) 0-based -> (i, j) 1-based
        try:
            problem = MapfProblem(Grid(blocked), cells[:n], cells[n:])
        except ValueError:
            continue
        res = solve("lacam", problem, np.random.default_rng(seed), 2.0, refine_iterations=0,
                    no_cycles=True)
        if res.solved:
            out.append(res.plan.paths)
    return out


def _same(a, b):
    np.testing.assert_allclose(a.arrival_s, b.arrival_s, rtol=0, atol=1e-9)
    for x, y in zip(a.leave_s + a.enter_s, b.leave_s + b.enter_s, strict=True):
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-9)  # nan where nan
    np.testing.assert_allclose(a.hold_s, b.hold_s, rtol=0, atol=1e-9)
    assert (a.holds == b.holds).all() and a.events == b.events
    assert a.deadlock == b.deadlock and a.waiting == b.waiting


@pytest.mark.parametrize("tick", [0.0, 1.0 / 60.0])
def test_kernel_equals_the_plain_reference(some_plans, tick):
    """The numba propagation gives the reference's events to 1e-9 s: from the start and from
    snapshots part-way (robots mid-drive, holding, done), one robot slowed on some plans."""
    ref = _reference()
    geo = Geometry(1.0, 0.3)
    rng = np.random.default_rng(7)
    checked = 0
    for k, paths in enumerate(some_plans + random_plans(4, 11)):
        adg = build_adg(paths)
        lims = [RobotLimits()] * adg.agents
        if k % 2:
            slow = int(rng.integers(adg.agents))
            lims[slow] = RobotLimits(v_m_mps=0.6, a_max_mps2=0.5, j_max_mps3=1.0, v_i_radps=0.5)
        plain = ref.Propagator(adg, lims, geo, tick)
        fast = Propagator(adg, lims, geo, tick)
        full = plain.run()
        assert not full.deadlock
        _same(fast.run(), full)
        for frac in (0.1, 0.35, 0.7):
            state = plain.snapshot_at(frac * full.makespan_s)
            _same(fast.run(state), plain.run(state))
            checked += 1
    assert checked == 21


def test_the_kernels_on_odd_plans():
    """The counting sorts, their sparse-key fallback and the run table on odd plans: far-apart
    and negative coordinates, revisits of a cell, robots that never move, no robots; a jump is
    refused naming its cells."""
    rng = np.random.default_rng(3)
    for offset in ((0, 0), (-7, -3), (1 << 40, 5), (3, -(1 << 41))):
        moves = np.array([(1, 0), (-1, 0), (0, 1), (0, -1), (0, 0)])
        paths = np.zeros((6, 40, 2), dtype=np.int64)
        paths[:, 0] = rng.integers(0, 4, size=(6, 2))
        for t in range(1, 40):
            paths[:, t] = paths[:, t - 1] + moves[rng.integers(0, 5, size=6)]
        paths[5] = paths[5, 0]  # never moves
        paths += np.array(offset)
        adg = build_adg(paths)
        for ra, p in zip(adg.robots, paths, strict=True):
            one = robot_actions(p)
            assert ra.runs == one.runs
            assert (ra.cells == one.cells).all() and (ra.steps == one.steps).all()
        got = {(r, j, q, i) for r, per in enumerate(adg.deps) for j, d in enumerate(per) for q, i in d}
        assert got == reference_deps(paths)
        r, q, _, j = adg.dep_edges
        assert (np.diff(r * 1000 * 1000 + q * 1000 + j) > 0).all()  # sorted by (r, q, j)
    assert build_adg(np.zeros((0, 5, 2), dtype=np.int64)).agents == 0
    for shape in ((2, 0, 2), (1, 3, 3)):
        with pytest.raises(ValueError, match="paths must"):
            build_adg(np.zeros(shape, dtype=np.int64))
    with pytest.raises(ValueError, match=r"path jumps from \(2, 1\) to \(4, 1\)"):
        build_adg(np.array([[(1, 1), (1, 1), (2, 1), (4, 1)], [(5, 5)] * 4]))
