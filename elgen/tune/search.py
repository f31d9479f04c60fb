"""The search loop of ``elgen tune``: ask a batch of candidates, run them on elgen sweep's Dask machinery,
tell the results, repeat.

Each batch is an elgen sweep plan (one sample per candidate and draw) run by ``elgen.sweep.run_plan`` into
its own results folder ``OUT/batches/bNNNN``: rows are appended as they arrive and a sample that has a
row is never run again. A batch is told to the optimiser only when every one of its samples has a
final result, in trial order, from the rows as stored (floats read back exactly), so a rerun of the
same command replays the same asks and tells: completed batches are read back, an interrupted batch
runs only its missing samples, and the search goes on where it stopped, with the same result as an
uninterrupted run. ``OUT/search.json`` records what the search is; a different search in a folder that
holds results is refused. A larger ``--samples`` on a finished folder continues the same search.
"""
from __future__ import annotations

import contextlib
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd
from filelock import FileLock, Timeout

from .._version import __version__
from ..errors import SpecError
from ..files import atomic_write_text, jsonable
from ..spec import Spec
from ..sweep.plan import Plan, Sample, canonical
from ..sweep.store import SIM_STATUSES
from ..sweep.task import spec_payload
from . import sampler as opt
from .quantities import QUANTITIES, Constraint, Quantity, Robust
from .space import SearchSpace, spec_values
from .shaped import Shaper
from .standing import NOT_COMPUTED, Standing, StandingOracle, combine

CLI = "command line"
MAX_PROPOSALS_FACTOR = 50        # --certified-only: proposals per candidate before giving up
REJECTED = "not_certified"       # the status of a proposal --certified-only did not simulate
SENTINEL = 1e12                  # objective values told for such a proposal (it fails its constraint)


@dataclass(frozen=True)
class TuneConfig:
    space: SearchSpace
    objectives: tuple[Quantity, ...]
    constraints: tuple[Constraint, ...] = ()
    samples: int = 60
    batch: int = 10
    seed: int = 0
    sampler: str = "tpe"
    method: str = "dopri5"
    horizon: float = 30.0
    tol: float = 1e-3
    robust: Robust = Robust(None)
    draws: tuple = ({},)                 # the overrides of each draw (one empty draw without --random)
    draw_plan: dict | None = None        # how the draws were made (for search.json)
    certified_only: bool = False
    include_spec: bool = True
    standing: bool = True

    @property
    def n_batches(self) -> int:
        return int(math.ceil(self.samples / self.batch))

    @property
    def constrained(self) -> bool:
        return bool(self.constraints) or self.certified_only

    def identity(self, spec: Spec) -> dict:
        """What defines the sequence of asks and tells (everything but the number of samples)."""
        return {"spec": spec.name, "base": spec_payload(spec)["digest"],
                "options": {"method": self.method, "t_end": self.horizon},
                "space": self.space.describe(), "objectives": [q.name for q in self.objectives],
                "constraints": [c.text for c in self.constraints], "robust": self.robust.text,
                "draws": canonical(list(self.draws)), "draw_plan": self.draw_plan, "seed": self.seed,
                "sampler": self.sampler, "batch": self.batch, "certified_only": self.certified_only,
                "include_spec": self.include_spec, "tol": self.tol}


@dataclass
class SearchOutcome:
    points: pd.DataFrame
    complete: bool = False          # every planned batch is told (nothing missing, no error rows)
    problem: str = ""               # why not
    ran: int = 0                    # simulations this invocation ran
    reused: int = 0                 # simulations already in the folder
    batches_done_before: int = 0
    designs: int = 0                # full designs computed for the standing
    proposals: int = 0
    workers: int = 0
    elapsed_s: float = 0.0
    started_cluster: bool = False
    notes: list = field(default_factory=list)


class TuneInterrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGTERM through the CLI) during a search; ``outcome`` has the points of the batches told."""

    def __init__(self, outcome: SearchOutcome, cause: BaseException | None = None):
        super().__init__("tune interrupted")
        self.outcome = outcome
        self.cause = cause


class _LazyClient:
    """A distributed.Client made on first use (``run_plan`` touches its client only when a batch has
    samples to run), so a rerun whose batches are all done starts no cluster."""

    def __init__(self, factory):
        self._factory = factory
        self._client = None

    @property
    def started(self) -> bool:
        return self._client is not None

    def __getattr__(self, name):
        if name.startswith("__"):
            raise AttributeError(name)
        if self._client is None:
            self._client = self._factory()
        return getattr(self._client, name)


def _check_folder(out: Path, identity: dict, samples: int) -> int:
    """Refuse a folder that holds a different search; write search.json. Returns the run number."""
    path = out / "search.json"
    old = None
    if path.exists():
        try:
            old = json.loads(path.read_text())
        except (OSError, ValueError):
            old = None
    has_batches = (out / "batches").is_dir() and any((out / "batches").iterdir())
    if old is not None and has_batches:
        for key in identity:
            if canonical(old.get("identity", {}).get(key)) != canonical(identity[key]):
                raise SpecError(f"'{out}' holds a different search (its {key} differs: {old['identity'].get(key)!r} "
                                f"there, {identity[key]!r} here); use a new --out folder, or remove this one",
                                file=CLI, key="--out")
    run = int(old.get("runs", 0)) + 1 if (old is not None and has_batches) else 1
    atomic_write_text(path, json.dumps(jsonable({"identity": identity, "samples": samples, "runs": run,
                                                 "elgen_version": __version__}), indent=1) + "\n")
    return run


def _value(row, column: str):
    v = row.get(column)
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return None
    try:
        return float(v)
    except (TypeError, ValueError):
        return None


def draw_quantities(row, horizon: float) -> dict:
    """The quantities of one run (a results row). consensus_time: inf when not reached within the run;
    min_inter_event_time: the horizon when no follower has a second event."""
    q = {name: _value(row, quantity.column) for name, quantity in QUANTITIES.items()}
    if q["consensus_time"] is None:
        q["consensus_time"] = math.inf
    if q["min_inter_event_time"] is None and row.get("status") == "ok":
        q["min_inter_event_time"] = float(horizon)
    return q


def search_value(q: dict, name: str, horizon: float, tol: float) -> float:
    """What the optimiser is told for one run: the quantity itself, except a consensus time that is inf
    (not reached within the horizon), told as horizon·(1 + log10(final error / tol)) so that the search
    still sees which points came closer (the tables and the front show inf)."""
    v = q[name]
    if name == "consensus_time" and math.isinf(v):
        err = max(q["final_error"] or 0.0, q["final_velocity"] or 0.0)
        ratio = max(err / tol, 1.0) if math.isfinite(err) else 1e6
        return horizon * (1.0 + math.log10(min(ratio, 1e6)))
    return v


def _record(cand: dict, rows: list, config: TuneConfig) -> tuple[dict, list | None]:
    """The candidate's table record from its runs (draw order), and the values to tell (None: failed)."""
    statuses = [r.get("status") for r in rows]
    bad = [r for r in rows if r.get("status") != "ok"]
    rec = dict(cand)
    rec["status"] = "ok" if not bad else str(bad[0].get("status"))
    rec["runs_ok"] = len(rows) - len(bad)
    rec["message"] = "" if not bad else str(bad[0].get("message") or "")
    per = [draw_quantities(r, config.horizon) for r in rows]
    for name, quantity in QUANTITIES.items():
        rec[name] = config.robust.combine(quantity, [p[name] for p in per])
    rec["ids"] = " ".join(str(r["id"]) for r in rows)
    if bad or any(s not in SIM_STATUSES for s in statuses):
        return rec, None
    told = [config.robust.combine(q, [search_value(p, q.name, config.horizon, config.tol) for p in per])
            for q in config.objectives]
    if not all(math.isfinite(v) for v in told):
        return rec, None
    return rec, told


def _constraint_values(rec: dict, config: TuneConfig) -> dict | None:
    """What the optimiser is told about the constraints (<= 0: met): each --constraint's relative violation,
    and with --certified-only whether the point is certified."""
    if not config.constrained:
        return None
    out = {c.text: c.violation(rec[c.quantity.name]) for c in config.constraints}
    if config.certified_only:
        out["certified"] = -1.0 if rec["certified"] else 1.0
    return out


def _table(records: list[dict]) -> pd.DataFrame:
    df = pd.DataFrame(records)
    return df.sort_values("candidate", kind="stable").reset_index(drop=True) if len(df) else df


def run_search(spec: Spec, config: TuneConfig, out: Path, *, scheduler: str | None = None,
               workers: int | None = None, client=None, codegen_dir=None, progress: bool = False,
               max_retries: int | None = None, say=None) -> SearchOutcome:
    """Run (or resume, or extend) the search; the points of every told batch, plus the rows of a batch that
    could not be completed. Raises TuneInterrupted on Ctrl-C (the told batches kept)."""
    from ..codegen import root_folder
    from ..sweep.runner import MAX_RETRIES, SweepInterrupted, dask_client, run_plan
    from .task import EXTRA_COLUMNS, run_candidate

    t0 = time.perf_counter()
    say = say or (lambda m: None)
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SpecError(f"cannot create the results folder: {exc}", file=CLI, key="--out") from None
    lock = FileLock(str(out / ".tune.lock"), timeout=0)
    try:
        lock.acquire()
    except Timeout:
        raise SpecError(f"another elgen tune is writing to '{out}'", file=CLI, key="--out") from None
    local = client is None and not scheduler
    cg = str(root_folder(codegen_dir)) if (codegen_dir is not None or local) else None
    options = {"method": config.method, "t_end": config.horizon}
    outcome = SearchOutcome(points=pd.DataFrame())
    stack = contextlib.ExitStack()

    def start_cluster():
        if local:
            from ..codegen import codegen
            say("building (or finding) the compiled library")
            codegen(spec, out=cg)
        c = stack.enter_context(dask_client(scheduler, workers, config.batch * len(config.draws), client))
        outcome.workers = len(c.nthreads())
        outcome.started_cluster = True
        return c

    lazy = _LazyClient(start_cluster)
    records: list[dict] = []
    bar = None
    try:
        _check_folder(out, config.identity(spec), config.samples)
        study = opt.make_study([q.direction for q in config.objectives], sampler=config.sampler, seed=config.seed,
                               batch=config.batch)
        dists = opt.distributions(config.space)
        own = spec_values(spec, config.space) if config.include_spec else None
        if own is not None:
            study.enqueue_trial(own)
        oracle = StandingOracle() if config.standing else None
        shaper = Shaper(oracle, config.space) if (config.certified_only and oracle is not None) else None
        keys = config.space.keys
        if progress:
            from tqdm import tqdm
            bar = tqdm(total=config.n_batches * config.batch, unit="candidate", file=sys.stderr, desc="tune",
                       dynamic_ncols=True, mininterval=0.2 if sys.stderr.isatty() else 10.0)
        max_proposals = MAX_PROPOSALS_FACTOR * config.n_batches * config.batch + 100

        def standing_of(params: dict) -> Standing:
            if oracle is None:
                return Standing(False, "unavailable", "", NOT_COMPUTED)
            return combine([oracle(spec.with_overrides({**params, **d})) for d in config.draws])

        for b in range(config.n_batches):
            accepted = []
            while len(accepted) < config.batch and outcome.proposals < max_proposals:
                trial = opt.ask(study, dists)
                outcome.proposals += 1
                params = {k: float(trial.params[k]) for k in keys}
                if shaper is not None and not (trial.number == 0 and own is not None):
                    try:                           # into the certified set (elgen.tune.shaped)
                        params = shaper(spec, params)
                    except SpecError:
                        pass
                try:
                    st = standing_of(params)
                except SpecError as exc:      # the combination of values is not a valid spec
                    st = Standing(False, "unavailable", "", str(exc))
                cand = {"candidate": trial.number, "batch": b, "origin": "spec" if trial.number == 0 and own
                        is not None else config.sampler, **params, **st.to_dict()}
                if config.certified_only and not st.certified:
                    rec = {**cand, "status": REJECTED, "runs_ok": 0, "message": "not simulated: not certified",
                           **{n: math.nan for n in QUANTITIES}, "ids": ""}
                    records.append(rec)
                    opt.tell(study, trial, [SENTINEL * q.sign for q in config.objectives],
                             _constraint_values(rec, config))
                    continue
                accepted.append((trial, cand))
            if not accepted:
                outcome.notes.append(f"--certified-only: no certified candidate in {outcome.proposals} proposals; "
                                     "the search stops here (widen the intervals towards the certified gains)")
                break
            R = len(config.draws)
            points = [Sample(index=k * R + r, overrides={**{key: cand[key] for key in keys}, **draw},
                             values={**{key: cand[key] for key in keys}, "candidate": cand["candidate"], "draw": r})
                      for k, (_, cand) in enumerate(accepted) for r, draw in enumerate(config.draws)]
            plan = Plan(samples=R, seed=config.seed, points=points)    # the draws' values are in each sample
            try:
                res = run_plan(spec, plan, out / "batches" / f"b{b:04d}", client=lazy, options=options,
                               codegen_dir=cg, progress=False, prebuild_here=False,
                               max_retries=MAX_RETRIES if max_retries is None else max_retries,
                               task=run_candidate, extra_columns=EXTRA_COLUMNS, quiet=True)
            except SweepInterrupted as exc:
                outcome.points = _table(records)
                outcome.elapsed_s = time.perf_counter() - t0
                outcome.complete = False
                raise TuneInterrupted(outcome, exc.cause) from None
            outcome.ran += res.ran
            outcome.reused += res.skipped
            if res.ran == 0:
                outcome.batches_done_before += 1
            table = res.table
            by_index = {int(r["index"]): r for r in table.to_dict("records")}
            missing = [p.id for p in points if p.index not in by_index]
            errors = [r for r in by_index.values() if r.get("status") == "error"]
            told = []
            for k, (trial, cand) in enumerate(accepted):
                rows = [by_index[k * R + r] for r in range(R) if k * R + r in by_index]
                rec, values = _record(cand, rows, config)
                if len(rows) < R:
                    rec["status"] = "missing"
                told.append((trial, rec, values))
            records.extend(rec for _, rec, _ in told)
            if missing or errors:
                what = (f"{len(errors)} runs ended in 'error'" if errors else "") + \
                       (" and " if errors and missing else "") + (f"{len(missing)} have no result" if missing else "")
                outcome.problem = (f"batch {b}: {what} (see {out / 'batches' / f'b{b:04d}' / 'results.csv'}); "
                                   "run the same command again to retry them and continue the search")
                break
            for trial, rec, values in told:
                opt.tell(study, trial, values, None if values is None else _constraint_values(rec, config))
            if bar is not None:
                bar.update(len(accepted))
        else:
            outcome.complete = True
        if outcome.notes and not outcome.problem:
            outcome.complete = True
    except KeyboardInterrupt as exc:
        if isinstance(exc, TuneInterrupted):
            raise
        outcome.points = _table(records)
        outcome.elapsed_s = time.perf_counter() - t0
        raise TuneInterrupted(outcome, exc) from None
    finally:
        if bar is not None:
            bar.close()
        with contextlib.suppress(Exception):
            stack.close()
        lock.release()
    outcome.points = _table(records)
    outcome.designs = oracle.designs if oracle is not None else 0
    outcome.elapsed_s = time.perf_counter() - t0
    return outcome
