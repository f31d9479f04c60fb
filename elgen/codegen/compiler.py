"""The C compiler: which one, its version and flags (all part of the build hash), and running it."""
from __future__ import annotations

import os
import shlex
import shutil
import subprocess
from dataclasses import dataclass
from functools import lru_cache

from ..errors import BuildError

# -O3: the generated expressions and the driver are inlined into one translation unit.
# -ffp-contract=off: no fused multiply-add, so results do not depend on the target's FMA support.
# -fno-math-errno: sqrt/exp without errno bookkeeping (IEEE results are unchanged).
# -fno-semantic-interposition: exported functions of the same translation unit may be inlined.
CFLAGS = ("-O3", "-fPIC", "-fno-semantic-interposition", "-std=gnu99", "-ffp-contract=off", "-fno-math-errno")
# The second unit (elgen_model.c: model functions, errors, Lyapunov terms; not on the driver's hot path):
# -O1 while it is small, -O0 above MODEL_O0_LINES lines (a 7-DOF arm's C and Y are tens of thousands of
# lines; optimising them took most of a cold build). Without -ffast-math the optimisation level does not
# change a floating-point result.
MODEL_O0_LINES = 20000


def model_cflags(cflags: tuple[str, ...], lines: int) -> tuple[str, ...]:
    level = "-O0" if lines > MODEL_O0_LINES else "-O1"
    return tuple(level if f == "-O3" else f for f in cflags if f != "-fno-semantic-interposition")


# The driver's unit (elgen_lib.c: the driver and the generated functions it calls) at -O2 instead of -O3 when
# those functions are above LIB_O2_LINES lines (a 7-joint arm's: -O3 took a third longer there and was not
# faster to run); small agents, whose closed loop is inlined into the driver's loops, keep -O3.
LIB_O2_LINES = 6000


def lib_cflags(cflags: tuple[str, ...], agent_lines: int) -> tuple[str, ...]:
    return tuple("-O2" if f == "-O3" and agent_lines > LIB_O2_LINES else f for f in cflags)
LDFLAGS = ("-shared", "-Wl,-Bsymbolic", "-pthread", "-lm")   # -pthread: the driver's threads
ENV_CFLAGS_EXTRA = "ELGEN_CFLAGS_EXTRA"   # more flags, after CFLAGS (e.g. the sanitizers of make test-sanitize)
CASADI_TYPES = {"casadi_int": "long long int", "casadi_real": "double"}


def usable_cpus() -> int:
    """The CPUs this process may run on (its affinity mask where the platform has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


@dataclass(frozen=True)
class Compiler:
    command: tuple[str, ...]     # e.g. ("gcc",) or from $CC
    version: str                 # first line of `cc --version`
    cflags: tuple[str, ...] = CFLAGS
    ldflags: tuple[str, ...] = LDFLAGS

    def identity(self) -> dict:
        """What of the compiler goes into the build hash."""
        return {"command": list(self.command), "version": self.version, "cflags": list(self.cflags),
                "ldflags": list(self.ldflags), "types": CASADI_TYPES}

    def compile_shared(self, sources: list[str], output: str, cwd: str) -> str:
        """Compile ``sources`` into the shared library ``output``; returns the compiler's output."""
        return self._run([*self.command, *self.cflags, "-o", output, *sources, *self.ldflags], cwd)

    def compile_units(self, units: list[tuple[str, tuple[str, ...]]], output: str, cwd: str,
                      jobs: int | None = None) -> str:
        """Compile each (source, cflags) to an object, at most ``jobs`` at a time (default: the CPUs this process
        may use) and started in the given order, so the longest unit, given first, has a core to itself; then
        link them into the shared library ``output``; returns the compilers' output."""
        from concurrent.futures import ThreadPoolExecutor
        jobs = max(1, min(len(units), jobs or usable_cpus()))
        objects, cmds = [], []
        for source, flags in units:
            obj = f"{os.path.splitext(source)[0]}.o"
            cmds.append([*self.command, *flags, "-c", "-o", obj, source])
            objects.append(obj)

        def one(cmd):
            try:
                proc = subprocess.run(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                      timeout=600)
            except FileNotFoundError:
                return cmd, None, f"C compiler {self.command[0]!r} not found; install gcc or set CC"
            except subprocess.TimeoutExpired:
                return cmd, None, f"the C compiler timed out after 600 s: {shlex.join(cmd)}"
            return cmd, proc.returncode, proc.stdout or ""

        with ThreadPoolExecutor(max_workers=jobs) as pool:      # FIFO: units start in the order given
            results = list(pool.map(one, cmds))
        for cmd, code, out in results:
            if code is None:
                raise BuildError(out)
        for cmd, code, out in results:
            if code != 0:
                raise BuildError(f"the C compiler failed (exit {code}) in {cwd}:\n$ {shlex.join(cmd)}\n{out.strip()}")
        logs = [out for _, _, out in results]
        extra = [f for f in self.cflags[len(CFLAGS):] if self.cflags[:len(CFLAGS)] == CFLAGS]   # e.g. sanitizers
        link = self._run([*self.command, *extra, "-o", output, *objects, *self.ldflags], cwd)
        for obj in objects:
            try:
                os.remove(os.path.join(cwd, obj))
            except OSError:
                pass
        return "".join(logs) + link

    def _run(self, cmd: list[str], cwd: str) -> str:
        try:
            proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=600)
        except FileNotFoundError:
            raise BuildError(f"C compiler {self.command[0]!r} not found; install gcc or set CC") from None
        except subprocess.TimeoutExpired:
            raise BuildError(f"the C compiler timed out after 600 s: {shlex.join(cmd)}") from None
        log = (proc.stdout or "") + (proc.stderr or "")
        if proc.returncode != 0:
            raise BuildError(f"the C compiler failed (exit {proc.returncode}) in {cwd}:\n$ {shlex.join(cmd)}\n"
                             f"{log.strip()}")
        return log


@lru_cache(maxsize=None)
def _probe(command: tuple[str, ...]) -> str:
    exe = shutil.which(command[0])
    if exe is None:
        raise BuildError(f"C compiler {command[0]!r} not found on PATH; install gcc or set the CC "
                         "environment variable to a C compiler")
    try:
        proc = subprocess.run([*command, "--version"], capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise BuildError(f"cannot run the C compiler {command[0]!r}: {exc}") from None
    if proc.returncode != 0:
        raise BuildError(f"`{shlex.join([*command, '--version'])}` failed (exit {proc.returncode}):\n"
                         f"{(proc.stdout + proc.stderr).strip()}")
    lines = (proc.stdout or proc.stderr).strip().splitlines()
    return lines[0] if lines else "unknown"


def extra_cflags() -> tuple[str, ...]:
    """$ELGEN_CFLAGS_EXTRA split like a shell would (they enter the build hash with the other flags)."""
    text = os.environ.get(ENV_CFLAGS_EXTRA, "")
    try:
        return tuple(shlex.split(text))
    except ValueError as exc:
        raise BuildError(f"${ENV_CFLAGS_EXTRA} = {text!r} cannot be split into flags: {exc}") from None


def find_compiler() -> Compiler:
    """$CC if set (may include arguments), else gcc; CFLAGS followed by $ELGEN_CFLAGS_EXTRA."""
    command = tuple(shlex.split(os.environ.get("CC", "") or "gcc"))
    return Compiler(command=command, version=_probe(command), cflags=CFLAGS + extra_cflags())
