"""Processes that bound boxes for the batched search (elgen.proof.branch_bound), and the memory they use.

``BoxPool(problem, jobs)`` forks ``jobs`` worker processes that each hold the problem (inherited at the fork,
so nothing large is pickled); ``pool.bound(lo, hi, **kw)`` splits a batch of boxes into one chunk per worker,
bounds the chunks at the same time (each worker is its own interpreter: no GIL) and joins the results in
order. With ``jobs`` = 1, or where ``fork`` is not available, the problem is called in this process.
``rss()`` is the memory of this process and its workers together: the sum of their proportional set sizes
(Linux /proc, so pages shared since the fork count once), elsewhere the peak of this process (``resource``).
"""
from __future__ import annotations

import multiprocessing as mp
import os
import sys

import numpy as np


def _rss_of(pid: int) -> int | None:
    """Proportional set size of a process (its share of the pages it shares with the others, so the workers
    forked from this process are not counted twice), else its resident set size; None without /proc."""
    for path, key in ((f"/proc/{pid}/smaps_rollup", "Pss:"), (f"/proc/{pid}/status", "VmRSS:")):
        try:
            with open(path) as f:
                for line in f:
                    if line.startswith(key):
                        return int(line.split()[1]) * 1024
        except OSError:
            continue
    return None


def process_rss() -> int:
    """Resident bytes of this process (its peak where /proc is not available)."""
    v = _rss_of(os.getpid())
    if v is not None:
        return v
    import resource
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak if sys.platform == "darwin" else peak * 1024


def _worker(conn, problem) -> None:
    while True:
        msg = conn.recv()
        if msg is None:
            break
        args, kw = msg
        try:
            out = problem.bound_batch(*args, **kw)
            conn.send(("ok", out))
        except BaseException as exc:                      # reported in the parent, which raises it
            conn.send(("error", f"{type(exc).__name__}: {exc}"))
    conn.close()


class BoxPool:
    def __init__(self, problem, jobs: int = 1):
        self.problem = problem
        self.jobs = max(1, int(jobs))
        self.workers: list = []
        if self.jobs > 1 and "fork" in mp.get_all_start_methods():
            ctx = mp.get_context("fork")
            for _ in range(self.jobs):
                parent, child = ctx.Pipe()
                proc = ctx.Process(target=_worker, args=(child, problem), daemon=True)
                proc.start()
                child.close()
                self.workers.append((proc, parent))
        if not self.workers:
            self.jobs = 1

    def bound(self, lo: np.ndarray, hi: np.ndarray, **kw):
        """problem.bound_batch over the boxes, in chunks on the workers (keyword arguments passed to each)."""
        b = lo.shape[0]
        if not self.workers or b < 2:
            return self.problem.bound_batch(lo, hi, **kw)
        parts = np.array_split(np.arange(b), min(self.jobs, b))
        sent = []
        for (proc, conn), idx in zip(self.workers, parts):
            conn.send(((lo[idx], hi[idx]), kw))
            sent.append((conn, idx))
        outs = []
        for conn, idx in sent:
            status, out = conn.recv()
            if status != "ok":
                raise RuntimeError(f"a bounding process failed: {out}")
            outs.append((idx, out))
        return _join(outs, b)

    def rss(self) -> int:
        total = process_rss()
        for proc, _ in self.workers:
            v = _rss_of(proc.pid)
            total += v or 0
        return total

    def close(self) -> None:
        for proc, conn in self.workers:
            try:
                conn.send(None)
                conn.close()
            except (OSError, BrokenPipeError):
                pass
        for proc, _ in self.workers:
            proc.join(timeout=5)
            if proc.is_alive():
                proc.terminate()
        self.workers = []

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _join(outs, b: int):
    """Concatenate per-chunk result tuples in box order."""
    return tuple(np.concatenate([out[pos] for _, out in outs], axis=0) for pos in range(len(outs[0][1])))
