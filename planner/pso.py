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
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numba
import numpy as np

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

    def __post_init__(self) -> None:
        if self.population < 1 or self.iterations < 0:
            raise ValueError(
                f"population must be >= 1 and iterations >= 0, got {self.population}, {self.iterations}"
            )
        for name in ("w_max", "w_min", "c1", "c2", "r_b", "obl_r_std", "v_max_frac"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        if self.inertia not in ("stochastic", "linear"):
            raise ValueError(f"inertia must be 'stochastic' or 'linear', got {self.inertia!r}")
        if self.obl not in ("stochastic", "plain", "none"):
            raise ValueError(f"obl must be 'stochastic', 'plain' or 'none', got {self.obl!r}")
        if self.obl_r not in ("clipped_normal", "uniform"):
            raise ValueError(f"obl_r must be 'clipped_normal' or 'uniform', got {self.obl_r!r}")


BASIC_PSO = PSOParams(inertia="linear", obl="none")  # the paper's "PSO": LDIW (Eq. 12), no OBL


@dataclass(frozen=True)
class PSOResult:
    """Best point found, its value, the best value after each iteration, and the cost."""

    x: np.ndarray
    f: float
    history: np.ndarray  # (iterations + 1,) best f after initialisation and each iteration
    evaluations: int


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


BLOCK = 64  # iterations whose random numbers are drawn in one go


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


@dataclass(frozen=True)
class CompiledObjective:
    """An objective `fn(X, data) -> (n,)` compiled with numba, and the data it reads.

    Calling it is an ordinary vectorised objective; `minimise` recognises it and runs its whole
    iteration loop compiled (same random numbers, same result, no Python per iteration).
    """

    fn: Callable
    data: tuple

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return self.fn(x, self.data)


@numba.njit(cache=True)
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


@numba.njit(cache=True)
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


@numba.njit(cache=True)
def _opposites(pbest, gbest, r, lb, ub, out):
    """Eq. 16 for every pbest row and for gbest (last row of out), clipped to [lb, ub]."""
    n, d = pbest.shape
    for i in range(n + 1):
        for j in range(d):
            src = pbest[i, j] if i < n else gbest[j]
            out[i, j] = min(max(lb[j] + ub[j] - src * r[i, j], lb[j]), ub[j])


# Not cached: numba cannot reload a cached function specialised on a dispatcher argument
# ("underlying object has vanished"); it compiles once per process, in the planners' warm-up.
@numba.njit(cache=False)
def _iterate_compiled(
    fn, data, x, v, pbest, pbest_f, gbest, gbest_f, lb, ub, v_max, c1, c2, w, r12, ro, opp, history, k0
):
    """The loop body of `minimise` for a compiled objective, one block of iterations."""
    use_obl = ro.shape[1] > 0
    for i in range(w.shape[0]):
        _move(x, v, pbest, gbest, w[i], r12[i], c1, c2, lb, ub, v_max)
        _keep_better(x, fn(x, data), pbest, pbest_f, gbest, gbest_f)
        if use_obl:
            _opposites(pbest, gbest, ro[i], lb, ub, opp)
            _keep_better(opp, fn(opp, data), pbest, pbest_f, gbest, gbest_f)
        history[k0 + i] = gbest_f[0]


def minimise(
    f: Objective,
    lb: np.ndarray,
    ub: np.ndarray,
    params: PSOParams,
    rng: np.random.Generator,
    init: np.ndarray | None = None,
) -> PSOResult:
    """Minimise `f` over the box [lb, ub] with the improved PSO.

    `init` optionally gives the initial positions, (population, d); they are clipped to the box.
    The swarm arithmetic runs in small compiled kernels; `f` is any vectorised Python callable,
    or a `CompiledObjective`, for which the whole loop runs compiled with the same result.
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

    use_obl = params.obl != "none"
    opp = np.empty((n + 1, d))  # opposites of the pbest rows and of gbest (last row)
    compiled = isinstance(f, CompiledObjective)
    for k0 in range(1, params.iterations + 1, BLOCK):
        count = min(BLOCK, params.iterations + 1 - k0)
        w, r12, ro = _draw_block(params, k0, count, n, d, rng)
        if compiled:
            _iterate_compiled(
                f.fn,
                f.data,
                x,
                v,
                pbest,
                pbest_f,
                gbest,
                gbest_f,
                lb,
                ub,
                v_max,
                params.c1,
                params.c2,
                w,
                r12,
                ro,
                opp,
                history,
                k0,
            )
            continue
        for i in range(count):
            _move(x, v, pbest, gbest, w[i], r12[i], params.c1, params.c2, lb, ub, v_max)  # Eq. 24-25
            _keep_better(x, np.asarray(f(x), dtype=np.float64), pbest, pbest_f, gbest, gbest_f)
            if use_obl:
                _opposites(pbest, gbest, ro[i], lb, ub, opp)  # Eq. 16
                # Eq. 26 on every pbest and on gbest (the last row)
                _keep_better(opp, np.asarray(f(opp), dtype=np.float64), pbest, pbest_f, gbest, gbest_f)
            history[k0 + i] = gbest_f[0]

    evaluations = n + params.iterations * (n + (n + 1 if use_obl else 0))
    return PSOResult(x=gbest, f=float(gbest_f[0]), history=history, evaluations=evaluations)
