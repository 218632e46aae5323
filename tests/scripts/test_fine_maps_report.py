"""The fine-map table (issue 17): bench_planner.py's fine_maps section on a real map becomes
docs/results/fine_maps.md (+ .json) with its numbers, a sampling planner's misses are named,
and bad input is one line on stderr with nothing written."""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from sim.reports.finemaps import FineMapsError, markdown, write

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "fine_maps_report.py"


def _bench():
    spec = importlib.util.spec_from_file_location("bench_planner", ROOT / "scripts" / "bench_planner.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_a_real_fine_map_section_becomes_the_table(tmp_path):
    bench = _bench()
    args = argparse.Namespace(clearance=0.25, pairs=1, fine_seeds=1, once="astar,optimal",
                              fine_maps="turtlebot3_world", fine_algorithms="thetastar,optimal")
    doc = {"machine": {"cpus": 2, "python": "3", "platform": "x"}, "fine_maps": bench.fine_maps_section(args)}
    row = doc["fine_maps"]["turtlebot3_world"]
    md, js = write(doc, tmp_path, "the command")
    text = md.read_text()
    assert "## turtlebot3 world, 0.05 m" in text and "Command: `the command`" in text
    for alg in ("thetastar", "optimal"):
        assert f"| `{alg}` |" in text
    gap = row["thetastar"]["gap_pct"][0]
    assert gap >= -1e-6  # Theta* cannot beat the reference by more than its refinement's slack
    assert f"| {gap:.2f} |" in text  # the median gap of one pair is that pair's gap
    assert "| reference |" in text
    assert json.loads(js.read_text())["fine_maps"] == doc["fine_maps"]


def _entry(times, costs, solved, runs=3, limit=None):
    e = {"median_s": sum(times) / len(times), "max_s": max(times), "pair_median_s": times,
         "pair_cost_s": costs, "runs_per_pair": runs, "pair_solved": solved}
    if limit:
        e["time_limit_s"] = limit
    return e


def test_a_sampling_planners_misses_are_named():
    section = {"clearance_m": 0.25, "pairs": 2, "seeds": 3, "once": ["optimal"],
               "m": {"size": [10, 20], "cell_size_m": 0.05,
                     "optimal": _entry([0.5, 0.7], [10.0, 20.0], [1, 1], runs=1),
                     "rrt": {**_entry([4.0, 12.0], [11.0, None], [2, 0], limit=10.0),
                             "gap_pct": [10.0, None], "median_gap_pct": 10.0, "max_gap_pct": 10.0}}}
    text = markdown({"fine_maps": section})
    assert "`rrt` (missed 4 of 6 within its 10 s) (over its 10 s budget on 1 of 2 pairs)" in text
    assert "| 2/6 |" in text and "10.00 / –" in text and "| 8.00 s | 12.00 s |" in text
    assert "| 600 ms | 700 ms | 2/2 |" in text


def _report():
    spec = importlib.util.spec_from_file_location("fine_maps_report", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("bad", ["[]", "{}", '{"fine_maps": {"clearance_m": 0.25}}', "not json",
                                 '{"clearance_m": 0.25, "m": {"size": [1, 1], "cell_size_m": 1}}'])
def test_bad_input_is_one_line_and_nothing_is_written(tmp_path, capsys, bad):
    src = tmp_path / "in.json"
    src.write_text(bad)
    out = tmp_path / "out"
    assert _report().main([str(src), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"fine_maps_report: {src}: ")
    assert not out.exists()


def test_the_checker_names_what_is_missing():
    astar = {"median_s": 1.0, "max_s": 1.0, "pair_median_s": [1.0]}
    row = {"size": [1, 1], "cell_size_m": 1.0, "astar": astar}
    with pytest.raises(FineMapsError, match="map 'm', planner 'astar': no pair_cost_s"):
        markdown({"clearance_m": 0.25, "m": row})


def test_runs_over_other_maps_merge_and_clashes_are_refused(tmp_path):
    base = {"clearance_m": 0.25, "pairs": 1, "seeds": 1, "once": []}
    row = {"size": [2, 2], "cell_size_m": 0.05, "astar": _entry([0.1], [1.0], [1], runs=1)}
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text(json.dumps({"fine_maps": {**base, "nav2_depot": row}}))
    b.write_text(json.dumps({"fine_maps": {**base, "aws_0.05": row}}))
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    run = lambda *files: subprocess.run(  # noqa: E731
        [sys.executable, str(SCRIPT), *map(str, files), "--out", str(tmp_path / "out")],
        env=env, capture_output=True, text=True, timeout=60)
    assert run(a, b).returncode == 0
    text = (tmp_path / "out" / "fine_maps.md").read_text()
    assert "## Nav2 depot, 0.05 m" in text and "## aws small warehouse, 0.05 m" in text
    clash = run(a, a)
    assert clash.returncode == 2 and "more than one input" in clash.stderr
    b.write_text(json.dumps({"fine_maps": {**base, "pairs": 4, "aws_0.05": row}}))
    other = run(a, b)
    assert other.returncode == 2 and "input 2 has pairs 4, the first 1" in other.stderr
