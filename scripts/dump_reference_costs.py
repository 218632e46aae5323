"""Dump `optimal`'s costs, to compare the reference before and after a change.

    python scripts/dump_reference_costs.py OUT.json [--sections paper,fine]
    python scripts/dump_reference_costs.py --compare BEFORE.json AFTER.json

`paper`: the six paper worlds at c = 0, 0.25 m and s/2, under Eq. 33 and the executed
objective (36 cases). `fine`: the fine ROS maps of `scripts/bench_planner.py` at c = 0.25 m,
four far-apart pairs each (`worlds.generate.far_apart_cells`, pair k from seed k), Eq. 33.
Each case keeps [cost, nodes, CPU seconds of the plan call]. `--compare` prints every case
whose cost moved by more than 1e-9 relative, the fine-map rows, and the largest move; it exits
1 when a paper-map cost moved.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from planner.problem import Problem
from planner.registry import make_planner
from worlds.catalog import list_worlds, load_world
from worlds.generate import far_apart_cells

sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parent))
from bench_planner import FINE_MAPS  # noqa: E402

REL = 1e-9


def _plan(planner, problem: Problem) -> list:
    planner.warm_up(problem)
    t = time.process_time()
    path = planner.plan(problem, np.random.default_rng(0))
    return [problem.cost_s(path), path.nodes, time.process_time() - t]


def dump(sections: list[str]) -> dict:
    out: dict = {}
    planner = make_planner("optimal")
    if "paper" in sections:
        for w in list_worlds():
            for c in (0.0, 0.25, 0.5 * w.grid.cell_size_m):
                for obj in ("eq33", "executed"):
                    pr = Problem.from_cells(w.grid, w.start_cell, w.goal_cell, c, objective=obj)
                    out[f"{w.name}|{c}|{obj}"] = _plan(planner, pr)
    if "fine" in sections:
        for name, (path, cell) in FINE_MAPS.items():
            grid = load_world(path, cell).grid
            for k in range(4):
                s, g = far_apart_cells(grid, np.random.default_rng(k), 0.25)
                out[f"{name}|{k}"] = _plan(planner, Problem.from_cells(grid, s, g, 0.25))
    return out


def compare(before: dict, after: dict) -> int:
    worst_paper = 0.0
    for key, (cost, nodes, cpu) in before.items():
        if key not in after:
            print(f"{key}: missing after")
            continue
        c2, n2, cpu2 = after[key]
        rel = c2 / cost - 1.0
        paper = key.count("|") == 2
        if paper:
            worst_paper = max(worst_paper, abs(rel))
        if abs(rel) > REL or not paper:
            print(f"{key:32s} {cost:.9f} ({nodes} nodes, {cpu:.2f} s) -> {c2:.9f} ({n2} nodes, {cpu2:.2f} s)"
                  f"  rel {rel:+.2e}{'  MOVED' if abs(rel) > REL else ''}")
    print(f"paper cases: {sum(k.count('|') == 2 for k in before)}, largest |relative move| {worst_paper:.3g}")
    return 1 if worst_paper > REL else 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("files", nargs="+", help="OUT.json, or BEFORE.json AFTER.json with --compare")
    parser.add_argument("--sections", default="paper,fine")
    parser.add_argument("--compare", action="store_true")
    args = parser.parse_args()
    if args.compare:
        if len(args.files) != 2:
            print("--compare takes two files: BEFORE.json AFTER.json", file=sys.stderr)
            return 2
        return compare(*(json.load(open(f)) for f in args.files))
    sections = [s for s in args.sections.split(",") if s]
    bad = [s for s in sections if s not in ("paper", "fine")]
    if bad or len(args.files) != 1:
        print(f"bad sections {bad} or not one output file: {args.files}", file=sys.stderr)
        return 2
    out = dump(sections)
    with open(args.files[0], "w") as fh:
        json.dump(out, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
