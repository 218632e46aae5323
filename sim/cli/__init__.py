"""The `apso` console script: subcommands `worlds`, `map`, `plan`, `run`, `experiment`, `fleet`.

Every subcommand takes `--json` (exactly one JSON object on stdout, logs on stderr). Errors exit
non-zero with one line on stderr, and a traceback only with `--debug`. Building the parser
imports no numba, pybullet, rerun, OMPL or matplotlib: each command imports what it uses.
"""

from __future__ import annotations

import argparse
import os
import sys

from sim.cli import experiment, fleet, map, plan, run, worlds
from sim.cli.output import CommandFailed, render
from sim.cli.types import join_negative_values

# Each subcommand module exposes `register(subparsers)`, which adds its parser and sets
# `func(args) -> dict` (the JSON object) and `human(result) -> str` (the text report).
SUBCOMMANDS = [worlds, map, plan, run, experiment, fleet]


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line on stderr (the bad value named), exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _version() -> str:
    from importlib import metadata

    try:
        return metadata.version("apso-warehouse")
    except metadata.PackageNotFoundError:  # run from a source tree that is not installed
        return "unknown (not installed)"


class _VersionAction(argparse.Action):
    """`--version`: the installed version, looked up only when asked (importlib.metadata's
    lookup costs start-up time every other command would pay)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest=dest, default=default, nargs=0,
                         help=help or "show the version and exit")

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"apso {_version()}")  # on stdout, as argparse's own version action
        parser.exit()


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="apso",
        description=(
            "Warehouse-robot execution stack: plan with APSO (A*-PSO hybrid) or a baseline, "
            "time-parameterise with ruckig, execute headless in PyBullet, record to rerun."
        ),
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    parser.add_argument("--version", action=_VersionAction)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for module in SUBCOMMANDS:
        module.register(sub)
    return parser


def _write(text: str, stream) -> None:
    """Write and flush; a closed pipe (`apso ... | head`) ends the program quietly."""
    try:
        stream.write(text)
        stream.flush()
    except BrokenPipeError:
        # Point stdout at /dev/null so the interpreter's final flush does not fail again.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, stream.fileno())
        raise SystemExit(141) from None  # 128 + SIGPIPE, what a shell reports for `yes | head`
    except OSError as exc:  # stdout on a full disk or device: one line, exit 1
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, stream.fileno())
        print(f"apso: error: cannot write the output: {exc.strerror or exc}", file=sys.stderr)
        raise SystemExit(1) from None


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def main(argv: list[str] | None = None) -> int:
    # rerun's Rust side logs to stderr by itself (a failed write added a coloured "WARN
    # re_sdk::log_sink ... Dropping data" after our one error line); its logger reads RUST_LOG
    # once, when rerun is imported (later, by the command). Off unless the user sets it.
    os.environ.setdefault("RUST_LOG", "off")
    # numpy's OpenBLAS starts a thread per core at import (~70 ms of `apso run`'s start-up on two
    # cores) and its idle threads spin beside the physics and the forked recording writer. Nothing
    # here multiplies matrices big enough to use them, and batch workers are a process per core.
    # Read once, when numpy is first imported (later, by the command); the user's setting wins.
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    parser = build_parser()
    args = parser.parse_args(join_negative_values(sys.argv[1:] if argv is None else list(argv)))
    if args.command is None:
        names = ", ".join(m.__name__.rsplit(".", 1)[-1] for m in SUBCOMMANDS)
        print(f"apso: error: missing command ({names}); try `apso run` or `apso --help`", file=sys.stderr)
        return 2
    code = 0
    command = " ".join(filter(None, [args.command, getattr(args, "fleet_command", None)]))
    from planner.geometry.aot import allow_build

    allow_build()  # a missing ahead-of-time kernel module is built by a command, once (aot.py)
    try:
        result = args.func(args)
    except KeyboardInterrupt:
        print("apso: interrupted", file=sys.stderr)
        return 130
    except CommandFailed as failed:
        result, code = failed.result, failed.code
        print(f"apso {command}: {_one_line(failed)}", file=sys.stderr)
    except Exception as exc:  # one clear line, traceback only on --debug
        if args.debug:
            raise
        print(f"apso {command}: error: {_one_line(exc)}", file=sys.stderr)
        return 1
    _write(render(result, getattr(args, "json", False), args.human), sys.stdout)
    return code
