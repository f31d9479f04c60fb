"""ctypes wrapper of the per-agent controller API (elgen_controller.h) of a compiled build.

``elgen.controller(spec, agent=i)`` gives follower i's event-triggered controller with the spec's
parameters, gains and initial internal states; ``.step(t, q, dq, sq, sv) -> (tau, event)``.
``elgen.controllers(spec)`` gives every follower's, stepped together with the spec's graph.
"""
from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

from ..errors import RunError, SpecError

MODES = {"sampled": 0, "external": 1}
STATUS = {0: "ok", 1: "not_finite", 2: "bad_time", 3: "nan", 4: "uninitialised", 5: "bad_argument"}
_MEANING = {"not_finite": "an input is NaN or infinite", "bad_time": "t is not finite or before the previous call",
            "nan": "the trigger, the input or the internal states evaluated to NaN/inf",
            "uninitialised": "the controller was not initialised", "bad_argument": "a null pointer or bad mode"}

_dbl_p = ctypes.POINTER(ctypes.c_double)
_ll_p = ctypes.POINTER(ctypes.c_longlong)


class ControllerError(RunError):
    """A controller call returned an error status; the controller's state is unchanged."""

    def __init__(self, status: str, where: str, tau: np.ndarray | None = None, agent: int | None = None):
        self.status, self.tau, self.agent = status, tau, agent
        who = f"follower {agent}: " if agent is not None else ""
        super().__init__(f"{who}{where}: {status} ({_MEANING.get(status, 'error')}); the held input is unchanged")


def _declare(lib) -> None:
    if getattr(lib, "_elgen_ctrl_declared", False):
        return
    vp = ctypes.c_void_p
    lib.elgen_controller_sizes.argtypes = [_ll_p]
    lib.elgen_controller_init.argtypes = [vp, _dbl_p, _dbl_p, _dbl_p, ctypes.c_double, ctypes.c_int]
    lib.elgen_controller_init_structure.argtypes = [vp, ctypes.c_int, _dbl_p, _dbl_p, _dbl_p, ctypes.c_double,
                                                    ctypes.c_int]
    lib.elgen_controller_init_structure.restype = ctypes.c_int
    lib.elgen_controller_structure_sizes.argtypes = [ctypes.c_int, _ll_p]
    lib.elgen_controller_step.argtypes = [vp, ctypes.c_double, _dbl_p, _dbl_p, _dbl_p, _dbl_p, _dbl_p,
                                          ctypes.POINTER(ctypes.c_int)]
    lib.elgen_controller_rate.argtypes = [vp, ctypes.c_double, _dbl_p, _dbl_p, _dbl_p, _dbl_p, _dbl_p, _dbl_p]
    lib.elgen_controller_set_internal.argtypes = [vp, _dbl_p]
    lib.elgen_controller_set_saturation.argtypes = [vp, _dbl_p]
    lib.elgen_controller_events.argtypes = [vp]
    lib.elgen_controller_events.restype = ctypes.c_longlong
    for name in ("elgen_controller_tau", "elgen_controller_memory", "elgen_controller_internal"):
        getattr(lib, name).argtypes = [vp]
        getattr(lib, name).restype = _dbl_p
    lib.elgen_neighbour_sums.argtypes = [_dbl_p, _dbl_p, ctypes.c_longlong, _dbl_p, _dbl_p, _dbl_p, _dbl_p, _dbl_p]
    lib.elgen_controllers_step.argtypes = [vp, ctypes.c_longlong, ctypes.c_double, _dbl_p, _dbl_p, _dbl_p,
                                           _ll_p, _ll_p, _dbl_p, _dbl_p, ctypes.POINTER(ctypes.c_int), _ll_p]
    lib.elgen_controllers_rate.argtypes = [vp, ctypes.c_longlong, ctypes.c_double, _dbl_p, _dbl_p, _dbl_p, _dbl_p,
                                           _ll_p, _ll_p, _dbl_p, _dbl_p, _ll_p]
    for name in ("elgen_controller_init", "elgen_controller_step", "elgen_controller_rate",
                 "elgen_controller_set_internal", "elgen_controller_set_saturation", "elgen_controllers_step",
                 "elgen_controllers_rate"):
        getattr(lib, name).restype = ctypes.c_int
    lib._elgen_ctrl_declared = True


def _vec(a, n: int, what: str) -> np.ndarray:
    v = np.ascontiguousarray(np.asarray(a, dtype=float).reshape(-1))
    if v.size != n:
        raise SpecError(f"{what} has {v.size} entries, expected {n}")
    return v


def _p(a: np.ndarray):
    return a.ctypes.data_as(_dbl_p)


class ControllerSizes:
    """Sizes of the build's controller (``structure``: of that structure of a mixed build)."""

    def __init__(self, lib, structure: int | None = None):
        _declare(lib)
        out = (ctypes.c_longlong * 6)()
        if structure is None:
            lib.elgen_controller_sizes(out)
        else:
            lib.elgen_controller_structure_sizes(int(structure), out)
            if out[0] < 0:
                raise SpecError(f"this library has no agent structure {structure}")
        self.p, self.nc, self.nm, self.npar, self.nk, self.struct_bytes = (int(v) for v in out)


class Controller:
    """One follower's controller (an ``elgen_controller`` struct owned by this object)."""

    def __init__(self, build, par, gains, xc0=None, t0: float = 0.0, mode: str = "sampled", agent: int | None = None,
                 structure: int = 0):
        if mode not in MODES:
            raise SpecError(f"unknown controller mode {mode!r}: expected one of {', '.join(MODES)}")
        self.build, self.mode, self.agent, self.structure = build, mode, agent, int(structure)
        self.lib = build.load()
        self.sizes = sz = ControllerSizes(self.lib, self.structure)
        self._buf = (ctypes.c_double * ((sz.struct_bytes + 7) // 8))()
        self._ptr = ctypes.cast(self._buf, ctypes.c_void_p)
        par, gains = _vec(par, sz.npar, "par"), _vec(gains, sz.nk, "gains")
        xc = _vec(np.zeros(sz.nc) if xc0 is None else xc0, sz.nc, "xc0") if sz.nc else np.zeros(1)
        st = STATUS.get(self.lib.elgen_controller_init_structure(self._ptr, self.structure, _p(par), _p(gains), _p(xc),
                                                                 float(t0), MODES[mode]))
        if st != "ok":
            raise ControllerError(st, "init", agent=agent)
        self._tau = np.zeros(sz.p)
        self._ev = ctypes.c_int(0)

    @property
    def p(self) -> int:
        return self.sizes.p

    def step(self, t: float, q, dq, sq, sv) -> tuple[np.ndarray, bool]:
        """One sampling instant: the held input from t on and whether an event happened at t."""
        p = self.sizes.p
        args = [_vec(a, p, nm) for a, nm in ((q, "q"), (dq, "dq"), (sq, "sq"), (sv, "sv"))]
        tau = np.empty(p)
        st = self.lib.elgen_controller_step(self._ptr, float(t), *(_p(a) for a in args), _p(tau), ctypes.byref(self._ev))
        if st != 0:
            raise ControllerError(STATUS.get(st, str(st)), f"step at t = {t!r}", tau=tau, agent=self.agent)
        return tau, bool(self._ev.value)

    def rate(self, q, dq, xc, sq, sv, t: float = 0.0) -> np.ndarray:
        """ẋc at (q, dq, xc, sq, sv) and time t with the held input and memory (for a plant that integrates xc
        itself; t matters only to a dynamic or custom trigger's η)."""
        sz = self.sizes
        out = np.zeros(max(sz.nc, 1))
        args = [_vec(q, sz.p, "q"), _vec(dq, sz.p, "dq"), _vec(xc, sz.nc, "xc") if sz.nc else np.zeros(1),
                _vec(sq, sz.p, "sq"), _vec(sv, sz.p, "sv")]
        st = self.lib.elgen_controller_rate(self._ptr, float(t), *(_p(a) for a in args), _p(out))
        if st != 0:
            raise ControllerError(STATUS.get(st, str(st)), "rate", agent=self.agent)
        return out[:sz.nc]

    def set_saturation(self, tau_max) -> None:
        """Clamp every held input sampled from now on to ±tau_max (ELGEN_P positive numbers); None: off."""
        arr = None if tau_max is None else _vec(np.broadcast_to(np.asarray(tau_max, float), (self.sizes.p,)),
                                                self.sizes.p, "tau_max")
        st = self.lib.elgen_controller_set_saturation(self._ptr, None if arr is None else _p(arr))
        if st != 0:
            raise ControllerError(STATUS.get(st, str(st)), "set_saturation", agent=self.agent)

    def set_internal(self, xc) -> None:
        if self.sizes.nc == 0:
            return
        st = self.lib.elgen_controller_set_internal(self._ptr, _p(_vec(xc, self.sizes.nc, "xc")))
        if st != 0:
            raise ControllerError(STATUS.get(st, str(st)), "set_internal", agent=self.agent)

    def _read(self, name: str, size: int) -> np.ndarray:
        if size == 0:
            return np.zeros(0)
        ptr = getattr(self.lib, name)(self._ptr)
        return np.ctypeslib.as_array(ptr, shape=(size,)).copy()

    @property
    def tau(self) -> np.ndarray:
        return self._read("elgen_controller_tau", self.sizes.p)

    @property
    def memory(self) -> np.ndarray:
        return self._read("elgen_controller_memory", self.sizes.nm)

    @property
    def internal(self) -> np.ndarray:
        """μ_i (variable_gain) or Θ̂_i (adaptive); empty for constant_gain."""
        return self._read("elgen_controller_internal", self.sizes.nc)

    @property
    def events(self) -> int:
        """Events so far, the first call (t0) included."""
        return int(self.lib.elgen_controller_events(self._ptr))


def neighbour_sums(lib, q_i, dq_i, q_nb, dq_nb, weights) -> tuple[np.ndarray, np.ndarray]:
    """s_q,i, s_v,i by the library's elgen_neighbour_sums (dq_nb None: all neighbours at rest)."""
    _declare(lib)
    q_i = np.ascontiguousarray(q_i, float)
    p = q_i.size
    q_nb = np.ascontiguousarray(np.asarray(q_nb, float).reshape(-1, p))
    a = np.ascontiguousarray(weights, float).reshape(-1)
    sq, sv = np.empty(p), np.empty(p)
    dqn = None if dq_nb is None else np.ascontiguousarray(np.asarray(dq_nb, float).reshape(-1, p))
    lib.elgen_neighbour_sums(_p(q_i), _p(np.ascontiguousarray(dq_i, float)), len(a), _p(q_nb),
                             None if dqn is None else _p(dqn), _p(a), _p(sq), _p(sv))
    return sq, sv


class Fleet:
    """Every follower's controller, stepped together (one C call) with the spec's graph."""

    def __init__(self, build, ri, csr, t0: float = 0.0, mode: str = "sampled"):
        self.build = build
        self.lib = build.load()
        sz = ControllerSizes(self.lib)
        self.n, self.p, self.nc, self.nm = ri.x0.shape[0], sz.p, sz.nc, sz.nm
        structure = np.asarray(getattr(ri, "structure", np.zeros(self.n, np.int64)))
        self.ncs = np.array([ControllerSizes(self.lib, int(s)).nc for s in structure])   # each follower's nc
        words = (sz.struct_bytes + 7) // 8
        self._buf = (ctypes.c_double * (words * self.n))()
        base = ctypes.addressof(self._buf)
        self._stride = words * 8
        for i in range(self.n):
            xc = np.zeros(max(self.nc, 1))
            xc[:self.ncs[i]] = ri.x0[i, 2 * self.p:2 * self.p + self.ncs[i]]
            par, k = np.ascontiguousarray(ri.par[i]), np.ascontiguousarray(ri.gains[i])
            st = self.lib.elgen_controller_init_structure(ctypes.c_void_p(base + i * self._stride), int(structure[i]),
                                                          _p(par), _p(k), _p(xc), float(t0), MODES[mode])
            if st != 0:
                raise ControllerError(STATUS.get(st, str(st)), "init", agent=i + 1)
        self._base = ctypes.c_void_p(base)
        self.indptr = np.ascontiguousarray(csr[0], np.int64)
        self.indices = np.ascontiguousarray(csr[1], np.int64)
        self.weights = np.ascontiguousarray(csr[2], float)
        self.q0 = np.ascontiguousarray(ri.q0, float)
        self.tau = np.zeros((self.n, self.p))
        self._events = (ctypes.c_int * self.n)()
        self._bad = ctypes.c_longlong(-1)
        self._args_graph = (self.indptr.ctypes.data_as(_ll_p), self.indices.ctypes.data_as(_ll_p), _p(self.weights))

    def set_saturation(self, tau_max) -> None:
        """Clamp every follower's held inputs to ±tau_max ((n, p) or (p,)); None: off."""
        for i in range(self.n):
            arr = None if tau_max is None else np.ascontiguousarray(
                np.broadcast_to(np.asarray(tau_max, float), (self.n, self.p))[i])
            st = self.lib.elgen_controller_set_saturation(self.controller_ptr(i), None if arr is None else _p(arr))
            if st != 0:
                raise ControllerError(STATUS.get(st, str(st)), "set_saturation", agent=i + 1)

    def controller_ptr(self, i: int) -> ctypes.c_void_p:
        return ctypes.c_void_p(self._base.value + i * self._stride)

    def step(self, t: float, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Step every controller at t with the measured (n, p) q, dq; returns (tau (n, p), events (n,) bool).
        ``tau`` is this object's buffer, overwritten by the next step."""
        q = np.ascontiguousarray(q, float)
        dq = np.ascontiguousarray(dq, float)
        st = self.lib.elgen_controllers_step(self._base, self.n, float(t), _p(q), _p(dq), _p(self.q0),
                                             *self._args_graph, _p(self.tau), self._events, ctypes.byref(self._bad))
        if st != 0:
            raise ControllerError(STATUS.get(st, str(st)), f"step at t = {t!r}", tau=self.tau.copy(),
                                  agent=int(self._bad.value) + 1)
        return self.tau, np.frombuffer(self._events, dtype=np.intc).astype(bool)

    def bind(self, q: np.ndarray, dq: np.ndarray):
        """A step function ``f(t) -> (tau, events)`` reading the measured state from the fixed (n, p) C-contiguous
        buffers ``q``, ``dq`` (e.g. a simulator's state arrays) without per-call conversions."""
        for a in (q, dq):
            if a.dtype != np.float64 or not a.flags.c_contiguous or a.size != self.n * self.p:
                raise ValueError("bind needs C-contiguous float64 buffers of n*p values")
        fn = self.lib.elgen_controllers_step
        args = (self._base, ctypes.c_longlong(self.n))
        rest = (_p(q), _p(dq), _p(self.q0), *self._args_graph, _p(self.tau), self._events, ctypes.byref(self._bad))
        keep = (q, dq)
        events = np.frombuffer(self._events, dtype=np.intc)

        def step(t: float):
            st = fn(*args, ctypes.c_double(t), *rest)
            if st != 0:
                raise ControllerError(STATUS.get(st, str(st)), f"step at t = {t!r}", tau=self.tau.copy(),
                                      agent=int(self._bad.value) + 1)
            return self.tau, events
        step.buffers = keep   # type: ignore[attr-defined]
        return step

    def internal(self) -> np.ndarray:
        """(n, nc) internal states (a follower with fewer fills the first entries; NaN after them)."""
        out = np.full((self.n, self.nc), np.nan)
        for i in range(self.n):
            if self.ncs[i]:
                ptr = self.lib.elgen_controller_internal(self.controller_ptr(i))
                out[i, :self.ncs[i]] = np.ctypeslib.as_array(ptr, shape=(int(self.ncs[i]),))
        return out

    def memory(self) -> np.ndarray:
        """(n, nm) event memories."""
        nm = self.nm
        out = np.zeros((self.n, nm))
        for i in range(self.n):
            if nm:
                ptr = self.lib.elgen_controller_memory(self.controller_ptr(i))
                out[i] = np.ctypeslib.as_array(ptr, shape=(nm,))
        return out

    def set_internal(self, xc: np.ndarray) -> None:
        for i in range(self.n):
            if self.ncs[i]:
                st = self.lib.elgen_controller_set_internal(self.controller_ptr(i),
                                                            _p(np.ascontiguousarray(xc[i], float)))
                if st != 0:
                    raise ControllerError(STATUS.get(st, str(st)), "set_internal", agent=i + 1)

    def rates(self, q, dq, xc, t: float = 0.0) -> np.ndarray:
        """(n, nc) ẋc of every follower at the fleet state (q, dq, xc), each with its held input and the
        neighbour sums formed from q, dq (for a plant that integrates the controller states itself)."""
        out = np.zeros((self.n, max(self.nc, 1)))
        if not self.nc:
            return out[:, :0]
        q, dq, xc = (np.ascontiguousarray(np.nan_to_num(a), float) for a in (q, dq, xc))
        st = self.lib.elgen_controllers_rate(self._base, self.n, float(t), _p(q), _p(dq), _p(xc), _p(self.q0),
                                             *self._args_graph, _p(out), ctypes.byref(self._bad))
        if st != 0:
            raise ControllerError(STATUS.get(st, str(st)), "rate", agent=int(self._bad.value) + 1)
        return out

    def events(self) -> np.ndarray:
        return np.array([self.lib.elgen_controller_events(self.controller_ptr(i)) for i in range(self.n)])


def _spec_and_build(spec, build, codegen_dir, overrides):
    from ..codegen import codegen
    from ..spec import Spec, load_spec
    if not isinstance(spec, Spec):
        spec = load_spec(Path(spec), overrides)
    elif overrides:
        spec = spec.with_overrides(overrides)
    spec.require("controller", "trigger", "initial")
    return spec, (build if build is not None else codegen(spec, out=codegen_dir))


def controller(spec, agent: int = 1, *, mode: str = "sampled", t0: float = 0.0, build=None,
               codegen_dir=None, overrides=None) -> Controller:
    """Follower ``agent``'s (1-based) controller with the spec's parameters, gains and initial internal
    states, from the spec's compiled library (built if needed)."""
    from ..control import law_for_spec, runtime_inputs
    spec, b = _spec_and_build(spec, build, codegen_dir, overrides)
    if not isinstance(agent, (int, np.integer)) or not 1 <= int(agent) <= spec.n:
        raise SpecError(f"agent must be a follower index 1..{spec.n}, got {agent!r}", key="--agent")
    i = int(agent) - 1
    if spec.mixed:
        from ..control.inputs import fleet_inputs
        fi = fleet_inputs(spec, b.laws)
        s, law = int(fi.structure[i]), b.laws[int(fi.structure[i])]
        return Controller(b, fi.par[i, :law.npar], fi.gains[i, :law.nk], fi.x0[i, 2 * law.p:law.nx], t0=t0, mode=mode,
                          agent=int(agent), structure=s)
    law = b.law if b.law is not None else law_for_spec(spec)
    ri = runtime_inputs(spec, law)
    return Controller(b, ri.par[i], ri.gains[i], ri.x0[i, 2 * law.p:], t0=t0, mode=mode, agent=int(agent))


def controllers(spec, *, mode: str = "sampled", t0: float = 0.0, build=None, codegen_dir=None,
                overrides=None) -> Fleet:
    """Every follower's controller with the spec's numbers and graph (``Fleet.step(t, q, dq)``)."""
    from ..control import law_for_spec, runtime_inputs
    spec, b = _spec_and_build(spec, build, codegen_dir, overrides)
    if spec.mixed:
        from ..control.inputs import fleet_inputs
        return Fleet(b, fleet_inputs(spec, b.laws), spec.network.csr(), t0=t0, mode=mode)
    law = b.law if b.law is not None else law_for_spec(spec)
    return Fleet(b, runtime_inputs(spec, law), spec.network.csr(), t0=t0, mode=mode)
