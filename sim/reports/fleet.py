"""The report of a fleet batch (`apso fleet batch`): safety, prediction and waits against N, per
map and scenario type, as Markdown, a CSV of every row and one PNG figure.

Groups are (map, scenario type, delays or not, N). Per group:

- safety: runs, runs that are `ok` (every robot arrived, no contact, no deadlock), robot-robot
  and robot-world contact episodes, deadlocks, release violations, the other statuses;
- prediction: median and max |predicted - simulated| / simulated makespan [%] over the `ok`
  runs. Without delays this is the prediction made before the run. With delays, the first
  prediction cannot know the stalls, so the report gives beside it the re-prediction made at
  the last stall's onset (the one that knew every stall; max |error| over the runs). The
  earlier re-predictions cannot know the stalls still to come; `scripts/bench_fleet.py
  --prefix-check` checks each against the same run with only the stalls before it;
- waits: total wait per robot [s] (median over runs), and the naive predictions' errors
  (MAPF steps x cell / v, Eq. 33, executed time alone; median over runs);
- speed: median wall time per run and real-time factor.

Outputs in `outdir`: `{prefix}.md`, `{prefix}.csv`, `{prefix}.png` (unless figures=False).
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass
from pathlib import Path

from sim.batch.fleet_task import fleet_row_key, validate_fleet_row
from sim.batch.results_file import scan, warn_malformed
from sim.outfile import write_text
from sim.reports.csvfile import write_csv


@dataclass(frozen=True)
class FleetReport:
    groups: list[dict]
    rows: int
    statuses: dict
    outputs: dict

    def to_dict(self) -> dict:
        return {"rows": self.rows, "statuses": self.statuses, "groups": self.groups, "outputs": self.outputs}


def _median(xs) -> float | None:
    xs = [x for x in xs if x is not None and math.isfinite(x)]
    return statistics.median(xs) if xs else None


def _max(xs) -> float | None:
    xs = [x for x in xs if x is not None and math.isfinite(x)]
    return max(xs) if xs else None


def group_rows(rows: list[dict]) -> list[dict]:
    """The per-(map, scenario type, delays, N) numbers (module docstring), in report order."""
    groups: dict[tuple, list[dict]] = {}
    maps = list(dict.fromkeys(r["map"] for r in rows))
    for r in rows:
        groups.setdefault((r["map"], r["scen_type"], r["delays"] > 0, r["agents"]), []).append(r)
    out = []
    for key in sorted(groups, key=lambda k: (maps.index(k[0]), _rank(k[1]), k[1], k[2], k[3])):
        rs = groups[key]
        ok = [r for r in rs if r["status"] == "ok"]
        ran = [r for r in rs if r["predicted_makespan_s"] is not None and r["status"] != "crash"]
        statuses: dict[str, int] = {}
        for r in rs:
            statuses[r["status"]] = statuses.get(r["status"], 0) + 1
        errs = [abs(r["makespan_error_pct"]) for r in ok if r["makespan_error_pct"] is not None]
        repred = [abs(v) for r in ok if r["repredictions"]
                  for v in (r["repredictions"].get("after_last_stall_error_pct"),) if v is not None]
        naive = {}
        for r in ok:
            for name, e in (r["naive"] or {}).items():
                naive.setdefault(name, []).append(e)
        out.append(
            {
                "map": _map_label(key[0]),
                "scen_type": key[1],
                "delayed": key[2],
                "agents": key[3],
                "runs": len(rs),
                "ok": len(ok),
                "statuses": statuses,
                "delays": sorted({r["delays"] for r in rs}),
                "contacts_robot_robot": sum(r["contacts_robot_robot"] or 0 for r in ran),
                "contacts_robot_world": sum(r["contacts_robot_world"] or 0 for r in ran),
                "deadlocks": sum(bool(r["deadlock"]) for r in ran),
                "release_violations": sum(r["release_violations"] or 0 for r in ran),
                "makespan_error_pct_median": _median(errs),
                "makespan_error_pct_max": _max(errs),
                "arrival_error_p95_s_max": _max([(r["arrival_error_s"] or {}).get("p95") for r in ok]),
                "reprediction_error_pct_max": _max(repred),
                "wait_per_robot_s_median": _median([r["waits"]["total_s"] / r["agents"] for r in ran]),
                "predicted_makespan_s_median": _median([r["predicted_makespan_s"] for r in ran]),
                "simulated_makespan_s_median": _median([r["simulated_makespan_s"] for r in ok]),
                "naive_error_pct_median": {k: _median(v) for k, v in naive.items()},
                "wall_time_s_median": _median([r["wall_time_s"] for r in rs]),
                "real_time_factor_median": _median([r["real_time_factor"] for r in ran]),
                "load_avg_1min_median": _median([r.get("load_avg_1min") for r in rs]),
            }
        )
    return out


def _map_label(name: str) -> str:
    """A map as the tables show it: its name (a file's stem)."""
    return Path(name).name.removesuffix(".map")


def _rank(scen_type: str) -> int:
    return {"random": 0, "even": 1}.get(scen_type, 2)


def _f(x, digits: int = 2) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


def _table(head: list[str], body: list[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    return lines + ["| " + " | ".join(row) + " |" for row in body]


def _group_table(groups: list[dict], head: list[str], cells) -> list[str]:
    """A table of one line per group: its key (map, scenario type, delays, N), then `cells(g)`."""
    return _table(
        ["map", "scen", "delays", "N", *head],
        [[g["map"], g["scen_type"], "/".join(str(d) for d in g["delays"]), str(g["agents"]), *cells(g)]
         for g in groups],
    )


def _others(statuses: dict) -> str:
    rest = {k: v for k, v in statuses.items() if k != "ok"}
    return ", ".join(f"{k} {v}" for k, v in sorted(rest.items())) or "-"


def markdown(groups: list[dict], rows: list[dict], header: str = "", figure: str | None = None) -> str:
    lines = ["# Fleet batch: safety, prediction and waits against N", ""]
    if header:
        lines += [header, ""]
    total = len(rows)
    ok = sum(r["status"] == "ok" for r in rows)
    contacts = sum((r["contacts_robot_robot"] or 0) + (r["contacts_robot_world"] or 0) for r in rows)
    dead = sum(bool(r["deadlock"]) for r in rows)
    lines += [
        f"{total} runs: {ok} ok (every robot arrived, no contact, no deadlock); {contacts} contact "
        f"episodes and {dead} deadlocks in all.",
        "",
    ]
    lines += ["## Safety", ""]
    lines += _group_table(
        groups,
        [
            "runs",
            "ok",
            "contacts r-r / r-w",
            "deadlocks",
            "release violations",
            "other statuses",
        ],
        lambda g: [
            str(g["runs"]),
            str(g["ok"]),
            f"{g['contacts_robot_robot']} / {g['contacts_robot_world']}",
            str(g["deadlocks"]),
            str(g["release_violations"]),
            _others(g["statuses"]),
        ],
    )
    lines += [
        "",
        "## Prediction and waits",
        "",
        "|error| of the makespan predicted before the run, over the ok runs (with delays it cannot "
        "know the stalls: read beside it the re-prediction at the last stall, which knew them "
        "all). Naive: the makespan predictions users get today, median signed error.",
        "",
    ]
    naive_names = list(dict.fromkeys(n for g in groups for n in g["naive_error_pct_median"]))
    lines += _group_table(
        groups,
        [
            "predicted [s]",
            "simulated [s]",
            "median / max \\|error\\| %",
            "arrival p95 [s] (max)",
            "re-prediction at the last stall \\|error\\| % (max)",
            "wait per robot [s]",
            *[f"{n} %" for n in naive_names],
            "wall [s]",
            "RTF",
            "load",
        ],
        lambda g: [
            _f(g["predicted_makespan_s_median"]),
            _f(g["simulated_makespan_s_median"]),
            f"{_f(g['makespan_error_pct_median'], 3)} / {_f(g['makespan_error_pct_max'], 3)}",
            _f(g["arrival_error_p95_s_max"], 3),
            _f(g["reprediction_error_pct_max"], 3),
            _f(g["wait_per_robot_s_median"]),
            *[_f(g["naive_error_pct_median"].get(n), 1) for n in naive_names],
            _f(g["wall_time_s_median"], 0),
            _f(g["real_time_factor_median"]),
            _f(g["load_avg_1min_median"], 1),
        ],
    )
    if figure:
        lines += ["", f"![success, makespan error and waits against N]({figure})"]
    failed = [r for r in rows if r["status"] != "ok"]
    if failed:
        lines += ["", "## Runs that did not end ok", ""]
        lines += _table(
            ["map", "scen", "N", "seed", "delays", "status", "error"],
            [
                [
                    _map_label(r["map"]),
                    r["scen_type"],
                    str(r["agents"]),
                    str(r["seed"]),
                    str(r["delays"]),
                    r["status"],
                    (r["error"] or "").replace("|", "/")[:160],
                ]
                for r in failed
            ],
        )
    return "\n".join(lines) + "\n"


def _csv_rows(rows: list[dict]) -> list[dict]:
    head = [
        "map",
        "scen",
        "scen_type",
        "agents",
        "model",
        "solver",
        "seed",
        "delays",
        "delay_s",
        "status",
        "predicted_makespan_s",
        "simulated_makespan_s",
        "makespan_error_pct",
        "arrival_error_p95_s",
        "reprediction_max_abs_error_pct",
        "reprediction_after_last_stall_error_pct",
        "contacts_robot_robot",
        "contacts_robot_world",
        "deadlock",
        "release_violations",
        "total_wait_s",
        "planning_time_s",
        "wall_time_s",
        "real_time_factor",
    ]
    body = []
    for r in rows:
        plan = r["plan"] or {}
        body.append(
            [
                r["map"],
                r["scen"],
                r["scen_type"],
                r["agents"],
                r["model"],
                r["solver"],
                r["seed"],
                r["delays"],
                "" if r["delay_s"] is None else f"{r['delay_s'][0]:g}:{r['delay_s'][1]:g}",
                r["status"],
                r["predicted_makespan_s"],
                r["simulated_makespan_s"],
                r["makespan_error_pct"],
                (r["arrival_error_s"] or {}).get("p95"),
                (r["repredictions"] or {}).get("max_abs_error_pct"),
                (r["repredictions"] or {}).get("after_last_stall_error_pct"),
                r["contacts_robot_robot"],
                r["contacts_robot_world"],
                r["deadlock"],
                r["release_violations"],
                (r["waits"] or {}).get("total_s"),
                plan.get("planning_time_s"),
                r["wall_time_s"],
                r["real_time_factor"],
            ]
        )
    return [dict(zip(head, b, strict=True)) for b in body]


def figure(groups: list[dict], path: Path) -> Path:
    """Three panels against N: share of ok runs, |makespan error| (median and max, without
    delays; the re-prediction at the last stall, max, with delays), wait per robot. One colour
    per map, solid for random and dashed for even scenarios, circles without delays and crosses
    with."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sim.outfile import save_figure

    maps = list(dict.fromkeys(g["map"] for g in groups))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6))
    series: dict[tuple, list[dict]] = {}
    for g in groups:
        series.setdefault((g["map"], g["scen_type"], g["delayed"]), []).append(g)
    for (m, scen, delayed), gs in series.items():
        gs = sorted(gs, key=lambda g: g["agents"])
        n = [g["agents"] for g in gs]
        style = dict(
            color=colours[maps.index(m) % len(colours)],
            linestyle="-" if scen == "random" else "--",
            marker="x" if delayed else "o",
        )
        label = f"{m} {scen}{' +delays' if delayed else ''}"
        axes[0].plot(n, [g["ok"] / g["runs"] for g in gs], label=label, **style)
        if delayed:
            err = [g["reprediction_error_pct_max"] for g in gs]
            axes[1].plot(n, [math.nan if e is None else e for e in err], **style)
        else:
            med = [g["makespan_error_pct_median"] for g in gs]
            axes[1].plot(n, [math.nan if e is None else e for e in med], **style)
            mx = [g["makespan_error_pct_max"] for g in gs]
            axes[1].plot(
                n, [math.nan if e is None else e for e in mx], alpha=0.35, **{**style, "marker": "^"}
            )
        axes[2].plot(
            n,
            [math.nan if g["wait_per_robot_s_median"] is None else g["wait_per_robot_s_median"] for g in gs],
            **style,
        )
    axes[0].set(
        title="runs ok (all arrived, no contact, no deadlock)",
        xlabel="robots N",
        ylabel="share",
        ylim=(-0.05, 1.05),
    )
    axes[1].set(
        title="|makespan error| %: o median, ^ max (no delays);\nx re-prediction at the last stall (max)",
        xlabel="robots N",
        ylabel="%",
    )
    axes[2].set(title="wait per robot (median over runs)", xlabel="robots N", ylabel="s")
    for ax in axes:
        ax.grid(alpha=0.3)
        ns = sorted({g["agents"] for g in groups})
        ax.set_xticks(ns)
    axes[0].legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    out = save_figure(fig, path, dpi=110)
    plt.close(fig)
    return out


def fleet_rows(results: str | Path) -> tuple[list[dict], int]:
    """The unique fleet rows of a results file (the first of a key wins) and the malformed count."""
    found = scan(results, validate_fleet_row)
    warn_malformed(results, found)
    seen, rows = set(), []
    for r in found.rows:
        k = fleet_row_key(r)
        if k not in seen:
            seen.add(k)
            rows.append(r)
    return rows, len(found.malformed)


def _invocations(results) -> list[str]:
    """One line per recorded `apso fleet batch` invocation: its values, rows added, wall time and
    the load average when it started."""
    from sim.provenance import read_provenance

    out = []
    for rec in read_provenance(results):
        st = dict(rec.get("settings") or {})
        load = st.pop("load_avg", None)
        st.pop("command", None)
        what = "; ".join(f"{k} {','.join(map(str, v)) if isinstance(v, list) else v}" for k, v in st.items())
        wall = rec.get("wall_time_s")
        out.append(
            f"- Invocation {rec.get('created_utc', '?')}: {what}; {rec.get('runs_added', 0)} runs added"
            + ("" if wall is None else f" in {wall:.0f} s")
            + ("" if load is None else f"; load at start {load}")
            + ("; stopped before the end (interrupted)" if rec.get("interrupted") else "")
        )
    return out


def build_fleet_report(
    results: str | Path,
    outdir: str | Path,
    figures: bool = True,
    prefix: str = "fleet_batch",
    header: str | None = None,
) -> FleetReport:
    """Write the report of `results` into `outdir` (module docstring)."""
    rows, _ = fleet_rows(results)
    if not rows:
        if not Path(results).is_file():
            raise ValueError(f"results file {str(results)!r} does not exist")
        raise ValueError(f"{results}: no fleet rows (write them with apso fleet batch)")
    outdir = Path(outdir)
    if outdir.exists() and not outdir.is_dir():
        raise ValueError(f"report folder {str(outdir)!r} is not a directory")
    outdir.mkdir(parents=True, exist_ok=True)
    groups = group_rows(rows)
    if header is None:
        from sim.provenance import provenance_header
        from sim.reports.experiment import rows_provenance_lines

        header = "\n".join(
            [
                provenance_header(command="apso fleet batch report"),
                rows_provenance_lines(results),
                *_invocations(results),
            ]
        )
    outputs = {}
    if figures:
        outputs["figure"] = str(figure(groups, outdir / f"{prefix}.png"))
    md = markdown(groups, rows, header, f"{prefix}.png" if figures else None)
    outputs["markdown"] = str(write_text(outdir / f"{prefix}.md", md))
    write_csv(outdir / f"{prefix}.csv", _csv_rows(rows))
    outputs["csv"] = str(outdir / f"{prefix}.csv")
    statuses: dict[str, int] = {}
    for r in rows:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    return FleetReport(groups, len(rows), statuses, outputs)


__all__ = ["FleetReport", "build_fleet_report", "fleet_rows", "group_rows", "markdown"]
