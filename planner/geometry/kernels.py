"""Saying so when the compiled kernels are being compiled, not loaded.

A fresh install has neither the ahead-of-time kernel module (`planner.geometry.aot`) nor numba's
cache, and its first command then spends ~15 s or more compiling. `announce_compilation` calls
`announce` once, when the ahead-of-time build starts or numba starts compiling a kernel (numba's
"numba:compile" event, never a cache load), so the CLI can say why it is slow instead of hanging
silently. It imports nothing itself: a command that needs no compiling never loads numba.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager


@contextmanager
def announce_compilation(announce: Callable[[], None]) -> Iterator[None]:
    """Within the context, call `announce()` once, when a kernel starts compiling."""
    from planner.geometry.jit import on_first_compile

    undo = on_first_compile(announce)
    try:
        yield
    finally:
        undo()
