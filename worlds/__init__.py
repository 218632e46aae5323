"""Warehouse maps: the `Grid` type, the map files, their manifest and the loaders."""

from worlds.grid import Grid

__all__ = ["Grid"]
