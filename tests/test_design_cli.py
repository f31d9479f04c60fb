"""``elgen design``: report, JSON fields, --strict, --gamma, bad input (exit 2 naming the key), other controllers."""
from __future__ import annotations

import json

import numpy as np
import pytest

import elgen

from conftest import PAPER, run_cli, write_spec


HAND = """
name = "hand_chain"
[agent]
coordinates = ["q"]
inertia = [["1.5"]]
[agent.bounds]
k_m = 1.0
k_M = 2.0
k_C = 0.5
k_g = 0.0
[network]
edges = [[1, 0, 1.0], [2, 1, 1.0]]
[controller]
kind = "constant_gain"
mu = {mu}
[trigger]
kind = "mixed"
beta1 = 0.1
beta2 = 0.05
omega = {{ scale = 0.5, rate = 0.3 }}
[initial]
leader = 0.0
q = [0.3, -0.2]
dq = [0.1, 0.0]
{design}
"""


def _hand(tmp_path, mu=200.0, design=""):
    return write_spec(tmp_path, HAND.format(mu=mu, design=design))


def test_simulation2_json_has_the_fields_and_the_verdict(cli_in):
    r = cli_in("design", PAPER / "sim2_directed.toml", "--json", "--certifiers", "corollary2,direct")
    assert r.code == 0, r
    d = json.loads(r.out)
    assert d["controller"] == "constant_gain"
    for k in ("k_m", "k_M", "k_C", "k_a", "k_b", "omega_bar0", "delta", "gamma"):
        assert k in d["inputs"]
    assert len(d["inputs"]["gamma"]) == 5 and d["inputs"]["omega_bar0"] == pytest.approx(3.0)
    c = d["certified"]
    for k in ("mu_min", "at_mu", "beta1_max", "beta2_max", "beta_equal_max"):
        assert isinstance(c[k], float)
    sg = d["spec_gains"]
    assert (sg["mu"], sg["beta1"], sg["beta2"], sg["certified"]) == (4.0, 0.6, 0.6, False)
    assert sg["mu_over_mu_min"] == pytest.approx(4.0 / c["mu_min"])
    rows = d["inequalities"]
    assert rows and all({"name", "label", "value", "bound", "margin", "holds"} <= set(row) for row in rows)
    assert {"eq:cond_mu_Vb", "eq:beta2_req", "cor:bounded_pd_function_2", "lem:bounded_pd_function"} <= \
        {row["label"] for row in rows}
    q = c["at_mu_min"]["quantities"]
    for k in ("mu1", "mu2", "mu3", "mu4", "mu5", "rho1", "rho2", "rho3", "Vbar_star", "X1", "Y1", "Vhat_star", "X",
              "Y", "A1", "A2", "A3", "A4", "A5", "A6", "vartheta0", "varphi0", "b_star", "b1x", "b1y"):
        assert k in q
    for k in ("lambda_min_Q", "lambda_max_Q", "gamma_min", "gamma_max", "norm_L22", "norm_Gamma_L22", "norm_Q_inv"):
        assert k in d["network"]


def test_simulation2_text_report_and_strict():
    r = run_cli("design", PAPER / "sim2_directed.toml", "--strict")
    assert r.code == 1, r
    assert "NOT certified" in r.out and "below mu_min" in r.out
    assert "as printed (Appendix B), the chain breaks" in r.out
    assert "mu_min =" in r.out and "Gamma candidates" in r.out


def test_gamma_option_selects_gamma(tmp_path, cli_in):
    spec = _hand(tmp_path)
    a = json.loads(cli_in("design", spec, "--json", "--gamma", "mmatrix").out)
    b = json.loads(cli_in("design", spec, "--json", "--gamma", "lmi").out)
    assert a["network"]["method"] == "mmatrix" and b["network"]["method"] == "lmi"
    auto = json.loads(cli_in("design", spec, "--json").out)
    assert auto["certified"]["mu_min"] == pytest.approx(min(a["certified"]["mu_min"], b["certified"]["mu_min"]))


def test_certified_gains_pass_strict(tmp_path, cli_in):
    r = cli_in("design", _hand(tmp_path, mu=200.0), "--strict")
    assert r.code == 0, r
    assert "ARE certified" in r.out


def test_set_override_reaches_the_design(tmp_path, cli_in):
    spec = _hand(tmp_path, mu=200.0)
    r = cli_in("design", spec, "--strict", "--set", "controller.mu=0.05")
    assert r.code == 1 and "NOT certified" in r.out


@pytest.mark.parametrize("design,key", [
    ("[design]\ndelta = 5.0", "design.delta"),
    ("[design]\nsplit = 1.5", "design.split"),
    ("[design]\ngamma = \"lmj\"", "design.gamma"),
    ("[design]\nthetax = 1.0", "design.thetax"),
    ("[design]\nk_a = 1.0\nu_box = [[0, 1]]", "design.u_box"),
])
def test_bad_design_options_exit_2_naming_the_key(tmp_path, cli_in, design, key):
    r = cli_in("design", _hand(tmp_path, design=design))
    assert r.code == 2, r
    assert key in r.err and "Traceback" not in r.err


def test_missing_sections_exit_2(tmp_path, cli_in):
    text = HAND.format(mu=20.0, design="")
    no_initial = text.split("[initial]")[0]
    r = cli_in("design", write_spec(tmp_path, no_initial, "a.toml"))
    assert r.code == 2 and "'initial'" in r.err and "design.k_a" in r.err
    no_trigger = text.replace('[trigger]\nkind = "mixed"\nbeta1 = 0.1\nbeta2 = 0.05\n'
                              'omega = { scale = 0.5, rate = 0.3 }\n', "")
    r = cli_in("design", write_spec(tmp_path, no_trigger, "b.toml"))
    assert r.code == 2 and "'trigger'" in r.err
    no_mu = text.replace("mu = 20.0\n", "")
    r = cli_in("design", write_spec(tmp_path, no_mu, "c.toml"))
    assert r.code == 2 and "controller.mu" in r.err
    no_controller = text.split("[controller]")[0] + "[initial]" + text.split("[initial]")[1]
    r = run_cli("design", write_spec(tmp_path, no_controller, "d.toml"), "--strict")
    assert r.code == 2 and "'controller'" in r.err


def test_constant_gain_options_rejected_for_other_controllers(tmp_path, cli_in):
    r = cli_in("design", PAPER / "sim1_undirected.toml", "--gamma", "lmi")
    assert r.code == 2 and "design.gamma" in r.err and "variable_gain" in r.err
    r = cli_in("design", PAPER / "sim3_adaptive.toml", "--strict", "--set", "design.delta=0.1")
    assert r.code == 2 and "design.delta" in r.err


def test_variable_gain_admissibility(cli_in):
    r = cli_in("design", PAPER / "sim1_undirected.toml", "--json", "--strict")
    assert r.code == 0, r
    d = json.loads(r.out)
    assert d["controller"] == "variable_gain" and d["spec_gains"]["certified"]
    names = {row["name"] for row in d["inequalities"]}
    assert {"follower graph undirected", "directed spanning tree rooted at the leader", "alpha > 0",
            "beta_i > 0", "kappa_i > 0", "epsilon_i > 0", "g(q) = 0"} <= names
    assert "any alpha" in d["admissible"]


def test_variable_gain_with_gravity_is_not_admissible(tmp_path, cli_in):
    text = (PAPER / "sim1_undirected.toml").read_text().replace("parameters = { g0 = 0.0 }", "")
    text = text.replace('file = "../agents/two_link.toml"', f'file = "{(PAPER.parent / "agents/two_link.toml")}"')
    r = cli_in("design", write_spec(tmp_path, text), "--strict")
    assert r.code == 1 and "g(q) = 0" in r.out


def test_adaptive_admissibility(cli_in):
    spec = elgen.load_spec(PAPER / "sim3_adaptive.toml")
    res = elgen.design(spec)
    assert res.controller == "adaptive" and res.certified
    names = {r.name: r for r in res.rows}
    assert names["gamma_i < 1"].value == pytest.approx(0.6) and names["K_i > 0"].value == pytest.approx(1.0)
    assert names["Lambda_i > 0"].value == pytest.approx(np.linalg.eigvalsh(spec.Lambda[0])[0])
    r = cli_in("design", PAPER / "sim3_adaptive.toml", "--strict")
    assert r.code == 0 and "ARE admissible" in r.out
