"""argparse value types shared by the subcommands: numbers with bounds, named in the error."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable


def number(
    what: str,
    cast: type = float,
    *,
    at_least: float | None = None,
    above: float | None = None,
    allow_inf: bool = False,
) -> Callable[[str], float | int]:
    """A parser for `what`: an int or float, not NaN, finite unless `allow_inf`, within bounds."""
    kind = "an integer" if cast is int else ("a number" if allow_inf else "a finite number")
    if at_least is not None:
        kind += f" >= {at_least:g}"
    if above is not None:
        kind += f" > {above:g}"

    def parse(text: str):
        try:
            value = cast(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what} must be {kind}, got {text!r}") from None
        bad = math.isnan(value) or (math.isinf(value) and not allow_inf)
        bad = bad or (at_least is not None and value < at_least)
        bad = bad or (above is not None and not value > above)
        if bad:
            raise argparse.ArgumentTypeError(f"{what} must be {kind}, got {text!r}")
        return value

    return parse
