"""The six paper maps: size, exact coverage, start/goal, connectivity, and the manifest."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from worlds import list_worlds, load_world
from worlds.catalog import MANIFEST, WORLDS_DIR

REPO = Path(__file__).resolve().parents[2]
PAPER_BLOCKED = {"map1": 88, "map2": 167, "map3": 183, "map4": 194, "map5": 181, "map6": 96}
PAPER_COVERAGE = {"map1": 0.22, "map2": 0.4175, "map3": 0.4575, "map4": 0.485, "map5": 0.4525, "map6": 0.24}


@pytest.fixture(scope="module")
def worlds():
    return {w.name: w for w in list_worlds()}


def test_manifest_lists_exactly_the_six_paper_maps(worlds):
    assert list(worlds) == [f"map{k}" for k in range(1, 7)]


@pytest.mark.parametrize("name", list(PAPER_BLOCKED))
def test_size_and_exact_blocked_count(worlds, name):
    grid = worlds[name].grid
    assert (grid.width, grid.height) == (20, 20)
    assert grid.cell_size_m == 1.0
    assert grid.blocked_cells == PAPER_BLOCKED[name]
    assert grid.coverage == pytest.approx(PAPER_COVERAGE[name], abs=1e-12)


@pytest.mark.parametrize("name", list(PAPER_BLOCKED))
def test_start_and_goal_are_the_papers_and_free(worlds, name):
    w = worlds[name]
    assert w.start_cell == (1, 1) and w.goal_cell == (20, 20)
    assert not w.grid.is_blocked(1, 1) and not w.grid.is_blocked(20, 20)
    # In the file: start is the last row's first character, goal the first row's last.
    rows = w.path.read_text().splitlines()[4:]
    assert rows[-1][0] == "." and rows[0][-1] == "."


@pytest.mark.parametrize("name", list(PAPER_BLOCKED))
def test_goal_reachable_under_astar_moves_and_needs_a_detour(worlds, name, distances):
    dist = distances(worlds[name].grid.blocked, (1, 1))
    length = dist[19, 19]
    assert np.isfinite(length), f"{name}: goal not reachable from the start"
    # Not a clean straight diagonal: the grid path needs real detours and turns.
    assert length > 19 * math.sqrt(2) + 2.0


def test_maps_differ_from_each_other(worlds):
    arrays = [w.grid.blocked for w in worlds.values()]
    for a in range(len(arrays)):
        for b in range(a + 1, len(arrays)):
            assert (arrays[a] != arrays[b]).sum() > 40


@pytest.mark.parametrize("name", list(PAPER_BLOCKED))
def test_manifest_entry_points_at_its_file(worlds, name):
    w = worlds[name]
    assert w.path.is_absolute() and w.path.is_file()
    assert w.path == (WORLDS_DIR / "maps" / f"{name}.map").resolve()
    assert w.description and "\n" not in w.description
    assert load_world(name) == w  # by name gives the same world
    header = w.path.read_text().splitlines()[:4]
    assert header == ["type octile", "height 20", "width 20", "map"]


def test_manifest_is_parsed_by_tomllib():
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib
    data = tomllib.loads(MANIFEST.read_text())
    assert [e["name"] for e in data["world"]] == list(PAPER_BLOCKED)
    for e in data["world"]:
        assert set(e) == {"name", "file", "start", "goal", "description"}


def test_committed_maps_match_the_design_script():
    script = REPO / "scripts" / "design_maps.py"
    done = subprocess.run([sys.executable, str(script), "--check"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
