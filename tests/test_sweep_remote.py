"""`elgen sweep --scheduler` on a real `dask scheduler` with two `dask worker` processes on 127.0.0.1;
one worker is SIGKILLed mid-sweep. Every sample must be present exactly once and equal a direct run.

The scheduler runs with allowed-failures = 0, so the tasks of the killed worker fail with KilledWorker
at once and the sweep's own resubmission is what saves them (with Dask's default of 3 the scheduler
would reschedule them itself, which tests Dask rather than elgen)."""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

import elgen
from elgen.sweep.plan import build_plan

from conftest import PAPER, ROOT
from test_sweep_run import assert_matches, csv_lines

SIM2 = PAPER / "sim2_directed.toml"
DASK = str(Path(sys.executable).with_name("dask"))   # the `dask` command of this environment


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def stop(procs: list[subprocess.Popen]) -> None:
    """Workers first, then the scheduler: SIGTERM, and SIGKILL for whatever is still there after 10 s."""
    for p in reversed(procs):
        if p.poll() is None:
            p.terminate()
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


@pytest.fixture
def cluster(tmp_path):
    """A scheduler and two single-threaded workers (no nanny: a killed worker stays dead), all seeing a
    fresh $ELGEN_CODEGEN_DIR, so the library is compiled on a worker."""
    from distributed import Client
    builds = tmp_path / "worker_builds"
    env = dict(os.environ, ELGEN_CODEGEN_DIR=str(builds), PYTHONPATH=str(ROOT),
               DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES="0")
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs: list[subprocess.Popen] = []
    logs = []
    try:
        def start(args, name):
            log = open(tmp_path / f"{name}.log", "w")
            logs.append(log)
            procs.append(subprocess.Popen(args, env=env, stdout=log, stderr=subprocess.STDOUT, cwd=tmp_path))
            return procs[-1]

        start([DASK, "scheduler", "--host", "127.0.0.1", "--port", str(port),
               "--no-dashboard"], "scheduler")
        workers = [start([DASK, "worker", address, "--nthreads", "1",
                          "--no-nanny", "--no-dashboard", "--host", "127.0.0.1", "--name", f"w{k}",
                          "--death-timeout", "60"], f"worker{k}") for k in range(2)]
        with Client(address, timeout="30s", set_as_default=False) as c:
            c.wait_for_workers(2, timeout=60)
            pids = c.run(os.getpid)             # worker address -> pid
        by_pid = {p.pid: p for p in workers}
        assert set(pids.values()) == set(by_pid), (pids, by_pid)
        yield {"address": address, "workers": {a: by_pid[pid] for a, pid in pids.items()}, "builds": builds,
               "env": env}
    finally:
        stop(procs)
        for log in logs:
            log.close()


def test_worker_killed_mid_sweep(cluster, tmp_path):
    out = tmp_path / "sw"
    vary = ["controller.mu=2:8:4", "trigger.beta1=0.1:0.6:4"]       # 16 samples of ~0.15 s each
    args = [sys.executable, "-m", "elgen", "sweep", str(SIM2), *sum((["--vary", v] for v in vary), []),
            "--t-end", "10", "--scheduler", cluster["address"], "--out", str(out), "--no-progress", "--no-plots"]
    env = dict(cluster["env"], ELGEN_CODEGEN_DIR=str(tmp_path / "client_builds"))
    proc = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        deadline = time.monotonic() + 120
        while len(rows_so_far(out)) < 3:
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "no rows after 120 s"
            time.sleep(0.02)
        before = rows_so_far(out)
        victim_addr, victim = next(iter(cluster["workers"].items()))
        victim.send_signal(signal.SIGKILL)
        victim.wait(timeout=10)
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, stderr
    assert len(before) < 16                                          # the kill landed mid-sweep
    spec = elgen.load_spec(SIM2)
    plan = build_plan(spec, vary)
    lines = csv_lines(out / "results.csv")                           # raises on a duplicate
    assert list(lines) == [p.id for p in plan.points]                # all present, exactly once
    df = pd.read_parquet(out / "results.parquet")
    assert (df["status"] == "ok").all()
    # the killed worker had finished some samples; what it was running was resubmitted elsewhere
    assert (df["worker"] == victim_addr).any()
    retried = df[df["attempt"] > 1]
    assert len(retried) >= 1 and (retried["worker"] != victim_addr).all(), df[["id", "worker", "attempt"]]
    assert "resubmitted after lost workers" in stdout
    for p, (_, row) in zip(plan.points, df.iterrows()):
        assert row["id"] == p.id
        assert_matches(row, elgen.simulate(spec.with_overrides(p.overrides), t_end=10.0).summary)
    # compiled once, on a worker, into the workers' build folder; found or reused everywhere else
    assert (df["build_source"] == "compiled").sum() == 1
    assert [d for d in Path(cluster["builds"]).iterdir() if not d.name.startswith(".")] == \
        [Path(cluster["builds"]) / f"sim2_directed-{df['build_hash'][0]}"]


def rows_so_far(out: Path) -> list[str]:
    """The complete data lines of results.csv now."""
    path = out / "results.csv"
    if not path.exists():
        return []
    return path.read_text().split("\n")[1:-1]
