"""Build the ahead-of-time kernel module (`planner.geometry.aot`) with numba's pycc.

    python -m planner.geometry.aotbuild DIR NAME GROUP

Run by `aot` in a child process (with APSO_AOT=0, so the kernels here are jit dispatchers):
imports every module of the manifest, types each kernel of GROUP for its argument types with the
jit (numba's cache makes that a load once the jit has compiled them), exports it as `k<i>` and
compiles the module for this machine's CPU into DIR/NAME, moved into place whole.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

from planner.geometry import jit
from planner.geometry.aot import SUFFIX, numba_type, read_manifest


def build(where: Path, name: str, group: str) -> Path:
    """Compile every manifest entry into `where/name` with pycc (runs in the child process)."""
    import importlib
    import shutil
    import warnings

    from numba.core.errors import NumbaPendingDeprecationWarning

    with warnings.catch_warnings():  # pycc's own "pending deprecation" notice, nothing else
        warnings.filterwarnings("ignore", category=NumbaPendingDeprecationWarning, message=".*pycc.*")
        from numba.pycc import CC

    manifest = read_manifest()
    for m in manifest["modules"]:
        importlib.import_module(m)
    cc = CC(name)
    cc.target_cpu = "host"  # the jit compiles for the host CPU too; the tag names the CPU
    for i, entry in enumerate(manifest["kernels"]):
        if entry["group"] != group:
            continue
        disp = jit.REGISTRY[entry["kernel"]].dispatcher()
        argtys = tuple(numba_type(a) for a in entry["args"])
        disp.compile(argtys)
        cc.export(f"k{i}", disp.overloads[argtys].signature)(disp.py_func)
    with tempfile.TemporaryDirectory(dir=where) as tmp:
        cc.output_dir = tmp
        cc.compile()
        built = Path(tmp) / (name + SUFFIX)
        target = where / (name + SUFFIX)
        shutil.move(str(built), str(target.with_suffix(".tmp")))
        os.replace(target.with_suffix(".tmp"), target)
    return target


if __name__ == "__main__":
    build(Path(sys.argv[1]), sys.argv[2], sys.argv[3])
