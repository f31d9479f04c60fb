"""``elgen paper --quick``: the report's tables against direct ``elgen.simulate`` runs, the published values
against the paper's tables, bad input, failed runs and partial results."""
from __future__ import annotations

import json
import math
import os
import shutil
from pathlib import Path

import pytest

import elgen
from conftest import PAPER, CLIResult, run_cli
from elgen.report import build as report_build
from elgen.report import load_published
from elgen.report.published import TRIGGERS

QUICK = 3.0

# Copied by hand from the paper's LaTeX (Section III-B), independently of specs/paper/published.toml.
PAPER_TABLE_II = {"state": [259, 184, 575, 94, 438], "time": [5581, 8106, 2251, 7365, 3845],
                  "mixed": [74, 63, 168, 101, 200]}
PAPER_TOTALS = {"state": 1550, "time": 27148, "mixed": 606}
PAPER_TABLE_III = {"state": [0.00005] * 5, "time": [0.00005] * 5, "mixed": [0.0388, 0.0235, 0.0010, 0.0037, 0.0006]}
PAPER_TABLE_IV = {"state": [0.6736, 0.3042, 0.4722, 1.3219, 0.0798],
                  "time": [29.8177, 29.6469, 29.8398, 29.6458, 29.9830],
                  "mixed": [18.0246, 2.3991, 14.0583, 1.3182, 15.435]}


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """One quick report per test session, shared by the xdist workers (built under a file lock)."""
    from filelock import FileLock
    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent
    out, log = base / "paper_quick_report", base / "paper_quick_report.cli.json"
    with FileLock(str(base / "paper_quick_report.lock")):
        if not log.is_file():
            r = run_cli("paper", "--quick", "--quiet", "--out", out)
            log.write_text(json.dumps({"code": r.code, "out": r.out, "err": r.err}))
    r = CLIResult(**json.loads(log.read_text()))
    assert r.code == 0, r
    return out, json.loads((out / "report.json").read_text()), (out / "report.md").read_text(), r


@pytest.fixture(scope="module")
def direct():
    """Direct runs of the Section III-B specs at the quick horizon (rk4 at the published step, dopri5)."""
    step = load_published(PAPER / "published.toml").step
    out = {}
    for trig in TRIGGERS:
        spec = elgen.load_spec(PAPER / f"one_link_{trig}.toml")
        out[(trig, "rk4")] = elgen.simulate(spec.with_overrides({"simulation.step": step}), method="rk4", t_end=QUICK)
        out[(trig, "dopri5")] = elgen.simulate(spec, method="dopri5", t_end=QUICK)
    return out


def test_published_values_are_the_papers():
    pub = load_published(PAPER / "published.toml")
    assert pub.events == PAPER_TABLE_II and pub.events_total == PAPER_TOTALS
    assert pub.min_inter_event_time == PAPER_TABLE_III and pub.t_delta == PAPER_TABLE_IV
    assert (pub.step, pub.t_end, pub.agents) == (5e-5, 30.0, 5)
    assert pub.sim2_gains == {"mu": 4.0, "beta1": 0.6, "beta2": 0.6}
    # Simulation 2's spec uses the published gains
    spec = elgen.load_spec(PAPER / "sim2_directed.toml")
    assert spec.controller.mu == 4.0 and set(spec.trigger.beta1) == {0.6} and set(spec.trigger.beta2) == {0.6}


def test_report_shows_the_published_values(report):
    _, data, md, _ = report
    assert data["published"]["events"] == PAPER_TABLE_II
    rows = data["tables"]["table_events"]["rows"]
    assert rows[-1][:2] == ["total", 1550] and rows[-1][3] == 27148 and rows[-1][5] == 606
    assert [r[1] for r in data["tables"]["table_t_delta"]["rows"]] == PAPER_TABLE_IV["state"]
    assert "| 3 | 575 |" in md and "| 5 | 5e-05 |" in md


@pytest.mark.parametrize("method", ["rk4", "dopri5"])
def test_section_3b_tables_match_direct_runs(report, direct, method):
    _, data, md, _ = report
    if method == "rk4":
        tabs = {m: data["tables"][f"table_{m}"] for m in ("events", "min_inter_event_time", "t_delta")}
        col = {trig: 2 + 2 * k for k, trig in enumerate(TRIGGERS)}      # the elgen columns
    else:
        tabs = {m: data["tables"][f"methods_{m}"] for m in ("events", "min_inter_event_time", "t_delta")}
        col = {trig: 2 + 2 * k for k, trig in enumerate(TRIGGERS)}      # the dopri5 columns
    for trig in TRIGGERS:
        ev = direct[(trig, method)].summary["events"]
        assert data["section_3b"][method][trig]["events"] == ev
        assert [r[col[trig]] for r in tabs["events"]["rows"][:5]] == ev["per_agent"]
        total_row = next(r for r in tabs["events"]["rows"] if r[0] == "total")
        assert total_row[col[trig]] == ev["total"]
        assert [r[col[trig]] for r in tabs["min_inter_event_time"]["rows"][:5]] == ev["min_inter_event_time"]
        assert [r[col[trig]] for r in tabs["t_delta"]["rows"][:5]] == ev["t_delta"]
    if method == "rk4":   # the Markdown shows the same numbers
        ev = {trig: direct[(trig, "rk4")].summary["events"] for trig in TRIGGERS}
        assert (f"| total | 1550 | {ev['state']['total']} | 27148 | {ev['time']['total']} | 606 | "
                f"{ev['mixed']['total']} |") in md


def test_section_3b_table_matches_the_simulate_command(report, tmp_path):
    """The same numbers from `elgen simulate --json` (the spec's own step is the paper's)."""
    _, data, _, _ = report
    for trig, method in (("mixed", "rk4"), ("time", "dopri5")):
        r = run_cli("simulate", PAPER / f"one_link_{trig}.toml", "--t-end", QUICK, "--method", method, "--json",
                    "--no-plots", "--out", tmp_path / f"{trig}_{method}")
        assert r.code == 0, r
        assert json.JSONDecoder().raw_decode(r.out)[0]["events"] == data["section_3b"][method][trig]["events"]


def test_dopri5_state_trigger_zeno_finding(report, direct):
    _, data, md, _ = report
    d = direct[("state", "dopri5")].summary
    assert d["status"] == "zeno_suspected"
    z = data["section_3b"]["zeno"]
    assert z["agent"] == d["status_agent"] and z["time"] == d["status_time"]
    # at a zero-crossing of that agent's velocity in the rk4 run, where rk4 has its dense burst
    assert abs(z["reference_crossing"] - z["time"]) < 1e-3
    assert z["reference_t_delta"] == pytest.approx(z["time"], abs=1e-3)
    assert f"stops `zeno_suspected` at t = {z['time']:.6g} s" in md


def test_dense_triggering_at_zero_crossings(report, direct):
    _, data, _, _ = report
    dense = data["section_3b"]["dense_triggering"]
    res = direct[("state", "rk4")]
    for a, steps in zip(dense["agents"], res.event_steps()):
        n_burst_events = sum(b["events"] for b in a["bursts"])
        assert n_burst_events == a["burst_events"]
        if a["bursts"]:
            assert a["max_distance_to_crossing"] < 2e-3
    # Δ_i = h exactly where there is a burst
    for a, dmin in zip(dense["agents"], res.summary["events"]["min_inter_event_time"]):
        assert bool(a["bursts"]) == math.isclose(dmin, 5e-5, rel_tol=1e-9)


def test_simulations_match_direct_runs(report):
    _, data, md, _ = report
    for sim, file in (("sim1", "sim1_undirected.toml"), ("sim3", "sim3_adaptive.toml")):
        res = elgen.simulate(elgen.load_spec(PAPER / file), t_end=QUICK)
        s = data["simulations"][sim]["summary"]
        assert s["events"] == res.summary["events"]
        row = next(r for r in data["tables"]["simulations"]["rows"] if r[0] == sim)
        assert row[3] == res.summary["events"]["total"]
        assert data["simulations"][sim]["long"]["t_final"] == pytest.approx(2 * QUICK)
    out = report[0]
    for sim in ("sim1", "sim2", "sim3"):
        assert (out / data["simulations"][sim]["figure"]).stat().st_size > 10_000
        assert f"]({data['simulations'][sim]['figure']})" in md


def test_sensitivity_row_matches_direct_run(report):
    _, data, _, _ = report
    row = next(r for r in data["sensitivity"]["rows"] if r["variation"] == "alpha=0.1,m=2")
    spec = elgen.load_spec(PAPER / "one_link_time.toml", {"controller.alpha": 0.1, "agent.parameters.m": 2.0})
    res = elgen.simulate(spec, t_end=QUICK)
    assert row["triggers"]["time"]["total"] == res.summary["events"]["total"]
    assert row["inertia"] == pytest.approx(2.0 * 0.5 ** 2 + 0.05)     # m l² + J of specs/agents/one_link.toml
    base = next(r for r in data["sensitivity"]["rows"] if r["variation"] == "chosen")
    assert base["triggers"]["mixed"]["total"] == data["section_3b"]["rk4"]["mixed"]["events"]["total"]


def test_gain_design_section(report):
    _, data, md, _ = report
    g = data["gain_design"]
    d = elgen.design(elgen.load_spec(PAPER / "sim2_directed.toml"))
    assert g["mu_min"] == pytest.approx(d.mu_min, rel=1e-9)
    assert g["certified_at_published"] is False and g["ratio_mu_min"] == pytest.approx(d.mu_min / 4.0)
    assert g["mu6_published_betas"] > g["mu_min"] > 4.0
    assert "do **not** lie in the certified set" in md


def test_verification_section_matches_elgen_verify(report):
    out, data, md, _ = report
    ver = data["verification"]
    assert set(ver) == {"one_link_state_rk4", "one_link_time_rk4", "one_link_mixed_rk4", "sim1", "sim2", "sim3"}
    assert ver["sim1"]["ok"] and ver["sim3"]["ok"] and not ver["sim2"]["ok"]
    direct = elgen.verify(out / ver["sim2"]["run"], search=False).to_dict()
    along = [c for c in ver["sim2"]["claims"] if c["where"] == "trajectory"]
    assert [(c["claim"], c["holds"], c["margin"]) for c in along] == \
        [(c["claim"], c["holds"], c["margin"]) for c in direct["claims"]]
    assert not next(c for c in along if c["claim"] == "v_positive_definite")["holds"]
    assert (out / ver["sim2"]["plots"][0]).is_file()
    assert "**sim2** (constant_gain / mixed trigger" in md and "**fails**: v_positive_definite" in md
    f = next(x for x in data["differences"] if x["topic"] == "sim2: proof's claims")
    assert ["v_positive_definite", "trajectory"] in f["numbers"]["failing"]


def test_differences_are_computed_from_the_numbers(report):
    _, data, md, _ = report
    f = {x["topic"]: x for x in data["differences"]}
    tdtf = f["Table II, TDTF total"]
    total = data["section_3b"]["rk4"]["time"]["events"]["total"]
    assert tdtf["numbers"]["elgen_total"] == total and tdtf["numbers"]["ratio"] == pytest.approx(total / 27148)
    sens = [r["triggers"]["time"]["total"] for r in data["sensitivity"]["rows"]]
    assert tdtf["numbers"]["sensitivity_range"] == [min(sens), max(sens)]
    assert f"{total / 27148:.3g} × the paper's events" in md
    assert "Integration method, SDTF" in f and "Simulation 2 gains" in f


def test_report_folder_is_complete_and_atomic(report):
    out, data, md, r = report
    assert not data["failures"] and data["quick"] is True
    assert not list(out.parent.glob(f".{out.name}.tmp-*")) and not (out.parent / f"{out.name}.partial").exists()
    for trig in TRIGGERS:
        for method in ("rk4", "dopri5"):
            assert (out / data["section_3b"]["figures"][f"{trig}_{method}"]).stat().st_size > 10_000
            assert (out / "runs" / f"one_link_{trig}_{method}" / "summary.json").is_file()
    assert "Table II (ta:event_numbers)" in r.out and "report:" in r.out


# -- bad input and failures -------------------------------------------------------------------------------
def _specs_copy(tmp_path: Path) -> Path:
    d = tmp_path / "specs" / "paper"
    shutil.copytree(PAPER, d)
    shutil.copytree(PAPER.parent / "agents", tmp_path / "specs" / "agents")
    return d


@pytest.mark.parametrize("edit, key", [
    (lambda s: s.replace("mixed = [74, 63, 168, 101, 200]", "mixed = [74, 63, 168, 101]"), "section_3b.events.mixed"),
    (lambda s: s.replace("time  = 27148", "time  = 27000"), "section_3b.events_total.time"),
    (lambda s: s.replace("mu = 4.0", "mu = -4.0"), "simulation_2.mu"),
    (lambda s: s.replace("[section_3b.t_delta]", "[section_3b.tdelta]"), "section_3b.t_delta"),
    (lambda s: s + "\n[oops\n", None),
    (lambda s: s.replace("t_end = 30.0", "t_end = 30.0\nt_ned = 30.0"), "section_3b.t_ned"),   # unknown keys
    (lambda s: s.replace("beta2 = 0.6", "beta2 = 0.6\nbeta3 = 0.6"), "simulation_2.beta3"),
    (lambda s: s + "\n[simulation_3]\nmu = 1.0\n", "simulation_3"),
    (lambda s: s.replace("mixed = 606", "mixed = 606\nall = 29304"), "section_3b.events_total.all"),
    (lambda s: s.replace("state = [259,", "state = [259.5,"), "section_3b.events.state[0]"),
    (lambda s: s.replace("state = [0.6736,", "state = [0.0,"), "section_3b.t_delta.state[0]"),
    (lambda s: s.replace("agents = 5", "agents = true"), "section_3b.agents"),
])
def test_bad_published_file(tmp_path, edit, key):
    d = _specs_copy(tmp_path)
    f = d / "published.toml"
    f.write_text(edit(f.read_text()))
    with pytest.raises(elgen.SpecError) as exc:
        load_published(f)
    if key:
        assert exc.value.key == key
    r = run_cli("paper", "--quick", "--quiet", "--specs", d, "--out", tmp_path / "rep")
    assert r.code == 2, r
    assert "published.toml" in r.err and "Traceback" not in r.err
    assert not (tmp_path / "rep").exists()


def test_bad_spec_and_out_are_refused(tmp_path):
    d = _specs_copy(tmp_path)
    (d / "sim3_adaptive.toml").write_text((d / "sim3_adaptive.toml").read_text().replace("gamma = 0.6", "gama = 0.6"))
    r = run_cli("paper", "--quick", "--specs", d, "--out", tmp_path / "rep")
    assert r.code == 2 and "sim3_adaptive.toml" in r.err and "trigger.gamma" in r.err, r
    other = tmp_path / "mine"
    other.mkdir()
    (other / "notes.txt").write_text("keep me")
    r = run_cli("paper", "--quick", "--out", other)
    assert r.code == 2 and "not an elgen paper report" in r.err, r
    assert (other / "notes.txt").read_text() == "keep me"
    r = run_cli("paper", "--quick", "--specs", tmp_path / "nowhere", "--out", tmp_path / "rep")
    assert r.code == 2 and "not found" in r.err, r


def test_failed_runs_are_reported_and_the_report_is_still_written(tmp_path, monkeypatch):
    """No C compiler: every simulation fails, the gain design (no codegen) still runs; exit 3."""
    monkeypatch.setenv("CC", "elgen-no-such-compiler")
    out = tmp_path / "rep"
    r = run_cli("paper", "--quick", "--quiet", "--out", out, "--codegen-dir", tmp_path / "cg")
    assert r.code == 3, r
    data = json.loads((out / "report.json").read_text())
    assert len(data["failures"]) == len(data["experiments"]) > 0
    assert all("not found" in f["error"] for f in data["failures"])
    md = (out / "report.md").read_text()
    assert "## Failed runs" in md and "| total | 1550 | – |" in md
    assert data["gain_design"]["mu_min"] > 4.0
    assert "failed" in r.err and "Traceback" not in r.err


def test_interrupted_build_keeps_partial_results(tmp_path, monkeypatch):
    """A build that stops half-way leaves <out>.partial with what it wrote and error.txt, never <out>."""
    monkeypatch.setattr(report_build, "section_3b_experiments", lambda *a: [])
    monkeypatch.setattr(report_build, "simulation_experiments", lambda *a: [])
    monkeypatch.setattr(report_build, "sensitivity_experiments", lambda *a: [])

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(report_build, "sim2_gain_design", boom)
    out = tmp_path / "rep"
    with pytest.raises(KeyboardInterrupt):
        report_build.build_report(out, quick=True)
    assert not out.exists()
    partial = tmp_path / "rep.partial"
    assert (partial / "error.txt").is_file() and (partial / "runs").is_dir()
    assert not list(tmp_path.glob(".rep.tmp-*"))


# -- review findings: --out that cannot be created, published vs specs, what --out may replace -------------
@pytest.mark.parametrize("out", ["/dev/null/x", "/proc/nonexist/x"])
def test_out_that_cannot_be_created_is_bad_input(out):
    r = run_cli("paper", "--quick", "--quiet", "--out", out)
    assert r.code == 2, r
    assert "command line" in r.err and "'--out'" in r.err and out in r.err, r
    assert "internal error" not in r.err and "Traceback" not in r.err


def test_specs_folder_not_found_names_the_option(tmp_path):
    with pytest.raises(elgen.SpecError) as exc:
        report_build.build_report(tmp_path / "rep", quick=True, specs_dir=tmp_path / "nowhere")
    assert exc.value.key == "--specs" and exc.value.file == "command line"
    assert not (tmp_path / "rep").exists()


def _with_agents(text: str, agents: int) -> str:
    """published.toml with every per-agent list cut or padded (repeating its last value) to ``agents``
    values, the totals and ``agents`` adjusted: consistent in itself, not with the 5-follower specs."""
    import re

    def fix(m):
        vals = [v.strip() for v in m.group(2).split(",")]
        vals = (vals + [vals[-1]] * agents)[:agents]
        return f"{m.group(1)}[{', '.join(vals)}]"

    text = re.sub(r"^(\w+\s*=\s*)\[([^\]]*)\]", fix, text, flags=re.M)
    events = {m.group(1): sum(int(v) for v in m.group(2).split(","))
              for m in re.finditer(r"^(\w+)\s*=\s*\[([^\]]*)\]", text.split("[section_3b.events_total]")[0]
                                   .split("[section_3b.events]")[1], flags=re.M)}
    for trig, total in events.items():
        text = re.sub(rf"^({trig}\s*=\s*)\d+[ \t]*$", rf"\g<1>{total}", text, count=1, flags=re.M)
    return text.replace("agents = 5", f"agents = {agents}")


@pytest.mark.parametrize("agents", [6, 4])
def test_published_agents_must_match_the_specs(tmp_path, agents):
    d = _specs_copy(tmp_path)
    f = d / "published.toml"
    f.write_text(_with_agents(f.read_text(), agents))
    assert load_published(f).agents == agents                 # the file is consistent in itself
    with pytest.raises(elgen.SpecError) as exc:
        report_build._check_inputs(d, tmp_path / "rep")
    assert exc.value.key == "section_3b.agents" and exc.value.file == str(f)
    assert "one_link_state.toml" in str(exc.value) and "5 followers" in str(exc.value)
    r = run_cli("paper", "--quick", "--quiet", "--specs", d, "--out", tmp_path / "rep")
    assert r.code == 2 and "section_3b.agents" in r.err and "internal error" not in r.err, r
    assert not (tmp_path / "rep").exists() and not list(tmp_path.glob(".rep.tmp-*"))


@pytest.mark.parametrize("content", [
    {"report.md": "my notes"},                                           # a report.md, but no report.json
    {"report.md": "x", "report.json": "not json"},
    {"report.json": json.dumps({"command": "make report"})},
    {"report.json": json.dumps(["elgen paper"])},
])
def test_out_with_a_foreign_report_is_refused(tmp_path, content):
    other = tmp_path / "mine"
    other.mkdir()
    for name, text in content.items():
        (other / name).write_text(text)
    with pytest.raises(elgen.SpecError) as exc:
        report_build._check_inputs(PAPER, other)
    assert exc.value.key == "--out" and str(other) in str(exc.value)
    assert "not an elgen paper report" in str(exc.value)
    r = run_cli("paper", "--quick", "--quiet", "--out", other)
    assert r.code == 2 and "not an elgen paper report" in r.err and str(other) in r.err, r
    assert sorted(p.name for p in other.iterdir()) == sorted(content)
    assert all((other / n).read_text() == t for n, t in content.items())


@pytest.mark.parametrize("command", ["elgen paper", "elgen paper --quick"])
def test_out_with_a_previous_report_is_accepted(tmp_path, command):
    prev = tmp_path / "rep"
    prev.mkdir()
    (prev / "report.json").write_text(json.dumps({"command": command}))
    (prev / "report.md").write_text("old")
    assert report_build._check_inputs(PAPER, prev).agents == 5
    empty = tmp_path / "empty"
    empty.mkdir()
    assert report_build._check_inputs(PAPER, empty).agents == 5
