"""Write docs/results/fine_maps.md (+ fine_maps.json) from `bench_planner.py --only fine_maps` JSON.

    nice -n 10 python scripts/bench_planner.py --only fine_maps --once astar,thetastar,optimal \\
        > /tmp/fine.json
    python scripts/fine_maps_report.py /tmp/fine.json [more.json ...] [--out docs/results]
                                       [--command "..."]

Each input is the bench's whole JSON document (or its `fine_maps` section); `-` reads stdin.
Several inputs (runs over different maps, e.g. in parallel, with the same settings) are merged.
Bad input is one line on stderr and exit status 2, with nothing written.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from sim.outfile import OutputError
from sim.reports.finemaps import FineMapsError, merge, write

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_COMMAND = ("python scripts/bench_planner.py --only fine_maps --once astar,thetastar,optimal")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("json", nargs="+", help="bench_planner.py output (files, or - for stdin)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "results"), help="folder of the two files")
    ap.add_argument("--command", default=DEFAULT_COMMAND, help="the bench command, quoted in the report")
    args = ap.parse_args(argv)
    docs = []
    src = args.json[0]
    try:
        for src in args.json:
            text = sys.stdin.read() if src == "-" else Path(src).read_text(encoding="utf-8")
            docs.append(json.loads(text))
        src = ", ".join(args.json)
        md, js = write(merge(docs), args.out, args.command)
    except OutputError as exc:  # names the file it could not write
        print(f"fine_maps_report: {exc}", file=sys.stderr)
        return 2
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, FineMapsError) as exc:
        print(f"fine_maps_report: {src}: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    print(f"wrote {md} and {js}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
