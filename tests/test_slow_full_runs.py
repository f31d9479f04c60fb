"""Slow (``make test-slow``): the full-length paper report against direct 30 s runs, and the benchmark
script end to end (its numbers are printed, never asserted: timings are for `make bench` to report)."""
from __future__ import annotations

import json

import pytest

import elgen
from conftest import PAPER, run_cli
from elgen.report import load_published
from elgen.report.published import TRIGGERS

pytestmark = pytest.mark.slow


def test_full_report_tables_equal_direct_30s_runs(tmp_path):
    r = run_cli("paper", "--quiet", "--out", tmp_path / "rep")
    assert r.code == 0, r
    data = json.loads((tmp_path / "rep" / "report.json").read_text())
    pub = load_published(PAPER / "published.toml")
    rows = data["tables"]["table_events"]["rows"]
    for k, trig in enumerate(TRIGGERS):
        spec = elgen.load_spec(PAPER / f"one_link_{trig}.toml", [f"simulation.step={pub.step!r}"])
        ev = elgen.simulate(spec, method="rk4", t_end=pub.t_end).summary["events"]
        assert data["section_3b"]["rk4"][trig]["events"] == ev
        assert [row[2 + 2 * k] for row in rows[:5]] == ev["per_agent"]
        assert [row[1 + 2 * k] for row in rows[:5]] == pub.events[trig]     # the paper's column beside it
    for name in ("sim1", "sim2", "sim3"):
        assert data["simulations"][name]["long"]["time"] is not None     # consensus within the long run
    assert data["gain_design"]["certified_at_published"] is False        # mu = 4, beta = 0.6 (elgen design)
    assert data["gain_design"]["mu_min"] == pytest.approx(elgen.design(elgen.load_spec(PAPER / "sim2_directed.toml"))
                                                          .mu_min, rel=1e-9)


def test_bench_script_runs_and_writes_its_json(tmp_path):
    from elgen.bench.suite import main
    assert main(["--out", str(tmp_path), "--quick", "--repeat", "1"]) == 0
    r = json.loads((tmp_path / "bench.json").read_text())
    assert r["numpy"]["same_events_as_c"] is True
    assert [s["status"] for s in r["scaling"]] == ["ok"] * len(r["scaling"])
    assert r["urdf"]["max_abs_difference"] < 1e-9 and r["urdf"]["ops_newton_euler"] < r["urdf"]["ops_christoffel"]
    if "skipped" not in r["mujoco"]:
        assert r["mujoco"]["loop"] == "c" and r["mujoco"]["c_and_python_loops_identical"] is True
