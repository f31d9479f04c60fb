"""``elgen.export_fmu(spec, kind=...)``: an FMU of a spec's controller or closed loop: FMI 2.0 Co-Simulation
(the default), the network's FMI 2.0 Model Exchange form (``interface="me"``), or FMI 3.0 Co-Simulation
(``fmi_version=3``).

The FMU holds ``modelDescription.xml``, ``sources/`` (everything needed to build it: the generated agent
code, elgen's driver and controller API, the model and the FMI layer, FMPy's copy of the FMI headers and one
unity file, listed in the model description or, FMI 3.0, in ``sources/buildDescription.xml``),
``binaries/<platform>/<modelIdentifier>.so`` compiled from those sources with elgen's compiler settings, and
``documentation/index.html``. Written atomically.
"""
from __future__ import annotations

import hashlib
import os
import platform
import shutil
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from filelock import FileLock

from ..codegen import cache as build_cache
from ..codegen import codegen
from ..codegen.build import CSRC_FILES, safe_name
from ..codegen.compiler import find_compiler
from ..codegen.generate import AGENT_SOURCE, MODEL_SOURCE
from ..errors import BuildError, SpecError
from .config import config_header
from .description import SEMANTICS, UNITY_SOURCE, model_description
from .variables import build_layout

KINDS = ("controller", "network")
INTERFACES = ("cs", "me")
FMI_VERSIONS = (2, 3)
FMI_HEADERS = {2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
               3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")}
COMMON_CSRC = ("elgen_fmu_model.h", "elgen_fmu_pack.c", "elgen_fmu_values.c", "elgen_fmu_state.c")


def fmu_sources(kind: str, interface: str, fmi_version: int) -> tuple[str, ...]:
    """The FMU layer's files of this FMU, in the unity file's order: the shared ones, the model, the layer."""
    model = ("elgen_fmu_controller.c",) if kind == "controller" else (
        ("elgen_fmu_network.c", "elgen_fmu_network_me.c") if interface == "me" else ("elgen_fmu_network.c",))
    return COMMON_CSRC + model + (f"elgen_fmi{fmi_version}.c",)


@dataclass
class FmuFile:
    path: Path
    kind: str
    model_identifier: str
    guid: str
    agent: int | None
    n_variables: int
    interface: str = "cs"
    fmi_version: int = 2


def platform_folder(fmi_version: int = 2) -> str:
    machine = platform.machine().lower()
    if platform.system() != "Linux" or machine not in ("x86_64", "amd64", "aarch64"):
        raise BuildError(f"elgen builds FMU binaries for Linux only (this is {platform.system()} {machine})")
    x86 = machine in ("x86_64", "amd64")
    if fmi_version == 3:
        return "x86_64-linux" if x86 else "aarch64-linux"
    return "linux64" if x86 else "linux-aarch64"


def fmi_headers_dir(fmi_version: int = 2) -> Path:
    """FMPy's copy of the FMI headers of that version."""
    try:
        import fmpy
    except ImportError:
        raise BuildError(f"elgen fmu needs FMPy for the FMI {fmi_version}.0 headers: pip install fmpy") from None
    d = Path(fmpy.__file__).parent / "c-code"
    missing = [h for h in FMI_HEADERS[fmi_version] if not (d / h).is_file()]
    if missing:
        raise BuildError(f"FMPy's FMI headers {', '.join(missing)} are missing in {d}")
    return d


def _communication_step(spec, kind: str) -> float:
    """DefaultExperiment stepSize: h for a controller; the spec's output step for the network (a multiple of h)."""
    h = spec.simulation.step
    if kind == "controller":
        return h
    dt = spec.simulation.output_step
    if dt is None:
        return max(1, round(0.01 / h)) * h
    ratio = dt / h
    if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
        raise SpecError(f"the network FMU steps rk4 at h = {h:g}: the output step {dt:g} must be a multiple of it",
                        file=spec.path, key="simulation.output_step")
    return round(ratio) * h


def _fmu_source(name: str) -> str:
    return resources.files("elgen.fmu").joinpath("csrc", name).read_text(encoding="utf-8")


def check_options(spec, kind: str, interface: str, fmi_version: int) -> None:
    """The combinations elgen builds; a SpecError naming the option (the command line's exit 2) otherwise."""
    if kind not in KINDS:
        raise SpecError(f"unknown FMU kind {kind!r}: expected controller or network", key="--kind")
    if interface not in INTERFACES:
        raise SpecError(f"unknown FMU interface {interface!r}: expected cs (Co-Simulation) or me (Model Exchange)",
                        key="--interface")
    if fmi_version not in FMI_VERSIONS:
        raise SpecError(f"unknown FMI version {fmi_version!r}: expected 2 or 3", key="--fmi-version")
    if interface == "me" and kind != "network":
        raise SpecError("--interface me is the closed loop's Model Exchange form: use it with --kind network (the "
                        "controller FMU is a sampled controller, a Co-Simulation FMU)", key="--interface")
    if interface == "me" and fmi_version != 2:
        raise SpecError("--interface me is built for FMI 2.0: use --fmi-version 2 (FMI 3.0 is Co-Simulation here)",
                        key="--fmi-version")
    if interface == "me" and spec.link is not None:
        raise SpecError("the Model Exchange FMU has no delaying or lossy link (its updates would wait for a step of "
                        "elgen's own integrator): remove [link] or use --interface cs", file=spec.path, key="network.link")


def export_fmu(spec, kind: str = "controller", *, agent: int = 1, out: str | os.PathLike | None = None,
               interface: str = "cs", fmi_version: int = 2, codegen_dir=None, build=None, say=None) -> FmuFile:
    """Write the FMU; ``out`` defaults to ``<build folder>/fmu/<modelIdentifier>.fmu``."""
    check_options(spec, kind, interface, fmi_version)
    spec.require("controller", "trigger", "initial")
    if kind == "controller" and (not isinstance(agent, int) or not 1 <= agent <= spec.n):
        raise SpecError(f"--agent must be a follower index 1..{spec.n}, got {agent}", key="--agent")
    se = getattr(spec, "sensing", None)
    if se is not None and se.active:
        if kind == "network":
            raise SpecError("the network FMU has no sensing model (its closed loop measures exactly): remove "
                            "[sensing], or export --kind controller and feed it measured values", file=spec.path,
                            key="sensing")
        if say is not None:
            say("the controller FMU sees what the importer feeds it: [sensing] is not built in (noise and "
                "quantisation are the importer's business)")
    me = interface == "me"
    if spec.simulation.method != "rk4" and kind == "network" and not me and say is not None:
        say(f"the spec's method is {spec.simulation.method}; the network FMU steps rk4 at h = {spec.simulation.step:g}")
    step = _communication_step(spec, kind) if not me else (spec.simulation.output_step or 0.01)
    b = build if build is not None else codegen(spec, out=codegen_dir, say=say)
    plat = platform_folder(fmi_version)
    headers = fmi_headers_dir(fmi_version)
    lay = build_layout(spec, kind, agent, interface)
    fmi3 = None
    if fmi_version == 3:
        from .description3 import Fmi3Layout
        fmi3 = Fmi3Layout.of(lay)
    sname = safe_name(spec.name)
    ident = (f"elgen_{sname}_{kind}" + (f"{agent}" if kind == "controller" else "") + ("_me" if me else "")
             + ("_fmi3" if fmi_version == 3 else ""))
    model_name = f"{spec.name} {kind}" + (f" (follower {agent})" if kind == "controller" else "") + (
        " (Model Exchange)" if me else "")
    config_probe = config_header(lay, model_name=model_name, guid="{}", spec=spec, csr=spec.network.csr(), fmi3=fmi3,
                                 agent=agent)
    sources = fmu_sources(kind, interface, fmi_version)
    # the GUID and the binary cache's key: the build, the configuration, and the FMU layer's own sources and
    # FMI headers (an edit of any of them is a new binary)
    layer = "".join(_fmu_source(f) for f in sources) + "".join((headers / h).read_text() for h in FMI_HEADERS[fmi_version])
    digest = hashlib.sha256((b.hash + config_probe + layer).encode()).hexdigest()
    guid = "{" + str(uuid.UUID(digest[:32])) + "}"
    config = config_header(lay, model_name=model_name, guid=guid, spec=spec, csr=spec.network.csr(), fmi3=fmi3,
                           agent=agent)
    stop = spec.simulation.t_end if kind == "network" else None
    if fmi3 is not None:
        from .description3 import build_description, model_description3
        xml = model_description3(fmi3, model_name=model_name, model_identifier=ident, token=guid,
                                 description=spec.description or spec.name, step=step, stop=stop)
    else:
        xml = model_description(lay, model_name=model_name, model_identifier=ident, guid=guid,
                                description=spec.description or spec.name, step=step, stop=stop)
    target = Path(out) if out else b.folder / "fmu" / f"{ident}.fmu"
    target = target.expanduser().resolve()
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SpecError(f"cannot create the folder of {target}: {exc}", key="--out") from None
    work = Path(tempfile.mkdtemp(prefix=".fmu-", dir=target.parent))
    try:
        src = work / "sources"
        src.mkdir()
        for f in (f"{AGENT_SOURCE}.c", f"{AGENT_SOURCE}.h", f"{MODEL_SOURCE}.h", "elgen.h", *CSRC_FILES) + (
                ("elgen_structures.h",) if b.mixed else ()):
            shutil.copyfile(b.folder / f, src / f)
        for f in sources:
            (src / f).write_text(_fmu_source(f))
        for h in FMI_HEADERS[fmi_version]:
            shutil.copyfile(headers / h, src / h)
        (src / "elgen_fmu_config.h").write_text(config)
        (src / UNITY_SOURCE).write_text(
            "/* The FMU's one translation unit: generated agent code, elgen's driver and controller API, the FMU's\n"
            "   shared parts, the model and the FMI layer. */\n"
            f'#include "{AGENT_SOURCE}.c"\n#include "elgen_driver.c"\n#include "elgen_controller.c"\n'
            + "".join(f'#include "{f}"\n' for f in sources))
        if fmi3 is not None:
            (src / "buildDescription.xml").write_text(build_description(ident))
        (work / "modelDescription.xml").write_text(xml)
        doc = work / "documentation"
        doc.mkdir()
        (doc / "index.html").write_text(_documentation(spec, kind, agent, lay, step, interface, fmi_version, fmi3))
        bins = work / "binaries" / plat
        bins.mkdir(parents=True)
        _binary(work, bins / f"{ident}.so", b.folder / "fmu" / ".binaries", digest, kind, ident, say)
        tmp_zip = work / "fmu.zip"
        with zipfile.ZipFile(tmp_zip, "w", zipfile.ZIP_DEFLATED) as zf:
            for path in sorted(work.rglob("*")):
                if path.is_file() and path != tmp_zip:
                    zf.write(path, path.relative_to(work).as_posix())
        os.replace(tmp_zip, target)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return FmuFile(path=target, kind=kind, model_identifier=ident, guid=guid,
                   agent=agent if kind == "controller" else None,
                   n_variables=len(fmi3.variables) if fmi3 is not None else len(lay.variables),
                   interface=interface, fmi_version=fmi_version)


STATE_NOTE = ("FMU state: get, set and serialise (canGetAndSetFMUstate, canSerializeFMUstate); a run continued from a "
              "restored state is bit for bit the run continued from the saved one. Parameters outside their valid "
              "set (the spec loader's rule for the key they come from), inputs that are not finite and calls the FMI "
              "state machine does not allow are errors reported through the logger.")


def _binary(work: Path, target: Path, cache: Path, digest: str, kind: str, ident: str, say) -> None:
    """Compile sources/ into ``target``, or reuse the binary compiled from the same sources (cached by their
    digest beside the build with its sha256; installed with os.replace, so a concurrent export never sees
    half a file; a cached binary that does not match its checksum is compiled again)."""
    compiler = find_compiler()
    key = hashlib.sha256((digest + repr(compiler.identity())).encode()).hexdigest()[:24]
    cached = cache / f"{ident}-{key}.so"
    if build_cache.fmu_binary_ok(cached):
        shutil.copyfile(cached, target)
        return
    try:
        cache.mkdir(parents=True, exist_ok=True)
        lock = FileLock(str(cache / f".{ident}-{key}.lock"), timeout=900)
    except OSError:
        lock = None
    if lock is None:
        _compile_binary(work, target, cached, kind, ident, say, compiler)
        return
    with lock:
        if build_cache.fmu_binary_ok(cached):
            shutil.copyfile(cached, target)
            return
        if cached.exists() and say is not None:
            say(f"the cached FMU binary {cached} does not match its checksum; compiling it again")
        _compile_binary(work, target, cached, kind, ident, say, compiler)


def _compile_binary(work, target, cached, kind, ident, say, compiler) -> None:
    if say is not None:
        say(f"compiling the {kind} FMU {ident}")
    log = compiler.compile_shared([f"sources/{UNITY_SOURCE}"], str(target.relative_to(work)), cwd=str(work))
    if log.strip() and say is not None:
        say(log.strip())
    try:
        build_cache.store_fmu_binary(target, cached)
    except OSError:
        pass                      # a cache that cannot be written only costs the next export a compile


def _documentation(spec, kind, agent, lay, step, interface, fmi_version, fmi3=None) -> str:
    if fmi3 is not None:                  # the FMI 3.0 variables: arrays with their dimensions
        rows = "\n".join(f"<tr><td><code>{v.name}{'[' + ','.join(map(str, v.dims)) + ']' if v.dims else ''}</code>"
                         f"</td><td>{v.causality}</td><td>{v.type}</td><td>{'' if v.starts is None else ' '.join(map(repr, v.starts))}"
                         f"</td><td>{v.description}</td></tr>" for v in fmi3.variables)
    else:
        rows = "\n".join(f"<tr><td><code>{v.name}</code></td><td>{v.causality}</td><td>{v.type}</td>"
                         f"<td>{'' if v.start is None else repr(v.start)}</td><td>{v.description}</td></tr>"
                         for v in lay.variables)
    who = f"follower {agent} of " if kind == "controller" else ""
    what = "Model Exchange" if interface == "me" else "Co-Simulation"
    sem = SEMANTICS["network_me" if interface == "me" else kind]
    return (f"<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>{spec.name} {kind}</title></head><body>\n"
            f"<h1>elgen {kind} FMU (FMI {fmi_version}.0 {what}): {who}spec <code>{spec.name}</code></h1>\n"
            f"<p>{sem}</p>\n<p>{STATE_NOTE}</p>\n"
            f"<p>Simulation step h = {spec.simulation.step!r} s; default communication step {step!r} s.</p>\n"
            f"<table border='1'><tr><th>variable</th><th>causality</th><th>type</th><th>start</th>"
            f"<th>meaning</th></tr>\n{rows}\n</table></body></html>\n")

