"""`apso fleet COMMAND`: many robots in one warehouse.

Each module listed in `COMMANDS` exposes `register(subparsers)`, which adds its sub-subcommand
and sets `func(args) -> dict` and `human(result) -> str`, like the top-level subcommands. To add
one (e.g. `run`), write `sim/cli/fleet/run.py` and add it to `COMMANDS`. `flags` holds the
flags `run` and `batch` word the same way.
May import planner, controller and the rest of sim; heavy modules are imported inside `func`.
"""

from __future__ import annotations

from sim.cli.fleet import batch, plan, run

COMMANDS = [plan, run, batch]


def register(sub) -> None:
    p = sub.add_parser(
        "fleet",
        help="many robots: plan collision-free paths for a fleet (multi-agent path finding)",
        description="Commands for a fleet of robots on one map. `apso fleet plan` solves the "
        "multi-agent path finding problem of a MovingAI scenario or a task file; `apso fleet run` "
        "executes one plan in PyBullet; `apso fleet batch` runs many to a resumable results file.",
    )
    fleet_sub = p.add_subparsers(dest="fleet_command", metavar="COMMAND", parser_class=type(p))
    for module in COMMANDS:
        module.register(fleet_sub)
    names = ", ".join(m.__name__.rsplit(".", 1)[-1] for m in COMMANDS)

    def missing(args) -> dict:
        p.error(f"missing fleet command ({names})")

    p.set_defaults(func=missing, human=str)
