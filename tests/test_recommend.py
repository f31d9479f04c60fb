"""`elgen design --recommend`: the certified point of least price. Its certificate re-checks from its data, its
gains run as --set overrides to the same numbers, the price is what its ratios say; budgets that cannot be
met exit 1 with the closest point; controllers without gain conditions and bad input are said so."""
from __future__ import annotations

import json
import math

import pytest

import certificate_checker as checker
from conftest import PAPER

SIM2 = PAPER / "sim2_directed.toml"


@pytest.fixture(scope="module")
def rec(tmp_path_factory):
    from conftest import run_cli
    r = run_cli("design", SIM2, "--recommend", "--evaluations", "3", "--no-prove", "--json")
    assert r.code == 0, r
    return json.loads(r.out)


def test_the_recommendation_is_certified_and_priced(rec):
    ref = rec["reference"]
    assert ref["events_to_consensus"] == 2581 and ref["consensus_time"] == pytest.approx(104.75)
    assert ref["peak_input"] == pytest.approx(9.667035375555132)      # the E0, T0, P0 (dopri5, 150 s)
    r = rec["recommended"]
    assert set(r["gains"]) == {"network.scale", "controller.mu", "trigger.beta1", "trigger.beta2",
                               "trigger.omega.scale"}
    assert r["certifier"] == "lmi" and r["standing"] == "conditional"          # --no-prove: estimated bounds
    ratios = {"events": r["events_to_consensus"] / ref["events_to_consensus"],
              "time": r["consensus_time"] / ref["consensus_time"], "torque": r["peak_input"] / ref["peak_input"]}
    assert r["ratios"] == pytest.approx(ratios) and r["price"] == pytest.approx(max(ratios.values()))
    assert r["price"] < 4                                                       # the target
    cert = r["certificate"]
    assert cert["holds"] and all(checker.check(cert["data"]).values())
    g = cert["gains"]
    assert (g["mu"], g["beta1"], g["beta2"]) == (r["gains"]["controller.mu"], r["gains"]["trigger.beta1"],
                                                 r["gains"]["trigger.beta2"])
    assert r["binding"]
    # the price is the least over the evaluated, certified, simulated points
    ok = [e for e in rec["evaluations"] if e["certified"] and e["status"] == "ok" and math.isfinite(e["price"])]
    assert r["price"] == min(e["price"] for e in ok)


def test_the_recommended_gains_run_as_set_overrides(rec, tmp_path, cli):
    r = rec["recommended"]
    sets = []
    for k, v in r["gains"].items():
        sets += ["--set", f"{k}={v!r}"]
    out = tmp_path / "run"
    res = cli("simulate", SIM2, "--method", "dopri5", "--t-end", "150", "--out", out, "--plots", "none", *sets)
    assert res.code == 0, res
    s = json.loads((out / "summary.json").read_text())
    assert s["events_to_consensus"] == r["events_to_consensus"]
    assert s["consensus_time"] == r["consensus_time"]
    assert s["peak_input"]["max"] == r["peak_input"]
    assert "--set network.scale=" in r["command"]


def test_an_impossible_torque_budget_exits_1_with_the_closest_point(cli):
    r = cli("design", SIM2, "--recommend", "--evaluations", "1", "--no-prove", "--tau-max", "0.5", "--json")
    assert r.code == 1, r
    d = json.loads(r.out)
    assert d["recommended"] is None and d["closest"]["why"] == "peak |tau| over the budget"
    assert d["closest"]["peak_input"] > 0.5 and d["tau_max"] == [0.5, 0.5]


def test_variable_gain_admits_every_gain(cli):
    r = cli("design", PAPER / "sim1_undirected.toml", "--recommend")
    assert r.code == 0, r
    assert "admits every positive gain" in r.out


@pytest.mark.parametrize("args,key", [
    (["--recommend", "--tau-max", "-1"], "--tau-max"),
    (["--recommend", "--tau-max", "1,2,3"], "--tau-max"),
    (["--recommend", "--evaluations", "0"], "--evaluations"),
    (["--recommend", "--horizon", "0"], "--horizon"),
    (["--tau-max", "5"], "--tau-max"),
])
def test_bad_recommend_options_exit_2(cli, args, key):
    r = cli("design", SIM2, *args)
    assert r.code == 2, r
    assert key in r.err and "Traceback" not in r.err
