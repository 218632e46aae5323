"""Regenerate `planner/geometry/aot_kernels.json`: which kernels the ahead-of-time module holds.

    python scripts/aot_manifest.py [--check]

Runs, in this process on numba's jit (APSO_AOT=0), the commands whose start-up matters: `apso
plan` with apso, astar, thetastar and optimal on the six paper maps (what `apso plan` and the
1,200-run batch of scripts/bench_experiment.py call), `apso run --world map1 --no-rrd` (the
README's main job) and `apso plan` on Nav2's warehouse map (issue 17's `apso run` pair: a fine
map's coarse start routes call kernels the paper maps never do); records every kernel called
from Python with its argument types (`planner.geometry.jit.record_calls`) and lists every
module that defines a kernel (their sources are part of the modules' tag). A kernel that `apso
plan` (apso) or `apso run` calls is in group "core", the others in "more": two modules, each
built when one of its kernels is first called, so the first command after an install builds
only what it uses. `--check` only says whether the file is up to date. A kernel called with
other types still runs, on numba's jit.
"""

from __future__ import annotations

import argparse
import importlib
import io
import json
import os
import pkgutil
import sys
from contextlib import redirect_stdout
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MAPS = ("map1", "map2", "map3", "map4", "map5", "map6")
ALGORITHMS = ("apso", "astar", "thetastar", "optimal")
# Issue 17's `apso run` on a fine map (scripts/bench_sim.py's nav2_warehouse pair).
NAV2 = ["--world", str(ROOT / "tests" / "data" / "rosmaps" / "nav2_warehouse" / "warehouse.yaml"),
        "--start", "771,135", "--goal", "634,1566"]


def kernel_modules() -> list[str]:
    """Every module of the four packages that defines a kernel (imports them all)."""
    from planner.geometry import jit

    for pkg in ("worlds", "planner", "controller", "sim"):
        mod = importlib.import_module(pkg)
        for info in pkgutil.walk_packages(mod.__path__, pkg + "."):
            if info.name.startswith("planner.geometry.aot") or info.name.endswith("__main__"):
                continue
            try:
                importlib.import_module(info.name)
            except ImportError:  # an optional extra (ray, matplotlib, ...) not installed
                continue
    return sorted({k.py_func.__module__ for k in jit.REGISTRY.values()})


def _calls(commands: list[list[str]]) -> set:
    import sim.cli
    from planner.geometry import jit

    with jit.record_calls() as seen:
        for argv in commands:
            with redirect_stdout(io.StringIO()):
                if sim.cli.main(argv) != 0:
                    raise SystemExit(f"failed: apso {' '.join(argv)}")
    return {(k, a) for k, a in seen if None not in a}


def record() -> list[dict]:
    """The entries, each in group "core" (kernels `apso plan` and `apso run` call: the module the
    first command builds) or "more" (the other planners' kernels, built when first called)."""
    core = _calls([["plan", "--world", m, "--json"] for m in MAPS] + [["run", "--world", "map1", "--no-rrd"]]
                  + [["plan", *NAV2, "--json"]])
    more = _calls([["plan", "--world", m, "--algorithm", a, "--json"] for a in ALGORITHMS for m in MAPS])
    core_kernels = {k for k, _ in core}
    entries = [{"kernel": k, "args": list(a), "group": "core" if k in core_kernels else "more"}
               for k, a in core | more]
    return sorted(entries, key=lambda e: (e["group"], e["kernel"], repr(e["args"])))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="exit 1 when the file is out of date")
    args = ap.parse_args(argv)
    os.environ["APSO_AOT"] = "0"
    sys.path.insert(0, str(ROOT))
    from planner.geometry.aot import MANIFEST

    data = {"modules": kernel_modules(), "kernels": record()}
    text = json.dumps(data, indent=1) + "\n"
    if args.check:
        same = MANIFEST.is_file() and MANIFEST.read_text() == text
        print(json.dumps({"up_to_date": same, "kernels": len(data["kernels"])}))
        return 0 if same else 1
    MANIFEST.write_text(text)
    counts = {"kernels": len(data["kernels"]), "modules": len(data["modules"])}
    print(json.dumps({"written": str(MANIFEST), **counts}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
