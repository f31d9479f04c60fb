"""One sweep sample, run on a Dask worker: rebuild the spec, apply the sample's overrides, simulate.

The spec travels as plain data (its merged content and folders, with a digest). Each worker process
keeps two small caches: the base Spec by digest, and the compiled library by spec structure (agent
definition, controller and trigger kinds, codegen root). The first sample of a structure on a worker
calls ``elgen.codegen``, which finds the library in the codegen folder by its content hash or builds
it (once: builds are serialised by a file lock); every later sample reuses it without generating code.
"""
from __future__ import annotations

import hashlib
import json
import time
from collections import OrderedDict
from pathlib import Path

import numpy as np

from ..errors import BuildError, ElgenError, SpecError
from ..spec import Spec
from ..spec.loader import Sources

_SPECS: "OrderedDict[str, Spec]" = OrderedDict()
_BUILDS: "OrderedDict[tuple, object]" = OrderedDict()
_CACHE_SIZE = 16


def _digest(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:16]


def spec_payload(spec: Spec) -> dict:
    """The spec as data; the digest covers what defines the runs (content, the folder relative paths in it
    resolve against, name), not how its file path was spelled."""
    data = {"data": spec.data, "agent_dir": str(Path(spec.agent_dir).resolve()), "name": spec.name,
            "group_dirs": [str(Path(d).resolve()) for d in spec.group_dirs]}
    path = None if spec.path is None else str(Path(spec.path).resolve())
    return {**data, "path": path, "digest": _digest(data)}


def spec_from_payload(payload: dict) -> Spec:
    spec = _SPECS.get(payload["digest"])
    if spec is None:
        path = Path(payload["path"]) if payload["path"] else None
        spec = Spec(payload["data"], path=path, sources=Sources(payload["path"] or f"<{payload['name']}>"),
                    agent_dir=Path(payload["agent_dir"]),
                    group_dirs=[Path(d) for d in payload.get("group_dirs", [])])
        _remember(_SPECS, payload["digest"], spec)
    return spec


def structure_key(spec: Spec) -> str:
    """What the generated code depends on (numbers such as gains, parameters' values, the network and
    the initial state are runtime inputs; the agent table is kept whole, which is safe)."""
    parts = {"name": spec.name, "agent": spec.data.get("agent"), "agent_dir": str(spec.agent_dir), "n": spec.n,
             "controller": spec.controller.kind if spec.controller else None,
             "trigger": spec.trigger.kind if spec.trigger else None,
             "groups": [[g.structure, g.count] for g in spec.groups],
             "trigger_rule": ([spec.trigger.f, spec.trigger.deta, [nm for nm, _ in spec.trigger.parameters]]
                              if spec.trigger and spec.trigger.kind == "custom" else None)}
    urdfs = [getattr(g.agent_spec, "urdf", None) for g in spec.groups]
    if any(u is not None for u in urdfs):
        parts["urdf"] = [None if u is None else hashlib.sha256(Path(u).read_bytes()).hexdigest() for u in urdfs]
    return _digest(parts)


def build_for(spec: Spec, codegen_dir: str | None):
    """(Build, source): source is 'reused' (this process has it), 'found' (in the codegen folder) or 'compiled'.
    A reused build made for other parameter values runs a sample on its general functions where its fast
    path does not apply (a parameter the build has as 0 is not 0 here): the same results."""
    from ..codegen import codegen, root_folder
    key = (str(root_folder(codegen_dir)), structure_key(spec))
    b = _BUILDS.get(key)
    if b is not None and Path(b.library).is_file():
        _BUILDS.move_to_end(key)
        return b, "reused"
    b = codegen(spec, out=codegen_dir)
    _remember(_BUILDS, key, b)
    return b, "found" if b.cached else "compiled"


def _remember(cache: OrderedDict, key, value) -> None:
    cache[key] = value
    cache.move_to_end(key)
    while len(cache) > _CACHE_SIZE:
        cache.popitem(last=False)


def _finite_or_none(v):
    return None if v is None or not np.isfinite(v) else float(v)


def metrics_row(summary: dict) -> dict:
    ev = summary.get("events", {})
    per = [_finite_or_none(v) for v in ev.get("min_inter_event_time", [])]
    mins = [v for v in per if v is not None]
    fin = summary.get("final", {})
    return {"status": summary.get("status"), "converged": bool(summary.get("converged")),
            "events_total": ev.get("total"), "events_per_agent": list(ev.get("per_agent", [])),
            "min_inter_event_time": min(mins) if mins else None, "min_inter_event_time_per_agent": per,
            "max_position_error": fin.get("max_position_error"), "max_velocity": fin.get("max_velocity"),
            "t_final": summary.get("t_final"), "steps": summary.get("steps"),
            "consensus_time": summary.get("consensus_time"),
            "events_to_consensus": summary.get("events_to_consensus"),
            "lost": (summary.get("link") or {}).get("lost"),
            "wall_time_s": summary.get("wall_time_s"), "message": summary.get("message") or ""}


def _worker_name() -> str:
    try:
        from distributed import get_worker
        return get_worker().address
    except (ImportError, ValueError):
        return "client"


def run_sample(payload: dict, sample: dict, options: dict, codegen_dir: str | None = None, *,
               measure=None) -> dict:
    """The results row of one sample. ``sample``: id, index, overrides, values, attempt, run.
    ``measure(result, spec) -> dict``: further metrics of the run, added to the row (a module-level
    function, so that the task pickles; elgen tune's consensus time and peak input).

    A spec error of this sample's values gives status 'invalid'; other elgen errors 'error' (retried by
    a resumed sweep). A BuildError is raised: it concerns the whole structure, not one sample."""
    from ..sim import simulate
    row = {"id": sample["id"], "index": sample["index"], **sample["values"], "run": sample["run"],
           "attempt": sample["attempt"], "worker": _worker_name()}
    t0 = time.perf_counter()
    try:
        spec = spec_from_payload(payload).with_overrides(sample["overrides"])
        build, source = build_for(spec, codegen_dir)
        row.update(build_source=source, build_hash=build.hash)
        result = simulate(spec, build=build, **options)
        row.update(metrics_row(result.summary))
        if measure is not None:
            row.update(measure(result, spec))
    except SpecError as exc:           # this sample's values are not admissible (e.g. a negative gain)
        row.update(status="invalid", converged=False, message=str(exc), wall_time_s=time.perf_counter() - t0)
    except BuildError:
        raise
    except ElgenError as exc:          # other run-time errors: recorded, the sweep goes on
        row.update(status="error", converged=False, message=f"{type(exc).__name__}: {exc}",
                   wall_time_s=time.perf_counter() - t0)
    return row
