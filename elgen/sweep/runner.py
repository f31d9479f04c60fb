"""Run a sweep plan on dask.distributed: a LocalCluster sized to the machine, or a named scheduler.

The client is the only writer of the results table: each finished future appends its row once, so
no sample is counted twice even when Dask recomputes a task; a sample whose worker was lost is
resubmitted (Dask itself also reschedules the tasks of a lost worker). Rows already in the table are
skipped, so an interrupted sweep resumes where it stopped.
"""
from __future__ import annotations

import contextlib
import hashlib
import json
import os
import sys
from pathlib import Path

import pandas as pd

from ..errors import RunError
from ..spec import Spec
from .plan import Plan
from .store import ResultStore
from .task import run_sample, spec_payload

MAX_RESUBMITS = 3


@contextlib.contextmanager
def dask_client(scheduler: str | None, workers: int | None):
    import dask
    from distributed import Client, LocalCluster
    if scheduler:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise RunError(f"cannot connect to the Dask scheduler at {scheduler}: {exc}") from None
        try:
            yield client
        finally:
            client.close()
        return
    n = workers or max(1, os.cpu_count() or 1)
    with dask.config.set({"distributed.worker.daemon": False}):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=40)
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


def _progress(total: int, initial: int, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm
    return tqdm(total=total, initial=initial, unit="sample", file=sys.stderr, dynamic_ncols=True,
                desc="sweep")


def run_plan(spec: Spec, plan: Plan, out: Path, *, scheduler: str | None = None, workers: int | None = None,
             options: dict | None = None, progress: bool = True, prebuild: bool = True) -> pd.DataFrame:
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    options = dict(options or {})
    store = ResultStore(out, plan, spec.name)
    done = store.done_ids()
    todo = [s for s in plan.points if s.id not in done]
    if done:
        print(f"sweep: {len(done)} of {len(plan.points)} samples already in {store.csv_path}; "
              f"running the {len(todo)} missing", file=sys.stderr)
    if not todo:
        return store.finalize()
    if prebuild:
        from ..codegen import codegen
        codegen(spec)   # once here, so local workers find the library in the shared cache
    payload = spec_payload(spec)
    tag = hashlib.sha1(json.dumps(plan.describe()["ids"]).encode()).hexdigest()[:8]
    bar = _progress(len(plan.points), len(done), progress)
    try:
        with dask_client(scheduler, workers) as client:
            attempts: dict[str, int] = {}

            def submit(s):
                attempts[s.id] = attempts.get(s.id, 0) + 1
                return client.submit(run_sample, payload, s.id, s.index, s.overrides, s.values, options,
                                     key=f"elgen-sweep-{tag}-{s.id}-a{attempts[s.id]}", pure=False)

            futures = {}
            for s in todo:
                futures[submit(s)] = s
            ac = as_completed(list(futures))
            written: set[str] = set()
            for fut in ac:
                s = futures.pop(fut)
                try:
                    row = fut.result()
                except KilledWorker:
                    if attempts[s.id] <= MAX_RESUBMITS:
                        nf = submit(s)
                        futures[nf] = s
                        ac.add(nf)
                        continue
                    row = {"id": s.id, "index": s.index, **s.values, "status": "error", "converged": False,
                           "error": f"worker lost {attempts[s.id]} times"}
                except Exception as exc:   # recorded; one bad sample does not end a long sweep
                    row = {"id": s.id, "index": s.index, **s.values, "status": "error", "converged": False,
                           "error": f"{type(exc).__name__}: {exc}"}
                if s.id in written:
                    continue
                store.append(row)
                written.add(s.id)
                if bar is not None:
                    bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return store.finalize()
