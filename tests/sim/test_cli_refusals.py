"""Hostile input to the CLI (issue 21 rows 6, 7, 9, 10, 11): absurd limits and counts are refused
in one line naming the value and the bound, an empty world is no world, every write is checked,
a run never outlives its wall budget, and every error is exactly one stderr line."""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import sim.batch.experiment as experiment
from sim.batch.experiment import ExperimentSpec, plan_tasks
from sim.cli import build_parser, main
from sim.outfile import OutputError, write_text
from tests.sim.test_cli_robot import slow_profile
from worlds.catalog import load_world
from worlds.errors import UnknownWorld

ROOT = Path(__file__).resolve().parents[2]
SHORT = ["--world", "map1", "--start", "1,1", "--goal", "5,2", "--algorithm", "astar"]


def _usage_error(capsys, argv: list[str]) -> str:
    with pytest.raises(SystemExit) as info:
        main(argv)
    out, err = capsys.readouterr()
    assert info.value.code == 2 and out == ""
    (line,) = err.strip().splitlines()
    return line


@pytest.mark.parametrize(
    ("argv", "needle"),
    [(["run", "--no-rrd", "--a-max", "1e-9"], "--a-max must be >= 0.0015 m/s^2"),
     (["run", "--no-rrd", "--alpha-max", "1e-9"], "--alpha-max must be >= 0.006283 rad/s^2"),
     (["experiment", "--worlds", "map1", "--algorithms", "astar", "--out", "x.jsonl", "--limits", "1e-9,6"],
      "--limits A_MAX must be >= 0.0015 m/s^2"),
     (["experiment", "--worlds", "map1", "--algorithms", "astar", "--out", "x.jsonl", "--limits", "1.5,1e-9"],
      "--limits ALPHA_MAX must be >= 0.006283 rad/s^2"),
     (["experiment", "--worlds", "map1", "--algorithms", "astar", "--out", "x.jsonl", "--seeds",
       "10000000000"], "--seeds must be an integer >= 1 and <= 100000, got '10000000000'")],
)
def test_absurd_flags_are_one_line_naming_value_and_bound(capsys, argv, needle):
    line = _usage_error(capsys, argv)
    assert needle in line, line
    assert "1e-09" in line or "10000000000" in line


def test_a_batch_too_big_is_refused_before_anything_is_made(monkeypatch, tmp_path):
    monkeypatch.setattr(experiment, "MAX_RUNS", 10)
    with pytest.raises(ValueError, match=r"at most 10 runs, got 12 \(1 cases x 2 algorithms x 6 seeds\)"):
        plan_tasks(ExperimentSpec(("map1",), ("astar", "rrt"), tuple(range(6)), 0.25))
    with pytest.raises(ValueError, match="at most 100000 seeds, got 100001"):
        ExperimentSpec(("map1",), ("astar",), tuple(range(100_001)), 0.25)


def test_help_states_the_bounds(capsys):
    with pytest.raises(SystemExit):
        main(["experiment", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "N at most 100000" in text and "at most 10,000,000 runs" in text


@pytest.mark.parametrize("flag", ["--world", "--png", "--out", "--algorithm", "--robot"])
def test_an_empty_name_is_an_error_not_the_default(capsys, flag):
    """Row 9: `--world ''` planned map1 and exited 0."""
    line = _usage_error(capsys, ["plan", flag, ""])
    assert f"{flag} must not be empty" in line
    with pytest.raises(UnknownWorld, match="empty world name"):
        load_world("")


def test_a_run_past_its_wall_limit_ends_as_a_timeout_with_its_report(capsys, tmp_path):
    """Row 6: a run's wall time is bounded, and the run still reports; row 11: the robot's note
    goes into the one error line instead of a line of its own before it."""
    robot = slow_profile(tmp_path)
    code = main(["run", *SHORT, "--no-rrd", "--wall-limit", "0.05", "--robot", robot, "--json"])
    out, err = capsys.readouterr()
    e = json.loads(out)["execution"]
    assert code == 1 and e["status"] == "timeout" and e["wall_limited"] is True and e["finished"] is False
    assert e["simulated_s"] < e["predicted_trajectory_s"] and e["stop"]["sim_time_s"] == e["simulated_s"]
    assert "within the wall-time limit (0.05 s of wall time" in e["message"]
    (line,) = err.strip().splitlines()
    assert line.startswith("apso run: error: the run ended with timeout: robot did not finish within the "
                           "wall-time limit")
    assert "(note: robot profile slow_wheels: wheel speed limit 14 rad/s is below" in line


def test_a_batch_row_past_its_wall_limit_is_a_timeout_row(capsys, tmp_path):
    out = tmp_path / "b.jsonl"
    code = main(["experiment", "--worlds", "map1", "--start", "1,1", "--goal", "5,2", "--algorithms", "astar",
                 "--seeds", "1", "--execute", "--wall-limit", "0.05", "--workers", "1", "--out", str(out),
                 "--no-progress", "--json"])
    assert code == 0, capsys.readouterr().err
    (row,) = [json.loads(line) for line in out.read_text().splitlines()]
    assert row["execution"]["status"] == "timeout" and row["execution"]["wall_limited"] is True
    assert "wall-time limit" in row["execution"]["error"]


def _full(tmp_path: Path, name: str) -> Path:
    link = tmp_path / name
    link.symlink_to("/dev/full")
    return link


@pytest.mark.parametrize(
    ("argv", "name"),
    [(["plan", *SHORT, "--png"], "full.png"), (["plan", *SHORT, "--out"], "full.json"),
     (["plan", *SHORT, "--out"], "full.csv"), (["plan", *SHORT, "--out"], "full.yaml"),
     (["map", "map1", "--png"], "full.png")],
)
def test_a_failed_write_is_one_line_and_a_failure(capsys, tmp_path, argv, name):
    """Row 10: `--png /dev/full` printed `wrote /dev/full` and exited 0."""
    target = _full(tmp_path, name)
    code = main([*argv, str(target)])
    out, err = capsys.readouterr()
    assert code == 1 and out == ""
    want = f"apso {argv[0]}: error: cannot write {str(target)!r}: No space left on device"
    assert err.strip().splitlines() == [want]


def test_report_files_and_fifos_are_checked_writes(tmp_path):
    from sim.reports.csvfile import write_csv

    with pytest.raises(OutputError, match=r"cannot write '.*full.csv': No space left on device"):
        write_csv(_full(tmp_path, "full.csv"), [{"a": 1}])
    os.mkfifo(tmp_path / "fifo.md")
    with pytest.raises(OutputError, match="it is a FIFO that nothing reads"):  # not a hang
        write_text(tmp_path / "fifo.md", "x")


def _cli(*argv: str) -> subprocess.CompletedProcess:
    """The console script as a user runs it: a fresh process (rerun reads RUST_LOG on import)."""
    env = {k: v for k, v in os.environ.items() if k != "RUST_LOG"}
    env["PYTHONPATH"] = str(ROOT)
    return subprocess.run([sys.executable, "-m", "sim.cli", *argv], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=120)


def test_output_on_a_full_stdout_is_one_line(capsys):
    from sim.cli import _write

    with open("/dev/full", "w") as full, pytest.raises(SystemExit) as info:
        _write('{"json": "object"}\n', full)
    assert info.value.code == 1
    assert capsys.readouterr().err.strip().splitlines() == [
        "apso: error: cannot write the output: No space left on device"
    ]


def test_a_recording_on_a_full_device_is_one_line_without_rerun_warnings(tmp_path):
    """Row 11: the error, then rerun's coloured `WARN re_sdk::log_sink ... Dropping data`."""
    target = _full(tmp_path, "full.rrd")
    done = _cli("run", "--world", "map1", "--start", "1,1", "--goal", "3,1", "--algorithm", "astar", "--rrd",
                str(target))
    assert done.returncode == 1 and done.stdout == ""
    (line,) = done.stderr.strip().splitlines()
    assert line.startswith(f"apso run: error: cannot write the recording {str(target)!r}: ")
    assert "No space left on device" in line


def _inputs(tmp_path: Path) -> dict[str, Path]:
    """Input files that are no regular files: /dev/null behind a file name, and FIFOs (opening one
    for reading blocked for ever; /dev/zero, read without end, is left out of a test)."""
    made = {}
    for name in ("null.map", "null.toml", "null.scen", "null.csv", "null.pgm"):
        (tmp_path / name).symlink_to(os.devnull)
        made[name] = tmp_path / name
    for name in ("fifo.map", "fifo.yaml", "fifo.csv"):
        os.mkfifo(tmp_path / name)
        made[name] = tmp_path / name
    (tmp_path / "img.yaml").write_text("image: null.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    made["img.yaml"] = tmp_path / "img.yaml"
    return made


@pytest.mark.parametrize(
    ("argv", "needle"),
    [(["plan", "--world", "null.map"], "map file '{null.map}' is a character device, not a regular file"),
     (["plan", "--world", "fifo.map"], "map file '{fifo.map}' is a FIFO, not a regular file"),
     (["plan", "--world", "fifo.yaml"], "map file '{fifo.yaml}' is a FIFO"),
     (["plan", "--world", "img.yaml"], "{null.pgm}: the map's image is a character device"),
     (["plan", "--robot", "null.toml"], "robot profile /dev/null is a character device"),
     (["plan", "--scen", "null.scen", "--row", "0"], "{null.scen}: is a character device"),
     (["run", "--no-rrd", "--path", "fifo.csv"], "path file {fifo.csv} is a FIFO, not a regular file"),
     (["run", "--no-rrd", "--path", "null.csv"], "path file {null.csv} is a character device")],
)
def test_an_input_that_is_no_regular_file_is_one_line(capsys, tmp_path, argv, needle):
    from tests.sim.deadline import deadline

    files = _inputs(tmp_path)
    argv = [str(files.get(a, a)) for a in argv]
    with deadline(30, " ".join(argv)):
        code = main(argv)
    out, err = capsys.readouterr()
    assert code == 1 and out == ""
    (line,) = err.strip().splitlines()
    for name, path in files.items():
        needle = needle.replace("{" + name + "}", str(path))
    assert needle in line, line


def test_output_folders_are_checked_before_a_batch_runs(capsys, tmp_path):
    plain = tmp_path / "file.txt"
    plain.write_text("x")
    batch = ["experiment", "--worlds", "map1", "--algorithms", "astar", "--seeds", "1", "--no-progress"]
    for extra, needle in ((["--execute", "--rrd-dir", str(plain)], "--rrd-dir"), (["--report", str(plain)],
                                                                                 "--report")):
        assert main([*batch, "--out", str(tmp_path / "b.jsonl"), *extra]) == 1
        (line,) = capsys.readouterr().err.strip().splitlines()
        assert f"{needle} {str(plain)!r} is not a directory" in line
    assert main([*batch, "--out", "/proc/apso.jsonl"]) == 1
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line == "apso experiment: error: results file '/proc/apso.jsonl': cannot be created there"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file.txt"]


def _subparsers(parser: argparse.ArgumentParser, prefix: tuple[str, ...] = ()):
    """Every (sub)command's parser, with its words."""
    yield prefix, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _subparsers(sub, (*prefix, name))


def test_no_help_text_shows_a_doubled_percent_sign():
    """argparse unescapes %% in an option's help but not in an epilog: each reads as one %."""
    for words, parser in _subparsers(build_parser()):
        text = parser.format_help()
        assert "%%" not in text, (words, text[text.index("%%") - 60 : text.index("%%") + 10])
