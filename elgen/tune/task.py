"""One run of a candidate on a Dask worker: elgen sweep's sample task (the same spec and build caches, the
same row) plus the quantities a sweep row lacks, which need the trajectory: the consensus time and the
peak held input. The trajectory stays on the worker; only the row travels back."""
from __future__ import annotations

import numpy as np

from ..sweep.task import run_sample

EXTRA_COLUMNS = ("peak_input", "peak_budget")     # the consensus time is a sweep column already (None unless the run is ok here)


def measure(result, spec) -> dict:
    """``consensus_time``: the first sample time after which max‖q_i − q_0‖ and max‖q̇_i‖ both stay below
    the spec's ``simulation.consensus_tol`` until the end of the run (None: the run ends outside);
    ``peak_input``: the largest |τ_ik| of any follower and joint over every held input (summary.json's
    peak_input, each hold and not only the samples)."""
    from ..report.consensus import consensus_time
    tol = float(spec.simulation.consensus_tol)
    tc = consensus_time(result.t, result.q, result.dq, result.q0, tol) if result.status == "ok" else None
    info = result.summary.get("peak_input") or {}
    pk = info.get("max")
    peak = float(pk) if pk is not None and np.isfinite(pk) else None
    budget = None                   # max_k (peak |τ_k| over the followers) / (the smallest tau_max_k)
    if spec.tau_max is not None and info.get("per_joint") is not None:
        budget = float(np.max(np.asarray(info["per_joint"], float) / np.asarray(spec.tau_max, float).min(axis=0)))
    return {"consensus_time": tc, "peak_input": peak, "peak_budget": budget}


def run_candidate(payload: dict, sample: dict, options: dict, codegen_dir: str | None = None) -> dict:
    """elgen.sweep.task.run_sample with :func:`measure` (the task elgen tune submits)."""
    return run_sample(payload, sample, options, codegen_dir, measure=measure)
