"""Stopping `elgen sweep` (local cluster) with Ctrl-C, then SIGTERM, and resuming: clean exits (130,
143) with a resume hint and no traceback, no leftover worker processes, and the reruns complete only
the missing samples, leaving the rows already there untouched."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pandas as pd
import psutil

import elgen
from elgen.sweep.plan import build_plan

from conftest import PAPER, ROOT
from test_sweep_run import assert_matches, csv_lines

SIM2 = PAPER / "sim2_directed.toml"
VARY = ["controller.mu=2:8:4", "trigger.beta1=0.1:0.6:6"]          # 24 samples of ~0.15 s each


def sweep_args(out) -> list[str]:
    return [sys.executable, "-m", "elgen", "sweep", str(SIM2), *sum((["--vary", v] for v in VARY), []),
            "--t-end", "10", "--workers", "2", "--out", str(out), "--no-plots"]


def n_rows(out) -> int:
    path = out / "results.csv"
    return max(0, path.read_text().count("\n") - 1) if path.exists() else 0


def interrupt_after(out, rows: int, send) -> tuple[int, str, list[psutil.Process]]:
    """Start the sweep in its own session, call ``send(proc)`` once ``rows`` rows exist; (exit code,
    stderr, the processes it had started)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(sweep_args(out), env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=ROOT, start_new_session=True)
    children: list[psutil.Process] = []
    try:
        deadline = time.monotonic() + 120
        while n_rows(out) < rows:
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline
            time.sleep(0.02)
        children = psutil.Process(proc.pid).children(recursive=True)
        send(proc)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    return proc.returncode, err, children


def assert_gone(children: list[psutil.Process]) -> None:
    _, alive = psutil.wait_procs(children, timeout=15)
    alive = [p for p in alive if p.status() != psutil.STATUS_ZOMBIE]
    for p in alive:
        p.kill()
    assert not alive, f"worker processes left running: {alive}"


def test_ctrl_c_then_sigterm_then_resume(tmp_path):
    out = tmp_path / "sw"
    # 1. Ctrl-C as a terminal sends it: SIGINT to the whole process group (workers included)
    code, err, children = interrupt_after(out, 3, lambda p: os.killpg(p.pid, signal.SIGINT))
    assert code == 130, err
    assert "interrupted" in err and "Run the same command again" in err and "Traceback" not in err, err
    assert len(children) >= 2
    assert_gone(children)
    first = csv_lines(out / "results.csv")
    assert 3 <= len(first) < 24

    # 2. SIGTERM to the sweep process only
    code, err, children = interrupt_after(out, len(first) + 3, lambda p: p.send_signal(signal.SIGTERM))
    assert code == 143, err
    assert f"{len(first)} of 24 samples already in" in err and "Traceback" not in err, err
    assert_gone(children)
    second = csv_lines(out / "results.csv")
    assert len(first) + 3 <= len(second) < 24
    assert all(second[i] == line for i, line in first.items())

    # 3. the rerun finishes the rest
    proc = subprocess.run(sweep_args(out), capture_output=True, text=True, cwd=ROOT,
                          env=dict(os.environ, PYTHONPATH=str(ROOT)), timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert f"{len(second)} of 24 samples already in" in proc.stderr
    spec = elgen.load_spec(SIM2)
    plan = build_plan(spec, VARY)
    final = csv_lines(out / "results.csv")
    assert list(final) == [p.id for p in plan.points]
    assert all(final[i] == line for i, line in second.items())
    df = pd.read_parquet(out / "results.parquet")
    runs = {r: set(df.loc[df["run"] == r, "id"]) for r in (1, 2, 3)}
    assert runs[1] == set(first) and runs[2] == set(second) - set(first)
    assert runs[3] == set(final) - set(second) and set(df["run"]) == {1, 2, 3}
    for r in (1, 2, 3):     # a sample of each run equals a direct simulation
        row = df[df["run"] == r].iloc[0]
        p = plan.points[int(row["index"])]
        assert_matches(row, elgen.simulate(spec.with_overrides(p.overrides), t_end=10.0).summary)
