"""The graph's weight scale ([network] scale), the torque budget ([agent] tau_max), the peak input of every run
and optional saturation ([simulation] saturate): bit-identical when unused, the saturated run against a
hand-clipped NumPy loop, the report, verify's treatment, the controller API, bad input."""
from __future__ import annotations

import json

import numpy as np
import pytest

import elgen
from elgen.sim.reference import NumpyModel, simulate_rk4

from conftest import PAPER, SPECS

SIM2 = PAPER / "sim2_directed.toml"
H = 1e-4
SHORT = {"simulation.step": H, "simulation.output_step": H, "simulation.t_end": 0.6, "simulation.method": "rk4"}


def _same(a, b):
    assert np.array_equal(a.x, b.x) and np.array_equal(a.tau, b.tau)
    assert np.array_equal(a.events_time, b.events_time) and np.array_equal(a.events_agent, b.events_agent)


def test_scale_one_and_no_saturation_are_bit_identical():
    spec = elgen.load_spec(SIM2, SHORT)
    base = elgen.simulate(spec)
    _same(base, elgen.simulate(spec, overrides={"network.scale": 1.0}))
    _same(base, elgen.simulate(spec, overrides={"simulation.saturate": False, "agent.tau_max": 3.0}))
    assert "saturation" not in base.summary and "network_scale" not in base.summary


def test_scale_multiplies_every_weight():
    spec = elgen.load_spec(SIM2, SHORT)
    L = np.array(spec.data["network"]["laplacian"], float)
    scaled = elgen.simulate(spec, overrides={"network.scale": 2.5})
    by_hand = elgen.simulate(spec, overrides={"network.laplacian": (2.5 * L).tolist()})
    _same(scaled, by_hand)
    assert scaled.summary["network_scale"] == 2.5
    assert np.allclose(elgen.load_spec(SIM2, ["network.scale=2.5"]).network.L22, 2.5 * spec.network.L22)


def test_peak_input_is_the_largest_held_input():
    res = elgen.simulate(elgen.load_spec(SIM2, SHORT))
    pk = res.summary["peak_input"]
    tau = np.abs(res.tau)                           # sampled at every step: every hold is seen
    assert pk["max"] == tau.max()
    assert pk["per_joint"] == tau.max(axis=(0, 1)).tolist()
    assert pk["per_follower"] == tau.max(axis=(0, 2)).tolist()
    assert pk["max"] == pytest.approx(9.667035375555132)       # Simulation 2's peak at t = 0 (the issue's P0)


def test_saturated_run_equals_a_hand_clipped_numpy_loop():
    tau_max = np.array([5.0, 3.0])
    spec = elgen.load_spec(SIM2, dict(SHORT, **{"simulation.saturate": True, "agent.tau_max": tau_max.tolist()}))
    res = elgen.simulate(spec)
    assert res.status == "ok"
    ref = simulate_rk4(spec, 0.6, H, NumpyModel.from_agent(spec.agent), tau_max=tau_max)
    steps = res.event_steps()
    for i in range(spec.n):
        assert np.array_equal(steps[i], ref.event_steps[i])
    assert np.abs(res.x_final - ref.x).max() <= 1e-10 * max(1.0, np.abs(ref.x).max())
    assert np.abs(res.tau_final - ref.tau).max() <= 1e-12
    free = simulate_rk4(spec, 0.6, H, NumpyModel.from_agent(spec.agent))
    assert np.abs(free.x - ref.x).max() > 1e-3            # the clipping changed the run
    # the report: applied peak at the limits, the demand above them, the time saturated from the samples
    s = res.summary
    assert s["peak_input"]["per_joint"] == pytest.approx(tau_max.tolist())
    sat = s["saturation"]
    assert sat["peak_demand"]["max"] > 9.6 and sat["events_saturated"] >= 1
    clamped = np.any(np.abs(res.tau[:-1]) >= tau_max, axis=2)       # (N, n): held input at a limit
    by_samples = clamped.sum(axis=0) * H
    assert np.allclose(sat["time_saturated"], by_samples, atol=1.5 * H)
    assert sat["time_saturated_total"] == pytest.approx(sum(sat["time_saturated"]))


def test_saturated_intervals_are_outside_the_theorem(tmp_path, cli):
    run = tmp_path / "run"
    r = cli("simulate", SIM2, "--out", run, "--plots", "none", "--t-end", "2", "--set", "simulation.saturate=true",
            "--set", "agent.tau_max=5")
    assert r.code == 0, r
    s = json.loads((run / "summary.json").read_text())
    assert s["saturation"]["events_saturated"] >= 1
    header = (run / "events.csv").read_text().splitlines()[0]
    assert header.endswith(",saturated")
    res = elgen.SimResult.load(run)
    iv = res.saturated_intervals()
    assert iv and all(b >= a for _, a, b in iv)
    rep = elgen.verify(run, search=False)
    row = next(x for x in rep.rows if x.claim == "saturation")
    assert row.status == "outside the theorem" and "not checked" in row.note
    assert all(x.where != "trajectory" or x.claim != "integral" for x in rep.rows)


def test_controller_api_saturation():
    c = elgen.controller(elgen.load_spec(SIM2), agent=4)
    q, dq = np.array([0.5, 1.2]), np.array([3.0, -2.0])
    sq, sv = np.array([2.0, -1.5]), np.array([4.0, 3.0])
    free, _ = c.step(0.0, q, dq, sq, sv)
    assert np.abs(free).max() > 1.0
    c2 = elgen.controller(elgen.load_spec(SIM2), agent=4)
    c2.set_saturation([1.0, 0.5])
    tau, ev = c2.step(0.0, q, dq, sq, sv)
    assert ev and np.array_equal(tau, np.clip(free, [-1.0, -0.5], [1.0, 0.5]))
    with pytest.raises(elgen.ControllerError):
        c2.set_saturation([1.0, 0.0])


@pytest.mark.parametrize("sets,key", [
    (["network.scale=0"], "network.scale"),
    (["network.scale=-2"], "network.scale"),
    (["network.scale=nan"], "network.scale"),
    (["simulation.saturate=true"], "simulation.saturate"),
    (["agent.tau_max=-1"], "agent.tau_max"),
    (["agent.tau_max=[1, 2, 3]"], "agent.tau_max"),
    (["simulation.saturate=1"], "simulation.saturate"),
])
def test_bad_scale_and_torque_budget_exit_2_naming_the_key(cli, sets, key):
    args = []
    for s in sets:
        args += ["--set", s]
    r = cli("simulate", SIM2, "--t-end", "0.01", *args)
    assert r.code == 2, r
    assert key in r.err and "Traceback" not in r.err


def test_urdf_agent_takes_a_torque_budget():
    spec = elgen.load_spec(SPECS / "examples" / "ur5e_constant_gain.toml", ["agent.tau_max=[150, 150, 150, 28, 28, 28]"])
    assert spec.tau_max.shape == (spec.n, 6) and spec.tau_max[0, 3] == 28


def test_network_fmu_saturates_like_simulate(tmp_path):
    from fmpy import simulate_fmu
    spec = elgen.load_spec(SIM2, ["simulation.saturate=true", "agent.tau_max=5", "simulation.t_end=1"])
    fmu = elgen.export_fmu(spec, "network", out=tmp_path / "net.fmu")
    r = simulate_fmu(str(fmu.path), stop_time=1.0, output_interval=0.01)
    res = elgen.simulate(spec)
    assert max(np.abs(r[n]).max() for n in r.dtype.names if n.startswith("tau")) == 5.0
    q = np.array([[r[f"q[{i},{k}]"][-1] for k in (1, 2)] for i in range(1, spec.n + 1)])
    assert np.array_equal(q, res.x_final[:, :2])


def test_tune_takes_the_torque_budget_as_a_constraint(tmp_path, cli):
    out = tmp_path / "tune"
    r = cli("tune", SIM2, "--vary", "controller.mu=3:6", "--samples", "2", "--batch", "2", "--horizon", "2",
            "--tau-max", "8", "--no-standing", "--no-plots", "--no-progress", "--workers", "1", "--out", out, "--json")
    assert r.code in (0, 1), r
    s = json.loads(r.out)
    assert "peak_budget <= 1" in s["search"]["constraints"]
    import pandas as pd
    pts = pd.read_csv(out / "points.csv")
    ok = pts[pts["status"] == "ok"]
    assert len(ok) and np.allclose(ok["peak_budget"], ok["peak_input"] / 8.0)
