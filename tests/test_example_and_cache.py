"""The build folder: the example C program links and runs; the cache is content-hashed and concurrency-safe."""
from __future__ import annotations

import json
import multiprocessing as mp
import re
import shutil
import subprocess

import numpy as np
import pytest

import elgen
from conftest import PAPER, run_cli


@pytest.mark.skipif(shutil.which("make") is None, reason="make is not installed")
def test_example_program_links_and_runs(tmp_path):
    spec = elgen.load_spec(PAPER / "sim3_adaptive.toml")
    b = elgen.codegen(spec, out=tmp_path)
    for name in ("elgen.h", "elgen_api.h", "elgen_agent.c", "elgen_agent.h", "elgen_driver.c", "example_main.c",
                 "example_data.h", "Makefile", "build.json", b.library.name):
        assert (b.folder / name).is_file(), name
    header = (b.folder / "elgen.h").read_text()
    assert "#define ELGEN_NX 9" in header and "elgen_rhs(x, sq, sv, tau, par, k)" in header
    proc = subprocess.run(["make", "-C", str(b.folder)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "status 0" in proc.stdout and "10 rk4 steps" in proc.stdout
    # the C program's closed loop is the Python one: same 10 steps of h = 5e-5
    res = elgen.simulate(spec, t_end=10 * 5e-5, build=b)
    for i in range(spec.n):
        line = re.search(rf"agent {i + 1} x = (.*)", proc.stdout).group(1)
        assert np.allclose([float(v) for v in line.split()], res.x_final[i], rtol=0, atol=1e-15)


def _build(args):
    root, name = args
    from elgen import codegen, load_spec
    b = codegen(load_spec(name), out=root)
    return str(b.folder), b.cached, b.library.stat().st_ino


def test_concurrent_builds_of_one_spec(tmp_path):
    spec_path = str(PAPER / "one_link_mixed.toml")
    ctx = mp.get_context("spawn")
    with ctx.Pool(3) as pool:
        results = pool.map(_build, [(str(tmp_path), spec_path)] * 3)
    folders = {r[0] for r in results}
    assert len(folders) == 1
    assert sum(not r[1] for r in results) == 1            # exactly one process compiled, the others reused it
    assert len({r[2] for r in results}) == 1
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.startswith(".tmp-")]
    assert leftovers == []
    meta = json.loads((tmp_path / folders.pop() / "build.json").read_text())
    assert meta["compiler"]["cflags"] and meta["casadi_version"] and meta["elgen_version"]


def test_hash_covers_compiler_flags(tmp_path, monkeypatch):
    import sys
    compiler = sys.modules["elgen.codegen.compiler"]
    spec = elgen.load_spec(PAPER / "one_link_mixed.toml")
    a = elgen.codegen(spec, out=tmp_path)
    c = compiler.find_compiler()
    c2 = compiler.Compiler(command=c.command, version=c.version, cflags=c.cflags + ("-DELGEN_TEST_FLAG",))
    import sys
    monkeypatch.setattr(sys.modules["elgen.codegen.build"], "find_compiler", lambda: c2)
    b = elgen.codegen(spec, out=tmp_path)
    assert b.hash != a.hash and not b.cached and b.library != a.library
    assert "-DELGEN_TEST_FLAG" in json.loads((b.folder / "build.json").read_text())["compiler"]["cflags"]


def test_codegen_says_when_it_compiles(tmp_path):
    """A first build prints one 'compiling ...' line on stderr (it takes seconds); a cached one is quiet;
    stdout keeps only the results."""
    spec = PAPER / "one_link_mixed.toml"
    first = run_cli("codegen", spec, "--out", tmp_path)
    assert first.code == 0, first
    assert "compiling one_link_mixed-" in first.err and "compiling" not in first.out
    again = run_cli("codegen", spec, "--out", tmp_path)
    assert again.code == 0 and "compiling" not in again.err and "reused cached build" in again.out
