"""The compiled rk4 simulator equals, event for event, an independent NumPy loop with the same semantics."""
from __future__ import annotations

import numpy as np
import pytest

import elgen
from conftest import AGENTS, PAPER
from elgen.sim.reference import NumpyModel, simulate_rk4

H = 1e-4
STRIDE = 10


def compare(spec, t_end, h=H):
    spec = spec.with_overrides({"simulation.step": h, "simulation.output_step": STRIDE * h,
                                "simulation.t_end": t_end, "simulation.method": "rk4"})
    res = elgen.simulate(spec)
    assert res.status == "ok", res.summary["message"]
    samples = {}

    def record(k, t, X, tau, mem):
        if k % STRIDE == 0:
            samples[k] = (X.copy(), tau.copy(), mem.copy())

    ref = simulate_rk4(spec, t_end, h, NumpyModel.from_agent(spec.agent), record=record)
    steps = res.event_steps()
    for i in range(spec.n):
        assert np.array_equal(steps[i], ref.event_steps[i]), f"agent {i + 1}: event steps differ"
    # event times are the step end times
    for i, e in enumerate(res.events):
        assert np.allclose(e, steps[i] * h, rtol=0, atol=1e-12)
    scale = max(1.0, np.abs(ref.x).max())
    assert np.abs(res.x_final - ref.x).max() <= 1e-10 * scale
    assert np.abs(res.tau_final - ref.tau).max() <= 1e-10 * max(1.0, np.abs(ref.tau).max())
    for row, t in enumerate(res.t[1:-1], start=1):
        k = int(round(t / h))
        X, tau, mem = samples[k]
        assert np.abs(res.x[row] - X).max() <= 1e-10 * scale, f"state at t = {t}"
        assert np.abs(res.tau[row] - tau).max() <= 1e-10 * max(1.0, np.abs(tau).max()), f"tau at t = {t}"
        assert np.abs(res.memory[row] - mem).max() <= 1e-10 * max(1.0, np.abs(mem).max()), f"memory at t = {t}"
    return res, ref


@pytest.mark.parametrize("name,overrides,t_end", [
    ("sim1_undirected", [], 0.4),
    ("one_link_state", [], 0.5),
    ("one_link_time", [], 0.5),
    ("sim2_directed", [], 0.4),
    ("sim2_directed", ["trigger.kind=time"], 0.3),
    ("sim3_adaptive", [], 0.3),
    ("sim3_adaptive", ["trigger.kind=state", "controller.Lambda=1.0"], 0.2),
    ("sim3_adaptive", ["trigger.kind=time", "agent.parameters.m2=[2.0, 2.5, 1.5, 3.0, 2.2]"], 0.2),
])
def test_rk4_matches_numpy_reference(name, overrides, t_end):
    spec = elgen.load_spec(PAPER / f"{name}.toml", overrides)
    res, ref = compare(spec, t_end)
    assert sum(len(e) - 1 for e in ref.event_steps) > 0, "the horizon must contain events after t = 0"


def random_digraph_spec(n, seed, controller="constant_gain"):
    """A random sparse digraph with a spanning tree from the leader, heterogeneous masses."""
    rng = np.random.default_rng(seed)
    edges = []
    for i in range(1, n + 1):
        edges.append([i, int(rng.integers(0, i)), float(rng.uniform(0.5, 2))])    # tree: parent before i
        for j in rng.choice(np.arange(1, n + 1), size=2, replace=False):
            if j != i and j != edges[-1][1] and all(e[:2] != [i, int(j)] for e in edges):
                edges.append([i, int(j), float(rng.uniform(0.2, 1.5))])
    data = {
        "name": f"random_{controller}_{n}",
        "agent": {"file": str(AGENTS / "two_link.toml"),
                  "parameters": {"m1": rng.uniform(0.5, 2, n).tolist(), "m2": rng.uniform(1, 3, n).tolist(),
                                 "g0": 0.0}},
        "network": {"edges": edges, "followers": n},
        "initial": {"leader": [0.5, 1.0], "q": rng.uniform(0, 1.5, (n, 2)).tolist(),
                    "dq": rng.uniform(-0.5, 0.5, (n, 2)).tolist()},
    }
    if controller == "constant_gain":
        data["controller"] = {"kind": "constant_gain", "mu": 4.0}
        data["trigger"] = {"kind": "mixed", "beta1": rng.uniform(0.2, 0.8, n).tolist(), "beta2": 0.5,
                           "omega": {"scale": rng.uniform(0.5, 2, n).tolist(), "rate": 0.3}}
    return elgen.spec_from_dict(data, name=data["name"])


def test_rk4_matches_reference_on_random_heterogeneous_network():
    spec = random_digraph_spec(15, seed=3)
    assert not np.allclose(spec.agent.param_table[:, 0], spec.agent.param_table[0, 0])   # heterogeneous
    res, ref = compare(spec, 0.3)
    assert sum(len(e) - 1 for e in ref.event_steps) > 10


def test_one_build_serves_other_numbers():
    """Gains, masses, network and initial state are runtime inputs: changing them reuses the build."""
    a = elgen.codegen(elgen.load_spec(PAPER / "sim2_directed.toml"))
    b = elgen.codegen(elgen.load_spec(PAPER / "sim2_directed.toml",
                                      ["trigger.beta1=0.3", "controller.mu=7", "agent.parameters.m2=5.5",
                                       "initial.leader=[0.1, 0.2]"]))
    c = elgen.codegen(elgen.load_spec(PAPER / "sim2_directed.toml", ["trigger.kind=state"]))
    assert a.folder == b.folder and b.cached
    assert c.hash != a.hash


def test_rk4_matches_reference_three_link_adaptive_with_gravity():
    """A 3-dof agent from a Lagrangian (derived M, C, g, base-parameter Θ), adaptive controller, gravity on."""
    rng = np.random.default_rng(11)
    n = 4
    spec = elgen.spec_from_dict({
        "agent": {"file": str(AGENTS / "three_link_planar.toml")},
        "network": {"edges": [[1, 0, 1.0], [2, 1, 1.0], [3, 0, 0.8], [3, 2, 0.5], [4, 3, 1.2], [4, 1, 0.3]]},
        "controller": {"kind": "adaptive", "alpha": 1.5, "K": [3.0, 2.0, 1.0], "Lambda": 2.0, "theta_hat0": 0.1},
        "trigger": {"kind": "mixed", "gamma": [0.3, 0.5, 0.7, 0.6], "omega": {"scale": 0.5, "rate": 0.4}},
        "initial": {"leader": [0.2, 0.4, -0.3], "q": rng.uniform(-0.5, 0.5, (n, 3)).tolist(),
                    "dq": rng.uniform(-0.3, 0.3, (n, 3)).tolist()},
    }, name="three_link_adaptive")
    assert spec.agent.dof == 3 and spec.agent.has_gravity
    res, ref = compare(spec, 0.1)
    assert sum(len(e) - 1 for e in ref.event_steps) > 0


@pytest.mark.parametrize("bound,message", [(1e6, "exceeds divergence_bound"), (float("inf"), "non-finite state")])
def test_state_check_catches_growth_and_overflow_even_with_an_infinite_bound(monkeypatch, bound, message):
    """The driver's one-comparison state check: |x| > bound, and ±inf/NaN when the bound itself is infinite
    (only a C caller can pass that; the spec asks for a finite number)."""
    import dataclasses
    import importlib
    sim = importlib.import_module("elgen.sim.simulate")
    settings_for = sim.settings_for
    monkeypatch.setattr(sim, "settings_for",
                        lambda *a, **k: dataclasses.replace(settings_for(*a, **k), divergence_bound=bound))
    spec = elgen.load_spec(PAPER / "one_link_mixed.toml", ["agent.parameters.J=-0.3"])   # unstable: m l^2 + J < 0
    res = elgen.simulate(spec)
    assert res.status == "diverged" and message in res.summary["message"]
    assert np.all(np.isfinite(res.x_final))                          # the last good state is kept
