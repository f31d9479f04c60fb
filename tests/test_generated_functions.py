"""Every generated C function equals an independent NumPy evaluation of the paper's formulas."""
from __future__ import annotations

import zlib

import numpy as np
import pytest

import elgen
from conftest import PAPER
from paper_formulas import TWO_LINK, adaptive, constant_gain, qddot, variable_gain

RTOL = 1e-12
BASE = {"variable_gain": "sim1_undirected", "constant_gain": "sim2_directed", "adaptive": "sim3_adaptive"}
CASES = [(c, t) for c in BASE for t in ("mixed", "state", "time")]


def close(a, b, what):
    a, b = np.asarray(a, float).ravel(), np.asarray(b, float).ravel()
    err = np.linalg.norm(a - b)
    # a trigger value is a difference of O(1) terms: its rounding is relative to them, not to the value
    assert err <= RTOL * max(np.linalg.norm(b), 1e-3), f"{what}: |C - NumPy| = {err:.3e}, " \
                                                                          f"|NumPy| = {np.linalg.norm(b):.3e}"


def random_spd(rng, k):
    A = rng.standard_normal((k, k))
    return A @ A.T + 0.5 * np.eye(k)


def pack(names, values):
    """Gains vector from the layout names (K[i,j] 1-based, column-major as documented)."""
    out = []
    for nm in names:
        if "[" in nm:
            base, idx = nm[:-1].split("[")
            i, j = (int(v) - 1 for v in idx.split(","))
            out.append(values[base][i, j])
        else:
            out.append(values[nm])
    return np.array(out, float)


@pytest.fixture(scope="module")
def builds():
    return {}


def get_build(builds, controller, trigger):
    key = (controller, trigger)
    if key not in builds:
        spec = elgen.load_spec(PAPER / f"{BASE[controller]}.toml", [f"trigger.kind={trigger}"])
        builds[key] = (spec, elgen.codegen(spec))
    return builds[key]


@pytest.mark.parametrize("controller,trigger", CASES)
def test_agent_functions_match_paper_formulas(builds, controller, trigger):
    spec, b = get_build(builds, controller, trigger)
    lay = b.layout
    assert lay["controller"] == controller and lay["trigger"] == trigger
    f = {name: b.function(name) for name in ("rhs", "hold", "trigger", "errors", "lyapunov")}
    rng = np.random.default_rng(zlib.crc32(f"{controller}-{trigger}".encode()))   # hash() of str varies per process
    p, r = 2, 5
    for _ in range(25):
        par = np.array([rng.uniform(0.5, 3), rng.uniform(0.5, 3), rng.uniform(0.5, 2), rng.uniform(0.5, 2),
                        rng.uniform(0, 10)])
        q, dq = rng.uniform(-np.pi, np.pi, p), rng.standard_normal(p)
        sq, sv, tau, q0 = (rng.standard_normal(p) for _ in range(4))
        t = rng.uniform(0, 10)
        if controller == "variable_gain":
            x = np.concatenate([q, dq, [rng.uniform(0, 3)]])
            g = {"alpha": rng.uniform(0.1, 3), "beta": rng.uniform(0.1, 3), "kappa": rng.uniform(0.1, 2),
                 "eps": rng.uniform(0.05, 1)}
            k = pack(lay["gains"], g)
            w = np.array([rng.uniform(0, 4)])
            m = rng.standard_normal(p)
            ref = variable_gain(TWO_LINK, trigger, x, sq, sv, tau, m, t, par, k, q0=q0, mu_bar=w[0])
        elif controller == "constant_gain":
            x = np.concatenate([q, dq])
            g = {"mu": rng.uniform(0.5, 6), "beta1": rng.uniform(0, 1), "beta2": rng.uniform(0, 1),
                 "a": rng.uniform(0.1, 2), "kappa": rng.uniform(0.05, 1)}
            k = pack(lay["gains"], g)
            w = np.array([rng.uniform(0.1, 1)])
            m = rng.standard_normal(p)
            ref = constant_gain(TWO_LINK, trigger, x, sq, sv, tau, m, t, par, k, q0=q0, gamma_i=w[0])
        else:
            x = np.concatenate([q, dq, rng.standard_normal(r) * 5])
            K, Lam = random_spd(rng, p), random_spd(rng, r)
            lam = np.linalg.eigvalsh(K)
            g = {"alpha": rng.uniform(0.2, 3), "K": K, "Lambda": Lam, "Lambda_inv": np.linalg.inv(Lam),
                 "gamma": rng.uniform(0.05, 0.95), "sigma": rng.uniform(0.1, 5), "kappa": rng.uniform(0.05, 1),
                 "lambda_min_K": lam[0], "lambda_max_K": lam[-1]}
            k = pack(lay["gains"], g)
            w = np.zeros(0)
            m = rng.standard_normal(2 * p)
            ref = adaptive(TWO_LINK, trigger, x, sq, sv, tau, m, t, par, g, q0=q0)
        close(f["rhs"](x, sq, sv, tau, par, k, m, t), ref["xdot"], "rhs")
        tau_c, m_c = f["hold"](x, sq, sv, par, k)
        close(tau_c, ref["tau"], "hold tau")
        close(m_c, ref["m"], "hold m")
        close(f["trigger"](x, sq, sv, m, t, par, k), ref["f"], "trigger")
        close(f["errors"](x, sq, sv, m, par, k), ref["err"], "errors")
        close(f["lyapunov"](x, sq, sv, q0, par, k, w), ref["terms"], "lyapunov")


def test_model_functions_match_paper(builds):
    _, b = get_build(builds, "adaptive", "mixed")
    fM, fC, fg, fY, fth, fdd = (b.function(n) for n in ("M", "C", "g", "Y", "theta", "qddot"))
    rng = np.random.default_rng(7)
    for _ in range(30):
        par = np.array([rng.uniform(0.5, 3), rng.uniform(0.5, 3), rng.uniform(0.5, 2), rng.uniform(0.5, 2),
                        rng.uniform(0, 10)])
        q, dq, x, y, tau = rng.uniform(-4, 4, 2), *(rng.standard_normal(2) for _ in range(4))
        close(fM(q, par), TWO_LINK["M"](q, par), "M")
        close(fC(q, dq, par), TWO_LINK["C"](q, dq, par), "C")
        close(fg(q, par), TWO_LINK["g"](q, par), "g")
        close(fY(q, dq, x, y), TWO_LINK["Y"](q, dq, x, y), "Y")
        close(fth(par), TWO_LINK["theta"](par), "theta")
        close(fdd(q, dq, tau, par), qddot(TWO_LINK, q, dq, tau, par), "qddot")
        # property P6, as a cross-check of the printed Y and Theta
        close(TWO_LINK["Y"](q, dq, x, y) @ TWO_LINK["theta"](par),
              TWO_LINK["M"](q, par) @ x + TWO_LINK["C"](q, dq, par) @ y + TWO_LINK["g"](q, par), "P6")


def test_external_function_is_the_compiled_library(builds):
    """b.function() evaluates the .so of the build (not the symbolic expression)."""
    _, b = get_build(builds, "constant_gain", "mixed")
    f = b.function("rhs")
    assert f.is_a("External") or "External" in str(f)
    assert b.library.name.endswith(f"{b.hash}.so")
