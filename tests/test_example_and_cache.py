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


def test_big_agents_build_the_driver_unit_at_O2_and_run_bit_for_bit(tmp_path, monkeypatch):
    """Above LIB_O2_LINES lines of generated agent code the driver's unit is compiled at -O2 (elgen.codegen.compiler);
    the level is in the hash, build.json and the folder's Makefile, and the run equals the -O3 build's bit for
    bit (without -ffast-math the level does not change a floating-point result)."""
    import importlib
    compiler = importlib.import_module("elgen.codegen.compiler")
    assert compiler.lib_cflags(compiler.CFLAGS, compiler.LIB_O2_LINES)[0] == "-O3"
    assert compiler.lib_cflags(compiler.CFLAGS, compiler.LIB_O2_LINES + 1)[0] == "-O2"
    assert compiler.lib_cflags(compiler.CFLAGS, 10 ** 6)[1:] == compiler.CFLAGS[1:]
    spec = elgen.load_spec(PAPER / "sim2_directed.toml")
    a = elgen.codegen(spec, out=tmp_path / "o3")
    monkeypatch.setattr(compiler, "LIB_O2_LINES", 10)            # Simulation 2's agent counts as big
    b = elgen.codegen(spec, out=tmp_path / "o2")
    meta_a, meta_b = (json.loads((x.folder / "build.json").read_text()) for x in (a, b))
    assert meta_a["lib_cflags"][0] == "-O3" and meta_b["lib_cflags"][0] == "-O2"
    assert b.hash != a.hash and not b.cached
    lib_line = next(line for line in (b.folder / "Makefile").read_text().splitlines() if "elgen_lib.c" in line)
    assert " -O2 " in lib_line and "-O3" not in lib_line
    ra, rb = (elgen.simulate(spec, build=x, t_end=2.0) for x in (a, b))
    assert np.array_equal(ra.q, rb.q) and np.array_equal(ra.dq, rb.dq)
    assert np.array_equal(ra.events_time, rb.events_time) and ra.summary["events"] == rb.summary["events"]


def test_codegen_says_when_it_compiles(tmp_path):
    """A first build prints one 'compiling ...' line on stderr (it takes seconds); a cached one is quiet;
    stdout keeps only the results."""
    spec = PAPER / "one_link_mixed.toml"
    first = run_cli("codegen", spec, "--out", tmp_path)
    assert first.code == 0, first
    assert "compiling one_link_mixed-" in first.err and "compiling" not in first.out
    again = run_cli("codegen", spec, "--out", tmp_path)
    assert again.code == 0 and "compiling" not in again.err and "reused cached build" in again.out
