"""The URDF example spec runs the constant-gain controller on five UR5e arms (issue: agents from URDF)."""
from __future__ import annotations

import numpy as np

import elgen

from conftest import SPECS


def test_ur5e_network_simulates_and_matches_the_python_model():
    spec = elgen.load_spec(SPECS / "examples" / "ur5e_constant_gain.toml")
    res = elgen.simulate(spec, t_end=0.5)
    assert res.status == "ok" and res.summary["events"]["total"] > 0
    assert res.q.shape[1:] == (5, 6)
    # the compiled forward dynamics agree with the AgentModel (CasADi SX, from the URDF) at the final state
    build = elgen.codegen(spec)
    qdd = build.function("qddot")
    m = spec.agent
    q, dq = res.q[-1, 0], res.dq[-1, 0]
    tau = res.tau[-1, 0]
    ref = m.forward_dynamics(q, dq, tau, m.params_for(1))
    np.testing.assert_allclose(np.array(qdd(q, dq, tau, m.params_for(1))).ravel(), ref, rtol=1e-9, atol=1e-9)
    # energy-like sanity: the followers move towards the leader (the error shrinks over the first 0.5 s)
    err0 = np.linalg.norm(res.q[0] - res.q0, axis=1).max()
    err1 = np.linalg.norm(res.q[-1] - res.q0, axis=1).max()
    assert err1 < err0
