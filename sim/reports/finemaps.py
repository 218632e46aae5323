"""The fine-map table of issue 17: `scripts/bench_planner.py --only fine_maps` JSON as Markdown.

Per map (Nav2's warehouse and depot, turtlebot3, aws at 0.02 and 0.05 m) and planner: the
median over the far-apart pairs of each pair's median planning time, the slowest pair, how
many runs found a path, and the cost gap (Eq. 33, or the problem's objective) to `optimal` on
each pair: median and worst over the pairs. A sampling planner (rrt, birrt, prm) that missed a
run (out of its budget) is listed with its misses, and one whose pair median ran past its
budget is marked so; its times and gaps are of the runs that found a path. Nothing here
re-measures: the figures are the bench's.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from sim.outfile import write_text

MAP_TITLES = {
    "nav2_warehouse": "Nav2 warehouse",
    "nav2_depot": "Nav2 depot",
    "turtlebot3_world": "turtlebot3 world",
    "aws_0.02": "aws small warehouse",
    "aws_0.05": "aws small warehouse",
}
_META = ("clearance_m", "pairs", "seeds", "once", "load_average", "load_average_end")


class FineMapsError(ValueError):
    """The input is not a fine_maps section of bench_planner.py (the message says why)."""


def fine_maps_section(doc) -> dict:
    """The `fine_maps` section of a bench_planner.py document (or the section itself), checked."""
    if not isinstance(doc, dict):
        raise FineMapsError(f"expected a JSON object, got {type(doc).__name__}")
    section = doc.get("fine_maps", doc)
    if not isinstance(section, dict) or "clearance_m" not in section:
        raise FineMapsError("no fine_maps section (run scripts/bench_planner.py --only fine_maps)")
    maps = {k: v for k, v in section.items() if k not in _META and k != "load_1min"}
    if not maps:
        raise FineMapsError("the fine_maps section holds no map")
    for name, row in maps.items():
        if not isinstance(row, dict) or "size" not in row or "cell_size_m" not in row:
            raise FineMapsError(f"map {name!r}: no size or cell_size_m")
        planners = _planners(row)
        if not planners:
            raise FineMapsError(f"map {name!r}: no planner")
        for alg in planners:
            for key in ("median_s", "max_s", "pair_median_s", "pair_cost_s"):
                if key not in row[alg]:
                    raise FineMapsError(f"map {name!r}, planner {alg!r}: no {key}")
    return section


def merge(docs: list) -> dict:
    """One document from several bench runs over different maps (e.g. run in parallel): their
    maps side by side; the runs must share clearance, pairs, seeds and `--once`, and no map may
    come twice."""
    if not docs:
        raise FineMapsError("no input")
    sections = [fine_maps_section(d) for d in docs]
    merged = {k: sections[0][k] for k in _META if k in sections[0]}
    for k, sec in enumerate(sections):
        for key in _META:
            if sec.get(key) != merged.get(key):
                got, first = sec.get(key), merged.get(key)
                raise FineMapsError(f"input {k + 1} has {key} {got!r}, the first {first!r}")
        for name, row in sec.items():
            if name in _META or name == "load_1min":
                continue
            if name in merged:
                raise FineMapsError(f"map {name!r} is in more than one input")
            merged[name] = row
    first = docs[0] if isinstance(docs[0], dict) else {}
    return {"machine": first.get("machine"), "fine_maps": merged}


def _planners(row: dict) -> list[str]:
    return [k for k, v in row.items() if isinstance(v, dict) and "median_s" in v]


def _num(x, digits: int) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return f"{x:.{digits}f}"


def _time(s: float) -> str:
    return f"{s * 1000:.0f} ms" if s < 1 else f"{s:.2f} s"


def _solved(entry: dict, pairs: int) -> tuple[int, int]:
    runs = entry.get("runs_per_pair", 1)
    solved = entry.get("pair_solved", [runs] * pairs)
    return int(sum(solved)), runs * pairs


def planner_row(alg: str, entry: dict, pairs: int) -> list[str]:
    got, total = _solved(entry, pairs)
    gaps = entry.get("gap_pct")
    per_pair = "reference" if alg == "optimal" else (
        " / ".join(_num(g, 2) for g in gaps) if gaps is not None else "–")
    limit = entry.get("time_limit_s")
    name = f"`{alg}`"
    if got < total:
        within = f" within its {limit:g} s" if limit else ""
        name += f" (missed {total - got} of {total}{within})"
    over = sum(t > limit for t in entry["pair_median_s"]) if limit else 0
    if over:  # found a path, but after its budget ran out (PRM answers from the roadmap it has)
        name += f" (over its {limit:g} s budget on {over} of {len(entry['pair_median_s'])} pairs)"
    return [
        name, _time(entry["median_s"]), _time(entry["max_s"]), f"{got}/{total}",
        "–" if alg == "optimal" else _num(entry.get("median_gap_pct"), 2),
        "–" if alg == "optimal" else _num(entry.get("max_gap_pct"), 2),
        per_pair,
    ]


def markdown(doc: dict, command: str = "") -> str:
    """The report for a bench_planner.py document (see the module docstring)."""
    section = fine_maps_section(doc)
    pairs = int(section.get("pairs", 0))
    lines = ["# Fine ROS maps: planning time and cost gap to `optimal` (issue 17)", ""]
    if command:
        lines += [f"Command: `{command}`", ""]
    machine = doc.get("machine") if isinstance(doc, dict) else None
    seeds = section.get("seeds")
    once = ", ".join(f"`{a}`" for a in section.get("once", [])) or "none"
    lines += [
        f"Clearance {section['clearance_m']:g} m; {pairs} far-apart pairs per map "
        f"(`worlds.generate.far_apart_cells`, pair k from seed k); planner seeds per pair: "
        f"{seeds}, except the deterministic planners run once per pair: {once}.",
        "",
        "Time: `planning_time_s`, the median over the pairs of each pair's median, and the "
        "slowest pair. Gap: the pair's median cost (Eq. 33 at the clearance) over `optimal`'s "
        "on the same pair, in per cent; median and worst over the pairs, then per pair. A "
        "sampling planner's budget is wall time; its misses are counted, and its times and "
        "gaps are over the runs that found a path.",
        "",
    ]
    if machine:
        lines += [f"Machine: {machine.get('cpus')} CPUs, Python {machine.get('python')}, "
                  f"{machine.get('platform')}.", ""]
    head = ["planner", "median time", "slowest pair", "solved", "median gap %", "worst gap %",
            "gap per pair %"]
    for name, row in section.items():
        if name in _META or name == "load_1min" or not isinstance(row, dict):
            continue
        title = MAP_TITLES.get(name, name)
        w, h = row["size"]
        load = f"; load average {row['load_1min']:g} after it" if "load_1min" in row else ""
        lines += [f"## {title}, {row['cell_size_m']:g} m ({w} x {h} cells{load})", ""]
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for alg in _planners(row):
            lines.append("| " + " | ".join(planner_row(alg, row[alg], pairs)) + " |")
        lines.append("")
    return "\n".join(lines)


def write(doc: dict, out_dir: str | Path, command: str = "") -> tuple[Path, Path]:
    """docs/results/fine_maps.md and fine_maps.json (the section as measured) in `out_dir`."""
    text = markdown(doc, command)  # checks the input before anything is written
    out = Path(out_dir)
    section = {"machine": doc.get("machine"), "fine_maps": fine_maps_section(doc)}
    js = write_text(out / "fine_maps.json", json.dumps(section, indent=1) + "\n")
    md = write_text(out / "fine_maps.md", text)
    return md, js
