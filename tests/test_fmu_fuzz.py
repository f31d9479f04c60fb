"""The call-sequence fuzz of the FMUs (tests/csrc/fmu_fuzz.c for FMI 2.0, fmu_fuzz3.c for FMI 3.0): random legal
and illegal sequences of the FMI calls with random values (NaN, infinities, out-of-range parameters, unknown value
references, NULL pointers, wrong sizes, corrupted FMU states) against every kind and version: no crash, an error
status for every illegal call, success for every legal call that computes nothing. Here without sanitizers and a
few hundred sequences; `make test-sanitize` runs more under ASan, UBSan and LSan."""
from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest

import elgen
from conftest import PAPER

fmpy = pytest.importorskip("fmpy")
from fmu_support import write_fuzz_meta, write_fuzz_meta3  # noqa: E402

FUZZ_C = Path(__file__).parent / "csrc" / "fmu_fuzz.c"
FUZZ3_C = Path(__file__).parent / "csrc" / "fmu_fuzz3.c"
CASES = {"controller": ("sim3_adaptive", "controller", "cs", ()),
         "network": ("sim2_directed", "network", "cs", ()),
         "network_me": ("sim1_undirected", "network", "me", ()),
         "network_me_periodic": ("sim2_directed", "network", "me", ("trigger.period=0.005",))}
CASES3 = {"controller_fmi3": ("sim3_adaptive", "controller"), "network_fmi3": ("sim2_directed", "network")}

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")


def compile_fuzz(exe: Path, flags=(), source: Path = FUZZ_C) -> Path:
    inc = Path(fmpy.__file__).parent / "c-code"
    proc = subprocess.run(["gcc", "-O1", "-g", *flags, "-Wall", "-Wextra", "-Werror", f"-I{inc}", "-o", str(exe),
                           str(source), "-ldl", "-lm"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return exe


def prepare(case: str, tmp_path: Path, **export):
    """(binary, guid, metadata file) of one case's FMU (CASES: FMI 2.0, CASES3: FMI 3.0)."""
    if case in CASES3:
        name, kind = CASES3[case]
        interface, ov, version = "cs", (), 3
    else:
        (name, kind, interface, ov), version = CASES[case], 2
    spec = elgen.load_spec(PAPER / f"{name}.toml", list(ov))
    f = elgen.export_fmu(spec, kind, interface=interface, fmi_version=version, out=tmp_path / f"{case}.fmu", **export)
    unz = tmp_path / f"{case}_u"
    with zipfile.ZipFile(f.path) as zf:
        zf.extractall(unz)
    meta = tmp_path / f"{case}.meta"
    if version == 3:
        write_fuzz_meta3(spec, kind, meta)
        return unz / "binaries" / "x86_64-linux" / f"{f.model_identifier}.so", f.guid, meta
    write_fuzz_meta(spec, kind, interface, meta)
    return unz / "binaries" / "linux64" / f"{f.model_identifier}.so", f.guid, meta


def parse(out: str) -> dict:
    words = out.split()
    return {words[k]: int(words[k + 1]) for k in range(0, len(words) - 1, 2)}


@pytest.mark.parametrize("case", list(CASES))
def test_call_sequence_fuzz(case, tmp_path):
    exe = compile_fuzz(tmp_path / "fmu_fuzz")
    so, guid, meta = prepare(case, tmp_path)
    proc = subprocess.run([str(exe), str(so), guid, str(meta), "300", "24"], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr[-4000:]
    n = parse(proc.stdout)
    assert n["sequences"] == 300 and n["accepted_illegal"] == 0 and n["failed_sure"] == 0
    assert n["illegal"] > 1000 and n["errors"] >= n["illegal"] and n["calls"] > 10000
    assert n["restores"] > 10                       # FMU states were restored and the sequences went on


@pytest.mark.parametrize("case", list(CASES3))
def test_call_sequence_fuzz_fmi3(case, tmp_path):
    exe = compile_fuzz(tmp_path / "fmu_fuzz3", source=FUZZ3_C)
    so, token, meta = prepare(case, tmp_path)
    proc = subprocess.run([str(exe), str(so), token, str(meta), "300", "25"], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr[-4000:]
    n = parse(proc.stdout)
    assert n["sequences"] == 300 and n["accepted_illegal"] == 0 and n["failed_sure"] == 0
    assert n["illegal"] > 1000 and n["errors"] >= n["illegal"] and n["calls"] > 10000 and n["restores"] > 10
