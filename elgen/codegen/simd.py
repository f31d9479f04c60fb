"""The SIMD form of the fast path: the closed loop and the trigger of W followers at once.

A fast function (elgen/codegen/specialize.py) is replayed instruction by instruction into C over GCC vector
types of W doubles, one follower per lane, its inputs in structure-of-arrays blocks (entry e of lane l at
``in[i][e * W + l]``). Every operation is the scalar one in each lane, on the same operands in the same order:
+ − × ÷, negation, x·x, 2·x and 1/x as vector operations (IEEE rounds them per lane exactly as in scalar code;
the build has no contraction, -ffp-contract=off), the cheap exact functions (√, |x|, floor, ceil, fmin, fmax,
copysign, comparisons, sign, if-else-zero) lane by lane over every lane (the compiler may use vector
instructions with the same results), and the transcendental functions (sin, cos, exp, pow, ...) by libm, lane
by lane over the active lanes only, exactly as the scalar code calls them (sin and cos of one value by one
sincos call, which glibc computes with the code of sin and cos). So a lane computes bit for bit what the scalar
fast function computes for its follower (tests/test_simd.py checks whole runs). With vector math (elgen_exec.math
= 1, ``--math vector``), sin and cos are elgen_vsincos of elgen_simd.h instead, all lanes at once (error below one
ulp; not bit-identical to libm, so neither are such runs).

The C text is compiled once per instruction set with ELGEN_W set (4 lanes with -mavx2, 8 with -mavx512f); the
driver picks one at run time from the CPU (elgen_simd.h). The generated per-structure group functions gather a
group's rows into the blocks, call the kernel and scatter the results.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca

# ISA name -> (lanes, compiler flags); the order is the driver's preference
ISAS = {"avx512": (8, ("-mavx512f",)), "avx2": (4, ("-mavx2",))}
O2_INSTRUCTIONS = 2000     # SIMD units whose kernels hold more instructions are compiled at -O2 (half the time;
                           # the explicit vector code does not need -O3's extra passes)
SIMD_SOURCE = "elgen_simd"             # elgen_simd_kernels.c (generated) + elgen_simd_<isa>.c (one per ISA)

_VECTOR = {ca.OP_ADD: "({a} + {b})", ca.OP_SUB: "({a} - {b})", ca.OP_MUL: "({a} * {b})", ca.OP_DIV: "({a} / {b})",
           ca.OP_NEG: "(-{a})", ca.OP_SQ: "({a} * {a})", ca.OP_TWICE: "(2. * {a})", ca.OP_INV: "(1. / {a})"}
# lane by lane over all lanes: exact, no libm state (CasADi's scalar text for the same operation)
_EXACT = {ca.OP_SQRT: "sqrt({a})", ca.OP_FABS: "fabs({a})", ca.OP_FLOOR: "floor({a})", ca.OP_CEIL: "ceil({a})",
          ca.OP_FMIN: "fmin({a}, {b})", ca.OP_FMAX: "fmax({a}, {b})", ca.OP_COPYSIGN: "copysign({a}, {b})",
          ca.OP_LT: "({a} < {b})", ca.OP_LE: "({a} <= {b})", ca.OP_EQ: "({a} == {b})", ca.OP_NE: "({a} != {b})",
          ca.OP_AND: "({a} && {b})", ca.OP_OR: "({a} || {b})", ca.OP_NOT: "(!{a})",
          ca.OP_SIGN: "({a} < 0 ? -1 : {a} > 0 ? 1 : {a})", ca.OP_IF_ELSE_ZERO: "({a} ? {b} : 0)"}
# lane by lane over the active lanes: libm
_LIBM = {ca.OP_SIN: "sin({a})", ca.OP_COS: "cos({a})", ca.OP_TAN: "tan({a})", ca.OP_EXP: "exp({a})",
         ca.OP_LOG: "log({a})", ca.OP_POW: "pow({a}, {b})", ca.OP_CONSTPOW: "pow({a}, {b})",
         ca.OP_ATAN2: "atan2({a}, {b})", ca.OP_ASIN: "asin({a})", ca.OP_ACOS: "acos({a})", ca.OP_ATAN: "atan({a})",
         ca.OP_SINH: "sinh({a})", ca.OP_COSH: "cosh({a})", ca.OP_TANH: "tanh({a})", ca.OP_ERF: "erf({a})",
         ca.OP_FMOD: "fmod({a}, {b})", ca.OP_LOG1P: "log1p({a})", ca.OP_EXPM1: "expm1({a})",
         ca.OP_HYPOT: "hypot({a}, {b})", ca.OP_ASINH: "asinh({a})", ca.OP_ACOSH: "acosh({a})",
         ca.OP_ATANH: "atanh({a})"}


INLINE_MAX = 400          # kernels up to this many instructions are inlined into their group functions


class NotVectorizable(ValueError):
    """The function has an operation the SIMD form does not cover (the build keeps the scalar fast path)."""


def _const(c: float) -> str:
    if math.isnan(c):
        return "NAN"
    if math.isinf(c):
        return "INFINITY" if c > 0 else "(-INFINITY)"
    return repr(float(c))


@dataclass
class Kernel:
    name: str
    text: str
    libm_calls: int           # per lane and call (sincos counted once)
    instructions: int


def kernel(f: ca.Function, name: str) -> Kernel:
    """``static inline void name(const double* const* in, double* const* out, int nl)``: ``f`` over ELGEN_W lanes,
    the first ``nl`` active (the others compute copies of their operands and are not used)."""
    n = f.n_instructions()
    ops, ins_, outs_ = [], [], []
    for k in range(n):
        ops.append(f.instruction_id(k))
        ins_.append(f.instruction_input(k))
        outs_.append(f.instruction_output(k))
    # SSA: the value each instruction's operands refer to
    cur: dict[int, int] = {}
    operands: list[tuple[int, ...]] = []
    for k in range(n):
        op = ops[k]
        if op in (ca.OP_INPUT, ca.OP_CONST):
            operands.append(())
        elif op == ca.OP_OUTPUT:
            operands.append((cur[ins_[k][0]],))
        else:
            operands.append(tuple(cur[i] for i in ins_[k]))
        if op != ca.OP_OUTPUT:
            cur[outs_[k][0]] = k
    sin_of = {operands[k][0] for k in range(n) if ops[k] == ca.OP_SIN}
    cos_of = {operands[k][0] for k in range(n) if ops[k] == ca.OP_COS}
    pairs = sin_of & cos_of                      # sin and cos of one value: one sincos call
    done_pair: dict[int, tuple[str, str]] = {}
    body, libm = [], 0
    var = lambda k: f"v{k}"                      # noqa: E731
    for k in range(n):
        op, a = ops[k], operands[k]
        if op == ca.OP_INPUT:
            i, nz = ins_[k]
            body.append(f"  const elgen_vd v{k} = elgen_vload(in[{i}] + {nz} * ELGEN_W);")
        elif op == ca.OP_OUTPUT:
            o, nz = outs_[k]
            body.append(f"  elgen_vstore(out[{o}] + {nz} * ELGEN_W, {var(a[0])});")
        elif op == ca.OP_CONST:
            body.append(f"  const elgen_vd v{k} = elgen_vsplat({_const(f.instruction_constant(k))});")
        elif op in _VECTOR:
            body.append(f"  const elgen_vd v{k} = " + _VECTOR[op].format(a=var(a[0]), b=var(a[-1])) + ";")
        elif op in (ca.OP_SIN, ca.OP_COS) and a[0] in pairs:
            x = a[0]
            if x not in done_pair:
                s, c = f"s{x}", f"c{x}"
                body += [f"  elgen_vd {s} = {var(x)}, {c} = {var(x)};",
                         f"  if (vm) elgen_vsincos({var(x)}, &{s}, &{c}, nl);",
                         f"  else for (int l = 0; l < nl; ++l) {{ double s_, c_; sincos({var(x)}[l], &s_, &c_); "
                         f"{s}[l] = s_; {c}[l] = c_; }}",
                         f"  for (int l = nl; l < ELGEN_W; ++l) {{ {s}[l] = {s}[0]; {c}[l] = {c}[0]; }}"]
                done_pair[x] = (s, c)
                libm += 1
            body.append(f"  const elgen_vd v{k} = {done_pair[x][0 if op == ca.OP_SIN else 1]};")
        elif op in (ca.OP_SIN, ca.OP_COS):         # alone: libm's sin or cos, or the vector pair's one half
            expr = _LIBM[op].format(a=f"{var(a[0])}[l]")
            other = "vd_unused_" + str(k)
            body += [f"  elgen_vd v{k} = {var(a[0])};",
                     f"  if (vm) {{ elgen_vd {other}; elgen_vsincos({var(a[0])}, "
                     + (f"&v{k}, &{other}" if op == ca.OP_SIN else f"&{other}, &v{k}") + f", nl); (void){other}; }}",
                     f"  else for (int l = 0; l < nl; ++l) v{k}[l] = {expr};",
                     f"  for (int l = nl; l < ELGEN_W; ++l) v{k}[l] = v{k}[0];"]
            libm += 1
        elif op in _EXACT or op in _LIBM:
            expr = (_EXACT.get(op) or _LIBM[op]).format(a=f"{var(a[0])}[l]", b=f"{var(a[-1])}[l]")
            lanes = "ELGEN_W" if op in _EXACT else "nl"
            body += [f"  elgen_vd v{k} = {var(a[0])};", f"  for (int l = 0; l < {lanes}; ++l) v{k}[l] = {expr};"]
            if op in _LIBM:                      # padding lanes: the first lane's value (no stray inf or subnormal)
                body.append(f"  for (int l = nl; l < ELGEN_W; ++l) v{k}[l] = v{k}[0];")
            libm += op in _LIBM
        else:
            raise NotVectorizable(f"{f.name()}: operation {op} (instruction {k}) has no SIMD form")
    # a big kernel is compiled once (its callers call it): inlined into each, it would be compiled each time
    linkage = "static inline" if n <= INLINE_MAX else "static __attribute__((noinline))"
    text = (f"/* {f.name()} over ELGEN_W followers: {n} instructions, {libm} libm call(s) per lane (vm: sin and cos\n"
            f"   by elgen_vsincos instead) */\n"
            f"{linkage} void {name}(const double* const* in, double* const* out, int nl, int vm) {{\n"
            + "\n".join(body) + "\n  (void)nl; (void)vm;\n}\n")
    return Kernel(name=name, text=text, libm_calls=libm, instructions=n)


# what the driver hands a group function (elgen_simd_args of elgen_simd.h), by the fast functions' input names
_ROWS = {"x": ("a->x", "XOFF"), "sq": ("a->sq", "P"), "sv": ("a->sv", "P"), "tau": ("a->tau", "P"),
         "m": ("a->mem", "NM"), "tt": ("a->tt", "TT")}
_BLOCKS = {"pc": "g->pc_{fn}", "k": "g->k"}


def _used_inputs(f: ca.Function) -> set[int]:
    return {f.instruction_input(k)[0] for k in range(f.n_instructions()) if f.instruction_id(k) == ca.OP_INPUT}


def group_function(f: ca.Function, fn: str, s: int, kname: str, mixed: bool) -> str:
    """The group function of structure ``s``'s fast ``fn`` ("rhs" or "trigger"): gathers the group's rows (its
    padding lanes repeat the first follower's) into SoA blocks, calls the kernel, scatters the active lanes."""
    names, used = f.name_in(), _used_inputs(f)
    sizes = {nm: f.size1_in(i) for i, nm in enumerate(names)}
    decl, gather, ins = [], [], []
    for i, nm in enumerate(names):
        if i not in used or sizes[nm] == 0:
            ins.append("0")
            continue
        if nm in _BLOCKS:
            ins.append(_BLOCKS[nm].format(fn=fn))
            continue
        base, off = _ROWS[nm]
        w = sizes[nm]
        decl.append(f"  ELGEN_ALIGN double {nm}_[{w} * ELGEN_W];")
        row = {"XOFF": "a->xoff[i]" if mixed else f"i * {w}", "P": f"i * {w}", "NM": f"i * {w}",
               "TT": "a->tt_at[i]"}[off]
        gather.append(f"    {{ const double* r = {base} + {row}; for (int e = 0; e < {w}; ++e) {nm}_[e * ELGEN_W + l] = r[e]; }}")
        ins.append(f"{nm}_")
    nout = f.size1_out(0)
    if fn == "rhs":
        row = "a->xoff[i]" if mixed else f"i * {nout}"
        scatter = (f"  for (int l = 0; l < g->nl; ++l) {{ const elgen_int i = g->i0 + l; double* r = a->xdot + {row}; "
                   f"for (int e = 0; e < {nout}; ++e) r[e] = o_[e * ELGEN_W + l]; }}")
    else:
        scatter = "  for (int l = 0; l < g->nl; ++l) a->f[g->i0 + l] = o_[l];"
    return (f"static void ELGEN_SIMD(elgen_s{s}_{fn}_group)(const elgen_simd_args* a, const elgen_simd_group* g) {{\n"
            + "\n".join(decl) + f"\n  ELGEN_ALIGN double o_[{nout} * ELGEN_W];\n"
            + "  for (int l = 0; l < ELGEN_W; ++l) {\n    const elgen_int i = g->i0 + (l < g->nl ? l : 0);\n"
            + "\n".join(gather) + "\n  }\n"
            + f"  const double* in[{len(ins)}] = {{{', '.join(ins)}}};\n  double* out[1] = {{o_}};\n"
            + f"  {kname}(in, out, g->nl, a->vecmath);\n" + scatter + "\n}\n")


_SOA = {"x": "a->x + g->xb", "sq": "a->sq + g->pb", "sv": "a->sv + g->pb", "tau": "a->tau + g->pb",
        "m": "a->mem + g->mb", "tt": "a->tt + g->tb", "pc": "g->pc_rhs", "k": "g->k"}


def soa_function(f: ca.Function, s: int, kname: str) -> str:
    """Structure ``s``'s closed loop on the SoA stage arrays of elgen_simd_soa (the kernel reads and writes them
    in place: no gathering)."""
    names, used = f.name_in(), _used_inputs(f)
    ins = [_SOA[nm] if i in used and f.size1_in(i) > 0 else "0" for i, nm in enumerate(names)]
    return (f"static void ELGEN_SIMD(elgen_s{s}_rhs_soa)(const elgen_simd_soa* a, const elgen_simd_group* g) {{\n"
            f"  const double* in[{len(ins)}] = {{{', '.join(ins)}}};\n  double* out[1] = {{a->xdot + g->xb}};\n"
            f"  {kname}(in, out, g->nl, a->vecmath);\n}}\n")


def rk4_local(f: ca.Function) -> bool:
    """Whether a closed loop reads its own follower only (no neighbour sums, no time-only values): then rk4's four
    stages of a group need nothing from the others and run one group at a time (rk4_group_function)."""
    names, used = f.name_in(), _used_inputs(f)
    return not any(names.index(nm) in used and f.size1_in(names.index(nm)) > 0 for nm in ("sq", "sv", "tt")
                   if nm in names)


def rk4_group_function(f: ca.Function, s: int, kname: str, mixed: bool) -> str:
    """Structure ``s``'s whole rk4 step for one group, on stack blocks (the closed loop reads its own follower
    only, rk4_local): the group's rows in, the four stages with rk4_step's combinations entry for entry, the new
    state's check, the active lanes' rows out. Returns 1 when an entry is not finite or beyond lim."""
    names, used = f.name_in(), _used_inputs(f)
    nx = f.size1_in(names.index("x"))
    ins, decl, gather = [], [f"  ELGEN_ALIGN double x0[{nx} * ELGEN_W], xs[{nx} * ELGEN_W], k1[{nx} * ELGEN_W], "
                             f"k2[{nx} * ELGEN_W], k3[{nx} * ELGEN_W], k4[{nx} * ELGEN_W];"], []
    row = "a->xoff[i]" if mixed else f"i * {nx}"
    gather.append(f"    {{ const double* r = a->x + {row}; for (int e = 0; e < {nx}; ++e) x0[e * ELGEN_W + l] = r[e]; }}")
    for i, nm in enumerate(names):
        if nm == "x":
            ins.append("x0")
        elif i not in used or f.size1_in(i) == 0:
            ins.append("0")
        elif nm in _BLOCKS:
            ins.append(_BLOCKS[nm].format(fn="rhs"))
        else:                                          # tau, m
            w = f.size1_in(i)
            base = {"tau": "a->tau", "m": "a->mem"}[nm]
            decl.append(f"  ELGEN_ALIGN double {nm}_[{w} * ELGEN_W];")
            gather.append(f"    {{ const double* r = {base} + i * {w}; for (int e = 0; e < {w}; ++e) "
                          f"{nm}_[e * ELGEN_W + l] = r[e]; }}")
            ins.append(f"{nm}_")
    ix, n = names.index("x"), f"{nx} * ELGEN_W"
    return (f"static int ELGEN_SIMD(elgen_s{s}_rk4_group)(const elgen_simd_rk4* a, const elgen_simd_group* g) {{\n"
            + "\n".join(decl) + "\n  for (int l = 0; l < ELGEN_W; ++l) {\n"
            "    const elgen_int i = g->i0 + (l < g->nl ? l : 0);\n" + "\n".join(gather) + "\n  }\n"
            f"  const double* in[{len(ins)}] = {{{', '.join(ins)}}};\n  double* out[1] = {{k1}};\n"
            f"  {kname}(in, out, g->nl, a->vecmath);\n"
            f"  for (int e = 0; e < {n}; ++e) xs[e] = x0[e] + a->half * k1[e];\n"
            f"  in[{ix}] = xs; out[0] = k2;\n  {kname}(in, out, g->nl, a->vecmath);\n"
            f"  for (int e = 0; e < {n}; ++e) xs[e] = x0[e] + a->half * k2[e];\n"
            f"  out[0] = k3;\n  {kname}(in, out, g->nl, a->vecmath);\n"
            f"  for (int e = 0; e < {n}; ++e) xs[e] = x0[e] + a->hk * k3[e];\n"
            f"  out[0] = k4;\n  {kname}(in, out, g->nl, a->vecmath);\n"
            "  int bad = 0;\n"
            f"  for (int e = 0; e < {n}; ++e) {{\n"
            "    const double v = x0[e] + a->sixth * (k1[e] + 2.0 * k2[e] + 2.0 * k3[e] + k4[e]);\n"
            "    xs[e] = v;\n    bad |= !(fabs(v) <= a->lim);\n  }\n"
            f"  for (int l = 0; l < g->nl; ++l) {{ const elgen_int i = g->i0 + l; double* r = a->xs + {row}; "
            f"for (int e = 0; e < {nx}; ++e) r[e] = xs[e * ELGEN_W + l]; }}\n"
            "  return bad;\n}\n")


def trigger_round_function(f: ca.Function, s: int, kname: str, mixed: bool) -> str:
    """Structure ``s``'s trigger round for one group: each lane's neighbour sums formed here, in the order and with
    the arithmetic of the driver's neighbour_sums (into the SoA blocks, and into the driver's rows for the holds),
    the other inputs gathered, the kernel, the trigger values."""
    names, used = f.name_in(), _used_inputs(f)
    p = f.size1_in(names.index("sq"))
    xw = f.size1_in(names.index("x"))
    row = "a->xoff[i]" if mixed else f"i * {xw}"
    nrow = "a->xoff[j - 1]" if mixed else f"(j - 1) * {xw}"
    decl = [f"  ELGEN_ALIGN double sq_[{p} * ELGEN_W], sv_[{p} * ELGEN_W];"]
    gather, ins = [], []
    for i, nm in enumerate(names):
        if nm in ("sq", "sv"):
            ins.append(f"{nm}_")
        elif i not in used or f.size1_in(i) == 0:
            ins.append("0")
        elif nm in _BLOCKS:
            ins.append(_BLOCKS[nm].format(fn="trigger"))
        else:                                          # x, m, tt
            w = f.size1_in(i)
            base, r = {"x": ("a->x", row), "m": ("a->mem", f"i * {w}"), "tt": ("a->tt", "a->tt_at[i]")}[nm]
            decl.append(f"  ELGEN_ALIGN double {nm}_[{w} * ELGEN_W];")
            gather.append(f"    {{ const double* r = {base} + {r}; for (int e = 0; e < {w}; ++e) {nm}_[e * ELGEN_W + l] = r[e]; }}")
            ins.append(f"{nm}_")
    sums = (f"    const double* xi = a->x + {row};\n"
            f"    double aq[{p}], av[{p}];\n"
            f"    for (int c = 0; c < {p}; ++c) {{ aq[c] = 0.0; av[c] = 0.0; }}\n"
            "    for (elgen_int e = a->indptr[i + 1]; e < a->indptr[i + 2]; ++e) {\n"
            "      const elgen_int j = a->indices[e];\n      const double w = a->weights[e];\n"
            f"      if (j == 0) {{\n        for (int c = 0; c < {p}; ++c) {{ aq[c] += w * (xi[c] - a->q0[c]); "
            f"av[c] += w * xi[{p} + c]; }}\n"
            f"      }} else {{\n        const double* xj = a->x + {nrow};\n"
            f"        for (int c = 0; c < {p}; ++c) {{ aq[c] += w * (xi[c] - xj[c]); "
            f"av[c] += w * (xi[{p} + c] - xj[{p} + c]); }}\n      }}\n    }}\n"
            f"    for (int c = 0; c < {p}; ++c) {{ sq_[c * ELGEN_W + l] = aq[c]; sv_[c * ELGEN_W + l] = av[c]; }}\n"
            f"    if (l < g->nl) for (int c = 0; c < {p}; ++c) {{ a->sq[i * {p} + c] = aq[c]; a->sv[i * {p} + c] = av[c]; }}\n")
    return (f"static void ELGEN_SIMD(elgen_s{s}_trigger_round)(const elgen_simd_trig* a, const elgen_simd_group* g) {{\n"
            + "\n".join(decl) + f"\n  ELGEN_ALIGN double o_[ELGEN_W];\n"
            "  for (int l = 0; l < ELGEN_W; ++l) {\n    const elgen_int i = g->i0 + (l < g->nl ? l : 0);\n"
            + sums + "\n".join(gather) + "\n  }\n"
            f"  const double* in[{len(ins)}] = {{{', '.join(ins)}}};\n  double* out[1] = {{o_}};\n"
            f"  {kname}(in, out, g->nl, a->vecmath);\n"
            "  for (int l = 0; l < g->nl; ++l) a->f[g->i0 + l] = o_[l];\n}\n")


def simd_source(fast: list[ca.Function], prefixes: list[str], mixed: bool) -> tuple[str, dict]:
    """elgen_simd_kernels.c: for every structure its rhs and trigger kernels and group functions, and the two
    entry points the driver calls (per ISA: ELGEN_SIMD appends the ISA's suffix). Raises NotVectorizable."""
    by_name = {f.name(): f for f in fast}
    parts, info, locals_, rhs_fs = [], [], [], []
    for s, pre in enumerate(prefixes):
        per = {}
        for fn in ("rhs", "trigger"):
            f = by_name[f"{pre}{fn}_fast"]
            k = kernel(f, f"ELGEN_SIMD(elgen_s{s}_{fn}_kernel)")
            parts.append(k.text)
            if fn == "trigger":
                parts.append(trigger_round_function(f, s, k.name, mixed))
            if fn == "rhs":
                parts.append(group_function(f, fn, s, k.name, mixed))         # dopri5, rk4 started elsewhere
                locals_.append(rk4_local(f))
                rhs_fs.append((s, f, k.name))
            per[fn] = {"instructions": k.instructions, "libm_calls_per_lane": k.libm_calls,
                       "reads_memory": f.name_in().index("m") in _used_inputs(f) if "m" in f.name_in() else False}
        info.append(per)
    for s, f, kname in rhs_fs:                   # rk4: a group at a time, or on the SoA stage arrays
        parts.append(rk4_group_function(f, s, kname, mixed) if all(locals_) else soa_function(f, s, kname))
    for fn, kind, args in (("rhs", "group", "elgen_simd_args"), ("trigger", "round", "elgen_simd_trig")) + (
            () if all(locals_) else (("rhs", "soa", "elgen_simd_soa"),)):
        cases = " ".join(f"case {s}: ELGEN_SIMD(elgen_s{s}_{fn}_{kind})(a, g + j); break;" for s in range(len(prefixes)))
        entry = f"elgen_simd_{fn}" + {"group": "", "soa": "_soa", "round": "_round"}[kind]
        parts.append(f"void ELGEN_SIMD({entry})(const {args}* a, const elgen_simd_group* g, "
                     f"elgen_int ng) {{\n  for (elgen_int j = 0; j < ng; ++j)\n    switch (g[j].s) {{ {cases} "
                     f"default: break; }}\n}}\n")
    if all(locals_):                             # rk4 a group at a time (every closed loop reads its own follower)
        cases = " ".join(f"case {s}: bad |= ELGEN_SIMD(elgen_s{s}_rk4_group)(a, g + j); break;"
                         for s in range(len(prefixes)))
        parts.append("int ELGEN_SIMD(elgen_simd_rk4_local)(const elgen_simd_rk4* a, const elgen_simd_group* g, "
                     f"elgen_int ng) {{\n  int bad = 0;\n  for (elgen_int j = 0; j < ng; ++j)\n    switch (g[j].s) "
                     f"{{ {cases} default: break; }}\n  return bad;\n}}\n")
    head = ("/* The SIMD form of the fast path (elgen/codegen/simd.py): generated; compiled once per instruction set by\n"
            "   elgen_simd_<isa>.c, which sets ELGEN_W (lanes) and ELGEN_SIMD (the names' suffix). */\n"
            '#include "elgen_simd.h"\n\n')
    out = {"structures": info} if mixed else dict(info[0])
    out["rk4_by_group"] = all(locals_)
    return head + "\n".join(parts), out


def cpu_isas() -> set[str] | None:
    """The instruction sets of ISAS this CPU runs (from /proc/cpuinfo's flags), or None when unknown."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as fh:
            for line in fh:
                if line.startswith("flags"):
                    flags = set(line.split(":", 1)[1].split())
                    return {isa for isa, cpu in (("avx512", "avx512f"), ("avx2", "avx2")) if cpu in flags}
    except OSError:
        pass
    return None


def build_isas(instructions: int) -> tuple[str, ...]:
    """The instruction sets a build compiles its SIMD form for: all of ISAS, except that kernels of more than
    O2_INSTRUCTIONS (a 7-joint arm's) get only the widest set this CPU runs (a unit takes about a second there;
    the driver runs the widest set the CPU has among those built, else the scalar fast path)."""
    if instructions <= O2_INSTRUCTIONS:
        return tuple(ISAS)
    have = cpu_isas()
    native = [isa for isa in ISAS if have is not None and isa in have]   # ISAS is widest first
    return (native[0],) if native else tuple(ISAS)


def isa_flags(cflags: tuple[str, ...], isa: str, instructions: int) -> tuple[str, ...]:
    """The unit's flags: elgen's, -O2 instead of -O3 for big kernels, and the instruction set's."""
    base = tuple("-O2" if f == "-O3" and instructions > O2_INSTRUCTIONS else f for f in cflags)
    return base + ISAS[isa][1]


def isa_unit(isa: str) -> str:
    """elgen_simd_<isa>.c: the kernels for one instruction set."""
    lanes, flags = ISAS[isa]
    return (f"/* The SIMD form for {isa} ({lanes} lanes; compiled with {' '.join(flags)}; run only where the CPU has it) */\n"
            "#define _GNU_SOURCE   /* sincos */\n"
            f"#define ELGEN_W {lanes}\n#define ELGEN_SIMD(name) name##_{isa}\n#include \"{SIMD_SOURCE}_kernels.c\"\n"
            f"#include \"{SIMD_SOURCE}_stages.c\"\n")
