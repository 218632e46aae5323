from collections import Counter

import numpy as np
import pytest
import rerun as rr
import rerun.chunk as rc

from controller.timing import parameterise
from planner.problem import Path
from sim.execute import execute
from sim.recording import TIMELINE, write_recording
from worlds.grid import Grid

BLOCKED = np.zeros((8, 8), bool)
BLOCKED[2:6, 3] = True
BLOCKED[2:6, 5] = True
GRID = Grid(BLOCKED)
PATH = Path(np.array([[0.5, 0.5], [6.5, 0.5], [6.5, 6.5], [1.5, 6.5]]))


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    tr = parameterise(PATH)
    ex = execute(GRID, tr)
    path = write_recording(tmp_path_factory.mktemp("rrd") / "sub" / "run.rrd", GRID, tr, ex)
    rr.disconnect()  # rows are only complete in the file once every stream is closed
    return tr, ex, path


def rows_by_entity(path):
    reader = rc.RrdReader(str(path))
    rows = Counter()
    timelines = {}
    static = {}
    for chunk in reader.stream().to_chunks():
        rows[chunk.entity_path] += chunk.num_rows
        timelines.setdefault(chunk.entity_path, set()).update(chunk.timeline_names)
        static[chunk.entity_path] = chunk.is_static
    return reader, rows, timelines, static


def test_file_has_entities_timeline_and_row_counts(recorded):
    tr, ex, path = recorded
    assert path.exists() and path.stat().st_size > 0
    _, rows, timelines, static = rows_by_entity(path)
    ticks = len(ex.samples["t_s"])
    for entity in ("/world/shelves", "/world/walls", "/world/path", "/world/path/nodes", "/world/robot/body"):
        assert static[entity] and rows[entity] == 1
    for entity in (
        "/world/robot",
        "/world/reference",
        "/plots/speed/v_cmd",
        "/plots/speed/v_ref",
        "/plots/turn/omega_cmd",
        "/plots/turn/omega_ref",
        "/plots/wheels/left",
        "/plots/wheels/right",
        "/plots/cross_track",
    ):
        assert rows[entity] == ticks, entity
        assert TIMELINE in timelines[entity]
    assert rows["/plots/node_time/predicted"] == rows["/plots/node_time/simulated"] == PATH.nodes
    assert rows["/events"] == PATH.nodes + 1  # one per node and the summary
    assert rows["/world/trail"] >= ex.simulated_s * 2 - 1


def test_robot_transforms_match_the_run(recorded):
    _, ex, path = recorded
    reader = rc.RrdReader(str(path))
    for chunk in reader.stream().to_chunks():
        if chunk.entity_path == "/world/robot":
            batch = chunk.to_record_batch()
            names = batch.schema.names
            col = next(n for n in names if "translation" in n.lower())
            xyz = np.array(batch.column(col).to_pylist()).reshape(-1, 3)
            assert np.allclose(xyz[:, 0], ex.samples["x_m"][: len(xyz)], atol=1e-5)
            tcol = next(n for n in names if n == TIMELINE or n.endswith(TIMELINE))
            assert batch.column(tcol).null_count == 0
            break
    else:
        pytest.fail("no /world/robot chunk")


def test_blueprint_is_in_the_file(recorded):
    _, _, path = recorded
    reader = rc.RrdReader(str(path))
    (bp,) = reader.blueprints()
    entities = {c.entity_path for c in reader.stream(store=bp).to_chunks()}
    views = {e for e in entities if e.startswith("/view/") and e.count("/") == 2}
    assert len(views) == 7  # 3-D view, five time series, the event log
    assert "/viewport" in entities
