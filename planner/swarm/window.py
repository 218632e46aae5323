"""APSO's window (paper Sec. III-C, Fig. 5): the cost of one free node between two fixed ones.

    prev --- A ----- P ----- B --- next        A, B fixed; the PSO moves P
                \\   /  \\   /
         turn at A   turn at P   turn at B      (prev / next: the path's nodes around them)

A particle is a position of P. Its fitness is the window's share of the path's time, +inf when
A -> P or P -> B is invalid at the clearance (`geometry.segment_valid_compiled`; the paper's
Eq. 23 would give 0, which under minimisation would win):

    f(P) = drive(|AP|) + drive(|PB|) + turn(A) + turn(P) + turn(B) + pause(P)

with, by `CostModel.mode`:
- "length": drive(L) = L, no turn or pause terms: the paper's Eq. 21-22.
- "eq33": drive(L) = L / v_m, turn(theta) = theta / v_i, pause t_p: Eq. 33's share.
- "executed": drive and turn are the rest-to-rest durations of `planner.motion` at the robot's
  limits, pause t_p: the share of the time the robot really takes. Every extra node costs its
  pause plus one more acceleration and braking of a drive (about 1 s at the default limits),
  which is what makes deleting a node worth it.

`subpath_cost` gives the same share for any run of nodes (A, several nodes, B), so the cost of
a window's current nodes and of a particle compare exactly; APSO's node-deletion and merge
decisions use it too.

`minimise_window` runs the improved PSO (`planner.swarm.pso.run_swarm`) with a block kernel compiled
for this fitness (no function argument, so numba caches it); it draws the same random numbers
and applies the same kernels in the same order as `planner.swarm.pso.minimise` does with
`WindowData.evaluate` as a Python objective, so the two give bit-identical swarms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from planner.geometry.collision import segment_valid_compiled, segment_valid_sat
from planner.geometry.grown import summed_area as grown_summed_area
from planner.geometry.jit import njit
from planner.motion import RobotLimits, rest_to_rest_duration_s, turn_duration_s
from planner.search.thetastar import _certainly_clear
from planner.swarm.pso import PSOParams, PSOResult, Swarm, _keep_better, _move, _opposites, run_swarm, stalled

MODES = ("length", "eq33", "executed")


@dataclass(frozen=True)
class CostModel:
    """What a window costs: `mode` (module docstring) and the robot's limits."""

    mode: str
    limits: RobotLimits

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"cost mode must be one of {', '.join(MODES)}, got {self.mode!r}")

    def as_array(self) -> np.ndarray:
        """[mode index, v_m, a_max, j_max, v_i, alpha_max, jerk_ang, t_p] for the kernels."""
        return np.concatenate([[float(MODES.index(self.mode))], self.limits.as_array()])


@njit(cache=True, inline="always")
def _drive_s(length, model):
    mode = model[0]
    if mode == 0.0:
        return length
    if mode == 1.0:
        return length / model[1]
    return rest_to_rest_duration_s(length, model[1], model[2], model[3])


@njit(cache=True, inline="always")
def _turn_s(ux, uy, vx, vy, model):
    """Time of the turn between segment vectors u and v (|heading change| in [0, pi])."""
    if model[0] == 0.0 or (ux == 0.0 and uy == 0.0) or (vx == 0.0 and vy == 0.0):
        return 0.0
    theta = abs(math.atan2(ux * vy - uy * vx, ux * vx + uy * vy))
    if model[0] == 1.0:
        return theta / model[4]
    return turn_duration_s(theta, model[4], model[5], model[6])


@njit(cache=True, inline="always")
def _pause_s(model):
    return 0.0 if model[0] == 0.0 else model[7]


@njit(cache=True)
def subpath_cost(pts, prev, nxt, has_prev, has_next, model):
    """Share of the path's time of the run pts[0] .. pts[-1]: its drives, the turns at all of
    its nodes (at pts[0] from `prev`, at pts[-1] towards `nxt`, when there are such nodes) and
    the pauses of its interior nodes. Validity is not checked."""
    m = pts.shape[0]
    total = 0.0
    for q in range(m - 1):
        dx, dy = pts[q + 1, 0] - pts[q, 0], pts[q + 1, 1] - pts[q, 1]
        total += _drive_s(math.sqrt(dx * dx + dy * dy), model)
    for q in range(1, m - 1):
        total += _turn_s(
            pts[q, 0] - pts[q - 1, 0],
            pts[q, 1] - pts[q - 1, 1],
            pts[q + 1, 0] - pts[q, 0],
            pts[q + 1, 1] - pts[q, 1],
            model,
        )
        total += _pause_s(model)
    if has_prev and m > 1:
        total += _turn_s(
            pts[0, 0] - prev[0], pts[0, 1] - prev[1], pts[1, 0] - pts[0, 0], pts[1, 1] - pts[0, 1], model
        )
    if has_next and m > 1:
        total += _turn_s(
            pts[m - 1, 0] - pts[m - 2, 0],
            pts[m - 1, 1] - pts[m - 2, 1],
            nxt[0] - pts[m - 1, 0],
            nxt[1] - pts[m - 1, 1],
            model,
        )
    return total


def path_cost(nodes: np.ndarray, model: np.ndarray) -> float:
    """A whole path's time under the model: `subpath_cost` plus the pauses at start and goal
    (Eq. 33's motion time, or the executed time, or the length)."""
    pts = np.ascontiguousarray(nodes, dtype=np.float64)
    return float(subpath_cost(pts, pts[0], pts[-1], False, False, model)) + 2 * float(_pause_s(model))


NO_SAT = np.zeros((1, 1), dtype=np.int32)  # no summed-area table: every test asks the kernel


def summed_area(blocked: np.ndarray) -> np.ndarray:
    """(H + 1, W + 1) int32 counts of blocked cells below and left of each lattice point
    (`planner.geometry.grown.summed_area`)."""
    return grown_summed_area(blocked, np.int32)


@njit(cache=True, inline="always")
def _valid(blocked, s, c, tol, sat, x0, y0, x1, y1):
    """The exact kernel's answer; with a summed-area table of the blocked cells (`sat`, not
    `NO_SAT`), a segment between in-map points whose pieces' grown boxes hold no blocked cell
    is valid without asking it (`planner.search.thetastar._certainly_clear`: the kernel would find
    nothing to hit), so only segments near obstacles pay for the exact test."""
    if sat.shape[0] > 1 and c > tol:
        h, w = blocked.shape
        lo, hix, hiy = c, w * s - c, h * s - c
        if lo <= x0 <= hix and lo <= x1 <= hix and lo <= y0 <= hiy and lo <= y1 <= hiy:
            if _certainly_clear(sat, s, c, x0, y0, x1, y1):
                return True
        return segment_valid_sat(blocked, sat, s, c, tol, x0, y0, x1, y1)  # the kernel's answer
    return segment_valid_compiled(blocked, s, c, tol, x0, y0, x1, y1)


@njit(cache=True)
def window_fitness(P, blocked, s, c, tol, win, flags, model, sat=NO_SAT):
    """f(P) of the module docstring for each row of P; win rows: A, B, prev, next; flags:
    has-prev, has-next (> 0). The same sum, in the same order, as `subpath_cost` of A, P, B.

    A row equal to an earlier one takes its value (a converged swarm and opposites clipped to
    the box repeat points: ~40 % of a window's evaluations)."""
    a, b, prev, nxt = win[0], win[1], win[2], win[3]
    has_prev, has_next = flags[0] > 0, flags[1] > 0
    k = P.shape[0]
    out = np.empty(k)
    pts = np.empty((3, 2))
    pts[0, 0], pts[0, 1], pts[2, 0], pts[2, 1] = a[0], a[1], b[0], b[1]
    for q in range(k):
        px, py = P[q, 0], P[q, 1]
        seen = -1
        for r in range(q):
            if P[r, 0] == px and P[r, 1] == py:
                seen = r
                break
        if seen >= 0:
            out[q] = out[seen]
            continue
        if not _valid(blocked, s, c, tol, sat, a[0], a[1], px, py) or not (
            _valid(blocked, s, c, tol, sat, px, py, b[0], b[1])
        ):
            out[q] = np.inf
            continue
        pts[1, 0], pts[1, 1] = px, py
        out[q] = subpath_cost(pts, prev, nxt, has_prev, has_next, model)
    return out


@njit(cache=True)
def _window_block(
    x,
    v,
    pbest,
    pbest_f,
    gbest,
    gbest_f,
    lb,
    ub,
    v_max,
    opp,
    history,
    stall,
    c1,
    c2,
    centred,
    patience,
    rel_tol,
    w,
    r12,
    ro,
    k0,
    blocked,
    s,
    c,
    tol,
    win,
    flags,
    model,
    sat,
):
    """One block of the improved PSO's iterations on `window_fitness` (pso.run_swarm's loop)."""
    use_obl = ro.shape[1] > 0
    for i in range(w.shape[0]):
        _move(x, v, pbest, gbest, w[i], r12[i], c1, c2, lb, ub, v_max)  # Eq. 24-25
        _keep_better(
            x, window_fitness(x, blocked, s, c, tol, win, flags, model, sat), pbest, pbest_f, gbest, gbest_f
        )
        if use_obl:
            _opposites(pbest, gbest, ro[i], lb, ub, centred, opp)  # Eq. 16
            fo = window_fitness(opp, blocked, s, c, tol, win, flags, model, sat)
            _keep_better(opp, fo, pbest, pbest_f, gbest, gbest_f)  # Eq. 26
        history[k0 + i] = gbest_f[0]
        if stalled(gbest_f[0], stall, patience, rel_tol):
            return i + 1
    return w.shape[0]


@dataclass(frozen=True)
class WindowData:
    """One window: the kernel's arrays, A, B and their neighbours, and the cost model."""

    kernel: tuple  # Collision.arrays: (blocked, s, c, tol)
    win: np.ndarray  # (4, 2): A, B, prev, next
    flags: np.ndarray  # (2,): has-prev, has-next
    model: np.ndarray  # CostModel.as_array()
    sat: np.ndarray = field(default_factory=lambda: NO_SAT)  # summed-area table (`_valid`), or NO_SAT

    @classmethod
    def of(cls, kernel, a, b, prev, nxt, model: np.ndarray, sat: np.ndarray | None = None) -> WindowData:
        """prev / nxt may be None (A is the start / B is the goal); `sat`: a summed-area table
        of the blocked cells, for the quick validity certificate of `_valid` (None: off)."""
        win = np.array([a, b, a if prev is None else prev, b if nxt is None else nxt], dtype=np.float64)
        flags = np.array([float(prev is not None), float(nxt is not None)])
        return cls(kernel, win, flags, model, NO_SAT if sat is None else sat)

    def evaluate(self, P: np.ndarray) -> np.ndarray:
        """window_fitness of each row of P (a vectorised objective for `pso.minimise`)."""
        return window_fitness(
            np.ascontiguousarray(P, dtype=np.float64), *self.kernel, self.win, self.flags, self.model,
            self.sat,
        )

    def cost_of(self, interior: np.ndarray) -> float:
        """subpath_cost of A, the interior nodes, B (validity not checked)."""
        pts = np.vstack([self.win[0:1], np.asarray(interior, dtype=np.float64).reshape(-1, 2), self.win[1:2]])
        return float(
            subpath_cost(pts, self.win[2], self.win[3], self.flags[0] > 0, self.flags[1] > 0, self.model)
        )


def minimise_window(
    window: WindowData,
    lb: np.ndarray,
    ub: np.ndarray,
    params: PSOParams,
    rng: np.random.Generator,
    init: np.ndarray | None = None,
    target: float = math.inf,
    give_up: int = 0,
) -> PSOResult:
    """The improved PSO on one window's P, its whole loop compiled (see the module docstring);
    `target`, `give_up`: see `planner.swarm.pso.run_swarm`."""
    centred = params.obl_frame == "centred"

    def run_block(sw: Swarm, p: PSOParams, w, r12, ro, k0: int) -> int:
        return _window_block(
            sw.x,
            sw.v,
            sw.pbest,
            sw.pbest_f,
            sw.gbest,
            sw.gbest_f,
            sw.lb,
            sw.ub,
            sw.v_max,
            sw.opp,
            sw.history,
            sw.stall,
            p.c1,
            p.c2,
            centred,
            p.stall_iterations,
            p.stall_rel_tol,
            w,
            r12,
            ro,
            k0,
            *window.kernel,
            window.win,
            window.flags,
            window.model,
            window.sat,
        )

    return run_swarm(window.evaluate, run_block, lb, ub, params, rng, init, target, give_up)
