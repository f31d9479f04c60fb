"""The summary quantities of a candidate that ``elgen tune`` can optimise or constrain, and how several
runs of one candidate (random initial states or graphs) combine into one value (the worst, or a quantile).

| name | from the run | better |
|---|---|---|
| events | total events at t > 0 (summary ``events.total``) | fewer |
| consensus_time | first time after which max‖q_i − q_0‖ and max‖q̇_i‖ stay below the tolerance (∞: not within the horizon) | smaller |
| min_inter_event_time | the smallest inter-event time of any follower (Definition def:min_IE_time; the horizon when no follower has two events) | larger |
| peak_input | the largest held input |τ_ik| of any follower and joint, over every hold (summary.json peak_input) | smaller |
| peak_budget | max over followers and joints of |τ_ik| / tau_max_k (needs a torque budget; <= 1: within it) | smaller |
| final_error | max‖q_i − q_0‖ at the end of the run | smaller |
| final_velocity | max‖q̇_i‖ at the end of the run | smaller |
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..errors import SpecError

CLI = "command line"


@dataclass(frozen=True)
class Quantity:
    name: str
    column: str          # the column of the per-run rows it is read from
    direction: str       # minimize | maximize
    unit: str
    description: str

    @property
    def sign(self) -> float:
        """+1 for a quantity to minimise, -1 for one to maximise (values times sign are minimised)."""
        return 1.0 if self.direction == "minimize" else -1.0


QUANTITIES = {q.name: q for q in (
    Quantity("events", "events_total", "minimize", "", "total events at t > 0, all followers"),
    Quantity("consensus_time", "consensus_time", "minimize", "s",
             "time after which max|q_i - q_0| and max|dq_i| stay below the tolerance (inf: not within the horizon)"),
    Quantity("min_inter_event_time", "min_inter_event_time", "maximize", "s",
             "smallest inter-event time of any follower"),
    Quantity("peak_input", "peak_input", "minimize", "", "largest held input |tau_ik| of any follower and joint"),
    Quantity("peak_budget", "peak_budget", "minimize", "",
             "max over joints of peak |tau_k| / tau_max_k (the torque budget, --tau-max or [agent] tau_max)"),
    Quantity("final_error", "max_position_error", "minimize", "rad", "max|q_i - q_0| at the end of the run"),
    Quantity("final_velocity", "max_velocity", "minimize", "rad/s", "max|dq_i| at the end of the run"),
)}
DEFAULT_OBJECTIVES = ("events", "consensus_time")
_NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


def _unknown(name: str, option: str) -> SpecError:
    return SpecError(f"{option}: {name!r} is not a summary quantity; expected one of {', '.join(QUANTITIES)}",
                     file=CLI, key=name or option)


def parse_objectives(names: str | Sequence[str]) -> tuple[Quantity, ...]:
    """``"events,consensus_time"`` (or a sequence of names) -> the quantities, in that order."""
    items = [s.strip() for s in names.split(",")] if isinstance(names, str) else [str(s).strip() for s in names]
    if not items or any(not s for s in items):
        raise SpecError(f"--objective {names!r}: expected a comma-separated list of {', '.join(QUANTITIES)}",
                        file=CLI, key="--objective")
    out = []
    for s in items:
        if s not in QUANTITIES:
            raise _unknown(s, "--objective")
        if QUANTITIES[s] in out:
            raise SpecError(f"--objective: {s!r} is given twice", file=CLI, key=s)
        out.append(QUANTITIES[s])
    return tuple(out)


@dataclass(frozen=True)
class Constraint:
    quantity: Quantity
    op: str              # <= | >=
    bound: float

    @property
    def text(self) -> str:
        return f"{self.quantity.name} {self.op} {self.bound:g}"

    def holds(self, value: float) -> bool:
        if value is None or math.isnan(value):
            return False
        return value <= self.bound if self.op == "<=" else value >= self.bound

    def violation(self, value: float) -> float:
        """How far ``value`` is outside (> 0), relative to the bound's size; <= 0 where it holds. Finite."""
        if value is None or math.isnan(value):
            return 1e12
        excess = value - self.bound if self.op == "<=" else self.bound - value
        scale = max(abs(self.bound), 1e-12)
        return float(np.clip(excess / scale, -1e12, 1e12))


def parse_constraint(text: str) -> Constraint:
    """``KEY<=VALUE`` or ``KEY>=VALUE`` with KEY a summary quantity."""
    m = re.fullmatch(r"\s*([A-Za-z_][A-Za-z0-9_.]*)\s*(<=|>=)\s*(\S+)\s*", text)
    if m is None:
        key = re.split(r"[<>=]", text, maxsplit=1)[0].strip()
        raise SpecError(f"--constraint {text!r}: expected KEY<=VALUE or KEY>=VALUE, e.g. consensus_time<=60",
                        file=CLI, key=key or "--constraint")
    name, op, raw = m.groups()
    if name not in QUANTITIES:
        raise _unknown(name, f"--constraint {text!r}")
    if not re.fullmatch(_NUM, raw) or not math.isfinite(float(raw)):
        raise SpecError(f"--constraint {text!r}: the bound must be a finite number, got {raw!r}", file=CLI,
                        key=name)
    return Constraint(QUANTITIES[name], op, float(raw))


@dataclass(frozen=True)
class Robust:
    """How the runs of one candidate (its draws) combine: the worst value, or the q-quantile of the values
    ordered from best to worst (q = 0.9: nine in ten draws are at least this good)."""

    quantile: float | None = None     # None: the worst

    @property
    def text(self) -> str:
        return "worst" if self.quantile is None else f"quantile {self.quantile:g}"

    def combine(self, q: Quantity, values: Sequence[float]) -> float:
        v = np.asarray([math.nan if x is None else float(x) for x in values], float)
        if v.size == 0 or np.isnan(v).any():
            return math.nan
        if v.size == 1:
            return float(v[0])
        if self.quantile is None:
            return float(v.max() if q.sign > 0 else v.min())
        if q.sign > 0:                   # a value among the draws (no interpolation: inf stays inf)
            return float(np.quantile(v, self.quantile, method="higher"))
        return float(np.quantile(v, 1.0 - self.quantile, method="lower"))


def parse_robust(text: str | float | None) -> Robust:
    """``worst`` (default), ``median``, or a quantile in (0, 1)."""
    if text is None or text == "worst":
        return Robust(None)
    if text == "median":
        return Robust(0.5)
    try:
        q = float(text)
    except (TypeError, ValueError):
        q = math.nan
    if not 0.0 < q < 1.0:
        raise SpecError(f"--robust {text!r}: expected worst, median or a quantile in (0, 1), e.g. 0.9", file=CLI,
                        key="--robust")
    return Robust(q)
