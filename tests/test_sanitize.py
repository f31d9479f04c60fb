"""`make test-sanitize`: the driver and the generated code of every controller and trigger family built with
AddressSanitizer and UndefinedBehaviorSanitizer ($ELGEN_CFLAGS_EXTRA), and the C-level tests run from
standalone C programs compiled with them: rk4, dopri5, guards and statuses, bad sizes and settings
(tests/csrc/driver_check.c), the example program of each build folder (make -C), the per-agent controller
API (tests/csrc/controller_loop.c) and the FMUs (tests/csrc/fmu_host.c, and the call-sequence fuzz
tests/csrc/fmu_fuzz.c). A sanitizer report stops the
program (halt_on_error) and fails the test. The sanitized libraries are never loaded into Python.

Runs only with ELGEN_SANITIZE=1 (the Makefile target sets it): the sanitized builds take a minute.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

import elgen
from c_programs import CSRC, compile_program, run_driver_check
from conftest import PAPER

SANITIZE = "-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all"
SAN_FLAGS = SANITIZE.split()
RUNTIME_ENV = {"ASAN_OPTIONS": "halt_on_error=1:detect_leaks=1:abort_on_error=0:detect_stack_use_after_return=1",
               "UBSAN_OPTIONS": "halt_on_error=1:print_stacktrace=1"}
REPORTS = ("ERROR: AddressSanitizer", "ERROR: LeakSanitizer", "runtime error:", "SUMMARY: UndefinedBehaviorSanitizer")

pytestmark = [
    pytest.mark.skipif(os.environ.get("ELGEN_SANITIZE") != "1", reason="make test-sanitize runs these"),
    pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed"),
]

CONTROLLERS = {"variable_gain": "sim1_undirected.toml", "constant_gain": "sim2_directed.toml",
               "adaptive": "sim3_adaptive.toml"}
TRIGGERS = ("mixed", "state", "time")


def _spec(controller: str, trigger: str):
    return elgen.load_spec(PAPER / CONTROLLERS[controller], [f"trigger.kind={trigger}"])


def _sanitized_build(spec, root: Path):
    old = os.environ.get("ELGEN_CFLAGS_EXTRA")
    os.environ["ELGEN_CFLAGS_EXTRA"] = SANITIZE
    try:
        return elgen.codegen(spec, out=root)
    finally:
        if old is None:
            os.environ.pop("ELGEN_CFLAGS_EXTRA", None)
        else:
            os.environ["ELGEN_CFLAGS_EXTRA"] = old


def _no_reports(text: str) -> None:
    found = [r for r in REPORTS if r in text]
    assert not found, text[-6000:]


@pytest.fixture(scope="module")
def san_root(tmp_path_factory):
    return tmp_path_factory.mktemp("sanitized_builds")


@pytest.mark.parametrize("trigger", TRIGGERS)
@pytest.mark.parametrize("controller", list(CONTROLLERS))
def test_driver_under_sanitizers(controller, trigger, san_root, tmp_path):
    spec = _spec(controller, trigger)
    b = _sanitized_build(spec, san_root)
    assert "-fsanitize=address,undefined" in " ".join(b.meta["compiler"]["cflags"])
    exe = compile_program("driver_check.c", b, tmp_path / "driver_check", flags=SAN_FLAGS + ["-g"])
    cases, x_final, err = run_driver_check(exe, 2000, env=RUNTIME_ENV)
    _no_reports(err)
    assert all(v[4] == "ok" for v in cases.values()), {k: v for k, v in cases.items() if v[4] != "ok"}
    # the sanitized driver computes what the normal one does (same flags otherwise, no FMA)
    ref = elgen.simulate(spec, t_end=2000 * spec.simulation.step)
    if ref.status == "ok":
        assert np.array_equal(x_final, ref.x_final)
    else:       # the spec's Zeno guard stops the Python run (driver_check runs without it)
        assert ref.status == "zeno_suspected" and cases["rk4"][3] > ref.summary["t_final"]
    # the example program of the build folder, linked with the same sanitizers by its Makefile
    proc = subprocess.run(["make", "-C", str(b.folder)], capture_output=True, text=True, timeout=300,
                          env={**os.environ, **RUNTIME_ENV})
    assert proc.returncode == 0 and "status 0" in proc.stdout, proc.stdout + proc.stderr
    _no_reports(proc.stdout + proc.stderr)


@pytest.mark.parametrize("controller", list(CONTROLLERS))
def test_controller_api_under_sanitizers(controller, san_root, tmp_path):
    b = _sanitized_build(_spec(controller, "mixed"), san_root)
    exe = compile_program("controller_loop.c", b, tmp_path / "controller_loop", flags=SAN_FLAGS + ["-g"])
    for args in (("sampled", "fleet", "closed"), ("sampled", "single", "generated"), ("external", "fleet", "closed")):
        out = tmp_path / f"{'_'.join(args)}.txt"
        proc = subprocess.run([str(exe), "0.2", args[0], str(out), args[1], args[2]], capture_output=True, text=True,
                              timeout=600, env={**os.environ, **RUNTIME_ENV})
        assert proc.returncode == 0, proc.stdout + proc.stderr
        _no_reports(proc.stderr)
        assert out.read_text().count("\nX ") >= 2


@pytest.mark.parametrize("kind", ["controller", "network"])
def test_fmu_under_sanitizers(kind, san_root, tmp_path):
    fmpy = pytest.importorskip("fmpy")
    spec = elgen.load_spec(PAPER / "sim2_directed.toml")
    b = _sanitized_build(spec, san_root)
    old = os.environ.get("ELGEN_CFLAGS_EXTRA")
    os.environ["ELGEN_CFLAGS_EXTRA"] = SANITIZE           # the FMU binary with the same flags
    try:
        f = elgen.export_fmu(spec, kind, build=b, out=tmp_path / f"{kind}.fmu")
    finally:
        if old is None:
            os.environ.pop("ELGEN_CFLAGS_EXTRA", None)
        else:
            os.environ["ELGEN_CFLAGS_EXTRA"] = old
    unz = tmp_path / "u"
    with zipfile.ZipFile(f.path) as zf:
        zf.extractall(unz)
    so = unz / "binaries" / "linux64" / f"{f.model_identifier}.so"
    exe = tmp_path / "fmu_host"
    inc = Path(fmpy.__file__).parent / "c-code"
    proc = subprocess.run(["gcc", "-O1", "-g", *SAN_FLAGS, "-Wall", "-Wextra", "-Werror", f"-I{inc}", "-o", str(exe),
                           str(CSRC / "fmu_host.c"), "-ldl"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    proc = subprocess.run([str(exe), str(so), f.guid, "40", "5e-05"], capture_output=True, text=True, timeout=600,
                          env={**os.environ, **RUNTIME_ENV})
    assert proc.returncode == 0, proc.stdout + proc.stderr
    _no_reports(proc.stderr)
    lines = proc.stdout.splitlines()
    assert lines[0].split()[2:] == lines[1].split()[2:]


@pytest.mark.parametrize("case", ["controller", "network", "network_me", "network_me_periodic", "controller_fmi3",
                                  "network_fmi3"])
def test_fmu_call_sequence_fuzz_under_sanitizers(case, san_root, tmp_path):
    """tests/csrc/fmu_fuzz.c (fmu_fuzz3.c) against each kind's FMI 2.0 (3.0) FMU, both built with ASan + UBSan:
    random legal and illegal FMI call sequences (NaN, out-of-range parameters, unknown references, NULL
    pointers, wrong sizes, corrupted FMU states): no sanitizer report, no leak, an error for every illegal call,
    success for every legal call that computes nothing."""
    pytest.importorskip("fmpy")
    from test_fmu_fuzz import CASES3, FUZZ3_C, FUZZ_C, compile_fuzz, parse, prepare
    old = os.environ.get("ELGEN_CFLAGS_EXTRA")
    os.environ["ELGEN_CFLAGS_EXTRA"] = SANITIZE
    try:
        so, guid, meta = prepare(case, tmp_path, codegen_dir=san_root)
    finally:
        if old is None:
            os.environ.pop("ELGEN_CFLAGS_EXTRA", None)
        else:
            os.environ["ELGEN_CFLAGS_EXTRA"] = old
    exe = compile_fuzz(tmp_path / "fmu_fuzz", SAN_FLAGS, FUZZ3_C if case in CASES3 else FUZZ_C)
    proc = subprocess.run([str(exe), str(so), guid, str(meta), "2000", "7"], capture_output=True, text=True,
                          timeout=1200, env={**os.environ, **RUNTIME_ENV})
    _no_reports(proc.stderr)
    assert proc.returncode == 0, proc.stdout + proc.stderr[-4000:]
    n = parse(proc.stdout)
    print(case, proc.stdout.strip())
    assert n["sequences"] == 2000 and n["accepted_illegal"] == 0 and n["failed_sure"] == 0
    assert n["illegal"] > 10000 and n["restores"] > 100


@pytest.mark.parametrize("overrides", [[], "adaptive"])
def test_mixed_fleet_fast_path_under_sanitizers(overrides, san_root):
    """A mixed build's fast path (per-structure tables, per-follower offsets) in its example program."""
    from conftest import ROOT
    from test_fleet_mixed import ADAPTIVE
    spec = elgen.load_spec(ROOT / "specs" / "examples" / "mixed_fleet_2dof.toml",
                           ADAPTIVE if overrides == "adaptive" else overrides)
    b = _sanitized_build(spec, san_root)
    assert "structures" in b.meta["fast_path"]
    proc = subprocess.run(["make", "-C", str(b.folder)], capture_output=True, text=True, timeout=300,
                          env={**os.environ, **RUNTIME_ENV})
    assert proc.returncode == 0 and "status 0" in proc.stdout and "fast path 1" in proc.stdout, \
        proc.stdout + proc.stderr
    _no_reports(proc.stdout + proc.stderr)


@pytest.mark.parametrize("controller", ["constant_gain", "adaptive"])
def test_threads_and_simd_form_under_thread_sanitizer(controller, tmp_path_factory, tmp_path):
    """The driver's threads (with the SIMD form and one follower at a time, rk4 and dopri5; the adaptive loop
    reads the neighbour sums, so its threads meet between stages) under ThreadSanitizer: no data race, and the
    runs equal the one-thread run bit for bit (driver_check's forms cases)."""
    root = tmp_path_factory.mktemp("tsan_builds")
    spec = _spec(controller, "mixed")
    old = os.environ.get("ELGEN_CFLAGS_EXTRA")
    os.environ["ELGEN_CFLAGS_EXTRA"] = "-fsanitize=thread -fno-omit-frame-pointer"
    try:
        b = elgen.codegen(spec, out=root)
    finally:
        if old is None:
            os.environ.pop("ELGEN_CFLAGS_EXTRA", None)
        else:
            os.environ["ELGEN_CFLAGS_EXTRA"] = old
    exe = compile_program("driver_check.c", b, tmp_path / "driver_check", flags=["-fsanitize=thread", "-g"])
    cases, _, err = run_driver_check(exe, 600, env={"TSAN_OPTIONS": "halt_on_error=1:second_deadlock_stack=1"})
    assert "ThreadSanitizer" not in err, err[-6000:]
    forms = {k: v for k, v in cases.items() if k.startswith("forms_")}
    assert len(forms) == 12 and all(v[4] == "ok" for v in forms.values()), forms
    assert any(k.endswith(":3") for k in forms)
