"""How the compiled driver executes a run: the SIMD form of the fast path and threads (elgen_exec of
elgen_api.h). None of it changes a result: every form and thread count gives the same run bit for bit.

``simd``: "auto" (default; $ELGEN_SIMD): the widest instruction set of the build that the CPU runs (AVX-512F,
8 lanes; AVX2, 4 lanes), else the scalar fast path; "avx2" at most AVX2; "off" the scalar fast path.
``threads``: 1 (default; $ELGEN_THREADS), a number, or "auto" (the CPUs this process may use); followers are
split over the threads within each step, but only when every thread gets at least ``min_agents`` followers
(the measured crossover, elgen_driver_threads.c, scaled by the size of the closed loop; $ELGEN_THREADS_MIN_AGENTS
sets it), so small networks run on one thread whatever is asked.
``math``: "libm" (default; $ELGEN_MATH): every function as the scalar code computes it, runs bit-identical to the
scalar path; "vector": in the SIMD form, sin and cos by elgen's vector functions (elgen_simd_math.h, error below
one ulp): faster, but the runs differ from the scalar path by rounding (and then by the event-triggered loop's
amplification of it), so they are not bit-identical to it; they are the same with 4 or 8 lanes and any threads.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

from ..errors import SpecError

SIMD = {"auto": -1, "off": 0, "avx2": 4, "avx512": 8}
MATH = {"libm": 0, "vector": 1}
ENV_SIMD, ENV_THREADS, ENV_MIN_AGENTS, ENV_MATH = "ELGEN_SIMD", "ELGEN_THREADS", "ELGEN_THREADS_MIN_AGENTS", "ELGEN_MATH"
MAX_THREADS = 256


@dataclass(frozen=True)
class Execution:
    simd: int = -1            # elgen_exec.simd
    threads: int = 1
    simd_name: str = "auto"
    min_agents: int = 0       # followers per thread from which threads are used (0: the library's estimate)
    math: str = "libm"

    @classmethod
    def resolve(cls, simd=None, threads=None, math=None, *, simd_key: str = "--simd", threads_key: str = "--threads",
                math_key: str = "--math"):
        """From the arguments, else the environment, else the defaults; SpecError naming the option (or the
        environment variable) for a bad value."""
        if simd is None:
            simd, simd_key = os.environ.get(ENV_SIMD) or "auto", f"${ENV_SIMD}" if os.environ.get(ENV_SIMD) else simd_key
        name = str(simd).strip().lower()
        if name not in SIMD:
            raise SpecError(f"{simd_key} must be one of {', '.join(SIMD)}, got {simd!r}", key=simd_key)
        if threads is None:
            env = os.environ.get(ENV_THREADS)
            threads, threads_key = (env, f"${ENV_THREADS}") if env else (1, threads_key)
        env = os.environ.get(ENV_MIN_AGENTS)
        min_agents = 0
        if env:
            try:
                min_agents = int(env)
            except ValueError:
                min_agents = -1
            if min_agents < 1:
                raise SpecError(f"${ENV_MIN_AGENTS} must be a positive whole number of followers, got {env!r}",
                                key=f"${ENV_MIN_AGENTS}")
        if math is None:
            math, math_key = (os.environ[ENV_MATH], f"${ENV_MATH}") if os.environ.get(ENV_MATH) else ("libm", math_key)
        mname = str(math).strip().lower()
        if mname not in MATH:
            raise SpecError(f"{math_key} must be one of {', '.join(MATH)}, got {math!r}", key=math_key)
        return cls(simd=SIMD[name], threads=parse_threads(threads, threads_key), simd_name=name, min_agents=min_agents,
                   math=mname)


def available_cpus() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def parse_threads(value, key: str = "--threads") -> int:
    """A thread count: a positive integer or "auto"; SpecError naming ``key`` otherwise."""
    if isinstance(value, str) and value.strip().lower() == "auto":
        return available_cpus()
    try:
        n = int(str(value).strip()) if not isinstance(value, bool) else None
    except ValueError:
        n = None
    if n is None or str(value).strip() not in (str(n), f"+{n}") or not 1 <= n <= MAX_THREADS:
        raise SpecError(f"{key} must be a whole number of threads from 1 to {MAX_THREADS}, or auto; got {value!r}",
                        key=key)
    return n


def summary(raw, asked: Execution) -> dict:
    """summary.json's "execution": which form of the hot functions ran, on how many threads."""
    form = ("simd" if raw.simd_lanes else "fast") if raw.fast_path else "general"
    return {"form": form, "simd_isa": raw.simd_isa or None, "simd_lanes": int(raw.simd_lanes),
            "simd_asked": asked.simd_name, "threads": int(raw.threads), "threads_asked": int(asked.threads),
            "math": "vector" if raw.vector_math else "libm", "math_asked": asked.math,
            "bit_identical_to_scalar": not raw.vector_math, "note": raw.exec_note}
