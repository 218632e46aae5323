"""Typed errors of the worlds package: a malformed map file, an unknown world name."""

from __future__ import annotations


class MapFormatError(ValueError):
    """A map, scenario, image or manifest file is malformed; the message names file and line."""


class UnknownWorld(ValueError):
    """A world name that is not in the manifest and is not an existing map file."""
