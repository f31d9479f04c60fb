"""Shared test fixtures: paths, a CLI runner that captures output and the exit code."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

ROOT = Path(__file__).resolve().parents[1]
SPECS = ROOT / "specs"
AGENTS = SPECS / "agents"
PAPER = SPECS / "paper"


class CLIResult:
    def __init__(self, code: int, out: str, err: str):
        self.code, self.out, self.err = code, out, err

    def __repr__(self) -> str:
        return f"<exit {self.code}>\n--- stdout\n{self.out}\n--- stderr\n{self.err}"


def run_cli(*args: str, cwd: Path | None = None, timeout: float = 600) -> CLIResult:
    """Run ``python -m elgen ARGS`` in a subprocess (real exit codes, no shared state)."""
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-m", "elgen", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd or ROOT, env=env, timeout=timeout)
    return CLIResult(proc.returncode, proc.stdout, proc.stderr)


@pytest.fixture
def cli():
    return run_cli


def write_spec(tmp_path: Path, text: str, name: str = "spec.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.fixture(scope="session", autouse=True)
def codegen_dir(tmp_path_factory):
    """One build folder for the whole session (shared by the xdist workers): generated libraries are
    reused across tests, and never written into the repository."""
    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent
    root = base / "elgen_codegen"
    root.mkdir(parents=True, exist_ok=True)
    old = os.environ.get("ELGEN_CODEGEN_DIR")
    os.environ["ELGEN_CODEGEN_DIR"] = str(root)
    yield root
    if old is None:
        os.environ.pop("ELGEN_CODEGEN_DIR", None)
    else:
        os.environ["ELGEN_CODEGEN_DIR"] = old


@pytest.fixture
def cli_in(capsys):
    """The CLI in this process (exit code from main(); no interpreter start-up): for report content."""
    from elgen.cli import main

    def run(*args):
        code = main([str(a) for a in args])
        out, err = capsys.readouterr()
        return CLIResult(code, out, err)
    return run


@pytest.fixture(scope="module")
def client():
    """One 2-process Dask LocalCluster per module (its workers inherit $ELGEN_CODEGEN_DIR from conftest)."""
    from distributed import Client, LocalCluster
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=40)
    c = Client(cluster, set_as_default=False)
    yield c
    c.close()
    cluster.close()
