"""[sensing]: measurement noise and quantisation (docs/simulation.md, "Real sensors"). Zero noise is today's run
bit for bit; seeds reproduce; the event log's sampled values have the specified statistics and grid; the
consensus floor grows with the noise; quantised sensing equals the NumPy reference; bad input exits 2."""
from __future__ import annotations

import json

import numpy as np
import pytest

import elgen
from elgen.sim.reference import NumpyModel, simulate_rk4
from elgen.sim.sensing import Sensor

from conftest import PAPER

SIM2 = PAPER / "sim2_directed.toml"
H = 1e-4
SHORT = {"simulation.step": H, "simulation.t_end": 0.3, "simulation.method": "rk4"}
# an event of every follower at every step (time rule with a negligible offset): unbiased samples of the sensor
EVERY_STEP = {"trigger.kind": "time", "trigger.omega": {"scale": 1e-30, "rate": 1e-9},
              "simulation.zeno_events": 10 ** 9, "simulation.zeno_min_interval": 0.0}


def _same(a, b):
    assert np.array_equal(a.x, b.x) and np.array_equal(a.x_final, b.x_final) and np.array_equal(a.tau, b.tau)
    assert np.array_equal(a.events_time, b.events_time) and np.array_equal(a.events_agent, b.events_agent)


def test_zero_noise_is_bit_identical_to_no_sensing_table():
    spec = elgen.load_spec(SIM2, SHORT)
    base = elgen.simulate(spec)
    zero = elgen.simulate(spec, overrides={"sensing.noise_q": 0.0, "sensing.noise_dq": [0.0, 0.0], "sensing.seed": 9,
                                           "sensing.velocity": "measured"})
    _same(base, zero)
    assert "sensing" not in zero.summary and zero.events_sample is None
    assert zero.summary["execution"] == base.summary["execution"]       # the SIMD form / threads as before


def test_same_seed_reproduces_another_differs():
    spec = elgen.load_spec(SIM2, dict(SHORT, **{"sensing.noise_q": 1e-3, "sensing.noise_dq": 1e-2}))
    a = elgen.simulate(spec, overrides={"sensing.seed": 1})
    b = elgen.simulate(spec, overrides={"sensing.seed": 1})
    c = elgen.simulate(spec, overrides={"sensing.seed": 2})
    _same(a, b)
    assert not np.array_equal(a.x_final, c.x_final)
    assert not np.array_equal(a.events_sample[:10], c.events_sample[:10])
    assert a.summary["sensing"]["seed"] == 1 and a.summary["sensing"]["noise_q"] == 1e-3
    # the threads and the SIMD form fall back to the scalar path: the same run, and the note says why
    t = elgen.simulate(spec, overrides={"sensing.seed": 1}, threads=2, simd="auto")
    _same(a, t)
    assert "sensing" in t.summary["execution"]["note"] and t.summary["execution"]["threads"] == 1


def test_sampled_values_have_the_specified_standard_deviation():
    sd_q, sd_dq = np.array([1e-3, 2e-3]), 1e-2
    spec = elgen.load_spec(SIM2, dict(SHORT, **EVERY_STEP, **{
        "simulation.t_end": 0.2, "simulation.output_step": H, "sensing.noise_q": sd_q.tolist(),
        "sensing.noise_dq": sd_dq, "sensing.seed": 7}))
    res = elgen.simulate(spec)
    assert res.status == "ok"
    k, a = res.events_step, res.events_agent
    assert len(a) == spec.n * (round(0.2 / H) + 1)
    assert np.allclose(res.t[k], res.events_time)
    d = res.events_sample - res.x[k, a, :4]            # measured minus true, at each event
    want = np.array([*sd_q, sd_dq, sd_dq])
    assert np.all(np.abs(d.std(axis=0) / want - 1) < 0.05)   # 10 005 samples: 1.4 % standard error
    assert np.all(np.abs(d.mean(axis=0)) < 0.05 * want)
    # the driver's numbers are elgen.sim.sensing's stream, bit for bit
    sen = Sensor(spec.sensing, spec.n, 2, H, res.q0)
    for step in range(0, 50):
        qm, dqm = sen.measure(step, res.x[step, :, :2], res.x[step, :, 2:4])
        rows = np.nonzero(k == step)[0]
        assert np.array_equal(res.events_sample[rows], np.hstack([qm, dqm])[1:][a[rows]])


def test_quantised_samples_lie_on_the_grid(tmp_path, cli):
    qq, qdq = 1e-3, 2e-2
    spec = elgen.load_spec(SIM2, dict(SHORT, **EVERY_STEP, **{
        "simulation.t_end": 0.05, "simulation.output_step": H, "sensing.quantum_q": qq, "sensing.quantum_dq": qdq}))
    res = elgen.simulate(spec)
    S = res.events_sample
    grid = S / np.array([qq, qq, qdq, qdq])
    assert np.abs(grid - np.round(grid)).max() < 1e-9
    d = np.abs(S - res.x[res.events_step, res.events_agent, :4])
    assert d[:, :2].max() <= qq / 2 + 1e-15 and d[:, 2:].max() <= qdq / 2 + 1e-15
    assert d[:, :2].max() > 0.4 * qq                     # the rounding is real
    # the run folder: the sensing block and the measured values in events.csv
    run = tmp_path / "run"
    r = cli("simulate", SIM2, "--out", run, "--plots", "none", "--t-end", "0.05", "--set", f"sensing.quantum_q={qq}",
            "--set", "sensing.velocity=difference", "--set", "sensing.period=0.001")
    assert r.code == 0, r
    s = json.loads((run / "summary.json").read_text())
    assert s["sensing"]["velocity"] == "difference" and s["sensing"]["period"] == pytest.approx(1e-3)
    lines = (run / "events.csv").read_text().splitlines()
    assert lines[0] == "agent,time,step,meas_q1,meas_q2,meas_dq1,meas_dq2"
    q1 = np.array([float(x.split(",")[3]) for x in lines[1:]])
    assert np.abs(q1 / qq - np.round(q1 / qq)).max() < 1e-9
    back = elgen.SimResult.load(run)
    assert back.events_sample.shape == (len(lines) - 1, 4)


@pytest.mark.parametrize("name,t_end,velocity", [
    ("sim2_directed", 0.3, "difference"),
    ("sim2_directed", 0.3, "measured"),
    ("sim3_adaptive", 0.1, "difference"),
    ("sim1_undirected", 0.15, "measured"),
])
def test_quantised_sensing_matches_the_numpy_reference(name, t_end, velocity):
    qq, qdq, every = 1e-3, (5e-3 if velocity == "measured" else None), 5
    ov = {"simulation.step": H, "simulation.t_end": t_end, "simulation.method": "rk4", "sensing.quantum_q": qq,
          "sensing.velocity": velocity, "sensing.period": every * H}
    if qdq:
        ov["sensing.quantum_dq"] = qdq
    spec = elgen.load_spec(PAPER / f"{name}.toml", ov)
    res = elgen.simulate(spec)
    assert res.status == "ok"
    ref = simulate_rk4(spec, t_end, H, NumpyModel.from_agent(spec.agent),
                       quantum=(np.full(2, qq), None if qdq is None else np.full(2, qdq), velocity, every))
    steps = res.event_steps()
    for i in range(spec.n):
        assert np.array_equal(steps[i], ref.event_steps[i]), f"agent {i + 1}"
    assert np.abs(res.x_final - ref.x).max() <= 1e-10 * max(1.0, np.abs(ref.x).max())
    exact = elgen.simulate(spec, overrides={"sensing": {}})
    assert np.abs(exact.x_final - res.x_final).max() > 1e-6                # the quantisation changed the run


def test_consensus_floor_grows_with_the_noise():
    """Started at consensus, with a negligible offset (the regime of the floor): exact sensing stays there;
    with noise the floor is proportional to it."""
    base = elgen.load_spec(SIM2)
    n, lead = base.n, base.initial.leader.tolist()
    floors = []
    for s in (0.0, 1e-4, 1e-3):
        ov = {"simulation.step": 1e-3, "simulation.t_end": 4.0, "initial.q": [lead] * n,
              "initial.dq": [[0.0, 0.0]] * n, "trigger.omega": {"scale": 1e-12, "rate": 1e-9},
              "simulation.zeno_events": 10 ** 9, "sensing.noise_q": s, "sensing.noise_dq": 10 * s, "sensing.seed": 1}
        r = elgen.simulate(base.with_overrides(ov))
        assert r.status == "ok"
        e = np.linalg.norm(r.q - r.q0, axis=2).max(axis=1)
        floors.append(e[len(e) // 2:].mean())
    assert floors[0] == 0.0
    assert floors[1] > 1e-5 and floors[2] > 5 * floors[1]


def test_dopri5_samples_at_the_sensing_period():
    T = 2e-3
    spec = elgen.load_spec(SIM2, {"simulation.method": "dopri5", "simulation.t_end": 0.5, "sensing.noise_q": 1e-3,
                                  "sensing.period": T, "sensing.seed": 4})
    a, b = elgen.simulate(spec), elgen.simulate(spec)
    _same(a, b)
    k = a.events_time / T
    assert np.abs(k - np.round(k)).max() < 1e-6            # events only at sensing instants
    assert a.summary["events"]["total"] > 0 and a.summary["sensing"]["period"] == T


def test_verify_marks_the_trigger_claims_not_applicable(tmp_path, cli):
    run = tmp_path / "run"
    r = cli("simulate", SIM2, "--out", run, "--plots", "none", "--t-end", "0.2", "--set", "sensing.noise_q=1e-4")
    assert r.code == 0, r
    rep = elgen.verify(run, search=False)
    row = next(x for x in rep.rows if x.claim == "sensing")
    assert row.status == "outside the theorem"
    trig = [x for x in rep.rows if x.claim == "trigger_set"]
    assert trig and all(x.where == "not applicable" and "measurements" in x.note for x in trig)


def test_compare_varies_the_noise(tmp_path, cli):
    r = cli("compare", SIM2, "--vary", "sensing.noise_q=[0,1e-3]", "--trigger", "mixed", "--trigger", "time",
            "--t-end", "0.5", "--workers", "1", "--no-plots", "--out", tmp_path / "cmp")
    assert r.code == 0, r
    assert "sensing.noise_q" in r.out and "final |q-q0|" in r.out
    rows = [ln.split() for ln in r.out.splitlines() if ln.startswith(("mixed ", "time "))]
    assert len(rows) == 4 and {x[1] for x in rows} == {"0", "0.001"}


BAD = [
    (["sensing.noise_q=-1e-3"], "sensing.noise_q"),
    (["sensing.noise_dq=[0.1, -0.1]"], "sensing.noise_dq[1]"),
    (["sensing.noise_q=[1e-3, 1e-3, 1e-3]"], "sensing.noise_q"),
    (["sensing.quantum_q=0"], "sensing.quantum_q"),
    (["sensing.quantum_dq=-0.1"], "sensing.quantum_dq"),
    (["sensing.period=0"], "sensing.period"),
    (["sensing.velocity=estimated"], "sensing.velocity"),
    (["sensing.nosie_q=1e-3"], "sensing.nosie_q"),
    (["sensing.seed=-1"], "sensing.seed"),
    (["sensing.velocity=difference", "sensing.noise_dq=0.1"], "sensing.noise_dq"),
    (["sensing.noise_q=1e-3", "sensing.period=3e-5"], "sensing.period"),       # not a multiple of h
    (["sensing.noise_q=1e-3", "simulation.method=dopri5"], "sensing.period"),  # dopri5 needs the period
]


@pytest.mark.parametrize("sets,key", BAD)
def test_bad_sensing_is_a_spec_error_naming_the_key(sets, key):
    with pytest.raises(elgen.SpecError) as exc:
        spec = elgen.load_spec(SIM2, sets)
        elgen.simulate(spec, t_end=0.01)          # (the rk4 period's check needs the step: at the run)
    assert exc.value.key == key


@pytest.mark.parametrize("k", [0, 3, 5, 8, 9, 11])
def test_bad_sensing_exits_2_naming_the_key(cli, k):
    sets, key = BAD[k]
    args = []
    for s in sets:
        args += ["--set", s]
    r = cli("simulate", SIM2, "--t-end", "0.01", "--plots", "none", *args)
    assert r.code == 2, r
    assert f"'{key}'" in r.err and "Traceback" not in r.err


def test_dopri5_without_period_from_the_command_line(cli):
    r = cli("simulate", SIM2, "--t-end", "0.01", "--method", "dopri5", "--set", "sensing.noise_q=1e-3")
    assert r.code == 2 and "'sensing.period'" in r.err and "Traceback" not in r.err, r
    r = cli("simulate", SIM2, "--t-end", "0.01", "--method", "dopri5", "--set", "sensing.noise_q=1e-3",
            "--set", "sensing.period=1e-3", "--set", "trigger.period=2e-3")
    assert r.code == 2 and "'trigger.period'" in r.err and "Traceback" not in r.err, r


def test_cosim_python_loop_measures_as_the_driver():
    """MuJoCo as the plant: the Python loop draws the driver's stream, so the events equal elgen simulate's."""
    pytest.importorskip("mujoco")
    from conftest import ROOT
    spec = elgen.load_spec(ROOT / "specs" / "examples" / "ur5e_constant_gain.toml",
                           {"simulation.t_end": 0.3, "sensing.noise_q": 1e-3, "sensing.noise_dq": 1e-2,
                            "sensing.seed": 3})
    b = elgen.codegen(spec)
    a, m = elgen.simulate(spec, build=b), elgen.cosim(spec, build=b)
    assert m.summary["loop"] == "python" and "sensing" in m.summary["loop_note"] and m.summary["sensing"]
    assert np.array_equal(a.events_step, m.events_step) and np.array_equal(a.events_agent, m.events_agent)
    assert np.abs(a.x_final - m.x_final).max() < 1e-9
    with pytest.raises(elgen.SpecError) as exc:
        elgen.cosim(spec, build=b, loop="c")
    assert exc.value.key == "--loop"


def test_tune_draws_noise_streams_and_the_network_fmu_refuses_sensing():
    from elgen.tune.api import make_config
    spec = elgen.load_spec(SIM2, {"sensing.noise_q": 1e-4, "sensing.seed": 5})
    _, cfg = make_config(spec, vary=["trigger.beta1=0.3:0.7"], draws=3, method="rk4")
    assert [d["sensing.seed"] for d in cfg.draws] == [5, 6, 7]
    _, one = make_config(spec, vary=["trigger.beta1=0.3:0.7"], method="rk4")
    assert one.draws == ({},)
    with pytest.raises(elgen.SpecError) as exc:
        make_config(elgen.load_spec(SIM2), vary=["trigger.beta1=0.3:0.7"], draws=3, method="rk4")
    assert exc.value.key == "--draws"
    with pytest.raises(elgen.SpecError) as exc:
        elgen.export_fmu(spec, "network")
    assert exc.value.key == "sensing"
