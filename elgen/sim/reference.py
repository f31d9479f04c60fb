"""A plain NumPy implementation of the paper's algorithms with the rk4 event semantics (DESIGN.md §1).

It is written from the paper's formulas directly (not from elgen.control) and vectorised over the
agents, with the agent model as NumPy functions. It serves two purposes: an independent reference
for the compiled simulator in the tests, and the "plain NumPy" baseline of ``make bench``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np


@dataclass
class NumpyModel:
    """Agent model evaluated for all agents at once: q, dq (n, p), par (n, npar)."""

    M: Callable        # (q, par) -> (n, p, p)
    C: Callable        # (q, dq, par) -> (n, p, p)
    g: Callable        # (q, par) -> (n, p)
    Y: Callable        # (q, dq, x, y) -> (n, p, r)
    theta: Callable    # (par) -> (n, r)

    @classmethod
    def from_agent(cls, agent) -> "NumpyModel":
        """Lambdify the agent's SymPy model (plain NumPy code, no CasADi)."""
        import sympy as sp
        sm = agent.symbolic
        if sm is None:
            raise ValueError("the agent has no SymPy model to lambdify")
        p, r = agent.dof, agent.n_theta
        q, dq, x, y, par = list(sm.q), list(sm.dq), list(sm.x), list(sm.y), list(sm.params)

        def vec(expr, args, shape):
            mat = sp.Matrix(expr).reshape(*shape) if shape[0] * shape[1] else None
            f = sp.lambdify(args, mat.tolist() if mat is not None else [], "numpy")

            def call(*arrays):
                cols = [a[:, k] for a in arrays for k in range(a.shape[1])]
                n = arrays[0].shape[0]
                out = f(*cols)
                res = np.empty((n, *shape))
                for i in range(shape[0]):
                    for j in range(shape[1]):
                        res[:, i, j] = np.broadcast_to(np.asarray(out[i][j], dtype=float), (n,))
                return res
            return call

        M = vec(sm.M, q + par, (p, p))
        C = vec(sm.C, q + dq + par, (p, p))
        g = vec(sm.g, q + par, (p, 1))
        Y = vec(sm.Y, q + dq + x + y, (p, r))
        th = vec(sm.theta, par, (r, 1))
        return cls(M=lambda q_, pr: M(q_, pr), C=lambda q_, dq_, pr: C(q_, dq_, pr),
                   g=lambda q_, pr: g(q_, pr)[:, :, 0], Y=lambda q_, dq_, x_, y_: Y(q_, dq_, x_, y_),
                   theta=lambda pr: th(pr)[:, :, 0])


@dataclass
class ReferenceRun:
    x: np.ndarray                    # final states (n, nx): q, dq, controller states
    event_steps: list[np.ndarray]    # per agent: step indices k (event at t = k h), 0 included
    tau: np.ndarray                  # final held inputs (n, p)
    steps: int


def simulate_rk4(spec, t_end: float, h: float, model: NumpyModel | None = None, record: Callable | None = None,
                 tau_max: np.ndarray | None = None, quantum: tuple | None = None) -> ReferenceRun:
    """rk4 with inputs held over each step, neighbour sums recomputed at every stage, triggers checked at
    every step's end (event when f_i ≥ 0), t = 0 an event of every agent. Followers of different models
    (``[[followers]]`` groups) are evaluated group by group; controller states of different lengths (the
    adaptive controller's Θ̂_i) are stored zero-padded to the longest. ``tau_max`` ((n, p) or (p,)): every
    held input clipped to ±tau_max when it is sampled (saturation). ``quantum`` = (quantum_q (p,), quantum_dq (p,)
    or None, velocity "measured" | "difference", period_steps): the noise-free sensing model of [sensing] — every
    period_steps steps the leader's and followers' q (and dq, or dq from the backward difference of the measured q)
    rounded to the nearest multiple of the quantum and held; sums, holds, triggers and the controller states'
    rates use the measurement, the plant the true state."""
    n, p = spec.n, spec.dof
    if model is not None:
        groups = [(slice(0, n), model, np.asarray(spec.agent.param_table, float), spec.group_model(spec.groups[0]).n_theta
                   if spec.controller.kind == "adaptive" else 0, spec.groups[0])]
    else:
        groups = []
        for g in spec.groups:
            m = spec.group_model(g)
            groups.append((slice(g.first, g.first + g.count), NumpyModel.from_agent(m),
                           np.asarray(m.param_table, float), m.n_theta, g))
    A = np.asarray(spec.network.adjacency, float)[1:, :]       # (n, n+1): a_ij, column 0 = leader
    deg = A.sum(axis=1)
    q0 = np.asarray(spec.initial.leader, float)
    ctl, trg = spec.controller, spec.trigger
    kind, tk = ctl.kind, trg.kind
    if tk == "custom":
        raise ValueError("the NumPy reference has the paper's trigger families and the dynamic rule, not custom rules")
    dynamic = tk == "dynamic"                    # φ = −f of the static mixed rule; η̇ = −λη + φ; f = −(η + θφ)
    tk = "mixed" if dynamic else tk
    r_max = max(g[3] for g in groups) if kind == "adaptive" else 0

    lead = [q0, np.zeros(p)]                     # what the followers see of the leader (q, dq)

    def sums(q, dq):
        Q = np.vstack([lead[0], q])
        V = np.vstack([lead[1], dq])
        return deg[:, None] * q - A @ Q, deg[:, None] * dq - A @ V

    meas = {"Y": None}                           # the held measurement (n, 2p) under sensing

    def view(X):
        """The state the controllers see: the measured q, dq with their own (exact) controller states."""
        return X if meas["Y"] is None else np.hstack([meas["Y"], X[:, 2 * p:]])

    def rnd(v, qt):
        if qt is None:
            return v
        qt = np.broadcast_to(np.asarray(qt, float), v.shape)
        out = v.copy()
        on = qt > 0
        out[on] = qt[on] * np.round(v[on] / qt[on])
        return out

    def measure(X, k):
        qq, qdq, velocity, ps = quantum
        T = ps * h
        qm, qm0 = rnd(X[:, :p], qq), rnd(q0, qq)
        if velocity == "difference":
            if k == 0:
                dqm, dqm0 = X[:, p:2 * p].copy(), np.zeros(p)
            else:
                dqm, dqm0 = (qm - meas["qp"]) / T, np.zeros(p)
        else:
            dqm, dqm0 = rnd(X[:, p:2 * p], qdq), np.zeros(p)       # the leader's dq is known (0)
        meas["qp"], meas["qp0"] = qm, qm0
        meas["Y"] = np.hstack([qm, dqm])
        lead[0], lead[1] = qm0, dqm0

    def qddot(q, dq, tau):
        out = np.empty_like(q)
        for sl, m, par, _, _ in groups:
            rhs = tau[sl] - np.einsum("nij,nj->ni", m.C(q[sl], dq[sl], par), dq[sl]) - m.g(q[sl], par)
            out[sl] = np.linalg.solve(m.M(q[sl], par), rhs[:, :, None])[:, :, 0]
        return out

    if kind == "adaptive":
        alpha, K = ctl.alpha, np.asarray(ctl.K, float)
        Lams = [np.asarray(spec.Lambda_of(g[4]), float) for g in groups]
        lam = np.linalg.eigvalsh(K)
        lmin, lmax = lam[:, 0], lam[:, -1]

        def s_and_Y(q, dq, c):
            """s (n, p), per group Y (n_g, p, r_g), Y Θ̂ (n, p)."""
            sq, sv = sums(q, dq)
            s = dq + alpha * sq                                         # eq. r3
            Ys, Yth = [], np.empty((n, p))
            for sl, m, _, r, _ in groups:
                Y = m.Y(q[sl], dq[sl], -alpha * sv[sl], -alpha * sq[sl])   # eq. r12
                Ys.append(Y)
                Yth[sl] = np.einsum("nij,nj->ni", Y, c[sl, :r])
            return s, Ys, Yth

    def deriv(X, tau, mem, t):
        dq_true = X[:, p:2 * p]
        dd = qddot(X[:, :p], dq_true, tau)                             # the plant: the true state
        X = view(X)                                                    # the controller: what it measures
        q, dq, c = X[:, :p], X[:, p:2 * p], X[:, 2 * p:X.shape[1] - dynamic]
        if kind == "variable_gain":
            dc = ctl.alpha * np.sum(dq ** 2, axis=1, keepdims=True)    # eq. control_gain
        elif kind == "constant_gain":
            dc = np.zeros((n, 0))
        else:
            s, Ys, _ = s_and_Y(q, dq, c)
            dc = np.zeros((n, r_max))
            for (sl, _, _, r, _), Y, Lam in zip(groups, Ys, Lams):
                dc[sl, :r] = -np.einsum("nij,nj->ni", Lam, np.einsum("nji,nj->ni", Y, s[sl]))   # eq. r17
        if dynamic:
            phi = -f_static(X, mem, t)
            dc = np.hstack([dc, (-trg.lam * X[:, -1] + phi)[:, None]])
        return np.hstack([dq_true, dd, dc])

    def sample(X):
        """(tau, memory) an event would hold at state X."""
        q, dq, c = X[:, :p], X[:, p:2 * p], X[:, 2 * p:X.shape[1] - dynamic]
        sq, sv = sums(q, dq)
        if kind == "variable_gain":
            z = sq + c[:, :1] * dq
            return -z, z
        if kind == "constant_gain":
            z = sq + ctl.mu * sv
            return -z, z
        s, _, Yth = s_and_Y(q, dq, c)
        return -np.einsum("nij,nj->ni", K, s) + Yth, np.hstack([s, Yth])     # eq. r9

    def f_trigger(X, mem, t):
        if dynamic:
            return -(np.maximum(X[:, -1], 0.0) + trg.theta * -f_static(X, mem, t))   # event when max(η, 0) + θφ ≤ 0
        return f_static(X, mem, t)

    def f_static(X, mem, t):
        q, dq, c = X[:, :p], X[:, p:2 * p], X[:, 2 * p:X.shape[1] - dynamic]
        sq, sv = sums(q, dq)
        nrm = lambda v: np.linalg.norm(v, axis=1)
        if kind == "variable_gain":
            e = mem - (sq + c[:, :1] * dq)
            if tk == "mixed":
                return nrm(e) ** 2 - trg.beta * nrm(dq) ** 2 - trg.omega_scale * np.exp(-trg.omega_rate * t)
            if tk == "state":
                return nrm(e) - trg.beta * nrm(dq)
            return nrm(e) - trg.omega_scale * np.exp(-trg.omega_rate * t)
        if kind == "constant_gain":
            e = mem - (sq + ctl.mu * sv)
            st = (trg.beta1 ** 2 / ctl.mu ** 2 * nrm(sq) ** 2 + trg.beta2 ** 2 * nrm(sv) ** 2) if tk != "time" else 0
            om = trg.omega_scale * np.exp(-trg.omega_rate * t) if tk != "state" else 0
            return nrm(e) ** 2 - st - om
        s, _, Yth = s_and_Y(q, dq, c)
        err = nrm(mem[:, p:] - Yth) + lmax * nrm(mem[:, :p] - s)
        st = trg.gamma / 2 * lmin * nrm(s) if tk != "time" else 0
        om = trg.omega_scale * np.sqrt(lmin) * np.exp(-trg.omega_rate * t) if tk != "state" else 0
        return err - st - om

    ini = spec.initial
    if kind == "variable_gain":
        c0 = np.asarray(ctl.mu0, float).reshape(n, 1)
    elif kind == "constant_gain":
        c0 = np.zeros((n, 0))
    else:
        c0 = np.zeros((n, r_max))
        for sl, _, _, r, g in groups:
            c0[sl, :r] = np.asarray(spec.theta_hat0_of(g), float)
    eta0 = np.asarray(trg.eta0, float).reshape(n, 1) if dynamic else np.zeros((n, 0))
    X = np.hstack([ini.q, ini.dq, c0, eta0]).astype(float)
    clip = (lambda v: v) if tau_max is None else (lambda v: np.clip(v, -np.asarray(tau_max, float),
                                                                      np.asarray(tau_max, float)))
    if quantum is not None:
        measure(X, 0)
    tau, mem = sample(view(X))
    tau = clip(tau)
    events = [[0] for _ in range(n)]
    nsteps = int(np.ceil(t_end / h - 1e-9))
    t = 0.0
    for k in range(nsteps):
        t_next = t_end if k + 1 == nsteps else (k + 1) * h
        hk = t_next - t
        k1 = deriv(X, tau, mem, t)
        k2 = deriv(X + 0.5 * hk * k1, tau, mem, t + 0.5 * hk)
        k3 = deriv(X + 0.5 * hk * k2, tau, mem, t + 0.5 * hk)
        k4 = deriv(X + hk * k3, tau, mem, t_next)
        X = X + hk / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        t = t_next
        if quantum is not None and (k + 1) % quantum[3] == 0:
            measure(X, (k + 1) // quantum[3])
        f = f_trigger(view(X), mem, t)
        fire = f >= 0
        if fire.any():
            tau_new, mem_new = sample(view(X))
            tau_new = clip(tau_new)
            tau[fire], mem[fire] = tau_new[fire], mem_new[fire]
            for i in np.nonzero(fire)[0]:
                events[i].append(k + 1)
        if record is not None:
            record(k + 1, t, X, tau, mem)
    return ReferenceRun(x=X, event_steps=[np.array(e) for e in events], tau=tau, steps=nsteps)
