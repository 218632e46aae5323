"""Write a run to a rerun `.rrd` file, headless: no viewer, no network.

Layout (entity paths), after rerun's examples: what never changes is static, the rest lives on
the `sim_time` timeline (seconds of simulated time).

    world/shelves, world/walls        Boxes3D, static         the extruded warehouse
    world/path                        LineStrips3D, static    the planned path
    world/path/nodes                  Points3D, static        its nodes, labelled 1..n
    world/reference                   Points3D, per tick      the trajectory's reference position
    world/robot                       Transform3D, per tick   the measured base pose
    world/robot/body                  Cylinders3D, static     the footprint, in the robot frame
    world/robot/heading               Arrows3D, static
    world/trail                       LineStrips3D, 2 Hz      where the robot has been
    plots/speed/{v_cmd,v_ref}         Scalars, per tick       [m/s]
    plots/turn/{omega_cmd,omega_ref}  Scalars, per tick       [rad/s]
    plots/wheels/{left,right}         Scalars, per tick       [rad/s]
    plots/cross_track                 Scalars, per tick       [m]
    plots/node_time/{predicted,simulated}  Scalars, per node  arrival times [s]
    events                            TextLog, per node

The per-tick series go in with one `send_columns` call each (building one Python object per
`log` call costs ~200-400 us, more than a physics step). The file also carries a blueprint: the
3-D view beside the time-series panels and the event log.
"""

from __future__ import annotations

import math
from pathlib import Path as FsPath

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from controller.timing import Trajectory
from sim.execute import Execution
from sim.world import SHELF_RGBA, WALL_RGBA, shelf_boxes, wall_boxes
from worlds.grid import Grid

TIMELINE = "sim_time"
TRAIL_HZ = 2.0
ROBOT_Z_M = 0.05  # axle height: the base frame's height above the floor
PER_TICK_SCALARS = (
    ("plots/speed/v_cmd", "v_cmd_mps"),
    ("plots/turn/omega_cmd", "omega_cmd_radps"),
    ("plots/wheels/left", "left_radps"),
    ("plots/wheels/right", "right_radps"),
    ("plots/cross_track", "cross_track_m"),
)


def _rgba(c) -> list[int]:
    return [int(round(255 * v)) for v in c]


def blueprint() -> rrb.Blueprint:
    """3-D view of the warehouse beside the time series and the node events."""
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="/world", name="warehouse"),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="/plots/speed", name="v [m/s]"),
                rrb.TimeSeriesView(origin="/plots/turn", name="omega [rad/s]"),
                rrb.TimeSeriesView(origin="/plots/wheels", name="wheel speeds [rad/s]"),
                rrb.TimeSeriesView(origin="/plots/cross_track", name="cross-track error [m]"),
                rrb.TimeSeriesView(
                    origin="/plots/node_time", name="node arrival: predicted vs simulated [s]"
                ),
                rrb.TextLogView(origin="/events", name="events"),
            ),
            column_shares=[3, 2],
        ),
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
) -> FsPath:
    """Write the run to `path` (parent directories created) and return the path."""
    path = FsPath(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream("apso_warehouse", recording_id=recording_id, send_properties=False)
    rec.save(path, default_blueprint=blueprint())
    try:
        _log_static(rec, grid, trajectory, footprint_radius_m)
        _log_series(rec, trajectory, execution)
        _log_nodes(rec, trajectory, execution)
    finally:
        rec.flush()
        rec.disconnect()
    return path


def _log_static(rec: rr.RecordingStream, grid: Grid, trajectory: Trajectory, radius: float) -> None:
    for entity, boxes, rgba in (
        ("world/shelves", shelf_boxes(grid), SHELF_RGBA),
        ("world/walls", wall_boxes(grid), WALL_RGBA),
    ):
        if boxes:
            rec.log(
                entity,
                rr.Boxes3D(
                    centers=[b.centre for b in boxes],
                    half_sizes=[b.half_extents for b in boxes],
                    colors=[_rgba(rgba)] * len(boxes),
                    fill_mode="solid",
                ),
                static=True,
            )
    w = trajectory.path.waypoints
    pts = np.column_stack([w, np.full(len(w), 0.01)])
    rec.log("world/path", rr.LineStrips3D([pts], colors=[[40, 200, 80, 255]], radii=[0.03]), static=True)
    rec.log(
        "world/path/nodes",
        rr.Points3D(
            pts, radii=[0.06], colors=[[40, 200, 80, 255]], labels=[str(k + 1) for k in range(len(w))]
        ),
        static=True,
    )
    rec.log(
        "world/robot/body",
        rr.Cylinders3D(
            lengths=[0.2], radii=[radius], centers=[[0.0, 0.0, 0.07]], colors=[[26, 90, 190, 255]]
        ),
        static=True,
    )
    rec.log(
        "world/robot/heading",
        rr.Arrows3D(vectors=[[0.3, 0.0, 0.0]], origins=[[0.0, 0.0, 0.2]], colors=[[255, 255, 255, 255]]),
        static=True,
    )


def _log_series(rec: rr.RecordingStream, trajectory: Trajectory, ex: Execution) -> None:
    s = ex.samples
    t = s["t_s"]
    times = [rr.TimeColumn(TIMELINE, duration=t)]
    n = len(t)
    xyz = np.column_stack([s["x_m"], s["y_m"], np.full(n, ROBOT_Z_M)])
    half = 0.5 * s["theta_rad"]
    quat = np.column_stack([np.zeros(n), np.zeros(n), np.sin(half), np.cos(half)])  # xyzw, yaw only
    rr.send_columns(
        "world/robot",
        indexes=times,
        columns=rr.Transform3D.columns(translation=xyz, quaternion=quat),
        recording=rec,
    )
    ref = [trajectory.at_time(float(tk)) for tk in t]
    ref_xyz = np.array([[r.x_m, r.y_m, 0.02] for r in ref])
    rr.send_columns(
        "world/reference", indexes=times, columns=rr.Points3D.columns(positions=ref_xyz), recording=rec
    )
    for entity, key in PER_TICK_SCALARS:
        rr.send_columns(entity, indexes=times, columns=rr.Scalars.columns(scalars=s[key]), recording=rec)
    rr.send_columns(
        "plots/speed/v_ref",
        indexes=times,
        columns=rr.Scalars.columns(scalars=np.array([r.v_mps for r in ref])),
        recording=rec,
    )
    rr.send_columns(
        "plots/turn/omega_ref",
        indexes=times,
        columns=rr.Scalars.columns(scalars=np.array([r.omega_radps for r in ref])),
        recording=rec,
    )
    # Trail: the path so far, every 1 / TRAIL_HZ seconds and at the end.
    every = max(1, int(round(1.0 / (TRAIL_HZ * (t[1] - t[0])))) if n > 1 else 1)
    for k in [*range(every, n, every), n - 1]:
        rec.set_time(TIMELINE, duration=float(t[k]))
        rec.log(
            "world/trail",
            rr.LineStrips3D([xyz[: k + 1 : max(1, every // 10)]], radii=[0.015], colors=[[230, 60, 60, 255]]),
        )


def _log_nodes(rec: rr.RecordingStream, trajectory: Trajectory, ex: Execution) -> None:
    predicted = trajectory.node_arrival_s
    simulated = ex.node_arrival_s
    reached = ~np.isnan(simulated)
    times = [rr.TimeColumn(TIMELINE, duration=simulated[reached])]
    rr.send_columns(
        "plots/node_time/predicted",
        indexes=times,
        columns=rr.Scalars.columns(scalars=predicted[reached]),
        recording=rec,
    )
    rr.send_columns(
        "plots/node_time/simulated",
        indexes=times,
        columns=rr.Scalars.columns(scalars=simulated[reached]),
        recording=rec,
    )
    n = len(predicted)
    for k in np.flatnonzero(reached):
        rec.set_time(TIMELINE, duration=float(simulated[k]))
        lag = simulated[k] - predicted[k]
        what = "start" if k == 0 else ("goal" if k == n - 1 else "node")
        rec.log(
            "events",
            rr.TextLog(
                f"{what} {k + 1}/{n} reached at {simulated[k]:.3f} s (predicted {predicted[k]:.3f} s, "
                f"{'+' if lag >= 0 else ''}{lag:.3f} s)",
                level="INFO",
            ),
        )
    if math.isfinite(ex.simulated_s):
        rec.set_time(TIMELINE, duration=float(ex.simulated_s))
        rec.log(
            "events",
            rr.TextLog(
                f"done: simulated {ex.simulated_s:.3f} s vs trajectory {trajectory.duration_s:.3f} s; "
                f"{ex.collisions} collision(s), final position error "
                f"{ex.final_position_error_m * 1000:.1f} mm",
                level="INFO",
            ),
        )
