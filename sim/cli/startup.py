"""Start-up of the planning commands: no numba unless a kernel needs the jit.

The kernels load from the ahead-of-time module (`planner.geometry.aot`) with numpy alone, so
`apso plan` never imports numba when the module has every kernel and argument type the plan
uses. When one is missing, `planner.geometry.jit` imports numba then, and initialises its CPU
target with `scipy.linalg` hidden (numba imports it only for `_HAVE_BLAS`; with scipy 1.17 that
costs 0.25-0.5 s). The commands therefore call nothing here before planning; `start_numba` and
`hidden_imports` stay importable from here for scripts (scripts/run_phases.py) and tests.
"""

from __future__ import annotations

from planner.geometry.jit import hidden_imports, start_numba

__all__ = ["hidden_imports", "start_numba"]
