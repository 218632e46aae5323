"""Where a result was measured: CPU model, core count, platform and package versions.

Every committed results file notes these (scripts/reproduce_table6.py, scripts/pso_study.py).
"""

from __future__ import annotations

import os
import platform
from importlib import metadata
from pathlib import Path


def cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo, else what `platform` knows."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"


def package_versions(names: tuple[str, ...] | list[str]) -> dict[str, str]:
    """Installed version of each distribution, or "not installed"."""
    out = {}
    for name in names:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def machine_info(packages: tuple[str, ...] | list[str] = ()) -> dict:
    """The machine and the versions of `packages`, as one JSON-ready dict."""
    return {
        "nproc": os.cpu_count(),
        "cpu": cpu_model(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "versions": package_versions(packages),
    }
