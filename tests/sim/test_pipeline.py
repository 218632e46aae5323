"""run_path: the `execution` report for good and failed runs, and the recording path checked first."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path as FsPath

import numpy as np
import pytest

from planner.problem import Path
from sim.execute import ExecutionConfig
from sim.pipeline import run_path
from sim.recording import RecordingPathError
from sim.run_report import CONTRACT_KEYS, execution_text
from worlds.grid import Grid

BLOCKED = np.zeros((8, 8), bool)
BLOCKED[2:6, 3] = True
GRID = Grid(BLOCKED)
GOOD = Path(np.array([[0.5, 0.5], [6.5, 0.5], [6.5, 6.5]]))
ROOT = FsPath(__file__).resolve().parents[2]
THROUGH = Path(np.array([[0.5, 4.0], [6.5, 4.0]]))  # through the shelf column at x = 3..4


def test_report_of_a_good_run(tmp_path):
    result = run_path(GRID, GOOD, rrd=tmp_path / "good.rrd", clearance_m=0.25, properties={"world": "t"})
    e = result.report
    assert list(e)[: len(CONTRACT_KEYS)] == list(CONTRACT_KEYS)
    assert list(e)[len(CONTRACT_KEYS) : len(CONTRACT_KEYS) + 3] == ["status", "finished", "message"]
    assert result.ok and e["status"] == "ok" and e["finished"] and e["first_contact"] is None
    assert e["predicted_trajectory_s"] <= e["simulated_s"] <= 1.005 * e["predicted_trajectory_s"]
    eta = e["eta_max_error_s"]
    assert eta["trajectory"] <= e["simulated_s"] - e["predicted_trajectory_s"] + 1e-9
    # Eq. 33 misses the acceleration overheads, Nav2's distance / speed even more
    overhead = e["predicted_trajectory_s"] - e["predicted_eq33_s"]
    assert eta["eq33"] == pytest.approx(overhead, abs=0.02)
    assert eta["nav2"] > eta["eq33"]
    split = e["eq33_split_s"]
    assert sum(split.values()) == pytest.approx(e["predicted_eq33_s"])
    json.dumps(e, allow_nan=False)  # what the CLI prints
    assert e["rrd"] == str(tmp_path / "good.rrd") and (tmp_path / "good.rrd").stat().st_size > 0
    assert "status: ok" in execution_text(e) and "remaining-time error" in execution_text(e)


def test_a_failed_run_still_reports(tmp_path):
    result = run_path(GRID, THROUGH, config=ExecutionConfig(time_limit_s=5.0), rrd=tmp_path / "bad.rrd")
    e = result.report
    assert not result.ok and e["status"] == "collision" and not e["finished"]
    assert e["stop"]["kind"] == "drive" and e["stop"]["node"] == 1
    assert e["stop"]["x_m"] == pytest.approx(3.0 - 0.19, abs=0.005)  # held at the shelf face
    assert e["first_contact"]["point"][0] == pytest.approx(3.0, abs=0.002)
    assert e["node_arrival_simulated_s"] == [0.0, None]
    assert e["eta_max_error_s"]["trajectory"] is None
    assert "did not finish" in e["message"]
    json.dumps(e, allow_nan=False)
    text = execution_text(e)
    assert text.splitlines()[0].startswith("  status: collision - robot did not finish")
    assert (tmp_path / "bad.rrd").stat().st_size > 0  # the failure is recorded too


def test_unwritable_recording_fails_before_the_run(tmp_path):
    (tmp_path / "file").write_text("")
    with pytest.raises(RecordingPathError, match="file/run.rrd"):
        # a long time limit: were the run executed first, this would take minutes
        run_path(GRID, THROUGH, config=ExecutionConfig(time_limit_s=1e4), rrd=tmp_path / "file" / "run.rrd")


# A fresh process (rerun not loaded): run_path forks the recording writer, which imports rerun;
# one run per recording path given (the parent stays without rerun, so each one forks).
FORKED_RUN = """
import json, sys
import numpy as np
from planner.problem import Path
from sim.outfile import RecordingPathError
from sim.pipeline import run_path
from worlds.grid import Grid
blocked = np.zeros((8, 8), bool)
blocked[2:6, 3] = True
path = Path(np.array([[0.5, 0.5], [6.5, 0.5], [6.5, 6.5]]))
CLOCKED = ("build_time_s", "cpu_time_s", "real_time_factor")  # the machine's clocks, not the run
runs = []
for rrd in sys.argv[1:]:
    try:
        report = run_path(Grid(blocked), path, rrd=rrd, recording_id="same", fork_recording=True).report
        runs.append({k: v for k, v in report.items() if "wall" not in k and k not in CLOCKED})
    except RecordingPathError as exc:
        runs.append({"error": str(exc)})
print(json.dumps({"runs": runs, "rerun_loaded": "rerun" in sys.modules}))
"""


def _rows(path) -> dict[str, list[str]]:
    """Every entity's rows in the file (row ids aside), sorted: the recording's content."""
    import pyarrow as pa
    import rerun.chunk as rc

    rows: dict[str, list[str]] = {}
    for chunk in rc.RrdReader(str(path)).stream().to_chunks():
        batch = chunk.to_record_batch()
        names = [n for n in batch.schema.names if "rowid" not in n.lower().replace("_", "")]
        table = pa.Table.from_batches([batch]).select(names)
        for k, field in enumerate(table.schema):  # nanoseconds as integers, exactly
            if pa.types.is_duration(field.type) or pa.types.is_timestamp(field.type):
                table = table.set_column(k, field.name, table.column(k).cast(pa.int64()))
        rows.setdefault(chunk.entity_path, []).extend(
            json.dumps(r, sort_keys=True, default=str) for r in table.to_pylist()
        )
    return {e: sorted(v) for e, v in rows.items()}


@pytest.mark.skipif(not hasattr(os, "fork"), reason="no os.fork: the recording is written in process")
def test_the_forked_recording_writer_writes_what_the_process_would(tmp_path):
    """Issue 17: `apso run` writes its recording in a forked copy that imported rerun during the
    run; the file's content and the report equal those of the same run written in process, and a
    write that fails in the copy is the same one error naming the file."""
    paths = [str(tmp_path / "forked.rrd")] + (["/dev/full"] if os.path.exists("/dev/full") else [])
    done = subprocess.run(
        [sys.executable, "-c", FORKED_RUN, *paths], capture_output=True, text=True, timeout=300,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert done.returncode == 0, done.stderr[-2000:]
    out = json.loads(done.stdout)
    assert not out["rerun_loaded"]  # the parent never imported rerun: the copy wrote the file
    here = run_path(GRID, GOOD, rrd=tmp_path / "here.rrd", recording_id="same").report  # rerun is loaded
    clocked = ("build_time_s", "cpu_time_s", "real_time_factor")
    expected = {k: v for k, v in here.items() if "wall" not in k and k not in clocked}
    expected["rrd"] = paths[0]
    assert out["runs"][0] == json.loads(json.dumps(expected))
    a, b = _rows(tmp_path / "forked.rrd"), _rows(tmp_path / "here.rrd")
    assert len(a) > 30 and a.keys() == b.keys()
    for entity in a:
        assert a[entity] == b[entity], entity
    if len(paths) > 1:
        assert out["runs"][1]["error"].startswith("cannot write the recording '/dev/full'")
