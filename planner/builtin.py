"""Registers the planners that ship with the package under their CLI names."""

from __future__ import annotations


# Each planner module registers itself here, one line each, in the order the CLI lists them.
