"""The paper's formulas written out in NumPy, independently of elgen (for checking generated code).

Two-link manipulator: Section VI (M, C, g as printed, Θ and Y as printed in the figure*).
Controllers: Sections III, IV, V, written from the equations.
"""
from __future__ import annotations

import numpy as np


# -- two-link model (par = [m1, m2, d1, d2, g0]) --------------------------------------------------
def M2(q, par):
    m1, m2, d1, d2, g0 = par
    c2 = np.cos(q[1])
    M11 = (m1 + m2) * d1 ** 2 + m2 * d2 ** 2 + 2 * m2 * d1 * d2 * c2
    M12 = m2 * (d2 ** 2 + d1 * d2 * c2)
    return np.array([[M11, M12], [M12, m2 * d2 ** 2]])


def C2(q, dq, par):
    m1, m2, d1, d2, g0 = par
    s2 = np.sin(q[1])
    h = m2 * d1 * d2 * s2
    return np.array([[-h * dq[1], -h * dq[1] - h * dq[0]], [h * dq[0], 0.0]])


def g2(q, par):
    m1, m2, d1, d2, g0 = par
    return np.array([(m1 + m2) * g0 * d1 * np.sin(q[0]) + m2 * g0 * d2 * np.sin(q[0] + q[1]),
                     m2 * g0 * d2 * np.sin(q[0] + q[1])])


def theta2(par):
    m1, m2, d1, d2, g0 = par
    return np.array([(m1 + m2) * d1 ** 2 + m2 * d2 ** 2, m2 * d1 * d2, m2 * d2 ** 2, (m1 + m2) * g0 * d1,
                     m2 * g0 * d2])


def Y2(q, dq, x, y):
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    s12 = np.sin(q[0] + q[1])
    # the transpose of the printed 5 x 2 matrix
    return np.array([
        [x[0], 2 * x[0] * c2 + x[1] * c2 - y[0] * s2 * dq[1] - y[1] * s2 * dq[1] - y[1] * s2 * dq[0], x[1],
         np.sin(q[0]), s12],
        [0.0, x[0] * c2 + y[0] * s2 * dq[0], x[0] + x[1], 0.0, s12],
    ])


TWO_LINK = {"M": M2, "C": C2, "g": g2, "Y": Y2, "theta": theta2}


# -- controllers --------------------------------------------------------------------------------
def qddot(model, q, dq, tau, par):
    return np.linalg.solve(model["M"](q, par), tau - model["C"](q, dq, par) @ dq - model["g"](q, par))


def variable_gain(model, trigger, x, sq, sv, tau, m, t, par, k, q0=None, mu_bar=None):
    """k = [alpha, beta, kappa, eps]; x = [q, dq, mu]."""
    p = len(sq)
    q, dq, mu = x[:p], x[p:2 * p], x[2 * p]
    alpha, beta, kappa, eps = k
    z = sq + mu * dq
    out = {"xdot": np.concatenate([dq, qddot(model, q, dq, tau, par), [alpha * dq @ dq]]),
           "tau": -z, "m": z, "err": m - z}
    e = m - z
    if trigger == "mixed":
        out["f"] = e @ e - beta * dq @ dq - kappa * np.exp(-eps * t)
    elif trigger == "state":
        out["f"] = np.linalg.norm(e) - beta * np.linalg.norm(dq)
    else:
        out["f"] = np.linalg.norm(e) - kappa * np.exp(-eps * t)
    if q0 is not None:
        u = q - q0
        out["terms"] = np.array([0.5 * u @ sq, 0.5 * dq @ model["M"](q, par) @ dq, (mu - mu_bar) ** 2 / (2 * alpha)])
    return out


def constant_gain(model, trigger, x, sq, sv, tau, m, t, par, k, q0=None, gamma_i=None):
    """k = [mu, beta1, beta2, a, kappa]; x = [q, dq]."""
    p = len(sq)
    q, dq = x[:p], x[p:2 * p]
    mu, b1, b2, a, kappa = k
    z = sq + mu * sv
    e = m - z
    out = {"xdot": np.concatenate([dq, qddot(model, q, dq, tau, par)]), "tau": -z, "m": z, "err": e}
    st = b1 ** 2 / mu ** 2 * sq @ sq + b2 ** 2 * sv @ sv
    om = a * np.exp(-kappa * t)
    out["f"] = e @ e - {"mixed": st + om, "state": st, "time": om}[trigger]
    if q0 is not None:
        u = q - q0
        Mq = model["M"](q, par)
        out["terms"] = np.array([gamma_i * u @ sq, 0.5 * gamma_i * dq @ Mq @ dq, gamma_i / mu * u @ Mq @ dq])
    return out


def adaptive(model, trigger, x, sq, sv, tau, m, t, par, gains, q0=None):
    """gains: dict alpha, K (p,p), Lambda (r,r), gamma, sigma, kappa; x = [q, dq, theta_hat]."""
    p = len(sq)
    q, dq, th = x[:p], x[p:2 * p], x[2 * p:]
    alpha, K, Lam = gains["alpha"], gains["K"], gains["Lambda"]
    dqr, ddqr = -alpha * sq, -alpha * sv
    s = dq - dqr
    Y = model["Y"](q, dq, ddqr, dqr)
    Yth = Y @ th
    e, eps = m[:p] - s, m[p:] - Yth
    lam = np.linalg.eigvalsh(K)
    lmin, lmax = lam[0], lam[-1]
    out = {"xdot": np.concatenate([dq, qddot(model, q, dq, tau, par), -Lam @ Y.T @ s]),
           "tau": -K @ s + Yth, "m": np.concatenate([s, Yth]), "err": np.concatenate([e, eps])}
    errs = np.linalg.norm(eps) + lmax * np.linalg.norm(e)
    st = gains["gamma"] / 2 * lmin * np.linalg.norm(s)
    om = gains["sigma"] * np.sqrt(lmin) * np.exp(-gains["kappa"] * t)
    out["f"] = errs - {"mixed": st + om, "state": st, "time": om}[trigger]
    if q0 is not None:
        tt = model["theta"](par) - th
        out["terms"] = np.array([0.5 * s @ model["M"](q, par) @ s, 0.5 * tt @ np.linalg.solve(Lam, tt)])
    return out
