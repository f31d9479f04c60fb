"""The hand-written C compiles without warnings (-Wall -Wextra -Werror) and the driver's C-level contract
holds (tests/csrc/driver_check.c: rk4, dopri5, guards, statuses, bad sizes and settings, elgen_stepper)."""
from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

import elgen
from c_programs import WARNINGS, compile_program, run_driver_check
from conftest import PAPER

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")


@pytest.fixture(scope="module")
def build(tmp_path_factory):
    # its own folder: a shared cache entry of this structure may hold another spec's example_data.h, which
    # driver_check runs (the numbers are not part of the build's hash)
    return elgen.codegen(elgen.load_spec(PAPER / "sim3_adaptive.toml"), out=tmp_path_factory.mktemp("c_warnings"))


def _cc(build, source, flags):
    from elgen.codegen.compiler import CFLAGS
    cmd = ["gcc", *CFLAGS, *WARNINGS, *flags, "-c", source, "-o", "/dev/null"]
    return subprocess.run(cmd, cwd=build.folder, capture_output=True, text=True, timeout=300)


def test_driver_and_controller_compile_without_warnings(build):
    for source in ("elgen_driver.c", "elgen_controller.c"):
        proc = _cc(build, source, ["-Wpedantic"])
        assert proc.returncode == 0, f"{source}:\n{proc.stderr}"


def test_unity_library_compiles_without_warnings(build):
    """elgen_lib.c (generated agent code + driver + controller API) with the warnings as errors; CasADi's
    generated functions share one calling convention and leave parameters unused, which is all that is
    allowed."""
    proc = _cc(build, "elgen_lib.c", ["-Wno-unused-parameter"])
    assert proc.returncode == 0, proc.stderr
    strict = _cc(build, "elgen_lib.c", [])
    assert strict.returncode != 0
    reported = [ln for ln in strict.stderr.splitlines() if "error:" in ln]
    assert reported and all("unused parameter" in ln and "elgen_agent.c" in ln for ln in reported), reported[:5]
    proc = _cc(build, "elgen_model.c", ["-Wno-unused-parameter"])
    assert proc.returncode == 0, proc.stderr


def test_mixed_fleet_library_compiles_without_warnings():
    """A mixed build's unity file (per-structure fast paths, the switch dispatch, packed offsets) and its SIMD
    units."""
    from conftest import ROOT
    mixed = elgen.codegen(elgen.load_spec(ROOT / "specs" / "examples" / "mixed_fleet_2dof.toml"))
    proc = _cc(mixed, "elgen_lib.c", ["-Wno-unused-parameter"])
    assert proc.returncode == 0, proc.stderr
    _simd_units_compile(mixed)


def _simd_units_compile(build):
    from elgen.codegen.simd import ISAS, SIMD_SOURCE
    if not (build.folder / f"{SIMD_SOURCE}_kernels.c").is_file():
        pytest.skip("no SIMD form on this machine")
    for isa, (_, flags) in ISAS.items():
        proc = _cc(build, f"{SIMD_SOURCE}_{isa}.c", ["-Wpedantic", "-Wno-unused-parameter", *flags])
        assert proc.returncode == 0, f"{isa}:\n{proc.stderr}"


def test_simd_units_compile_without_warnings(build):
    """The generated SIMD kernels and group functions (GCC vector extensions), per instruction set."""
    _simd_units_compile(build)


def test_driver_check_program(build, tmp_path):
    exe = compile_program("driver_check.c", build, tmp_path / "driver_check")
    cases, x_final, _ = run_driver_check(exe, 2000)
    assert cases and all(v[4] == "ok" for v in cases.values()), {k: v for k, v in cases.items() if v[4] != "ok"}
    forms = [k for k in cases if k.startswith("forms_")]
    assert len(forms) == 12 and any("threads3:3" in k for k in forms)      # threads ran (one follower each)
    assert {"rk4", "dopri5", "rk4_diverged", "rk4_step_limit", "bad_nx_wrong", "bad_h_nan", "stepper", "rk4_sensing",
            "dopri5_sensing", "bad_sensing_negative_sd", "stepper_sensing"} <= set(cases)
    spec = elgen.load_spec(PAPER / "sim3_adaptive.toml")
    res = elgen.simulate(spec, t_end=2000 * spec.simulation.step, build=build)
    assert np.array_equal(x_final, res.x_final)
    assert cases["rk4"][2] == res.summary["events"]["total"] + spec.n
