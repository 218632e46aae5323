"""The ahead-of-time kernel module: built once per source version, loaded with numpy only.

`aot_kernels.json` lists which kernels to compile for which argument types (the calls the
planning commands and the batch make; `scripts/aot_manifest.py` regenerates it) and every module
that defines a kernel. Its tag hashes those modules' source files, the list, the Python, numpy
and numba versions and the CPU (the code is compiled for this machine's CPU, as numba's jit
does), so an edited kernel, an upgrade or another machine never loads stale code.

The kernels are in two groups (`scripts/aot_manifest.py`): "core", what `apso plan` and `apso
run` call, and "more", the other planners'. The first call of a kernel in a process looks for
its group's `apso_kernels_<group>_<tag>` in the cache directory: `__pycache__` next to this file
(as numba caches), or `$APSO_AOT_DIR`, or the user's cache directory when the package's folder
is read-only. If it is missing and the process may build (`allow_build`: the `apso` commands do;
a library caller, a Ray or pool worker only loads), a child process builds it with numba's
`pycc` (`python -m planner.geometry.aotbuild DIR NAME GROUP`: numba's own first compile plus as
long again; stderr says so), under a file lock so parallel processes build it once; a process
that finds another one building runs on the jit meanwhile. If the build fails (no C compiler, a
numba without `pycc`), a `.failed` file with the log is left beside it (delete it to try again)
and every kernel runs on numba's jit as before. `APSO_AOT_BUILD=0` skips building,
`APSO_AOT_BUILD=core` builds only that group (the test suite's choice: tests/conftest.py).
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import json
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]  # the folder holding worlds/, planner/, controller/, sim/
MANIFEST = HERE / "aot_kernels.json"
SUFFIX = importlib.machinery.EXTENSION_SUFFIXES[0]

_manifest: dict | None = None
_group_of: dict[str, str] = {}  # kernel name -> its group in the manifest
_tables: dict[str, dict[str, dict]] = {}  # group -> kernel name -> {argument key: function}
_messages: list[str] = []  # what the loader said (tests read it)
_build_allowed = False  # only a process that asked (the CLI) builds a missing module


# Called when building is allowed: `planner.geometry.jit` forgets the empty tables its kernels
# cached while it was not (a kernel called before `allow_build()` would otherwise stay on the jit).
_reset_listeners: list[Callable[[], None]] = []


def allow_build(allowed: bool = True) -> None:
    """Let this process build a missing module (the `apso` CLI does; a library caller, a Ray
    worker or a benchmark only loads what is there and otherwise runs on the jit). Groups that
    found no module before are looked up again at their next call."""
    global _build_allowed
    _build_allowed = allowed
    if allowed:
        for group in [g for g, t in _tables.items() if not t]:
            del _tables[group]
        for reset in _reset_listeners:
            reset()


def table(kernel: str, on_build: Callable[[], None] = lambda: None) -> dict:
    """{argument key: ahead-of-time function} of one kernel; empty when there is none.

    The first call of a kernel of a group loads that group's module (or builds it, calling
    `on_build()` first)."""
    global _manifest
    try:
        if _manifest is None:
            _manifest = read_manifest()
            _group_of.update((e["kernel"], e["group"]) for e in _manifest["kernels"])
        group = _group_of.get(kernel)
        if group is None:
            return {}
        if group not in _tables:
            _tables[group] = {}
            _tables[group] = _load(_manifest, group, on_build)
    except Exception as exc:  # noqa: BLE001 - any failure to load means: use the jit
        _say(f"ahead-of-time kernels not loaded ({type(exc).__name__}: {exc}); using numba's jit")
        return {}
    return _tables[group].get(kernel, {})


def read_manifest(path: Path = MANIFEST) -> dict:
    """The manifest with every argument key as the tuple `jit.arg_key` gives; `text` its bytes."""
    text = path.read_bytes()
    data = json.loads(text)
    data["text"] = text
    for entry in data["kernels"]:
        entry["args"] = tuple(tuple(a) if isinstance(a, list) else a for a in entry["args"])
    return data


def module_path(module: str) -> Path:
    return ROOT.joinpath(*module.split(".")).with_suffix(".py")


def module_name(manifest: dict, group: str) -> str:
    """The file name (without suffix) of one group's module: `apso_kernels_<group>_<tag>`."""
    return f"apso_kernels_{group}_{tag(manifest['text'], manifest['modules'])}"


def tag(manifest_text: bytes, modules: list[str]) -> str:
    """The hash naming the module: sources, manifest, versions, CPU (module docstring)."""
    h = hashlib.sha256(manifest_text)
    for own in ("jit.py", "aotbuild.py"):  # the argument keys and how the module is built
        h.update((HERE / own).read_bytes())
    for m in sorted(modules):
        h.update(m.encode() + b"\0" + module_path(m).read_bytes())
    for dist in ("numpy", "numba", "llvmlite"):  # their version files, found without importing them
        spec = importlib.util.find_spec(dist)
        version = Path(spec.origin).with_name("version.py" if dist == "numpy" else "_version.py")
        h.update(dist.encode() + (version.read_bytes() if version.is_file() else spec.origin.encode()))
    h.update(sys.version.encode() + SUFFIX.encode())
    h.update(_cpu_id().encode())
    return h.hexdigest()[:20]


def _cpu_id() -> str:
    """The CPU's model and feature flags (Linux), else what `platform` says."""
    try:
        with open("/proc/cpuinfo") as f:
            lines = [ln for ln in f.read(65536).splitlines() if ln.startswith(("model name", "flags"))]
        return "\n".join(lines[:2])
    except OSError:
        import platform

        return platform.machine() + platform.processor()


def cache_dirs() -> list[Path]:
    """Where the module may be: $APSO_AOT_DIR, else the package's __pycache__, else the user cache."""
    if os.environ.get("APSO_AOT_DIR"):
        return [Path(os.environ["APSO_AOT_DIR"])]
    user = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "apso-warehouse"
    return [HERE / "__pycache__", user]


def _writable(d: Path) -> bool:
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return os.access(d, os.W_OK)


def _say(msg: str) -> None:
    _messages.append(msg)
    print(f"apso: {msg}", file=sys.stderr, flush=True)


def _load(manifest: dict, group: str, on_build: Callable[[], None]) -> dict[str, dict]:
    name = module_name(manifest, group)
    dirs = cache_dirs()
    found = next((d / (name + SUFFIX) for d in dirs if (d / (name + SUFFIX)).is_file()), None)
    if found is None:
        if any((d / (name + ".failed")).is_file() for d in dirs):
            return {}
        build = os.environ.get("APSO_AOT_BUILD", "1")
        if not _build_allowed or build == "0" or (build != "1" and group not in build.split(",")):
            return {}
        where = next((d for d in dirs if _writable(d)), None)
        if where is None:
            return {}
        found = _build_locked(where, name, group, on_build)
        if found is None:
            return {}
    mod = _import(found, name)
    out: dict[str, dict] = {}
    for i, entry in enumerate(manifest["kernels"]):
        if entry["group"] == group:
            out.setdefault(entry["kernel"], {})[entry["args"]] = getattr(mod, f"k{i}")
    return out


def _import(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _build_locked(where: Path, name: str, group: str, on_build: Callable[[], None]) -> Path | None:
    """Build `name` in `where` once across processes; its path, or None when the build failed."""
    target = where / (name + SUFFIX)
    lock = open(where / (name + ".lock"), "w")
    try:
        try:
            import fcntl

            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except ImportError:  # no fcntl (Windows): build without the lock
            pass
        except BlockingIOError:  # another process is building it: this one runs on the jit
            return None
        if target.is_file():
            return target
        on_build()
        env = {**os.environ, "APSO_AOT": "0", "PYTHONPATH": os.pathsep.join(
            p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)}
        done = subprocess.run(
            [sys.executable, "-m", "planner.geometry.aotbuild", str(where), name, group],
            env=env, capture_output=True, text=True, cwd=str(ROOT),
        )
        if done.returncode != 0 or not target.is_file():
            failed = where / (name + ".failed")
            failed.write_text(done.stdout[-20000:] + "\n" + done.stderr[-20000:])
            _say(f"could not build the ahead-of-time kernels (log: {failed}); using numba's jit")
            return None
        if where == HERE / "__pycache__":
            for old in where.glob(f"apso_kernels_{group}_*"):
                if not old.name.startswith(name):
                    old.unlink(missing_ok=True)
        return target
    finally:
        lock.close()


def numba_type(key):
    """The numba type of an argument key (`jit.arg_key`)."""
    import numpy as np
    from numba.core import types
    from numba.np.numpy_support import from_dtype

    if isinstance(key, tuple):
        dtype, ndim, layout, writable, aligned = key
        return types.Array(from_dtype(np.dtype(dtype)), ndim, layout, readonly=not writable, aligned=aligned)
    return from_dtype(np.dtype(key))
