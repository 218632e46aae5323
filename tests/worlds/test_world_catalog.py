"""World catalog: load by manifest name or by file, unknown names, cell-size overrides."""

from __future__ import annotations

from pathlib import Path

import pytest

import worlds
from worlds import Grid, MapFormatError, UnknownWorld, World, list_worlds, load_world

DATA = Path(__file__).resolve().parent.parent / "data"


def test_package_exports():
    for name in ("Grid", "World", "load_world", "list_worlds", "MapFormatError", "UnknownWorld"):
        assert name in worlds.__all__ and hasattr(worlds, name)


def test_list_worlds_gives_loaded_frozen_worlds():
    ws = list_worlds()
    assert [w.name for w in ws] == worlds.world_names()
    for w in ws:
        assert isinstance(w, World) and isinstance(w.grid, Grid)
        assert w.grid.source == str(w.path)
        with pytest.raises(AttributeError):
            w.name = "other"  # type: ignore[misc]


def test_shipped_world_with_another_cell_size():
    w = load_world("map3", cell_size_m=0.5)
    assert w.grid.cell_size_m == 0.5 and w.grid.size_m == (10.0, 10.0)
    assert w.start_cell == (1, 1) and w.goal_cell == (20, 20)
    assert (w.grid.blocked == load_world("map3").grid.blocked).all()


def test_movingai_file_has_no_start_or_goal():
    path = DATA / "movingai" / "maze-32-32-2.map"
    w = load_world(str(path))
    assert w.name == "maze-32-32-2" and w.path == path.resolve()
    assert w.start_cell is None and w.goal_cell is None
    assert (w.grid.width, w.grid.height, w.grid.cell_size_m) == (32, 32, 1.0)
    assert load_world(path, cell_size_m=0.2).grid.cell_size_m == 0.2


def test_ros_yaml_file_with_resampling():
    path = DATA / "rosmaps" / "turtlebot3_world" / "map.yaml"
    fine = load_world(path)
    assert fine.grid.cell_size_m == 0.05 and fine.path == path.resolve()
    coarse = load_world(str(path), cell_size_m=0.25)
    assert (coarse.grid.width, coarse.grid.height) == (77, 77)
    assert coarse.grid.origin_m == (-10.0, -10.0)
    assert coarse.start_cell is None and coarse.goal_cell is None


def test_unknown_name_lists_the_known_names():
    with pytest.raises(UnknownWorld, match=r"unknown world 'map7'.*map1, map2, map3, map4, map5, map6"):
        load_world("map7")
    assert issubclass(UnknownWorld, ValueError)


def test_missing_map_file(tmp_path):
    with pytest.raises(UnknownWorld, match="does not exist"):
        load_world(str(tmp_path / "nowhere.map"))


def test_malformed_file_through_the_catalog(tmp_path):
    bad = tmp_path / "bad.map"
    bad.write_text("type octile\nheight 1\nwidth 2\nmap\n.?\n")
    with pytest.raises(MapFormatError, match=rf"{bad}:5: unknown character"):
        load_world(str(bad))
    assert issubclass(MapFormatError, ValueError)


@pytest.fixture
def manifest(tmp_path, monkeypatch):
    """Point the catalog at a temporary manifest (and maps folder) for one test."""
    import worlds.catalog as catalog

    (tmp_path / "maps").mkdir()
    (tmp_path / "maps" / "a.map").write_text("type octile\nheight 2\nwidth 2\nmap\n..\n@.\n")
    monkeypatch.setattr(catalog, "MANIFEST", tmp_path / "manifest.toml")
    monkeypatch.setattr(catalog, "WORLDS_DIR", tmp_path)

    def write(text: str) -> Path:
        catalog._manifest_entries.cache_clear()
        catalog._shipped.cache_clear()
        (tmp_path / "manifest.toml").write_text(text)
        return tmp_path / "manifest.toml"

    yield write
    catalog._manifest_entries.cache_clear()
    catalog._shipped.cache_clear()


ENTRY = '[[world]]\nname = "a"\nfile = "maps/a.map"\nstart = [2, 1]\ngoal = [2, 2]\ndescription = "d"\n'


def test_temporary_manifest_loads(manifest):
    manifest(ENTRY)
    (w,) = list_worlds()
    assert (w.name, w.start_cell, w.goal_cell, w.grid.blocked_cells) == ("a", (2, 1), (2, 2), 1)


@pytest.mark.parametrize(
    ("text", "what"),
    [
        ("[[world]\n", "malformed TOML"),
        ("title = 1\n", r"\[\[world\]\] tables"),
        (ENTRY.replace('description = "d"\n', ""), "missing key.*description"),
        (ENTRY + ENTRY, "duplicate name 'a'"),
        (ENTRY.replace("start = [2, 1]", "start = [2]"), "'start' must be"),
        (ENTRY.replace("start = [2, 1]", "start = [1, 1]"), r"start \(1, 1\) is a blocked cell"),
        (ENTRY.replace("goal = [2, 2]", "goal = [3, 2]"), r"goal \(3, 2\) is outside"),
    ],
)
def test_bad_manifest_is_reported(manifest, text, what):
    path = manifest(text)
    with pytest.raises(MapFormatError, match=rf"{path}.*{what}"):
        list_worlds()
