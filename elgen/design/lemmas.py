"""Lemma bounded_pd_function and Corollary cor:bounded_pd_function_2 (Appendix A), repaired.

    g(x, y) = a x² + b y² − c x y² − d x y            (Lemma bounded_pd_function)
    h(x, y) = g(x, y) − e x − f y                       (Corollary cor:bounded_pd_function_2)

The bound functions work on floats and CasADi SX alike (the gain-design chain calls them with SX).
``exact_b_threshold`` computes the least b for which h > 0 on the Corollary's region by a second,
independent route (1-D maximisations of −(h − b y²)/y²), to measure how conservative the
Corollary's sufficient conditions are.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.optimize import minimize_scalar

INF = float("inf")


def g_value(a, b, c, d, x, y):
    return a * x**2 + b * y**2 - c * x * y**2 - d * x * y  # Lemma bounded_pd_function


def h_value(a, b, c, d, e, f, x, y):
    return g_value(a, b, c, d, x, y) - e * x - f * y  # Corollary cor:bounded_pd_function_2


def lemma_b_bound(a, c, d, X):
    """eq. b_bound_lemma_pd: g > 0 on [0, X] x [0, inf) except the origin iff b > c X + d²/(4a) (a > 0).

    The bound is tight: at x = X, y = d X / (2 (b − c X)) the minimum of g is X² (a − d²/(4 (b − c X))).
    """
    return c * X + d**2 / (4 * a)


@dataclass(frozen=True)
class CorollaryBounds:
    """The repaired Corollary 2 with a = a* + a1 (a1 = split·a) and b = b* + b1.

    h > 0 on R = ([x_T, X] x [0, inf)) ∪ ([0, X] x [y_T, inf)) except the origin when
      a-condition:  a1 > e / x_T                                   (printed: a1 > e / X)
      b-condition:  b > b* + max(b1x, b1y)
    with b* = c X + d²/(4 a*) (Lemma), b1y = e²/(4 a1 y_T²) + f / y_T, b1x = f² / (4 (a1 x_T² − e x_T))
    (printed: f / (4 (...))). x_T = X − ϑ, y_T = Y − ε in the Corollary's notation.
    """

    a_star: object
    a1: object
    b_star: object
    b1x: object
    b1y: object
    a_bound: object          # e / x_T
    b_required_x: object     # b* + b1x
    b_required_y: object     # b* + b1y


def _positive_or_inf(cond, value, symbolic: bool, guard: bool = True):
    """value where cond > 0, else +inf (a bound that cannot be met); ``guard=False`` gives the raw value."""
    if not guard:
        return value
    if symbolic:
        return ca.if_else(cond > 0, value, INF)
    return value if cond > 0 else INF


def corollary_bounds(a, c, d, e, f, X, x_T, y_T, split, *, guard: bool = True) -> CorollaryBounds:
    """``guard=False`` drops the +inf guards (for the optimiser, where the a-condition and A_1 > 0 are
    constraints that keep a*, a1 and a1 x_T² − e x_T positive at feasible points)."""
    symbolic = any(isinstance(v, (ca.SX, ca.MX)) for v in (a, c, d, e, f, X, x_T, y_T, split))
    a1 = split * a
    a_star = (1 - split) * a
    b_star = _positive_or_inf(a_star, lemma_b_bound(a_star, c, d, X), symbolic, guard)
    D = a1 * x_T**2 - e * x_T
    b1x = _positive_or_inf(D, f**2 / (4 * D), symbolic, guard)                     # f²/4, not f/4
    b1y = _positive_or_inf(a1, e**2 / (4 * a1 * y_T**2) + f / y_T, symbolic, guard)  # e²/4a1, not e/4a1
    return CorollaryBounds(a_star=a_star, a1=a1, b_star=b_star, b1x=b1x, b1y=b1y, a_bound=e / x_T,
                           b_required_x=b_star + b1x, b_required_y=b_star + b1y)


def _phi(a, c, d, e, f, x, y):
    """−(h − b y²)/y²: h > 0 at (x, y), y > 0, iff b > phi."""
    return c * x + (d * x + f) / y + (e * x - a * x**2) / y**2


def exact_b_threshold(a, c, d, e, f, X, x_T, y_T, *, grid: int = 4001) -> tuple[float, tuple[float, float]]:
    """Least b with h > 0 on R (the Corollary's region, x <= X) and the point (x, y) where it binds.

    For fixed x with k = a x² − e x > 0 and m = d x + f, the sup over y > 0 of phi is c x + m²/(4k) at
    y = 2k/m; on [0, x_T) only y >= y_T counts. Returns (inf, point) when h <= 0 on the segment y = 0
    of R for every b (a x_T² − e x_T <= 0: the exact form of the a-condition).
    """
    a, c, d, e, f, X, x_T, y_T = map(float, (a, c, d, e, f, X, x_T, y_T))
    if a * x_T**2 - e * x_T <= 0:
        return INF, (x_T, 0.0)

    def best_y(x, lower):
        k, m = a * x**2 - e * x, d * x + f
        if k > 0 and m > 0:
            return max(2 * k / m, lower)
        if k > 0 and m == 0:
            return INF
        return lower

    def value(x, lower):
        y = best_y(x, lower)
        if y == INF:            # m = 0: phi -> c x as y -> inf
            return c * x
        if y == 0.0:
            return INF
        return _phi(a, c, d, e, f, x, y)

    pieces = [(x_T, X, 0.0), (0.0, x_T, y_T)]
    best, arg = -INF, (X, 0.0)
    for lo, hi, lower in pieces:
        if hi <= lo:
            continue
        xs = np.linspace(lo, hi, grid)
        vals = np.array([value(x, lower) for x in xs])
        i = int(np.argmax(vals))
        xa, xb = xs[max(i - 1, 0)], xs[min(i + 1, grid - 1)]
        if xb > xa:
            r = minimize_scalar(lambda x: -value(x, lower), bounds=(xa, xb), method="bounded",
                                options={"xatol": 1e-13 * max(1.0, hi)})
            cand = [(vals[i], xs[i]), (-r.fun, r.x)]
        else:
            cand = [(vals[i], xs[i])]
        v, x = max(cand)
        if v > best:
            best, arg = v, (float(x), float(best_y(x, lower)))
    return float(best), arg
