"""The paper's improved PSO (Sec. III-B): stochastic inertia weight and stochastic OBL.

Generic over a vectorised objective `f(X: (n, d)) -> (n,)` to be minimised, so APSO's node
refinement and the benchmark-function study share one implementation. Infeasible points score
+inf (the paper's Eq. 21/23 would give them 0, which under minimisation would win).

One iteration, after the paper's Algorithm 1 and STEP 10-11:

    w      = w_max - (w_max - w_min) * (k / T) * exp(r_b)        Eq. 13, r_b ~ U(-0.1, 0.1)
    v      = w v + c1 r1 (pbest - x) + c2 r2 (gbest - x)         Eq. 24, |v| <= v_max
    x      = x + v                                               Eq. 25, clipped to [lb, ub]
    pbest, gbest updated with f(x)
    x~     = lb + ub - pbest * r      for every pbest and gbest  Eq. 16
    keep x~ where f(x~) < f(pbest)                               Eq. 26

Choices the paper leaves open (DESIGN.md), each a field of `PSOParams`:
- Eq. 16's r, "Gaussian in (0, 1)": r ~ N(0.5, 0.25^2) clipped to [0, 1] (`obl_r="clipped_normal"`),
  one draw per coordinate; `"uniform"` draws U(0, 1) instead. `obl="plain"` is Eq. 14
  (r = 1), `obl="none"` switches OBL off (basic PSO).
- r_b of Eq. 13 is drawn once per iteration (one w for the swarm); r1, r2 per particle and
  coordinate (Eq. 24).
- v_max (Eq. 19-20 and the clamp of Eq. 24) is `v_max_frac` * (ub - lb) per coordinate.
- Bound handling: positions and opposite points are clipped to [lb, ub]; a particle that hits
  a bound has that velocity component set to zero.
- Initial positions: uniform in [lb, ub] unless the caller supplies them (APSO uses Eq. 17-18);
  initial velocities v_max * r (Eq. 19-20), r ~ U(0, 1) per coordinate.
- gbest is opposed too (Eq. 16, STEP 11); its opposite replaces it only when better (Eq. 26).
- Eq. 16's frame (`obl_frame`): "absolute" is the formula as printed, lb + ub - x r, which for
  a box away from the origin throws most opposites onto ub (x r is small against lb + ub);
  "centred" applies it in coordinates centred on the box, m - (x - m) r with m = (lb + ub) / 2,
  which is what the printed formula does on the paper's symmetric benchmark boxes.
- Stopping (`stall_iterations`): 0 runs all T_max iterations (the paper); n > 0 stops once
  gbest has not improved by more than `stall_rel_tol` (relative) for n iterations in a row.
  A caller may also pass `target` and `give_up`: stop at iteration `give_up` unless gbest is
  below `target` by then (APSO's windows: stop searching for a better node in vain).

Two drivers share one loop (`run_swarm`): `minimise` evaluates any vectorised Python objective
between compiled kernels; a caller with a compiled objective passes its own cached block
kernel (APSO's window, `planner.swarm.window`), which draws the same random numbers and applies the
same kernels in the same order, so both give bit-identical swarms.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from planner.geometry.jit import njit

Objective = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class PSOParams:
    """Hyper-parameters of the improved PSO; defaults are the paper's APSO setting (Sec. V)."""

    population: int = 40
    iterations: int = 200
    w_max: float = 0.9
    w_min: float = 0.4
    c1: float = 2.0
    c2: float = 2.0
    inertia: Literal["stochastic", "linear"] = "stochastic"  # Eq. 13 / Eq. 12
    r_b: float = 0.1  # half-width of Eq. 13's r_b interval
    obl: Literal["stochastic", "plain", "none"] = "stochastic"  # Eq. 16 / Eq. 14 / off
    obl_r: Literal["clipped_normal", "uniform"] = "clipped_normal"
    obl_r_mean: float = 0.5
    obl_r_std: float = 0.25
    v_max_frac: float = 0.2
    obl_frame: Literal["absolute", "centred"] = "absolute"  # Eq. 16 as printed / box-centred
    stall_iterations: int = 0  # 0: all iterations; n: stop after n without improvement
    stall_rel_tol: float = 1e-9
    draw_block: int = 64  # iterations whose random numbers are drawn in one go

    def __post_init__(self) -> None:
        if self.population < 1 or self.iterations < 0:
            raise ValueError(
                f"population must be >= 1 and iterations >= 0, got {self.population}, {self.iterations}"
            )
        if self.draw_block < 1:
            raise ValueError(f"draw_block must be >= 1, got {self.draw_block}")
        if self.stall_iterations < 0:
            raise ValueError(f"stall_iterations must be >= 0, got {self.stall_iterations}")
        for name in ("w_max", "w_min", "c1", "c2", "r_b", "obl_r_std", "v_max_frac", "stall_rel_tol"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        if self.inertia not in ("stochastic", "linear"):
            raise ValueError(f"inertia must be 'stochastic' or 'linear', got {self.inertia!r}")
        if self.obl not in ("stochastic", "plain", "none"):
            raise ValueError(f"obl must be 'stochastic', 'plain' or 'none', got {self.obl!r}")
        if self.obl_r not in ("clipped_normal", "uniform"):
            raise ValueError(f"obl_r must be 'clipped_normal' or 'uniform', got {self.obl_r!r}")
        if self.obl_frame not in ("absolute", "centred"):
            raise ValueError(f"obl_frame must be 'absolute' or 'centred', got {self.obl_frame!r}")


BASIC_PSO = PSOParams(inertia="linear", obl="none")  # the paper's "PSO": LDIW (Eq. 12), no OBL


@dataclass(frozen=True)
class PSOResult:
    """Best point found, its value, the best value after each iteration, and the cost."""

    x: np.ndarray
    f: float
    history: np.ndarray  # (iterations + 1,) best f after initialisation and each iteration
    evaluations: int
    iterations: int  # iterations run (fewer than T_max when the stall rule stopped the swarm)


def inertia_weight(params: PSOParams, k: int | np.ndarray, u: float | np.ndarray) -> np.ndarray:
    """Eq. 13 (stochastic) or Eq. 12 (linear) at iteration k of T; u ~ U(0, 1) gives r_b."""
    t = np.asarray(k, dtype=np.float64) / max(params.iterations, 1)
    if params.inertia == "stochastic":
        t = t * np.exp(params.r_b * (2.0 * np.asarray(u) - 1.0))  # Eq. 13, r_b ~ U(-r_b, r_b)
    return params.w_max - (params.w_max - params.w_min) * t  # Eq. 12 when r_b = 0


def obl_factor(params: PSOParams, shape: tuple[int, ...], rng: np.random.Generator) -> np.ndarray:
    """The r of Eq. 16 (ones for the plain opposition of Eq. 14)."""
    if params.obl == "plain":
        return np.ones(shape)
    if params.obl_r == "uniform":
        return rng.random(shape)
    r = rng.normal(params.obl_r_mean, params.obl_r_std, shape)
    np.minimum(r, 1.0, out=r)
    np.maximum(r, 0.0, out=r)
    return r


def _draw_block(params: PSOParams, k0: int, count: int, n: int, d: int, rng: np.random.Generator):
    """Random numbers of iterations k0 .. k0 + count - 1, always drawn in this order.

    Inertia weights (Eq. 13's r_b), then r1 and r2 of Eq. 24, then Eq. 16's r for the n pbest
    rows and gbest. Both drivers consume exactly these, so they give identical swarms.
    """
    w = inertia_weight(params, np.arange(k0, k0 + count), rng.random(count))
    r12 = rng.random((count, 2, n, d))
    if params.obl == "none":
        ro = np.empty((count, 0, d))
    else:
        ro = obl_factor(params, (count, n + 1, d), rng)
    return w, r12, ro


@njit(cache=True)
def _move(x, v, pbest, gbest, w, r12, c1, c2, lb, ub, v_max):
    """Eq. 24-25 in place: velocity update clamped to +-v_max, position clipped to [lb, ub]."""
    n, d = x.shape
    for i in range(n):
        for j in range(d):
            vij = w * v[i, j] + c1 * r12[0, i, j] * (pbest[i, j] - x[i, j])
            vij += c2 * r12[1, i, j] * (gbest[j] - x[i, j])
            vij = min(max(vij, -v_max[j]), v_max[j])
            xij = x[i, j] + vij
            if xij < lb[j]:
                xij, vij = lb[j], 0.0
            elif xij > ub[j]:
                xij, vij = ub[j], 0.0
            x[i, j] = xij
            v[i, j] = vij


@njit(cache=True)
def _keep_better(x, fx, best, best_f, gbest, gbest_f):
    """Rows of x that beat best_f replace best in place (pbest update; Eq. 26 for opposites).

    With x of one row more than best, that last row is gbest's opposite (Eq. 26 on gbest).
    Finally gbest (and gbest_f[0]) take the best pbest if it is better. Returns True when
    gbest changed.
    """
    n = best.shape[0]
    for i in range(n):
        if fx[i] < best_f[i]:
            best_f[i] = fx[i]
            best[i, :] = x[i, :]
    changed = False
    if x.shape[0] > n and fx[n] < gbest_f[0]:
        gbest_f[0] = fx[n]
        gbest[:] = x[n, :]
        changed = True
    g = 0
    for i in range(1, n):
        if best_f[i] < best_f[g]:
            g = i
    if best_f[g] < gbest_f[0]:
        gbest_f[0] = best_f[g]
        gbest[:] = best[g, :]
        changed = True
    return changed


@njit(cache=True)
def _opposites(pbest, gbest, r, lb, ub, centred, out):
    """Eq. 16 for every pbest row and for gbest (last row of out), clipped to [lb, ub].

    centred: in box-centred coordinates, m - (x - m) r with m = (lb + ub) / 2.
    """
    n, d = pbest.shape
    for i in range(n + 1):
        for j in range(d):
            src = pbest[i, j] if i < n else gbest[j]
            if centred:
                m = 0.5 * (lb[j] + ub[j])
                o = m - (src - m) * r[i, j]
            else:
                o = lb[j] + ub[j] - src * r[i, j]
            out[i, j] = min(max(o, lb[j]), ub[j])


@njit(cache=True)
def stalled(f_now, stall, patience, rel_tol):
    """The stopping rules after one iteration, on stall = [reference f, iterations without
    improvement, target, give-up iteration, iterations run] (`stall_state`).

    gbest improves when it drops below the reference by more than rel_tol of it (any finite
    value improves on +inf); True when `patience` > 0 iterations in a row did not improve, or
    when the give-up iteration (> 0) is reached with gbest not below the target.
    """
    ref = stall[0]
    stall[4] += 1.0
    if f_now < ref and (not math.isfinite(ref) or ref - f_now > rel_tol * abs(ref)):
        stall[0] = f_now
        stall[1] = 0.0
    else:
        stall[1] += 1.0
    if patience > 0 and stall[1] >= patience:
        return True
    return stall[3] > 0 and stall[4] >= stall[3] and not f_now < stall[2]


def stall_state(f0: float, target: float, give_up: int) -> np.ndarray:
    """The initial state of `stalled`: reference f0; give up at iteration `give_up` (0: never)
    unless gbest is below `target` by then."""
    return np.array([f0, 0.0, target, float(give_up), 0.0])


@dataclass
class Swarm:
    """The swarm's arrays, updated in place by the block kernels."""

    x: np.ndarray  # (n, d) positions
    v: np.ndarray  # (n, d) velocities
    pbest: np.ndarray
    pbest_f: np.ndarray
    gbest: np.ndarray  # (d,)
    gbest_f: np.ndarray  # (1,)
    lb: np.ndarray
    ub: np.ndarray
    v_max: np.ndarray
    opp: np.ndarray  # (n + 1, d) opposites of the pbest rows and of gbest (last row)
    history: np.ndarray
    stall: np.ndarray  # (5,) the stopping rules' state (`stall_state`)


# run_block(swarm, params, w, r12, ro, k0) -> iterations run, fewer than len(w) when stopped
BlockRunner = Callable[[Swarm, PSOParams, np.ndarray, np.ndarray, np.ndarray, int], int]


def _python_block(f: Objective) -> BlockRunner:
    """One block of iterations with a Python objective between the compiled kernels."""

    def run(sw: Swarm, params: PSOParams, w, r12, ro, k0: int) -> int:
        use_obl = ro.shape[1] > 0
        centred = params.obl_frame == "centred"
        for i in range(w.shape[0]):
            _move(sw.x, sw.v, sw.pbest, sw.gbest, w[i], r12[i], params.c1, params.c2, sw.lb, sw.ub, sw.v_max)
            fx = np.asarray(f(sw.x), dtype=np.float64)  # Eq. 24-25, then the pbest/gbest update
            _keep_better(sw.x, fx, sw.pbest, sw.pbest_f, sw.gbest, sw.gbest_f)
            if use_obl:
                _opposites(sw.pbest, sw.gbest, ro[i], sw.lb, sw.ub, centred, sw.opp)  # Eq. 16
                # Eq. 26 on every pbest and on gbest (the last row)
                fo = np.asarray(f(sw.opp), dtype=np.float64)
                _keep_better(sw.opp, fo, sw.pbest, sw.pbest_f, sw.gbest, sw.gbest_f)
            sw.history[k0 + i] = sw.gbest_f[0]
            if stalled(sw.gbest_f[0], sw.stall, params.stall_iterations, params.stall_rel_tol):
                return i + 1
        return w.shape[0]

    return run


def run_swarm(
    f: Objective,
    run_block: BlockRunner,
    lb: np.ndarray,
    ub: np.ndarray,
    params: PSOParams,
    rng: np.random.Generator,
    init: np.ndarray | None = None,
    target: float = math.inf,
    give_up: int = 0,
) -> PSOResult:
    """The improved PSO's loop; `f` scores the initial swarm, `run_block` runs the iterations.

    With `give_up` > 0 the swarm stops at that iteration unless gbest is below `target` (a
    caller that only wants to beat an incumbent stops searching in vain early).
    """
    lb = np.asarray(lb, dtype=np.float64).ravel()
    ub = np.asarray(ub, dtype=np.float64).ravel()
    if lb.shape != ub.shape or np.any(~np.isfinite(lb)) or np.any(~np.isfinite(ub)) or np.any(ub < lb):
        raise ValueError(f"bounds must be finite with lb <= ub, got lb={lb}, ub={ub}")
    n, d = params.population, lb.size
    span = ub - lb
    v_max = params.v_max_frac * span

    if init is None:
        x = lb + rng.random((n, d)) * span
    else:
        x = np.clip(np.asarray(init, dtype=np.float64).reshape(n, d), lb, ub)
    v = v_max * rng.random((n, d))  # Eq. 19-20
    fx = np.asarray(f(x), dtype=np.float64)
    pbest, pbest_f = x.copy(), fx.copy()
    g = int(np.argmin(pbest_f))
    gbest, gbest_f = pbest[g].copy(), pbest_f[g : g + 1].copy()  # gbest_f: a 1-element array
    history = np.empty(params.iterations + 1)
    history[0] = gbest_f[0]
    opp = np.empty((n + 1, d))
    sw = Swarm(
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
        stall_state(gbest_f[0], target, give_up),
    )

    done = 0
    for k0 in range(1, params.iterations + 1, params.draw_block):
        count = min(params.draw_block, params.iterations + 1 - k0)
        w, r12, ro = _draw_block(params, k0, count, n, d, rng)
        ran = run_block(sw, params, w, r12, ro, k0)
        done += ran
        if ran < count:
            break

    use_obl = params.obl != "none"
    evaluations = n + done * (n + (n + 1 if use_obl else 0))
    return PSOResult(
        x=gbest, f=float(gbest_f[0]), history=history[: done + 1], evaluations=evaluations, iterations=done
    )


def minimise(
    f: Objective,
    lb: np.ndarray,
    ub: np.ndarray,
    params: PSOParams,
    rng: np.random.Generator,
    init: np.ndarray | None = None,
    target: float = math.inf,
    give_up: int = 0,
) -> PSOResult:
    """Minimise `f` over the box [lb, ub] with the improved PSO.

    `init` optionally gives the initial positions, (population, d); they are clipped to the box.
    The swarm arithmetic runs in small compiled kernels; `f` is any vectorised callable.
    `target` and `give_up`: see `run_swarm`.
    """
    return run_swarm(f, _python_block(f), lb, ub, params, rng, init, target, give_up)
