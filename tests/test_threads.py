"""Threads for large fleets (elgen_driver_threads.c): followers split over threads within each step give the
one-thread runs bit for bit (rk4 and dopri5, with the SIMD form and without); small fleets stay on one thread;
bad thread counts are refused with the option named."""
from __future__ import annotations

import json

import numpy as np
import pytest

import elgen
from conftest import PAPER, ROOT
from test_fast_path import same_run
from test_fleet_mixed import ADAPTIVE


@pytest.fixture
def every_size(monkeypatch):
    """Threads whatever the size (one follower per thread at least): what the crossover would keep on one."""
    monkeypatch.setenv("ELGEN_THREADS_MIN_AGENTS", "1")


def _compare(spec, method, t_end, threads=(2, 3), simd=("off", "auto")):
    b = elgen.codegen(spec)
    ref = elgen.simulate(spec, build=b, method=method, t_end=t_end, simd="off", threads=1)
    assert (ref.events_time > 0).sum() >= 3
    used = set()
    for s in simd:
        for n in threads:
            r = elgen.simulate(spec, build=b, method=method, t_end=t_end, simd=s, threads=n)
            ex = r.summary["execution"]
            assert ex["threads_asked"] == n and same_run(ref, r), ex
            used.add(ex["threads"])
    assert max(used) > 1
    return used


@pytest.mark.parametrize("name,method,t_end", [
    ("sim1_undirected", "rk4", 0.6), ("sim2_directed", "rk4", 0.4), ("sim3_adaptive", "rk4", 0.3),
    ("sim1_undirected", "dopri5", 3.0), ("sim2_directed", "dopri5", 3.0), ("sim3_adaptive", "dopri5", 1.0),
])
def test_threads_give_the_one_thread_run_bit_for_bit(name, method, t_end, every_size):
    _compare(elgen.load_spec(PAPER / f"{name}.toml"), method, t_end)


@pytest.mark.parametrize("method", ["rk4", "dopri5"])
def test_fleet_with_partial_groups_and_sums_in_the_closed_loop(method, every_size):
    """21 followers (SIMD groups of 8, 8, 5 or 4 x 5 + 1 split over the threads), the adaptive loop (its threads
    meet between the stages), constant gain (they do not)."""
    from elgen.bench.fleet import fleet_spec
    spec = fleet_spec(21, "two_link").with_overrides({"simulation.output_step": 0.01})
    _compare(spec, method, 0.15 if method == "rk4" else 0.25)
    if method == "rk4":                  # (dopri5 with threads meeting between stages: Simulation 3 above)
        adaptive = spec.with_overrides({"controller": ADAPTIVE["controller"], "trigger": ADAPTIVE["trigger"]})
        _compare(adaptive, method, 0.1, threads=(3,))


@pytest.mark.parametrize("overrides", [{}, ADAPTIVE])
def test_mixed_fleet(overrides, every_size):
    spec = elgen.load_spec(ROOT / "specs" / "examples" / "mixed_fleet_2dof.toml", overrides)
    _compare(spec, "rk4", 0.3, threads=(2,))


def test_urdf_arm_and_the_link(every_size):
    _compare(elgen.load_spec(ROOT / "specs" / "examples" / "ur5e_constant_gain.toml"), "rk4", 0.1, threads=(2,),
             simd=("off",))           # (five arms: one SIMD group, so threads only one follower at a time)
    lossy = elgen.load_spec(PAPER / "sim2_directed.toml", {"network.link": {"delay": [0.0005, 0.002], "loss": 0.2}})
    _compare(lossy, "dopri5", 1.5, threads=(3,), simd=("off",))


def test_small_fleets_stay_on_one_thread():
    res = elgen.simulate(elgen.load_spec(PAPER / "sim2_directed.toml"), t_end=0.05, threads=2)
    ex = res.summary["execution"]
    assert ex["threads"] == 1 and ex["threads_asked"] == 2 and "threads pay from" in ex["note"]


def test_threads_from_the_environment_and_auto(monkeypatch, every_size):
    from elgen.sim.execution import available_cpus
    monkeypatch.setenv("ELGEN_THREADS", "auto")
    res = elgen.simulate(elgen.load_spec(PAPER / "sim2_directed.toml"), t_end=0.05, simd="off")
    assert res.summary["execution"]["threads_asked"] == available_cpus()
    assert res.summary["execution"]["threads"] == min(available_cpus(), 5)


@pytest.mark.parametrize("value", ["0", "-2", "2.5", "two", ""])
def test_bad_thread_counts_are_refused(cli, tmp_path, value):
    r = cli("simulate", PAPER / "sim2_directed.toml", "--t-end", "0.01", "--threads", value, "--out", tmp_path / "r")
    assert r.code == 2 and "--threads must be a whole number of threads" in r.err and "Traceback" not in r.err, r
    assert not (tmp_path / "r").exists()


def test_bad_environment_values_are_refused(cli, tmp_path, monkeypatch):
    monkeypatch.setenv("ELGEN_THREADS", "0")
    r = cli("simulate", PAPER / "sim2_directed.toml", "--t-end", "0.01", "--out", tmp_path / "r")
    assert r.code == 2 and "$ELGEN_THREADS must be" in r.err and "Traceback" not in r.err, r
    monkeypatch.delenv("ELGEN_THREADS")
    monkeypatch.setenv("ELGEN_THREADS_MIN_AGENTS", "none")
    r = cli("simulate", PAPER / "sim2_directed.toml", "--t-end", "0.01", "--out", tmp_path / "r")
    assert r.code == 2 and "$ELGEN_THREADS_MIN_AGENTS must be" in r.err, r


def test_cli_threads_and_simd_in_the_summary(cli, tmp_path):
    out = tmp_path / "run"
    r = cli("simulate", PAPER / "sim2_directed.toml", "--t-end", "0.05", "--threads", "2", "--simd", "off",
            "--no-plots", "--out", out)
    assert r.code == 0, r
    ex = json.loads((out / "summary.json").read_text())["execution"]
    assert ex["form"] == "fast" and ex["simd_asked"] == "off" and ex["threads_asked"] == 2 and ex["threads"] == 1
    assert "executed with the scalar fast path on 1 thread" in r.out


def test_python_api_refuses_a_bad_count():
    with pytest.raises(elgen.SpecError, match="threads must be a whole number"):
        elgen.simulate(elgen.load_spec(PAPER / "sim2_directed.toml"), t_end=0.01, threads=0)
    with pytest.raises(elgen.SpecError, match="simd must be one of"):
        elgen.simulate(elgen.load_spec(PAPER / "sim2_directed.toml"), t_end=0.01, simd="sse")
    assert np.isfinite(elgen.simulate(elgen.load_spec(PAPER / "sim2_directed.toml"), t_end=0.01,
                                      threads="3").x_final).all()


def test_saturation_with_the_simd_form_and_threads(every_size):
    """[simulation] saturate: the clamp after each hold, the peaks and the time saturated are the same whatever
    executes the run."""
    spec = elgen.load_spec(PAPER / "sim2_directed.toml", {"simulation.saturate": True, "agent.tau_max": [5.0, 3.0]})
    b = elgen.codegen(spec)
    ref = elgen.simulate(spec, build=b, t_end=0.6, simd="off")
    assert ref.summary["saturation"]["events_saturated"] >= 1
    for simd, threads in (("auto", 1), ("off", 3), ("auto", 2)):
        r = elgen.simulate(spec, build=b, t_end=0.6, simd=simd, threads=threads)
        assert same_run(ref, r) and r.summary["saturation"] == ref.summary["saturation"]
        assert r.summary["peak_input"] == ref.summary["peak_input"]
        assert np.array_equal(r.events_saturated, ref.events_saturated)
