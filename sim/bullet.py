"""The one place that imports pybullet, with its "pybullet build time" banner kept off stderr.

The banner is printed by the C extension when it loads; the CLI promises one line on stderr per
error and clean stdout for `--json`, so the import runs with file descriptor 2 pointed at
/dev/null. Use `from sim.bullet import p`.
"""

from __future__ import annotations

import os
import sys


def _import_quietly():
    sys.stderr.flush()
    saved = os.dup(2)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        import pybullet
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)
    return pybullet


p = _import_quietly()
