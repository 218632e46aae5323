"""The time-optimal rest-to-rest S-curve of `scurve.py` as njit functions on tuples, for the
propagation kernel (`propagate.py`): the same closed forms by the same operations, so the
kernel's times equal the followers' (`controller.fleet.scurve`) bit for bit.

A curve is (d, tj, ta, tv, a_peak, v_peak) (`sc_make`). `sc_prep` computes once per curve the
constants a time-at-position needs (the kernel asks a curve its time at many points: every
cell's entry and exit along a run); `sc_time_at_p` takes them.
"""

from __future__ import annotations

import math

from planner.geometry.jit import njit


@njit(cache=True)
def sc_make(distance, v_max, a_max, j_max):
    """(d, tj, ta, tv, a_peak, v_peak) of `scurve.scurve`."""
    d = abs(distance)
    if d == 0.0:
        return (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    inv_j = 0.0 if math.isinf(j_max) else 1.0 / j_max
    if math.isinf(a_max) and inv_j == 0.0:
        return (d, 0.0, 0.0, d / v_max, math.inf, v_max)
    if not math.isinf(a_max) and a_max * a_max * inv_j <= v_max:
        tj, ta, a = a_max * inv_j, v_max / a_max - a_max * inv_j, a_max
    else:
        tj = math.sqrt(v_max * inv_j)
        ta = 0.0
        a = v_max / tj if tj > 0 else math.inf
    if v_max * (2.0 * tj + ta) <= d:
        return (d, tj, ta, d / v_max - (2.0 * tj + ta), a, v_max)
    if inv_j == 0.0:
        t = math.sqrt(d / a_max)
        return (d, 0.0, t, 0.0, a_max, a_max * t)
    if not math.isinf(a_max):
        r = a_max * inv_j
        u = 0.5 * (-r + math.sqrt(r * r + 4.0 * d / a_max))
        if u >= r:
            return (d, r, u - r, 0.0, a_max, a_max * u)
    tj = (d * inv_j / 2.0) ** (1.0 / 3.0)
    return (d, tj, 0.0, 0.0, j_max * tj, j_max * tj * tj)


@njit(cache=True)
def sc_duration(c):
    return 4.0 * c[1] + 2.0 * c[2] + c[3]


@njit(cache=True)
def _accel_position(t, tj, ta, a):
    j = a / tj if tj > 0.0 else math.inf
    if t <= tj:
        return j * t**3.0 / 6.0
    x1 = a * tj * tj / 6.0 if tj > 0.0 else 0.0
    v1 = 0.5 * a * tj
    if t <= tj + ta:
        u = t - tj
        return x1 + v1 * u + 0.5 * a * u * u
    x2 = x1 + v1 * ta + 0.5 * a * ta * ta
    v2 = v1 + a * ta
    u = t - tj - ta
    return x2 + v2 * u + 0.5 * a * u * u - (j * u**3.0 / 6.0 if tj > 0.0 else 0.0)


@njit(cache=True)
def sc_deviation(short, full):
    """`scurve.deviation_s`."""
    if short[0] >= full[0]:
        return sc_duration(full)
    eps = 1e-12
    if short[1] < full[1] - eps:
        return short[1]
    if short[2] < full[2] - eps:
        return short[1] + short[2]
    return 2.0 * short[1] + short[2] + short[3]


@njit(cache=True)
def sc_prep(c):
    """What `sc_time_at` computes on every call, once per curve: (d, tj, ta, a, v_peak,
    duration, half, x_half, and `_accel_time`'s j, x1, v1, x2, v2), by the same operations."""
    tj, ta, a = c[1], c[2], c[4]
    half = 2.0 * tj + ta
    x_half = _accel_position(half, tj, ta, a)
    if tj > 0.0:
        j = a / tj
        x1 = j * tj**3.0 / 6.0
    else:
        j, x1 = math.inf, 0.0
    v1 = 0.5 * a * tj
    x2 = x1 + v1 * ta + 0.5 * a * ta * ta
    v2 = v1 + a * ta
    return (c[0], tj, ta, a, c[5], sc_duration(c), half, x_half, j, x1, v1, x2, v2)


@njit(cache=True, inline="always")
def _accel_time_p(y, p):
    """The time the accelerating half of the curve reaches position y (`scurve.py`'s
    closed forms; Newton's method, bracketed, on the last jerk phase), on `sc_prep`'s constants."""
    tj, ta, a, j, x1, v1, x2, v2 = p[1], p[2], p[3], p[8], p[9], p[10], p[11], p[12]
    if tj > 0.0 and y <= x1:
        return (6.0 * y / j) ** (1.0 / 3.0)
    if y <= x2:
        if a * ta == 0.0:
            return tj
        return tj + (-v1 + math.sqrt(max(v1 * v1 + 2.0 * a * (y - x1), 0.0))) / a
    lo, hi = 0.0, tj
    w = min(max((y - x2) / v2, 0.0), tj) if v2 > 0 else 0.5 * tj
    for _ in range(30):
        f = x2 + v2 * w + 0.5 * a * w * w - j * w**3.0 / 6.0 - y
        if f > 0:
            hi = w
        else:
            lo = w
        df = v2 + a * w - 0.5 * j * w * w
        step = w - f / df if df > 0 else 0.5 * (lo + hi)
        w_new = step if lo < step < hi else 0.5 * (lo + hi)
        if abs(w_new - w) < 1e-15:
            w = w_new
            break
        w = w_new
    return tj + ta + w


@njit(cache=True)
def sc_time_at_p(p, x):
    """`SCurve.time_at`, on the constants of `sc_prep`."""
    if x <= 0.0:
        return 0.0
    if x >= p[0]:
        return p[5]
    if x <= p[7]:
        return _accel_time_p(x, p)
    if x <= p[0] - p[7]:
        return p[6] + (x - p[7]) / p[4]
    return p[5] - _accel_time_p(p[0] - x, p)
