"""URDF agents against Pinocchio: standard parameters, M, C, g, the standard regressor, Y Θ, skew-symmetry.

On Coriolis factorisations: C(q, q̇) is not unique (only C q̇ is), so agreement of the matrices is a
real question. elgen uses the Christoffel symbols of the first kind. Pinocchio's computeCoriolisMatrix
builds C from a body-level factorisation that is Christoffel-consistent (Echeverría & Wensing,
"Numerical methods to compute the Coriolis matrix and Christoffel symbols for rigid-body systems",
arXiv:2010.01033; Pinocchio issues #1548, #1662), and for a fixed-base chain that C is unique, so
the two must coincide as matrices. The tests compare the matrices, and also C q̇ and Ṁ = C + Cᵀ
(P4) on their own, so a failure tells which of the properties broke.
"""
from __future__ import annotations

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

from conftest import AGENTS  # noqa: E402
from urdf_cases import (ZOO, ZOO_BASE, ZOO_LOCKED, ZOO_TIP, pin_params, pin_q, pinocchio_model,  # noqa: E402
                        rel, urdf_spec)

from elgen.model.rigid_body import chain_dynamics  # noqa: E402

TOL = 1e-9
N_STATES = 25
CASES = {
    "two_link_planar": (AGENTS / "two_link_planar.urdf", {"gravity": 9.8}, None, ()),
    "ur5e": (AGENTS / "ur5e.urdf", {"base": "base_link", "tip": "wrist_3_link"}, "base_link", ()),
    "ur5e_no_gravity": (AGENTS / "ur5e.urdf", {"gravity": 0.0}, "base_link", ()),
    "zoo": (None, {"base": ZOO_BASE, "tip": ZOO_TIP}, ZOO_BASE, ZOO_LOCKED),
    "ur5e_armature": (AGENTS / "ur5e.urdf", {"armature": [0.1, 0.12, 0.09, 0.03, 0.02, 0.01]}, "base_link", ()),
}


@pytest.fixture(scope="module", params=list(CASES))
def case(request, tmp_path_factory):
    path, agent, base, locked = CASES[request.param]
    if path is None:
        path = tmp_path_factory.mktemp("zoo") / "zoo.urdf"
        path.write_text(ZOO)
    spec = urdf_spec(path, **agent)
    model = spec.agent
    gravity = spec.agent_spec.gravity
    ref = pinocchio_model(path, gravity, base, locked, agent.get("armature"))
    return request.param, spec, model, ref


def _states(model, rng, n=N_STATES):
    p = model.dof
    for _ in range(n):
        q = rng.uniform(model.range_q[:, 0], model.range_q[:, 1])
        yield q, rng.standard_normal(p), rng.standard_normal(p), rng.standard_normal(p)


def _pin_M(ref, data, qp):
    M = pin.crba(ref, data, qp)
    return np.triu(M) + np.triu(M, 1).T     # crba fills the upper triangle


def test_chain_matches_pinocchio_joints(case):
    name, spec, model, ref = case
    assert ref.nv == model.dof
    assert [ref.names[j] for j in range(1, ref.njoints)] == list(spec.agent_spec.chain.joints)


def test_standard_parameters_match_pinocchio(case):
    """Fixed-joint merging, inertial rpy and the parallel-axis shift give Pinocchio's per-joint parameters."""
    name, spec, model, ref = case
    n = 10 * model.dof
    assert rel(model.param_values[:n], pin_params(ref)) <= TOL
    np.testing.assert_array_equal(model.param_values[n:], ref.armature if spec.agent_spec.armature is not None else [])


def test_M_C_g_match_pinocchio(case):
    name, spec, model, ref = case
    data = ref.createData()
    rng = np.random.default_rng(1)
    worst = {"M": 0.0, "C": 0.0, "Cdq": 0.0, "g": 0.0}
    for q, dq, _, _ in _states(model, rng):
        qp = pin_q(ref, q)
        Cp = pin.computeCoriolisMatrix(ref, data, qp, dq)
        C = model.C(q, dq)
        worst["M"] = max(worst["M"], rel(model.M(q), _pin_M(ref, data, qp)))
        worst["C"] = max(worst["C"], rel(C, Cp))
        worst["Cdq"] = max(worst["Cdq"], rel(C @ dq, Cp @ dq))
        g_ref = pin.computeGeneralizedGravity(ref, data, qp)
        worst["g"] = max(worst["g"], rel(model.g(q), g_ref) if np.abs(g_ref).max() > 0 else np.abs(model.g(q)).max())
    assert all(v <= TOL for v in worst.values()), worst


def test_newton_euler_bias_and_forward_dynamics_match_pinocchio(case):
    """The simulator's q̈ uses the Newton-Euler bias C q̇ + g (not the Christoffel C): it equals
    Pinocchio's nonLinearEffects, and q̈ = M⁻¹(τ − C q̇ − g) equals Pinocchio's ABA."""
    name, spec, model, ref = case
    data = ref.createData()
    rng = np.random.default_rng(6)
    worst = {"bias": 0.0, "qddot": 0.0}
    for q, dq, tau, _ in _states(model, rng):
        qp = pin_q(ref, q)
        bias = np.array(model.f_bias(q, dq, model.param_values)).ravel()
        worst["bias"] = max(worst["bias"], rel(bias, pin.nonLinearEffects(ref, data, qp, dq)))
        qdd = np.array(model.f_qddot(q, dq, tau, model.param_values)).ravel()
        worst["qddot"] = max(worst["qddot"], rel(qdd, pin.aba(ref, data, qp, dq, tau)))
    assert all(v <= TOL for v in worst.values()), worst


def test_standard_regressor_matches_pinocchio(case):
    """Y_std(q, q̇, x = q̈, y = q̇) is computeJointTorqueRegressor (same [m, mc, I] order, joint frames);
    armature columns, which Pinocchio's regressor leaves out, are diag(q̈)."""
    name, spec, model, ref = case
    arm = spec.agent_spec.armature is not None
    d = chain_dynamics(spec.agent_spec.chain, spec.agent_spec.gravity, arm)
    import casadi as ca
    f = ca.Function("Y", [d.q, d.dq, d.x, d.y], [d.Y_std])
    data = ref.createData()
    rng = np.random.default_rng(2)
    worst = 0.0
    for q, dq, a, _ in _states(model, rng):
        Yp = pin.computeJointTorqueRegressor(ref, data, pin_q(ref, q), dq, a)
        if arm:
            Yp = np.hstack([Yp, np.diag(a)])
        worst = max(worst, rel(np.array(f(q, dq, a, dq)), Yp))
    assert worst <= TOL


def test_base_regressor_reproduces_pinocchio_dynamics(case):
    """M x + C y + g = Y(q, q̇, x, y) Θ for general x ≠ y, with M, C, g from Pinocchio."""
    name, spec, model, ref = case
    data = ref.createData()
    rng = np.random.default_rng(3)
    worst = 0.0
    for q, dq, x, y in _states(model, rng):
        qp = pin_q(ref, q)
        h_ref = (_pin_M(ref, data, qp) @ x + pin.computeCoriolisMatrix(ref, data, qp, dq) @ y
                 + pin.computeGeneralizedGravity(ref, data, qp))
        worst = max(worst, rel(model.Y(q, dq, x, y) @ model.theta, h_ref))
    assert worst <= TOL


def test_number_of_base_parameters_is_the_rank_of_pinocchios_regressor(case):
    name, spec, model, ref = case
    data = ref.createData()
    rng = np.random.default_rng(4)
    extra = (lambda a: np.diag(a)) if spec.agent_spec.armature is not None else (lambda a: np.zeros((len(a), 0)))
    rows = [np.hstack([pin.computeJointTorqueRegressor(ref, data, pin_q(ref, q), dq, a), extra(a)])
            for q, dq, a, _ in _states(model, rng, 60)]
    A = np.vstack(rows)
    norms = np.linalg.norm(A, axis=0)
    A = A[:, norms > 1e-12 * norms.max()]   # columns of rounding noise (structurally zero) are not parameters
    A = A / np.linalg.norm(A, axis=0)
    s = np.linalg.svd(A, compute_uv=False)
    assert model.n_theta == int(np.sum(s > 1e-8 * s[0]))


def test_skew_symmetry(case):
    """P4: Ṁ = C + Cᵀ with Ṁ from central differences of Pinocchio's M along q̇ (independent of elgen),
    and x'(Ṁ − 2C)x = 0 exactly with elgen's own Ṁ."""
    name, spec, model, ref = case
    import casadi as ca
    N = ca.jtimes(model.M_sx, model.q_sx, model.dq_sx) - 2 * model.C_sx
    fN = ca.Function("N", [model.q_sx, model.dq_sx, model.p_sx], [N])
    data = ref.createData()
    rng = np.random.default_rng(5)
    eps = 1e-6
    for q, dq, x, _ in _states(model, rng, 10):
        Mp = _pin_M(ref, data, pin_q(ref, q + eps * dq))
        Mm = _pin_M(ref, data, pin_q(ref, q - eps * dq))
        Mdot = (Mp - Mm) / (2 * eps)
        C = model.C(q, dq)
        assert rel(C + C.T, Mdot) <= 1e-6 + 1e-6 * (np.abs(Mdot).max() == 0)
        Nv = np.array(fN(q, dq, model.param_values))
        assert np.abs(Nv + Nv.T).max() <= 1e-12 * max(1.0, np.abs(Nv).max())
        assert abs(x @ Nv @ x) <= 1e-12 * max(1.0, np.abs(Nv).max()) * (x @ x)
