"""`pybullet`, imported without its "pybullet build time: ..." banner.

pybullet's C module writes that banner to file descriptor 2 when it is first imported, which
would break the CLI's promise of one clear line on stderr for an error. The import runs with
fd 2 pointed at /dev/null and restored right after; nothing else is silenced. Every sim module
imports pybullet from here: `from sim.bullet import p`.
"""

from __future__ import annotations

import os
import sys


def _import_pybullet():
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):  # no usable fd 2 (embedded interpreters): import plainly
        import pybullet

        return pybullet
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        import pybullet
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)
    return pybullet


p = _import_pybullet()
