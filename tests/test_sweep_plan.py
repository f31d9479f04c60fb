"""Sweep plans: grids, random draws, random digraphs, stable ids, the results store, bad --vary input."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import elgen
from elgen.cli import main
from elgen.errors import SpecError
from elgen.network import Network
from elgen.sweep.plan import RandomGraph, build_plan, parse_vary, random_digraph
from elgen.sweep.store import ResultStore

from conftest import PAPER

SIM2 = PAPER / "sim2_directed.toml"


@pytest.fixture(scope="module")
def spec():
    return elgen.load_spec(SIM2)


def test_grid_is_cartesian_and_ids_stable(spec):
    plan = build_plan(spec, ["controller.mu=2:8:4", "trigger.beta1=[0.1, 0.3]"])
    assert len(plan.points) == 8
    mus = sorted({p.overrides["controller.mu"] for p in plan.points})
    np.testing.assert_allclose(mus, [2, 4, 6, 8])
    again = build_plan(spec, ["controller.mu=2:8:4", "trigger.beta1=[0.1, 0.3]"])
    assert [p.id for p in plan.points] == [p.id for p in again.points]
    assert len({p.id for p in plan.points}) == 8


def test_log_grid():
    axis = parse_vary("trigger.beta1=0.01:1:3:log")
    np.testing.assert_allclose(axis.values, [0.01, 0.1, 1.0])


def test_random_samples_reproducible_and_in_range(spec):
    a = build_plan(spec, samples=5, seed=3, randoms=["initial.q=-1:1", "controller.mu=3:5"])
    b = build_plan(spec, samples=5, seed=3, randoms=["initial.q=-1:1", "controller.mu=3:5"])
    c = build_plan(spec, samples=5, seed=4, randoms=["initial.q=-1:1", "controller.mu=3:5"])
    assert [p.overrides for p in a.points] == [p.overrides for p in b.points]
    assert [p.id for p in a.points] != [p.id for p in c.points]
    for p in a.points:
        q = np.array(p.overrides["initial.q"])
        assert q.shape == (5, 2) and np.all(np.abs(q) <= 1)
        assert 3 <= p.overrides["controller.mu"] <= 5
        s = spec.with_overrides(p.overrides)        # every sample is a valid spec
        np.testing.assert_allclose(s.initial.q, q)


def test_grid_times_samples(spec):
    plan = build_plan(spec, ["controller.mu=2:4:2"], samples=3, randoms=["trigger.beta2=0.1:0.2"])
    assert len(plan.points) == 6


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 30), st.floats(0, 0.5), st.integers(0, 10_000), st.booleans())
def test_random_digraphs_have_a_spanning_tree(n, density, seed, undirected):
    edges = random_digraph(n, RandomGraph(density=density, undirected=undirected), np.random.default_rng(seed))
    net = Network.from_edges(edges, n)          # raises when there is no spanning tree from the leader
    assert net.unreachable_from_leader() == []
    assert net.follower_undirected or not undirected


def test_random_graph_samples_are_valid_specs(spec):
    plan = build_plan(spec, samples=4, graph=RandomGraph(density=0.3))
    for p in plan.points:
        s = spec.with_overrides(p.overrides)
        assert s.network.n == 5


@pytest.mark.parametrize("args, key, fragment", [
    (["--vary", "controller.muu=1:2:3"], "controller.muu", "unknown key"),
    (["--vary", "controller.mu=1:2"], "controller.mu", "LO:HI:N"),
    (["--vary", "controller.mu=1:2:0"], "controller.mu", "positive integer"),
    (["--vary", "controller.mu=a:2:3"], "controller.mu", "LO:HI:N"),
    (["--vary", "controller.mu=-1:2:3"], "controller.mu", "positive"),
    (["--vary", "controller.mu=0:1:3:log"], "controller.mu", "log grid"),
    (["--vary", "nosuch.key=1:2:2"], "nosuch.key", "unknown key"),
    (["--vary", "trigger.beta1=[]"], "trigger.beta1", "empty"),
    (["--vary", "controller.mu"], "controller.mu", "KEY=LO:HI:N"),
    (["--random", "controller.mu=2:1", "--samples", "2"], "controller.mu", "below HI"),
    (["--random", "controller.mu=1:2"], "--samples", "need --samples"),
    (["--random-graph", "2", "--samples", "2"], "--random-graph", "[0, 1]"),
    (["--vary", "controller.mu=8:-1:4"], "controller.mu", "positive"),
    (["--vary", "controller.mu=1:2:3", "--t-end", "0"], "--t-end", "positive"),
    (["--vary", "controller.mu=1:2:3", "--workers", "0"], "--workers", ">= 1"),
    (["--vary", "controller.mu=1:2:3", "--undirected-graph"], "--undirected-graph", "--random-graph"),
    ([], "--vary", "nothing to sweep"),
    (["--vary", "trigger.beta1=[0.1,,0.2]"], "trigger.beta1", "empty item"),
    (["--random", "controller.mu=1:2", "--samples", "2", "--seed", "-1"], "--seed", ">= 0"),
    (["--samples", "3"], "--samples", "identical copies"),
    (["--vary", "controller.mu=1:2:3", "--scheduler", "notanaddress"], "--scheduler", "tcp://HOST:PORT"),
    (["--vary", "controller.mu=1:2:2", "--vary", "controller.mu=3:4:2"], "controller.mu", "twice"),
])
def test_bad_vary_exit_2_names_the_key(tmp_path, capsys, args, key, fragment):
    code = main(["sweep", str(SIM2), "--out", str(tmp_path / "o"), *args])
    err = capsys.readouterr().err
    assert code == 2, err
    assert key in err and fragment in err, err
    assert "Traceback" not in err


def _row(p, status="ok", **kw):
    return {"id": p.id, "index": p.index, **p.values, "run": 1, "attempt": 1, "status": status, "converged": True,
            "events_total": 3, "events_per_agent": [1, 2], "max_position_error": 0.1 + 1e-17 * p.index, **kw}


IDENTITY = {"spec": "sim2_directed", "base": "abc", "options": {}}


def test_store_resume_and_refusal(tmp_path, spec):
    plan = build_plan(spec, ["controller.mu=2:8:4"])
    p0, p1, p2 = plan.points[:3]
    with ResultStore(tmp_path, plan, IDENTITY) as store:
        store.append([_row(p0, max_position_error=0.1 + 2 ** -40)])
        # a crash mid-line: the half line is dropped on reopen and the finished row kept
        with open(store.csv_path, "a") as f:
            f.write(f"{p1.id},1,4.0,o")
    with ResultStore(tmp_path, plan, IDENTITY) as store2:
        assert store2.run == 2
        assert store2.done_ids() == {p0.id}
        store2.append([_row(p1, status="error", converged=False, message="worker lost 4 times")])
        assert store2.done_ids() == {p0.id}            # 'error' rows are retried by a resumed sweep
        store2.append([_row(p1), _row(p2, status="diverged", converged=False)])
        assert store2.done_ids() == {p0.id, p1.id, p2.id}
        df = store2.finalize()
    assert df["id"].tolist() == [p0.id, p1.id, p2.id]        # one row per sample, the last one wins
    assert df.loc[0, "events_per_agent"] == [1, 2] and df.loc[0, "max_position_error"] == 0.1 + 2 ** -40
    assert df["status"].tolist() == ["ok", "ok", "diverged"] and df["converged"].tolist() == [True, True, False]
    assert (tmp_path / "results.csv").read_text().count("\n") == 4      # compacted: header + 3 rows
    assert pd.read_parquet(tmp_path / "results.parquet")["id"].tolist() == df["id"].tolist()
    other = build_plan(spec, ["controller.mu=2:8:5"])
    with pytest.raises(SpecError, match="different sweep.*samples differ"):
        ResultStore(tmp_path, other, IDENTITY).__enter__()
    with pytest.raises(SpecError, match="spec content"):
        ResultStore(tmp_path, plan, {**IDENTITY, "base": "changed"}).__enter__()
    with pytest.raises(SpecError, match="run options"):
        ResultStore(tmp_path, plan, {**IDENTITY, "options": {"t_end": 2.0}}).__enter__()


def test_store_refuses_a_second_writer(tmp_path, spec):
    plan = build_plan(spec, ["controller.mu=2:8:4"])
    with ResultStore(tmp_path, plan, IDENTITY):
        with pytest.raises(SpecError, match="another elgen sweep is writing"):
            ResultStore(tmp_path, plan, IDENTITY).__enter__()
    with ResultStore(tmp_path, plan, IDENTITY):      # released on exit
        pass


def test_every_grid_value_is_checked(spec):
    with pytest.raises(SpecError, match="'controller.mu' to 0, -2: expected a positive"):
        build_plan(spec, ["controller.mu=4:-2:4"])     # the first value is fine, the last is not
    with pytest.raises(SpecError, match="controller.mu"):
        build_plan(spec, samples=2, randoms=["controller.mu=-1:3"])


def test_structures_group_the_builds(spec):
    one = elgen.load_spec(PAPER / "one_link_mixed.toml")
    plan = build_plan(one, ["trigger.kind=[mixed, time]", "trigger.beta=[1, 2]"])
    assert plan.structures() == [{"trigger.kind": "mixed"}, {"trigger.kind": "time"}]
    assert build_plan(spec, ["controller.mu=2:8:4"]).structures() == [{}]
    assert plan.value_columns == ["trigger.kind", "trigger.beta"]


def test_variable_gain_random_graph_needs_undirected():
    one = elgen.load_spec(PAPER / "one_link_mixed.toml")
    with pytest.raises(SpecError, match="undirected-graph"):
        build_plan(one, samples=2, graph=RandomGraph(density=0.2))
    plan = build_plan(one, samples=2, graph=RandomGraph(density=0.2, undirected=True))
    for p in plan.points:
        assert one.with_overrides(p.overrides).network.follower_undirected


def test_api_bad_input_raises_spec_error(tmp_path):
    with pytest.raises(SpecError, match="nosuch"):
        elgen.sweep(SIM2, vary=["nosuch.key=1:2:2"], out=tmp_path)
    with pytest.raises(SpecError, match="t_end"):
        elgen.sweep(SIM2, vary=["controller.mu=1:2:2"], t_end=-1, out=tmp_path)
    assert not (tmp_path / "results.csv").exists()


def test_integer_keys_and_expressions_in_grids(spec):
    """Integer keys stay integers (as with --set), so they can be swept; a constant expression is a
    legal spec value and its table column holds the number."""
    assert parse_vary("simulation.zeno_events=5:10:2").values == (5, 10)
    assert parse_vary("simulation.zeno_events=[5, 10]").values == (5, 10)
    assert parse_vary("controller.mu=1:2:3").values == (1.0, 1.5, 2.0)
    plan = build_plan(spec, ["simulation.zeno_events=[5, 10]", "trigger.beta1=[0.5, pi/6]"])
    assert len(plan.points) == 4
    assert sorted({p.values["trigger.beta1"] for p in plan.points}) == [0.5, pytest.approx(np.pi / 6)]
    assert {p.overrides["trigger.beta1"] for p in plan.points} == {0.5, "pi/6"}
    assert parse_vary("trigger.kind=[mixed, time]").values == ("mixed", "time")
    assert parse_vary('trigger.kind=["mixed", "time"]').values == ("mixed", "time")


def test_mixed_value_types_give_one_column_type(tmp_path, spec):
    """[0.5, mixed]-like columns (numbers beside words) are stored as text, so Parquet can hold them."""
    from elgen.sweep.store import rows_to_frame
    plan = build_plan(spec, ["trigger.beta1=[0.1, 0.2]"])
    with ResultStore(tmp_path, plan, IDENTITY) as st:
        rows = [_row(p) for p in plan.points]
        rows[1]["trigger.beta1"] = "abc"
        df = rows_to_frame([{k: str(v) for k, v in r.items()} for r in rows], st.columns)
        assert df["trigger.beta1"].tolist() == ["0.1", "abc"]
        df.to_parquet(tmp_path / "t.parquet")


def test_digest_ignores_how_the_spec_path_is_spelled(monkeypatch):
    from elgen.sweep.task import spec_payload
    monkeypatch.chdir(PAPER.parent.parent)
    rel = elgen.load_spec("specs/paper/sim2_directed.toml")
    absolute = elgen.load_spec(SIM2.resolve())
    assert spec_payload(rel)["digest"] == spec_payload(absolute)["digest"]
    assert spec_payload(rel)["digest"] != spec_payload(absolute.with_overrides({"controller.mu": 5.0}))["digest"]


class _Future:
    def __init__(self, key, result=None, exc=None):
        self.key, self._result, self._exc = key, result, exc

    def result(self):
        if self._exc is not None:
            raise self._exc
        return self._result

    def release(self):
        pass


def test_lost_or_stopped_samples_are_resubmitted_then_recorded(spec):
    """A sample whose worker was lost (KilledWorker) or stopped mid-run (status 'interrupted') is run
    again up to max_retries times, then recorded as 'error' (which a resumed sweep retries)."""
    from distributed import KilledWorker
    from elgen.sweep.runner import Outcome, _collect
    plan = build_plan(spec, ["controller.mu=[3]"])
    s = plan.points[0]

    class Store:
        run, out = 1, "x"

    for make in (lambda: _Future("k", exc=KilledWorker("t", SimpleNamespace(address="tcp://w"), 0)),
                 lambda: _Future("k", result={"id": s.id, "status": "interrupted"})):
        outcome = Outcome(table=None, out=None, total=1, skipped=0, ran=0, resubmitted=0, elapsed_s=0, workers=1, run=1)
        again = []
        for attempt in (1, 2, 3):
            row = _collect(make(), {"k": (s, attempt, None)}, None, Store, 2, outcome, again.append)
            assert (row is None) == (attempt <= 2)
        assert again == [s, s] and outcome.resubmitted == 2
        assert row["status"] == "error" and row["id"] == s.id and row["attempt"] == 3
    ok = {"id": s.id, "status": "ok"}
    assert _collect(_Future("k", result=ok), {"k": (s, 1, None)}, None, Store, 2, outcome, again.append) is ok
