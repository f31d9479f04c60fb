"""elgen simulate's plotting process (elgen/cli/plot_worker.py): the figures it draws are the files the
command's own process draws, bad input leaves no worker behind, and a worker that fails leaves the figures
to the command."""
from __future__ import annotations

import os

from conftest import PAPER, run_cli
from elgen.cli.plot_worker import PlotWorker
from elgen.sim import SimResult


def _children() -> set[int]:
    try:
        with open(f"/proc/{os.getpid()}/task/{os.getpid()}/children") as fh:
            return {int(x) for x in fh.read().split()}
    except OSError:
        return set()


def test_worker_draws_the_same_figures_as_the_command(tmp_path, monkeypatch):
    spec = PAPER / "sim1_undirected.toml"
    a = run_cli("simulate", spec, "--t-end", "1", "--plots", "all", "--out", tmp_path / "worker")
    monkeypatch.setenv("ELGEN_PLOT_WORKER", "0")
    b = run_cli("simulate", spec, "--t-end", "1", "--plots", "all", "--out", tmp_path / "here")
    assert a.code == 0 and b.code == 0, (a, b)
    names = sorted(p.name for p in (tmp_path / "worker").glob("*.png"))
    assert names == ["coordinates.png", "events.png", "mu.png", "network.png", "overview.png", "velocities.png"]
    assert names == sorted(p.name for p in (tmp_path / "here").glob("*.png"))
    for n in names:
        assert (tmp_path / "worker" / n).read_bytes() == (tmp_path / "here" / n).read_bytes(), n
    assert not list((tmp_path / "worker").glob(".*tmp*"))          # every PNG renamed into place


def test_bad_input_cancels_the_worker(tmp_path):
    r = run_cli("simulate", PAPER / "sim2_directed.toml", "--t-end", "-1", "--out", tmp_path / "run")
    assert r.code == 2 and "--t-end must be a positive number" in r.err and "Traceback" not in r.err
    assert not (tmp_path / "run").exists()


def test_a_failing_worker_leaves_the_figures_to_the_caller(tmp_path):
    res = SimResult.load(_run(tmp_path))
    before = _children()
    w = PlotWorker.start()
    assert w is not None
    assert not w.draw(tmp_path / "not-a-run-folder", "overview")   # the worker cannot load it: exit 1
    folder = res.save(tmp_path / "saved", plot_worker=_Failing())
    assert (folder / "overview.png").is_file()                    # drawn here instead
    w2 = PlotWorker.start()
    w2.cancel()
    assert _children() == before                                  # no worker left running


class _Failing:
    def draw(self, folder, which):
        return False

    def cancel(self):
        pass


def _run(tmp_path):
    out = tmp_path / "run"
    r = run_cli("simulate", PAPER / "sim2_directed.toml", "--t-end", "0.2", "--no-plots", "--out", out)
    assert r.code == 0, r
    return out
