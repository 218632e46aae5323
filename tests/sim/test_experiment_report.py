"""The report: Table 6 numbers match the rows, statistics are scipy's, files are written."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from scipy.stats import ranksums

from sim.cli import main
from sim.experiment import ExperimentSpec, read_rows, run_experiment
from sim.experiment_report import build_report


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    out = tmp_path_factory.mktemp("exp") / "r.jsonl"
    spec = ExperimentSpec(("map1",), ("apso", "rrt", "thetastar", "optimal"), tuple(range(4)), 0.25)
    run_experiment(spec, out, workers=2)
    return out


def test_table6_means_gaps_and_wilcoxon_match_the_rows(results, tmp_path):
    rep = build_report(results, tmp_path)
    rows = read_rows(results)
    t = {(e["world"], e["algorithm"]): e for e in rep.table6}
    rrt = [r["metrics"] for r in rows if r["algorithm"] == "rrt"]
    assert t[("map1", "rrt")]["length_m_mean"] == pytest.approx(np.mean([m["length_m"] for m in rrt]))
    opt = np.median([r["metrics"]["motion_time_s"] for r in rows if r["algorithm"] == "optimal"])
    med = np.median([m["motion_time_s"] for m in rrt])
    assert t[("map1", "rrt")]["gap_to_optimum_median_pct"] == pytest.approx(100 * (med - opt) / opt)
    assert t[("map1", "optimal")]["gap_to_optimum_median_pct"] == pytest.approx(0.0)
    p = {(x["metric"], x["versus"]): x["p_value"] for x in rep.table7}
    apso = [r["metrics"]["length_m"] for r in rows if r["algorithm"] == "apso"]
    assert p[("length_m", "rrt")] == pytest.approx(ranksums(apso, [m["length_m"] for m in rrt]).pvalue)
    ranks = rep.friedman["mean_rank"]
    assert sum(ranks.values()) == pytest.approx(sum(range(1, 5)))  # ranks 1..4 per block
    assert ranks["optimal"] <= ranks["rrt"]
    files = ("markdown", "csv_table6", "csv_wilcoxon", "csv_friedman", "paths_map1", "motion_time_boxplot")
    for key in files:
        assert os.path.getsize(rep.outputs[key]) > 0
    assert (tmp_path / "paths_map1.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = (tmp_path / "table6.md").read_text()
    assert "Table 6" in md and "Table 7" in md and "Friedman" in md


def test_cli_report_prints_one_json_object(results, tmp_path, capsys):
    assert main(["experiment", "report", str(results), "--report", str(tmp_path), "--no-figures",
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["report"]["validity"]["valid"] == doc["report"]["validity"]["found"] == 16
    assert not (tmp_path / "paths_map1.png").exists()


def test_cli_errors_are_one_line(tmp_path, capsys):
    assert main(["experiment", "--worlds", "map1", "--algorithms", "nosuch", "--seeds", "1",
                 "--out", str(tmp_path / "x.jsonl")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nosuch" in err[0]
