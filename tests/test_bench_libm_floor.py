"""The bench's libm floor (elgen/bench/libm_floor.py): the timing program computes the calls it claims (its checksum
against NumPy), and the calls per agent-step are those of the build (a hand count for the two-link arm)."""
from __future__ import annotations

import math

import numpy as np

import elgen
from conftest import PAPER
from elgen.bench import libm_floor


def test_the_timed_program_makes_every_call_it_claims():
    r = libm_floor.sincos_ns(repeat=1, rounds=2)
    assert math.isfinite(r["ns"]) and r["ns"] > 0
    assert r["ns"] == min(v["ns"] for v in r["ranges"].values())
    for x, v in zip(libm_floor.arguments(), r["ranges"].values()):
        want = 2 * float(np.sum(np.sin(x) * np.cos(x)))        # two rounds over the arguments
        assert abs(v["checksum"] - want) <= 1e-9 * abs(want)


def test_calls_per_agent_step_by_hand_and_from_a_build():
    fn = {"rhs": {"libm_calls_per_lane": 3}, "trigger": {"libm_calls_per_lane": 2}}
    assert libm_floor.calls_per_agent_step(fn) == 4 * 3 + 2
    mixed = {"structures": [fn, {"rhs": {"libm_calls_per_lane": 1}, "trigger": {}}]}
    assert libm_floor.calls_per_agent_step(mixed) == 4                     # the cheapest structure
    # Simulation 2's two-link arm without gravity: M and C depend on q2 only -> one sincos per closed-loop
    # evaluation, four per rk4 step; its trigger has no transcendental function
    b = elgen.codegen(elgen.load_spec(PAPER / "sim2_directed.toml"))
    assert libm_floor.calls_per_agent_step(b.meta["fast_path"]["simd"]["functions"]) == 4


def test_floors_and_their_table():
    fleets = [{"n": 1000, "scalar_ns": 100.0, "simd_ns": 80.0}]
    fns = {"rhs": {"libm_calls_per_lane": 1}, "trigger": {"libm_calls_per_lane": 0}}
    r = libm_floor.measure(fleets, {"hand_s": 0.3, "steps": 1000, "agents": 5}, fns, fns, repeat=1)
    ns = r["sincos_ns"]
    assert math.isclose(r["fleets"][0]["floor_ns"], 4 * ns)
    assert math.isclose(r["fleets"][0]["floor_over_scalar"], 4 * ns / 100.0)
    assert math.isclose(r["roofline_floor_s"], 4 * ns * 1e-9 * 5 * 1000)
    assert math.isclose(r["roofline_floor_ratio"], r["roofline_floor_s"] / 0.3)
    text = "\n".join(libm_floor.table(r))
    assert "4 calls per agent-step" in text and "target 0.4" in text and "target 0.7" in text
