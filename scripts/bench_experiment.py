"""Throughput of `apso experiment` on the local pool: 1 worker against N, from a cold start.

    python scripts/bench_experiment.py [--seeds 40] [--workers 1,2] [--repeat 2]
                                       [--start-method auto|fork|spawn] [--maps ...] [--algorithms ...]

Each measurement is a fresh `python -m sim.cli experiment ... --workers W` on a new results
file (imports, validation, warm-up and the fsyncs included), timed from outside; worker counts
alternate within each repeat so slow drifts in machine load hit them alike. An unmeasured 1-seed
batch runs first (`--no-warm-up` skips it): a one-time kernel build inside the first measured
repeat once made it 69 s instead of 29 s. The default batch
is issue 10's: 6 paper maps x apso, astar, thetastar, optimal, birrt x 40 seeds = 1,200 runs.
Prints one JSON object: every measurement, per worker count the median wall time and runs/s,
the CPU seconds the run used, how many cores other processes took meanwhile (from /proc/stat:
the machine is shared, so read each ratio with it), and the ratio of N workers' throughput to
1 worker's against the 1.7 target (`ratio`: wall time from outside, the target's measure;
`ratio_runner_wall`: the runner's own wall time, without interpreter start-up and exit;
`ratio_steady`: rows per second from the first row on, once the pool is warm).

`--profile` shows what bounds the ratio instead (issue 17), from CPU time, which a shared
machine disturbs far less than wall time: each worker count runs in a fresh process that
times its imports, its warm-up and the runner from inside and reads the pool's `PoolStats`
(`sim.batch.local_pool.last_stats`): CPU per run in 1 worker and inside N workers (their
ratio is the inflation from sharing caches and memory), the parent's busy time (reading,
unpickling and writing rows) and the imbalance of the last chunks. `bounds` projects a quiet
machine's ratio from those: T1 = serial + n c1, TN = serial + n cN / N + imbalance / 2.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MAPS = ("map1", "map2", "map3", "map4", "map5", "map6")
ALGORITHMS = ("apso", "astar", "thetastar", "optimal", "birrt")
TARGET = 1.7


def _children_cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _machine_busy_s() -> float | None:
    """CPU seconds all processes have used since boot (/proc/stat; None elsewhere)."""
    try:
        fields = [int(v) for v in open("/proc/stat").readline().split()[1:]]
    except (OSError, ValueError):
        return None
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0)  # idle + iowait
    return (sum(fields[:8]) - idle) / os.sysconf("SC_CLK_TCK")


def warm_up_batch(args: argparse.Namespace, tmp: Path) -> float | None:
    """The batch with one seed and one worker, not counted (None with --no-warm-up): one-time
    kernel builds and cold file caches land here instead of in the first measured repeat."""
    if args.no_warm_up:
        return None
    wall = measure(argparse.Namespace(**{**vars(args), "seeds": 1}), 1, tmp / "warm.jsonl")["wall_s"]
    print(f"warm-up (1 seed, 1 worker, not counted): {wall:.2f} s", file=sys.stderr)
    return wall


def measure(args: argparse.Namespace, workers: int, out: Path) -> dict:
    cmd = [
        sys.executable, "-m", "sim.cli", "experiment", "--worlds", ",".join(args.maps),
        "--algorithms", ",".join(args.algorithms), "--seeds", str(args.seeds), "--out", str(out),
        "--workers", str(workers), "--start-method", args.start_method, "--clearance", str(args.clearance),
        "--no-progress", "--json",
    ]
    path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p)
    env = {**os.environ, "PYTHONPATH": path}
    cpu0, busy0 = _children_cpu_s(), _machine_busy_s()
    t0 = time.perf_counter()
    done = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    cpu, busy1 = _children_cpu_s() - cpu0, _machine_busy_s()
    # What other processes used meanwhile, in cores: the machine is shared.
    others = None if busy0 is None else max(0.0, (busy1 - busy0) - cpu) / wall
    if done.returncode != 0:
        raise SystemExit(f"bench_experiment: the experiment failed: {done.stderr.strip()}")
    summary = json.loads(done.stdout)["experiment"]
    return {
        "workers": workers,
        "wall_s": wall,
        "runs": summary["ran"],
        "runs_per_s": summary["ran"] / wall,
        "cpu_s": cpu,
        "other_processes_cores": others,
        "runner_wall_s": summary["wall_time_s"],
        # rows per second once the first row is in: the warm pool's own throughput
        "steady_runs_per_s": (summary["ran"] - 1) / (summary["wall_time_s"] - summary["first_row_s"]),
        "start_method": summary["start_method"],
        "failed": summary["failed"],
        "invalid": summary["invalid"],
    }


def profile_child(args: argparse.Namespace, workers: int, out: Path) -> dict:
    """One batch in this (fresh) process, timed from inside: the imports, the warm-up, the
    runner, and with a pool its `PoolStats` (the workers' CPU per item, the parent's wait).
    The warm-up runs here first, so with 1 worker the runner's CPU is the items' and the
    rows' writing, the same split the pool's statistics give for N."""
    t0, c0 = time.perf_counter(), time.process_time()
    from sim.batch import local_pool
    from sim.batch.experiment import ExperimentSpec, plan_tasks, run_experiment, warm_up

    spec = ExperimentSpec(tuple(args.maps), tuple(args.algorithms), tuple(range(args.seeds)), args.clearance)
    import_s, import_cpu = time.perf_counter() - t0, time.process_time() - c0
    t1, c1 = time.perf_counter(), time.process_time()
    tasks = plan_tasks(spec)
    first: dict = {}
    for t in tasks:
        first.setdefault(t.algorithm, t)
    warm_up(list(first.values()))
    warm_s, warm_cpu = time.perf_counter() - t1, time.process_time() - c1
    t2, c2 = time.perf_counter(), time.process_time()
    summary = run_experiment(spec, out, workers=workers, progress=False, start_method=args.start_method)
    runner_s, runner_cpu = time.perf_counter() - t2, time.process_time() - c2
    stats = local_pool.last_stats() if workers > 1 else None
    doc = {
        "workers": workers, "runs": summary.ran, "start_method": summary.start_method,
        "import_s": import_s, "import_cpu_s": import_cpu, "warm_up_s": warm_s, "warm_up_cpu_s": warm_cpu,
        "runner_s": runner_s, "runner_parent_cpu_s": runner_cpu,
        "load_1min": os.getloadavg()[0],
    }
    if stats is not None:
        st = stats.to_dict()
        doc["pool"] = st
        doc["worker_cpu_per_run_ms"] = 1000 * sum(st["run_cpu_s"]) / max(sum(st["items"]), 1)
        doc["parent_busy_s"] = st["wall_s"] - st["parent_wait_s"]
        doc["imbalance_s"] = max(st["last_result_s"]) - min(st["last_result_s"])
    else:
        doc["cpu_per_run_ms"] = 1000 * runner_cpu / max(summary.ran, 1)
    return doc


def profile(args: argparse.Namespace, counts: list[int]) -> dict:
    """`--profile`: each worker count in a fresh process (`--profile-child`), alternating over
    `--repeat`; then what bounds N workers against 1 (see the module docstring)."""
    runs = []
    with tempfile.TemporaryDirectory(prefix="bench_experiment_") as tmp:
        warm_up_batch(args, Path(tmp))
        for rep in range(args.repeat):
            for w in counts:
                cmd = [sys.executable, str(Path(__file__).resolve()), "--profile-child", str(w),
                       "--profile-out", str(Path(tmp) / f"p{rep}_w{w}.jsonl"), "--seeds", str(args.seeds),
                       "--maps", ",".join(args.maps), "--algorithms", ",".join(args.algorithms),
                       "--start-method", args.start_method, "--clearance", str(args.clearance)]
                env = {**os.environ, "PYTHONPATH": os.pathsep.join(
                    p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p)}
                cpu0, busy0 = _children_cpu_s(), _machine_busy_s()
                t0 = time.perf_counter()
                done = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
                wall = time.perf_counter() - t0
                cpu, busy1 = _children_cpu_s() - cpu0, _machine_busy_s()
                if done.returncode != 0:
                    raise SystemExit(f"bench_experiment: the profiled batch failed: {done.stderr.strip()}")
                doc = json.loads(done.stdout)
                others = None if busy0 is None else max(0.0, (busy1 - busy0) - cpu) / wall
                doc.update(repeat=rep, wall_s=wall, cpu_s=cpu, other_processes_cores=others)
                runs.append(doc)
                print(f"profile: workers {w} repeat {rep}: {wall:.1f} s wall, {cpu:.1f} s CPU, "
                      f"load {doc['load_1min']:.1f}", file=sys.stderr)
    base = [r for r in runs if r["workers"] == counts[0]]
    out: dict = {"load_before": None, "runs": runs, "bounds": {}}
    per_run_1 = statistics.median(r.get("cpu_per_run_ms", float("nan")) for r in base)
    serial_1 = statistics.median(r["import_cpu_s"] + r["warm_up_cpu_s"] for r in base)
    for w in counts[1:]:
        rs = [r for r in runs if r["workers"] == w]
        per_run_w = statistics.median(r["worker_cpu_per_run_ms"] for r in rs)
        n = rs[0]["runs"]
        # CPU-time model of a quiet machine with N cores: T1 = serial + n c1; TN = serial +
        # (n cN + the parent's CPU during the pool, which shares the cores) / N + half the
        # imbalance of the last chunks.
        parent = statistics.median(r["parent_busy_s"] for r in rs)
        parent_cpu = statistics.median(r["pool"]["parent_cpu_s"] - r["pool"]["parent_init_s"] for r in rs)
        imbalance = statistics.median(r["imbalance_s"] for r in rs)
        t1 = serial_1 + n * per_run_1 / 1000
        tn = serial_1 + (n * per_run_w / 1000 + max(parent_cpu, 0.0)) / w + imbalance / 2
        ideal = t1 / (serial_1 + n * per_run_1 / 1000 / w)
        out["bounds"][f"workers_{w}"] = {
            "cpu_per_run_ms_1_worker": per_run_1,
            "cpu_per_run_ms_in_workers": per_run_w,
            "per_run_cpu_inflation": per_run_w / per_run_1,
            "serial_cpu_s_imports_and_warm_up": serial_1,
            "parent_busy_s": parent,
            "parent_busy_per_run_ms": 1000 * parent / n,
            "parent_cpu_in_pool_s": parent_cpu,
            "imbalance_s": imbalance,
            "projected_ratio_from_cpu": t1 / tn,
            "ideal_ratio_serial_only": ideal,
        }
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=40)
    ap.add_argument("--maps", default=",".join(MAPS))
    ap.add_argument("--algorithms", default=",".join(ALGORITHMS))
    ap.add_argument("--workers", default="1,2", help="worker counts, the first is the baseline")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--no-warm-up", action="store_true",
                    help="skip the unmeasured 1-seed batch that runs first (one-time builds, cold caches)")
    ap.add_argument("--start-method", choices=("auto", "fork", "spawn"), default="auto")
    ap.add_argument("--clearance", type=float, default=0.25)
    ap.add_argument("--profile", action="store_true",
                    help="profile each worker count in-process instead (CPU per run, the parent's wait)")
    ap.add_argument("--profile-child", type=int, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--profile-out", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    args.maps = args.maps.split(",")
    args.algorithms = args.algorithms.split(",")
    counts = [int(w) for w in args.workers.split(",")]
    if args.profile_child is not None:
        print(json.dumps(profile_child(args, args.profile_child, Path(args.profile_out))))
        return 0
    if args.profile:
        load_before = os.getloadavg()
        doc = profile(args, counts)
        doc["load_before"], doc["load_after"] = list(load_before), list(os.getloadavg())
        doc["batch"] = {"maps": args.maps, "algorithms": args.algorithms, "seeds": args.seeds}
        print(json.dumps(doc, indent=1))
        return 0
    load_before = os.getloadavg()
    measurements = []
    with tempfile.TemporaryDirectory(prefix="bench_experiment_") as tmp:
        warm_up_s = warm_up_batch(args, Path(tmp))
        for rep in range(args.repeat):
            for w in counts:
                m = measure(args, w, Path(tmp) / f"r{rep}_w{w}.jsonl")
                m["repeat"] = rep
                m["load_1min_after"] = os.getloadavg()[0]
                measurements.append(m)
                others = m["other_processes_cores"]
                print(f"workers {w} repeat {rep}: {m['wall_s']:.2f} s, {m['runs_per_s']:.1f} runs/s "
                      f"({m['start_method']}, other processes {others:.2f} cores)", file=sys.stderr)
    per = {}
    for w in counts:
        ms = [m for m in measurements if m["workers"] == w]
        wall = statistics.median(m["wall_s"] for m in ms)
        per[f"workers_{w}"] = {
            "wall_s_median": wall,
            "wall_s_all": [m["wall_s"] for m in ms],
            "runs_per_s": ms[0]["runs"] / wall,
            "cpu_s_median": statistics.median(m["cpu_s"] for m in ms),
            "other_processes_cores_max": max(m["other_processes_cores"] or 0.0 for m in ms),
            "start_method": ms[0]["start_method"],
        }
    base = per[f"workers_{counts[0]}"]["runs_per_s"]
    ratios = {f"workers_{w}_vs_{counts[0]}": per[f"workers_{w}"]["runs_per_s"] / base for w in counts[1:]}
    inner = {  # the same without interpreter start-up and exit (the runner's own wall time)
        f"workers_{w}_vs_{counts[0]}": statistics.median(m["runner_wall_s"] for m in measurements
                                                         if m["workers"] == counts[0])
        / statistics.median(m["runner_wall_s"] for m in measurements if m["workers"] == w)
        for w in counts[1:]
    }
    steady = {
        f"workers_{w}_vs_{counts[0]}": statistics.median(m["steady_runs_per_s"] for m in measurements
                                                         if m["workers"] == w)
        / statistics.median(m["steady_runs_per_s"] for m in measurements if m["workers"] == counts[0])
        for w in counts[1:]
    }
    doc = {
        "warm_up_s": warm_up_s,
        "batch": {"maps": args.maps, "algorithms": args.algorithms, "seeds": args.seeds,
                  "runs": len(args.maps) * len(args.algorithms) * args.seeds, "clearance_m": args.clearance},
        "cpus": os.cpu_count(),
        "load_before": list(load_before),
        "load_after": list(os.getloadavg()),
        **per,
        "ratio": ratios,
        "ratio_runner_wall": inner,
        "ratio_steady": steady,
        "target_ratio": TARGET,
        "target_met": all(r >= TARGET for r in ratios.values()),
        "measurements": measurements,
    }
    print(json.dumps(doc, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
