"""Exact trigonometric-polynomial form of an SX Function: every output as a finite Fourier series
in the coordinates q with exact rational coefficients (and polynomial in further inputs such as q̇).

CasADi's constants are doubles, so they are exact rationals; an instruction list built from
+, −, ×, ÷ by constants, integer powers and sin/cos of integer combinations Σ n_k q_k is then
*exactly* a trigonometric polynomial. Each work value is kept as a Laurent polynomial in
x_k = e^{i q_k}: x^(−s)·(A + iB) with A, B polynomials over Q (python-flint ``fmpq_mpoly``), so
cos²q + sin²q = 1 and every other cancellation is exact. An operation outside this class (q outside
sin/cos, division by a non-constant, exp, …) raises NotTrig, and callers fall back to the general
interval evaluation (elgen.proof.sx_arb).

    ser = trig_outputs(f, q_input=0, poly_inputs=(1,))   # one {(α, e): (re, im)} per output nonzero

A series maps (α, e) — α the integer frequency vector of q, e the exponents of the polynomial
inputs — to the exact complex coefficient z with f = Σ z e^{iα·q} Πv^e (real f: z_{−α} = conj z_α).
"""
from __future__ import annotations

from fractions import Fraction

import casadi as ca
from flint import fmpq, fmpq_mpoly_ctx


class NotTrig(Exception):
    """The Function is not an exact trigonometric polynomial in q (with the reason)."""


def _q(v: float) -> fmpq:
    f = Fraction(v)
    return fmpq(f.numerator, f.denominator)


class _Laurent:
    """x^(−shift)·(A + iB), A and B fmpq_mpoly over (x_1..x_p, v_1..v_m)."""

    __slots__ = ("A", "B", "shift")

    def __init__(self, A, B, shift):
        self.A, self.B, self.shift = A, B, shift


class _Walker:
    def __init__(self, f: ca.Function, q_input: int, poly_inputs: tuple[int, ...]):
        self.f = f
        self.p = f.nnz_in(q_input)
        self.q_input = q_input
        self.poly_inputs = tuple(poly_inputs)
        self.m = sum(f.nnz_in(i) for i in self.poly_inputs)
        self.ctx = fmpq_mpoly_ctx.get(("x", self.p + self.m), "lex")
        self.gens = self.ctx.gens()
        self.zero_shift = (0,) * self.p
        self.poly_index = {}
        k = 0
        for i in self.poly_inputs:
            for j in range(f.nnz_in(i)):
                self.poly_index[(i, j)] = self.p + k
                k += 1

    # -- Laurent arithmetic ------------------------------------------------------------------------
    def const(self, c: fmpq) -> _Laurent:
        return _Laurent(self.ctx.from_dict({(0,) * (self.p + self.m): c}) if c != 0 else self.ctx.from_dict({}),
                        self.ctx.from_dict({}), self.zero_shift)

    def _mono(self, exps) -> object:
        return self.ctx.from_dict({tuple(exps) + (0,) * self.m: fmpq(1)})

    def _lift(self, a: _Laurent, shift) -> _Laurent:
        if a.shift == shift:
            return a
        mono = self._mono([s - t for s, t in zip(shift, a.shift)])
        return _Laurent(a.A * mono, a.B * mono, tuple(shift))

    def add(self, a: _Laurent, b: _Laurent, sign: int = 1) -> _Laurent:
        s = tuple(max(x, y) for x, y in zip(a.shift, b.shift))
        a, b = self._lift(a, s), self._lift(b, s)
        if sign > 0:
            return _Laurent(a.A + b.A, a.B + b.B, s)
        return _Laurent(a.A - b.A, a.B - b.B, s)

    def mul(self, a: _Laurent, b: _Laurent) -> _Laurent:
        s = tuple(x + y for x, y in zip(a.shift, b.shift))
        if b.B.is_zero() and a.B.is_zero():
            return _Laurent(a.A * b.A, b.B, s)
        return _Laurent(a.A * b.A - a.B * b.B, a.A * b.B + a.B * b.A, s)

    def scale(self, a: _Laurent, c: fmpq) -> _Laurent:
        return _Laurent(a.A * c, a.B * c, a.shift)

    def expi(self, n: dict[int, fmpq], sign: int) -> _Laurent:
        """e^{i·sign·Σ n_k q_k} for integer n_k."""
        pos = [0] * self.p
        neg = [0] * self.p
        for k, c in n.items():
            c = int(c) * sign
            if c > 0:
                pos[k] = c
            else:
                neg[k] = -c
        return _Laurent(self._mono(pos), self.ctx.from_dict({}), tuple(neg))

    def trig(self, lin: dict, op: int) -> _Laurent:
        plus, minus = self.expi(lin, 1), self.expi(lin, -1)
        if op == ca.OP_COS:
            return self.scale(self.add(plus, minus), fmpq(1, 2))
        d = self.add(plus, minus, -1)                   # e^{iθ} − e^{−iθ} = 2i sin θ
        return _Laurent(d.B * fmpq(1, 2), d.A * fmpq(-1, 2), d.shift)

    # -- the walk ----------------------------------------------------------------------------------
    def run(self) -> list[dict]:
        f = self.f
        lap: dict[int, _Laurent] = {}            # work index -> Laurent form (None: not a trig polynomial)
        lin: dict[int, tuple[dict, fmpq]] = {}   # work index -> (coefficients of q, constant) if affine in q
        outs: list[list] = [[None] * f.nnz_out(i) for i in range(f.n_out())]
        for k in range(f.n_instructions()):
            op = f.instruction_id(k)
            ins, o = f.instruction_input(k), f.instruction_output(k)
            if op == ca.OP_OUTPUT:
                v = lap.get(ins[0])
                if v is None:
                    raise NotTrig(f"output {o[0]}[{o[1]}] is not a trigonometric polynomial in q")
                outs[o[0]][o[1]] = v
                continue
            w = o[0]
            if op not in (ca.OP_CONST, ca.OP_INPUT):
                self._step(k, op, ins, w, lap, lin)       # reads its inputs before writing w (may be one)
                continue
            lap.pop(w, None)
            lin.pop(w, None)
            if op == ca.OP_CONST:
                c = _q(float(f.instruction_constant(k)))
                lap[w], lin[w] = self.const(c), ({}, c)
            elif op == ca.OP_INPUT:
                if ins[0] == self.q_input:
                    lin[w] = ({ins[1]: fmpq(1)}, fmpq(0))
                elif (ins[0], ins[1]) in self.poly_index:
                    g = self.gens[self.poly_index[(ins[0], ins[1])]]
                    lap[w] = _Laurent(g, self.ctx.from_dict({}), self.zero_shift)
                else:
                    raise NotTrig(f"input {ins[0]} is neither q nor a polynomial input")
        return outs

    def _step(self, k, op, ins, w, lap, lin):
        a = [lap.get(i) for i in ins]
        la = [lin.get(i) for i in ins]
        lap.pop(w, None)
        lin.pop(w, None)
        if op in (ca.OP_SIN, ca.OP_COS):
            if la[0] is None:
                raise NotTrig(f"instruction {k}: sin/cos of an argument that is not affine in q")
            n, c0 = la[0]
            if c0 != 0 or any(c.q != 1 for c in n.values()):
                raise NotTrig(f"instruction {k}: sin/cos of an argument other than an integer combination of q")
            lap[w] = self.trig(n, op)
            return
        # affine forms in q (for the arguments of later sin/cos)
        if all(x is not None for x in la):
            r = _lin(op, la, k)
            if r is not None:
                lin[w] = r
        if any(x is None for x in a):
            return                                   # not a trig polynomial (fine unless it reaches an output)
        if op == ca.OP_ASSIGN:
            lap[w] = a[0]
        elif op == ca.OP_ADD:
            lap[w] = self.add(a[0], a[1])
        elif op == ca.OP_SUB:
            lap[w] = self.add(a[0], a[1], -1)
        elif op == ca.OP_NEG:
            lap[w] = self.scale(a[0], fmpq(-1))
        elif op == ca.OP_TWICE:
            lap[w] = self.scale(a[0], fmpq(2))
        elif op == ca.OP_MUL:
            lap[w] = self.mul(a[0], a[1])
        elif op == ca.OP_SQ:
            lap[w] = self.mul(a[0], a[0])
        elif op in (ca.OP_DIV, ca.OP_INV):
            den = a[-1]
            c = _constant(den)
            if c is None or c == 0:
                raise NotTrig(f"instruction {k}: division by a non-constant")
            lap[w] = self.scale(a[0], 1 / c) if op == ca.OP_DIV else self.const(1 / c)
        elif op == ca.OP_CONSTPOW:
            e = _constant(a[1])
            if e is None or e.q != 1 or e < 0:
                raise NotTrig(f"instruction {k}: a power other than a non-negative integer")
            r = self.const(fmpq(1))
            for _ in range(int(e)):
                r = self.mul(r, a[0])
            lap[w] = r
        else:
            from .sx_arb import op_name
            raise NotTrig(f"instruction {k}: {op_name(op)}")


def _constant(a: _Laurent):
    if a.B.is_zero() and a.A.is_constant() and all(s == 0 for s in a.shift):
        return _const_of(a.A)
    return None


def _const_of(P):
    d = P.to_dict()
    return next(iter(d.values())) if d else fmpq(0)


def _lin(op, la, k):
    if op == ca.OP_ASSIGN:
        return la[0]
    if op in (ca.OP_ADD, ca.OP_SUB):
        s = 1 if op == ca.OP_ADD else -1
        n = dict(la[0][0])
        for i, c in la[1][0].items():
            n[i] = n.get(i, fmpq(0)) + s * c
        return {i: c for i, c in n.items() if c != 0}, la[0][1] + s * la[1][1]
    if op == ca.OP_NEG:
        return {i: -c for i, c in la[0][0].items()}, -la[0][1]
    if op == ca.OP_TWICE:
        return {i: 2 * c for i, c in la[0][0].items()}, 2 * la[0][1]
    if op == ca.OP_MUL:
        for x, y in ((la[0], la[1]), (la[1], la[0])):
            if not y[0]:
                return {i: c * y[1] for i, c in x[0].items() if c * y[1] != 0}, x[1] * y[1]
    if op == ca.OP_DIV and not la[1][0] and la[1][1] != 0:
        return {i: c / la[1][1] for i, c in la[0][0].items()}, la[0][1] / la[1][1]
    return None


def series_of(lp: _Laurent, p: int) -> dict:
    """{(α, e): (re, im)} of x^(−s)(A + iB): α = exponents of x − s, e = the polynomial inputs' exponents."""
    out: dict = {}
    for P, part in ((lp.A, 0), (lp.B, 1)):
        for exps, c in P.to_dict().items():
            alpha = tuple(int(x) - s for x, s in zip(exps[:p], lp.shift))
            key = (alpha, tuple(int(x) for x in exps[p:]))
            re, im = out.get(key, (fmpq(0), fmpq(0)))
            out[key] = (re + c, im) if part == 0 else (re, im + c)
    return {k: v for k, v in out.items() if v[0] != 0 or v[1] != 0}


def laurent_outputs(f: ca.Function, q_input: int = 0, poly_inputs: tuple[int, ...] = ()):
    """(walker, per output the Laurent forms of its nonzeros); the walker does their arithmetic
    (add, mul, scale) and knows the polynomial variables (``gens[p:]``). Raises NotTrig."""
    w = _Walker(f, q_input, poly_inputs)
    return w, w.run()


def trig_outputs(f: ca.Function, q_input: int = 0, poly_inputs: tuple[int, ...] = ()) -> list[list[dict]]:
    """Per output, per nonzero: the exact series {(α, e): (re, im)} (raises NotTrig)."""
    w, outs = laurent_outputs(f, q_input, poly_inputs)
    return [[series_of(v, w.p) for v in out] for out in outs]


def series_add(a: dict, b: dict, sign: int = 1) -> dict:
    out = dict(a)
    for k, (br, bi) in b.items():
        re, im = out.get(k, (fmpq(0), fmpq(0)))
        out[k] = (re + sign * br, im + sign * bi)
    return {k: v for k, v in out.items() if v[0] != 0 or v[1] != 0}

