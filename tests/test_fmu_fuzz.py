"""The call-sequence fuzz of the FMI 2.0 FMUs (tests/csrc/fmu_fuzz.c): random legal and illegal sequences of the
FMI calls with random values (NaN, infinities, out-of-range parameters, unknown value references, NULL pointers,
wrong sizes, corrupted FMU states) against every kind: no crash, and an error status for every illegal call.
Here without sanitizers and a few hundred sequences; `make test-sanitize` runs more under ASan and LSan."""
from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest

import elgen
from conftest import PAPER

fmpy = pytest.importorskip("fmpy")
from fmu_support import write_fuzz_meta  # noqa: E402

FUZZ_C = Path(__file__).parent / "csrc" / "fmu_fuzz.c"
CASES = {"controller": ("sim3_adaptive", "controller", "cs", ()),
         "network": ("sim2_directed", "network", "cs", ()),
         "network_me": ("sim1_undirected", "network", "me", ()),
         "network_me_periodic": ("sim2_directed", "network", "me", ("trigger.period=0.005",))}

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")


def compile_fuzz(exe: Path, flags=()) -> Path:
    inc = Path(fmpy.__file__).parent / "c-code"
    proc = subprocess.run(["gcc", "-O1", "-g", *flags, "-Wall", "-Wextra", "-Werror", f"-I{inc}", "-o", str(exe),
                           str(FUZZ_C), "-ldl", "-lm"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return exe


def prepare(case: str, tmp_path: Path, **export):
    """(binary, guid, metadata file) of one case's FMU."""
    name, kind, interface, ov = CASES[case]
    spec = elgen.load_spec(PAPER / f"{name}.toml", list(ov))
    f = elgen.export_fmu(spec, kind, interface=interface, out=tmp_path / f"{case}.fmu", **export)
    unz = tmp_path / f"{case}_u"
    with zipfile.ZipFile(f.path) as zf:
        zf.extractall(unz)
    meta = tmp_path / f"{case}.meta"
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
