"""The flags `apso fleet run` and `apso fleet batch` word the same way: the stall span, the
LaCAM* refinement budget (each command keeps its own parser, so its own error wording), the
rotations model's tick and the robot profile."""

from __future__ import annotations

import argparse
from collections.abc import Callable

from sim.cli.types import number


def span_type(text: str) -> tuple[float, float]:
    """'A:B' seconds, 0 <= A <= B < inf."""
    try:
        a, b = (float(v) for v in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--delay-s must be A:B seconds (e.g. 5:20), got {text!r}") from None
    if not (0 <= a <= b < float("inf")):
        raise argparse.ArgumentTypeError(f"--delay-s needs 0 <= A <= B, got {text!r}")
    return (a, b)


def add_delay_span_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument("--delay-s", type=span_type, default=(5.0, 20.0), metavar="A:B",
                   help="stall duration range [s] (default: 5:20)")


def add_refine_argument(p: argparse.ArgumentParser, parse: Callable[[str], int]) -> None:
    p.add_argument("--refine-iterations", type=parse, default=2000, metavar="K",
                   help="lacam: LaCAM* iterations after the first solution (default: 2000)")


def add_tick_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument("--tick", type=number("--tick", above=0), default=0.1, metavar="S",
                   help="rotations model: time resolution of action durations (default: 0.1 s)")


def add_fleet_robot_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--robot", default=None, metavar="NAME|FILE", help="robot profile (default: apso_diff_drive)"
    )
