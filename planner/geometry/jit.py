"""The compiled kernels without numba at start-up: ahead-of-time code first, numba's jit when needed.

Every kernel of the package is declared with `@njit` from here instead of `numba.njit`. The
decorator returns a `Kernel`, which imports nothing. Its first call from Python:

1. looks up the ahead-of-time module (`planner.geometry.aot`): the kernels and argument types
   listed in `aot_kernels.json`, compiled once per source version into a cache directory
   by numba's `pycc`. It loads with numpy alone (about 1 ms).
2. Arguments whose types are not in that module (another dtype, a readonly array where the list
   has a writable one, ...) go to numba's jit. numba is imported only then, and the kernel
   compiles or loads from numba's cache as before.

Both run the same numba-compiled code for the same argument types, so the results are the same
(`tests/planner/geometry/test_jit.py` checks it bit for bit). `APSO_AOT=0` in the environment
turns the ahead-of-time module off (jit only).

For the jit, a kernel's dispatcher is built on a copy of its function whose globals hold the other
kernels' dispatchers (numba resolves a callee through the caller's globals, and a `Kernel` is not
a type numba knows). The modules themselves keep their `Kernel` objects.

numba's CPU target is initialised with `scipy.linalg` hidden: `numba.np.arraymath` imports it
only to learn whether BLAS is there, for `np.convolve` / `np.correlate`, which no kernel here
calls. With scipy 1.17 that import costs 0.25-0.5 s (its array_api_compat walks numpy's lazy
submodules). scipy.linalg stays importable afterwards.
"""

from __future__ import annotations

import importlib.abc
import os
import sys
import types
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import numpy as np

# Every Kernel by "module:qualname", in definition order.
REGISTRY: dict[str, Kernel] = {}

# Argument keys recorded by `record_calls` (scripts/aot_manifest.py); None when not recording.
_recorded: set[tuple[str, tuple]] | None = None
# Called once, when numba starts compiling a kernel (planner.geometry.kernels).
_compile_listeners: list[Callable[[], None]] = []
_translated: dict[str, dict] = {}
_numba_started = False

_SCALARS = {
    float: "f8", np.float64: "f8", np.float32: "f4", bool: "b1", np.bool_: "b1",
    np.int64: "i8", np.int32: "i4", np.int16: "i2", np.int8: "i1", np.uint8: "u1",
    np.uint16: "u2", np.uint32: "u4", np.uint64: "u8",
}


def arg_key(a: object) -> tuple | str | None:
    """The numba type `numba.typeof(a)` gives, as a small hashable key; None for other types.

    An array: (dtype, ndim, layout, writable, aligned), layout 'C' / 'F' / 'A' as numba reads the
    flags. A Python int is int64 when it fits (numba's rule), otherwise None (left to numba).
    """
    t = type(a)
    if t is np.ndarray:
        f = a.flags
        layout = "C" if f.c_contiguous else ("F" if f.f_contiguous else "A")
        return (a.dtype.str, a.ndim, layout, f.writeable, f.aligned)
    if t is int:
        return "i8" if -(1 << 63) <= a < (1 << 63) else None
    return _SCALARS.get(t)


class Kernel:
    """A compiled kernel: calls the ahead-of-time code for the argument types it has, else the jit."""

    def __init__(self, py_func: Callable, options: dict) -> None:
        self.py_func = py_func
        self.options = options
        self.name = f"{py_func.__module__}:{py_func.__qualname__}"
        self.__module__ = py_func.__module__
        self.__qualname__ = py_func.__qualname__
        self.__name__ = py_func.__name__
        self.__doc__ = py_func.__doc__
        self.__wrapped__ = py_func
        self._aot: dict | None = None  # argument key -> ahead-of-time function
        self._dispatcher = None

    def __repr__(self) -> str:
        return f"<Kernel {self.name}>"

    def __reduce__(self) -> str:
        return self.__qualname__  # pickled by reference, as a function is

    def __call__(self, *args):
        table = self._aot
        if table is None:
            table = self._aot = _aot_table(self.name)
        key = tuple(map(arg_key, args))
        if _recorded is not None:
            _recorded.add((self.name, key))
        fn = table.get(key)
        if fn is None:
            fn = self.dispatcher()
        return fn(*args)

    def dispatcher(self):
        """numba's jit dispatcher of this kernel (imports numba and starts its target once)."""
        if self._dispatcher is None:
            start_numba()
            import numba

            f = self.py_func
            g = _jit_globals(f.__module__)
            copy = types.FunctionType(f.__code__, g, f.__name__, f.__defaults__, f.__closure__)
            copy.__qualname__ = f.__qualname__
            copy.__doc__ = f.__doc__
            copy.__kwdefaults__ = f.__kwdefaults__
            self._dispatcher = numba.njit(**self.options)(copy)
        return self._dispatcher

    def __getattr__(self, attr: str):
        # numba's dispatcher API (signatures, stats, inspect_types, ...) for tests and tools;
        # private names (what inspect and pickle probe) are not forwarded.
        if attr.startswith("_"):
            raise AttributeError(attr)
        return getattr(self.dispatcher(), attr)


def _forget_empty_tables() -> None:
    """Kernels that found no ahead-of-time code look again at their next call (`aot.allow_build`)."""
    for k in REGISTRY.values():
        if k._aot is not None and not k._aot:
            k._aot = None


def njit(fn: Callable | None = None, **options) -> Kernel | Callable[[Callable], Kernel]:
    """`numba.njit` that imports nothing: `@njit(cache=True)` or `@njit` (see the module docstring)."""

    def wrap(f: Callable) -> Kernel:
        k = Kernel(f, options)
        REGISTRY[k.name] = k
        return k

    return wrap(fn) if fn is not None else wrap


def _jit_globals(module: str) -> dict:
    """A copy of `module`'s globals with every Kernel replaced by its jit dispatcher."""
    g = _translated.get(module)
    if g is None:
        src = sys.modules[module].__dict__
        g = _translated[module] = dict(src)  # registered first: kernels of one module call each other
        for name, value in src.items():
            if isinstance(value, Kernel):
                g[name] = value.dispatcher()
    return g


def _aot_table(name: str) -> dict:
    if os.environ.get("APSO_AOT", "1") == "0":
        return {}
    from planner.geometry import aot

    if _forget_empty_tables not in aot._reset_listeners:
        aot._reset_listeners.append(_forget_empty_tables)
    return aot.table(name, on_build=_announce)


def _announce() -> None:
    while _compile_listeners:
        _compile_listeners.pop(0)()


class _Hidden(importlib.abc.MetaPathFinder):
    """Finds none of `names` (nor their submodules)."""

    def __init__(self, names: tuple[str, ...]) -> None:
        self.names = names

    def find_spec(self, name, path=None, target=None):
        if any(name == n or name.startswith(n + ".") for n in self.names):
            raise ModuleNotFoundError(f"No module named {name!r} (hidden during start-up)", name=name)
        return None


@contextmanager
def hidden_imports(*names: str) -> Iterator[None]:
    """Within the context, importing any of `names` that is not loaded yet fails."""
    finder = _Hidden(tuple(n for n in names if n not in sys.modules))
    sys.meta_path.insert(0, finder)
    try:
        yield
    finally:
        sys.meta_path.remove(finder)


def start_numba() -> None:
    """Import numba and initialise its CPU target once, without scipy.linalg (module docstring)."""
    global _numba_started
    if _numba_started:
        return
    _numba_started = True
    if "numba.np.arraymath" not in sys.modules and "scipy.linalg" not in sys.modules:
        from numba.core.registry import cpu_target

        with hidden_imports("scipy.linalg"):
            cpu_target.target_context.refresh()
    if _compile_listeners:
        _install_compile_listener()


def on_first_compile(announce: Callable[[], None]) -> Callable[[], None]:
    """Call `announce()` once when numba first compiles a kernel; returns the undo."""
    _compile_listeners.append(announce)
    if _numba_started or "numba.core.event" in sys.modules:
        _install_compile_listener()
    return lambda: _compile_listeners.remove(announce) if announce in _compile_listeners else None


_listener_installed = False


def _install_compile_listener() -> None:
    global _listener_installed
    if _listener_installed:
        return
    _listener_installed = True
    from numba.core import event

    class FirstCompile(event.Listener):
        def on_start(self, ev: event.Event) -> None:
            _announce()

        def on_end(self, ev: event.Event) -> None:
            pass

    event.register("numba:compile", FirstCompile())


@contextmanager
def record_calls() -> Iterator[set[tuple[str, tuple]]]:
    """Within the context, collect (kernel name, argument key) of every call from Python."""
    global _recorded
    _recorded = seen = set()
    try:
        yield seen
    finally:
        _recorded = None
