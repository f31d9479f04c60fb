"""Simulations 1-3 of the paper reach leader-follower consensus: max ||q_i - q_0|| and max ||dq_i|| < 1e-3.

Horizon 150 s (with the paper's gains Simulations 1 and 2 are still ~0.3 / 0.2 rad from the leader at
30 s; the errors stay below 1e-3 from about t = 94 s, 105 s and, with the chosen alpha, Lambda_i,
theta_hat_i(0) of specs/paper/sim3_adaptive.toml, 111 s). Both dopri5 and the paper's rk4 with h = 5e-5
(3 million steps, a few seconds each) are run.
"""
from __future__ import annotations

import numpy as np
import pytest

import elgen
from conftest import PAPER

HORIZON = 150.0
SIMS = ["sim1_undirected", "sim2_directed", "sim3_adaptive"]


def check_consensus(res, tol=1e-3):
    assert res.status == "ok", res.summary["message"]
    pos, vel = res.summary["final"]["max_position_error"], res.summary["final"]["max_velocity"]
    assert pos < tol and vel < tol, (pos, vel)
    assert res.converged
    # and it stays there over the last 20 s, not just at the final instant
    late = res.t >= HORIZON - 20
    err = np.linalg.norm(res.q[late] - res.q0, axis=2).max()
    assert err < 5 * tol


@pytest.mark.parametrize("name", SIMS)
def test_paper_simulation_reaches_consensus_dopri5(name):
    spec = elgen.load_spec(PAPER / f"{name}.toml", ["simulation.output_step=0.5"])
    res = elgen.simulate(spec, method="dopri5", t_end=HORIZON)
    check_consensus(res)
    if name != "sim3_adaptive":   # at the paper's 30 s the followers are not there yet (the observation)
        at30 = np.argmin(np.abs(res.t - 30.0))
        assert np.linalg.norm(res.q[at30] - res.q0, axis=1).max() > 0.1


@pytest.mark.parametrize("name", SIMS)
def test_paper_simulation_reaches_consensus_rk4(name):
    spec = elgen.load_spec(PAPER / f"{name}.toml", ["simulation.output_step=0.5"])
    res = elgen.simulate(spec, method="rk4", t_end=HORIZON)
    assert res.summary["steps"] == 3_000_000
    check_consensus(res)


def test_variable_gain_is_monotone_and_bounded():
    """Section III: mu_i is non-decreasing (eq. control_gain) and converges."""
    res = elgen.simulate(elgen.load_spec(PAPER / "sim1_undirected.toml"), method="dopri5", t_end=HORIZON)
    mu = res.mu
    assert np.all(np.diff(mu, axis=0) >= -1e-12)
    late = res.t >= HORIZON - 30
    assert np.ptp(mu[late], axis=0).max() < 1e-3
