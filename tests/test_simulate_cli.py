"""`elgen simulate` / `elgen codegen`: run folders, summary schema, guards, exit codes, bad input."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest

import elgen
from conftest import PAPER, run_cli

SUMMARY_KEYS = {"spec", "controller", "trigger", "method", "step", "t_end", "n_agents", "dof", "events", "final",
                "status", "converged", "steps", "wall_time_s", "build_time_s", "elgen_version"}


def test_simulate_writes_run_folder(tmp_path):
    out = tmp_path / "run"
    r = run_cli("simulate", PAPER / "sim1_undirected.toml", "--t-end", "3", "--out", out)
    assert r.code == 0, r
    assert f"results in {out}" in r.out
    for name in ("summary.json", "trajectory.npz", "events.csv", "spec.json", "overview.png"):
        assert (out / name).is_file(), name
    assert sorted(p.name for p in out.glob("*.png")) == ["overview.png"]      # --plots all: the others
    s = json.loads((out / "summary.json").read_text())
    assert SUMMARY_KEYS <= set(s)
    assert set(s["events"]) >= {"per_agent", "total", "min_inter_event_time", "t_delta"}
    assert set(s["final"]) == {"max_position_error", "max_velocity"}
    assert s["status"] == "ok" and s["method"] == "rk4" and s["step"] == 5e-5 and s["t_end"] == 3.0
    assert s["n_agents"] == 5 and s["dof"] == 2 and s["steps"] == 60000

    # events.csv, trajectory.npz and the summary agree, and the metrics follow the paper's definitions
    with open(out / "events.csv") as fh:
        rows = list(csv.DictReader(fh))
    z = np.load(out / "trajectory.npz")
    assert len(rows) == len(z["events_time"])
    h = 5e-5
    for i in range(1, 6):
        times = np.array(sorted(float(r["time"]) for r in rows if int(r["agent"]) == i))
        assert times[0] == 0.0
        grouped = z["event_times"][z["event_offsets"][i - 1]:z["event_offsets"][i]]
        assert np.array_equal(times, grouped)
        assert s["events"]["per_agent"][i - 1] == len(times) - 1
        d = np.diff(np.round(times / h).astype(int))                # rk4: event times on the step grid
        assert np.allclose(times / h, np.round(times / h), atol=1e-6)
        assert s["events"]["min_inter_event_time"][i - 1] == pytest.approx(d.min() * h, rel=1e-12)
        k = int(np.argmax(d == d.min()))
        assert s["events"]["t_delta"][i - 1] == pytest.approx(times[k], abs=1e-12)
    assert s["events"]["total"] == sum(s["events"]["per_agent"])
    assert z["q"].shape == (len(z["t"]), 5, 2) and z["mu"].shape == (len(z["t"]), 5)
    assert z["t"][0] == 0.0 and z["t"][-1] == 3.0
    x_final = z["x_final"]
    assert s["final"]["max_position_error"] == pytest.approx(np.linalg.norm(x_final[:, :2] - z["q0"], axis=1).max())
    assert s["final"]["max_velocity"] == pytest.approx(np.linalg.norm(x_final[:, 2:4], axis=1).max())


def test_result_load_roundtrip_and_spec(tmp_path):
    spec = elgen.load_spec(PAPER / "sim3_adaptive.toml", ["simulation.t_end=0.5"])
    res = elgen.simulate(spec)
    folder = res.save(tmp_path / "r", plots=False)
    back = elgen.SimResult.load(folder)
    for name in ("t", "x", "tau", "memory", "events_time", "events_agent", "events_step", "x_final"):
        assert np.array_equal(getattr(back, name), getattr(res, name)), name
    assert back.summary["events"] == json.loads(json.dumps(res.summary["events"]))
    assert back.theta_hat.shape == (len(res.t), 5, 5) and back.mu is None
    again = back.spec()
    assert again.controller.kind == "adaptive" and np.allclose(again.Lambda, spec.Lambda)
    assert np.allclose(again.initial.q, spec.initial.q)


def test_save_replaces_folder_atomically(tmp_path):
    spec = elgen.load_spec(PAPER / "sim2_directed.toml", ["simulation.t_end=0.2"])
    res = elgen.simulate(spec)
    target = tmp_path / "run"
    res.save(target, plots=False)
    (target / "stale.txt").write_text("old")
    res.save(target, plots=False)
    assert not (target / "stale.txt").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["run"]         # no temporary folders left behind


def test_unstable_spec_diverges_with_exit_3_and_partial_results(tmp_path):
    """A one-link arm with negative inertia (J = -0.3, so m l^2 + J < 0): the loop is unstable."""
    out = tmp_path / "run"
    r = run_cli("simulate", PAPER / "one_link_mixed.toml", "--set", "agent.parameters.J=-0.3", "--out", out,
                "--no-plots")
    assert r.code == 3, r
    assert "diverged" in r.err and "partial results saved" in r.err
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "diverged" and not s["converged"]
    assert 0 < s["t_final"] < 30.0
    z = np.load(out / "trajectory.npz")
    assert z["t"][-1] == pytest.approx(s["t_final"]) and len(z["t"]) > 10
    assert np.all(np.isfinite(z["x"]))                               # the last good state is kept


@pytest.mark.parametrize("method", ["rk4", "dopri5"])
def test_fast_decaying_time_trigger_reports_zeno(tmp_path, method):
    """kappa e^{-eps t} with eps = 50: the offset vanishes, the time trigger fires ever more densely."""
    out = tmp_path / "run"
    r = run_cli("simulate", PAPER / "one_link_time.toml", "--set", "trigger.omega.rate=50", "--method", method,
                "--out", out, "--no-plots", timeout=120)
    assert r.code == 3, r
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "zeno_suspected"
    assert "dense triggering" in s["message"] or "below zeno_min_interval" in s["message"]
    assert s["t_final"] < 1.0


def test_step_and_event_limits(tmp_path):
    spec = elgen.load_spec(PAPER / "sim2_directed.toml", ["simulation.t_end=2"])
    a = elgen.simulate(spec.with_overrides({"simulation.max_steps": 1000}))
    assert a.status == "step_limit" and a.summary["steps"] == 1000 and a.summary["t_final"] == pytest.approx(0.05)
    b = elgen.simulate(spec.with_overrides({"simulation.max_events": 12}))
    assert b.status == "event_limit" and len(b.events_time) == 12
    c = elgen.simulate(spec.with_overrides({"simulation.max_steps": 20}), method="dopri5")
    assert c.status == "step_limit"


@pytest.mark.parametrize("args,key", [
    (["--set", "trigger.beta1=-1"], "trigger.beta1"),
    (["--set", "simulation.zeno_event=3"], "simulation.zeno_event"),
    (["--set", "simulation.method=euler"], "simulation.method"),
    (["--set", "simulation.output_step=0"], "simulation.output_step"),
    (["--t-end", "-1"], "t-end"),
])
def test_bad_input_exit_2(args, key):
    r = run_cli("simulate", PAPER / "sim2_directed.toml", *args)
    assert r.code == 2, r
    assert key in r.err and "Traceback" not in r.err


def test_codegen_cli(tmp_path):
    r = run_cli("codegen", PAPER / "sim2_directed.toml", "--out", tmp_path)
    assert r.code == 0, r
    folders = [p for p in tmp_path.iterdir() if p.name.startswith("sim2_directed-")]
    assert len(folders) == 1 and str(folders[0]) in r.out and "built" in r.out
    r2 = run_cli("codegen", PAPER / "sim2_directed.toml", "--out", tmp_path, "--json")
    info = json.loads(r2.out)
    assert info["cached"] and info["folder"] == str(folders[0])
    assert info["layout"]["gains"] == ["mu", "beta1", "beta2", "a", "kappa"]


def test_missing_compiler_is_a_clear_error(tmp_path):
    import os
    env_cc = os.environ.get("CC")
    os.environ["CC"] = "/nonexistent/elgen-cc"
    try:
        r = run_cli("codegen", PAPER / "sim2_directed.toml", "--out", tmp_path)
    finally:
        if env_cc is None:
            os.environ.pop("CC")
        else:
            os.environ["CC"] = env_cc
    assert r.code == 3, r
    assert "not found" in r.err and "/nonexistent/elgen-cc" in r.err


def test_failing_compiler_output_is_reported(tmp_path):
    import os
    os.environ["CC"] = "gcc -include elgen_no_such_header.h"
    try:
        r = run_cli("codegen", PAPER / "sim2_directed.toml", "--out", tmp_path)
    finally:
        os.environ.pop("CC")
    assert r.code == 3, r
    assert "the C compiler failed" in r.err and "elgen_no_such_header.h" in r.err
    assert not [p for p in tmp_path.iterdir() if p.name.startswith("sim2_directed-")]   # nothing half-built


def test_progress_line_and_interrupt_keep_partial_results(tmp_path):
    """A long run shows a progress line; Ctrl-C stops the C loop at its next step, the partial run is
    saved with status 'interrupted' and the command exits 130."""
    import os
    import signal
    import subprocess
    import sys
    import time
    from conftest import ROOT
    out = tmp_path / "run"
    env = dict(os.environ, ELGEN_PROGRESS_AFTER="0", PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "elgen", "simulate", str(PAPER / "sim2_directed.toml"),
                             "--t-end", "5000", "--out", str(out), "--no-plots"], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stderr.readline()          # the first progress line appears once the run has started
    assert line.startswith("simulating: t = "), line
    time.sleep(0.3)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stdout + stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted" and 0 < s["t_final"] < 5000
    z = np.load(out / "trajectory.npz")
    assert z["t"][-1] == pytest.approx(s["t_final"])


def test_fast_exit_flushes_everything_and_keeps_the_exit_code(tmp_path):
    """`elgen simulate` ends with os._exit after flushing (elgen.cli.FAST_EXIT): the whole report reaches a
    pipe, and the exit code is the command's."""
    from elgen.cli import FAST_EXIT
    assert "simulate" in FAST_EXIT
    r = run_cli("simulate", PAPER / "sim2_directed.toml", "--t-end", "0.05", "--no-plots", "--json",
                "--out", tmp_path / "run")
    assert r.code == 0, r
    body, _, tail = r.out.rpartition("results in ")
    assert json.loads(body)["events"]["total"] >= 0 and tail.strip() == str(tmp_path / "run")
    bad = run_cli("simulate", PAPER / "sim2_directed.toml", "--t-end", "-1")
    assert bad.code == 2 and "--t-end must be a positive number" in bad.err
