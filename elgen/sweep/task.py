"""One sweep sample, run on a Dask worker: rebuild the spec, apply the sample's overrides, simulate.

The spec travels as plain data (its merged TOML content and folders); the compiled library is found
in (or built into) the worker's codegen cache by its content hash, so a worker builds it at most once.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..errors import ElgenError, SpecError
from ..spec import Spec
from ..spec.loader import Sources


def spec_payload(spec: Spec) -> dict:
    return {"data": spec.data, "path": None if spec.path is None else str(spec.path),
            "agent_dir": str(spec.agent_dir), "name": spec.name}


def spec_from_payload(payload: dict) -> Spec:
    path = Path(payload["path"]) if payload["path"] else None
    return Spec(payload["data"], path=path, sources=Sources(payload["path"] or f"<{payload['name']}>"),
                agent_dir=Path(payload["agent_dir"]))


def metrics_row(summary: dict) -> dict:
    ev = summary.get("events", {})
    mins = [v for v in ev.get("min_inter_event_time", []) if v is not None and np.isfinite(v)]
    fin = summary.get("final", {})
    return {"status": summary.get("status"), "converged": bool(summary.get("converged")),
            "events_total": ev.get("total"), "events_per_agent": list(ev.get("per_agent", [])),
            "min_inter_event_time": min(mins) if mins else None,
            "max_position_error": fin.get("max_position_error"), "max_velocity": fin.get("max_velocity"),
            "steps": summary.get("steps"), "wall_time_s": summary.get("wall_time_s"), "error": ""}


def run_sample(payload: dict, sample_id: str, index: int, overrides: dict, values: dict, options: dict) -> dict:
    from ..sim import simulate
    row = {"id": sample_id, "index": index, **values}
    t0 = time.perf_counter()
    try:
        spec = spec_from_payload(payload).with_overrides(overrides)
        result = simulate(spec, **options)
        row.update(metrics_row(result.summary))
    except SpecError as exc:           # this sample's values are not admissible (e.g. a negative gain)
        row.update(status="invalid", converged=False, error=str(exc), wall_time_s=time.perf_counter() - t0)
    except ElgenError as exc:          # build failure and other run-time errors: recorded, the sweep goes on
        row.update(status="error", converged=False, error=str(exc), wall_time_s=time.perf_counter() - t0)
    return row
