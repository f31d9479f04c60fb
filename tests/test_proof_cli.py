"""``elgen check --prove [--budget S]``: the table and JSON of proven bounds, declared [agent.bounds]
checked against the enclosure, bad input (exit 2, no traceback)."""
from __future__ import annotations

import json

import pytest

from conftest import AGENTS, PAPER, run_cli, write_spec


def _two_link(tmp_path, bounds: str = "", extra: str = ""):
    agent = (AGENTS / "two_link.toml").read_text().replace("g0 = 9.8", "g0 = 0.0")
    if bounds:
        agent = agent.replace("[range]", f"[bounds]\n{bounds}\n\n[range]")
    (tmp_path / "agent.toml").write_text(agent + extra)
    return write_spec(tmp_path, 'agent = "agent.toml"\n[network]\nedges = [[1, 0, 1.0], [2, 1, 1.0]]\n')


def test_prove_table_and_json(cli_in):
    r = cli_in("check", PAPER / "sim2_directed.toml", "--prove", "--budget", "20", "--json")
    assert r.code == 0, r
    d = json.loads(r.out)
    p = d["proof"]
    assert p["budget_s"] == 20.0
    for k in ("k_m", "k_M", "k_C", "k_g"):
        b = p["bounds"][k]
        for f in ("estimate", "attained", "proven", "gap", "boxes", "seconds", "status", "method", "peak_mb", "jobs"):
            assert f in b, (k, f)
        assert b["status"] == "converged" and b["gap"] <= 1e-4
    assert p["bounds"]["k_m"]["sense"] == "lower" and p["bounds"]["k_C"]["sense"] == "upper"
    r = cli_in("check", PAPER / "sim2_directed.toml", "--prove", "--budget", "20")
    assert r.code == 0
    assert "proven bounds (validated over the operating range" in r.out
    for col in ("estimate", "attained", "proven", "gap", "boxes", "time [s]", "peak [MB]", "method"):
        assert col in r.out
    assert "k_C proven" in r.out and "trigonometric form" in r.out


def test_prove_in_two_processes(cli_in):
    r = cli_in("check", PAPER / "sim2_directed.toml", "--prove", "--budget", "20", "--jobs", "2", "--json")
    assert r.code == 0, r
    b = json.loads(r.out)["proof"]["bounds"]
    # the two-link arm's searches end before the workers would start (branch_bound.POOL_AFTER boxes)
    assert b["k_M"]["status"] == "converged" and b["k_M"]["jobs"] == 1 and b["k_M"]["peak_mb"] > 0


def test_declared_bounds_against_the_enclosure(tmp_path, cli_in):
    # k_C = 4.9335 is above the attained 4.933472 but below the proven 4.93385: not proven (info, exit 0)
    r = cli_in("check", _two_link(tmp_path, "k_C = 4.9335\nk_M = 20.0"), "--prove", "--budget", "10", "--json")
    assert r.code == 0, r
    d = json.loads(r.out)["proof"]["bounds"]
    assert d["k_C"]["declared_status"] == "not proven" and d["k_M"]["declared_status"] == "proven"
    rows = {x["name"]: x for x in json.loads(r.out)["proof"]["rows"]}
    assert "NOT proven" in rows["k_C proven: ||C(q,dq)|| <= k_C ||dq|| on the box"]["detail"]
    # below the attained value: contradicted, exit 1, the point is named
    r = cli_in("check", _two_link(tmp_path, "k_C = 4.9"), "--prove", "--budget", "10")
    assert r.code == 1
    assert "contradicted" in r.out and "FAILED" in r.out


@pytest.mark.parametrize("args,key", [(("--prove", "--budget", "0"), "--budget"),
                                      (("--prove", "--budget", "-3"), "--budget"),
                                      (("--budget", "5"), "--budget"),
                                      (("--prove", "--jobs", "0"), "--jobs"),
                                      (("--jobs", "2"), "--jobs")])
def test_bad_budget_exit_2(cli_in, args, key):
    r = cli_in("check", PAPER / "sim2_directed.toml", *args)
    assert r.code == 2 and key in r.err and "Traceback" not in r.err


def test_jobs_not_a_number_exit_2():
    r = run_cli("check", PAPER / "sim2_directed.toml", "--prove", "--jobs", "two")
    assert r.code == 2 and "--jobs" in r.err and "Traceback" not in r.err


def test_range_without_bounds_for_a_non_periodic_coordinate_exit_2(tmp_path):
    spec = write_spec(tmp_path, """
[agent]
coordinates = ["x"]
inertia = [["2 + x^2"]]
[network]
edges = [[1, 0, 1.0]]
""")
    r = run_cli("check", spec, "--prove", "--budget", "5")
    assert r.code == 2, r
    assert "agent.range.q" in r.err and "'x'" in r.err and "Traceback" not in r.err
