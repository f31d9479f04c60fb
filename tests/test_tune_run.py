"""elgen tune with the real simulator on a local Dask cluster (short horizons): the front is non-dominated
(brute force over the evaluated points), a rerun with the same seed gives the same front, an interrupted
search resumes without running any point twice, a constraint no point meets is exit 1, Zeno-like
candidates are points with their status, robustness over random initial states."""
from __future__ import annotations

import importlib
import json
import math

import pandas as pd
import pytest

import elgen
from elgen.tune.search import TuneInterrupted

from conftest import PAPER, run_cli

SIM2 = PAPER / "sim2_directed.toml"
store_mod = importlib.import_module("elgen.sweep.store")
# μ from 2 to 20 reaches consensus to 0.02 rad within 60 s for part of the box: a front with finite times
BOX = ["controller.mu=2:20", "trigger.beta1=0.05:1"]
KW = dict(vary=BOX, horizon=60.0, tol=0.02, samples=16, batch=8, seed=3, standing=False)


@pytest.fixture(scope="module")
def reference(client, tmp_path_factory):
    out = tmp_path_factory.mktemp("tune_ref")
    return elgen.tune(SIM2, **KW, out=out, client=client)


def csv_lines(path) -> dict[str, str]:
    out: dict[str, str] = {}
    for line in path.read_text().splitlines()[1:]:
        i = line.split(",", 1)[0]
        assert i not in out, f"duplicate row for {i}"
        out[i] = line
    return out


def batch_rows(out) -> dict[str, str]:
    rows: dict[str, str] = {}
    for f in sorted((out / "batches").glob("b*/results.csv")):
        lines = csv_lines(f)
        assert not set(lines) & set(rows), "a sample id in two batches"
        rows.update(lines)
    return rows


def brute_force_front(points: pd.DataFrame, names, signs) -> list[int]:
    ok = [r for _, r in points.iterrows() if r["status"] == "ok"]
    front = []
    for a in ok:
        va = [float(a[n]) * s for n, s in zip(names, signs)]
        beaten = False
        for b in ok:
            vb = [float(b[n]) * s for n, s in zip(names, signs)]
            if all(x <= y for x, y in zip(vb, va)) and any(x < y for x, y in zip(vb, va)):
                beaten = True
                break
        if not beaten:
            front.append(int(a["candidate"]))
    return front


def test_front_is_non_dominated_by_brute_force(reference):
    pts = reference.points
    assert len(pts) == 16 and pts["candidate"].tolist() == list(range(16))
    assert (pts["status"] == "ok").all()
    assert pts.loc[0, "origin"] == "spec" and pts.loc[0, "controller.mu"] == 4.0   # the spec's own gains first
    finite = pts[pts["consensus_time"].apply(math.isfinite)]
    assert len(finite) >= 3, "the box must give points that reach consensus"
    front = brute_force_front(pts, ["events", "consensus_time"], [1, 1])
    assert sorted(front) == sorted(pts.loc[pts["on_front"], "candidate"].tolist())
    assert len(front) >= 2
    # the files say the same
    f = pd.read_csv(reference.out / "front.csv")
    assert sorted(f["candidate"].tolist()) == sorted(front)
    s = json.loads((reference.out / "summary.json").read_text())
    assert s["complete"] and sorted(r["candidate"] for r in s["front"]) == sorted(front)
    rec = reference.recommended
    assert rec is not None and rec["candidate"] in front and math.isfinite(rec["objectives"]["consensus_time"])
    assert (reference.out / "plots" / "front.png").stat().st_size > 1000
    assert (reference.out / "recommended" / "overview.png").stat().st_size > 1000
    assert json.loads((reference.out / "recommended" / "summary.json").read_text())["events"]["total"] == \
        rec["objectives"]["events"]


def test_objectives_are_those_of_the_run(reference):
    """A point's quantities equal a direct simulation with its gains (events, consensus time, peak input)."""
    from elgen.tune.task import measure
    spec = elgen.load_spec(SIM2).with_overrides({"simulation.consensus_tol": 0.02})
    row = reference.points[reference.points["consensus_time"].apply(math.isfinite)].iloc[0]
    s = spec.with_overrides({"controller.mu": float(row["controller.mu"]), "trigger.beta1": float(row["trigger.beta1"])})
    res = elgen.simulate(s, method="dopri5", t_end=60.0)
    m = measure(res, s)
    assert row["events"] == res.summary["events"]["total"]
    assert row["consensus_time"] == m["consensus_time"] and row["peak_input"] == m["peak_input"]
    assert row["final_error"] == res.summary["final"]["max_position_error"]


def test_same_seed_same_front_other_seed_other_points(reference, client, tmp_path):
    again = elgen.tune(SIM2, **KW, out=tmp_path / "again", client=client, plots=False)
    keys = ["candidate", "controller.mu", "trigger.beta1", "events", "consensus_time", "on_front"]
    assert again.points[keys].equals(reference.points[keys])
    assert (tmp_path / "again" / "front.csv").read_text() == (reference.out / "front.csv").read_text()
    other = elgen.tune(SIM2, **{**KW, "seed": 4}, out=tmp_path / "other", client=client, plots=False)
    assert other.points.loc[1:, "controller.mu"].tolist() != reference.points.loc[1:, "controller.mu"].tolist()


def test_interrupted_search_resumes_without_running_a_point_twice(reference, client, tmp_path, monkeypatch):
    out = tmp_path / "t"
    original = store_mod.ResultStore.append
    calls = {"n": 0}

    def append_then_interrupt(self, rows):
        original(self, rows)
        if rows and "b0001" in str(self.out):       # in the second batch, after its first rows are saved
            calls["n"] += 1
            raise KeyboardInterrupt

    monkeypatch.setattr(store_mod.ResultStore, "append", append_then_interrupt)
    with pytest.raises(TuneInterrupted) as info:
        elgen.tune(SIM2, **KW, out=out, client=client, plots=False)
    monkeypatch.setattr(store_mod.ResultStore, "append", original)
    assert calls["n"] == 1
    assert len(info.value.outcome.points) == 8                    # the first batch was told
    before = batch_rows(out)
    assert 8 < len(before) < 16

    res = elgen.tune(SIM2, **KW, out=out, client=client, plots=False)
    after = batch_rows(out)
    assert len(after) == 16
    assert all(after[i] == line for i, line in before.items())        # the first runs' rows are untouched
    assert res.summary["this_run"]["simulations_ran"] == 16 - len(before)
    assert res.summary["this_run"]["simulations_reused"] == len(before)
    keys = ["candidate", "controller.mu", "trigger.beta1", "events", "consensus_time", "on_front"]
    assert res.points[keys].equals(reference.points[keys])            # as if never interrupted

    # nothing left: a third call runs nothing; a larger --samples continues the same search
    assert elgen.tune(SIM2, **KW, out=out, client=client, plots=False).summary["this_run"]["simulations_ran"] == 0
    more = elgen.tune(SIM2, **{**KW, "samples": 24}, out=out, client=client, plots=False)
    assert more.summary["this_run"]["simulations_ran"] == 8 and len(batch_rows(out)) == 24
    assert more.points.loc[:15, keys[:3]].equals(reference.points[keys[:3]])
    # a different search in that folder is refused
    with pytest.raises(elgen.SpecError, match="different search"):
        elgen.tune(SIM2, **{**KW, "seed": 9}, out=out, client=client, plots=False)


def test_constraint_that_no_point_meets_is_exit_1(client, tmp_path):
    out = tmp_path / "c"
    r = run_cli("tune", SIM2, "--vary", "controller.mu=2:20", "--horizon", "60", "--tol", "0.02", "--samples", "8",
                "--batch", "8", "--constraint", "events<=10", "--no-standing", "--scheduler", client.scheduler.address,
                "--out", out, "--no-progress")
    assert r.code == 1, r
    assert "no recommendation" in r.out and "closest is candidate" in r.out, r
    assert "meets all of: runs ended ok, every objective finite, events <= 10" in r.out, r
    s = json.loads((out / "summary.json").read_text())
    assert s["recommended"] is None and len(s["front"]) >= 1
    assert not (out / "recommended").exists()
    # the same search with a bound some points meet recommends one of those
    r2 = run_cli("tune", SIM2, "--vary", "controller.mu=2:20", "--horizon", "60", "--tol", "0.02", "--samples", "8",
                 "--batch", "8", "--constraint", "events<=3000", "--no-standing", "--scheduler",
                 client.scheduler.address, "--out", tmp_path / "c2", "--no-progress")
    assert r2.code == 0, r2
    rec = json.loads((tmp_path / "c2" / "summary.json").read_text())["recommended"]
    assert rec["objectives"]["events"] <= 3000 and "recommended: candidate" in r2.out


def test_zeno_like_candidates_are_points_with_their_status(client, tmp_path):
    res = elgen.tune(SIM2, vary=["controller.mu=1:100"], horizon=3.0, tol=0.3, samples=8, batch=8, seed=1,
                     standing=False, overrides=["simulation.zeno_min_interval=2e-5"], out=tmp_path, client=client,
                     plots=False)
    pts = res.points
    zeno = pts[pts["status"] == "zeno_suspected"]
    assert len(zeno) >= 1 and len(pts) == 8 and res.complete
    assert not zeno["on_front"].any() and "zeno_min_interval" in zeno["message"].iloc[0]
    assert (pts["status"] == "ok").any()


def test_robust_objectives_over_random_initial_states(client, tmp_path):
    res = elgen.tune(SIM2, vary=["controller.mu=2:20"], horizon=20.0, tol=0.05, samples=4, batch=4, seed=2,
                     standing=False, random=["initial.q=-0.6:0.6"], draws=3, out=tmp_path, client=client, plots=False)
    rows = pd.read_csv(tmp_path / "batches" / "b0000" / "results.csv")
    assert len(rows) == 12 and sorted(rows["draw"].unique()) == [0, 1, 2]
    for _, p in res.points.iterrows():
        mine = rows[rows["candidate"] == p["candidate"]]
        assert len(mine) == 3
        assert p["events"] == mine["events_total"].max()                      # the worst draw
        assert p["final_error"] == mine["max_position_error"].max()
        assert p["peak_input"] == mine["peak_input"].max()
    # the same draws for every candidate: initial states differ between draws, not between candidates
    plan = json.loads((tmp_path / "batches" / "b0000" / "plan.json").read_text())["points"]
    q = [p["overrides"]["initial.q"] for p in plan]
    assert q[0] == q[3] == q[6] and q[0] != q[1]


def test_nsga2_sampler_is_reproducible(client, tmp_path):
    kw = dict(vary=BOX, horizon=10.0, tol=0.05, samples=8, batch=4, seed=5, sampler="nsga2", standing=False,
              client=client, plots=False)
    a = elgen.tune(SIM2, **kw, out=tmp_path / "a")
    b = elgen.tune(SIM2, **kw, out=tmp_path / "b")
    assert len(a.points) == 8 and a.complete
    assert a.points[["controller.mu", "trigger.beta1", "events"]].equals(b.points[["controller.mu", "trigger.beta1",
                                                                                    "events"]])
