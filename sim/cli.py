"""The `apso` console script: subcommands `worlds`, `plan`, `run`, `experiment`.

Every subcommand takes `--json` (exactly one JSON object on stdout, logs on stderr). Errors exit
non-zero with one line on stderr, and a traceback only with `--debug`.
"""

from __future__ import annotations

import argparse
import json
import sys

from sim import cli_experiment, cli_plan, cli_run

# Each subcommand module exposes `register(subparsers)`, which adds its parser and sets
# `func(args) -> dict` (the JSON object) and `human(result) -> str` (the text report).
SUBCOMMANDS = [cli_plan, cli_run, cli_experiment]


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line on stderr (the bad value named), exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="apso",
        description=(
            "Warehouse-robot execution stack: plan with APSO (A*-PSO hybrid) or a baseline, "
            "time-parameterise with ruckig, execute headless in PyBullet, record to rerun."
        ),
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in SUBCOMMANDS:
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    try:
        result = args.func(args)
    except KeyboardInterrupt:
        print("apso: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # one clear line, traceback only on --debug
        if args.debug or getattr(args, "debug_sub", False):
            raise
        print(f"apso {args.command}: error: {exc}", file=sys.stderr)
        return 1
    if getattr(args, "json", False):
        json.dump(result, sys.stdout, allow_nan=False)
        sys.stdout.write("\n")
    else:
        print(args.human(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
