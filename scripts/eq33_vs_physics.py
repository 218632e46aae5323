"""Eq. 33 vs physics: how far the paper's motion time is from a robot with finite acceleration.

    PYTHONPATH=. python scripts/eq33_vs_physics.py [--seeds 5] [--out docs/results]

For every paper map, APSO and A* paths (seeds 0..N-1), and each set of acceleration limits
(a = 0.5, 1, 2, 3 m/s^2 with the angular limit alpha = pi * a rad/s^2, i.e. the same time to
reach full speed as the linear one, plus the robot's defaults 1.5 m/s^2 / 2 pi rad/s^2), it
times the path with ruckig and executes it headless in PyBullet, and records Eq. 33's time, the
trajectory's and the simulated one. Writes `eq33_vs_physics.md` (tables), `.png` (figure) and
`.json` (every run) to the output directory and prints a JSON summary, including the acceptance
checks (zero contacts, |simulated - trajectory| <= max(1 %, 0.1 s), final error <= 2 cm) over
all runs.

Identical paths (A* is deterministic, so its seeds agree) are executed once: the simulation is
deterministic, so a second run would give the same numbers bit for bit.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from controller.limits import RobotLimits  # noqa: E402
from planner.base import solve  # noqa: E402
from planner.problem import Problem  # noqa: E402
from planner.registry import make_planner  # noqa: E402
from sim.pipeline import run_path  # noqa: E402
from sim.run_report import CONTRACT_KEYS  # noqa: E402
from worlds.catalog import load_world  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MAPS = [f"map{i}" for i in range(1, 7)]
ALGORITHMS = ["apso", "astar"]
ACCELERATIONS = [0.5, 1.0, 2.0, 3.0]


def limit_sets() -> list[tuple[str, RobotLimits]]:
    out = [(f"a={a:g}", RobotLimits().with_accelerations(a, math.pi * a)) for a in ACCELERATIONS]
    out.insert(2, ("default", RobotLimits()))  # 1.5 m/s^2, 2 pi rad/s^2
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--maps", default=",".join(MAPS))
    ap.add_argument("--out", default=str(ROOT / "docs" / "results"))
    args = ap.parse_args(argv)
    maps = args.maps.split(",")
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)

    t_start = time.perf_counter()
    plans = {}
    for m in maps:
        w = load_world(m)
        problem = Problem.from_cells(w.grid, w.start_cell, w.goal_cell)
        for alg in ALGORITHMS:
            for seed in range(args.seeds):
                plan = solve(make_planner(alg), problem, np.random.default_rng(seed))
                plans[(m, alg, seed)] = (w.grid, plan)

    runs = []
    cache: dict[tuple, dict] = {}
    for label, limits in limit_sets():
        for (m, alg, seed), (grid, plan) in plans.items():
            key = (label, m, plan.path.waypoints.tobytes())
            if key not in cache:
                cache[key] = run_path(grid, plan.path, limits).report
            e = cache[key]
            runs.append(
                {
                    "limits": label,
                    "a_max_mps2": limits.a_max_mps2,
                    "alpha_max_radps2": limits.alpha_max_radps2,
                    "world": m,
                    "algorithm": alg,
                    "seed": seed,
                    "nodes": plan.path.nodes,
                    "length_m": plan.path.length_m,
                    "turn_rad": plan.path.turn_rad,
                    **{k: e[k] for k in CONTRACT_KEYS if k != "rrd"},
                    "overhead_drives_s": e["acceleration_overhead_s"]["drives_s"],
                    "overhead_turns_s": e["acceleration_overhead_s"]["turns_s"],
                }
            )
            print(
                f"{label:8s} {m} {alg:5s} seed {seed}: eq33 {e['predicted_eq33_s']:7.2f}  trajectory "
                f"{e['predicted_trajectory_s']:7.2f}  simulated {e['simulated_s']:7.2f}",
                file=sys.stderr,
            )

    summary = acceptance(runs)
    summary["wall_s"] = time.perf_counter() - t_start
    summary["unique_executions"] = len(cache)
    (out_dir / "eq33_vs_physics.json").write_text(json.dumps({"summary": summary, "runs": runs}, indent=1))
    (out_dir / "eq33_vs_physics.md").write_text(markdown(runs, summary, args.seeds))
    figure(runs, out_dir / "eq33_vs_physics.png")
    json.dump(summary, sys.stdout, indent=1)
    sys.stdout.write("\n")
    return 0


def acceptance(runs: list[dict]) -> dict:
    def ok(r):
        tol = max(0.01 * r["predicted_trajectory_s"], 0.1)
        return (
            r["collisions"] == 0
            and abs(r["simulated_s"] - r["predicted_trajectory_s"]) <= tol
            and r["final_position_error_m"] <= 0.02
        )

    dev = [abs(r["simulated_s"] - r["predicted_trajectory_s"]) / r["predicted_trajectory_s"] for r in runs]
    default = [r for r in runs if r["limits"] == "default"]
    return {
        "runs": len(runs),
        "passed": sum(ok(r) for r in runs),
        "default_limits_runs": len(default),
        "default_limits_passed": sum(ok(r) for r in default),
        "collisions": sum(r["collisions"] for r in runs),
        "max_abs_sim_minus_trajectory_s": max(
            abs(r["simulated_s"] - r["predicted_trajectory_s"]) for r in runs
        ),
        "max_rel_sim_minus_trajectory": max(dev),
        "max_final_position_error_m": max(r["final_position_error_m"] for r in runs),
        "max_cross_track_m": max(r["max_cross_track_m"] for r in runs),
        "failures": [{k: r[k] for k in ("limits", "world", "algorithm", "seed")} for r in runs if not ok(r)],
    }


def _mean(rows, key):
    return statistics.fmean(r[key] for r in rows)


def markdown(runs: list[dict], summary: dict, seeds: int) -> str:
    labels = list(dict.fromkeys(r["limits"] for r in runs))
    maps = list(dict.fromkeys(r["world"] for r in runs))
    lines = [
        "# Eq. 33 vs physics",
        "",
        "Generated by `PYTHONPATH=. python scripts/eq33_vs_physics.py` "
        f"({seeds} seeds per map and algorithm; A* is deterministic, so its seeds coincide).",
        "",
        "Eq. 33 = D / v_m + n t_p + I / v_i with v_m = 1 m/s, t_p = 0.2 s, v_i = pi rad/s and infinite",
        "acceleration. *Trajectory* = the ruckig jerk-limited time-optimal profile of every drive and turn",
        "(same speeds and pauses). *Simulated* = the PyBullet robot tracking it (80 Hz control, 240 Hz",
        "physics). Limits: `a=X` means a_max = X m/s^2, alpha_max = pi X rad/s^2, jerks such that each",
        "limit is reached in 0.25 s; `default` is the robot's 1.5 m/s^2, 2 pi rad/s^2.",
        "",
        "## Acceptance over all runs",
        "",
        f"- runs: {summary['runs']}, passed: {summary['passed']} (default limits: "
        f"{summary['default_limits_passed']}/{summary['default_limits_runs']})",
        f"- contacts with shelves or walls: {summary['collisions']}",
        f"- max |simulated - trajectory|: {summary['max_abs_sim_minus_trajectory_s']:.3f} s "
        f"({100 * summary['max_rel_sim_minus_trajectory']:.2f} %)",
        f"- max final position error: {1000 * summary['max_final_position_error_m']:.2f} mm; max cross-track "
        f"error: {1000 * summary['max_cross_track_m']:.2f} mm",
        "",
        "## Mean times per map [s]",
        "",
        "| map | algorithm | nodes | Eq. 33 | " + " | ".join(f"traj {lb} | sim {lb}" for lb in labels) + " |",
        "|---|---|---:|---:|" + "---:|---:|" * len(labels),
    ]
    for m in maps:
        for alg in ALGORITHMS:
            rows = [r for r in runs if r["world"] == m and r["algorithm"] == alg]
            if not rows:
                continue
            cells = []
            for lb in labels:
                sub = [r for r in rows if r["limits"] == lb]
                cells += [f"{_mean(sub, 'predicted_trajectory_s'):.2f}", f"{_mean(sub, 'simulated_s'):.2f}"]
            first = [r for r in rows if r["limits"] == labels[0]]
            lines.append(
                f"| {m} | {alg} | {_mean(first, 'nodes'):.1f} | {_mean(first, 'predicted_eq33_s'):.2f} | "
                + " | ".join(cells)
                + " |"
            )
    lines += [
        "",
        "## Eq. 33's error: simulated / Eq. 33 - 1, mean over maps and seeds",
        "",
        "| limits | APSO | A* |",
        "|---|---:|---:|",
    ]
    for lb in labels:
        cells = []
        for alg in ALGORITHMS:
            sub = [r for r in runs if r["limits"] == lb and r["algorithm"] == alg]
            cells.append(
                f"{100 * statistics.fmean(r['simulated_s'] / r['predicted_eq33_s'] - 1 for r in sub):+.1f} %"
            )
        lines.append(f"| {lb} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "## Where A*'s extra time comes from (A* minus APSO, simulated, mean over maps) [s]",
        "",
        "Per path the simulated time splits into length / v_m, pauses n t_p, turning I / v_i, the",
        "acceleration overhead of the drives and turns (about one ramp-up and ramp-down per segment),",
        "and the tracking residual. Pauses and overhead scale with the node count.",
        "",
        "| limits | extra total | length | pauses (nodes) | turning | drive overhead | turn overhead "
        "| tracking | share from nodes |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for lb in labels:
        parts = {
            alg: decompose([r for r in runs if r["limits"] == lb and r["algorithm"] == alg])
            for alg in ALGORITHMS
        }
        d = {k: parts["astar"][k] - parts["apso"][k] for k in parts["apso"]}
        node_share = (
            (d["pauses"] + d["drive_overhead"] + d["turn_overhead"]) / d["total"] if d["total"] else 0.0
        )
        lines.append(
            f"| {lb} | {d['total']:+.2f} | {d['length']:+.2f} | {d['pauses']:+.2f} | {d['turning']:+.2f} | "
            f"{d['drive_overhead']:+.2f} | {d['turn_overhead']:+.2f} | {d['tracking']:+.2f} | "
            f"{100 * node_share:.0f} % |"
        )
    lines.append("")
    lines.append("![Eq. 33, trajectory and simulated time per map](eq33_vs_physics.png)")
    lines.append("")
    return "\n".join(lines)


def decompose(rows: list[dict]) -> dict:
    lim = RobotLimits()
    return {
        "total": _mean(rows, "simulated_s"),
        "length": statistics.fmean(r["length_m"] / lim.v_m_mps for r in rows),
        "pauses": statistics.fmean(r["nodes"] * lim.t_p_s for r in rows),
        "turning": statistics.fmean(r["turn_rad"] / lim.v_i_radps for r in rows),
        "drive_overhead": _mean(rows, "overhead_drives_s"),
        "turn_overhead": _mean(rows, "overhead_turns_s"),
        "tracking": statistics.fmean(r["simulated_s"] - r["predicted_trajectory_s"] for r in rows),
    }


def figure(runs: list[dict], path: Path) -> None:
    maps = list(dict.fromkeys(r["world"] for r in runs))
    sweep = [r for r in runs if r["limits"] != "default"]
    fig, axes = plt.subplots(2, 3, figsize=(13, 7.5), sharex=True, constrained_layout=True)
    colours = {"apso": "tab:blue", "astar": "tab:red"}
    for ax, m in zip(axes.flat, maps, strict=False):
        for alg in ALGORITHMS:
            rows = [r for r in sweep if r["world"] == m and r["algorithm"] == alg]
            acc = sorted({r["a_max_mps2"] for r in rows})
            traj = [_mean([r for r in rows if r["a_max_mps2"] == a], "predicted_trajectory_s") for a in acc]
            sim = [_mean([r for r in rows if r["a_max_mps2"] == a], "simulated_s") for a in acc]
            eq33 = _mean(rows, "predicted_eq33_s")
            c = colours[alg]
            name = "A*" if alg == "astar" else "APSO"
            ax.axhline(eq33, color=c, ls=":", lw=1.5, label=f"{name} Eq. 33")
            ax.plot(acc, traj, color=c, ls="--", marker="o", ms=4, label=f"{name} trajectory")
            ax.plot(acc, sim, color=c, ls="-", marker="x", ms=6, label=f"{name} simulated")
        ax.set_title(m)
        ax.set_xlabel("a_max [m/s$^2$] (alpha_max = pi a_max)")
        ax.set_ylabel("motion time [s]")
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(maps) :]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=7, ncol=2)
    fig.suptitle("Eq. 33 (infinite acceleration) vs ruckig trajectory vs PyBullet execution, mean over seeds")
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
