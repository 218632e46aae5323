"""The exact geometry kernel and the grids built on it: is a segment, a point, a unit move valid
against blocked cells grown by the clearance (`collision`, `grown`), which points might see each
other (`sightlines`), which cell centres are free and connected (`freespace`), the distance to the
goal over the cells (`gridfield`), and the compiled kernels themselves: the `@njit` every kernel
of the package is declared with (`jit`: ahead-of-time code when it has the argument types, else
numba's jit, imported only then), the ahead-of-time module built once per source version and
loaded with numpy alone (`aot`, built by `aotbuild` from `aot_kernels.json`), and saying when
they compile (`kernels`).
It sits at the bottom of `planner`: it may import `worlds` and numpy/scipy/numba, and nothing
else of `planner` (so `planner.problem` can build on it).
"""
