"""The driver's fast path (elgen/codegen/specialize.py): the closed loop with the parameters every follower
shares built in gives the general functions' runs bit for bit; other parameter values take the general path."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import elgen
from conftest import PAPER, ROOT
from elgen.codegen.specialize import specialize
from test_fleet_mixed import ADAPTIVE, VARIABLE


def same_run(a, b) -> bool:
    """Bit for bit (the NaN padding of a mixed fleet's shorter agent states compares equal)."""
    eq = lambda u, v: np.array_equal(u, v, equal_nan=True)   # noqa: E731
    return (eq(a.t, b.t) and eq(a.x, b.x) and eq(a.tau, b.tau) and eq(a.events_time, b.events_time)
            and eq(a.events_agent, b.events_agent) and eq(a.x_final, b.x_final))


@pytest.mark.parametrize("name,method,t_end", [
    ("sim1_undirected", "rk4", 4.0), ("sim2_directed", "rk4", 4.0), ("sim3_adaptive", "rk4", 2.0),
    ("sim1_undirected", "dopri5", 8.0), ("sim2_directed", "dopri5", 8.0), ("sim3_adaptive", "dopri5", 4.0),
])
def test_fast_path_gives_the_general_run_bit_for_bit(name, method, t_end):
    spec = elgen.load_spec(PAPER / f"{name}.toml")
    fast = elgen.codegen(spec)
    general = elgen.codegen(spec, specialize=False)
    assert "functions" in fast.meta["fast_path"] and "none" in general.meta["fast_path"]
    a = elgen.simulate(spec, build=fast, method=method, t_end=t_end)
    b = elgen.simulate(spec, build=general, method=method, t_end=t_end)
    assert a.summary["fast_path"] and not b.summary["fast_path"]
    assert len(a.events_time) > 20 and same_run(a, b)


def test_gravity_times_zero_drops_out_and_parameter_arithmetic_is_hoisted():
    spec = elgen.load_spec(PAPER / "sim2_directed.toml")         # two-link arms with g0 = 0
    meta = elgen.codegen(spec).meta["fast_path"]
    rhs = meta["functions"]["elgen_rhs"]
    assert meta["zero_parameters"] == ["g0"] and rhs["fast_instructions"] < rhs["instructions"] and rhs["hoisted"] > 0
    with_gravity = elgen.codegen(spec.with_overrides(["agent.parameters.g0=9.8"])).meta["fast_path"]
    assert with_gravity["zero_parameters"] == []
    assert rhs["fast_instructions"] < with_gravity["functions"]["elgen_rhs"]["fast_instructions"]


def test_time_only_values_are_computed_once_per_instant_and_shared():
    spec = elgen.load_spec(PAPER / "sim2_directed.toml")
    trig = elgen.codegen(spec).meta["fast_path"]["functions"]["elgen_trigger"]
    assert trig["time_shared"] == 1 and trig["time_instructions"] > 0     # ω(t) = 1.8 exp(−0.2 t)
    assert trig["fast_instructions"] <= trig["instructions"] - 4          # (−0.2 t, exp, 1.8 ·, …) left the call


@pytest.mark.parametrize("method", ["rk4", "dopri5"])
@pytest.mark.parametrize("overrides", [
    ["trigger.omega.scale=[1.8, 1.8, 2.5, 2.5, 1.8]"],                  # three sources of ω(t), one shared
    ["trigger.kind=dynamic", "trigger.lambda=1", "trigger.theta=4",
     "trigger.omega.rate=[0.2, 0.3, 0.3, 0.2, 0.2]"],   # ω(t) in the rate of η too
])
def test_shared_time_values_per_follower_bit_for_bit(method, overrides):
    spec = elgen.load_spec(PAPER / "sim2_directed.toml", overrides)
    fast = elgen.codegen(spec)
    a = elgen.simulate(spec, build=fast, method=method, t_end=3.0)
    g = elgen.simulate(spec, build=elgen.codegen(spec, specialize=False), method=method, t_end=3.0)
    assert a.summary["fast_path"] and len(a.events_time) > 20 and same_run(a, g)
    if "trigger.kind=dynamic" in overrides:
        assert fast.meta["fast_path"]["functions"]["elgen_rhs"]["time_shared"] > 0


def test_changed_masses_reuse_the_build_on_its_fast_path():
    spec = elgen.load_spec(PAPER / "sim2_directed.toml")
    b = elgen.codegen(spec)
    heavier = spec.with_overrides(["agent.parameters.m2=2.5", "controller.mu=6"])
    assert elgen.codegen(heavier).folder == b.folder
    a = elgen.simulate(heavier, build=b, t_end=2.0)
    g = elgen.simulate(heavier, build=elgen.codegen(heavier, specialize=False), t_end=2.0)
    assert a.summary["fast_path"] and same_run(a, g)


def test_a_nonzero_value_where_the_build_has_zero_takes_the_general_path():
    spec = elgen.load_spec(PAPER / "sim2_directed.toml")
    built_for_g0_0 = elgen.codegen(spec)
    gravity = spec.with_overrides(["agent.parameters.g0=9.8"])
    a = elgen.simulate(gravity, build=built_for_g0_0, t_end=2.0)
    b = elgen.simulate(gravity, build=elgen.codegen(gravity, specialize=False), t_end=2.0)
    assert not a.summary["fast_path"] and same_run(a, b)
    c = elgen.simulate(gravity, t_end=2.0)                          # its own build: the fast path again
    assert c.summary["fast_path"] and same_run(b, c)


def test_per_follower_parameters_and_gains_on_the_fast_path():
    spec = elgen.load_spec(PAPER / "sim2_directed.toml", ["agent.parameters.m2=[2.0, 2.0, 2.5, 2.0, 3.0]",
                                                          "trigger.beta1=[0.6, 0.5, 0.6, 0.4, 0.6]"])
    a = elgen.simulate(spec, t_end=2.0)
    g = elgen.simulate(spec, build=elgen.codegen(spec, specialize=False), t_end=2.0)
    assert a.summary["fast_path"] and same_run(a, g)


def test_urdf_agent_fast_path_is_bit_identical():
    spec = elgen.load_spec(ROOT / "specs" / "examples" / "ur5e_constant_gain.toml")
    fast = elgen.codegen(spec)
    info = fast.meta["fast_path"]
    a = elgen.simulate(spec, build=fast, t_end=0.3)
    b = elgen.simulate(spec, build=elgen.codegen(spec, specialize=False), t_end=0.3)
    assert a.summary["fast_path"] == ("functions" in info) and same_run(a, b)


@pytest.mark.parametrize("name,overrides,method,t_end", [
    ("mixed_fleet_2dof", [], "rk4", 2.0),
    ("mixed_fleet_2dof", [], "dopri5", 4.0),
    ("mixed_fleet_2dof", VARIABLE, "rk4", 1.0),
    ("mixed_fleet_2dof", ADAPTIVE, "rk4", 1.0),                                  # gravity: g0 stays a runtime input
    ("mixed_fleet_2dof", ["trigger.omega.scale=[1.8, 1.8, 2.5, 1.8, 1.8]"], "rk4", 1.0),   # ω(t) shared in part
])
def test_mixed_fleet_fast_path_per_structure_is_bit_identical(name, overrides, method, t_end):
    spec = elgen.load_spec(ROOT / "specs" / "examples" / f"{name}.toml", overrides)
    fast = elgen.codegen(spec)
    info = fast.meta["fast_path"]
    assert len(info["structures"]) == len(spec.structures) == 2
    a = elgen.simulate(spec, build=fast, method=method, t_end=t_end)
    b = elgen.simulate(spec, build=elgen.codegen(spec, specialize=False), method=method, t_end=t_end)
    assert a.summary["fast_path"] and not b.summary["fast_path"]
    assert len(a.events_time) > 5 and same_run(a, b)


def test_mixed_fleet_group_with_a_nonzero_value_takes_the_general_path():
    spec = elgen.load_spec(ROOT / "specs" / "examples" / "mixed_fleet_2dof.toml")
    b = elgen.codegen(spec)
    zeros = [s["zero_parameters"] for s in b.meta["fast_path"]["structures"]]
    assert all("g0" in z for z in zeros)
    heavy = spec.with_overrides(["followers.2.agent.parameters.g0=9.81"])
    a = elgen.simulate(heavy, build=b, t_end=0.5)
    g = elgen.simulate(heavy, build=elgen.codegen(heavy, specialize=False), t_end=0.5)
    assert not a.summary["fast_path"] and same_run(a, g)


def test_specialize_folds_exactly_and_keeps_the_order_of_operations():
    x, c, d, z = ca.SX.sym("x"), ca.SX.sym("c"), ca.SX.sym("d"), ca.SX.sym("z")
    par = ca.vertcat(c, d, z)
    f = ca.Function("f", [x, par], [(c * x) * d + z * ca.sin(x), x / (c * d) - z * x, c * x - z],
                    ["x", "par"], ["a", "b", "e"])
    sp = specialize(f, {2}, "f_fast")                # z = 0: z sin(x), z x and "- z" drop out
    assert sp.n_fast < sp.n_general and sp.npc == 3 and "sin" not in str(sp.fast)   # c, d, c d hoisted
    rng = np.random.default_rng(3)
    samples = rng.uniform(-10, 10, 500)
    assert any((0.1 * v) * 3 != 0.3 * v for v in samples)        # the check below can tell the two apart
    pc = sp.pc([0.1, 3.0, 0.0], [])
    for v in samples:
        want = [float(r) for r in f(v, [0.1, 3.0, 0.0])]
        got = [float(r) for r in sp.fast(v, pc)]
        assert want == got                           # bit for bit: (0.1 x) 3 is not re-associated to 0.3 x


def test_specialize_takes_out_the_time_only_values():
    x, t, c = ca.SX.sym("x"), ca.SX.sym("t"), ca.SX.sym("c")
    f = ca.Function("f", [x, t, c], [x * x - 1.8 * ca.exp(-(c * t)) + t * x], ["x", "t", "par"], ["f"])
    sp = specialize(f, set(), "f_fast")
    assert sp.ntt == 2 and sp.fast.name_in() == ["x", "tt", "pc"] and "exp" not in str(sp.fast)  # ω(t) and t
    pc = sp.pc([0.2], [])
    for v, tv in np.random.default_rng(5).uniform(-3, 3, (200, 2)):
        tt = sp.tt(tv, pc)
        assert float(sp.fast(v, tt, pc)) == float(f(v, tv, 0.2))
