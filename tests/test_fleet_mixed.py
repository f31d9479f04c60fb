"""Heterogeneous fleets: [[followers]] groups with different robot models in one network."""
from __future__ import annotations

import json

import numpy as np
import pytest

import elgen
from conftest import AGENTS, PAPER, ROOT, write_spec
from elgen.sim.reference import simulate_rk4

MIXED_2DOF = ROOT / "specs" / "examples" / "mixed_fleet_2dof.toml"
SIM1_LAPLACIAN = [[0, 0, 0, 0, 0, 0], [-1, 3.9, -1.55, 0, -1.35, 0], [-1, -1.55, 6.4, -2.1, -1.75, 0],
                  [0, 0, -2.1, 7.35, -2.35, -2.9], [0, -1.35, -1.75, -2.35, 6.7, -1.25], [0, 0, 0, -2.9, -1.25, 4.15]]
ADAPTIVE = {"controller": {"kind": "adaptive", "alpha": 2.0, "K": 1.0, "Lambda": 100.0, "theta_hat0": 0.0},
            "trigger": {"kind": "mixed", "gamma": 0.6, "omega": {"scale": 5.0, "rate": 0.6}},
            "followers.1.agent.parameters.g0": 9.8, "followers.2.agent.parameters.g0": 9.8}
VARIABLE = {"controller": {"kind": "variable_gain", "alpha": 1.0, "mu0": 0.0},
            "trigger": {"kind": "mixed", "beta": 2.4, "omega": {"scale": 1.8, "rate": 0.2}},
            "network.laplacian": SIM1_LAPLACIAN}


def as_groups(tmp_path, name: str) -> elgen.Spec:
    """The paper's spec ``name`` with its agent split into two groups of the same model (2 + 3 followers)."""
    spec = elgen.load_spec(PAPER / f"{name}.toml")
    data = json.loads(json.dumps(spec.data, default=float))
    agent = data.pop("agent")
    data["followers"] = [{"agent": agent, "count": 2}, {"agent": agent, "count": 3}]
    data["name"] = name
    return elgen.spec_from_dict(data, name=name, base_dir=AGENTS)


@pytest.mark.parametrize("name", ["sim1_undirected", "sim2_directed", "sim3_adaptive"])
@pytest.mark.parametrize("method", ["rk4", "dopri5"])
def test_groups_of_one_model_equal_the_homogeneous_spec_bit_for_bit(tmp_path, name, method):
    homo = elgen.load_spec(PAPER / f"{name}.toml")
    grouped = as_groups(tmp_path, name)
    assert len(grouped.groups) == 2 and not grouped.mixed
    a = elgen.simulate(homo, method=method, t_end=1.0)
    b = elgen.simulate(grouped, method=method, t_end=1.0)
    assert a.summary["build"]["hash"] == b.summary["build"]["hash"]        # one structure: the same code
    assert np.array_equal(a.x, b.x) and np.array_equal(a.events_time, b.events_time)
    assert np.array_equal(a.events_agent, b.events_agent)


def _against_reference(spec, t_end, h=1e-4):
    spec = spec.with_overrides({"simulation.step": h, "simulation.output_step": 10 * h, "simulation.t_end": t_end,
                                "simulation.method": "rk4"})
    res = elgen.simulate(spec)
    assert res.status == "ok", res.summary["message"]
    samples = {}
    ref = simulate_rk4(spec, t_end, h, record=lambda k, t, X, tau, mem: samples.__setitem__(k, X.copy())
                       if k % 10 == 0 else None)
    steps = res.event_steps()
    assert all(np.array_equal(steps[i], ref.event_steps[i]) for i in range(spec.n)), "event steps differ"
    assert sum(len(e) - 1 for e in ref.event_steps) > 0
    scale = max(1.0, np.nanmax(np.abs(res.x)))
    for row, t in enumerate(res.t[1:-1], start=1):
        X, got = samples[int(round(t / h))], res.x[row]
        known = ~np.isnan(got)
        assert np.abs(got[known] - X[:, :got.shape[1]][known]).max() <= 1e-12 * scale, f"state at t = {t}"
    return res, ref


def test_mixed_fleet_2dof_against_numpy_reference():
    spec = elgen.load_spec(MIXED_2DOF)
    assert spec.mixed and [g.count for g in spec.groups] == [3, 2]
    res, _ = _against_reference(spec, 0.4)
    assert res.layout["groups"] == ["two_link"] * 3 + ["rp_arm"] * 2


def test_adaptive_mixed_fleet_with_different_state_sizes_against_reference():
    """Two-link arms (5 base parameters) beside RP arms (4): Θ̂_i of different lengths per follower."""
    spec = elgen.load_spec(MIXED_2DOF, ADAPTIVE)
    rs = [spec.group_model(g).n_theta for g in spec.groups]
    assert rs == [5, 4]
    res, ref = _against_reference(spec, 0.3)
    th = res.theta_hat
    assert th.shape[2] == 5 and np.isnan(th[:, 3:, 4]).all() and not np.isnan(th[:, :3]).any()


def test_variable_gain_mixed_fleet_against_reference():
    _against_reference(elgen.load_spec(MIXED_2DOF, VARIABLE), 0.4)


def test_mixed_run_folder_names_groups_and_verify_reads_it(tmp_path):
    spec = elgen.load_spec(MIXED_2DOF, VARIABLE)
    res = elgen.simulate(spec, t_end=2.0)
    folder = res.save(tmp_path / "run")
    lines = (folder / "events.csv").read_text().splitlines()
    assert lines[0] == "agent,time,step,group"
    assert any(line.startswith("4,") and line.endswith(",rp_arm") for line in lines)
    s = json.loads((folder / "summary.json").read_text())
    assert [g["name"] for g in s["groups"]] == ["two_link", "rp_arm"]
    again = elgen.SimResult.load(folder)
    rep = elgen.verify(again, starts=2)
    assert rep.ok, rep.rows


def test_adaptive_mixed_fleet_verify_holds():
    res = elgen.simulate(elgen.load_spec(MIXED_2DOF, ADAPTIVE), t_end=0.5)
    assert elgen.verify(res, starts=2).ok


def test_controller_api_on_a_mixed_fleet_reproduces_simulate():
    """The fleet's controllers (each with its group's structure) driven by a Python RK4 loop whose plant is
    each follower's own model: the events of elgen simulate, step for step."""
    from elgen.control.inputs import fleet_inputs
    spec = elgen.load_spec(MIXED_2DOF)
    T, h, p = 0.2, spec.simulation.step, 2
    b = elgen.codegen(spec)
    res = elgen.simulate(spec, t_end=T, build=b)
    fleet = elgen.controllers(spec, build=b)
    models = [spec.follower_model(i) for i in range(spec.n)]

    def plant(X, tau):
        out = np.empty_like(X)
        out[:, :p] = X[:, p:]
        for i, (m, row) in enumerate(models):
            out[i, p:] = np.array(m.f_qddot(X[i, :p], X[i, p:], tau[i], row)).ravel()
        return out
    X = fleet_inputs(spec, b.laws).x0[:, :2 * p].copy()
    tau, ev = fleet.step(0.0, X[:, :p], X[:, p:])
    tau, events = tau.copy(), [(i, 0) for i in np.nonzero(ev)[0]]
    N = int(round(T / h))
    for k in range(N):
        k1 = plant(X, tau)
        k2 = plant(X + 0.5 * h * k1, tau)
        k3 = plant(X + 0.5 * h * k2, tau)
        k4 = plant(X + h * k3, tau)
        X = X + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        tau_, ev = fleet.step((k + 1) * h, X[:, :p], X[:, p:])
        tau = tau_.copy()
        events += [(i, k + 1) for i in np.nonzero(ev)[0]]
    ref = sorted(zip(res.events_agent.tolist(), res.events_step.tolist()), key=lambda e: (e[1], e[0]))
    assert sorted(events, key=lambda e: (e[1], e[0])) == ref
    assert np.abs(X - res.x_final[:, :2 * p]).max() < 1e-12
    c = elgen.controller(spec, agent=5)
    assert c.structure == 1 and c.sizes.npar == 6


def test_network_fmu_of_a_mixed_fleet_equals_simulate(tmp_path):
    fmpy = pytest.importorskip("fmpy")
    from fmpy.validation import validate_fmu
    spec = elgen.load_spec(MIXED_2DOF, ADAPTIVE)
    net = elgen.export_fmu(spec, "network", out=tmp_path / "net.fmu")
    ctl = elgen.export_fmu(spec, "controller", agent=4, out=tmp_path / "ctl.fmu")
    assert validate_fmu(str(net.path)) == [] and validate_fmu(str(ctl.path)) == []
    md = fmpy.read_model_description(str(ctl.path))
    names = {v.name for v in md.modelVariables}
    assert {"theta_hat0[4]", "Lambda[4]", "l1", "I2"} <= names and "theta_hat0[5]" not in names   # the RP arm
    r = fmpy.simulate_fmu(str(net.path), stop_time=0.5, output_interval=0.01)
    res = elgen.simulate(spec, t_end=0.5)
    q = np.stack([np.stack([r[f"q[{i + 1},{k + 1}]"] for k in range(2)], -1) for i in range(spec.n)], 1)
    assert np.abs(q - res.q).max() == 0.0
    assert [int(r[f"events[{i + 1}]"][-1]) for i in range(spec.n)] == [len(e) for e in res.events]


def test_set_reaches_into_groups():
    spec = elgen.load_spec(MIXED_2DOF, ["followers.2.agent.parameters.m2=[1.5, 2.5]"])
    m = spec.group_model(spec.groups[1])
    assert m.param_table[:, m.param_names.index("m2")].tolist() == [1.5, 2.5]


def _mixed_text(groups: str, extra: str = "") -> str:
    return f"""
{groups}
[network]
laplacian = [[0, 0, 0, 0], [-1, 1, 0, 0], [0, -1, 1, 0], [0, 0, -1, 1]]
[controller]
kind = "constant_gain"
mu = 4.0
[trigger]
kind = "mixed"
beta1 = 0.6
beta2 = 0.6
omega = {{ scale = 1.8, rate = 0.2 }}
{extra}
"""


@pytest.mark.parametrize("groups,key,words", [
    (f'[[followers]]\nagent = "{AGENTS / "two_link.toml"}"\ncount = 2\n[[followers]]\nagent = "{AGENTS / "one_link.toml"}"\n'
     "count = 1", "followers.2.agent", "same number of coordinates"),
    (f'[[followers]]\nagent = "{AGENTS / "two_link.toml"}"\ncount = 2', "followers", "add up to"),
    (f'agent = "{AGENTS / "two_link.toml"}"\n[[followers]]\nagent = "{AGENTS / "two_link.toml"}"\ncount = 3',
     "followers", "not both"),
    ("[[followers]]\ncount = 3", "followers.1.agent", "is required"),
    (f'[[followers]]\nagent = "{AGENTS / "two_link.toml"}"\ncount = 0', "followers.1.count", ">= 1"),
])
def test_bad_groups_are_clear_errors(cli, tmp_path, groups, key, words):
    path = write_spec(tmp_path, _mixed_text(groups))
    r = cli("check", path)
    assert r.code == 2 and f"key '{key}'" in r.err and words in r.err and "Traceback" not in r.err, r


def test_set_into_a_group_that_does_not_exist(cli):
    r = cli("simulate", MIXED_2DOF, "--set", "followers.3.agent.parameters.m2=2", "--t-end", "0.01")
    assert r.code == 2 and "followers.3" in r.err and "2 entries" in r.err, r


def test_mixed_fleet_2dof_cli_simulate(cli, tmp_path):
    r = cli("simulate", MIXED_2DOF, "--t-end", "1", "--out", tmp_path / "run")
    assert r.code == 0, r
    assert (tmp_path / "run" / "overview.png").is_file()


def test_check_on_a_mixed_fleet_gives_the_groups_extremes(cli):
    """The fleet-wide bounds equal the extreme over the groups' own checks (each group checked as a
    homogeneous spec of its agent)."""
    spec = elgen.load_spec(MIXED_2DOF)
    rep = elgen.check(spec)
    assert rep.ok and [g.index for g, _ in rep.groups] == [1, 2]
    own = []
    for g in spec.groups:
        data = json.loads(json.dumps(spec.data, default=float))
        data.pop("followers")
        data["agent"] = spec.data["followers"][g.index - 1]["agent"]
        own.append(elgen.check(elgen.spec_from_dict(data, name=f"g{g.index}", base_dir=AGENTS)).bounds)
    for name, pick in (("k_m", min), ("k_M", max), ("k_C", max), ("k_g", max)):
        vals = [b[name].value for b in own]
        value, k = rep.fleet[name]
        assert value == pick(vals) and vals[k] == value
    assert rep.fleet["k_m"][1] == 0 and rep.fleet["k_M"][1] == 0      # the two-link arms limit both
    r = cli("check", MIXED_2DOF, "--json")
    assert r.code == 0 and json.loads(r.out)["fleet_bounds"]["k_m"]["group"] == 1


def test_design_on_a_mixed_fleet_names_the_limiting_group():
    d = elgen.design(elgen.load_spec(MIXED_2DOF)).to_dict()
    text = json.dumps(d["inputs"])
    assert "fleet-wide: group 1 (two_link" in text


@pytest.mark.parametrize("mu,holds", [(4.0, False), (60.0, True)])
def test_verify_on_a_mixed_fleet_fails_below_mu5_as_homogeneous(mu, holds):
    """V positive definite (eq. cond_mu_Va) needs mu > mu*_5: the paper's mu = 4 fails it on this fleet as on
    Simulation 2; mu = 60 passes every claim."""
    res = elgen.simulate(elgen.load_spec(MIXED_2DOF, [f"controller.mu={mu}"]), t_end=1.0)
    rep = elgen.verify(res, starts=2)
    pd_rows = [r for r in rep.rows if r.claim == "v_positive_definite"]
    assert pd_rows and all(r.holds == holds for r in pd_rows)
    assert rep.ok == holds


def test_prove_on_a_mixed_fleet_proves_every_group():
    """--prove on a mixed fleet: each group's bounds proven, the fleet-wide one the extreme, named by group."""
    from elgen.design.api import proven_bounds
    from elgen.proof import prove_bounds
    spec = elgen.load_spec(MIXED_2DOF)
    bounds, sources, proofs = proven_bounds(spec, budget=40)
    per = [prove_bounds(spec.group_model(g), budget=20) for g in spec.groups]
    assert bounds["k_m"] == min(p["k_m"].proven for p in per)
    assert bounds["k_M"] == max(p["k_M"].proven for p in per)
    assert all(sources[k].startswith("proven") and "fleet-wide: group" in sources[k] for k in bounds)


def test_adaptive_mixed_fleet_design_checks_each_groups_Lambda():
    """Λ_i has the group's size r (5 and 4 base parameters): the admissibility design takes each group's own
    λ_min(Λ_i) (it used to ask for one Λ of every follower at once and stop with an error)."""
    spec = elgen.load_spec(MIXED_2DOF, {**ADAPTIVE, "controller": {**ADAPTIVE["controller"], "Lambda": 0.7}})
    d = elgen.design(spec)
    assert d.gains["lambda_min_Lambda"] == pytest.approx([0.7] * spec.n)
    row = next(r for r in d.rows if r.name == "Lambda_i > 0")
    assert row.holds


def test_check_prove_on_a_mixed_fleet_proves_each_group(cli):
    """elgen check --prove on a mixed fleet (it stopped with an error): one table per group, each group's bounds
    those of its own model, the fleet-wide ones their extremes, and the JSON with both."""
    from elgen.proof import prove_bounds
    spec = elgen.load_spec(MIXED_2DOF)
    rep = elgen.check(spec, prove=True, budget=20)
    assert [g.index for g, _ in rep.proof_groups] == [1, 2]
    for g, pbs in rep.proof_groups:
        own = prove_bounds(spec.group_model(g), budget=10)
        for name in ("k_m", "k_M", "k_C", "k_g"):
            assert pbs[name].proven == pytest.approx(own[name].proven, rel=1e-3)
    assert rep.proof["k_m"].proven == min(p["k_m"].proven for _, p in rep.proof_groups)
    assert rep.proof["k_C"].proven == max(p["k_C"].proven for _, p in rep.proof_groups)
    assert sum(r.name.startswith("group 2") for r in rep.proof_rows) == 4 and rep.ok
    r = cli("check", MIXED_2DOF, "--prove", "--budget", "20", "--json")
    assert r.code == 0, r
    d = json.loads(r.out)["proof"]
    assert [x["group"] for x in d["groups"]] == [1, 2]
    assert d["bounds"]["k_M"]["proven"] == max(x["bounds"]["k_M"]["proven"] for x in d["groups"])
    r = cli("check", MIXED_2DOF, "--prove", "--budget", "20")
    assert r.code == 0 and r.out.count("proven bounds (validated") == 2 and "fleet-wide proven bounds: k_m" in r.out
