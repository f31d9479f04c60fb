"""The installed package as a new user gets it: build the wheel of this tree, install it into a fresh
virtual environment, and run elgen there, away from the source tree (`elgen --version`, `elgen examples
--copy`, a short `elgen simulate` of a copied spec, `elgen paper --quick`).

Nothing is downloaded: the wheel is built with the current interpreter's setuptools (no build isolation;
with pip's isolated build as the fallback when setuptools/wheel are too old here, which uses the
configured index), installed with --no-deps --no-index, and the venv sees the current interpreter's
site-packages (CasADi, NumPy, ...) through a .pth file. That file adds the folders to sys.path without
running their .pth files, so an editable install of elgen there cannot shadow the wheel; the test checks
that elgen and its data are imported from the venv.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

from conftest import ROOT, SPECS

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX venv layout")


def _run(cmd, cwd, env, timeout=300):
    proc = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    text = f"$ {' '.join(map(str, cmd))}\n{proc.stdout}{proc.stderr}"
    print(text)                                             # the test's output (pytest -s) shows every step
    assert proc.returncode == 0, text
    return proc.stdout


def _no_isolation_possible() -> bool:
    try:
        import setuptools
        from packaging.version import Version
    except ImportError:
        return False
    v = Version(setuptools.__version__)
    if v < Version("68"):
        return False
    if v >= Version("70.1"):
        return True                          # bdist_wheel is part of setuptools from 70.1
    try:
        import wheel  # noqa: F401
        return True
    except ImportError:
        return False


# what a build reads; copied to a clean folder so that no build/ or *.egg-info of the working tree
# (stale files, a concurrent build) goes into the wheel, and none is left in the tree
SOURCES = ("pyproject.toml", "setup.py", "README.md", "CHANGELOG.md", "elgen", "specs")


def _build_wheel(dist: Path, env) -> Path:
    src = dist.parent / "src"
    src.mkdir()
    for name in SOURCES:
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        elif (ROOT / name).is_file():
            shutil.copy2(ROOT / name, src / name)
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", dist, src]
    if _no_isolation_possible():
        cmd.insert(4, "--no-build-isolation")
    _run(cmd, src, env)
    wheels = list(dist.glob("elgen-*.whl"))
    assert len(wheels) == 1, wheels
    return wheels[0]


def _venv(folder: Path, env) -> Path:
    _run([sys.executable, "-m", "venv", "--without-pip", folder], folder.parent, env)
    py = folder / "bin" / "python"
    site = Path(subprocess.check_output([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                                        text=True).strip())
    parent = dict.fromkeys([sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]])
    (site / "_elgen_test_parent_site.pth").write_text("".join(f"{p}\n" for p in parent))
    return py


def test_wheel_installs_and_runs_outside_the_source_tree(tmp_path, codegen_dir):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    env.update(MPLBACKEND="Agg", PIP_DISABLE_PIP_VERSION_CHECK="1", PYTHONNOUSERSITE="1",
               ELGEN_CODEGEN_DIR=str(codegen_dir))
    whl = _build_wheel(tmp_path / "dist", env)
    names = set(zipfile.ZipFile(whl).namelist())
    shipped = {f"elgen/data/{p.relative_to(SPECS).as_posix()}" for p in SPECS.rglob("*") if p.is_file()}
    assert shipped <= names, sorted(shipped - names)             # all of specs/, no per-file list
    assert "elgen/codegen/csrc/elgen_driver.c" in names
    assert "elgen/proof/csrc/trig_taylor.c" in names             # the proof kernel builds from the installed source

    py = _venv(tmp_path / "venv", env)
    _run([py, "-m", "pip", "install", "-q", "--no-deps", "--no-index", "--ignore-installed", whl], tmp_path, env)
    work = tmp_path / "user"
    work.mkdir()
    bindir = tmp_path / "venv" / "bin"
    env["PATH"] = f"{bindir}{os.pathsep}{env.get('PATH', '')}"
    where = json.loads(_run([py, "-c", "import json, elgen, elgen.shipped as s; "
                                       "print(json.dumps([elgen.__file__, str(s.data_dir())]))"], work, env))
    venv = (tmp_path / "venv").resolve()
    assert all(venv in Path(p).resolve().parents for p in where), where   # the wheel, not the source tree
    assert Path(where[1]).name == "data"

    out = _run(["elgen", "--version"], work, env)
    import casadi
    import elgen
    assert out.splitlines()[0] == f"elgen {elgen.__version__}" and f"CasADi {casadi.__version__}" in out
    assert "C compiler: " in out and str(venv) in out

    _run(["elgen", "examples", "--copy", "mine"], work, env)
    assert (work / "mine" / "paper" / "sim2_directed.toml").is_file()
    assert (work / "mine" / "agents" / "ur5e.urdf").is_file()

    out = _run(["elgen", "simulate", "mine/paper/sim2_directed.toml", "--t-end", "0.5", "--out", "run"], work, env)
    assert "status: ok" in out
    s = json.loads((work / "run" / "summary.json").read_text())
    assert s["t_final"] == pytest.approx(0.5) and s["n_agents"] == 5
    assert (work / "run" / "overview.png").is_file()

    out = _run(["elgen", "paper", "--quick", "--out", "report", "--quiet"], work, env, timeout=600)
    report = json.loads((work / "report" / "report.json").read_text())
    assert Path(report["specs_dir"]).resolve() == Path(where[1]).resolve() / "paper", report["specs_dir"]
    assert "report: " in out and (work / "report" / "report.md").is_file()
    assert not report["failures"]
