"""Start-up of the planning commands: numba's compiled-code target, initialised without scipy.

numba initialises its CPU target once per process, at the first compiled kernel it loads or
compiles (`BaseContext.refresh`: every registry of numba's implementations). One of them,
`numba.np.arraymath`, imports `scipy.linalg` at import time only to learn whether BLAS is
there (`_HAVE_BLAS`), which it uses for `np.convolve` / `np.correlate` alone; linear algebra
(`np.dot`, `np.linalg`) imports scipy itself when such a kernel is compiled. With scipy 1.17,
`import scipy.linalg` costs about 0.25 s on a quiet machine (0.5 s CPU at load 9): its
vendored array_api_compat clones numpy's namespace with `hasattr` on every name of `dir(numpy)`,
which imports numpy's lazy submodules (`numpy.f2py`, `numpy.testing` with `unittest`, ...).
That was the largest part of "loading 17 cached kernels took 1.9 s" in `apso plan`'s profile.

No kernel of this package calls BLAS, convolves or correlates (their compiled code is the same
either way: `_HAVE_BLAS` is not part of numba's cache key and steers only those two functions).
So the planning commands initialise the target first with `scipy.linalg` hidden (numba imports
the top-level `scipy` package itself, to check its version; that part is cheap); scipy.linalg
stays importable for everything after: the hiding lasts only for the initialisation.
"""

from __future__ import annotations

import importlib.abc
import sys
from collections.abc import Iterator
from contextlib import contextmanager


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
    """Initialise numba's CPU target now, without importing scipy.linalg (see the module docstring).

    Does nothing when `scipy.linalg` or numba's `numba.np.arraymath` is loaded already (the cost
    is paid, or the target is initialised).
    """
    if "numba.np.arraymath" in sys.modules or "scipy.linalg" in sys.modules:
        return
    from numba.core.registry import cpu_target

    with hidden_imports("scipy.linalg"):
        cpu_target.target_context.refresh()
