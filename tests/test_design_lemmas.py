"""Lemma bounded_pd_function and Corollary cor:bounded_pd_function_2 (repaired): positivity on dense samples
with the computed bounds, and failures just below them (the Lemma's bound is tight; the Corollary's is
sufficient, so its failure is shown just below the exact threshold, computed by a second route)."""
from __future__ import annotations

import numpy as np
import pytest

from elgen.design import corollary_bounds, exact_b_threshold, g_value, h_value, lemma_b_bound

CASES = [  # a, c, d, e, f, X, x_T, y_T, split
    (0.8, 0.5, 1.2, 0.6, 3.0, 20.0, 6.0, 1.5, 0.6),
    (0.2116, 4.933, 0.0, 3.0, 177.54, 113.79, 23.76, 1.143, 0.99),   # Simulation 2 at mu_min (beta = 0)
    (2.0, 0.1, 3.0, 0.2, 0.5, 5.0, 1.0, 0.2, 0.5),
]


def _grid(x_lo, x_hi, y_lo, y_hi, n=400, y_log=True):
    xs = np.linspace(x_lo, x_hi, n)
    ys = np.concatenate([[y_lo], np.geomspace(max(y_lo, 1e-6), y_hi, n)]) if y_log else np.linspace(y_lo, y_hi, n)
    return np.meshgrid(xs, ys, indexing="ij")


@pytest.mark.parametrize("a,c,d,X", [(0.8, 0.5, 1.2, 20.0), (0.21, 4.9, 0.7, 113.8), (2.0, 0.1, 3.0, 5.0)])
def test_lemma_positive_with_bound_and_fails_just_below(a, c, d, X):
    b = lemma_b_bound(a, c, d, X)
    assert b == pytest.approx(c * X + d**2 / (4 * a))
    x, y = _grid(0.0, X, 0.0, 1e3 * (1 + X))
    gv = g_value(a, b * (1 + 1e-9), c, d, x, y)
    mask = (x > 0) | (y > 0)
    assert np.all(gv[mask] > 0)
    # just below the bound: the minimiser at x = X, y = d X / (2 (b − c X)) gives g < 0
    bb = b * (1 - 1e-6)
    y_star = d * X / (2 * (bb - c * X))
    assert g_value(a, bb, c, d, X, y_star) < 0
    # a dense sample of the corner of the region finds it (the negative band is ±1e-3 y* wide)
    xs, ys = np.meshgrid(np.linspace(0.99 * X, X, 101), np.linspace(0.99 * y_star, 1.01 * y_star, 401), indexing="ij")
    assert np.any(g_value(a, bb, c, d, xs, ys) < 0)
    assert np.all(g_value(a, b * (1 + 1e-9), c, d, xs, ys) > 0)


@pytest.mark.parametrize("case", CASES)
def test_corollary_positive_on_region_with_its_bounds(case):
    a, c, d, e, f, X, x_T, y_T, split = case
    cb = corollary_bounds(a, c, d, e, f, X, x_T, y_T, split)
    assert cb.a1 > cb.a_bound, "a-condition must hold for these cases"
    b = max(cb.b_required_x, cb.b_required_y) * (1 + 1e-9)
    # R = ([x_T, X] x [0, inf)) ∪ ([0, X] x [y_T, inf)), sampled densely (y up to far beyond the bounds)
    xu, yu = _grid(x_T, X, 0.0, 1e4 * (1 + X))
    xv, yv = _grid(0.0, X, y_T, 1e4 * (1 + X))
    assert np.all(h_value(a, b, c, d, e, f, xu, yu) > 0)
    assert np.all(h_value(a, b, c, d, e, f, xv, yv) > 0)
    # the Corollary is sufficient: its b is not below the exact threshold
    b_exact, _ = exact_b_threshold(a, c, d, e, f, X, x_T, y_T)
    assert b_exact <= b


@pytest.mark.parametrize("case", CASES)
def test_exact_threshold_is_tight(case):
    a, c, d, e, f, X, x_T, y_T, _ = case
    b_exact, (x0, y0) = exact_b_threshold(a, c, d, e, f, X, x_T, y_T)
    assert h_value(a, b_exact * (1 - 1e-6), c, d, e, f, x0, y0) < 0
    assert (x_T <= x0 <= X) or (y0 >= y_T)               # the failing point lies in R
    xu, yu = _grid(x_T, X, 0.0, 1e4 * (1 + X), n=300)
    xv, yv = _grid(0.0, X, y_T, 1e4 * (1 + X), n=300)
    bb = b_exact * (1 + 1e-6)
    assert np.all(h_value(a, bb, c, d, e, f, xu, yu) > 0) and np.all(h_value(a, bb, c, d, e, f, xv, yv) > 0)


def test_corollary_components_tight_and_printed_slips_fail():
    """z = a1 x² + b1 y² − e x − f y: b1y is tight on V, b1x on U; the printed versions
    (e/4a1 for e²/4a1 in the discriminant, f/4 for f²/4, a1 > e/X for a1 > e/(X − ϑ)) are not bounds."""
    a1, e, f, x_T, y_T, X = 0.3, 2.0, 6.0, 10.0, 1.5, 30.0
    z = lambda b1, x, y: a1 * x**2 + b1 * y**2 - e * x - f * y
    cb = corollary_bounds(2 * a1, 0.0, 0.0, e, f, X, x_T, y_T, 0.5)     # a = 2 a1, split ½ -> a1
    assert cb.a1 == pytest.approx(a1)
    # on V (y >= y_T): worst x = e/(2 a1), y = y_T
    assert z(cb.b1y * (1 + 1e-9), e / (2 * a1), y_T) > 0 > z(cb.b1y * (1 - 1e-6), e / (2 * a1), y_T)
    # on U (x >= x_T): worst x = x_T, y = f/(2 b1)
    b = cb.b1x * (1 - 1e-6)
    assert z(b, x_T, f / (2 * b)) < 0 < z(cb.b1x * (1 + 1e-9), x_T, f / (2 * cb.b1x))
    b_printed = f / (4 * (a1 * x_T**2 - e * x_T))
    assert b_printed < cb.b1x and z(b_printed, x_T, f / (2 * b_printed)) < 0
    # printed a-condition a1 > e/X admits a1 with a1 x_T² − e x_T < 0: z < 0 on U at y = 0 for every b1
    a1_bad = 1.5 * e / X
    assert a1_bad > e / X and a1_bad * x_T**2 - e * x_T < 0


def test_bounds_work_symbolically():
    import casadi as ca
    a = ca.SX.sym("a")
    cb = corollary_bounds(a, 0.5, 1.2, 0.6, 3.0, 20.0, 6.0, 1.5, 0.6)
    f = ca.Function("f", [a], [cb.b_required_x, cb.b_required_y])
    num = corollary_bounds(0.8, 0.5, 1.2, 0.6, 3.0, 20.0, 6.0, 1.5, 0.6)
    bx, by = f(0.8)
    assert float(bx) == pytest.approx(num.b_required_x) and float(by) == pytest.approx(num.b_required_y)
    bx_bad, _ = f(-1.0)                                   # a* <= 0: the bound cannot be met
    assert float(bx_bad) == np.inf
