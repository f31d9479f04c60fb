"""Sweeps with the real simulator on a local Dask cluster: the metrics equal direct runs, the library is
built once per structure, an interrupted sweep resumes with only the missing samples, plots."""
from __future__ import annotations

import importlib
import json

import numpy as np
import pandas as pd
import pytest

import elgen
from elgen.sweep.plan import RandomGraph, build_plan

from conftest import PAPER, run_cli

SIM2 = PAPER / "sim2_directed.toml"
ONE_LINK = PAPER / "one_link_mixed.toml"
runner = importlib.import_module("elgen.sweep.runner")
store_mod = importlib.import_module("elgen.sweep.store")


@pytest.fixture(scope="module")
def sim2():
    return elgen.load_spec(SIM2)


def csv_lines(path) -> dict[str, str]:
    """id -> the raw line of results.csv (raises on a duplicate id)."""
    out: dict[str, str] = {}
    for line in path.read_text().splitlines()[1:]:
        i = line.split(",", 1)[0]
        assert i not in out, f"duplicate row for {i}"
        out[i] = line
    return out


def assert_matches(row, summary: dict) -> None:
    """A results row carries exactly the direct run's metrics."""
    ev = summary["events"]
    assert row["status"] == summary["status"]
    assert bool(row["converged"]) == summary["converged"]
    assert row["events_total"] == ev["total"]
    assert list(row["events_per_agent"]) == ev["per_agent"]
    assert list(row["min_inter_event_time_per_agent"]) == ev["min_inter_event_time"]
    finite = [v for v in ev["min_inter_event_time"] if v is not None]
    assert row["min_inter_event_time"] == min(finite)
    assert row["max_position_error"] == summary["final"]["max_position_error"]
    assert row["max_velocity"] == summary["final"]["max_velocity"]
    assert row["steps"] == summary["steps"]
    assert row["t_final"] == summary["t_final"]


def test_grid_equals_direct_simulate(client, sim2, tmp_path):
    vary = ["trigger.beta1=0.2:0.6:3", "controller.mu=[3, 5]"]
    df = elgen.sweep(sim2, vary=vary, t_end=1.0, out=tmp_path, client=client, plots=False)
    plan = build_plan(sim2, vary)
    assert list(df["id"]) == [p.id for p in plan.points] and df["id"].is_unique
    for p, (_, row) in zip(plan.points, df.iterrows()):
        assert row["trigger.beta1"] == p.overrides["trigger.beta1"]
        assert row["controller.mu"] == p.overrides["controller.mu"]
        assert_matches(row, elgen.simulate(sim2.with_overrides(p.overrides), t_end=1.0).summary)
    # the grid really varies the runs, and the Parquet table is the same as the returned one
    assert df["events_total"].nunique() > 1
    pq = pd.read_parquet(tmp_path / "results.parquet")
    assert pq["events_total"].tolist() == df["events_total"].tolist()
    assert pq["max_position_error"].tolist() == df["max_position_error"].tolist()
    assert [list(v) for v in pq["events_per_agent"]] == [list(v) for v in df["events_per_agent"]]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["recorded"] == 6 and summary["status"] == {"ok": 6}


def test_monte_carlo_with_random_graphs_equals_direct_simulate(client, sim2, tmp_path):
    kw = dict(samples=4, seed=7, random=["initial.q=-1:1", "controller.mu=3:5"])
    df = elgen.sweep(sim2, **kw, graph=RandomGraph(density=0.3), t_end=1.0, out=tmp_path, client=client, plots=False)
    plan = build_plan(sim2, (), 4, 7, kw["random"], RandomGraph(density=0.3))
    stored = {p["id"]: p["overrides"] for p in json.loads((tmp_path / "plan.json").read_text())["points"]}
    assert len(df) == 4 and df["graph_edges"].min() >= 5
    for p, (_, row) in zip(plan.points, df.iterrows()):
        assert row["id"] == p.id and stored[p.id] == p.overrides
        assert row["controller.mu"] == p.overrides["controller.mu"]
        assert row["initial.q (norm)"] == pytest.approx(np.linalg.norm(p.overrides["initial.q"]))
        assert_matches(row, elgen.simulate(sim2.with_overrides(p.overrides), t_end=1.0).summary)
    assert df["events_total"].nunique() > 1


def test_library_built_once_per_structure(client, sim2, tmp_path):
    """A fresh build folder: one worker compiles, the other at most finds it, every later sample of that
    worker process reuses it from memory; one build folder exists."""
    root = tmp_path / "builds"
    df = elgen.sweep(sim2, vary=["trigger.beta2=0.2:0.7:8"], t_end=0.5, out=tmp_path / "sw", client=client,
                     codegen_dir=root, plots=False)
    src = df["build_source"].value_counts().to_dict()
    assert src.get("compiled") == 1, src
    assert src.get("found", 0) <= 1 and src.get("reused", 0) == len(df) - 1 - src.get("found", 0), src
    assert df["build_hash"].nunique() == 1
    assert [p.name for p in root.iterdir() if not p.name.startswith(".")] == [f"sim2_directed-{df['build_hash'][0]}"]
    # a later sweep of the same structure: nothing is compiled
    df2 = elgen.sweep(sim2, vary=["controller.mu=2:6:4"], t_end=0.5, out=tmp_path / "sw2", client=client,
                      codegen_dir=root, plots=False)
    assert "compiled" not in set(df2["build_source"]) and set(df2["build_hash"]) == set(df["build_hash"])


def test_cli_sweep_equals_cli_simulate(client, tmp_path):
    """`elgen sweep` over two structures (trigger kinds) and a gain, against `elgen simulate --json`."""
    out = tmp_path / "sw"
    r = run_cli("sweep", ONE_LINK, "--vary", "trigger.kind=[mixed, time]", "--vary", "trigger.beta=[1.2, 2.4]",
                "--t-end", "2", "--scheduler", client.scheduler.address, "--out", out, "--no-progress")
    assert r.code == 0, r
    assert "4 of 4 samples recorded" in r.out and "status: ok 4" in r.out, r
    df = pd.read_parquet(out / "results.parquet")
    assert df["build_hash"].nunique() == 2 and len(df) == 4
    for i in (0, 3):
        row = df.iloc[i]
        s = run_cli("simulate", ONE_LINK, "--set", f"trigger.kind={row['trigger.kind']}", "--set",
                    f"trigger.beta={float(row['trigger.beta'])!r}", "--t-end", "2", "--json", "--no-plots",
                    "--out", tmp_path / f"run{i}")
        assert s.code == 0, s
        assert_matches(row, json.loads(s.out[: s.out.rindex("}") + 1]))
    for name in ("convergence_map.png", "distributions.png"):
        assert (out / "plots" / name).stat().st_size > 1000


def test_interrupt_then_resume_runs_only_the_missing(client, sim2, tmp_path, monkeypatch):
    """A KeyboardInterrupt after the first recorded rows: SweepInterrupted with the rows kept; the rerun
    runs exactly the others (run 2) and leaves the first rows as they were."""
    vary = ["controller.mu=2:8:4", "trigger.beta1=0.1:0.6:3"]
    original = store_mod.ResultStore.append

    def append_then_interrupt(self, rows):
        original(self, rows)
        raise KeyboardInterrupt

    monkeypatch.setattr(store_mod.ResultStore, "append", append_then_interrupt)
    with pytest.raises(runner.SweepInterrupted) as info:
        elgen.sweep(sim2, vary=vary, t_end=10.0, out=tmp_path, client=client, plots=False)
    monkeypatch.setattr(store_mod.ResultStore, "append", original)
    first = csv_lines(tmp_path / "results.csv")
    assert 1 <= len(first) < 12
    assert info.value.outcome.table["id"].tolist() == list(first)

    df = elgen.sweep(sim2, vary=vary, t_end=10.0, out=tmp_path, client=client, plots=False)
    ids = [p.id for p in build_plan(sim2, vary).points]
    assert df["id"].tolist() == ids
    lines = csv_lines(tmp_path / "results.csv")
    assert list(lines) == ids                                 # one line per sample, in order, nothing lost
    assert set(df.loc[df["run"] == 1, "id"]) == set(first)
    assert set(df.loc[df["run"] == 2, "id"]) == set(ids) - set(first)
    assert all(lines[i] == first[i] for i in first)           # the first run's rows are untouched
    # and a third call has nothing left to do
    df3 = elgen.sweep(sim2, vary=vary, t_end=10.0, out=tmp_path, client=client, plots=False)
    assert df3["run"].max() == 2 and df3["id"].tolist() == ids


def test_plots_and_convergence_map(client, tmp_path):
    """A 2-D grid on the one-link arms: the convergence map is the table's per-cell fraction converged."""
    from elgen.sweep.plots import grid_maps, sweep_plots
    df = elgen.sweep(ONE_LINK, vary=["trigger.beta=[0.5, 2.4]", "controller.alpha=[0.5, 2.0]"], t_end=3.0,
                     overrides={"simulation.consensus_tol": 0.3}, out=tmp_path, client=client)
    assert set(df["converged"]) == {True, False}          # (alpha = 2 converges to 0.3 within 3 s)
    maps = grid_maps(df, "trigger.beta", "controller.alpha")
    for _, row in df.iterrows():
        assert maps["converged"].loc[row["controller.alpha"], row["trigger.beta"]] == float(row["converged"])
        assert maps["events"].loc[row["controller.alpha"], row["trigger.beta"]] == row["events_total"]
    assert (tmp_path / "plots" / "convergence_map.png").stat().st_size > 1000
    one = sweep_plots(df[df["controller.alpha"] == 0.5], ["trigger.beta"], tmp_path / "p1")
    assert [p.name for p in one] == ["metrics_vs_trigger.beta.png", "distributions.png"]


def test_invalid_sample_is_recorded_not_fatal(sim2):
    """A sample whose values the spec rejects gets status 'invalid' with the key in the message."""
    from elgen.sweep.task import run_sample, spec_payload
    row = run_sample(spec_payload(sim2), {"id": "x", "index": 0, "values": {}, "run": 1, "attempt": 1,
                                          "overrides": {"controller.mu": -2.0}}, {"t_end": 0.1})
    assert row["status"] == "invalid" and "controller.mu" in row["message"] and not row["converged"]


def test_constant_expression_values_sweep_end_to_end(client, sim2, tmp_path):
    """`--vary trigger.beta1=[0.5, pi/6]`: both are legal spec values; the table holds their numbers and
    the run equals a direct one with the same value."""
    df = elgen.sweep(sim2, vary=["trigger.beta1=[0.5, pi/6]"], t_end=0.5, out=tmp_path, client=client, plots=False)
    assert df["trigger.beta1"].tolist() == [0.5, pytest.approx(np.pi / 6)]
    assert pd.read_parquet(tmp_path / "results.parquet")["trigger.beta1"].dtype == float
    assert_matches(df.iloc[1], elgen.simulate(sim2.with_overrides({"trigger.beta1": "pi/6"}), t_end=0.5).summary)
