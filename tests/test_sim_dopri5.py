"""dopri5: event times converge to rk4's as h shrinks, and agree with SciPy's solve_ivp event location."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import elgen
from conftest import AGENTS, PAPER
from paper_formulas import TWO_LINK


def matched_error(a: np.ndarray, b: np.ndarray, t_max: float = np.inf) -> float:
    """Largest difference between corresponding event times before t_max."""
    a, b = a[a < t_max], b[b < t_max]
    assert len(a) == len(b), f"event counts differ: {len(a)} vs {len(b)}"
    return float(np.abs(a - b).max()) if len(a) else 0.0


def window_end(events: list[np.ndarray], t_end: float, gap: float = 0.02) -> float:
    """A comparison horizon near 0.9 t_end with no reference event within ``gap`` of it."""
    allev = np.concatenate(events)
    for T in np.arange(0.9 * t_end, 0.5 * t_end, -gap / 2):
        if np.all(np.abs(allev - T) > gap):
            return float(T)
    raise AssertionError("no event-free comparison horizon")


@pytest.mark.parametrize("name,steps,bound", [
    ("one_link_mixed", (4e-5, 1e-5, 2.5e-6), 5.0),
    ("sim2_directed", (1e-5, 2.5e-6, 6.25e-7), 500.0),    # long chains of neighbour events amplify the offsets
])
def test_rk4_event_times_converge_to_dopri5(name, steps, bound):
    spec = elgen.load_spec(PAPER / f"{name}.toml", ["simulation.t_end=1.0"])
    ref = elgen.simulate(spec.with_overrides({"simulation.rtol": 1e-11, "simulation.atol": 1e-13}), method="dopri5")
    assert ref.status == "ok"
    assert sum(len(e) - 1 for e in ref.events) >= 15
    errors = []
    T = window_end(ref.events, 1.0)
    for h in steps:
        res = elgen.simulate(spec.with_overrides({"simulation.step": h}), method="rk4")
        errors.append(max(matched_error(a, b, T) for a, b in zip(res.events, ref.events)))
        assert errors[-1] <= bound * h, (h, errors)
    # about first order in h (rk4 sees a crossing at the end of the step it happens in): h / 16, error / 4 at least
    assert errors[0] > errors[1] > errors[2] and errors[2] < errors[0] / 4, errors


def test_dopri5_event_times_stable_under_tighter_tolerances():
    spec = elgen.load_spec(PAPER / "sim1_undirected.toml", ["simulation.t_end=3"])
    a = elgen.simulate(spec.with_overrides({"simulation.rtol": 1e-8, "simulation.atol": 1e-10}), method="dopri5")
    b = elgen.simulate(spec.with_overrides({"simulation.rtol": 1e-11, "simulation.atol": 1e-13,
                                            "simulation.max_step": 0.01, "simulation.event_samples": 8}),
                       method="dopri5")
    assert max(matched_error(x, y) for x, y in zip(a.events, b.events)) < 1e-6
    assert b.summary["steps"] > a.summary["steps"]


def single_agent_spec(trigger="mixed"):
    return elgen.spec_from_dict({
        "name": "single_agent",
        "agent": {"file": str(AGENTS / "two_link.toml"), "parameters": {"g0": 0.0}},
        "network": {"laplacian": [[0, 0], [-1.5, 1.5]]},
        "controller": {"kind": "constant_gain", "mu": 2.0},
        "trigger": {"kind": trigger, "beta1": 0.5, "beta2": 0.4, "omega": {"scale": 0.05, "rate": 0.5}},
        "initial": {"leader": [0.5, 1.0], "q": [[1.2, 0.3]], "dq": [[0.4, -0.6]]},
        "simulation": {"t_end": 4.0, "method": "dopri5", "rtol": 1e-11, "atol": 1e-13},
    }, name="single_agent")


def scipy_events(spec):
    """The same closed loop with SciPy: integrate with the input held, stop at f = 0 (terminal event),
    hold again, restart."""
    par = spec.agent.param_table[0]
    a, mu = 1.5, spec.controller.mu
    b1, b2 = spec.trigger.beta1[0], spec.trigger.beta2[0]
    om_a, om_k = spec.trigger.omega_scale[0], spec.trigger.omega_rate[0]
    q0 = spec.initial.leader
    kind = spec.trigger.kind
    held = {}

    def z(x):
        return a * (x[:2] - q0) + mu * a * x[2:]

    def rhs(t, x):
        q, dq = x[:2], x[2:]
        return np.concatenate([dq, np.linalg.solve(TWO_LINK["M"](q, par), held["tau"] - TWO_LINK["C"](q, dq, par) @ dq)])

    def f(t, x):
        e = held["m"] - z(x)
        sq, sv = a * (x[:2] - q0), a * x[2:]
        st = b1 ** 2 / mu ** 2 * sq @ sq + b2 ** 2 * sv @ sv
        om = om_a * np.exp(-om_k * t)
        return e @ e - {"mixed": st + om, "state": st, "time": om}[kind]
    f.terminal, f.direction = True, 1

    x = np.concatenate([spec.initial.q[0], spec.initial.dq[0]])
    t, events = 0.0, [0.0]
    held["m"] = z(x)
    held["tau"] = -held["m"]
    while True:
        sol = solve_ivp(rhs, (t, spec.simulation.t_end), x, method="DOP853", rtol=1e-12, atol=1e-14, events=f)
        if sol.status != 1:
            return np.array(events), sol.y[:, -1]
        t, x = float(sol.t_events[0][0]), sol.y_events[0][0]
        events.append(t)
        held["m"] = z(x)
        held["tau"] = -held["m"]


@pytest.mark.parametrize("trigger", ["mixed", "time"])
def test_dopri5_agrees_with_scipy_event_location(trigger):
    spec = single_agent_spec(trigger)
    res = elgen.simulate(spec)
    assert res.status == "ok", res.summary["message"]
    ev_scipy, x_scipy = scipy_events(spec)
    ev = res.events[0]
    assert len(ev) > 10
    assert matched_error(ev, ev_scipy) < 1e-7
    assert np.abs(res.x_final[0] - x_scipy).max() < 1e-6


def test_trigger_checked_inside_steps_not_only_at_their_ends():
    """With one trigger sample per step (the step's end) dopri5 misses short excursions of f_i above 0
    that the default sampling of the dense output finds (and rk4 with a small step confirms)."""
    spec = elgen.load_spec(PAPER / "one_link_mixed.toml", ["simulation.t_end=1.0", "simulation.rtol=1e-10",
                                                            "simulation.atol=1e-12"])
    dense = elgen.simulate(spec, method="dopri5")
    ends_only = elgen.simulate(spec.with_overrides({"simulation.event_samples": 1, "simulation.event_resolution": 0}),
                               method="dopri5")
    fine = elgen.simulate(spec.with_overrides({"simulation.step": 2.5e-6}), method="rk4")
    T = window_end(dense.events, 1.0)
    assert max(matched_error(a, b, T) for a, b in zip(fine.events, dense.events)) < 2e-5
    try:
        worst = max(matched_error(a, b, T) for a, b in zip(fine.events, ends_only.events))
    except AssertionError:          # different event counts: crossings were missed
        worst = np.inf
    assert worst > 1e-3


def test_simultaneous_events_are_handled_together():
    """Two identical followers sensing only the leader trigger at the same instants; dopri5 handles both at
    once (one located time, both held), and the trajectories stay identical."""
    spec = elgen.spec_from_dict({
        "agent": {"file": str(AGENTS / "two_link.toml"), "parameters": {"g0": 0.0}},
        "network": {"edges": [[1, 0, 1.2], [2, 0, 1.2]]},
        "controller": {"kind": "constant_gain", "mu": 3.0},
        "trigger": {"kind": "mixed", "beta1": 0.5, "beta2": 0.5, "omega": {"scale": 0.2, "rate": 0.3}},
        "initial": {"leader": [0.5, 1.0], "q": [[1.0, 0.2], [1.0, 0.2]], "dq": [[0.3, 0.1], [0.3, 0.1]]},
        "simulation": {"t_end": 5.0},
    }, name="twins")
    res = elgen.simulate(spec, method="dopri5")
    a, b = res.events
    assert len(a) > 5 and np.array_equal(a, b)
    assert np.array_equal(res.x_final[0], res.x_final[1])
