"""Inputs of the constant-gain design: k_a, k_b from [initial] (assm:IC), a declared box or values; δ; ω̄(0)."""
from __future__ import annotations

import numpy as np
import pytest

import elgen
from elgen.design.constant_gain import CHAIN_CERTIFIERS
from elgen.design.inputs import gather_inputs

from conftest import write_spec

BASE = """
[agent]
coordinates = ["q1", "q2"]
inertia = [["2.0", "0"], ["0", "1.0"]]
[agent.bounds]
k_m = 1.0
k_M = 2.0
k_C = 0.1
k_g = 0.0
[network]
edges = [[1, 0, 1.0], [2, 1, 2.0], [3, 2, 1.0]]
[controller]
kind = "constant_gain"
mu = 10.0
[trigger]
kind = "mixed"
beta1 = [0.1, 0.3, 0.2]
beta2 = 0.05
omega = { scale = [1.0, 2.0, 6.0], rate = 0.5 }
[initial]
leader = [1.0, -1.0]
q = [[1.3, -0.6], [0.0, -1.0], [1.0, 1.0]]
dq = [[0.0, 0.5], [-0.3, 0.4], [0.0, 0.0]]
"""


def test_from_initial_conditions(tmp_path):
    spec = elgen.load_spec(write_spec(tmp_path, BASE))
    inp = gather_inputs(spec)
    # ‖u_i(0)‖ = 0.5, 1.0, 2.0 and ‖v_i(0)‖ = 0.5, 0.5, 0: k = √3 · max
    assert inp.k_a == pytest.approx(np.sqrt(3) * 2.0) and inp.k_b == pytest.approx(np.sqrt(3) * 0.5)
    assert inp.omega_bar0 == pytest.approx(3.0)                # (1 + 2 + 6)^½
    assert (inp.beta1, inp.beta2) == (0.3, 0.05)               # the largest over followers
    assert inp.delta == pytest.approx(0.01) and inp.sources["k_m"].startswith("declared")
    assert any("per-follower" in n for n in inp.notes)


def test_declared_values_and_boxes(tmp_path):
    spec = elgen.load_spec(write_spec(tmp_path, BASE + "[design]\nk_a = 7.0\nv_box = [[-1, 2], [-3, 0.5]]\n"
                                                     "delta = 0.2\n"))
    inp = gather_inputs(spec)
    assert inp.k_a == 7.0 and inp.k_b == pytest.approx(np.sqrt(3) * np.hypot(2, 3))
    assert inp.delta == 0.2 and "box" in inp.sources["k_b"]


def test_time_trigger_has_no_state_terms(tmp_path):
    text = BASE.replace('kind = "mixed"\nbeta1 = [0.1, 0.3, 0.2]\nbeta2 = 0.05\n', 'kind = "time"\n')
    inp = gather_inputs(elgen.load_spec(write_spec(tmp_path, text)))
    assert (inp.beta1, inp.beta2) == (0.0, 0.0)
    res = elgen.design(elgen.load_spec(write_spec(tmp_path, text)), certifiers=CHAIN_CERTIFIERS)
    assert np.isfinite(res.mu_min) and res.mu_min_certificate.quantities["A4"] == 0.0


def test_state_trigger_has_no_offset(tmp_path):
    text = BASE.replace('kind = "mixed"', 'kind = "state"')
    spec = elgen.load_spec(write_spec(tmp_path, text))
    inp = gather_inputs(spec)
    assert inp.omega_bar0 == 0.0 and inp.beta1 == 0.3
    res = elgen.design(spec, certifiers=CHAIN_CERTIFIERS)
    q = res.mu_min_certificate.quantities
    assert q["A5"] == 0.0 and q["A6"] == 0.0 and np.isfinite(res.mu_min)
    assert res.mu_min_certificate.holds
