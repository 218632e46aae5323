"""MovingAI `.map` and `.scen` loading: real benchmark files, orientation, malformed input."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from worlds import Grid, MapFormatError, load_movingai_map, load_scenarios
from worlds.movingai import movingai_text, write_movingai_map

MOVINGAI = Path(__file__).resolve().parent.parent / "data" / "movingai"
# passable cells per map, from the benchmark's README
PASSABLE = {
    "warehouse-10-20-10-2-1": (161, 63, 5699),
    "warehouse-10-20-10-2-2": (170, 84, 9776),
    "warehouse-20-40-10-2-1": (321, 123, 22599),
    "warehouse-20-40-10-2-2": (340, 164, 38756),
    "random-32-32-20": (32, 32, 819),
    "random-64-64-10": (64, 64, 3687),
    "room-32-32-4": (32, 32, 682),
    "room-64-64-8": (64, 64, 3232),
    "maze-32-32-2": (32, 32, 666),
    "empty-32-32": (32, 32, 1024),
    "den312d": (65, 81, 2445),
    "lak303d": (194, 194, 14784),
}
HEADER = "type octile\nheight 3\nwidth 4\nmap\n"


@pytest.mark.parametrize("name", list(PASSABLE))
def test_real_map_size_and_passable_count(name):
    grid = load_movingai_map(MOVINGAI / f"{name}.map")
    w, h, passable = PASSABLE[name]
    assert (grid.width, grid.height) == (w, h)
    assert w * h - grid.blocked_cells == passable
    assert grid.source.endswith(f"{name}.map")


@pytest.mark.parametrize("name", ["den312d", "maze-32-32-2", "random-64-64-10"])
def test_orientation_first_file_row_is_the_top_of_the_grid(name):
    path = MOVINGAI / f"{name}.map"
    rows = path.read_text().splitlines()[4:]
    grid = load_movingai_map(path)
    h = grid.height
    # A blocked character in the first map line is cell (c + 1, H); in the last, (c + 1, 1).
    for r in (0, len(rows) // 3, h - 1):
        for c, ch in enumerate(rows[r]):
            assert grid.is_blocked(c + 1, h - r) == (ch in "@T"), (r, c, ch)
    # These maps are not mirror-symmetric top to bottom, so a flipped load would be caught.
    assert not np.array_equal(grid.blocked, grid.blocked[::-1])


def test_known_cell_of_den312d():
    rows = (MOVINGAI / "den312d.map").read_text().splitlines()[4:]
    grid = load_movingai_map(MOVINGAI / "den312d.map")
    r, c = next((r, c) for r, row in enumerate(rows) for c, ch in enumerate(row) if ch == ".")
    # first free character in reading order, at 0-indexed text row r, column c
    assert not grid.is_blocked(c + 1, grid.height - r)
    assert all(grid.is_blocked(k + 1, grid.height - r) for k in range(c))


SCENS = sorted(MOVINGAI.glob("*.scen"))


def test_all_24_scenario_files_are_carried():
    assert len(SCENS) == 24
    assert sum(len(load_scenarios(p)) for p in SCENS) == 15267


@pytest.mark.parametrize("path", SCENS, ids=lambda p: p.stem)
def test_scenario_cells_are_free_cells_of_their_map(path):
    scens = load_scenarios(path)
    grid = load_movingai_map(MOVINGAI / scens[0].map)
    assert all((s.width, s.height) == (grid.width, grid.height) for s in scens)
    cells = np.array([s.start_cell() + s.goal_cell() for s in scens])
    # With the wrong vertical convention most of these would land on walls.
    assert not grid.blocked[cells[:, 1] - 1, cells[:, 0] - 1].any()
    assert not grid.blocked[cells[:, 3] - 1, cells[:, 2] - 1].any()
    assert all(s.bucket == int(s.optimal_length // 4) for s in scens)


def test_scenario_conversion_is_one_indexed_bottom_up():
    s = load_scenarios(MOVINGAI / "warehouse-10-20-10-2-1-even-1.scen")[0]
    assert (s.start_x, s.start_y, s.goal_x, s.goal_y) == (69, 39, 139, 11)
    assert s.start_cell() == (70, 63 - 39) and s.goal_cell() == (140, 63 - 11)
    assert s.start_cell(map_height=100) == (70, 61)
    assert s.optimal_length == pytest.approx(95.65685425)


def _write(tmp_path: Path, text: str, name: str = "bad.map") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _raises_at(path: Path, line: int, what: str):
    return pytest.raises(MapFormatError, match=rf"{re.escape(str(path))}:{line}: .*{what}")


@pytest.mark.parametrize(
    ("text", "line", "what"),
    [
        ("", 1, "bad header"),
        ("octile\nheight 3\nwidth 4\nmap\n", 1, "bad header"),
        ("type octile\nheight x\nwidth 4\nmap\n", 2, "bad header"),
        ("type octile\nheight 3\nwide 4\nmap\n", 3, "bad header"),
        ("type octile\nheight 3\nwidth 4\nmaps\n....\n....\n....\n", 4, "bad header"),
        ("type octile\nheight 0\nwidth 4\nmap\n", 2, "bad header"),
        (HEADER + "....\n...\n....\n", 6, "wrong row length"),
        (HEADER + "....\n.....\n....\n", 6, "wrong row length"),
        (HEADER + "....\n....\n..x.\n", 7, "unknown character 'x'"),
        (HEADER + "....\n....\n", 7, "wrong row count"),
        (HEADER + "....\n....\n....\n....\n", 8, "wrong row count"),
    ],
)
def test_malformed_map_names_file_and_line(tmp_path, text, line, what):
    path = _write(tmp_path, text)
    with _raises_at(path, line, what):
        load_movingai_map(path)


def test_missing_map_file_is_a_format_error(tmp_path):
    with pytest.raises(MapFormatError, match="no such file"):
        load_movingai_map(tmp_path / "nope.map")


def test_all_terrain_characters_and_crlf(tmp_path):
    path = _write(tmp_path, "type octile\r\nwidth 4\r\nheight 2\r\nmap\r\n.GS@\r\nOTW.\r\n\r\n")
    grid = load_movingai_map(path, cell_size_m=0.5)
    assert grid.cell_size_m == 0.5
    assert grid.blocked.tolist() == [[True, True, True, False], [False, False, False, True]]


@pytest.mark.parametrize(
    ("row", "what"),
    [
        ("1\tm.map\t4\t3\t0\t0\t3", "expected 9 fields"),
        ("1\tm.map\t4\t3\t0\t0\t3\t2\tabc", "bad optimal_length"),
        ("1\tm.map\t4\t3\t0\tx\t3\t2\t3.0", "bad start_y"),
        ("1\tm.map\t4\t3\t0\t0\t4\t2\t3.0", "goal_x 4 outside"),
        ("1\tm.map\t4\t3\t0\t3\t3\t2\t3.0", "start_y 3 outside"),
        ("1\tm.map\t4\t3\t0\t0\t3\t2\t-1", "bad optimal_length"),
    ],
)
def test_malformed_scenario_names_file_and_line(tmp_path, row, what):
    path = _write(tmp_path, "version 1\n1\tm.map\t4\t3\t0\t0\t3\t2\t3.6\n" + row + "\n", "bad.scen")
    with _raises_at(path, 3, what):
        load_scenarios(path)


def test_scenario_without_version_header(tmp_path):
    path = _write(tmp_path, "1\tm.map\t4\t3\t0\t0\t3\t2\t3.6\n", "bad.scen")
    with _raises_at(path, 1, "bad header"):
        load_scenarios(path)


@settings(max_examples=60, deadline=None)
@given(arrays(bool, st.tuples(st.integers(1, 12), st.integers(1, 12))), st.sampled_from([0.5, 1.0, 2.0]))
def test_write_then_read_round_trips(tmp_path_factory, blocked, s):
    grid = Grid(blocked, cell_size_m=s)
    path = write_movingai_map(grid, tmp_path_factory.mktemp("rt") / "g.map")
    back = load_movingai_map(path, cell_size_m=s)
    assert np.array_equal(back.blocked, grid.blocked)
    assert back.cell_size_m == s
    text = movingai_text(grid)
    # the text's first map row is the grid's top row (j = H)
    assert text.splitlines()[4] == "".join("@" if b else "." for b in grid.blocked[-1])
