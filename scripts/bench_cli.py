"""Start-up benchmark: whole-process wall time of the everyday `apso` commands.

    python scripts/bench_cli.py [--repeats 7] [--cold] [--before-tree DIR]

Each command runs `--repeats` times as a fresh process (warm numba cache, output discarded);
the figure is the median wall time, printed as one JSON object beside `python -c "import
numpy"` measured in the same run (the floor any numpy program pays), with the targets of the
throughput issue. `--cold` also times one run of `apso plan` after deleting the compiled-kernel
caches (numba's and the ahead-of-time module: what a first command on a new machine costs), then
lets the next runs rebuild them.
`--before-tree DIR` (a source tree of an older commit, e.g. `git archive OLD | tar -x -C DIR`)
also times every command from that tree (`python -m sim.cli` with PYTHONPATH=DIR, the same
interpreter and packages), interleaved with this tree's, and reports both and their ratio.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGETS_S = {"worlds": 0.35, "plan": 0.8, "run": 2.0}


def apso_command() -> list[str]:
    """The installed console script next to this interpreter, else `python -m sim.cli`."""
    script = Path(sys.executable).with_name("apso")
    return [str(script)] if script.exists() else [sys.executable, "-m", "sim.cli"]


def wall_s(cmd: list[str], cwd: str, env: dict | None = None) -> float:
    return timed(cmd, cwd, env)[0]


def timed(cmd: list[str], cwd: str, env: dict | None = None) -> tuple[float, float]:
    """(wall, CPU = user + system) seconds of one run of `cmd` as a fresh process."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    if status != 0:
        raise subprocess.CalledProcessError(status, cmd)
    return wall, usage.ru_utime + usage.ru_stime


def clear_kernel_cache() -> int:
    """Delete numba's cache files and the ahead-of-time kernel module of the four packages
    (planner/geometry/aot.py); returns how many files were removed."""
    removed = 0
    for pkg in ("worlds", "planner", "controller", "sim"):
        for pattern in ("__pycache__/*.nb[ic]", "__pycache__/apso_kernels_*"):
            for f in (ROOT / pkg).rglob(pattern):
                f.unlink()
                removed += 1
    return removed


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--cold", action="store_true", help="also time one plan on an empty kernel cache")
    ap.add_argument("--before-tree", metavar="DIR", default=None,
                    help="also time the commands from this source tree (an older commit), interleaved")
    args = ap.parse_args(argv)
    apso = apso_command()
    subcommands = {
        "worlds": ["worlds", "--json"],
        "plan": ["plan", "--world", "map1", "--json"],
        "run": ["run", "--world", "map1", "--no-rrd", "--json"],
    }
    # name -> (argv, environment or None)
    commands: dict[str, tuple[list[str], dict | None]] = {
        "python_import_numpy": ([sys.executable, "-c", "import numpy"], None)
    }
    if args.before_tree is None:
        commands.update({k: ([*apso, *v], None) for k, v in subcommands.items()})
    else:  # both trees the same way: `python -m sim.cli`, the tree first on the path
        before = str(Path(args.before_tree).resolve())
        if not (Path(before) / "sim" / "cli" / "__init__.py").is_file():
            raise SystemExit(f"--before-tree {args.before_tree!r} holds no sim/cli package")
        for label, tree in (("before", before), ("after", str(ROOT))):
            env = {**os.environ, "PYTHONPATH": tree}
            for k, v in subcommands.items():
                commands[f"{k}_{label}"] = ([sys.executable, "-m", "sim.cli", *v], env)
    out: dict = {"command": apso, "repeats": args.repeats, "load_average_1min": os.getloadavg()[0]}
    if args.before_tree is not None:
        out["before_tree"] = args.before_tree
    with tempfile.TemporaryDirectory() as tmp:
        cold = None
        if args.cold:
            plan_cmd, plan_env = commands["plan" if args.before_tree is None else "plan_after"]
            cold = {"cache_files_removed": clear_kernel_cache(), "plan_s": wall_s(plan_cmd, tmp, plan_env)}
        for cmd, env in commands.values():
            wall_s(cmd, tmp, env)  # one untimed run: caches and page cache warm
        samples = {name: [] for name in commands}
        cpu = {name: [] for name in commands}
        for _ in range(args.repeats):  # interleaved, so load hits every command alike
            for name, (cmd, env) in commands.items():
                w, c = timed(cmd, tmp, env)
                samples[name].append(w)
                cpu[name].append(c)
        shutil.rmtree(Path(tmp) / "runs", ignore_errors=True)
    out["load_average_1min_end"] = os.getloadavg()[0]
    out["median_s"] = {k: round(statistics.median(v), 4) for k, v in samples.items()}
    out["median_cpu_s"] = {k: round(statistics.median(v), 4) for k, v in cpu.items()}  # user + system
    out["targets_s"] = TARGETS_S
    label = "" if args.before_tree is None else "_after"
    out["meets_targets"] = {k: out["median_s"][k + label] <= t for k, t in TARGETS_S.items()}
    if args.before_tree is not None:
        out["after_over_before"] = {
            k: round(out["median_s"][f"{k}_after"] / out["median_s"][f"{k}_before"], 4) for k in subcommands
        }
        out["after_over_before_cpu"] = {
            k: round(out["median_cpu_s"][f"{k}_after"] / out["median_cpu_s"][f"{k}_before"], 4)
            for k in subcommands
        }
    out["samples_s"] = {k: [round(x, 4) for x in v] for k, v in samples.items()}
    if cold is not None:
        out["cold_cache"] = cold
    json.dump(out, sys.stdout, indent=1)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
