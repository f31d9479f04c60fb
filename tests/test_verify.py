"""elgen verify: the proofs' claims along trajectories and in state space, and checks that can fail do fail."""
from __future__ import annotations

import json

import numpy as np
import pytest

import elgen
from elgen.cli import main
from elgen.verify import lyapunov_setup, verify
from elgen.verify.trajectory import stack_run, vdot_series

from conftest import PAPER


def by(rep, where):
    return {r.claim: r for r in rep.rows if r.where == where}


@pytest.mark.parametrize("name", ["sim1_undirected", "sim3_adaptive"])
def test_paper_simulations_pass(name):
    rep = verify(PAPER / f"{name}.toml", starts=4)
    assert rep.ok, [(r.where, r.claim, r.margin) for r in rep.failures]
    traj, space = by(rep, "trajectory"), by(rep, "state space")
    assert {"trigger_set", "vdot_identity", "vdot_bound", "integral_bound"} <= set(traj)
    assert {"vdot_identity", "vdot_bound"} <= set(space)
    assert traj["vdot_identity"].margin > -1e-10 and space["vdot_identity"].margin > -1e-10


def test_variable_gain_printed_sign_of_eq_vdot_fails_but_is_informational():
    rep = verify(PAPER / "sim1_undirected.toml", t_end=3.0, starts=2)
    printed = by(rep, "trajectory")["vdot_identity_printed"]
    assert not printed.holds and printed.informational and rep.ok


def test_simulation_2_lyapunov_function_is_not_positive_definite_for_mu_4():
    """With the paper's mu = 4, V of eq. lyapunov_candidate is indefinite (eq. cond_mu_Va fails) at the
    visited configurations, although V(t) > 0 and the bound of eq. p_uv_def hold along the run; mu = 8
    (above mu*_5 = 6.24 of elgen design) makes every claim hold."""
    rep = verify(PAPER / "sim2_directed.toml", t_end=10.0, starts=4)
    assert not rep.ok
    assert {(r.where, r.claim) for r in rep.failures} == {("trajectory", "v_positive_definite"),
                                                         ("state space", "v_positive_definite")}
    traj = by(rep, "trajectory")
    assert traj["v_positive"].holds and traj["vdot_bound"].holds and traj["vdot_identity"].holds
    good = verify(PAPER / "sim2_directed.toml", overrides=["controller.mu=8"], t_end=10.0, starts=4)
    assert good.ok, [(r.where, r.claim, r.margin) for r in good.failures]


def test_far_outside_gains_state_space_finds_a_violating_state(tmp_path, capsys):
    """mu = 0.5 is far below the certified set: the search finds a state where V is not positive definite,
    and the point it reports really violates eq. cond_mu_Va."""
    rep = verify(elgen.load_spec(PAPER / "sim2_directed.toml", ["controller.mu=0.5"]), t_end=2.0, starts=3)
    bad = by(rep, "state space")["v_positive_definite"]
    assert not bad.holds and isinstance(bad.at, dict)
    spec = elgen.load_spec(PAPER / "sim2_directed.toml", ["controller.mu=0.5"])
    q = np.array(bad.at["u"]) + spec.initial.leader
    gamma = np.array(rep.constants["gamma"])
    Q = np.diag(gamma) @ spec.network.L22 + spec.network.L22.T @ np.diag(gamma)
    M = [spec.agent.M(qi) for qi in q]
    A = np.kron(Q, np.eye(2)) - 0.5 ** -2 * np.block([[gamma[i] * M[i] if i == j else np.zeros((2, 2))
                                                       for j in range(5)] for i in range(5)])
    assert np.linalg.eigvalsh(A)[0] < 0                       # independent check of the counterexample
    code = main(["verify", str(PAPER / "sim2_directed.toml"), "--set", "controller.mu=0.5", "--t-end", "2",
                 "--starts", "2"])
    out = capsys.readouterr().out
    assert code == 1 and "FAILED state space" in out and "cond_mu_Va" in out


def test_error_beyond_the_trigger_set_is_caught(tmp_path, capsys):
    """A variable-gain run triggered with beta = 2.4, checked against a trigger that allows far less error:
    the errors the run held leave that set and the claimed bound on Vdot breaks."""
    run = elgen.simulate(elgen.load_spec(PAPER / "sim1_undirected.toml"), t_end=3.0)
    folder = run.save(tmp_path / "run", plots=False)
    tight = ["trigger.beta=0.001", "trigger.omega.scale=1e-9"]
    rep = verify(folder, overrides=tight, search=False)
    traj = by(rep, "trajectory")
    assert not traj["trigger_set"].holds and not traj["vdot_bound"].holds
    assert traj["vdot_identity"].holds                      # the dynamics are the run's: the identity stays exact
    code = main(["verify", str(folder), "--no-search", *sum([["--set", t] for t in tight], [])])
    assert code == 1 and "FAILED trajectory" in capsys.readouterr().out
    assert main(["verify", str(folder), "--no-search"]) == 0
    assert (folder / "verify" / "lyapunov.png").exists()


def test_vdot_through_casadi_matches_finite_differences():
    """V̇ = ∇V·f (CasADi) against central differences of V(t) on a finely sampled run, away from events."""
    spec = elgen.load_spec(PAPER / "sim1_undirected.toml", ["simulation.step=1e-4", "simulation.output_step=1e-4"])
    run = elgen.simulate(spec, t_end=1.0)
    setup = lyapunov_setup(spec)
    S = stack_run(setup, run)
    V, Vdot = vdot_series(setup, S)
    t = S.t
    ev = np.concatenate([e for e in run.events])
    fd = (V[2:] - V[:-2]) / (t[2:] - t[:-2])
    mid = np.arange(1, len(t) - 1)
    clean = np.array([not np.any((ev >= t[k - 1] - 1e-12) & (ev <= t[k + 1] + 1e-12)) for k in mid])
    assert clean.sum() > 1000
    err = np.abs(fd[clean] - Vdot[mid][clean]) / (1e-3 + np.abs(Vdot[mid][clean]))
    assert np.max(err) < 1e-3, np.max(err)


@pytest.mark.parametrize("name, w", [("sim1_undirected", "mu_bar"), ("sim2_directed", "gamma"),
                                     ("sim3_adaptive", None)])
def test_network_V_equals_sum_of_the_simulators_per_agent_terms(name, w):
    """Two implementations of the proofs' V: the whole-network expression here and the per-agent terms the
    generated code provides (elgen.control)."""
    spec = elgen.load_spec(PAPER / f"{name}.toml")
    run = elgen.simulate(spec, t_end=2.0)
    setup = lyapunov_setup(spec)
    V, _ = vdot_series(setup, stack_run(setup, run))
    arg = {"mu_bar": setup.constants.get("mu_bar"), "gamma": None if w != "gamma" else
           np.asarray(setup.constants["gamma"])[:, None], None: None}[w]
    terms = run.lyapunov_terms(arg)
    np.testing.assert_allclose(terms.sum(axis=(1, 2)), V, rtol=1e-11, atol=1e-12)


def test_verify_json_and_bad_targets(tmp_path, capsys):
    code = main(["verify", str(PAPER / "one_link_mixed.toml"), "--t-end", "2", "--json", "--starts", "2"])
    data = json.loads(capsys.readouterr().out)
    assert code == 0 and data["ok"] and data["controller"] == "variable_gain"
    assert {c["where"] for c in data["claims"]} == {"trajectory", "state space"}
    assert main(["verify", str(tmp_path / "missing.toml")]) == 2
    (tmp_path / "empty").mkdir()
    assert main(["verify", str(tmp_path / "empty")]) == 2
    assert "not a run folder" in capsys.readouterr().err


def test_no_diagonal_gamma_makes_sim2_V_positive_definite_at_mu_4():
    """Independent evidence for the Simulation-2 verdict: maximise the smallest eigenvalue of eq. cond_mu_Va's
    matrix at q(0) over every diagonal Γ >= 0 (normalised): negative at mu = 4, positive at mu = 5."""
    import cvxpy as cp
    spec = elgen.load_spec(PAPER / "sim2_directed.toml")
    L22, n = spec.network.L22, spec.n
    Ms = [spec.agent.M(q) for q in spec.initial.q]
    best = {}
    for mu in (4.0, 5.0):
        g, t = cp.Variable(n), cp.Variable()
        Q = cp.diag(g) @ L22 + L22.T @ cp.diag(g)
        B = cp.bmat([[g[i] * Ms[i] if i == j else np.zeros((2, 2)) for j in range(n)] for i in range(n)])
        S = cp.kron(Q, np.eye(2)) - B / mu**2
        cp.Problem(cp.Maximize(t), [(S + S.T) / 2 >> t * np.eye(2 * n), g >= 0, cp.sum(g) == 1]).solve(
            solver="CLARABEL")
        best[mu] = float(t.value)
    assert best[4.0] < -0.01 and best[5.0] > 0.01
