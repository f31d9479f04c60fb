"""Branch-and-bound for the maximum of a function over a box, with a proven upper bound.

A problem gives, for a sub-box, a proven upper bound of the function on it (``bound``, +inf when it
cannot be enclosed there: such boxes are split like any other, never dropped) with a score per
coordinate saying which split helps most, and the value at a point (``value``: attained, so a lower
bound of the maximum). The best-first search keeps the boxes in a heap ordered by their bounds: the
top of the heap is the proven bound of the whole box. It stops when that bound is within the
relative tolerance of the best value attained, when the budget (seconds) or the box limit is used
up, or when the top box cannot be split further.
"""
from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass, field
from typing import Callable, Protocol

import numpy as np

MIN_WIDTH = 1e-12       # a coordinate is not split below this width (relative to its full range)


class MaxProblem(Protocol):
    lo: np.ndarray
    hi: np.ndarray

    def bound(self, lo: np.ndarray, hi: np.ndarray) -> tuple[float, np.ndarray]:
        """(proven upper bound on the box, split score per coordinate)."""

    def value(self, z: np.ndarray) -> float:
        """The function at a point (attained)."""


@dataclass
class SearchResult:
    attained: float              # best value found at a point
    point: np.ndarray            # where
    proven: float                # proven upper bound of the maximum over the box
    boxes: int                   # bounds computed
    seconds: float
    status: str                  # converged | budget | box_limit | memory | unresolved (a box cannot be split further)
    worst_box: tuple = field(default=())   # (lo, hi) of the box holding the proven bound
    peak_mb: float = 0.0         # largest resident memory of the search's processes seen (MB; 0: not measured)
    open_max: int = 0            # largest number of open boxes held
    jobs: int = 1                # processes that bounded boxes

    @property
    def gap(self) -> float:
        """(proven − attained) / |attained| (inf when nothing is proven)."""
        if not math.isfinite(self.proven):
            return math.inf
        d = self.proven - self.attained
        return d / abs(self.attained) if self.attained != 0 else d


def _start(problem, seeds):
    """The root box, its widths, and the best seed: (lo0, hi0, full, best_val, best_pt)."""
    lo0, hi0 = np.asarray(problem.lo, float), np.asarray(problem.hi, float)
    best_val, best_pt = -math.inf, 0.5 * (lo0 + hi0)
    for v, z in seeds:
        if v > best_val:
            best_val, best_pt = float(v), np.asarray(z, float)
    return lo0, hi0, np.maximum(hi0 - lo0, 0.0), best_val, best_pt


def _split_coordinate(lo, hi, score, full) -> int | None:
    """The coordinate to halve: the largest score among those still wider than MIN_WIDTH (the widest
    when no score is positive); None when none can be split."""
    width = hi - lo
    splittable = width > MIN_WIDTH * np.maximum(full, 1.0)
    if not splittable.any():
        return None
    s = np.where(splittable, np.nan_to_num(np.asarray(score, float), nan=np.inf, posinf=np.inf), -1.0)
    if not np.any(s > 0):
        s = np.where(splittable, width, -1.0)
    return int(np.argmax(s))


def _split_coordinates(lo: np.ndarray, hi: np.ndarray, score: np.ndarray, full: np.ndarray) -> np.ndarray:
    """_split_coordinate for a batch of boxes (b x nz each) at once; −1 where none can be split."""
    b, nz = lo.shape
    if nz == 0:
        return np.full(b, -1, dtype=np.int64)
    width = hi - lo
    splittable = width > MIN_WIDTH * np.maximum(full, 1.0)[None, :]
    score = np.asarray(score, float).reshape(b, nz)
    s = np.where(splittable, np.nan_to_num(score, nan=np.inf, posinf=np.inf), -1.0)
    none_pos = ~np.any(s > 0, axis=1)
    if none_pos.any():
        s[none_pos] = np.where(splittable[none_pos], width[none_pos], -1.0)
    k = np.argmax(s, axis=1)
    k[~splittable.any(axis=1)] = -1
    return k


def _stopped(top: float, best_val: float, tol: float, now: float, deadline: float, n: int, max_boxes: int):
    """Why the search ends here (converged, budget, box_limit), or None to go on."""
    if top <= best_val + tol:
        return "converged"
    if now >= deadline:
        return "budget"
    if n >= max_boxes:
        return "box_limit"
    return None


def maximise(problem: MaxProblem, *, budget: float, rel_tol: float = 1e-4, abs_tol: float = 1e-12,
             max_boxes: int = 10_000_000, seeds: list[tuple[float, np.ndarray]] = (),
             clock: Callable[[], float] = time.perf_counter) -> SearchResult:
    """Best-first branch-and-bound; ``seeds``: (value, point) pairs already attained (e.g. an optimiser's)."""
    start = clock()
    deadline = start + budget
    lo0, hi0, full, best_val, best_pt = _start(problem, seeds)

    def visit(lo, hi):
        nonlocal best_val, best_pt
        c = 0.5 * (lo + hi)
        v = problem.value(c)
        if v > best_val:
            best_val, best_pt = v, c
        ub, score = problem.bound(lo, hi)
        return (ub if not math.isnan(ub) else math.inf), score

    n = 1
    ub, score = visit(lo0, hi0)
    heap = [(-ub, 0, lo0, hi0, score)]
    counter = 1
    while True:
        neg_ub, _, lo, hi, score = heap[0]
        top = -neg_ub
        status = _stopped(top, best_val, max(rel_tol * abs(best_val), abs_tol), clock(), deadline, n, max_boxes)
        if status:
            break
        k = _split_coordinate(lo, hi, score, full)
        if k is None:
            status = "unresolved"
            break
        heapq.heappop(heap)
        mid = 0.5 * (lo[k] + hi[k])
        for a, b in ((lo[k], mid), (mid, hi[k])):
            clo, chi = lo.copy(), hi.copy()
            clo[k], chi[k] = a, b
            cub, cscore = visit(clo, chi)
            cub = min(cub, top)            # the child lies in the parent: its parent's bound holds too
            n += 1
            heapq.heappush(heap, (-cub, counter, clo, chi, cscore))
            counter += 1
    neg_ub, _, lo, hi, _ = heap[0]
    from .pool import process_rss
    return SearchResult(attained=float(best_val), point=np.asarray(best_pt, float), proven=float(-neg_ub), boxes=n,
                        seconds=clock() - start, status=status, worst_box=(lo.tolist(), hi.tolist()),
                        peak_mb=process_rss() / 2 ** 20, open_max=len(heap))


class BatchProblem(Protocol):
    lo: np.ndarray
    hi: np.ndarray

    def bound_batch(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """For boxes (b x nz): (proven upper bounds, split scores b x nz, points b x nz, values there).

        Optional: ``uses_threshold = True`` — also given ``threshold=`` the level below which a box settles and
        ``searched=`` the boxes bounded so far (it may then spend more work on the boxes a tighter bound could
        settle); ``prepare()`` — called once before
        worker processes are forked (elgen.proof.pool), so that what it builds is shared."""


MAX_OPEN = 3_000_000     # open boxes held at most (about 0.3 kB each); beyond it the search ends with status 'memory'
POOL_AFTER = 2000        # with jobs > 1 the worker processes start once this many boxes are bounded


def maximise_batched(problem: BatchProblem, *, budget: float, rel_tol: float = 1e-4, abs_tol: float = 1e-12,
                     max_boxes: int = 50_000_000, seeds: list[tuple[float, np.ndarray]] = (), batch: int = 48,
                     clock: Callable[[], float] = time.perf_counter, jobs: int = 1,
                     max_open: int = MAX_OPEN) -> SearchResult:
    """``maximise`` for problems that bound many boxes in one call: each round splits the (up to)
    ``batch`` x ``jobs`` boxes with the largest bounds, so the top of the heap is still the proven bound.
    ``jobs`` > 1 bounds each round's boxes in that many processes (elgen.proof.pool), started once POOL_AFTER
    boxes are bounded (a search that ends sooner does not pay for them). A box is held as
    (−bound, counter, split coordinate, its corners as bytes), about 0.3 kB; a box whose bound settles below
    best + tol is dropped and only the largest such bound kept; more than ``max_open`` open boxes end the search
    (status 'memory', the bound proven so far reported)."""
    from .pool import BoxPool
    start = clock()
    deadline = start + budget
    lo0, hi0, full, best_val, best_pt = _start(problem, seeds)
    nz = lo0.size
    thresholded = getattr(problem, "uses_threshold", False)
    pool = None                                   # the workers start once the search is worth them (POOL_AFTER boxes)
    peak = 0

    def measure():
        nonlocal peak
        from .pool import process_rss
        peak = max(peak, pool.rss() if pool is not None else process_rss())

    def visit(los, his, caps):
        nonlocal best_val, best_pt, pool
        if pool is None and jobs > 1 and n >= POOL_AFTER:
            if hasattr(problem, "prepare"):
                problem.prepare()                 # before the workers fork, so that they share it
            pool = BoxPool(problem, jobs)
        kw = {}
        if thresholded:
            kw["threshold"] = best_val + max(rel_tol * abs(best_val), abs_tol) if math.isfinite(best_val) else None
            kw["searched"] = n
        out = (pool.bound(los, his, **kw) if pool is not None else problem.bound_batch(los, his, **kw))
        ub, score, pts, vals = out[:4]
        i = int(np.argmax(vals))
        if vals[i] > best_val:
            best_val, best_pt = float(vals[i]), np.asarray(pts[i], float)
        ub = np.where(np.isnan(ub), np.inf, ub)
        return np.minimum(ub, caps), score

    def record(ub, lo, hi, sc, counter, k=None):
        if k is None:
            k = _split_coordinate(lo, hi, sc, full)
            k = -1 if k is None else k
        return (-float(ub), counter, int(k), np.concatenate([lo, hi]).tobytes())

    n = 0
    try:
        ub, score = visit(lo0[None], hi0[None], np.array([np.inf]))
        heap = [record(ub[0], lo0, hi0, score[0], 0)]
        counter, n, status = 1, 1, "converged"
        pruned = -math.inf          # the largest bound of the boxes dropped as settled (below best + tol)
        open_max = 1
        measure()
        while heap:
            tol = max(rel_tol * abs(best_val), abs_tol)
            stop = _stopped(-heap[0][0], best_val, tol, clock(), deadline, n, max_boxes)
            if stop:
                status = stop
                break
            if len(heap) > max_open:
                status = "memory"
                break
            picked = []
            while heap and len(picked) < batch * max(jobs, 1) and -heap[0][0] > best_val + tol:
                picked.append(heapq.heappop(heap))
            if picked[0][2] < 0:
                for item in picked:                    # the box holding the bound cannot be split further
                    heapq.heappush(heap, item)
                status = "unresolved"
                break
            los, his, caps = [], [], []
            for item in picked:
                neg_ub, _, k, raw = item
                if k < 0:
                    heapq.heappush(heap, item)
                    continue
                box = np.frombuffer(raw, dtype=np.float64)
                lo, hi = box[:nz], box[nz:]
                mid = 0.5 * (lo[k] + hi[k])
                for a, b in ((lo[k], mid), (mid, hi[k])):
                    clo, chi = lo.copy(), hi.copy()
                    clo[k], chi[k] = a, b
                    los.append(clo)
                    his.append(chi)
                    caps.append(-neg_ub)
            los, his = np.array(los), np.array(his)
            cub, cscore = visit(los, his, np.array(caps))
            ks = _split_coordinates(los, his, cscore, full)
            settled = best_val + max(rel_tol * abs(best_val), abs_tol)     # non-decreasing as best_val grows
            for j in range(len(los)):
                if cub[j] <= settled:                  # it can never be split again: keep only its bound
                    pruned = max(pruned, float(cub[j]))
                    continue
                heapq.heappush(heap, record(cub[j], los[j], his[j], cscore[j], counter, ks[j]))
                counter += 1
            n += len(los)
            open_max = max(open_max, len(heap))
            if counter % 4096 < len(los):
                measure()
        measure()
    finally:
        used_jobs = pool.jobs if pool is not None else 1
        if pool is not None:
            pool.close()
    if heap and -heap[0][0] >= pruned:
        neg_ub, _, _, raw = heap[0]
        box = np.frombuffer(raw, dtype=np.float64)
        proven, worst = -neg_ub, (box[:nz].tolist(), box[nz:].tolist())
    else:
        proven, worst = pruned, ()
    return SearchResult(attained=float(best_val), point=np.asarray(best_pt, float), proven=float(proven), boxes=n,
                        seconds=clock() - start, status=status, worst_box=worst, peak_mb=peak / 2 ** 20,
                        open_max=open_max, jobs=used_jobs)
