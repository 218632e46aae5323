"""`apso worlds` and `apso plan`: list the shipped maps; plan one path and print its metrics."""

from __future__ import annotations


def register(sub) -> None:  # filled in with the planner core
    pass
