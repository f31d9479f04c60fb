"""The report's analysis helpers on hand-made data: zero-crossings, bursts, consensus time, CHOSEN quotes."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import PAPER
from elgen.report.chosen import chosen
from elgen.report.consensus import consensus_time
from elgen.report.dense import bursts, zero_crossings
from elgen.report.differences import _verification_findings
from elgen.report.markdown import fmt, section_verification
from elgen.report.verification import failing_claims
from elgen.sim.metrics import consensus_errors, final_errors


def test_zero_crossings_interpolate_linearly():
    t = np.linspace(0.0, 2.0, 201)
    zc = zero_crossings(t, np.cos(np.pi * t))          # zeros at 0.5 and 1.5
    assert zc == pytest.approx([0.5, 1.5], abs=1e-4)
    assert zero_crossings([0.0, 1.0, 2.0], [1.0, 0.0, -1.0]).tolist() == [1.0]
    assert zero_crossings([0.0, 1.0], [1.0, 2.0]).size == 0


def test_bursts_are_runs_of_consecutive_steps():
    steps = np.array([0, 10, 11, 12, 20, 30, 31])
    times = steps * 0.5
    assert bursts(times, steps) == [(5.0, 3), (15.0, 2)]
    assert bursts(times[:1], steps[:1]) == []
    assert bursts(np.array([0.0, 1.0]), np.array([0, 5])) == []


def test_consensus_time_is_when_errors_stay_below_tol():
    t = np.arange(6.0)
    q0 = np.zeros(1)
    q = np.array([1.0, 1e-4, 1.0, 1e-4, 1e-5, 1e-6]).reshape(6, 1, 1)
    dq = np.zeros((6, 1, 1))
    assert consensus_time(t, q, dq, q0, 1e-3) == 3.0             # the dip at t = 1 does not count
    dq[4, 0, 0] = 1.0                                            # a velocity excursion counts too
    assert consensus_time(t, q, dq, q0, 1e-3) == 5.0
    q[-1] = 1.0                                                  # not there at the end: None
    assert consensus_time(t, q, dq, q0, 1e-3) is None


def test_chosen_quotes_the_spec():
    c = chosen(PAPER / "one_link_time.toml")
    assert c["statement"].startswith("CHOSEN (the paper does not state them)")
    assert c["statement"].endswith("the undirected follower graph of Simulation 1 is used.")   # 'Fig.' not an end
    assert {k["key"] for k in c["keys"]} == {"controller.alpha", "controller.mu0", "initial.leader", "initial.q",
                                             "initial.dq"}
    assert chosen(PAPER / "published.toml") == {"statement": None, "keys": []}


def test_fmt():
    assert fmt(None) == "–" and fmt(5e-05, "time") == "5e-05" and fmt(1550, "int") == "1550"
    assert fmt(float("inf")) == "∞" and fmt(float("nan")) == "undefined" and fmt(True) == "yes"


def test_consensus_errors_over_time_agree_with_final_errors():
    rng = np.random.default_rng(3)
    q, dq, q0 = rng.normal(size=(7, 4, 2)), rng.normal(size=(7, 4, 2)), rng.normal(size=2)
    pos, vel = consensus_errors(q, dq, q0)
    assert pos.shape == vel.shape == (7,)
    assert pos == pytest.approx(np.linalg.norm(q - q0, axis=2).max(axis=1), abs=0, rel=0)
    assert vel == pytest.approx(np.linalg.norm(dq, axis=2).max(axis=1), abs=0, rel=0)
    for k in range(7):
        assert final_errors(np.hstack([q[k], dq[k]]), q0, 2) == (pos[k], vel[k])
    assert final_errors(np.array([[3.0, 0.0, 0.5, 0.0], [0.0, 1.0, 0.0, 2.0]]), np.zeros(2), 2) == (3.0, 2.0)


def _claim(name, holds, informational):
    return {"claim": name, "title": name.upper(), "label": name, "where": "trajectory", "holds": holds,
            "margin": 0.5 if holds else -0.5, "at": 1.0, "note": "", "informational": informational}


def test_failing_claims_are_the_ones_reported():
    rep = {"ok": False, "controller": "constant_gain", "trigger": "mixed", "run": "runs/sim2", "plots": [],
           "claims": [_claim("a", True, False), _claim("b", False, True), _claim("c", False, False)]}
    assert [c["claim"] for c in failing_claims(rep)] == ["c"] and failing_claims({"error": "x"}) == []
    data = {"verification": {"sim2": rep}, "simulations": {"sim2": {"long": {"time": 100.0}}}}
    md = section_verification(data, {})
    assert "**fails**: c (trajectory)." in md and "b (trajectory)" not in md
    [finding] = _verification_findings(data)
    assert finding["numbers"]["failing"] == [["c", "trajectory"]] and "1 claim check(s) fail" in finding["elgen"]
    rep["claims"] = rep["claims"][:2]
    assert _verification_findings(data) == []
