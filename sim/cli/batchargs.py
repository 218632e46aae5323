"""What `apso experiment` and `apso fleet batch` share: the run / report mode and its results
file, the executor and output flags, the report folder's default, the runner's warnings on
stderr, the checks before a batch runs, and the exit for tasks that have no row.

Each command keeps its own flags, its summary line and its report; the wording that differs
between them on purpose (what --report writes, how many figures) is a parameter here.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sim.cli.types import given, number

_HANDLER: type | None = None  # the logging handler class, made on first use (see _handler_class)


def _handler_class() -> type:
    """The stderr handler's class, defined when a batch first asks for it: `logging` (with
    `traceback`, ~20 ms) is imported by no other part of `apso plan` or `apso run`."""
    global _HANDLER
    if _HANDLER is None:
        import logging

        class _StderrHandler(logging.Handler):
            """Warnings of the runner and the results reader as 'apso experiment: warning: ...'
            lines on the stderr of the moment (a test may swap sys.stderr); `command` names who
            warns."""

            command = "apso experiment"

            def emit(self, record: logging.LogRecord) -> None:
                print(f"{self.command}: warning: {record.getMessage()}", file=sys.stderr)

        _HANDLER = _StderrHandler
    return _HANDLER


def log_to_stderr(command: str = "apso experiment") -> None:
    """Send the `sim` loggers' warnings to stderr as '`command`: warning: ...' lines (once)."""
    import logging

    handler_class = _handler_class()
    logger = logging.getLogger("sim")
    handler = next((h for h in logger.handlers if isinstance(h, handler_class)), None)
    if handler is None:
        handler = handler_class(logging.WARNING)
        logger.addHandler(handler)
    handler.command = command
    if logger.level == logging.NOTSET or logger.level > logging.WARNING:
        logger.setLevel(logging.WARNING)


def default_report_dir(results: str) -> Path:
    """FILE's stem + _report beside it (runs/b.jsonl -> runs/b_report)."""
    p = Path(results)
    return p.with_name(p.stem + "_report")


def add_mode_arguments(p: argparse.ArgumentParser) -> None:
    """`run` (the default) or `report`, and the results file of report mode."""
    p.add_argument(
        "mode",
        nargs="?",
        choices=("run", "report"),
        default="run",
        help="run the batch (default) or only report a results file",
    )
    p.add_argument("results", nargs="?", type=given("FILE"), help="results file (report mode)")


def add_out_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--out", metavar="FILE", type=given("--out"), help="results file (JSON Lines), appended to"
    )


def add_executor_arguments(p: argparse.ArgumentParser, *, workers: str, start_method: str) -> None:
    """--executor, --address, --workers, --start-method; `workers` names what runs in parallel
    and `start_method` says how local workers start."""
    p.add_argument(
        "--executor", choices=("local", "ray"), default="local", help="local process pool (default) or Ray"
    )
    p.add_argument("--address", metavar="ADDR", type=given("--address"),
                   help="Ray cluster address (default: start a local Ray)")
    p.add_argument(
        "--workers",
        type=number("workers", int, at_least=1),
        metavar="N",
        help=f"parallel {workers} (default: CPU count; 1 runs in this process; local: at most 4 per CPU)",
    )
    p.add_argument("--start-method", choices=("auto", "fork", "spawn"), default="auto", help=start_method)


def executor_options(args: argparse.Namespace) -> dict:
    """The runner's keyword arguments from the executor and progress flags."""
    return dict(
        executor=args.executor, workers=args.workers, address=args.address, progress=not args.no_progress,
        start_method=args.start_method,
    )


def add_output_arguments(p: argparse.ArgumentParser, *, report: str, figures: str) -> None:
    """--report [DIR], --no-figures, --no-progress, --json; `report` and `figures` word what the
    command's report writes."""
    p.add_argument("--report", metavar="DIR", nargs="?", const="", help=report)
    p.add_argument("--no-figures", action="store_true", help=figures)
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def report_mode(args: argparse.Namespace, command: str) -> tuple[str, str | Path]:
    """Report mode's results file (FILE or --out) and report folder (--report, or beside FILE)."""
    results = args.results or args.out
    if not results:
        raise ValueError(f"{command} report needs a results FILE")
    return results, args.report or default_report_dir(results)


def refuse_results_in_run_mode(args: argparse.Namespace, report_form: str) -> None:
    """A results FILE belongs to report mode (`report_form`, e.g. "experiment report FILE")."""
    if args.results:
        raise ValueError(f"unexpected argument {args.results!r} (did you mean `{report_form}`?)")


def require(args: argparse.Namespace, command: str, flags: tuple[str, ...]) -> None:
    """One error naming every flag of `flags` (argparse dests) that was not given."""
    missing = [f for f in flags if getattr(args, f) is None]
    if missing:
        raise ValueError(f"{command} needs " + ", ".join(f"--{m}" for m in missing))


def refuse_report_file(args: argparse.Namespace) -> None:
    if args.report and Path(args.report).exists() and not Path(args.report).is_dir():
        raise ValueError(f"--report {args.report!r} is not a directory")  # before the batch runs


def fail_on_errors(result: dict, errors: int) -> None:
    """Exit 1 (with `result` printed) when tasks failed on a node and have no row."""
    if errors:
        from sim.cli.output import CommandFailed

        raise CommandFailed(
            result, 1, f"error: {errors} task(s) failed on a node and have no row; rerun the same "
            "command to retry them"
        )


def summary_line(e: dict, runs: str, outcomes: str) -> str:
    """A batch summary's line: `runs` (what a task is called) before and after, where and how they
    ran, the command's `outcomes`, then lines skipped as malformed and tasks with no row."""
    return (
        f"{e['out']}: {e['tasks']} {runs} ({e['already_done']} already there, {e['ran']} run now in "
        f"{e['wall_time_s']:.1f} s on {e['workers']} {e['executor']} workers, {e['start_method']}); "
        + outcomes
        + (f"; {e['malformed_lines']} malformed lines skipped" if e["malformed_lines"] else "")
        + (f"; {e['errors']} failed on a node (no row: a rerun retries them)" if e.get("errors") else "")
    )
