"""The `execution` object of `apso run` (DESIGN.md's contract) and its text form.

Three times are compared:

    predicted_eq33_s        Eq. 33 without C(a): D / v_m + n t_p + I / v_i (infinite acceleration)
    predicted_trajectory_s  the ruckig trajectory: Eq. 33 + the acceleration overhead of each
                            drive (v/a + a/j while the limits are reached) and each turn
    simulated_s             the PyBullet clock from t = 0 to the end of the final pause

The contract's keys come first, in its order. After them: the run's `status` ("ok", "collision",
"timeout"; a failed run reports too, `stop` says where it ended and `first_contact` where it
first touched), the largest error of each remaining-time estimate over the run
(`eta_max_error_s`, see sim/eta.py), the split of Eq. 33 and of the acceleration overhead, and
the per-node predicted and simulated arrival times and their difference, and the measured
settle time per node (`node_settle_simulated_s`, sim/settle.py: the first instant the robot was
within tolerance of the node and at rest, which may come before the profile's end, while the
arrival used for timing never does).
"""

from __future__ import annotations

import math

import numpy as np

from controller.timing import Trajectory
from sim.eta import NAV2_RULE, max_errors
from sim.execute import Execution, ExecutionConfig
from sim.settle import node_settle_s


def _finite_list(a: np.ndarray) -> list:
    return [None if not math.isfinite(v) else float(v) for v in a]


def eq33_split(trajectory: Trajectory) -> dict:
    """Eq. 33's three terms [s]: length / v_m, n t_p, turning / v_i."""
    lim, path = trajectory.limits, trajectory.path
    return {
        "length_s": path.length_m / lim.v_m_mps,
        "pauses_s": path.nodes * lim.t_p_s,
        "turning_s": path.turn_rad / lim.v_i_radps,
    }


def node_times(trajectory: Trajectory, execution: Execution) -> dict[str, np.ndarray]:
    """Per node: Eq. 33's arrival and its three terms, the trajectory's, the simulated one [s].

    Node k's Eq. 33 arrival is the sum of the drives before it (length / v_m), its k pauses and
    the turns at nodes 1..k-1; `overhead_*` are the drives' and turns' acceleration overheads
    accumulated up to it, so trajectory = eq33 + overhead_drives + overhead_turns.
    """
    lim, path = trajectory.limits, trajectory.path
    n = path.nodes
    length = np.concatenate([[0.0], np.cumsum(path.segment_lengths_m)]) / lim.v_m_mps
    pauses = np.arange(n) * lim.t_p_s
    turn_at = np.zeros(n)
    turn_at[1:-1] = np.abs(path.turns_rad)
    turning = np.concatenate([[0.0], np.cumsum(turn_at[:-1])]) / lim.v_i_radps
    drives = np.zeros(n)
    turns = np.zeros(n)
    for seg in trajectory.segments:
        if seg.kind == "drive":
            drives[seg.node + 1 :] += seg.duration_s - abs(seg.amount) / lim.v_m_mps
        elif seg.kind == "rotate":
            turns[seg.node + 1 :] += seg.duration_s - abs(seg.amount) / lim.v_i_radps
    return {
        "eq33_length_s": length,
        "eq33_pauses_s": pauses,
        "eq33_turning_s": turning,
        "eq33_s": length + pauses + turning,
        "overhead_drives_s": drives,
        "overhead_turns_s": turns,
        "trajectory_s": trajectory.node_arrival_s,
        "simulated_s": execution.node_arrival_s,
    }


def overhead_split(trajectory: Trajectory) -> dict:
    """Acceleration overhead of the drives and of the turns over Eq. 33 [s]."""
    lim = trajectory.limits
    drive = turn = 0.0
    for seg in trajectory.segments:
        if seg.kind == "drive":
            drive += seg.duration_s - abs(seg.amount) / lim.v_m_mps
        elif seg.kind == "rotate":
            turn += seg.duration_s - abs(seg.amount) / lim.v_i_radps
    return {"drives_s": drive, "turns_s": turn}


# DESIGN.md's `execution` object, in its order; extra keys follow them in the report.
CONTRACT_KEYS = (
    "predicted_eq33_s",
    "predicted_trajectory_s",
    "simulated_s",
    "collisions",
    "max_cross_track_m",
    "final_position_error_m",
    "real_time_factor",
    "rrd",
)


def execution_report(
    trajectory: Trajectory,
    execution: Execution,
    rrd: str | None,
    config: ExecutionConfig,
    recording_wall_s: float = 0.0,
) -> dict:
    """DESIGN.md's `execution` object (its keys first, in order), then the extra keys. JSON-safe."""
    path = trajectory.path
    lim = trajectory.limits
    eq33 = lim.motion_time_s(path.length_m, path.nodes, path.turn_rad)
    tol = config.tolerances
    settle = node_settle_s(trajectory, execution.samples, tol)
    return {
        "predicted_eq33_s": eq33,
        "predicted_trajectory_s": trajectory.duration_s,
        "simulated_s": execution.simulated_s,
        "collisions": execution.collisions,
        "max_cross_track_m": execution.max_cross_track_m,
        "final_position_error_m": execution.final_position_error_m,
        "real_time_factor": execution.real_time_factor,
        "rrd": rrd,
        "status": execution.status,
        "finished": execution.finished,
        "message": execution.message,
        "stop": execution.stop.to_dict(),
        "first_contact": None if execution.first_contact is None else execution.first_contact.to_dict(),
        "eta_max_error_s": max_errors(execution.samples),
        "eq33_split_s": eq33_split(trajectory),
        "acceleration_overhead_s": overhead_split(trajectory),
        "node_arrival_predicted_s": trajectory.node_arrival_s.tolist(),
        "node_arrival_simulated_s": _finite_list(execution.node_arrival_s),
        "node_lag_s": _finite_list(execution.node_arrival_s - trajectory.node_arrival_s),
        "node_settle_simulated_s": _finite_list(settle),
        "node_settle_minus_arrival_s": _finite_list(settle - execution.node_arrival_s),
        "settle_rule": {"position_tol_m": tol.position_tol_m, "rest_speed_mps": tol.rest_speed_mps},
        "replans": execution.replans,
        "contact_steps": execution.contact_steps,
        "final_pose": list(execution.final_pose),
        "physics_steps": execution.physics_steps,
        "time_step_s": config.time_step_s,
        "control_hz": 1.0 / config.control_dt_s,
        "solver_iterations": config.solver_iterations,
        "wall_time_s": execution.wall_time_s,
        "wall_limited": execution.wall_limited,
        "build_time_s": execution.build_time_s,
        "recording_wall_s": recording_wall_s,
        "body_count": execution.body_count,
        "shelf_boxes": execution.shelf_boxes,
        "limits": {
            "v_m_mps": lim.v_m_mps,
            "a_max_mps2": lim.a_max_mps2,
            "j_max_mps3": lim.j_max_mps3,
            "v_i_radps": lim.v_i_radps,
            "alpha_max_radps2": lim.alpha_max_radps2,
            "jerk_ang_radps3": lim.jerk_ang_radps3,
            "t_p_s": lim.t_p_s,
        },
    }


def execution_text(e: dict) -> str:
    eq33, traj, sim = e["predicted_eq33_s"], e["predicted_trajectory_s"], e["simulated_s"]
    over = e["acceleration_overhead_s"]
    lag = sim - traj
    pct = 100.0 * lag / traj if traj > 0 else 0.0
    lines = [
        f"  status: {e['status']}" + ("" if e["status"] == "ok" else f" - {e['message']}"),
        "  time                       [s]   vs Eq. 33",
        f"  Eq. 33 (paper)        {eq33:9.3f}",
        f"  ruckig trajectory     {traj:9.3f}   {traj - eq33:+8.3f}   acceleration overhead: drives "
        f"{over['drives_s']:+.3f} s, turns {over['turns_s']:+.3f} s",
        f"  simulated (PyBullet)  {sim:9.3f}   {sim - eq33:+8.3f}   tracking vs trajectory {lag:+.3f} s "
        f"({pct:+.2f} %)",
        f"  collisions {e['collisions']}, max cross-track {1000 * e['max_cross_track_m']:.1f} mm, final "
        f"position error {1000 * e['final_position_error_m']:.1f} mm, real-time factor "
        f"{e['real_time_factor']:.1f}x",
        "  node  predicted [s]  arrival [s]   lag [s]   settled [s]  settled - arrival [s]",
    ]
    settled = e.get("node_settle_simulated_s") or [None] * len(e["node_arrival_predicted_s"])
    for k, (p, s, st) in enumerate(
        zip(e["node_arrival_predicted_s"], e["node_arrival_simulated_s"], settled, strict=True)
    ):
        s_txt = "          -" if s is None else f"{s:11.3f}"
        lag_txt = "        -" if s is None else f"{s - p:+9.3f}"
        st_txt = "            -" if st is None else f"{st:13.3f}"
        diff_txt = "" if st is None or s is None else f"{st - s:+22.3f}"
        lines.append(f"  {k + 1:4d}  {p:13.3f}  {s_txt}  {lag_txt}  {st_txt}{diff_txt}")
    if "settle_rule" in e:
        rule = e["settle_rule"]
        lines.append(
            "  arrival: the later of the profile's end and the measured arrival (what the times use); "
            f"settled: the first instant the measured robot was within {1000 * rule['position_tol_m']:g} mm "
            f"of the node and slower than {rule['rest_speed_mps']:g} m/s (physics alone; may come first)"
        )
    eta = e["eta_max_error_s"]
    if eta["trajectory"] is not None:
        nav2 = "-" if eta["nav2_defined"] is None else f"{eta['nav2_defined']:.3f}"
        lines.append(
            f"  largest remaining-time error: trajectory {eta['trajectory']:.3f} s, Eq. 33 "
            f"{eta['eq33']:.3f} s, Nav2 {eta['nav2']:.3f} s ({nav2} s while it gives one)"
        )
        lines.append(f"  {NAV2_RULE}")
    lines.append(f"  recording: {e['rrd'] or '(off)'}")
    return "\n".join(lines)
