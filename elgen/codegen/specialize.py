"""The fast path's functions: a hot function (closed loop, hold, trigger) with its parameter and gain
arithmetic done once per follower instead of at every call, and the parameters that are 0 for every follower
built in.

The function's instructions are replayed. A value that depends on the parameters and gains only (m2·d1·d2,
(m1+m2)·d1², β1²/μ²) is not recomputed at every call: where a state-dependent operation first needs it, it
becomes an entry of a new input vector ``pc``, and a second function ``<name>_pc(par, k) -> pc`` computes
those entries (the driver calls it once per follower and run). A value that depends on the time and the
parameters only (ω(t) = ω_a exp(−ω_k t)) likewise becomes an entry of an input ``tt``, computed by
``<name>_tt(t, pc) -> tt`` (the driver shares it between followers with equal pc at each instant).
Parameters fixed to 0 are constants: operations on constants only are
evaluated (by CasADi's numeric kernels, the arithmetic the C code would do), and the exact identities
x·0 = 0, x·1 = x, x ± 0 = x, 0 − x = −x, x ∓ (−y) = x ± y, x/1 = x, 0/x = 0 are applied (up to the sign of a zero result and
NaN propagation of an already non-finite state), so a gravity term times g0 = 0 drops out. Every other
operation is rebuilt as the same operation on the same operands with CasADi's on-the-fly simplification off
(it would re-associate (0.1·x)·3 into 0.3·x). The pair computes bit for bit what the general function
computes (tests/test_fast_path.py checks whole runs)."""
from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass

import casadi as ca


@contextmanager
def _no_simplification():
    before = ca.GlobalOptions.getSimplificationOnTheFly()
    ca.GlobalOptions.setSimplificationOnTheFly(False)
    try:
        yield
    finally:
        ca.GlobalOptions.setSimplificationOnTheFly(before)


class _Const(float):
    """A work value known at build time."""


@dataclass(frozen=True)
class _Par:
    """A work value that depends on the parameters only: entry ``k`` of the replay's parameter expressions."""
    k: int


def _is(v, c: float) -> bool:
    return isinstance(v, _Const) and float(v) == c


def _negated(v):
    """c when v is the state-dependent expression −c, else None."""
    if isinstance(v, ca.SX) and v.is_scalar() and v.is_op(ca.OP_NEG):
        return v.dep(0)
    return None


def _fold(op: int, a, b=None) -> _Const:
    if b is None:
        return _Const(float(ca.DM.unary(op, ca.DM(float(a)))))
    return _Const(float(ca.DM.binary(op, ca.DM(float(a)), ca.DM(float(b)))))


@dataclass(frozen=True)
class _Time:
    """A work value that depends on the time (and the parameters) only: entry ``k`` of the replay's time
    expressions, in t and the pc entries."""
    k: int


@dataclass(frozen=True)
class Specialized:
    fast: ca.Function          # the inputs of the original with "par" replaced by "pc" and "t" by "tt"
    pc: ca.Function            # pc(par, k) -> pc
    tt: ca.Function | None     # tt(t, pc) -> tt, when the original has an input "t"
    n_general: int             # instructions of the original
    n_fast: int                # of the fast function
    npc: int
    ntt: int


def _entry(k: int, prefix: str, slot: dict, syms: list, exprs: list, source: list):
    """The scalar symbol standing for value ``k`` (source[k]), made and recorded on first use."""
    if k not in slot:
        slot[k] = ca.SX.sym(f"{prefix}_{len(syms)}")
        syms.append(slot[k])
        exprs.append(source[k])
    return slot[k]


class _Replay:
    def __init__(self):
        self.exprs: list = []            # SX in the parameters, for the _Par values
        self.slot: dict[int, object] = {}  # _Par.k -> its pc entry (a scalar symbol)
        self.pc_syms: list = []
        self.pc_exprs: list = []
        self.t_exprs: list = []          # SX in t and pc entries, for the _Time values
        self.t_slot: dict[int, object] = {}
        self.tt_syms: list = []
        self.tt_exprs: list = []

    def par(self, expr) -> _Par:
        self.exprs.append(expr)
        return _Par(len(self.exprs) - 1)

    def sx(self, v):
        """A value as an operand of a state-dependent operation (a _Par becomes a pc entry)."""
        if isinstance(v, _Const):
            return ca.SX(float(v))
        if isinstance(v, _Par):
            return _entry(v.k, "pc", self.slot, self.pc_syms, self.pc_exprs, self.exprs)
        if isinstance(v, _Time):
            return _entry(v.k, "tt", self.t_slot, self.tt_syms, self.tt_exprs, self.t_exprs)
        return v

    def time(self, expr) -> _Time:
        self.t_exprs.append(expr)
        return _Time(len(self.t_exprs) - 1)

    def in_time(self, v):
        """A value as an operand of a time expression (a _Par becomes a pc entry)."""
        return self.t_exprs[v.k] if isinstance(v, _Time) else self.sx(v)

    def unary(self, op, a):
        if isinstance(a, _Const):
            return _fold(op, a)
        if isinstance(a, _Par):
            return self.par(ca.SX.unary(op, self.exprs[a.k]))
        if isinstance(a, _Time):
            return self.time(ca.SX.unary(op, self.t_exprs[a.k]))
        return ca.SX.unary(op, a)

    def binary(self, op, a, b):
        if isinstance(a, _Const) and isinstance(b, _Const):
            return _fold(op, a, b)
        if op == ca.OP_MUL:
            if _is(a, 0.0) or _is(b, 0.0):
                return _Const(0.0)
            if _is(a, 1.0):
                return b
            if _is(b, 1.0):
                return a
        elif op == ca.OP_ADD:
            if _is(a, 0.0):
                return b
            if _is(b, 0.0):
                return a
        elif op == ca.OP_SUB:
            if _is(b, 0.0):
                return a
            if _is(a, 0.0):
                return self.unary(ca.OP_NEG, b)
        elif op == ca.OP_DIV:
            if _is(b, 1.0):
                return a
            if _is(a, 0.0):
                return _Const(0.0)
        elif op == ca.OP_IF_ELSE_ZERO and isinstance(a, _Const):
            return b if float(a) != 0.0 else _Const(0.0)
        if op in (ca.OP_ADD, ca.OP_SUB) and _negated(b) is not None:   # a ∓ (−c) = a ± c, exactly
            return self.binary(ca.OP_SUB if op == ca.OP_ADD else ca.OP_ADD, a, _negated(b))
        if all(isinstance(v, (_Const, _Par)) for v in (a, b)):       # parameters (and constants) only
            ea = ca.SX(float(a)) if isinstance(a, _Const) else self.exprs[a.k]
            eb = ca.SX(float(b)) if isinstance(b, _Const) else self.exprs[b.k]
            return self.par(ca.SX.binary(op, ea, eb))
        if all(isinstance(v, (_Const, _Par, _Time)) for v in (a, b)):  # time (and parameters) only
            return self.time(ca.SX.binary(op, self.in_time(a), self.in_time(b)))
        return ca.SX.binary(op, self.sx(a), self.sx(b))


def specialize(f: ca.Function, zero: set[int], name: str, par: str = "par", gains: str = "k",
               time: str = "t") -> Specialized:
    """``f`` (an SX Function with inputs named ``par`` and ``gains``, constant over a run) as the fast pair:
    ``name``(…, pc, …) with ``par`` replaced by ``pc``, and ``name``_pc(par, gains) -> pc; the entries
    ``zero`` of par are fixed to 0. With an input ``time``, the values that depend on it and the parameters
    only (the threshold ω(t) = ω_a exp(−ω_k t)) are inputs ``tt`` of the fast function instead, computed by
    ``name``_tt(t, pc) -> tt: followers with equal pc share them at each instant."""
    names = f.name_in()
    ins = f.sx_in()
    ip = names.index(par) if par in names else None
    ik = names.index(gains) if gains in names else None
    it = names.index(time) if time in names else None
    if it is not None and ins[it].numel() != 1:
        raise ValueError(f"{f.name()}: input {time!r} is not a scalar")
    with _no_simplification():
        replay = _Replay()
        outs = [ca.SX.zeros(f.sparsity_out(i)) for i in range(f.n_out())]
        work: dict[int, object] = {}
        for k in range(f.n_instructions()):
            op = f.instruction_id(k)
            i_in = f.instruction_input(k)
            i_out = f.instruction_output(k)
            if op == ca.OP_INPUT:
                i, nz = i_in
                if i == ip:
                    work[i_out[0]] = _Const(0.0) if nz in zero else replay.par(ins[i].nz[nz])
                elif i == ik:
                    work[i_out[0]] = replay.par(ins[i].nz[nz])
                elif i == it:
                    work[i_out[0]] = replay.time(ins[i].nz[nz])
                else:
                    work[i_out[0]] = ins[i].nz[nz]
            elif op == ca.OP_OUTPUT:
                o, nz = i_out
                outs[o].nz[nz] = replay.sx(work[i_in[0]])
            elif op == ca.OP_CONST:
                work[i_out[0]] = _Const(f.instruction_constant(k))
            elif len(i_in) == 1:
                work[i_out[0]] = replay.unary(op, work[i_in[0]])
            elif len(i_in) == 2:
                work[i_out[0]] = replay.binary(op, work[i_in[0]], work[i_in[1]])
            else:
                raise ValueError(f"{f.name()}: instruction {k} (op {op}) cannot be specialised")
        ntt = len(replay.tt_exprs)           # (the tt expressions may add pc entries: take pc after them)
        npc = len(replay.pc_exprs)
        pc_used = ca.vertcat(*replay.pc_syms) if npc else ca.SX.sym("pc", 0)
        fast_ins = list(ins)
        fast_names = list(names)
        if ip is not None:
            fast_ins[ip], fast_names[ip] = pc_used, "pc"
        ttf = None
        if it is not None:
            fast_ins[it], fast_names[it] = (ca.vertcat(*replay.tt_syms) if ntt else ca.SX.sym("tt", 0)), "tt"
            ttf = ca.Function(name + "_tt", [ins[it], pc_used],
                              [ca.vertcat(*replay.tt_exprs) if ntt else ca.SX(0, 1)], ["t", "pc"], ["tt"])
        fast = ca.Function(name, fast_ins, outs, fast_names, f.name_out())
        par_sym = ins[ip] if ip is not None else ca.SX.sym("par", 0)
        k_sym = ins[ik] if ik is not None else ca.SX.sym("k", 0)
        pcf = ca.Function(name + "_pc", [par_sym, k_sym], [ca.vertcat(*replay.pc_exprs) if npc else ca.SX(0, 1)],
                          ["par", "k"], ["pc"])
    return Specialized(fast=fast, pc=pcf, tt=ttf, n_general=f.n_instructions(), n_fast=fast.n_instructions(),
                       npc=npc, ntt=ntt)
