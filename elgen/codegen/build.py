"""Build one spec's agent library: generate, hash, compile into ``<root>/<name>-<hash>/``, reuse when cached.

The hash covers everything that changes the compiled code: the generated agent source, the driver
sources, the layouts, the elgen and CasADi versions, the compiler (command, version, flags) and the
pinned casadi_int / casadi_real types. Numbers (parameters, gains, network, initial state) are
runtime inputs and do not enter it, so a sweep over them reuses one build.

Concurrency: builds of the same folder are serialised by a file lock; each build happens in a
private temporary folder that is installed with ``os.replace`` only when complete, so no process
ever sees a half-written library. The library's file name carries the hash (``ctypes`` caches
libraries by path).

Integrity (elgen.codegen.cache): build.json records the sha256 of every file of the build; a reuse
verifies them, and a damaged entry (truncated library, missing file, half-written build.json) is
rebuilt in place with one line on stderr. A cache folder that cannot be written is still read; a build
it lacks goes to a per-user temporary folder, and the message says so.

Structure index: generating the C (to hash it) needs the symbolic model, i.e. SymPy and the model's
derivation, which costs more than a short run. ``codegen(spec, with_law=False)`` first looks the spec up
by :func:`structure_key` (what the generated code is made from: the agent table, the URDF's bytes,
the controller and trigger kinds, elgen's own sources, the versions of CasADi, SymPy and NumPy, the
compiler) in ``<root>/.index/``; a hit whose folder verifies is returned without building the model
(``Build.law`` is None; ``layout`` has the sizes). Every full lookup records its key, so the index is
only ever a shortcut to a folder the full path chose.
"""
from __future__ import annotations

import ctypes
import hashlib
import json
import os
import re
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from pathlib import Path
from string import Template

import casadi as ca
import numpy as np
from filelock import FileLock

from .._version import __version__
from ..control import AgentLaw, law_for_spec, runtime_inputs
from ..errors import BuildError
from . import cache
from .cache import DEFAULT_ROOT, ENV_ROOT, root_folder  # noqa: F401  (root_folder: public here too)
from .compiler import CFLAGS, Compiler, find_compiler, lib_cflags, model_cflags
from .generate import (AGENT_SOURCE, MODEL_SOURCE, controller_functions, fast_block, fast_functions, rhs_uses_sums,
                       structure_prefix, structures_header, work_sizes, write_sources)
from .simd import ISAS, O2_INSTRUCTIONS, SIMD_SOURCE, NotVectorizable, build_isas, isa_flags, isa_unit, simd_source

CSRC_FILES = ("elgen_api.h", "elgen_driver.c", "elgen_driver_simd.c", "elgen_driver_threads.c",
              "elgen_driver_threads_dopri5.c", "elgen_controller.h",
              "elgen_controller.c",
              "elgen_simd.h", "elgen_simd_math.h", "elgen_simd_stages.c")
ABI_VERSION = 9
CACHE_FORMAT = 2          # 2: build.json holds checksums (older entries get new folders; `elgen cache clear`)
_LOADED: dict[str, ctypes.CDLL] = {}


@dataclass
class Build:
    """A compiled library for one spec structure."""

    name: str
    hash: str
    folder: Path
    library: Path
    layout: dict
    meta: dict = field(repr=False)
    cached: bool = False
    build_time_s: float = 0.0
    law: object = field(default=None, repr=False)    # the AgentLaw it was generated from (this process only;
                                                     # None for a mixed build)
    laws: tuple = field(default=(), repr=False)      # one AgentLaw per structure (this process only)

    @property
    def mixed(self) -> bool:
        return bool(self.layout.get("mixed"))

    def load(self) -> ctypes.CDLL:
        """The library loaded through ctypes (once per process and path)."""
        key = str(self.library)
        lib = _LOADED.get(key)
        if lib is None:
            try:
                lib = ctypes.CDLL(key, mode=getattr(os, "RTLD_LOCAL", 0))
            except OSError as exc:
                raise BuildError(f"cannot load {key}: {exc}") from None
            lib.elgen_abi_version.restype = ctypes.c_int
            if lib.elgen_abi_version() != ABI_VERSION:
                raise BuildError(f"{key} has ABI version {lib.elgen_abi_version()}, expected {ABI_VERSION}; "
                                 "remove the folder to rebuild it")
            _LOADED[key] = lib
        return lib

    def function(self, name: str) -> ca.Function:
        """A generated C function (e.g. ``"rhs"``, ``"M"``) as a CasADi Function calling the compiled code."""
        return ca.external(f"elgen_{name}", str(self.library))


def safe_name(name: str) -> str:
    s = re.sub(r"[^A-Za-z0-9_]+", "_", name).strip("_")
    return s or "spec"


def _csrc(name: str) -> str:
    return resources.files("elgen.codegen").joinpath("csrc", name).read_text(encoding="utf-8")


def content_hash(agent_c: str, layout: dict, compiler: Compiler, model_c: str = "", simd_c: str = "",
                 simd_isas: tuple[str, ...] = tuple(ISAS)) -> str:
    h = hashlib.sha256()
    parts = {"agent_c": agent_c, "model_c": model_c, "model_cflags": list(_model_flags(compiler, model_c)),
             "simd_c": simd_c, "simd_isas": {k: list(ISAS[k][1]) for k in simd_isas} if simd_c else {},
             "simd_o2": O2_INSTRUCTIONS, "lib_cflags": list(_lib_flags(compiler, agent_c)),
             "layout": layout, "elgen": __version__, "casadi": ca.__version__,
             "compiler": compiler.identity(), "abi": ABI_VERSION, "cache": CACHE_FORMAT,
             "csrc": {f: _csrc(f) for f in (*CSRC_FILES, "elgen.h.in")}}
    h.update(json.dumps(parts, sort_keys=True).encode())
    return h.hexdigest()[:16]


def _model_flags(compiler: Compiler, model_c: str) -> tuple[str, ...]:
    return model_cflags(compiler.cflags, model_c.count("\n"))


def _lib_flags(compiler: Compiler, agent_c: str) -> tuple[str, ...]:
    return lib_cflags(compiler.cflags, agent_c.count("\n"))


def _c_array(name: str, ctype: str, values) -> str:
    vals = np.asarray(values).ravel()
    if ctype == "double":
        body = ", ".join(repr(float(v)) for v in vals)
    else:
        body = ", ".join(str(int(v)) for v in vals)
    return f"static const {ctype} {name}[{max(len(vals), 1)}] = {{{body or '0'}}};\n"


def example_data(spec, laws, steps: int = 10) -> str:
    from ..control.inputs import FleetInputs, _module, fleet_inputs
    if spec.initial is not None:
        fi = fleet_inputs(spec, laws)
        note = ""
    else:   # codegen does not need initial conditions; the example then starts at rest at the origin
        mod = _module(spec.controller.kind)
        structure = np.asarray(spec.structure_of)
        wp, wk = max(lw.npar for lw in laws), max(lw.nk for lw in laws)
        par, gains = np.zeros((spec.n, wp)), np.zeros((spec.n, wk))
        for g in spec.groups:
            lw = laws[structure[g.first]]
            par[g.first:g.first + g.count, :lw.npar] = spec.group_model(g).param_table
            gains[g.first:g.first + g.count, :lw.nk] = mod.gains(spec, g)
        fi = FleetInputs(laws=tuple(laws), structure=structure, x0=np.zeros((spec.n, max(lw.nx for lw in laws))),
                         par=par, gains=gains, q0=np.zeros(laws[0].p))
        note = " The spec has no [initial] table: the example starts with every state at 0."
    indptr, indices, weights = spec.network.csr()
    h = spec.simulation.step
    nx, npar, nk = fi.nx, fi.npar, fi.nk
    return ("/* Numbers of the spec '%s' this folder was built from (runtime inputs of the library).%s */\n"
            % (spec.name, note) + f"#define EX_N {spec.n}\n#define EX_STEPS {steps}\n#define EX_H {h!r}\n"
            + f"#define EX_NX {int(nx.sum())}\n#define EX_NPAR {int(npar.sum())}\n#define EX_NK {int(nk.sum())}\n"
            + _c_array("ex_indptr", "elgen_int", indptr) + _c_array("ex_indices", "elgen_int", indices)
            + _c_array("ex_weights", "double", weights) + _c_array("ex_q0", "double", fi.q0)
            + _c_array("ex_x0", "double", FleetInputs.pack(fi.x0, nx))
            + _c_array("ex_par", "double", FleetInputs.pack(fi.par, npar))
            + _c_array("ex_gains", "double", FleetInputs.pack(fi.gains, nk))
            + _c_array("ex_structure", "elgen_int", fi.structure) + _c_array("ex_nx", "elgen_int", nx))


def _header(spec, laws, digest: str) -> str:
    fmt = lambda names: ", ".join(f"{i}:{nm}" for i, nm in enumerate(names)) or "(none)"
    law = laws[0]
    sz = work_sizes([f for lw in laws for f in controller_functions(lw)])
    if len(laws) == 1:
        agent = spec.agent
        mixed_defines, mixed_include = "#define ELGEN_MIXED 0\n#define ELGEN_NSTRUCT 1\n", ""
        agent_line, params = agent.name, agent.param_names
        nx, npar, nk = law.nx, law.npar, law.nk
    else:
        agents = [spec.group_model(g[0]) for g in spec.structures]
        lines = ["#define ELGEN_MIXED 1", f"#define ELGEN_NSTRUCT {len(laws)}",
                 "/* Mixed build: the followers have different agent structures. Structure k's functions are",
                 " * elgen_s<k>_rhs, _hold, _trigger, _errors, _lyapunov, _ctrl_rate, _M, _C, _g, _Y, _theta,",
                 " * _qddot (same signatures as above); ELGEN_NX, ELGEN_NPAR, ELGEN_NK are the largest sizes. */"]
        for k, (lw, ag) in enumerate(zip(laws, agents)):
            lines += [f"/* structure {k}: {ag.name} ({ag.dof} coordinates: {', '.join(ag.coordinates)})",
                      f" *   x: {fmt(lw.state_names)}", f" *   par: {fmt(ag.param_names)}",
                      f" *   k: {fmt(lw.gain_names)} */",
                      f"#define ELGEN_S{k}_NX {lw.nx}", f"#define ELGEN_S{k}_NPAR {lw.npar}",
                      f"#define ELGEN_S{k}_NK {lw.nk}"]
        mixed_defines, mixed_include = "\n".join(lines) + "\n", '#include "elgen_structures.h"\n'
        agent_line = "mixed: " + ", ".join(f"{structure_prefix(k)}* = {ag.name}" for k, ag in enumerate(agents))
        params = ["(per structure, below)"]
        nx, npar, nk = (max(getattr(lw, a) for lw in laws) for a in ("nx", "npar", "nk"))
    return Template(_csrc("elgen.h.in")).substitute(
        sz_arg=sz["arg"], sz_res=sz["res"], sz_iw=sz["iw"], sz_w=sz["w"],
        mixed_defines=mixed_defines, mixed_include=mixed_include,
        name=spec.name, hash=digest, elgen_version=__version__, casadi_version=ca.__version__,
        controller=law.controller, controller_description=law.description, trigger=law.trigger_kind,
        agent=agent_line, dof=spec.dof, coordinates=", ".join(spec.groups[0].agent_spec.coordinates),
        state=fmt(law.state_names), memory=fmt(law.memory_names), params=fmt(params),
        gains=fmt(law.gain_names), errors=fmt(law.error_names), lyapunov=fmt(law.lyap_names),
        lyapunov_params=fmt(law.lyap_param_names), nx=nx, nm=law.nm, npar=npar, nk=nk, nw=law.nw,
        rhs_sums=int(any(rhs_uses_sums(lw) for lw in laws)))


def _complete(folder: Path, digest: str) -> dict | None:
    try:
        meta = json.loads((folder / "build.json").read_text())
    except (OSError, ValueError):
        return None
    if meta.get("hash") != digest or not (folder / meta.get("library", "-")).is_file():
        return None
    return meta


@lru_cache(maxsize=1)
def _elgen_sources_digest() -> str:
    """sha256 over elgen's own Python and C sources (any edit of the generators changes structure keys)."""
    base = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for path in sorted(base.rglob("*")):
        if path.suffix in (".py", ".c", ".h", ".in") and "__pycache__" not in path.parts and "data" != path.parts[len(base.parts)]:
            h.update(str(path.relative_to(base)).encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def _version(dist: str) -> str:
    try:
        from importlib.metadata import version
        return version(dist)
    except Exception:   # not installed: the key still differs from an installed one
        return "none"


def build_layout(spec, laws) -> dict:
    """What build.json records of the layouts (one structure: the AgentLaw's; mixed: one per structure)."""
    def one(law, agent):
        return {**law.layout(), "parameters": list(agent.param_names), "coordinates": list(agent.coordinates),
                "theta": list(agent.theta_names)}
    if len(laws) == 1:
        return one(laws[0], spec.agent)
    agents = [spec.group_model(g[0]) for g in spec.structures]
    per = [dict(one(lw, ag), agent=ag.name) for lw, ag in zip(laws, agents)]
    widest = max(range(len(laws)), key=lambda k: laws[k].nx)
    return {**per[widest], "mixed": True, "structures": per, "nx": max(lw.nx for lw in laws),
            "npar": max(lw.npar for lw in laws), "nk": max(lw.nk for lw in laws)}


FAST_MAX_INSTRUCTIONS = 20000   # larger closed loops get no fast path: its second copy would double their compile time


def fast_zero_parameters(spec) -> list[set[int]]:
    """Per structure (one, or each of a mixed build's), the parameters the fast path takes as 0: every
    follower of the structure has 0 there (e.g. g0). Other parameter values stay runtime inputs."""
    out = []
    for grp in spec.structures:
        table = np.vstack([np.atleast_2d(np.asarray(g.agent_spec.parameter_table, float)) for g in grp])
        out.append({j for j in range(table.shape[1]) if np.all(table[:, j] == 0.0)})
    return out


def structure_key(spec, compiler: Compiler, specialize: bool = True) -> str:
    """What the generated code and the build folder's name are made from (numbers such as gains, parameter
    values, the network and the initial state are runtime inputs; the agent table is kept whole, which only
    errs on the side of a miss)."""
    parts = {"name": safe_name(spec.name), "agent": spec.data.get("agent"), "agent_dir": str(spec.agent_dir),
             "controller": spec.controller.kind, "trigger": spec.trigger.kind, "elgen": __version__,
             "sources": _elgen_sources_digest(), "casadi": ca.__version__, "sympy": _version("sympy"),
             "numpy": np.__version__, "compiler": compiler.identity(), "abi": ABI_VERSION, "cache": CACHE_FORMAT}
    if specialize:                               # the fast path's built-in parameter values
        parts["fast_zero"] = [sorted(z) for z in fast_zero_parameters(spec)]
    if spec.trigger.kind == "custom":            # a custom rule's expressions and constants' names
        parts["trigger_rule"] = [spec.trigger.f, spec.trigger.deta, [nm for nm, _ in spec.trigger.parameters]]
    if len(spec.groups) > 1:                     # follower groups: each group's table, count and URDF
        parts["followers"] = spec.data.get("followers")
        parts["group_dirs"] = [str(d) for d in spec.group_dirs]
    urdfs = [getattr(g.agent_spec, "urdf", None) for g in spec.groups]
    if any(u is not None for u in urdfs):
        parts["urdf"] = [None if u is None else hashlib.sha256(Path(u).read_bytes()).hexdigest() for u in urdfs]
    return hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()).hexdigest()[:32]


def _indexed(spec, root: Path, key: str, t0: float) -> Build | None:
    """The build the index names for ``key``, when its folder verifies."""
    try:
        entry = json.loads((root / cache.INDEX / f"{key}.json").read_text())["entry"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    m = cache.ENTRY_NAME.match(str(entry))
    if m is None:
        return None
    meta, _ = cache.verify(root / entry, m["hash"])
    return None if meta is None else _found(spec, None, root / entry, meta, t0)


def _index(root: Path, key: str, entry: str) -> None:
    try:
        (root / cache.INDEX).mkdir(exist_ok=True)
        cache.write_json_atomic(root / cache.INDEX / f"{key}.json", {"entry": entry})
    except OSError:
        pass            # a cache folder that cannot be written only loses the shortcut


def _tell(say, message: str) -> None:
    """A line for the user: through ``say`` when given, else on stderr (a rebuild must never be silent)."""
    if say is not None:
        say(message)
    else:
        print(f"elgen: {message}", file=sys.stderr, flush=True)


def _work_folder(root: Path) -> tuple[Path | None, str | None]:
    """A private temporary folder inside ``root`` (created), or (None, why not)."""
    try:
        root.mkdir(parents=True, exist_ok=True)
        return Path(tempfile.mkdtemp(prefix=".tmp-", dir=root)), None
    except OSError as exc:
        return None, exc.strerror or str(exc)


def _found(spec, law, folder: Path, meta: dict, t0: float, laws: tuple = ()) -> Build:
    cache.touch_last_used(folder)
    return Build(name=spec.name, hash=meta["hash"], folder=folder, library=folder / meta["library"],
                 layout=meta["layout"], meta=meta, cached=True, build_time_s=time.perf_counter() - t0, law=law,
                 laws=laws)


def _simd_form(fns: list, prefixes: list[str], mixed: bool) -> tuple[str, dict]:
    """(elgen_simd_kernels.c, what build.json records) of the fast functions: "" and why not when there is none."""
    import platform
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return "", {"none": f"SIMD form for x86-64 only (this machine: {platform.machine()})"}
    try:
        text, info = simd_source(fns, prefixes, mixed)
    except NotVectorizable as exc:
        return "", {"none": str(exc)}
    size = _kernel_instructions(info)
    isas = build_isas(size)
    out = {"isas": {k: {"lanes": ISAS[k][0], "cflags": list(ISAS[k][1])} for k in isas}, "functions": info,
           "chosen": "at run time from the CPU (elgen_simd.h): the widest it runs, else the scalar fast path"}
    if len(isas) < len(ISAS):
        out["built_for"] = (f"kernels of {size} instructions (more than {O2_INSTRUCTIONS}): only the widest "
                            "instruction set this CPU runs is compiled")
    return text, out


def _fast_path(spec, laws, agents, specialize: bool) -> tuple[list, str, dict]:
    """(fast functions, their C block, what build.json records) of a build: one structure, or each
    structure of a mixed build (elgen_s<k>_rhs_fast, ...). build.json's record holds the SIMD form's
    ("simd") and the C text of its kernels ("simd_source", taken out before it is written)."""
    if not specialize:
        return [], "", {"none": "not asked for (specialize=False)"}
    sizes = [law.rhs.n_instructions() + law.hold.n_instructions() + law.trigger.n_instructions() for law in laws]
    if max(sizes) > FAST_MAX_INSTRUCTIONS:
        return [], "", {"none": f"the closed loop has {max(sizes)} instructions (fast path up to "
                                f"{FAST_MAX_INSTRUCTIONS}: a second copy would double the compile time)"}
    zeros = fast_zero_parameters(spec)
    prefixes = ["elgen_"] if len(laws) == 1 else [structure_prefix(k) for k in range(len(laws))]
    fns, per = [], []
    for law, agent, zero, pre in zip(laws, agents, zeros, prefixes):
        f, counts = fast_functions(law, zero, pre)
        fns += f
        per.append({"zero_parameters": [agent.param_names[j] for j in sorted(zero)], "functions": counts})
    info = per[0] if len(laws) == 1 else {"structures": [dict(p, agent=a.name) for p, a in zip(per, agents)]}
    block = fast_block(zeros, [law.npar for law in laws], fns, prefixes)
    simd_c, info["simd"] = _simd_form(fns, prefixes, len(laws) > 1)
    info["simd_source"] = simd_c
    return fns, block, info


def codegen(spec, out: str | os.PathLike | None = None, say=None, *, with_law: bool = True,
            specialize: bool = True) -> Build:
    """Generate and compile ``spec``'s agent library (or reuse the cached one). Raises BuildError.
    ``say``: a callable given one line before a compilation starts (e.g. print to stderr); a damaged cache
    entry that is rebuilt, or a cache folder that cannot be written, is reported through it (else on stderr).
    ``with_law=False``: a build found through the structure index comes without the symbolic AgentLaw
    (``Build.law`` None), which saves building the model; callers that need the law pass True.
    ``specialize``: also generate the fast path (the closed loop with the parameters every follower shares
    built in; the driver takes it when the problem's parameters are those; bit-identical results); a build
    made for other parameter values, or without it, runs the general functions."""
    t0 = time.perf_counter()
    spec.require("controller", "trigger")
    compiler = find_compiler()
    root = root_folder(out)
    key = structure_key(spec, compiler, specialize)
    if not with_law:
        found = _indexed(spec, root, key, t0)
        if found is not None:
            return found
    from ..control.inputs import laws_for_spec
    laws = laws_for_spec(spec) if spec.mixed else (law_for_spec(spec),)      # a mixed fleet: one per structure
    agents = [spec.group_model(g[0]) for g in spec.structures] if spec.mixed else [spec.agent]
    law = None if spec.mixed else laws[0]
    layout = build_layout(spec, laws)
    fast, fast_c, fast_info = _fast_path(spec, laws, agents, specialize)
    simd_c = fast_info.pop("simd_source", "")
    tmp, why = _work_folder(root)
    build_root = root
    if tmp is None:
        build_root = cache.fallback_root()
        tmp, why2 = _work_folder(build_root)
        if tmp is None:
            raise BuildError(f"cannot write to the cache folder {root} ({why}) nor to the temporary folder "
                             f"{build_root} ({why2}); set --out / $ELGEN_CODEGEN_DIR to a writable folder")
    try:
        write_sources(list(laws), agents, str(tmp), fast, fast_c)
        agent_c = (tmp / f"{AGENT_SOURCE}.c").read_text()
        model_c = (tmp / f"{MODEL_SOURCE}.c").read_text()
        digest = content_hash(agent_c, layout, compiler, model_c, simd_c, _simd_isas(fast_info))
        sname = safe_name(spec.name)
        entry = f"{sname}-{digest}"
        meta, _ = cache.verify(root / entry, digest)
        if meta is not None:                       # cached (also in a read-only cache folder)
            _index(root, key, entry)
            return _found(spec, law, root / entry, meta, t0, laws)
        if build_root != root:
            _tell(say, f"the cache folder {root} is not writable ({why}); building in the temporary folder "
                       f"{build_root} instead")
        folder = build_root / entry
        with FileLock(str(build_root / f".{entry}.lock"), timeout=900):
            meta, problem = cache.verify(folder, digest)
            if meta is not None:
                _index(build_root, key, entry)
                return _found(spec, law, folder, meta, t0, laws)
            if problem is not None:
                _tell(say, f"the cached build {folder} is damaged ({problem}); rebuilding it")
            elif say is not None:
                say(f"compiling {entry} with {compiler.command[0]} (not cached yet; a few seconds)")
            meta = _compile(spec, laws, agents, layout, compiler, tmp, digest, sname, fast_info, simd_c)
            cache.replace_folder(tmp, folder)
            tmp = None
            cache.touch_last_used(folder)
            _index(build_root, key, entry)
        return Build(name=spec.name, hash=digest, folder=folder, library=folder / meta["library"],
                     layout=meta["layout"], meta=meta, cached=False, build_time_s=time.perf_counter() - t0, law=law,
                     laws=tuple(laws))
    except OSError as exc:
        raise BuildError(f"cannot write the build in {build_root}: {exc}") from None
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


def _kernel_instructions(functions: dict) -> int:
    """Instructions of the SIMD kernels' closed loop and trigger, over every structure (build.json
    fast_path.simd.functions): what sets a SIMD unit's flags and instruction sets."""
    per = functions.get("structures", [functions])
    return sum(p.get(fn, {}).get("instructions", 0) for p in per for fn in ("rhs", "trigger"))


def _simd_isas(fast_info: dict | None) -> tuple[str, ...]:
    """The instruction sets the build's SIMD form is compiled for (build.json fast_path.simd.isas)."""
    return tuple((fast_info or {}).get("simd", {}).get("isas", ISAS))


def _rhs_cost(laws, fast_info: dict | None) -> int:
    """Instructions of one follower's closed loop as the driver runs it (the fast path's, else the general's; a
    mixed build: the cheapest structure's, so threads start no later than they pay)."""
    per = (fast_info or {}).get("structures", [fast_info or {}])
    counts = [p.get("functions", {}).get("elgen_rhs", {}).get("fast_instructions") for p in per]
    if all(c is not None for c in counts) and counts:
        return max(1, min(counts))
    return max(1, min(law.rhs.n_instructions() for law in laws))


def _compile(spec, laws, agents, layout: dict, compiler: Compiler, tmp: Path, digest: str, sname: str,
             fast_info: dict | None = None, simd_c: str = "") -> dict:
    for f in CSRC_FILES:
        (tmp / f).write_text(_csrc(f))
    (tmp / "elgen.h").write_text(_header(spec, laws, digest))
    if len(laws) > 1:
        (tmp / "elgen_structures.h").write_text(structures_header(laws, agents))
    simd_on = ("/* the SIMD form (elgen_simd.h): elgen_simd_<isa>.c, compiled beside it; a unity file without this\n"
               "   line (an FMU's) runs the scalar fast path */\n#define ELGEN_SIMD_FORM 1\n") if simd_c else ""
    if simd_c:
        per = fast_info.get("simd", {}).get("functions", {})
        per = per.get("structures", [per]) if isinstance(per, dict) else per
        mem = any(p.get("rhs", {}).get("reads_memory") for p in per)
        simd_on += f"#define ELGEN_SIMD_RHS_MEM {int(mem)}   /* a closed loop reads the event memory */\n"
        simd_on += "".join(f"#define ELGEN_SIMD_HAVE_{isa.upper()} 1   /* elgen_simd_{isa}.c is built */\n"
                           for isa in _simd_isas(fast_info))
        simd_on += (f"#define ELGEN_SIMD_RK4_LOCAL {int(bool(fast_info['simd'].get('functions', {}).get('rk4_by_group')))}"
                    "   /* rk4 a group at a time */\n")
    simd_on += ("/* threads (elgen_driver_threads.c), and the cost of one follower's closed loop in instructions (the\n"
                "   size from which they pay) */\n#define ELGEN_THREADS_FORM 1\n"
                f"#define ELGEN_RHS_COST {_rhs_cost(laws, fast_info)}\n")
    (tmp / "elgen_lib.c").write_text(
        "/* The driver's translation unit: the generated functions it calls and the driver, so the compiler can\n"
        f"   inline them. The other generated functions are in {MODEL_SOURCE}.c, compiled beside it. */\n"
        + simd_on + f'#include "{AGENT_SOURCE}.c"\n#include "elgen_driver.c"\n#include "elgen_controller.c"\n')
    lib = f"libelgen_{sname}_{digest}.so"
    (tmp / "example_data.h").write_text(example_data(spec, laws))
    (tmp / "example_main.c").write_text(_csrc("example_main.c"))
    lib_flags = _lib_flags(compiler, (tmp / f"{AGENT_SOURCE}.c").read_text())
    model_flags = _model_flags(compiler, (tmp / f"{MODEL_SOURCE}.c").read_text())
    simd_units = []
    if simd_c:                                   # the SIMD form: one unit per instruction set
        (tmp / f"{SIMD_SOURCE}_kernels.c").write_text(simd_c)
        size = _kernel_instructions((fast_info or {}).get("simd", {}).get("functions", {}))
        for isa in _simd_isas(fast_info):
            (tmp / f"{SIMD_SOURCE}_{isa}.c").write_text(isa_unit(isa))
            simd_units.append((f"{SIMD_SOURCE}_{isa}.c", isa_flags(tuple(compiler.cflags), isa, size)))
    simd_make = "".join(f"\t$(CC) {' '.join(fl)} -c -o {Path(u).stem}.o {u}\n" for u, fl in simd_units)
    simd_objs = "".join(f" {Path(u).stem}.o" for u, _ in simd_units)
    (tmp / "Makefile").write_text(Template(_csrc("Makefile.in")).substitute(
        cc=" ".join(compiler.command), lib=lib, cflags=" ".join(lib_flags), model=MODEL_SOURCE,
        model_cflags=" ".join(model_flags),
        extra=" ".join(compiler.cflags[len(CFLAGS):]) if compiler.cflags[:len(CFLAGS)] == CFLAGS else "",
        ldflags=" ".join(compiler.ldflags), simd_compile=simd_make, simd_objects=simd_objs))
    t0 = time.perf_counter()
    log = compiler.compile_units([("elgen_lib.c", lib_flags), (f"{MODEL_SOURCE}.c", model_flags), *simd_units],
                                 lib, cwd=str(tmp))
    compile_s = time.perf_counter() - t0
    (tmp / "build.log").write_text(log)
    meta = {"name": spec.name, "hash": digest, "library": lib, "layout": layout, "elgen_version": __version__,
            "casadi_version": ca.__version__, "compiler": compiler.identity(), "abi": ABI_VERSION,
            "compile_time_s": compile_s, "lib_cflags": list(lib_flags), "model_cflags": list(model_flags), "built_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "built_from": str(spec.path) if spec.path else spec.name, "fast_path": fast_info or {}}
    meta["checksums"] = cache.checksums(tmp, [p.name for p in tmp.iterdir() if p.is_file()])
    cache.write_json_atomic(tmp / cache.META, meta)
    return meta
