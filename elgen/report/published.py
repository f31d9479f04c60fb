"""The paper's published numbers (Tables II, III, IV of Section III-B; Simulation 2's gains), read from
``specs/paper/published.toml`` and checked for shape and consistency (the printed totals of Table II
must be the sums of its columns)."""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from ..errors import SpecError

TRIGGERS = ("state", "time", "mixed")                   # the columns SDTF, TDTF, MTF
TRIGGER_NAMES = {"state": "SDTF", "time": "TDTF", "mixed": "MTF"}
TABLES = {"events": "Table II (ta:event_numbers)",
          "min_inter_event_time": "Table III (ta:event_interval)",
          "t_delta": "Table IV (ta:event_time)"}


@dataclass(frozen=True)
class Published:
    """Section III-B: ``events[trigger]`` (Table II), ``events_total[trigger]`` (its printed totals),
    ``min_inter_event_time[trigger]`` (Table III), ``t_delta[trigger]`` (Table IV), one value per agent;
    ``step``, ``t_end``, ``agents``; Simulation 2: ``sim2_gains`` = {mu, beta1, beta2}."""

    path: Path
    step: float
    t_end: float
    agents: int
    events: dict
    events_total: dict
    min_inter_event_time: dict
    t_delta: dict
    sim2_gains: dict

    def table(self, name: str) -> dict:
        return getattr(self, name)

    def to_dict(self) -> dict:
        return {"file": str(self.path), "step": self.step, "t_end": self.t_end, "agents": self.agents,
                "events": self.events, "events_total": self.events_total,
                "min_inter_event_time": self.min_inter_event_time, "t_delta": self.t_delta,
                "simulation_2": self.sim2_gains}


def _table(data: dict, key: str, file: str) -> dict:
    node = data
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            raise SpecError(f"missing table or key (expected [{key}])", file=file, key=key)
        node = node[part]
    if not isinstance(node, dict):
        raise SpecError(f"expected a table, got {type(node).__name__}", file=file, key=key)
    return node


def _number(v, file: str, key: str, *, integer: bool = False, positive: bool = True) -> float:
    ok = isinstance(v, int) if integer else isinstance(v, (int, float))
    if isinstance(v, bool) or not ok or not math.isfinite(float(v)) or (positive and v <= 0):
        what = "a positive integer" if integer else "a positive number"
        raise SpecError(f"expected {what}, got {v!r}", file=file, key=key)
    return int(v) if integer else float(v)


def _columns(data: dict, key: str, file: str, agents: int, *, integer: bool) -> dict:
    t = _table(data, key, file)
    unknown = sorted(set(t) - set(TRIGGERS))
    if unknown:
        raise SpecError(f"unknown column {unknown[0]!r} (expected {', '.join(TRIGGERS)})", file=file,
                        key=f"{key}.{unknown[0]}")
    out = {}
    for trig in TRIGGERS:
        k = f"{key}.{trig}"
        if trig not in t:
            raise SpecError(f"missing column (expected {agents} values, one per agent)", file=file, key=k)
        col = t[trig]
        if not isinstance(col, list) or len(col) != agents:
            raise SpecError(f"expected a list of {agents} values, one per agent, got {col!r}", file=file, key=k)
        out[trig] = [_number(v, file, f"{k}[{i}]", integer=integer) for i, v in enumerate(col)]
    return out


def load_published(path: str | Path) -> Published:
    """Read and check the published-values file; raises SpecError naming the file and key."""
    path = Path(path)
    file = str(path)
    if not path.is_file():
        raise SpecError(f"published-values file '{path}' does not exist")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(f"cannot read file: {exc}", file=file) from None
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"invalid TOML: {exc}", file=file) from None
    s3 = _table(data, "section_3b", file)
    step = _number(s3.get("step"), file, "section_3b.step")
    t_end = _number(s3.get("t_end"), file, "section_3b.t_end")
    agents = _number(s3.get("agents"), file, "section_3b.agents", integer=True)
    events = _columns(data, "section_3b.events", file, agents, integer=True)
    totals_t = _table(data, "section_3b.events_total", file)
    totals = {}
    for trig in TRIGGERS:
        k = f"section_3b.events_total.{trig}"
        totals[trig] = _number(totals_t.get(trig), file, k, integer=True)
        if totals[trig] != sum(events[trig]):
            raise SpecError(f"the printed total {totals[trig]} is not the sum {sum(events[trig])} of "
                            f"section_3b.events.{trig}", file=file, key=k)
    dmin = _columns(data, "section_3b.min_inter_event_time", file, agents, integer=False)
    tdel = _columns(data, "section_3b.t_delta", file, agents, integer=False)
    s2 = _table(data, "simulation_2", file)
    gains = {k: _number(s2.get(k), file, f"simulation_2.{k}") for k in ("mu", "beta1", "beta2")}
    return Published(path=path, step=step, t_end=t_end, agents=agents, events=events, events_total=totals,
                     min_inter_event_time=dmin, t_delta=tdel, sim2_gains=gains)
