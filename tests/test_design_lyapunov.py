"""The repaired eq. p_uv_def against the closed loop: V̇ <= −μ⁻¹ p(‖u‖, ‖v‖) whenever e is in the trigger set.

V̇ is computed independently of the appendix algebra: by central differences of V (eq. lyapunov_candidate)
along the closed-loop vector field (forward dynamics of the AgentModel with τ = −z − e), and compared
with eq. lyapunov_candidate_derivative_b (identity) and with the repaired bound (inequality).
"""
from __future__ import annotations

import numpy as np
import pytest

import elgen
from elgen.design import lyapunov_V, lyapunov_Vdot, omega_bar, p_coefficients
from elgen.model.properties import estimate_bounds

from conftest import PAPER


@pytest.fixture(scope="module")
def sim2():
    spec = elgen.load_spec(PAPER / "sim2_directed.toml")
    b = estimate_bounds(spec.agent)
    return spec, {k: v.value for k, v in b.items()}


def _closed_loop_vdot_fd(model, L22, gamma, Q, mu, q0, q, dq, e, h=1e-6):
    """dV/dt by central differences along (q̇, q̈) of the closed loop eq. euler_lagrange_general_system_error."""
    n, p = q.shape
    u = q - q0[None, :]
    z = L22 @ u + mu * (L22 @ dq)                     # z_i = Σ a_ij((q_i − q_j) + μ(q̇_i − q̇_j))
    tau = -(z + e)                                    # τ_i = −z_i(t_k) = −(z_i + e_i)
    ddq = np.array([model.forward_dynamics(q[i], dq[i], tau[i]) for i in range(n)])

    def V_at(s):
        qs, dqs = q + s * dq, dq + s * ddq
        M = np.array([model.M(qs[i]) for i in range(n)])
        return lyapunov_V(qs - q0[None, :], dqs, M, gamma, Q, mu)

    return (V_at(h) - V_at(-h)) / (2 * h)


def _worst_e(u, v, L22, gamma, mu, beta1, beta2, omega_t):
    """e on the boundary of the trigger set, aligned to maximise −(v + u/μ)ᵀ Γ_p e."""
    r2 = beta1**2 / mu**2 * np.sum((L22 @ u) ** 2, axis=1) + beta2**2 * np.sum((L22 @ v) ** 2, axis=1) + omega_t
    w = v + u / mu
    nw = np.linalg.norm(w, axis=1, keepdims=True)
    return -np.sqrt(r2)[:, None] * w / np.where(nw > 0, nw, 1.0)


def test_vdot_identity_and_repaired_bound_two_link(sim2):
    spec, k = sim2
    model, net = spec.agent, spec.network
    n, p = spec.n, spec.dof
    L22 = net.L22
    g = net.gamma_mmatrix()
    gamma, Q = g.gamma, g.Q
    rng = np.random.default_rng(7)
    q0 = spec.initial.leader
    a, kap = spec.trigger.omega_scale, spec.trigger.omega_rate
    worst_ratio = -np.inf
    tested = 0
    for trial in range(300):
        mu = float(rng.choice([0.5, 2.0, 4.0, 20.0, 100.0]))
        beta1, beta2 = rng.uniform(0, 1.5, size=2)
        t = rng.uniform(0, 15)
        su, sv = 10 ** rng.uniform(-2, 1, size=2)
        u = su * rng.standard_normal((n, p))
        v = sv * rng.standard_normal((n, p))
        q, dq = q0[None, :] + u, v
        om = a * np.exp(-kap * t)
        if trial % 3 == 0:        # a random e strictly inside the trigger set
            e = _worst_e(u, v, L22, gamma, mu, beta1, beta2, om)
            e = e * rng.uniform(0, 1, size=(n, 1))
            d = rng.standard_normal((n, p))
            e = np.linalg.norm(e, axis=1, keepdims=True) * d / np.linalg.norm(d, axis=1, keepdims=True)
        else:
            e = _worst_e(u, v, L22, gamma, mu, beta1, beta2, om)
        vdot_fd = _closed_loop_vdot_fd(model, L22, gamma, Q, mu, q0, q, dq, e)
        M = np.array([model.M(q[i]) for i in range(n)])
        C = np.array([model.C(q[i], dq[i]) for i in range(n)])
        vdot_b = lyapunov_Vdot(u, v, e, M, C, gamma, Q, mu)
        scale = 1 + abs(vdot_b) + np.sum(u**2) + mu * np.sum(v**2)
        assert abs(vdot_fd - vdot_b) <= 1e-5 * scale          # eq. lyapunov_candidate_derivative_b
        coef = p_coefficients(mu, beta1, beta2, lambda_min_Q=g.lambda_min_Q, gamma_max=g.gamma_max,
                              norm_L22=net.norm_L22, k_M=k["k_M"], k_C=k["k_C"],
                              omega_bar=omega_bar(t, a, kap))
        bound = coef.vdot_bound(np.linalg.norm(u), np.linalg.norm(v))
        assert vdot_b <= bound + 1e-9 * scale, (trial, vdot_b, bound)
        worst_ratio = max(worst_ratio, (vdot_b - bound) / scale)
        tested += 1
    assert tested == 300
    # the bound is not vacuous: in the worst case it comes within a few per cent of the true V̇
    print("worst", worst_ratio)
    assert worst_ratio > -0.2


def _scalar_case(w, m, mu, beta1, beta2, omega):
    """n = p = 1, L22 = [w], M = m, C = 0, Γ = 1: every step of the bound is tight for one active term."""
    Q = np.array([[2 * w]])
    coef = p_coefficients(mu, beta1, beta2, lambda_min_Q=2 * w, gamma_max=1.0, norm_L22=w, k_M=m, k_C=0.0,
                          omega_bar=np.sqrt(omega))
    return Q, coef


@pytest.mark.parametrize("which", ["beta1", "beta2", "omega"])
def test_repaired_bound_is_exact_in_the_scalar_case(which):
    w, m, mu = 2.5, 1.7, 3.0
    beta1, beta2, omega = {"beta1": (0.4, 0.0, 0.0), "beta2": (0.0, 0.4, 0.0), "omega": (0.0, 0.0, 0.8)}[which]
    Q, coef = _scalar_case(w, m, mu, beta1, beta2, omega)
    for u, v in [(0.7, 0.3), (2.0, 1.1), (0.1, 4.0)]:
        U, Vv = np.array([[u]]), np.array([[v]])
        e = _worst_e(U, Vv, np.array([[w]]), np.ones(1), mu, beta1, beta2, np.array([omega]))
        vdot = lyapunov_Vdot(U, Vv, e, np.array([[[m]]]), np.zeros((1, 1, 1)), np.ones(1), Q, mu)
        assert vdot == pytest.approx(coef.vdot_bound(u, v), rel=1e-12, abs=1e-12)


def test_printed_A2_is_not_a_bound():
    """eq. p_uv_def as printed, A_2 = μ²λ_min/2 − γ̄(k_M + μβ2), omits ‖L22‖: with ‖L22‖ = w > 1 it fails."""
    w, m, mu, beta2 = 2.5, 1.7, 3.0, 0.4
    Q, coef = _scalar_case(w, m, mu, 0.0, beta2, 0.0)
    A2_printed = mu**2 * w - (m + mu * beta2)
    u, v = 0.7, 0.3
    U, Vv = np.array([[u]]), np.array([[v]])
    e = _worst_e(U, Vv, np.array([[w]]), np.ones(1), mu, 0.0, beta2, np.array([0.0]))
    vdot = lyapunov_Vdot(U, Vv, e, np.array([[[m]]]), np.zeros((1, 1, 1)), np.ones(1), Q, mu)
    p_printed = coef.A1 * u**2 + A2_printed * v**2 - coef.A4 * u * v
    assert vdot > -p_printed / mu + 1e-3
    assert vdot <= coef.vdot_bound(u, v) + 1e-12


def test_coefficients_scale_with_gamma_like_V():
    """Γ -> cΓ scales V and V̇ by c, so every A_k must scale by c; the printed A_4 = ‖ΓL22‖γ̄(β1+β2) scales by c²."""
    base = dict(lambda_min_Q=0.7, gamma_max=1.0, norm_L22=2.0, k_M=3.0, k_C=0.5, omega_bar=1.2)
    c = 3.0
    a = p_coefficients(5.0, 0.3, 0.2, **base)
    b = p_coefficients(5.0, 0.3, 0.2, **dict(base, lambda_min_Q=c * 0.7, gamma_max=c))
    for name in ("A1", "A2", "A3", "A4", "A5", "A6"):
        assert getattr(b, name) == pytest.approx(c * getattr(a, name), rel=1e-12)
    norm_GL = 1.6                                        # ‖Γ L22‖ for some Γ with γ̄ = 1
    assert (c * norm_GL) * c * 0.5 == pytest.approx(c**2 * norm_GL * 0.5)


def test_omega_bar_is_root_of_sum():
    a, kap = np.array([1.8, 0.5, 2.0]), np.array([0.2, 1.0, 0.1])
    t = np.array([0.0, 1.0, 7.5])
    expected = np.sqrt((a[None, :] * np.exp(-np.outer(t, kap))).sum(axis=1))
    assert np.allclose(omega_bar(t, a, kap), expected, rtol=1e-14)
    assert omega_bar(0.0, a, kap) == pytest.approx(np.sqrt(a.sum()))


@pytest.mark.parametrize("mu", [45.0, 150.0])
def test_level_set_bounds_of_V(sim2, mu):
    """subsec:IC_bound repaired: V <= V̄_μ(‖u‖, ‖v‖), V >= ρ_3u ‖u‖², V >= ρ_3 ‖v‖² (both forms of ρ_3),
    checked at the minimisers of Lemma W_bound (u = −μ⁻¹Q⁻¹Γ_pMv for given v, v = −u/μ for given u),
    where they are nearly tight; the printed ρ_3 (no γ factors) is not a lower bound."""
    spec, k = sim2
    model, net = spec.agent, spec.network
    n, p = spec.n, spec.dof
    g = net.gamma_mmatrix()
    gamma, Q = g.gamma, g.Q
    lmin, lmax = g.lambda_min_Q, g.lambda_max_Q
    gl, gu = gamma.min(), gamma.max()
    kM, km = k["k_M"], k["k_m"]
    sg = np.sqrt(gamma)
    normS = np.linalg.eigvalsh(sg[:, None] * np.linalg.inv(Q) * sg[None, :])[-1]
    rho3_sharp = 0.5 * gl * km - 0.5 * gl * kM**2 * normS / mu**2
    rho3_paper = 0.5 * gl * km - 0.5 * gu**2 * kM**2 / (lmin * mu**2)
    rho3u = 0.5 * lmin - 0.5 * gu * kM / mu**2
    rho3_printed = 0.5 * km - 0.5 * kM**2 / (lmin * mu**2)
    rng = np.random.default_rng(11)
    printed_violated = False
    ratio_v = []
    for _ in range(200):
        q = spec.initial.leader[None, :] + rng.uniform(-np.pi, np.pi, (n, p))
        M = np.array([model.M(q[i]) for i in range(n)])
        v = rng.standard_normal((n, p))
        if _ % 2:          # concentrated on the follower with the smallest γ_i, along M_i's weakest direction
            i = int(np.argmin(gamma))
            v = np.zeros((n, p))
            v[i] = np.linalg.eigh(M[i])[1][:, 0] * rng.uniform(0.1, 10)
        GMv = gamma[:, None] * np.einsum("ijk,ik->ij", M, v)
        u_star = -np.linalg.solve(Q, GMv) / mu
        Vv = lyapunov_V(u_star, v, M, gamma, Q, mu)
        nv2 = np.sum(v**2)
        assert Vv >= rho3_sharp * nv2 * (1 - 1e-9) and Vv >= rho3_paper * nv2 * (1 - 1e-9)
        ratio_v.append(Vv / (rho3_sharp * nv2))
        printed_violated |= Vv < rho3_printed * nv2
        u = rng.standard_normal((n, p)) * 10 ** rng.uniform(-1, 1)
        Vu = lyapunov_V(u, -u / mu, M, gamma, Q, mu)
        assert Vu >= rho3u * np.sum(u**2) * (1 - 1e-9)
        uu, vv = rng.standard_normal((2, n, p)) * 10 ** rng.uniform(-1, 1, size=2)[:, None, None]
        V = lyapunov_V(uu, vv, M, gamma, Q, mu)
        x, y = np.linalg.norm(uu), np.linalg.norm(vv)
        assert V <= 0.5 * lmax * x * x + 0.5 * gu * kM * y * y + gu * kM * x * y / mu + 1e-12
    assert printed_violated == (rho3_printed > 0)     # (a negative printed ρ_3 is a void bound, not a false one)
    assert min(ratio_v) < 3.0           # the sharp ρ_3 is within a small factor of the true minimum
