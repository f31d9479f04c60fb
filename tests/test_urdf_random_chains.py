"""Random serial chains (Hypothesis) against Pinocchio: joint types, axes (aligned, negative, oblique),
origins, inertial frames and fixed joints in any order. Catches the special cases a hand-made URDF misses."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

pin = pytest.importorskip("pinocchio")

from urdf_cases import pin_params, pin_q, pinocchio_model, rel, urdf_spec  # noqa: E402

AXES = ["1 0 0", "0 1 0", "0 0 1", "0 0 -1", "-1 0 0", "0.3 -0.5 0.8", "1 1 0"]
num = st.floats(-0.5, 0.5, allow_nan=False).map(lambda v: round(v, 3))
ang = st.floats(-3.1, 3.1, allow_nan=False).map(lambda v: round(v, 3))
vec = st.tuples(num, num, num).map(lambda t: " ".join(map(str, t)))
rpy = st.tuples(ang, ang, ang).map(lambda t: " ".join(map(str, t)))


@st.composite
def inertial(draw):
    m = draw(st.floats(0.1, 5.0).map(lambda v: round(v, 3)))
    d = draw(st.tuples(*[st.floats(0.001, 0.1)] * 3))
    Ixx, Iyy, Izz = d[1] + d[2], d[0] + d[2], d[0] + d[1]     # principal moments of a physical body
    return (f'<inertial><origin xyz="{draw(vec)}" rpy="{draw(rpy)}"/><mass value="{m}"/>'
            f'<inertia ixx="{Ixx:.6g}" ixy="0" ixz="0" iyy="{Iyy:.6g}" iyz="0" izz="{Izz:.6g}"/></inertial>')


@st.composite
def chain_urdf(draw):
    kinds = draw(st.lists(st.sampled_from(["revolute", "prismatic", "continuous", "fixed"]), min_size=1, max_size=6)
                 .filter(lambda ks: any(k != "fixed" for k in ks)))
    parts = ['<link name="l0"/>']
    for k, kind in enumerate(kinds, start=1):
        lim = '<limit lower="-1" upper="1" velocity="1" effort="1"/>' if kind in ("revolute", "prismatic") else ""
        parts.append(f'<joint name="j{k}" type="{kind}"><parent link="l{k - 1}"/><child link="l{k}"/>'
                     f'<origin xyz="{draw(vec)}" rpy="{draw(rpy)}"/><axis xyz="{draw(st.sampled_from(AXES))}"/>'
                     f'{lim}</joint>')
        parts.append(f'<link name="l{k}">{draw(inertial())}</link>')
    return '<?xml version="1.0"?>\n<robot name="random">' + "".join(parts) + "</robot>", len(kinds)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(case=chain_urdf(), gravity=st.sampled_from([0.0, 9.81]), seed=st.integers(0, 2**16))
def test_random_chain_matches_pinocchio(tmp_path, case, gravity, seed):
    text, n = case
    path = tmp_path / "random.urdf"
    path.write_text(text)
    spec = urdf_spec(path, gravity=gravity, base="l0", tip=f"l{n}")
    m = spec.agent
    ref = pinocchio_model(path, gravity)
    data = ref.createData()
    assert ref.nv == m.dof and rel(m.param_values, pin_params(ref)) <= 1e-9
    rng = np.random.default_rng(seed)
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, m.dof)
        dq, x, y = rng.standard_normal((3, m.dof))
        qp = pin_q(ref, q)
        Mp = pin.crba(ref, data, qp)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        Cp = pin.computeCoriolisMatrix(ref, data, qp, dq)
        gp = pin.computeGeneralizedGravity(ref, data, qp)
        assert rel(m.M(q), Mp) <= 1e-9
        assert rel(m.C(q, dq), Cp) <= 1e-9 or np.abs(Cp).max() < 1e-12
        assert np.abs(m.g(q) - gp).max() <= 1e-9 * max(1.0, np.abs(gp).max())
        h = Mp @ x + Cp @ y + gp
        assert np.abs(m.Y(q, dq, x, y) @ m.theta - h).max() <= 1e-9 * max(1.0, np.abs(h).max())
        b = Cp @ dq + gp                                                # Newton-Euler bias of the simulator
        assert np.abs(np.array(m.f_bias(q, dq, m.param_values)).ravel() - b).max() <= 1e-9 * max(1.0, np.abs(b).max())
