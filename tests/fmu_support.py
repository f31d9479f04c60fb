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
