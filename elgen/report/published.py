"""The paper's published numbers (Tables II, III, IV of Section III-B; Simulation 2's gains), read from
``specs/paper/published.toml`` and checked for shape and consistency (the printed totals of Table II
must be the sums of its columns)."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..errors import SpecError
from ..spec.loader import Sources, read_toml
from ..spec.table import Table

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


def _columns(parent: Table, name: str, agents: int, *, integer: bool) -> dict:
    """Table ``name`` of ``parent``: one list of ``agents`` positive values per trigger column."""
    t = parent.sub(name, required=True)
    out = {}
    for trig in TRIGGERS:
        values = t.vector(trig, agents, positive=True)
        if integer:
            for i, v in enumerate(t.data[trig]):
                if isinstance(v, bool) or not isinstance(v, int):
                    raise t.error(f"{trig}[{i}]", f"expected a positive integer, got {v!r}")
            out[trig] = [int(v) for v in t.data[trig]]
        else:
            out[trig] = values.tolist()
    t.finish()
    return out


def load_published(path: str | Path) -> Published:
    """Read and check the published-values file; raises SpecError naming the file and key (unknown keys
    included: they are usually typos)."""
    path = Path(path)
    file = str(path)
    if not path.is_file():
        raise SpecError(f"published-values file '{path}' does not exist")
    root = Table(read_toml(path), "", Sources(file))
    s3 = root.sub("section_3b", required=True)
    step = s3.number("step", positive=True)
    t_end = s3.number("t_end", positive=True)
    agents = s3.integer("agents", minimum=1)
    events = _columns(s3, "events", agents, integer=True)
    totals_t = s3.sub("events_total", required=True)
    totals = {}
    for trig in TRIGGERS:
        totals[trig] = totals_t.integer(trig, minimum=1)
        if totals[trig] != sum(events[trig]):
            raise totals_t.error(trig, f"the printed total {totals[trig]} is not the sum {sum(events[trig])} of "
                                       f"section_3b.events.{trig}")
    totals_t.finish()
    dmin = _columns(s3, "min_inter_event_time", agents, integer=False)
    tdel = _columns(s3, "t_delta", agents, integer=False)
    s3.finish()
    s2 = root.sub("simulation_2", required=True)
    gains = {k: s2.number(k, positive=True) for k in ("mu", "beta1", "beta2")}
    s2.finish()
    root.finish()
    return Published(path=path, step=step, t_end=t_end, agents=agents, events=events, events_total=totals,
                     min_inter_event_time=dmin, t_delta=tdel, sim2_gains=gains)
