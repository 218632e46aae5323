"""Write a run to a rerun `.rrd` file, headless: no viewer, no network.

Everything is in the map frame: the grid's `origin_m` (a ROS map's origin; (0, 0) for MovingAI
and the paper maps) is added to every position logged. What never changes is static; the rest
lives on the `sim_time` timeline (seconds of simulated time), the per-node series also on the
`node` timeline (node index 1..n). Nothing is on the wall-clock `log_time`/`log_tick` timelines.

    /__properties/run, limits, times, software   recording properties: the run's parameters,
                                                 the robot limits, Eq. 33 vs trajectory vs
                                                 simulated times, package versions, git commit
    summary                           TextDocument (markdown), static: the time budget and where
                                      the robot deviated most
    world                             ViewCoordinates RIGHT_HAND_Z_UP, static
    world/shelves, world/walls        Boxes3D, static          the extruded warehouse
    world/path, world/path/nodes      LineStrips3D / Points3D, static: the path, nodes 1..n
    world/reference                   Points3D, per tick       the tracker's reference position
    world/robot                       Transform3D, per tick    the measured base pose
    world/robot/body, heading         Cylinders3D / Arrows3D, static, in the robot frame
    world/trail                       LineStrips3D, 2 Hz       where the robot has been
    top/y_up                          Transform3D, static      flips y, so the 2-D view has y up
    top/y_up/occupancy                Image + its placement    blocked cells (dark), one pixel each
    top/y_up/band                     Boxes2D, static          outline of the blocked cells grown by
                                                               the clearance (and the border band)
    top/y_up/path, nodes, robot       the path, its nodes, the robot per tick (2-D)
    plots/speed/{v_cmd,v_ref}         Scalars, per tick        [m/s]
    plots/turn/{omega_cmd,omega_ref}  Scalars, per tick        [rad/s]
    plots/wheels/{left,right}         Scalars, per tick        [rad/s]
    plots/error/{position,cross_track} Scalars, per tick       |robot - reference|, lateral [m]
    plots/eta/{trajectory,eq33,nav2,actual}  Scalars, per tick  remaining time [s] (sim/eta.py)
    nodes/arrival/{eq33,trajectory,simulated}  Scalars, per node  arrival times [s]
    nodes/lag/{trajectory,eq33}       Scalars, per node        simulated - predicted arrival [s]
    nodes/eq33/{length,pauses,turning}, nodes/overhead/{drives,turns}   per node, cumulative [s]
    events                            TextLog, per node and at the end

The per-tick series go in with one `send_columns` call each (building one Python object per
`log` call costs ~200-400 us, more than a physics step). The file carries a blueprint: the 3-D
view above the top-down 2-D map, beside the summary, the time series and the event log.
"""

from __future__ import annotations

import importlib.abc
import sys
from contextlib import contextmanager
from pathlib import Path as FsPath

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from controller.timing import Trajectory
from controller.tracking import Tolerances
from sim.eta import NAV2_RULE
from sim.execute import Execution
from sim.outfile import RecordingPathError, check_writable
from sim.provenance import git_revision, package_versions
from sim.run_report import eq33_split, node_times, overhead_split
from sim.settle import node_settle_s
from sim.world import SHELF_RGBA, WALL_RGBA, grid_rectangles, shelf_boxes, wall_boxes
from worlds.grid import Grid

TIMELINE = "sim_time"
NODE_TIMELINE = "node"
TRAIL_HZ = 2.0
TRAIL_POINTS = 1000  # at most about this many points per trail strip (long runs)
ROBOT_Z_M = 0.05  # axle height: the base frame's height above the floor
PACKAGES = ("apso-warehouse", "numpy", "pybullet", "ruckig", "rerun-sdk")
PER_TICK_SCALARS = (
    ("plots/speed/v_cmd", "v_cmd_mps"),
    ("plots/speed/v_ref", "ref_v_mps"),
    ("plots/turn/omega_cmd", "omega_cmd_radps"),
    ("plots/turn/omega_ref", "ref_omega_radps"),
    ("plots/wheels/left", "left_radps"),
    ("plots/wheels/right", "right_radps"),
    ("plots/error/cross_track", "cross_track_m"),
    ("plots/error/position", "position_error_m"),
    ("plots/eta/trajectory", "eta_trajectory_s"),
    ("plots/eta/eq33", "eta_eq33_s"),
    ("plots/eta/nav2", "eta_nav2_s"),
    ("plots/eta/actual", "eta_actual_s"),
)
GREEN = [40, 200, 80, 255]
BLUE = [26, 90, 190, 255]
RED = [230, 60, 60, 255]


class _NoPandas(importlib.abc.MetaPathFinder):
    """Finds no pandas (see `pandas_hidden`)."""

    def find_spec(self, name, path=None, target=None):
        if name == "pandas" or name.startswith("pandas."):
            raise ModuleNotFoundError(f"No module named {name!r} (hidden while recording)", name=name)
        return None


@contextmanager
def pandas_hidden():
    """Within the context, `import pandas` fails, unless pandas is loaded already.

    rerun converts every component with pyarrow, and pyarrow's first conversion of a numpy array
    probes whether pandas is installed by importing it (to recognise pandas inputs): about 0.3 s
    and 45 MB that a recording of numpy arrays never uses. The probe's answer is kept for the
    process; pyarrow's explicit pandas calls (`to_pandas`) import pandas again when asked.
    """
    if "pandas" in sys.modules:
        yield
        return
    finder = _NoPandas()
    sys.meta_path.insert(0, finder)
    try:
        yield
    finally:
        sys.meta_path.remove(finder)


def _rgba(c) -> list[int]:
    return [int(round(255 * v)) for v in c]


ETA_STYLE = {  # remaining-time series: distinct colours; "actual" wide underneath "trajectory"
    "plots/eta/actual": ([150, 150, 150, 255], 6.0, "actual (simulated end - t)"),
    "plots/eta/trajectory": ([60, 130, 255, 255], 1.5, "trajectory (ruckig profiles)"),
    "plots/eta/eq33": ([255, 170, 40, 255], 1.5, "Eq. 33 from here"),
    "plots/eta/nav2": ([230, 60, 60, 255], 1.0, "Nav2 rule (distance / speed), unclipped"),
}
NODE_COLOURS = {
    "nodes/arrival/eq33": [255, 170, 40, 255],
    "nodes/arrival/trajectory": [60, 130, 255, 255],
    "nodes/arrival/simulated": [150, 150, 150, 255],
    "nodes/arrival/settled": [80, 210, 120, 255],
    "nodes/lag/trajectory": [60, 130, 255, 255],
    "nodes/lag/eq33": [255, 170, 40, 255],
}
NAV2_CLIP_ENTITY = "plots/eta/nav2_clipped"
NAV2_CLIP_FACTOR = 1.2  # the clipped Nav2 series stops at this x the run's duration [s]


def eye_for(scene: tuple[float, float, float, float]) -> rrb.EyeControls3D:
    """An orbital eye south of the map, above it at about 55 degrees, looking at its centre."""
    x0, y0, x1, y1 = scene
    cx, cy, size = 0.5 * (x0 + x1), 0.5 * (y0 + y1), max(x1 - x0, y1 - y0, 1e-3)
    return rrb.EyeControls3D(
        position=[cx, cy - 0.75 * size, 1.05 * size], look_target=[cx, cy + 0.05 * size, 0.0],
        eye_up=[0.0, 0.0, 1.0],
    )


def blueprint(
    duration_s: float | None = None, scene: tuple[float, float, float, float] | None = None
) -> rrb.Blueprint:
    """3-D view above the top-down map; the summary in its own column; time series beside.

    `duration_s` bounds the remaining-time plot's y axis (Nav2's estimate spikes to thousands
    of seconds at every stop; the view shows it clipped, `NAV2_CLIP_ENTITY`). `scene` (x0, y0,
    x1, y1 in the map frame) places the 3-D eye above the map at an angle.
    """
    eta_axis = None if duration_s is None else rrb.ScalarAxis(range=(0.0, 1.3 * duration_s))
    eye = None if scene is None else eye_for(scene)
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(origin="/world", name="warehouse (3-D)", eye_controls=eye),
                rrb.Spatial2DView(
                    origin="/top", name="top-down: occupancy, band at the clearance, path, robot"
                ),
                row_shares=[3, 2],
            ),
            rrb.TextDocumentView(origin="/summary", name="Eq. 33 vs simulated"),
            rrb.Vertical(
                rrb.Tabs(
                    rrb.TimeSeriesView(
                        origin="/plots/eta", contents=["$origin/**", "- /plots/eta/nav2"],
                        name="remaining time [s]", axis_y=eta_axis, plot_legend=rrb.Corner2D.RightTop,
                    ),
                    rrb.TimeSeriesView(origin="/plots/error", name="position / cross-track error [m]"),
                    rrb.TimeSeriesView(origin="/plots/speed", name="v [m/s]"),
                    rrb.TimeSeriesView(origin="/plots/turn", name="omega [rad/s]"),
                    rrb.TimeSeriesView(origin="/plots/wheels", name="wheel speeds [rad/s]"),
                ),
                rrb.Tabs(
                    rrb.TimeSeriesView(
                        origin="/nodes/lag", name="per node: simulated - predicted arrival [s]",
                        plot_legend=rrb.Corner2D.LeftTop,
                    ),
                    rrb.TimeSeriesView(origin="/nodes/arrival", name="per node: arrival and settle [s]"),
                    rrb.TimeSeriesView(
                        origin="/nodes", contents=["/nodes/eq33/**", "/nodes/overhead/**"],
                        name="per node: Eq. 33 terms and overheads, cumulative [s]",
                    ),
                    rrb.TextLogView(origin="/events", name="events"),
                ),
                row_shares=[1, 1],
            ),
            column_shares=[5, 3, 3],
        ),
        rrb.TimePanel(timeline=TIMELINE, state="collapsed"),
        collapse_panels=True,
    )


def write_recording(
    path: str | FsPath,
    grid: Grid,
    trajectory: Trajectory,
    execution: Execution,
    *,
    footprint_radius_m: float = 0.19,
    recording_id: str = "apso-run",
    clearance_m: float | None = None,
    properties: dict | None = None,
    report: dict | None = None,
    tolerances: Tolerances | None = None,
    software: dict | None = None,
) -> FsPath:
    """Write the run to `path` (parent directories created) and return the path.

    `properties`: the run's parameters (world or file, algorithm, seed, clearance, objective,
    ...), flat str/number/bool values; the robot limits, the times, package versions and the git
    commit are added. `clearance_m` draws the grown band in the 2-D view. `report`: the run's
    `execution` object, whose status and ETA errors go into the summary. `tolerances`: the
    tracker's (default `Tolerances()`), for the settle times (sim/settle.py). `software`: the
    `software` property as `software_properties()` gave it earlier (default: asked now). Raises
    RecordingPathError, before anything is written, when `path` cannot be written.
    """
    path = check_writable(path)
    rec = rr.RecordingStream("apso_warehouse", recording_id=recording_id, send_properties=False)
    rec.set_log_time_enabled(False)  # sim time only: nothing on the wall-clock timelines
    rec.set_log_tick_enabled(False)
    duration = max(execution.simulated_s, trajectory.duration_s)
    try:  # a write that fails (a full disk, /dev/full) is one error naming the file
        with pandas_hidden():
            _write_all(rec, path, grid, trajectory, execution, footprint_radius_m, properties or {},
                       clearance_m, report, tolerances, duration, software)
    except (RuntimeError, OSError) as exc:
        if path.is_file():
            path.unlink()  # half a recording is no recording
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise RecordingPathError(f"cannot write the recording {str(path)!r}: {reason}") from None
    return path


def _write_all(rec, path, grid, trajectory, execution, radius, properties, clearance_m, report,
               tolerances, duration, software) -> None:
    """Every entity of the module docstring, then flush the file."""
    (x0, y0), (w, h) = grid.origin_m, grid.size_m
    rec.save(path, default_blueprint=blueprint(duration, (x0, y0, x0 + w, y0 + h)))
    try:
        origin = np.array(grid.origin_m, dtype=float)
        _log_properties(rec, trajectory, execution, properties, clearance_m, software)
        _log_summary(rec, trajectory, execution, origin, properties, clearance_m, report, tolerances)
        _log_static(rec, grid, trajectory, radius, origin)
        _log_top_down(rec, grid, trajectory, execution, origin, clearance_m)
        _log_series(rec, execution, origin, NAV2_CLIP_FACTOR * duration)
        _log_nodes(rec, trajectory, execution, origin, tolerances)
    finally:
        rec.flush()
        rec.disconnect()


def position_error_m(execution: Execution) -> np.ndarray:
    """|robot - reference| per tick [m]: the tracker's reference at that instant."""
    s = execution.samples
    return np.hypot(s["x_m"] - s["ref_x_m"], s["y_m"] - s["ref_y_m"])


def _flat(prefix: str, d: dict) -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(f"{prefix}{k}.", v))
        elif isinstance(v, (list, tuple)):
            out[f"{prefix}{k}"] = ", ".join(str(x) for x in v)
        elif v is not None:
            out[f"{prefix}{k}"] = v
    return out


def _times(trajectory: Trajectory, ex: Execution) -> dict:
    eq = eq33_split(trajectory)
    over = overhead_split(trajectory)
    eq33 = eq["length_s"] + eq["pauses_s"] + eq["turning_s"]
    return {
        "eq33_s": eq33,
        "eq33_length_s": eq["length_s"],
        "eq33_pauses_s": eq["pauses_s"],
        "eq33_turning_s": eq["turning_s"],
        "trajectory_s": trajectory.duration_s,
        "overhead_drives_s": over["drives_s"],
        "overhead_turns_s": over["turns_s"],
        "simulated_s": ex.simulated_s,
        "status": ex.status,
    }


def _log_properties(
    rec, trajectory: Trajectory, ex: Execution, properties: dict, clearance_m, software: dict | None = None
) -> None:
    run = dict(properties)
    if clearance_m is not None:
        run.setdefault("clearance_m", float(clearance_m))
    run["nodes"] = trajectory.path.nodes
    if run:
        rec.send_property("run", rr.AnyValues(**_flat("", run)))
    lim = trajectory.limits
    rec.send_property(
        "limits",
        rr.AnyValues(
            v_m_mps=lim.v_m_mps,
            a_max_mps2=lim.a_max_mps2,
            j_max_mps3=lim.j_max_mps3,
            v_i_radps=lim.v_i_radps,
            alpha_max_radps2=lim.alpha_max_radps2,
            jerk_ang_radps3=lim.jerk_ang_radps3,
            t_p_s=lim.t_p_s,
        ),
    )
    rec.send_property("times", rr.AnyValues(**_times(trajectory, ex)))
    if software is None:
        software = software_properties()
    rec.send_property("software", rr.AnyValues(**software))


def software_properties() -> dict:
    """The recording's `software` property: package versions and the git commit (git takes a
    few tens of milliseconds, which a forked writer spends before the run's end)."""
    software = {f"version.{k}": v for k, v in package_versions(PACKAGES).items()}
    git = git_revision()
    software["git_commit"] = "unknown" if git is None else git["commit"]
    if git is not None:
        software["git_dirty"] = git["dirty"]
    return software


def _summary_markdown(
    trajectory: Trajectory, ex: Execution, origin: np.ndarray, properties: dict, clearance_m, report,
    tolerances: Tolerances | None = None,
) -> str:
    t = _times(trajectory, ex)
    path, lim = trajectory.path, trajectory.limits
    drives = sum(1 for s in trajectory.segments if s.kind == "drive")
    turns = sum(1 for s in trajectory.segments if s.kind == "rotate")
    eq33, traj, sim = t["eq33_s"], t["trajectory_s"], t["simulated_s"]
    what = " / ".join(str(properties[k]) for k in ("world", "algorithm") if k in properties)
    seed = f", seed {properties['seed']}" if "seed" in properties else ""
    st = ex.stop
    # One finish time: the simulated time (the end of the final pause) when the run finished; the
    # last control tick only for a run that did not.
    ended = (
        f"finished at {sim:.3f} s" if ex.finished
        else f"did not finish (time limit): stopped at {st.sim_time_s:.3f} s"
    )
    lines = [
        f"# {what or 'run'}{seed}: {ex.status}",
        "",
        f"{path.nodes} nodes, {path.length_m:.2f} m, turning {path.turn_rad:.3f} rad"
        + ("" if clearance_m is None else f", clearance {clearance_m:g} m")
        + f"; {ex.collisions} contact(s) with shelves or walls.",
        "",
        "| time | [s] | vs Eq. 33 [s] |",
        "|---|---:|---:|",
        f"| **Eq. 33** (infinite acceleration) | **{eq33:.3f}** | |",
        f"| &nbsp; length / v_m ({path.length_m:.2f} m / {lim.v_m_mps:g} m/s) | {t['eq33_length_s']:.3f} | |",
        f"| &nbsp; pauses n t_p ({path.nodes} x {lim.t_p_s:g} s) | {t['eq33_pauses_s']:.3f} | |",
        f"| &nbsp; turning / v_i ({path.turn_rad:.3f} rad / {lim.v_i_radps:.4g} rad/s) "
        f"| {t['eq33_turning_s']:.3f} | |",
        f"| **trajectory** (ruckig, finite a and j) | **{traj:.3f}** | {traj - eq33:+.3f} |",
        f"| &nbsp; drive overheads ({drives} drives) | {t['overhead_drives_s']:.3f} | |",
        f"| &nbsp; turn overheads ({turns} turns) | {t['overhead_turns_s']:.3f} | |",
        f"| **simulated** (PyBullet) | **{sim:.3f}** | {sim - eq33:+.3f} |",
        f"| &nbsp; late arrivals (simulated - trajectory) | {sim - traj:.3f} | |",
        "",
        f"The robot {ended} at ({st.pose[0] + origin[0]:.3f}, {st.pose[1] + origin[1]:.3f}) m (map "
        f"frame), in segment {st.segment} ({st.kind} at node {st.node + 1}).",
        "",
        "Eq. 33 assumes the robot reaches its speeds instantly; the trajectory adds each drive's and "
        "turn's acceleration overhead (v/a + a/j per drive, w/alpha + alpha/jerk per turn); the "
        "simulated time adds only the delays of nodes reached "
        "after their profile ended (per node: `nodes/lag`).",
    ]
    settle = node_settle_s(trajectory, ex.samples, tolerances or Tolerances())
    early = settle - ex.node_arrival_s
    if np.isfinite(early[1:]).any():
        k = 1 + int(np.nanargmin(early[1:]))
        lines += [
            "",
            "Arrival (what the times use) is the later of the profile's end and the measured arrival; "
            "the settle time is the physics alone: the first instant the robot was within tolerance of "
            f"the node and at rest (`nodes/arrival/settled`). Earliest against its arrival: node {k + 1} "
            f"settled at {settle[k]:.4f} s, {early[k]:+.4f} s from its arrival {ex.node_arrival_s[k]:.4f} s.",
        ]
    lag = ex.node_arrival_s - trajectory.node_arrival_s
    if np.isfinite(lag).any():
        k = int(np.nanargmax(lag))
        lines += ["", f"Largest node lag: node {k + 1}, {lag[k]:+.4f} s."]
    err = position_error_m(ex)
    k = int(np.argmax(err))
    s = ex.samples
    x, y = s["x_m"][k] + origin[0], s["y_m"][k] + origin[1]
    lines += [
        "",
        f"Largest deviation |robot - reference|: {1000 * err[k]:.2f} mm at t = {s['t_s'][k]:.3f} s at "
        f"({x:.3f}, {y:.3f}) m, in segment {int(s['segment'][k])} "
        f"({trajectory.segments[int(s['segment'][k])].kind}); largest cross-track error "
        f"{1000 * ex.max_cross_track_m:.2f} mm.",
    ]
    if report is not None and report.get("eta_max_error_s", {}).get("trajectory") is not None:
        e = report["eta_max_error_s"]
        lines += [
            "",
            f"Largest remaining-time error: trajectory {e['trajectory']:.3f} s, Eq. 33 {e['eq33']:.3f} s, "
            f"Nav2 {e['nav2']:.3f} s. {NAV2_RULE}",
        ]
    if ex.first_contact is not None:
        fc = ex.first_contact
        lines += [
            "",
            f"First contact at {fc.sim_time_s:.3f} s at ({fc.point_xyz[0] + origin[0]:.3f}, "
            f"{fc.point_xyz[1] + origin[1]:.3f}) m.",
        ]
    return "\n".join(lines) + "\n"


def _log_summary(rec, trajectory, ex, origin, properties, clearance_m, report, tolerances=None) -> None:
    text = _summary_markdown(trajectory, ex, origin, properties, clearance_m, report, tolerances)
    rec.log("summary", rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN), static=True)


def _log_static(rec, grid: Grid, trajectory: Trajectory, radius: float, origin: np.ndarray) -> None:
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    shift = np.array([origin[0], origin[1], 0.0])
    for entity, boxes, rgba in (
        ("world/shelves", shelf_boxes(grid), SHELF_RGBA),
        ("world/walls", wall_boxes(grid), WALL_RGBA),
    ):
        if boxes:
            rec.log(
                entity,
                rr.Boxes3D(
                    centers=np.array([b.centre for b in boxes]) + shift,
                    half_sizes=[b.half_extents for b in boxes],
                    colors=[_rgba(rgba)] * len(boxes),
                    fill_mode="solid",
                ),
                static=True,
            )
    w = trajectory.path.waypoints + origin
    pts = np.column_stack([w, np.full(len(w), 0.01)])
    rec.log("world/path", rr.LineStrips3D([pts], colors=[GREEN], radii=[0.03]), static=True)
    labels = [str(k + 1) for k in range(len(w))]
    rec.log("world/path/nodes", rr.Points3D(pts, radii=[0.06], colors=[GREEN], labels=labels), static=True)
    rec.log(
        "world/robot/body",
        rr.Cylinders3D(lengths=[0.2], radii=[radius], centers=[[0.0, 0.0, 0.07]], colors=[BLUE]),
        static=True,
    )
    rec.log(  # a marker of constant screen size, so the robot stays visible on a large map
        "world/robot/marker",
        rr.Points3D([[0.0, 0.0, 0.35]], radii=[rr.Radius.ui_points(9.0)], colors=[[60, 200, 255, 255]]),
        static=True,
    )
    rec.log(
        "world/robot/heading",
        rr.Arrows3D(vectors=[[0.3, 0.0, 0.0]], origins=[[0.0, 0.0, 0.2]], colors=[[255, 255, 255, 255]]),
        static=True,
    )


def _log_top_down(rec, grid: Grid, trajectory: Trajectory, ex: Execution, origin, clearance_m) -> None:
    """The 2-D map: occupancy pixels, the band grown by the clearance, path and robot."""
    s = grid.cell_size_m
    rec.log("top/y_up", rr.Transform3D(scale=[1.0, -1.0, 1.0]), static=True)  # 2-D views draw y down
    image = np.full(grid.blocked.shape, 250, dtype=np.uint8)  # row 0 = the bottom row of the map
    image[grid.blocked] = 60  # (no int64 temporary: 13.5 MB on Nav2's warehouse)
    rec.log(
        "top/y_up/occupancy",
        rr.Transform3D(translation=[origin[0], origin[1], 0.0], scale=[s, s, 1.0]),
        static=True,
    )
    rec.log("top/y_up/occupancy", rr.Image(image, color_model="L", draw_order=-10.0), static=True)
    if clearance_m is not None and clearance_m > 0:
        c = float(clearance_m)
        rects = np.array(grid_rectangles(grid), dtype=float).reshape(-1, 4) * s
        mins = rects[:, :2] - c + origin
        sizes = rects[:, 2:] + 2 * c
        w, h = grid.size_m
        border_mins = np.array([[0, 0], [0, h - c], [0, 0], [w - c, 0]]) + origin
        border_sizes = np.array([[w, c], [w, c], [c, h], [c, h]])
        rec.log(
            "top/y_up/band",
            rr.Boxes2D(
                mins=np.vstack([mins, border_mins]),
                sizes=np.vstack([sizes, border_sizes]),
                colors=[[237, 140, 26, 255]],
                radii=[0.02],
                draw_order=-5.0,
            ),
            static=True,
        )
    wp = trajectory.path.waypoints + origin
    rec.log("top/y_up/path", rr.LineStrips2D([wp], colors=[GREEN], radii=[0.04], draw_order=5.0), static=True)
    rec.log(
        "top/y_up/path/nodes",
        rr.Points2D(
            wp, radii=[0.08], colors=[GREEN], labels=[str(k + 1) for k in range(len(wp))], draw_order=6.0
        ),
        static=True,
    )
    samp = ex.samples
    xy = np.column_stack([samp["x_m"], samp["y_m"]]) + origin
    rr.send_columns(
        "top/y_up/robot",
        indexes=[rr.TimeColumn(TIMELINE, duration=samp["t_s"])],
        columns=rr.Points2D.columns(positions=xy),
        recording=rec,
    )
    style = rr.Points2D.from_fields(radii=[0.19], colors=[BLUE], draw_order=[8.0])
    rec.log("top/y_up/robot", style, static=True)


def _log_series(rec, ex: Execution, origin: np.ndarray, nav2_clip_s: float = np.inf) -> None:
    s = dict(ex.samples)
    s["position_error_m"] = position_error_m(ex)
    s["eta_nav2_clipped_s"] = np.minimum(s["eta_nav2_s"], nav2_clip_s)
    t = s["t_s"]
    times = [rr.TimeColumn(TIMELINE, duration=t)]
    n = len(t)
    xyz = np.column_stack([s["x_m"] + origin[0], s["y_m"] + origin[1], np.full(n, ROBOT_Z_M)])
    half = 0.5 * s["theta_rad"]
    quat = np.column_stack([np.zeros(n), np.zeros(n), np.sin(half), np.cos(half)])  # xyzw, yaw only
    rr.send_columns(
        "world/robot",
        indexes=times,
        columns=rr.Transform3D.columns(translation=xyz, quaternion=quat),
        recording=rec,
    )
    ref_xyz = np.column_stack([s["ref_x_m"] + origin[0], s["ref_y_m"] + origin[1], np.full(n, 0.02)])
    rr.send_columns(
        "world/reference", indexes=times, columns=rr.Points3D.columns(positions=ref_xyz), recording=rec
    )
    for entity, key in (*PER_TICK_SCALARS, (NAV2_CLIP_ENTITY, "eta_nav2_clipped_s")):
        if np.isfinite(s[key]).all():  # (no actual remaining time for a run that never ended)
            rr.send_columns(entity, indexes=times, columns=rr.Scalars.columns(scalars=s[key]), recording=rec)
            if entity in ETA_STYLE:
                colour, width, name = ETA_STYLE[entity]
                rec.log(entity, rr.SeriesLines(colors=[colour], widths=[width], names=[name]), static=True)
    rec.log(
        NAV2_CLIP_ENTITY,
        rr.SeriesLines(
            colors=[ETA_STYLE["plots/eta/nav2"][0]], widths=[1.0],
            names=[f"Nav2 rule (distance / speed), clipped at {nav2_clip_s:.0f} s"],
        ),
        static=True,
    )
    # Trail: the path so far, every 1 / TRAIL_HZ seconds and at the end.
    # One row per strip, all sent in one call (a `log` per strip was a third of the recording's
    # time on a long run).
    every = max(1, int(round(1.0 / (TRAIL_HZ * (t[1] - t[0])))) if n > 1 else 1)
    ends = [*range(every, n, every), n - 1]
    strips = [xyz[: k + 1 : max(1, every // 10, (k + 1) // TRAIL_POINTS)] for k in ends]
    rr.send_columns(
        "world/trail",
        indexes=[rr.TimeColumn(TIMELINE, duration=t[ends])],
        columns=rr.LineStrips3D.columns(strips=strips, radii=[0.015] * len(ends), colors=[RED] * len(ends)),
        recording=rec,
    )


def _log_nodes(rec, trajectory: Trajectory, ex: Execution, origin: np.ndarray, tolerances=None) -> None:
    """Per-node series on the `node` timeline (1..n) and at the simulated arrival on `sim_time`."""
    nt = node_times(trajectory, ex)
    settle = node_settle_s(trajectory, ex.samples, tolerances or Tolerances())
    simulated = nt["simulated_s"]
    reached = np.flatnonzero(~np.isnan(simulated))
    if len(reached):
        indexes = [
            rr.TimeColumn(NODE_TIMELINE, sequence=reached + 1),
            rr.TimeColumn(TIMELINE, duration=simulated[reached]),
        ]
        series = {
            "nodes/arrival/eq33": nt["eq33_s"],
            "nodes/arrival/trajectory": nt["trajectory_s"],
            "nodes/arrival/simulated": simulated,
            "nodes/arrival/settled": settle,
            "nodes/lag/trajectory": simulated - nt["trajectory_s"],
            "nodes/lag/eq33": simulated - nt["eq33_s"],
            "nodes/eq33/length": nt["eq33_length_s"],
            "nodes/eq33/pauses": nt["eq33_pauses_s"],
            "nodes/eq33/turning": nt["eq33_turning_s"],
            "nodes/overhead/drives": nt["overhead_drives_s"],
            "nodes/overhead/turns": nt["overhead_turns_s"],
        }
        for entity, colour in NODE_COLOURS.items():
            rec.log(entity, rr.SeriesLines(colors=[colour]), static=True)
        for entity, values in series.items():
            if not np.isfinite(values[reached]).all():  # (a node reached but never settled at)
                continue
            rr.send_columns(
                entity, indexes=indexes, columns=rr.Scalars.columns(scalars=values[reached]), recording=rec
            )
    predicted = nt["trajectory_s"]
    n = len(predicted)
    for k in reached:
        rec.set_time(TIMELINE, duration=float(simulated[k]))
        rec.set_time(NODE_TIMELINE, sequence=int(k + 1))
        lag = simulated[k] - predicted[k]
        what = "start" if k == 0 else ("goal" if k == n - 1 else "node")
        rec.log(
            "events",
            rr.TextLog(
                f"{what} {k + 1}/{n} reached at {simulated[k]:.4f} s (trajectory {predicted[k]:.4f} s, "
                f"Eq. 33 {nt['eq33_s'][k]:.4f} s; lag {lag:+.4f} s); settled at "
                + ("-" if np.isnan(settle[k]) else f"{settle[k]:.4f} s ({settle[k] - simulated[k]:+.4f} s)"),
                level="INFO",
            ),
        )
    rec.disable_timeline(NODE_TIMELINE)
    rec.set_time(TIMELINE, duration=float(ex.simulated_s))
    level = "INFO" if ex.status == "ok" else "ERROR"
    rec.log(
        "events",
        rr.TextLog(
            f"{ex.status}: simulated {ex.simulated_s:.4f} s vs trajectory {trajectory.duration_s:.4f} s; "
            f"{ex.collisions} collision(s), final position error {ex.final_position_error_m * 1000:.1f} mm",
            level=level,
        ),
    )
    if ex.first_contact is not None:
        rec.set_time(TIMELINE, duration=float(ex.first_contact.sim_time_s))
        fc = ex.first_contact
        x, y = fc.point_xyz[0] + origin[0], fc.point_xyz[1] + origin[1]
        text = f"first contact with a shelf or wall at ({x:.3f}, {y:.3f}) m"
        rec.log("events", rr.TextLog(text, level="ERROR"))
