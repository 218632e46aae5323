"""The .rrd file read back with rerun's own reader (rerun.chunk.RrdReader): what a reviewer gets."""

from __future__ import annotations

import os
from collections import Counter

import numpy as np
import pyarrow as pa
import pytest
import rerun as rr
import rerun.chunk as rc

from controller.timing import parameterise
from planner.problem import Path
from sim.execute import ExecutionConfig, execute
from sim.recording import NODE_TIMELINE, TIMELINE, RecordingPathError, check_writable, write_recording
from sim.run_report import execution_report
from sim.world import shelf_boxes
from worlds.grid import Grid

BLOCKED = np.zeros((8, 8), bool)
BLOCKED[2:6, 3] = True
BLOCKED[2:6, 5] = True
ORIGIN = (10.0, -5.0)  # a ROS-style map origin: everything in the file is offset by it
GRID = Grid(BLOCKED, origin_m=ORIGIN)
PATH = Path(np.array([[0.5, 0.5], [6.5, 0.5], [6.5, 6.5], [1.5, 6.5]]))
PROPERTIES = {"world": "test8x8", "algorithm": "manual", "seed": 3, "objective": "eq33"}


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    tr = parameterise(PATH)
    ex = execute(GRID, tr)
    report = execution_report(tr, ex, None, ExecutionConfig())
    path = tmp_path_factory.mktemp("rrd") / "sub" / "run.rrd"
    write_recording(path, GRID, tr, ex, clearance_m=0.25, properties=PROPERTIES, report=report)
    rr.disconnect()  # rows are only complete in the file once every stream is closed
    return tr, ex, report, path


def chunks(path):
    return rc.RrdReader(str(path)).stream().to_chunks()


def table(path, entity, needs: str | None = None) -> pa.Table:
    """The rows of one entity (those with column `needs`), as one arrow table (the reader's batches)."""
    batches = [c.to_record_batch() for c in chunks(path) if c.entity_path == entity]
    batches = [b for b in batches if needs is None or needs in b.schema.names]
    assert batches, f"no {entity} in the file"
    tables = [pa.Table.from_batches([b]) for b in batches]
    return pa.concat_tables(tables, promote_options="default").combine_chunks()  # (columns may differ)


def column(tab: pa.Table, name: str) -> np.ndarray:
    col = tab.column(name)
    if pa.types.is_duration(col.type):
        return col.cast(pa.int64()).to_numpy() / 1e9  # [s]
    values = col.to_pylist()
    return np.array([v[0] if isinstance(v, list) and len(v) == 1 else v for v in values])


def test_entities_timelines_and_row_counts(recorded):
    tr, ex, _, path = recorded
    rows, timelines, static = Counter(), {}, {}  # rows on the timelines; entities with static data
    for c in chunks(path):
        if c.is_static:
            static[c.entity_path] = True
        else:
            rows[c.entity_path] += c.num_rows
        timelines.setdefault(c.entity_path, set()).update(c.timeline_names)
    ticks = len(ex.samples["t_s"])
    for entity in ("/world", "/world/shelves", "/world/walls", "/world/path", "/summary", "/top/y_up/band"):
        assert static[entity], entity
    for entity in (
        "/world/robot",
        "/world/reference",
        "/top/y_up/robot",
        "/plots/speed/v_ref",
        "/plots/error/position",
        "/plots/error/cross_track",
        "/plots/eta/trajectory",
        "/plots/eta/eq33",
        "/plots/eta/nav2",
        "/plots/eta/actual",
    ):
        assert rows[entity] == ticks and timelines[entity] == {TIMELINE}, entity
    for entity in ("/nodes/lag/trajectory", "/nodes/lag/eq33", "/nodes/eq33/length", "/nodes/overhead/turns"):
        assert rows[entity] == PATH.nodes and timelines[entity] == {NODE_TIMELINE, TIMELINE}, entity
    assert rows["/events"] == PATH.nodes + 1  # one per node and the summary line
    # nothing anywhere on the wall-clock timelines
    assert not set().union(*timelines.values()) & {"log_time", "log_tick"}


def test_view_coordinates_and_map_frame(recorded):
    tr, ex, _, path = recorded
    (xyz,) = column(table(path, "/world"), "ViewCoordinates:xyz")
    assert list(xyz) == list(rr.components.ViewCoordinates.RIGHT_HAND_Z_UP.as_arrow_array().to_pylist()[0])
    shift = np.array([*ORIGIN, 0.0])
    robot = np.stack(column(table(path, "/world/robot"), "Transform3D:translation"))
    assert np.allclose(robot[:, :2], np.column_stack([ex.samples["x_m"], ex.samples["y_m"]]) + ORIGIN)
    (centres,) = table(path, "/world/shelves").column("Boxes3D:centers").to_pylist()
    assert np.allclose(centres, np.array([b.centre for b in shelf_boxes(GRID)]) + shift)
    (strips,) = table(path, "/world/path").column("LineStrips3D:strips").to_pylist()
    assert np.allclose(np.array(strips[0])[:, :2], PATH.waypoints + ORIGIN)
    placement = table(path, "/top/y_up/occupancy", needs="Transform3D:translation")
    (translation,) = column(placement, "Transform3D:translation")
    assert np.allclose(translation[:2], ORIGIN)


def test_largest_deviation_and_times_read_back(recorded):
    """A reviewer's two questions, answered from the file alone."""
    tr, ex, report, path = recorded
    err = table(path, "/plots/error/position")
    t, e = column(err, TIMELINE), column(err, "Scalars:scalars")
    k = int(np.argmax(e))
    robot = table(path, "/world/robot")
    place = np.stack(column(robot, "Transform3D:translation"))[np.searchsorted(column(robot, TIMELINE), t[k])]
    # ... agrees with the run itself
    dev = np.hypot(ex.samples["x_m"] - ex.samples["ref_x_m"], ex.samples["y_m"] - ex.samples["ref_y_m"])
    j = dev.argmax()
    assert e[k] == pytest.approx(dev.max(), rel=1e-6) and t[k] == pytest.approx(ex.samples["t_s"][j])
    expected = [ex.samples["x_m"][j] + ORIGIN[0], ex.samples["y_m"][j] + ORIGIN[1]]
    assert place[:2] == pytest.approx(expected, abs=1e-5)
    (summary,) = column(table(path, "/summary"), "TextDocument:text")
    assert f"{1000 * dev.max():.2f} mm at t = {t[k]:.3f} s" in summary
    # Eq. 33 vs simulated, and the split that explains the difference
    times = table(path, "/__properties/times")
    get = {name: column(times, name)[0] for name in times.column_names if name != "rerun.controls.RowId"}
    assert get["eq33_s"] == pytest.approx(report["predicted_eq33_s"])
    assert get["trajectory_s"] == pytest.approx(report["predicted_trajectory_s"])
    assert get["simulated_s"] == pytest.approx(report["simulated_s"]) and get["status"] == "ok"
    parts = get["eq33_length_s"] + get["eq33_pauses_s"] + get["eq33_turning_s"]
    assert parts == pytest.approx(get["eq33_s"])
    assert parts + get["overhead_drives_s"] + get["overhead_turns_s"] == pytest.approx(get["trajectory_s"])
    assert f"| **simulated** (PyBullet) | **{ex.simulated_s:.3f}**" in summary


def test_per_node_series_are_on_the_node_timeline(recorded):
    tr, ex, _, path = recorded
    lag = table(path, "/nodes/lag/trajectory", needs="Scalars:scalars")
    assert list(column(lag, NODE_TIMELINE)) == list(range(1, PATH.nodes + 1))
    assert np.allclose(column(lag, TIMELINE), ex.node_arrival_s)  # placed at the simulated arrival
    assert np.allclose(column(lag, "Scalars:scalars"), ex.node_arrival_s - tr.node_arrival_s)
    eq33 = table(path, "/nodes/arrival/eq33", needs="Scalars:scalars")
    # node k by Eq. 33: the drives before it at v_m, k pauses, the turns before it at v_i
    lim = tr.limits
    lengths = np.concatenate([[0.0], np.cumsum(PATH.segment_lengths_m)])
    turns = np.concatenate([[0.0, 0.0], np.cumsum(np.abs(PATH.turns_rad))])
    expected = lengths / lim.v_m_mps + np.arange(PATH.nodes) * lim.t_p_s + turns / lim.v_i_radps
    assert np.allclose(column(eq33, "Scalars:scalars"), expected)


def test_properties_carry_the_run_parameters_and_provenance(recorded):
    tr, _, _, path = recorded
    run = table(path, "/__properties/run")
    assert column(run, "world")[0] == "test8x8" and column(run, "seed")[0] == 3
    assert column(run, "clearance_m")[0] == 0.25 and column(run, "nodes")[0] == PATH.nodes
    limits = table(path, "/__properties/limits")
    assert column(limits, "a_max_mps2")[0] == tr.limits.a_max_mps2
    software = table(path, "/__properties/software")
    assert column(software, "version.rerun-sdk")[0] == rr.__version__
    assert "git_commit" in software.column_names


def test_blueprint_is_in_the_file(recorded):
    _, _, _, path = recorded
    reader = rc.RrdReader(str(path))
    (bp,) = reader.blueprints()
    classes = Counter()
    for c in reader.stream(store=bp).to_chunks():
        if c.entity_path.startswith("/view/") and c.entity_path.count("/") == 2:
            batch = c.to_record_batch()
            name = next(n for n in batch.schema.names if n.endswith("class_identifier"))
            classes[batch.column(name).to_pylist()[0][0]] += 1
    assert classes == {
        "3D": 1, "2D": 1, "TextDocument": 1, "TimeSeries": 8, "TextLog": 1,
    }


def test_a_failed_run_is_recorded_with_its_cause(tmp_path):
    through = Path(np.array([[0.5, 3.5], [6.5, 3.5]]))  # through both shelf columns
    tr = parameterise(through)
    ex = execute(GRID, tr, ExecutionConfig(time_limit_s=6.0))
    assert ex.status == "collision" and not ex.finished
    path = write_recording(tmp_path / "fail.rrd", GRID, tr, ex)
    rr.disconnect()
    names = {c.entity_path for c in chunks(path)}
    assert "/plots/eta/actual" not in names  # never ended: no actual remaining time
    levels = column(table(path, "/events"), "TextLog:level")
    assert "ERROR" in list(levels)
    (summary,) = column(table(path, "/summary"), "TextDocument:text")
    assert summary.startswith("# run: collision") and "did not finish" in summary


@pytest.mark.parametrize("case", ["parent_is_a_file", "is_a_directory", "proc", "read_only_dir", "fifo"])
def test_unwritable_recording_path_is_one_clear_error(tmp_path, case, capfd):
    if case == "fifo":  # nothing reads it: an error before the run, not a hang
        if not hasattr(os, "mkfifo"):
            pytest.skip("no FIFOs here")
        bad = tmp_path / "run.rrd"
        os.mkfifo(bad)
    elif case == "parent_is_a_file":
        (tmp_path / "plain").write_text("x")
        bad = tmp_path / "plain" / "run.rrd"
    elif case == "is_a_directory":
        bad = tmp_path
    elif case == "proc":
        bad = "/proc/apso-run.rrd"
    else:
        if os.geteuid() == 0:
            pytest.skip("root writes into read-only directories")
        ro = tmp_path / "ro"
        ro.mkdir(mode=0o555)
        bad = ro / "run.rrd"
    tr = parameterise(PATH)
    with pytest.raises(RecordingPathError, match="cannot write the recording") as info:
        check_writable(bad)
    assert str(bad) in str(info.value)
    ex = execute(GRID, tr, ExecutionConfig(time_limit_s=0.5))
    with pytest.raises(RecordingPathError):
        write_recording(bad, GRID, tr, ex)
    rr.disconnect()
    out, err = capfd.readouterr()
    assert out == "" and err == ""  # rerun never got to print its own warning


def test_recording_answers_the_first_hour_questions(recorded):
    """Issue 20: one finish time, the settle times, distinct remaining-time colours with Nav2's
    rule clipped and labelled, and a 3-D eye above the map at an angle."""
    from controller.tracking import Tolerances
    from sim.recording import ETA_STYLE, NAV2_CLIP_ENTITY
    from sim.settle import node_settle_s

    tr, ex, report, path = recorded
    (summary,) = column(table(path, "/summary"), "TextDocument:text")
    assert f"finished at {ex.simulated_s:.3f} s" in summary
    assert ex.stop.sim_time_s != pytest.approx(ex.simulated_s, abs=5e-4)  # the last tick is later ...
    assert f"{ex.stop.sim_time_s:.3f} s" not in summary  # ... and is not quoted as a second finish
    assert "Nav2's rule" in summary and "explodes" in summary
    settled = table(path, "/nodes/arrival/settled", needs="Scalars:scalars")
    expected = node_settle_s(tr, ex.samples, Tolerances())
    assert np.allclose(column(settled, "Scalars:scalars"), expected)
    assert np.allclose(expected, report["node_settle_simulated_s"])
    colours = {}
    for entity in [*ETA_STYLE, NAV2_CLIP_ENTITY]:
        style = table(path, "/" + entity, needs="SeriesLines:colors")
        colours[entity] = column(style, "SeriesLines:colors")[0]
        assert column(style, "SeriesLines:names")[0], entity
    shown = [colours[e] for e in ("plots/eta/actual", "plots/eta/trajectory", "plots/eta/eq33")]
    shown.append(colours[NAV2_CLIP_ENTITY])
    assert len(set(shown)) == 4
    raw = column(table(path, "/plots/eta/nav2", needs="Scalars:scalars"), "Scalars:scalars")
    clipped = column(table(path, "/" + NAV2_CLIP_ENTITY, needs="Scalars:scalars"), "Scalars:scalars")
    duration = max(ex.simulated_s, tr.duration_s)
    assert raw.max() > 10 * duration and clipped.max() <= 1.2 * duration + 1e-9
    (name,) = column(table(path, "/" + NAV2_CLIP_ENTITY, needs="SeriesLines:names"), "SeriesLines:names")
    assert "clipped" in name
    bp = rc.RrdReader(str(path)).blueprints()[0]
    eyes = [c.to_record_batch() for c in rc.RrdReader(str(path)).stream(store=bp).to_chunks()]
    eyes = [b for b in eyes if any(n.endswith("EyeControls3D:position") for n in b.schema.names)]
    assert eyes, "no 3-D eye in the blueprint"
    batch = eyes[0]
    pos = batch.column(next(n for n in batch.schema.names if n.endswith(":position"))).to_pylist()[0][0]
    target = batch.column(next(n for n in batch.schema.names if n.endswith(":look_target"))).to_pylist()[0][0]
    (x0, y0), (w, h) = GRID.origin_m, GRID.size_m
    assert x0 < target[0] < x0 + w and y0 < target[1] < y0 + h and target[2] == 0.0
    dz = pos[2] - target[2]
    horizontal = np.hypot(pos[0] - target[0], pos[1] - target[1])
    assert 35 < np.degrees(np.arctan2(dz, horizontal)) < 75  # from above, at an angle


RECORD_IN_A_FRESH_PROCESS = """
import sys
import numpy as np
from controller.timing import parameterise
from planner.problem import Path
from sim.execute import execute
from sim.recording import write_recording
from worlds.grid import Grid
blocked = np.zeros((6, 6), bool)
blocked[1:4, 2] = True
grid = Grid(blocked)
tr = parameterise(Path(np.array([[0.5, 0.5], [4.5, 0.5], [4.5, 4.5]])))
write_recording(sys.argv[1], grid, tr, execute(grid, tr), clearance_m=0.25)
print("pandas" in sys.modules)
import pyarrow as pa
print(type(pa.array([1.0, 2.0]).to_pandas()).__name__)  # explicit pandas use still works
"""


def test_a_recording_never_imports_pandas(tmp_path):
    """pyarrow's probe for pandas (0.3 s, 45 MB) is kept out of a recording; a later explicit
    `to_pandas` still imports pandas, and the file reads back."""
    import subprocess
    import sys

    out = tmp_path / "fresh.rrd"
    done = subprocess.run([sys.executable, "-c", RECORD_IN_A_FRESH_PROCESS, str(out)],
                          capture_output=True, text=True, timeout=300, check=True)
    assert done.stdout.split() == ["False", "Series"]
    assert any(c.entity_path == "/world/shelves" for c in chunks(out))
