"""The improved PSO: Eq. 13's weight range, Eq. 16's r distribution, bounds, determinism."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy import stats

from planner.pso import BASIC_PSO, PSOParams, inertia_weight, minimise, obl_factor


def sphere(x: np.ndarray) -> np.ndarray:
    return (x**2).sum(axis=1)


def test_stochastic_inertia_weight_eq13():
    p = PSOParams(iterations=100)
    rng = np.random.default_rng(0)
    for k in (1, 50, 100):
        lin = p.w_max - (p.w_max - p.w_min) * k / 100
        ws = inertia_weight(p, np.full(2000, k), rng.random(2000))
        # w = w_max - (w_max - w_min)(k/T) e^{r_b}, r_b ~ U(-0.1, 0.1)
        lo = p.w_max - (p.w_max - p.w_min) * k / 100 * np.exp(0.1)
        hi = p.w_max - (p.w_max - p.w_min) * k / 100 * np.exp(-0.1)
        assert ws.min() >= lo - 1e-12 and ws.max() <= hi + 1e-12
        assert ws.min() < lin < ws.max()
        # ln((w_max - w) / ((w_max - w_min) k / T)) is r_b: uniform on (-0.1, 0.1)
        rb = np.log((p.w_max - ws) / ((p.w_max - p.w_min) * k / 100))
        assert stats.kstest(rb, stats.uniform(-0.1, 0.2).cdf).pvalue > 1e-3
    linear = dataclasses.replace(p, inertia="linear")
    assert inertia_weight(linear, 50, 0.123) == pytest.approx(0.65)


def test_obl_r_is_clipped_normal():
    p = PSOParams()
    r = obl_factor(p, (200_000,), np.random.default_rng(1))
    assert r.min() == 0.0 and r.max() == 1.0
    # point masses at the clip edges: P(N(0.5, 0.25) < 0) = Phi(-2)
    assert np.mean(r == 0.0) == pytest.approx(stats.norm.cdf(-2), abs=0.002)
    assert np.mean(r == 1.0) == pytest.approx(stats.norm.cdf(-2), abs=0.002)
    inner = r[(r > 0) & (r < 1)]
    trunc = stats.truncnorm(-2, 2, loc=0.5, scale=0.25)
    assert stats.kstest(inner, trunc.cdf).pvalue > 1e-3
    assert np.all(obl_factor(dataclasses.replace(p, obl="plain"), (5,), np.random.default_rng(0)) == 1.0)


def test_minimise_deterministic_and_in_bounds():
    lb, ub = np.array([-5.0, 1.0, 0.0]), np.array([5.0, 3.0, 0.5])
    seen = []

    def f(x):
        seen.append(x.copy())
        return sphere(x - 10)  # optimum outside the box: pushes particles to the bounds

    a = minimise(f, lb, ub, PSOParams(iterations=50), np.random.default_rng(7))
    b = minimise(sphere, lb, ub, PSOParams(iterations=50), np.random.default_rng(7))
    c = minimise(sphere, lb, ub, PSOParams(iterations=50), np.random.default_rng(7))
    allx = np.concatenate(seen)
    assert np.all(allx >= lb) and np.all(allx <= ub)
    assert np.allclose(a.x, ub)  # the best point of the box is its upper corner
    assert np.array_equal(b.x, c.x) and np.array_equal(b.history, c.history)
    assert np.all(np.diff(b.history) <= 0)  # best-so-far never gets worse
    assert a.evaluations == 40 + 50 * (40 + 41)


def test_obl_improves_sphere_over_basic_pso():
    lb, ub = -100 * np.ones(30), 100 * np.ones(30)
    obl = [
        minimise(sphere, lb, ub, PSOParams(population=50, iterations=300), np.random.default_rng(s)).f
        for s in range(5)
    ]
    basic_p = dataclasses.replace(BASIC_PSO, population=50, iterations=600)  # same evaluations
    basic = [minimise(sphere, lb, ub, basic_p, np.random.default_rng(s)).f for s in range(5)]
    assert max(obl) < min(basic)


def test_infeasible_points_never_win():
    def f(x):
        out = sphere(x)
        out[x[:, 0] < 0.5] = np.inf  # half the box infeasible
        return out

    r = minimise(f, -np.ones(2), np.ones(2), PSOParams(iterations=60), np.random.default_rng(3))
    assert np.isfinite(r.f) and r.x[0] >= 0.5
    assert r.f == pytest.approx(0.25, abs=1e-3)


def test_bad_parameters_named():
    with pytest.raises(ValueError, match="c1"):
        PSOParams(c1=-1)
    with pytest.raises(ValueError, match="obl"):
        PSOParams(obl="sometimes")
    with pytest.raises(ValueError, match="bounds"):
        minimise(sphere, np.ones(2), np.zeros(2), PSOParams(), np.random.default_rng(0))


def test_compiled_objective_gives_the_same_swarm():
    """The compiled driver and the Python driver consume the same draws: identical results."""
    import numba

    from planner.pso import CompiledObjective

    @numba.njit(cache=True)
    def shifted_sphere(x, data):
        (centre,) = data
        return ((x - centre) ** 2).sum(axis=1)

    obj = CompiledObjective(shifted_sphere, (np.array([0.3, -0.2, 0.1]),))
    lb, ub = -np.ones(3), np.ones(3)
    for params in (PSOParams(iterations=150), BASIC_PSO, PSOParams(obl="plain", iterations=70)):
        fast = minimise(obj, lb, ub, params, np.random.default_rng(11))
        slow = minimise(lambda x: obj(x), lb, ub, params, np.random.default_rng(11))
        assert np.array_equal(fast.x, slow.x) and np.array_equal(fast.history, slow.history)
        assert fast.evaluations == slow.evaluations
    assert fast.f == pytest.approx(0.0, abs=1e-6)
