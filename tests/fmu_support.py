"""Helpers of the FMU tests: FMPy's FMI 2.0 logger, the metadata of the call-sequence fuzz.

FMPy formats the variadic FMI 2.0 log messages in a native proxy that keeps ONE Python callback per process
(fmpy.logging.addLoggerProxy); ``simulate_fmu(..., logger=f)`` points it at a callback that is freed when the
call returns, and the next message of any FMU then jumps into freed memory. ``callbacks()`` points the proxy
at a fresh callback kept alive for the session (printing, as FMPy's default, so capsys sees the messages)."""
from __future__ import annotations

from ctypes import byref
from pathlib import Path

from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE, printLogMessage)
from fmpy import calloc, free
from fmpy.logging import addLoggerProxy

_KEPT: list = []


def callbacks() -> fmi2CallbackFunctions:
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(printLogMessage)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(byref(cb))
    _KEPT.append(cb)
    return cb


def write_fuzz_meta(spec, kind: str, interface: str, path) -> None:
    """The variables of an FMU as tests/csrc/fmu_fuzz.c reads them: interface, kind, h, the continuous states and
    event indicators, then per Real value reference its causality and valid set, per Integer its causality,
    valid set and start value, the number of Booleans (codes of elgen_fmu_model.h)."""
    from elgen.fmu.variables import build_layout
    lay = build_layout(spec, kind, 1, interface)
    caus = {"parameter": 0, "input": 1, "output": 2, "local": 3}
    lines = [interface, kind, f"h {spec.simulation.step!r} nx {len(lay.x_vr)} nz {lay.n_indicators}",
             f"real {len(lay.by_type('Real'))}"]
    lines += [f"{caus[v.causality]} {v.valid}" for v in lay.by_type("Real")]
    lines.append(f"int {len(lay.by_type('Integer'))}")
    lines += [f"{caus[v.causality]} {v.valid} {int(v.start or 0)}" for v in lay.by_type("Integer")]
    lines.append(f"bool {len(lay.by_type('Boolean'))}")
    Path(path).write_text("\n".join(lines) + "\n")


def write_fuzz_meta3(spec, kind: str, path) -> None:
    """The FMI 3.0 variables as tests/csrc/fmu_fuzz3.c reads them: kind, h, then per value reference its type
    (0 time, 1 Float64, 2 Int32, 3 Boolean), causality (0 parameter, 1 input, 2 output, 3 local, 4 independent),
    element count, start value (Int32 parameters) and the valid set of each element."""
    from elgen.fmu.description3 import Fmi3Layout
    from elgen.fmu.variables import build_layout
    lay = build_layout(spec, kind, 1, "cs")
    lay3 = Fmi3Layout.of(lay)
    types = {"time": 0, "Float64": 1, "Int32": 2, "Boolean": 3}
    caus = {"parameter": 0, "input": 1, "output": 2, "local": 3, "independent": 4}
    by_vr = {t: {v.vr: v for v in lay.by_type(t)} for t in ("Real", "Integer", "Boolean")}
    back = {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean"}
    rows = []
    for v in lay3.variables:
        if v.type == "time":
            rows.append("0 4 1 0 0")
            continue
        valid = [by_vr[back[v.type]][e].valid for e in v.elements]
        start = int(v.starts[0]) if v.type == "Int32" and v.starts else 0
        rows.append(f"{types[v.type]} {caus[v.causality]} {len(v.elements)} {start} " + " ".join(map(str, valid)))
    n_el = sum(max(len(v.elements), 1) for v in lay3.variables)
    Path(path).write_text(f"{kind} h {spec.simulation.step!r} vars {len(lay3.variables)} elements {n_el}\n"
                          + "\n".join(rows) + "\n")
