"""The libm floor of ``make bench``: the least time per agent-step that any form bit-identical to the scalar path can
take, measured in the same run as the forms it bounds.

A bit-identical form evaluates every transcendental function by libm, lane by lane (elgen.codegen.simd), so per
follower and rk4 step it makes at least 4 x (the closed loop's libm calls) + (the trigger's) calls, whatever else
it vectorises. Times the cost of one call (``sincos_cost.c``, elgen's compiler and flags, arguments in the
range of the joint angles the benchmarks run through; the cheaper of two ranges, so the floor stays below
the true cost), and turns it into floors for the two-link fleets and Simulation 2's roofline.
"""
from __future__ import annotations

import ctypes
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "sincos_cost.c"
RANGES = ((0.05, 0.85), (0.85, 1.6))    # rad: libm's first two argument ranges; Sim 2's and the fleets' q2 lie in them
N_ARGS = 1 << 15


def calls_per_agent_step(simd_functions: dict, stages: int = 4) -> int:
    """libm calls per follower and rk4 step from build.json fast_path.simd.functions: ``stages`` closed-loop
    evaluations and one trigger evaluation (a mixed build: its cheapest structure, so the floor stays a floor)."""
    per = simd_functions.get("structures", [simd_functions])
    counts = [stages * p.get("rhs", {}).get("libm_calls_per_lane", 0) + p.get("trigger", {}).get("libm_calls_per_lane", 0)
              for p in per]
    return min(counts) if counts else 0


def _load(folder: Path):
    from ..codegen.compiler import find_compiler
    lib = folder / "libsincos_cost.so"
    find_compiler().compile_shared([str(SOURCE)], str(lib), str(folder))
    dll = ctypes.CDLL(str(lib))
    f = dll.elgen_sincos_ns
    P_d = ctypes.POINTER(ctypes.c_double)
    f.argtypes = [P_d, ctypes.c_long, ctypes.c_long, P_d]
    f.restype = ctypes.c_double
    return f, dll


def arguments(seed: int = 0) -> list[np.ndarray]:
    """The N_ARGS arguments timed per range (uniform, distinct)."""
    rng = np.random.default_rng(seed)
    return [np.ascontiguousarray(rng.uniform(lo, hi, N_ARGS)) for lo, hi in RANGES]


def sincos_ns(repeat: int = 7, rounds: int = 8, seed: int = 0) -> dict:
    """ns per sincos call: per range, the best of ``repeat`` timings of ``rounds`` x N_ARGS calls; ``ns`` is the
    cheaper range's. ``checksum``: Σ sin x cos x over the calls of one timing (the program's, to be checked)."""
    out = {"ranges": {}, "args": N_ARGS, "rounds": rounds}
    with tempfile.TemporaryDirectory(prefix="elgen-libm-") as tmp:
        f, _dll = _load(Path(tmp))
        for (lo, hi), x in zip(RANGES, arguments(seed)):
            chk = ctypes.c_double()
            best = min(f(x.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), N_ARGS, rounds, ctypes.byref(chk))
                       for _ in range(repeat))
            out["ranges"][f"{lo:g}..{hi:g}"] = {"ns": best, "checksum": chk.value}
    out["ns"] = min(r["ns"] for r in out["ranges"].values())
    return out


def measure(fleets: list[dict], roofline: dict, fleet_functions: dict, sim2_functions: dict, repeat: int = 7) -> dict:
    """Floors beside the measured rows: ``fleets`` (elgen.bench.threads rows: n, scalar_ns, simd_ns), ``roofline``
    ({hand_s, steps, agents}: elgen.bench.roofline's hand-written time, Simulation 2's steps and followers), and the
    two builds' fast_path.simd.functions."""
    cost = sincos_ns(repeat=repeat)
    ns = cost["ns"]
    c_fleet = calls_per_agent_step(fleet_functions)
    rows = [{"n": r["n"], "floor_ns": c_fleet * ns, "floor_over_scalar": c_fleet * ns / r["scalar_ns"],
             "simd_over_floor": r["simd_ns"] / (c_fleet * ns) if c_fleet else None} for r in fleets]
    c_sim2 = calls_per_agent_step(sim2_functions)
    floor_s = c_sim2 * ns * 1e-9 * roofline["agents"] * roofline["steps"]
    return {"sincos_ns": ns, "sincos_ns_by_range": {k: v["ns"] for k, v in cost["ranges"].items()},
            "fleet_calls_per_agent_step": c_fleet, "fleets": rows,
            "sim2_calls_per_agent_step": c_sim2, "roofline_floor_s": floor_s,
            "roofline_floor_ratio": floor_s / roofline["hand_s"]}


def table(r: dict) -> list[str]:
    by = ", ".join(f"{k} rad {v:.1f} ns" for k, v in r["sincos_ns_by_range"].items())
    lines = [f"libm floor of the bit-identical forms: one sincos call {r['sincos_ns']:.1f} ns ({by}; the cheaper "
             f"taken), called per follower and lane"]
    for row in r["fleets"]:
        lines.append(f"  two-link fleet n = {row['n']}: {r['fleet_calls_per_agent_step']} calls per agent-step -> "
                     f"floor {row['floor_ns']:.1f} ns = {row['floor_over_scalar']:.2f} x the scalar fast path "
                     f"(target 0.4); the SIMD form runs at {row['simd_over_floor']:.2f} x the floor")
    lines.append(f"  Sim 2 roofline: {r['sim2_calls_per_agent_step']} calls per agent-step -> floor "
                 f"{r['roofline_floor_s']:.3f} s = {r['roofline_floor_ratio']:.2f} x the hand-written program "
                 f"(target 0.7)")
    return lines
