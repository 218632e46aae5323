"""scripts/pso_study.py: the --quick smoke run writes every table, figure and report."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "pso_study.py"


def run_script(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, str(SCRIPT), *args], capture_output=True, text=True, env=env, cwd=ROOT, timeout=300
    )


def final_values(path: Path) -> dict:
    with path.open() as fh:
        return {
            (r["variant"], r["function"], r["algorithm"], r["run"]): float(r["best_f"])
            for r in csv.DictReader(fh)
        }


def test_help():
    done = run_script("--help")
    assert done.returncode == 0
    for flag in ("--runs", "--seed", "--functions", "--algorithms", "--out", "--quick", "--budget"):
        assert flag in done.stdout


def test_quick_run_writes_its_files_and_a_subset_reproduces_them(tmp_path):
    out = tmp_path / "full"
    done = run_script("--quick", "--seed", "3", "--out", str(out))
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary["runs"] == 2 and summary["budget_evaluations"] == 200
    names = {Path(f).name for f in summary["files"]}
    assert names == {
        "pso_study.md",
        "pso_study_runs.csv",
        "pso_study_table3.csv",
        "pso_study_table4.csv",
        "pso_study_table5.csv",
        "pso_study_shifts.csv",
        "pso_study_fig7_unshifted.png",
        "pso_study_fig7_shifted.png",
    }
    for name in names:
        assert (out / name).stat().st_size > 0
    for v in ("unshifted", "shifted"):
        assert (out / f"pso_study_fig7_{v}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    values = final_values(out / "pso_study_runs.csv")
    # variants x functions x (algorithms + equal-iterations OBLPSO) x runs, + translated OBLPSO and PSO
    assert len(values) == 2 * 2 * (8 + 1) * 2 + 2 * 2 * 2
    with (out / "pso_study_runs.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert {int(r["evaluations"]) for r in rows if not r["algorithm"].startswith("OBLPSO")} == {200}
    # the equal-iterations supplement runs OBLPSO for PSO's 3 iterations: 50 + 3 * 101 evaluations
    assert {(r["iterations"], r["evaluations"]) for r in rows if r["algorithm"] == "OBLPSO-eqiter"} == {
        ("3", "353")
    }
    with (out / "pso_study_table4.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2 * 2 * 7 and {r["sign"] for r in rows} <= {"+", "-", "="}
    assert all(0.0 <= float(r["p"]) <= 1.0 for r in rows)
    with (out / "pso_study_table5.csv").open() as fh:
        ranks = [float(r["mean_rank"]) for r in csv.DictReader(fh)]
    assert sum(ranks) == 2 * sum(range(1, 9))  # each variant's mean ranks sum to 1 + ... + 8
    with (out / "pso_study_shifts.csv").open() as fh:
        shifts = {r["function"]: [float(s) for s in r["shift"].split()] for r in csv.DictReader(fh)}
    assert len(shifts["f1"]) == 30 and len(shifts["f12"]) == 2 and any(shifts["f1"])
    report = (out / "pso_study.md").read_text()
    for text in (
        "Table 3 (unshifted)",
        "Table 3 (shifted)",
        "Friedman",
        "Wilcoxon",
        "f1 shifted",
        "mealpy 3.0",
        "Shift sensitivity",
        "as many iterations as PSO",
    ):
        assert text in report
    # moving the coordinates changes nothing for basic PSO (same seeds), but does for OBLPSO's Eq. 16
    for f in ("f1", "f12"):
        for r in ("0", "1"):
            assert values[("translated", f, "PSO", r)] == pytest.approx(
                values[("unshifted", f, "PSO", r)], rel=1e-6
            )
    assert values[("translated", "f1", "OBLPSO", "0")] != values[("unshifted", "f1", "OBLPSO", "0")]
    # the shifted variant really is shifted: values differ from the unshifted ones
    assert values[("shifted", "f1", "OBLPSO", "0")] != values[("unshifted", "f1", "OBLPSO", "0")]

    # a subset on one worker reproduces the same runs: seeds depend on (variant, f, algorithm, run) only
    sub = tmp_path / "subset"
    done = run_script(
        "--quick", "--seed", "3", "--algorithms", "OBLPSO,PSO,GWO", "--workers", "1", "--out", str(sub)
    )
    assert done.returncode == 0, done.stderr
    again = final_values(sub / "pso_study_runs.csv")
    assert len(again) == 2 * 2 * (3 + 1) * 2 + 2 * 2 * 2
    assert all(again[k] == values[k] for k in again)


def test_bad_arguments_fail_with_one_clear_message(tmp_path):
    done = run_script("--quick", "--algorithms", "OBLPSO,SSO", "--out", str(tmp_path))
    assert done.returncode != 0 and "SSO" in done.stderr
    done = run_script("--quick", "--runs", "1", "--out", str(tmp_path))
    assert done.returncode != 0 and "--runs" in done.stderr
    done = run_script("--quick", "--functions", "f1,f99", "--out", str(tmp_path))
    assert done.returncode != 0 and "f99" in done.stderr and "Traceback" not in done.stderr
