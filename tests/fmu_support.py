"""FMPy's FMI 2.0 logger for the FMU tests.

FMPy formats the variadic FMI 2.0 log messages in a native proxy that keeps ONE Python callback per process
(fmpy.logging.addLoggerProxy); ``simulate_fmu(..., logger=f)`` points it at a callback that is freed when the
call returns, and the next message of any FMU then jumps into freed memory. ``callbacks()`` points the proxy
at a fresh callback kept alive for the session (printing, as FMPy's default, so capsys sees the messages)."""
from __future__ import annotations

from ctypes import byref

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
