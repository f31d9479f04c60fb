"""The SIMD and threads lines of ``make bench``: two-link fleets (elgen.bench.fleet.fleet_spec: a random digraph,
constant gain, mixed trigger, rk4 at h = 5e-5), nanoseconds per agent-step of the scalar fast path (one follower at
a time: the path before the SIMD form), the SIMD form on one thread and on two, all in the same run (best of
``repeat``, interleaved), with their runs compared bit for bit; and the crossover of two threads: the smallest
fleet at which two threads beat one (threads forced with ELGEN_THREADS_MIN_AGENTS=1), which sets the driver's
ELGEN_THREADS_WORK."""
from __future__ import annotations

import os

import numpy as np

CONFIGS = (("scalar", "off", 1, "libm"), ("simd", "auto", 1, "libm"), ("simd_2_threads", "auto", 2, "libm"),
           ("vector", "auto", 1, "vector"), ("vector_2_threads", "auto", 2, "vector"))


def _forced(fn):
    """``fn()`` with threads whatever the size (ELGEN_THREADS_MIN_AGENTS=1)."""
    old = os.environ.get("ELGEN_THREADS_MIN_AGENTS")
    os.environ["ELGEN_THREADS_MIN_AGENTS"] = "1"
    try:
        return fn()
    finally:
        if old is None:
            os.environ.pop("ELGEN_THREADS_MIN_AGENTS", None)
        else:
            os.environ["ELGEN_THREADS_MIN_AGENTS"] = old


def fleet_row(n: int, steps: int, repeat: int = 3) -> dict:
    import elgen
    from .fleet import fleet_spec
    spec = fleet_spec(n, "two_link")
    b = elgen.codegen(spec)
    T = steps * spec.simulation.step
    best, last = {}, {}
    for _ in range(repeat):
        for name, simd, threads, math in CONFIGS:
            r = elgen.simulate(spec, build=b, t_end=T, simd=simd, threads=threads, math=math)
            best[name] = min(best.get(name, np.inf), r.summary["wall_time_s"])
            last[name] = r
    same_as = lambda a, r: (np.array_equal(a.x_final, r.x_final) and np.array_equal(a.events_time, r.events_time)  # noqa: E731
                            and np.array_equal(a.events_agent, r.events_agent))
    ref = last["scalar"]
    same = all(same_as(ref, last[k]) for k in ("simd", "simd_2_threads"))
    vec_same = same_as(last["vector"], last["vector_2_threads"])
    ns = {k: v / (steps * n) * 1e9 for k, v in best.items()}
    ex = last["simd_2_threads"].summary["execution"]
    return {"n": n, "steps": steps, **{f"{k}_ns": v for k, v in ns.items()},
            "simd_over_scalar": ns["simd"] / ns["scalar"], "two_threads_speedup": ns["simd"] / ns["simd_2_threads"],
            "vector_over_scalar": ns["vector"] / ns["scalar"],
            "vector_two_threads_speedup": ns["vector"] / ns["vector_2_threads"],
            "threads_used": ex["threads"], "simd_isa": ex["simd_isa"], "same_runs": same,
            "vector_runs_same_on_threads": vec_same}


def crossover(sizes=(100, 200, 400, 800, 1600, 3200), agent_steps: float = 1.5e6, repeat: int = 3) -> dict:
    """ns per agent-step of one and two threads (forced) per fleet size; the smallest size from which two threads
    stay faster."""
    import elgen
    from .fleet import fleet_spec
    rows = []
    for n in sizes:
        spec = fleet_spec(n, "two_link")
        b = elgen.codegen(spec)
        steps = max(50, int(agent_steps / n))
        T = steps * spec.simulation.step
        best = {1: np.inf, 2: np.inf}
        for _ in range(repeat):
            for th in (1, 2):
                r = _forced(lambda: elgen.simulate(spec, build=b, t_end=T, threads=th))
                best[th] = min(best[th], r.summary["wall_time_s"])
        rows.append({"n": n, "one_ns": best[1] / (steps * n) * 1e9, "two_ns": best[2] / (steps * n) * 1e9,
                     "speedup": best[1] / best[2]})
    pays = [r["n"] for k, r in enumerate(rows) if all(x["speedup"] > 1.0 for x in rows[k:])]
    return {"rows": rows, "pays_from_n": pays[0] if pays else None}


def measure(quick: bool = False, repeat: int = 3) -> dict:
    sizes = (1000, 10_000) if not quick else (200, 1000)
    rows = [fleet_row(n, max(20, int((4e5 if quick else 3e6) / n)), repeat) for n in sizes]
    cross = crossover(sizes=(100, 400, 1600) if quick else (100, 200, 400, 800, 1600, 3200),
                      agent_steps=3e5 if quick else 1.5e6, repeat=repeat)
    return {"fleets": rows, "crossover": cross}


def table(r: dict) -> list[str]:
    lines = ["two-link fleets, rk4, ns per agent-step: the scalar fast path (one follower at a time, the path before "
             "the SIMD form), the SIMD form (libm: bit-identical; vector math: not) on one and two threads:",
             f"  {'n':>6}  {'scalar':>7}  {'SIMD':>7}  {'/scalar':>7}  {'2 thr':>7}  {'x':>5}  {'vector':>7}  {'/scalar':>7}  "
             f"{'2 thr':>7}  {'x':>5}  bit-identical"]
    for row in r["fleets"]:
        lines.append(f"  {row['n']:>6}  {row['scalar_ns']:7.1f}  {row['simd_ns']:7.1f}  {row['simd_over_scalar']:7.2f}  "
                     f"{row['simd_2_threads_ns']:7.1f}  {row['two_threads_speedup']:5.2f}  {row['vector_ns']:7.1f}  "
                     f"{row['vector_over_scalar']:7.2f}  {row['vector_2_threads_ns']:7.1f}  "
                     f"{row['vector_two_threads_speedup']:5.2f}  {row['same_runs']}"
                     + ("" if row["threads_used"] == 2 else f"  ({row['threads_used']} thread used)"))
    c = r["crossover"]
    lines.append("  two threads forced, by size: " + ", ".join(f"n = {x['n']}: {x['speedup']:.2f}x" for x in c["rows"])
                 + f"; they pay from n = {c['pays_from_n']}")
    return lines


if __name__ == "__main__":
    print("\n".join(table(measure())))
