"""The SIMD form of the fast path (elgen/codegen/simd.py, elgen_driver_simd.c): W followers at once in vector
lanes gives the scalar fast path's runs bit for bit, for every operation a closed loop or trigger may hold."""
from __future__ import annotations

import importlib
import platform
import shutil
import subprocess

import casadi as ca
import numpy as np
import pytest

import elgen
from conftest import PAPER, ROOT
from test_fast_path import same_run
from test_fleet_mixed import ADAPTIVE, VARIABLE

X86 = platform.machine().lower() in ("x86_64", "amd64")
CSRC_DIR = ROOT / "elgen" / "codegen" / "csrc"
pytestmark = pytest.mark.skipif(not X86, reason="the SIMD form is built for x86-64")


def _cpu_has(flag: str) -> bool:
    try:
        return flag in open("/proc/cpuinfo").read().split()
    except OSError:
        return False


AVX2, AVX512 = _cpu_has("avx2"), _cpu_has("avx512f")
FORMS = [f for f, ok in (("avx2", AVX2), ("auto", AVX2 or AVX512)) if ok]


def _runs(spec, method, t_end, build=None):
    b = build or elgen.codegen(spec)
    off = elgen.simulate(spec, build=b, method=method, t_end=t_end, simd="off")
    return off, [elgen.simulate(spec, build=b, method=method, t_end=t_end, simd=f) for f in FORMS]


def _check(off, others, lanes=None):
    assert off.summary["execution"]["form"] == "fast" and len(off.events_time) > 5
    for r in others:
        ex = r.summary["execution"]
        assert ex["form"] == "simd" and ex["simd_lanes"] in (4, 8), ex
        assert same_run(off, r), ex


@pytest.mark.skipif(not FORMS, reason="the CPU has no AVX2")
@pytest.mark.parametrize("name,method,t_end", [
    ("sim1_undirected", "rk4", 3.0), ("sim2_directed", "rk4", 3.0), ("sim3_adaptive", "rk4", 1.5),
    ("sim1_undirected", "dopri5", 6.0), ("sim2_directed", "dopri5", 6.0), ("sim3_adaptive", "dopri5", 3.0),
])
def test_simd_form_gives_the_scalar_run_bit_for_bit(name, method, t_end):
    _check(*_runs(elgen.load_spec(PAPER / f"{name}.toml"), method, t_end))


@pytest.mark.skipif(not FORMS, reason="the CPU has no AVX2")
@pytest.mark.parametrize("overrides,method", [
    ({}, "rk4"), ({}, "dopri5"), (VARIABLE, "rk4"), (ADAPTIVE, "rk4"),
    (["trigger.omega.scale=[1.8, 2.5, 1.8, 1.8, 2.5]"], "rk4"),
])
def test_mixed_fleets_per_structure(overrides, method):
    spec = elgen.load_spec(ROOT / "specs" / "examples" / "mixed_fleet_2dof.toml", overrides)
    off, others = _runs(spec, method, 1.5)
    _check(off, others)
    assert "2 groups" in others[-1].summary["execution"]["note"]        # one group per structure


@pytest.mark.skipif(not FORMS, reason="the CPU has no AVX2")
def test_urdf_arm():
    _check(*_runs(elgen.load_spec(ROOT / "specs" / "examples" / "ur5e_constant_gain.toml"), "rk4", 0.2))


@pytest.mark.skipif(not FORMS, reason="the CPU has no AVX2")
@pytest.mark.parametrize("method", ["rk4", "dopri5"])
def test_partial_groups_sums_in_the_closed_loop_and_time_values(method):
    """13 followers (groups of 8 + 5, or 4 + 4 + 4 + 1 padded lanes), the adaptive loop (its closed loop reads
    the neighbour sums at every stage), and the dynamic trigger with per-follower ω (time-only values in the
    closed loop, shared in part)."""
    from elgen.bench.fleet import fleet_spec
    spec = fleet_spec(13, "two_link").with_overrides({
        "controller": {"kind": "adaptive", "alpha": 2.0, "K": 1.0, "Lambda": 100.0, "theta_hat0": 0.0},
        "trigger": {"kind": "dynamic", "gamma": 0.6, "lambda": 1.0, "theta": 4.0,
                    "omega": {"scale": 0.5, "rate": [0.6] * 6 + [0.8] * 7}},
        "simulation.output_step": 0.01})
    _check(*_runs(spec, method, 0.6))


@pytest.mark.skipif(not FORMS, reason="the CPU has no AVX2")
@pytest.mark.parametrize("method,link", [("rk4", {"delay": 0.001, "loss": 0.2, "seed": 3}),
                                         ("dopri5", {"delay": [0.0005, 0.002], "loss": 0.2, "seed": 3})])
def test_delaying_and_lossy_link(method, link):
    spec = elgen.load_spec(PAPER / "sim2_directed.toml", {"network.link": link})
    off, others = _runs(spec, method, 2.0)
    _check(off, others)
    assert all(np.array_equal(off.events_delivery, r.events_delivery, equal_nan=True) for r in others)


def test_build_and_summary_say_which_form(tmp_path):
    spec = elgen.load_spec(PAPER / "sim2_directed.toml")
    b = elgen.codegen(spec)
    simd = b.meta["fast_path"]["simd"]
    assert simd["isas"]["avx512"]["lanes"] == 8 and simd["isas"]["avx2"]["lanes"] == 4
    assert simd["functions"]["rhs"]["libm_calls_per_lane"] == 1          # one sincos of q2
    assert all((b.folder / f).is_file() for f in ("elgen_simd.h", "elgen_simd_kernels.c", "elgen_simd_avx2.c",
                                                    "elgen_simd_avx512.c"))
    res = elgen.simulate(spec, build=b, t_end=0.05)
    ex = res.summary["execution"]
    want = ("avx512", 8) if AVX512 else ("avx2", 4) if AVX2 else (None, 0)
    assert (ex["simd_isa"], ex["simd_lanes"]) == want and ex["form"] == ("simd" if want[1] else "fast")
    off = elgen.simulate(spec, build=b, t_end=0.05, simd="off")
    assert off.summary["execution"] == {**off.summary["execution"], "form": "fast", "simd_lanes": 0, "note": "off (asked)"}
    general = elgen.simulate(spec, build=elgen.codegen(spec, specialize=False), t_end=0.05)
    assert general.summary["execution"]["form"] == "general"
    assert elgen.codegen(spec, specialize=False).meta["fast_path"].get("simd") is None


def test_big_kernels_are_built_for_the_cpus_widest_set_only(monkeypatch):
    from elgen.codegen import simd
    small, big = simd.O2_INSTRUCTIONS, simd.O2_INSTRUCTIONS + 1
    for have, want in (({"avx512", "avx2"}, ("avx512",)), ({"avx2"}, ("avx2",)), (set(), tuple(simd.ISAS)),
                       (None, tuple(simd.ISAS))):
        monkeypatch.setattr(simd, "cpu_isas", lambda have=have: have)
        assert simd.build_isas(big) == want
        assert simd.build_isas(small) == tuple(simd.ISAS)               # small units: every set, for any CPU
    monkeypatch.undo()
    real = simd.cpu_isas()
    assert real is None or real == {i for i, f in (("avx512", AVX512), ("avx2", AVX2)) if f}


@pytest.mark.skipif(not FORMS, reason="the CPU has no AVX2")
def test_a_build_without_a_unit_runs_what_it_has_and_the_same_run(monkeypatch, tmp_path):
    """A build with one instruction set's unit only (as a big agent's): asking for the other gives the scalar
    fast path and says why, the one built runs where the CPU has it, and every run is the scalar run bit for bit."""
    build_mod = importlib.import_module("elgen.codegen.build")
    only = "avx512" if AVX512 else "avx2"
    other = "avx2" if only == "avx512" else "avx512"
    spec = elgen.load_spec(PAPER / "sim2_directed.toml")
    full = elgen.codegen(spec, out=tmp_path / "full")
    monkeypatch.setattr(build_mod, "build_isas", lambda size: (only,))
    b = elgen.codegen(spec, out=tmp_path / "one")
    assert list(b.meta["fast_path"]["simd"]["isas"]) == [only] and b.hash != full.hash
    assert (b.folder / f"elgen_simd_{only}.c").is_file() and not (b.folder / f"elgen_simd_{other}.c").exists()
    off = elgen.simulate(spec, build=b, t_end=0.3, simd="off")
    runs = {f: elgen.simulate(spec, build=b, t_end=0.3, simd=f) for f in ("auto", "avx2")}
    ex = runs["auto"].summary["execution"]
    assert (ex["form"], ex["simd_isa"]) == ("simd", only)
    ex2 = runs["avx2"].summary["execution"]
    if only == "avx512":                                             # avx2 asked, only the AVX-512 unit built
        assert ex2["form"] == "fast" and "compiled for" in ex2["note"], ex2
    else:
        assert (ex2["form"], ex2["simd_isa"]) == ("simd", "avx2")
    for r in runs.values():
        same_run(off, r)


def test_environment_turns_it_off(monkeypatch):
    monkeypatch.setenv("ELGEN_SIMD", "off")
    res = elgen.simulate(elgen.load_spec(PAPER / "sim2_directed.toml"), t_end=0.05)
    assert res.summary["execution"]["simd_asked"] == "off" and res.summary["execution"]["form"] == "fast"
    monkeypatch.setenv("ELGEN_SIMD", "sse9")
    with pytest.raises(elgen.SpecError, match=r"\$ELGEN_SIMD must be one of"):
        elgen.simulate(elgen.load_spec(PAPER / "sim2_directed.toml"), t_end=0.05)


def test_simd_units_call_libm_not_its_vector_variants():
    """No call into glibc's vector math (libmvec, _ZGV*: other results than the scalar functions), and the
    transcendental functions are the scalar libm ones."""
    if shutil.which("nm") is None:
        pytest.skip("nm is not installed")
    b = elgen.codegen(elgen.load_spec(ROOT / "specs" / "examples" / "ur5e_constant_gain.toml"))
    syms = subprocess.run(["nm", "-D", "--undefined-only", str(b.library)], capture_output=True, text=True).stdout
    assert "_ZGV" not in syms and "sincos" in syms


# -- every operation: the kernel against CasADi's scalar C, bit for bit ------------------------------------------
_OPS = lambda x, y: [x + y, x - y, x * y, x / y, -x, ca.sin(x), ca.cos(x), ca.tan(x), ca.exp(x / 10), ca.log(ca.fabs(x)),  # noqa: E731
                     ca.sqrt(ca.fabs(x)), ca.fabs(x), x ** 2, x ** 3, ca.fabs(x) ** y, ca.atan2(x, y), ca.fmin(x, y),
                     ca.fmax(x, y), ca.floor(x), ca.ceil(x), ca.sign(x), x < y, x <= y, x == y, x != y,
                     ca.logic_and(x, y), ca.logic_or(x, y), ca.logic_not(x), ca.if_else(x > 0, y, 0),
                     ca.asin(ca.sin(x)), ca.acos(ca.cos(y)), ca.atan(x), ca.sinh(x / 10), ca.cosh(x / 10),
                     ca.tanh(x), ca.erf(x), 2 * x, 1 / x, ca.fmod(x, y), ca.log1p(ca.fabs(x)), ca.expm1(x / 10),
                     ca.hypot(x, y), ca.copysign(x, y), ca.asinh(x), ca.acosh(1 + ca.fabs(x)), ca.atanh(ca.tanh(y)),
                     ca.constpow(x, 2.5), ca.sin(y) * ca.cos(y)]

_HARNESS = r"""
#define _GNU_SOURCE
#include <math.h>
#include <stdio.h>
#include <string.h>
#define ELGEN_W %(W)d
#include "elgen_simd_math.h"
%(kernel)s
#include "scalar.c"
int main(void) {
  static double xs[%(N)d], ys[%(N)d];
  FILE* f = fopen("inputs.bin", "rb");
  if (fread(xs, sizeof(double), %(N)d, f) != %(N)d || fread(ys, sizeof(double), %(N)d, f) != %(N)d) return 3;
  long bad = 0;
  for (int i = 0; i + ELGEN_W <= %(N)d; i += ELGEN_W) {
    double out[%(NOUT)d][ELGEN_W], ref[%(NOUT)d];
    double* outs[%(NOUT)d];
    for (int o = 0; o < %(NOUT)d; ++o) outs[o] = out[o];
    const double* ins[2] = {xs + i, ys + i};
    kern(ins, outs, (i / ELGEN_W) %% 3 == 2 ? ELGEN_W - 1 : ELGEN_W, 0);
    for (int l = 0; l < ELGEN_W - ((i / ELGEN_W) %% 3 == 2); ++l) {
      const double* a[2] = {xs + i + l, ys + i + l};
      double* r[%(NOUT)d];
      for (int o = 0; o < %(NOUT)d; ++o) r[o] = ref + o;
      scalar(a, r, 0, 0, 0);
      for (int o = 0; o < %(NOUT)d; ++o)
        if (memcmp(&ref[o], &out[o][l], sizeof(double)) && !(isnan(ref[o]) && isnan(out[o][l]))) {
          if (bad++ < 5) printf("output %%d at x = %%.17g, y = %%.17g: %%.17g, scalar %%.17g\n", o, xs[i + l], ys[i + l], out[o][l], ref[o]);
        }
    }
  }
  printf("%%ld differences\n", bad);
  return bad != 0;
}
"""


@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")
@pytest.mark.parametrize("lanes,flag,ok", [(4, "-mavx2", AVX2), (8, "-mavx512f", AVX512)])
def test_every_operation_equals_the_scalar_code(lanes, flag, ok, tmp_path):
    if not ok:
        pytest.skip(f"the CPU has no {flag[2:]}")
    from elgen.codegen.compiler import CFLAGS
    from elgen.codegen.simd import kernel
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    outs = _OPS(x, y)
    f = ca.Function("scalar", [x, y], outs)
    cg = ca.CodeGenerator("scalar.c", {"with_header": False, "casadi_real": "double", "casadi_int": "long long int"})
    cg.add(f)
    cg.generate(str(tmp_path) + "/")
    k = kernel(f, "kern")
    rng = np.random.default_rng(7)
    n = 24000
    special = np.array([0.0, -0.0, 1.0, -1.0, np.inf, -np.inf, np.nan, 1e-310, -1e-310, 1e300, 0.5, 3.0])
    xs = np.concatenate([rng.uniform(-5, 5, n // 2), rng.standard_normal(n // 4) * 1e3,
                         np.resize(special, n - n // 2 - n // 4)])
    ys = np.concatenate([rng.uniform(-5, 5, n // 2), np.resize(special[::-1], n // 4),
                         rng.standard_normal(n - n // 2 - n // 4)])
    with open(tmp_path / "inputs.bin", "wb") as fh:
        fh.write(xs.tobytes() + ys.tobytes())
    (tmp_path / "main.c").write_text(_HARNESS % {"W": lanes, "kernel": k.text, "N": n, "NOUT": len(outs)})
    cmd = ["gcc", *CFLAGS, flag, f"-I{CSRC_DIR}", "-o", "main", "main.c", "-lm"]
    proc = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    run = subprocess.run(["./main"], cwd=tmp_path, capture_output=True, text=True)
    assert run.returncode == 0 and "0 differences" in run.stdout, run.stdout


# -- vector math (--math vector): elgen's vector sin and cos -------------------------------------------------------
_VSINCOS = r"""
#define _GNU_SOURCE
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#define ELGEN_W %(W)d
#include "elgen_simd_math.h"
int main(int argc, char** argv) {
  long n = atol(argv[1]);
  double* xs = malloc(sizeof(double) * n * 3);
  FILE* f = fopen("x.bin", "rb");
  if (fread(xs, sizeof(double), n, f) != (size_t)n) return 3;
  for (long i = 0; i + ELGEN_W <= n; i += ELGEN_W) {
    elgen_vd s, c;
    elgen_vsincos(elgen_vload(xs + i), &s, &c, ELGEN_W);
    elgen_vstore(xs + n + i, s); elgen_vstore(xs + 2 * n + i, c);
  }
  FILE* o = fopen("sc.bin", "wb");
  fwrite(xs + n, sizeof(double), 2 * n, o);
  fclose(o);
  return 0;
}
"""


def _vsincos(tmp_path, lanes, flag, xs):
    from elgen.codegen.compiler import CFLAGS
    (tmp_path / f"v{lanes}.c").write_text(_VSINCOS % {"W": lanes})
    proc = subprocess.run(["gcc", *CFLAGS, flag, f"-I{CSRC_DIR}", "-o", f"v{lanes}", f"v{lanes}.c", "-lm"],
                          cwd=tmp_path, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    (tmp_path / "x.bin").write_bytes(xs.tobytes())
    subprocess.run([f"./v{lanes}", str(len(xs))], cwd=tmp_path, check=True)
    out = np.frombuffer((tmp_path / "sc.bin").read_bytes(), float)
    return out[:len(xs)], out[len(xs):]


@pytest.mark.skipif(shutil.which("gcc") is None or not AVX2, reason="gcc and an AVX2 CPU are needed")
def test_vector_sine_and_cosine_are_within_one_ulp_and_the_same_on_4_and_8_lanes(tmp_path):
    import mpmath as mp
    rng = np.random.default_rng(11)
    n = 4096
    xs = np.concatenate([rng.uniform(-np.pi, np.pi, n // 2), rng.uniform(-200, 200, n // 4),
                         rng.uniform(-5e5, 5e5, n // 8), rng.uniform(-1e-3, 1e-3, n // 16),
                         np.resize([0.0, -0.0, 5e-324, np.pi / 2, -np.pi, 3 * np.pi / 2, 1e6, -3e7, np.inf, -np.inf,
                                    np.nan, 1e300, 524288.0, np.nextafter(np.pi / 4, 1)], n // 16)])
    s4, c4 = _vsincos(tmp_path, 4, "-mavx2", xs)
    if AVX512:
        s8, c8 = _vsincos(tmp_path, 8, "-mavx512f", xs)
        assert np.array_equal(s4, s8, equal_nan=True) and np.array_equal(c4, c8, equal_nan=True)
    mp.mp.prec = 120
    worst = 0.0
    for x, s, c in zip(xs, s4, c4):
        if not np.isfinite(x):
            assert np.isnan(s) and np.isnan(c)
            continue
        for got, f in ((s, mp.sin), (c, mp.cos)):
            ref = f(mp.mpf(float(x)))
            if ref != 0:
                worst = max(worst, float(abs(mp.mpf(float(got)) - ref)) / np.spacing(abs(float(ref))))
    assert worst < 1.0, worst


@pytest.mark.skipif(not FORMS, reason="the CPU has no AVX2")
def test_vector_math_runs_are_close_and_the_same_for_every_width_and_thread_count(monkeypatch):
    """Not bit-identical to the scalar path (sin and cos within an ulp of it), so said in the summary; the same run
    with 4 or 8 lanes and any number of threads."""
    monkeypatch.setenv("ELGEN_THREADS_MIN_AGENTS", "1")
    from elgen.bench.fleet import fleet_spec
    spec = fleet_spec(20, "two_link").with_overrides({"simulation.output_step": 0.01})
    b = elgen.codegen(spec)
    ref = elgen.simulate(spec, build=b, t_end=0.4, simd="off")
    runs = [elgen.simulate(spec, build=b, t_end=0.4, simd=s, math="vector", threads=t)
            for s, t in [(f, 1) for f in FORMS] + [(FORMS[-1], 2)]]
    ex = runs[0].summary["execution"]
    assert ex["math"] == "vector" and ex["bit_identical_to_scalar"] is False and "vector sin and cos" in ex["note"]
    assert all(same_run(runs[0], r) for r in runs[1:])
    assert not same_run(ref, runs[0]) and np.abs(ref.x[ref.t <= 0.1] - runs[0].x[ref.t <= 0.1]).max() < 1e-12
    off = elgen.simulate(spec, build=b, t_end=0.05, simd="off", math="vector")
    assert off.summary["execution"]["math"] == "libm"          # vector math lives in the SIMD form only


@pytest.mark.skipif(not FORMS, reason="the CPU has no AVX2")
def test_cli_math_option(cli, tmp_path, monkeypatch):
    import json
    out = tmp_path / "run"
    r = cli("simulate", PAPER / "sim2_directed.toml", "--t-end", "0.05", "--math", "vector", "--no-plots", "--out", out)
    assert r.code == 0 and "vector sin and cos (not bit-identical to the scalar path)" in r.out, r
    assert json.loads((out / "summary.json").read_text())["execution"]["math"] == "vector"
    monkeypatch.setenv("ELGEN_MATH", "fast")
    r = cli("simulate", PAPER / "sim2_directed.toml", "--t-end", "0.05", "--out", tmp_path / "r2")
    assert r.code == 2 and "$ELGEN_MATH must be one of libm, vector" in r.err and "Traceback" not in r.err, r
