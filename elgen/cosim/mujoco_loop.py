"""The MuJoCo co-simulation loop in C (csrc/elgen_mjloop.c): found, compiled, cached and called.

The loop is compiled once per MuJoCo version and compiler against the headers and the library that the
installed ``mujoco`` package ships (``mujoco/include/mujoco/mujoco.h``, ``mujoco/libmujoco.so.*``), or those
under ``$ELGEN_MUJOCO_DIR`` (a folder with ``include/mujoco/mujoco.h`` and ``lib/`` or the library itself).
It is cached as ``<codegen root>/.mujoco_loop/libelgen_mjloop_<hash>.so`` with a checksum; it does not
depend on a build: the controller API of the spec's build is reached through a function pointer
(``elgen_controllers_step``). The mjModel and mjData are the Python bindings' own, so the library must be
the one the bindings loaded: a header or library whose version differs from ``mujoco.mj_version()`` is
refused. When anything is missing, :func:`loop_library` raises :class:`LoopUnavailable` with the reason
and ``elgen cosim`` says so in one line and steps MuJoCo from Python.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import re
import tempfile
import threading
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

ENV_DIR = "ELGEN_MUJOCO_DIR"
SOURCE = "elgen_mjloop.c"
CACHE = ".mujoco_loop"
STATUS = {0: "ok", 1: "diverged", 2: "zeno_suspected", 4: "event_limit", 5: "interrupted", 6: "bad_input",
          8: "controller"}

_d, _ll, _vp = ctypes.c_double, ctypes.c_longlong, ctypes.c_void_p
_LOADED: dict[str, ctypes.CDLL] = {}


class LoopUnavailable(Exception):
    """The C loop cannot be built or loaded here (the reason is the message)."""


class LoopStruct(ctypes.Structure):
    """elgen_mjloop of csrc/elgen_mjloop.c, field for field."""
    _fields_ = [("m", _vp), ("d", _vp), ("ctrl", _vp), ("ctrl_stride", _ll), ("n", _ll), ("p", _ll), ("nm", _ll),
                ("nx", _ll), ("nc", ctypes.POINTER(_ll)), ("step", _vp), ("internal", _vp), ("memory", _vp),
                ("q0", ctypes.POINTER(_d)), ("indptr", ctypes.POINTER(_ll)), ("indices", ctypes.POINTER(_ll)),
                ("weights", ctypes.POINTER(_d)), ("nsteps", _ll), ("stride", _ll), ("every", _ll), ("h", _d),
                ("t_end", _d), ("bound", _d), ("zeno_events", _ll), ("max_events", _ll), ("cap", _ll),
                ("t_out", ctypes.POINTER(_d)), ("x_out", ctypes.POINTER(_d)), ("tau_out", ctypes.POINTER(_d)),
                ("mem_out", ctypes.POINTER(_d)), ("ev_agent", ctypes.POINTER(_ll)), ("ev_step", ctypes.POINTER(_ll)),
                ("ev_time", ctypes.POINTER(_d)), ("tau_held", ctypes.POINTER(_d)), ("events", ctypes.POINTER(ctypes.c_int)),
                ("peak", ctypes.POINTER(_d)), ("tau_max", ctypes.POINTER(_d)), ("sat_on", ctypes.POINTER(ctypes.c_ubyte)),
                ("sat_since", ctypes.POINTER(_d)), ("sat_time", ctypes.POINTER(_d)),
                ("n_out", _ll), ("n_events", _ll), ("steps", _ll), ("t_final", _d), ("status", ctypes.c_int),
                ("ctrl_status", ctypes.c_int), ("status_agent", _ll), ("status_time", _d), ("progress_t", _d),
                ("stop", ctypes.c_int), ("message", ctypes.c_char * 256)]


@dataclass(frozen=True)
class MujocoInstall:
    include: Path        # the folder holding mujoco/mujoco.h
    library: Path        # libmujoco.so.<version>
    version: int         # mjVERSION_HEADER, e.g. 4002000


def _header_version(header: Path) -> int | None:
    m = re.search(r"#define\s+mjVERSION_HEADER\s+(\d+)", header.read_text(errors="replace"))
    return int(m.group(1)) if m else None


def find_mujoco(mujoco_module=None) -> MujocoInstall:
    """The headers and library to build the loop against; LoopUnavailable says what is missing."""
    if mujoco_module is None:
        import mujoco as mujoco_module
    base = os.environ.get(ENV_DIR)
    where = f"${ENV_DIR} = {base}" if base else "the mujoco package"
    root = Path(base).expanduser() if base else Path(mujoco_module.__file__).resolve().parent
    header = root / "include" / "mujoco" / "mujoco.h"
    if not header.is_file():
        raise LoopUnavailable(f"no MuJoCo headers in {where} ({header} not found)")
    libs = sorted(p for d in (root, root / "lib") if d.is_dir() for p in d.glob("libmujoco.so*") if p.is_file())
    if not libs:
        raise LoopUnavailable(f"no libmujoco.so in {where} ({root})")
    version = _header_version(header)
    runtime = int(mujoco_module.mj_version())
    if version != runtime:
        raise LoopUnavailable(f"the MuJoCo headers in {where} are version {version}, the mujoco package runs "
                              f"{runtime}: the loop must use the library the package loaded")
    return MujocoInstall(include=header.parent.parent, library=libs[-1], version=version)


def _source() -> str:
    return resources.files("elgen.cosim").joinpath("csrc", SOURCE).read_text(encoding="utf-8")


def compile_against_mujoco(source: str, name: str, root: Path | None = None, mujoco_module=None) -> ctypes.CDLL:
    """C text ``source`` compiled against the MuJoCo headers and library (find_mujoco) into the cache under
    ``root`` as lib<name>_<hash>.so (once per text, MuJoCo and compiler) and loaded; LoopUnavailable when the
    headers, the library or a working compiler cannot be found."""
    from ..codegen import cache
    from ..codegen.compiler import CFLAGS, find_compiler
    from ..errors import BuildError
    if mujoco_module is None:
        import mujoco as mujoco_module
    inst = find_mujoco(mujoco_module)
    try:
        cc = find_compiler()
    except BuildError as exc:
        raise LoopUnavailable(str(exc)) from None
    flags = [f for f in cc.cflags if f in CFLAGS]          # not $ELGEN_CFLAGS_EXTRA: this library is loaded here
    key = hashlib.sha256("\0".join([source, str(inst.include), str(inst.library), str(inst.version),
                                    " ".join(cc.command), cc.version, *flags]).encode()).hexdigest()[:16]
    folder = cache.root_folder(root) / CACHE
    lib_path = folder / f"lib{name}_{key}.so"
    if str(lib_path) in _LOADED:
        return _LOADED[str(lib_path)]
    if not cache.fmu_binary_ok(lib_path):
        try:
            folder.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory(prefix=".build-", dir=folder) as tmp:
                (Path(tmp) / f"{name}.c").write_text(source)
                out = Path(tmp) / lib_path.name
                cc._run([*cc.command, *flags, "-I", str(inst.include), "-o", str(out), f"{name}.c", "-shared",
                         str(inst.library), f"-Wl,-rpath,{inst.library.parent}", "-lm"], tmp)
                cache.store_fmu_binary(out, lib_path)
        except BuildError as exc:
            raise LoopUnavailable(f"compiling {name}.c against MuJoCo failed: {str(exc).splitlines()[0]}") from None
        except OSError as exc:
            raise LoopUnavailable(f"cannot write {lib_path.name} into {folder}: {exc}") from None
    try:
        lib = ctypes.CDLL(str(lib_path), mode=getattr(os, "RTLD_LOCAL", 0))
    except OSError as exc:
        raise LoopUnavailable(f"cannot load {lib_path}: {exc}") from None
    _LOADED[str(lib_path)] = lib
    return lib


def loop_library(root: Path | None = None, mujoco_module=None) -> ctypes.CDLL:
    """The compiled loop (csrc/elgen_mjloop.c, built once into the cache under ``root``, the codegen root);
    LoopUnavailable when the MuJoCo headers or library, or a working compiler, cannot be found."""
    if mujoco_module is None:
        import mujoco as mujoco_module
    lib = compile_against_mujoco(_source(), "elgen_mjloop", root, mujoco_module)
    lib.elgen_mjloop_version.restype = ctypes.c_int
    lib.elgen_mjloop_size.restype = _ll
    if lib.elgen_mjloop_version() != int(mujoco_module.mj_version()):
        raise LoopUnavailable(f"the loop library runs MuJoCo {lib.elgen_mjloop_version()}, the package "
                              f"{mujoco_module.mj_version()}")
    if lib.elgen_mjloop_size() != ctypes.sizeof(LoopStruct):
        raise LoopUnavailable(f"the loop struct has {lib.elgen_mjloop_size()} bytes, the binding "
                              f"{ctypes.sizeof(LoopStruct)}")
    lib.elgen_mjloop_run.restype = ctypes.c_int
    lib.elgen_mjloop_run.argtypes = [ctypes.POINTER(LoopStruct)] + [ctypes.POINTER(_ll)] * 2 + [ctypes.POINTER(_d)] * 2
    return lib


@dataclass
class LoopRun:
    """What a loop (C or Python) produced: the buffers' first n_out rows and the event log."""
    t: np.ndarray
    x: np.ndarray
    tau: np.ndarray
    mem: np.ndarray
    ev_agent: np.ndarray
    ev_time: np.ndarray
    ev_step: np.ndarray
    steps: int
    t_final: float
    status: str
    message: str
    status_agent: int | None
    status_time: float | None
    wall_s: float


def _p(a: np.ndarray, kind=_d):
    return a.ctypes.data_as(ctypes.POINTER(kind))


def run_c(lib: ctypes.CDLL, plant, fleet, *, nsteps: int, stride: int, every: int, h: float, t_end: float,
          bound: float, zeno_events: int, max_events: int, nx: int, held, progress=None) -> LoopRun:
    """The loop of elgen/cosim/run.py in C, from MuJoCo's current state (set by the caller) and the fleet's
    controllers as initialised; ``progress(t)`` is called about every 5 s while it runs. A controller error
    is raised as ControllerError as the Python loop raises it."""
    import time
    from .controller import STATUS as CTRL_STATUS
    from .controller import ControllerError
    n, p, nm = fleet.n, fleet.p, fleet.nm
    cap = nsteps // stride + 3
    t_buf, x_buf = np.empty(cap), np.empty((cap, n, nx))
    tau_buf, mem_buf = np.empty((cap, n, p)), np.empty((cap, n, max(nm, 1)))
    ev_agent, ev_step, ev_time = np.empty(max_events, np.int64), np.empty(max_events, np.int64), np.empty(max_events)
    nc = np.ascontiguousarray(fleet.ncs, np.int64)
    scratch = [np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n * p), np.empty(n * p)]
    flib = fleet.lib
    addr = lambda f: ctypes.cast(f, _vp).value      # noqa: E731
    L = LoopStruct(m=plant.model._address, d=plant.data._address, ctrl=fleet._base.value, ctrl_stride=fleet._stride,
                   n=n, p=p, nm=nm, nx=nx, nc=_p(nc, _ll), step=addr(flib.elgen_controllers_step),
                   internal=addr(flib.elgen_controller_internal), memory=addr(flib.elgen_controller_memory),
                   q0=_p(fleet.q0), indptr=_p(fleet.indptr, _ll), indices=_p(fleet.indices, _ll),
                   weights=_p(fleet.weights), nsteps=nsteps, stride=stride, every=every, h=h, t_end=t_end,
                   bound=bound, zeno_events=zeno_events, max_events=max_events, cap=cap, t_out=_p(t_buf),
                   x_out=_p(x_buf), tau_out=_p(tau_buf), mem_out=_p(mem_buf), ev_agent=_p(ev_agent, _ll),
                   ev_step=_p(ev_step, _ll), ev_time=_p(ev_time), tau_held=_p(fleet.tau),
                   events=ctypes.cast(fleet._events, ctypes.POINTER(ctypes.c_int)), peak=_p(held.peak),
                   tau_max=_p(held.tau_max) if held.tau_max is not None else None,
                   sat_on=_p(held.sat_on, ctypes.c_ubyte), sat_since=_p(held.sat_since), sat_time=_p(held.sat_time))
    done = threading.Event()

    def work():
        try:
            lib.elgen_mjloop_run(ctypes.byref(L), _p(scratch[0], _ll), _p(scratch[1], _ll), _p(scratch[2]),
                                 _p(scratch[3]))
        finally:
            done.set()

    t0 = time.perf_counter()
    threading.Thread(target=work, daemon=True, name="elgen-mjloop").start()
    interrupted = False
    last = t0
    while True:                         # the buffers must outlive the C call in every case
        try:
            if done.wait(0.2):
                break
            if progress is not None and time.perf_counter() - last > 5.0:
                last = time.perf_counter()
                progress(float(L.progress_t))
        except KeyboardInterrupt:
            L.stop = 1
            interrupted = True
    wall = time.perf_counter() - t0
    if interrupted:
        raise KeyboardInterrupt
    status = STATUS.get(int(L.status), f"status_{int(L.status)}")
    message = L.message.decode(errors="replace")
    agent = int(L.status_agent) or None
    if status == "controller":
        err = ControllerError(CTRL_STATUS.get(int(L.ctrl_status), str(int(L.ctrl_status))),
                              f"step at t = {float(L.status_time)!r}", tau=fleet.tau.copy(), agent=agent)
        if int(L.n_out) == 0:           # the first call failed: the Python loop raises there too
            raise err
        status, message = "diverged", str(err)
    if status == "bad_input":
        from ..errors import RunError
        raise RunError(f"the MuJoCo C loop refused the run: {message}")
    N, E = int(L.n_out), int(L.n_events)
    return LoopRun(t=t_buf[:N].copy(), x=x_buf[:N].copy(), tau=tau_buf[:N].copy(), mem=mem_buf[:N, :, :nm].copy(),
                   ev_agent=ev_agent[:E].copy(), ev_time=ev_time[:E].copy(), ev_step=ev_step[:E].copy(),
                   steps=int(L.steps), t_final=float(L.t_final), status=status, message=message,
                   status_agent=agent if status != "ok" else None,
                   status_time=float(L.status_time) if status != "ok" else None, wall_s=wall)
