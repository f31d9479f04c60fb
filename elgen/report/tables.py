"""The report's tables as data (raw numbers; the Markdown writer formats them, report.json keeps them):
Tables II-IV computed by elgen next to the published ones, rk4 against dopri5, Simulations 1-3, the
sensitivity to the unstated parameters and Simulation 2's gain design."""
from __future__ import annotations

from dataclasses import dataclass, field

from .published import TABLES, TRIGGER_NAMES, TRIGGERS

METRIC = {"events": "per_agent", "min_inter_event_time": "min_inter_event_time", "t_delta": "t_delta"}


@dataclass
class Table:
    key: str
    title: str
    headers: list
    rows: list                 # raw values: int, float, str or None (None: no value / the run failed)
    formats: list              # per column: text | int | time | num
    note: str = ""
    row_formats: dict = field(default_factory=dict)   # row index -> format overriding the columns' (but the first)
    extra: dict = field(default_factory=dict)

    def column(self, header: str) -> list:
        k = self.headers.index(header)
        return [r[k] for r in self.rows]

    def to_dict(self) -> dict:
        return {"key": self.key, "title": self.title, "headers": list(self.headers), "rows": self.rows,
                "note": self.note}


def _events(outcomes: dict, key: str):
    o = outcomes.get(key)
    return o.summary["events"] if o is not None and o.ok else None


def paper_table(published, outcomes: dict, metric: str, method: str = "rk4") -> Table:
    """Table II (metric 'events'), III ('min_inter_event_time') or IV ('t_delta'): paper | elgen per trigger."""
    pub = published.table(metric)
    ev = {trig: _events(outcomes, f"one_link_{trig}_{method}") for trig in TRIGGERS}
    headers = ["agent"]
    for trig in TRIGGERS:
        headers += [f"{TRIGGER_NAMES[trig]} paper", f"{TRIGGER_NAMES[trig]} elgen"]
    rows = []
    for i in range(published.agents):
        row = [i + 1]
        for trig in TRIGGERS:
            mine = ev[trig][METRIC[metric]] if ev[trig] is not None else None
            row += [pub[trig][i], mine[i] if mine is not None and i < len(mine) else None]
        rows.append(row)
    if metric == "events":
        row = ["total"]
        for trig in TRIGGERS:
            row += [published.events_total[trig], ev[trig]["total"] if ev[trig] is not None else None]
        rows.append(row)
    kind = "int" if metric == "events" else "time"
    return Table(f"table_{metric}", f"{TABLES[metric]}", headers, rows, ["text"] + [kind] * 6)


def methods_table(outcomes: dict, metric: str, agents: int) -> Table:
    """rk4 against dopri5 for one metric, per trigger; with each run's status and final time."""
    headers = ["agent"]
    for trig in TRIGGERS:
        headers += [f"{TRIGGER_NAMES[trig]} rk4", f"{TRIGGER_NAMES[trig]} dopri5"]
    runs = [(trig, m) for trig in TRIGGERS for m in ("rk4", "dopri5")]
    ev = [_events(outcomes, f"one_link_{trig}_{m}") for trig, m in runs]
    rows = [[i + 1] + [e[METRIC[metric]][i] if e is not None else None for e in ev] for i in range(agents)]
    if metric == "events":
        rows.append(["total"] + [e["total"] if e is not None else None for e in ev])
    summaries = [outcomes[f"one_link_{trig}_{m}"].summary if outcomes.get(f"one_link_{trig}_{m}") is not None
                 and outcomes[f"one_link_{trig}_{m}"].ok else None for trig, m in runs]
    rows.append(["status"] + [s["status"] if s else "failed" for s in summaries])
    rows.append(["t_final (s)"] + [s["t_final"] if s else None for s in summaries])
    kind = "int" if metric == "events" else "time"
    title = {"events": "Events per agent (t > 0)", "min_inter_event_time": "Minimum inter-event time Δ_i (s)",
             "t_delta": "t_Δi (s)"}[metric]
    return Table(f"methods_{metric}", f"{title}: rk4 (h = paper's step) against dopri5", headers, rows,
                 ["text"] + [kind] * 6, row_formats={len(rows) - 1: "num"})


def simulations_table(sims: dict) -> Table:
    """One row per simulation: events, Δ, status and consensus at the figures' horizon and the long one."""
    headers = ["simulation", "controller / trigger", "events per agent", "total", "min Δ_i (s)", "status",
               "max‖q_i − q_0‖ at end", "long run (s)", "consensus at (s)"]
    rows = []
    for name, d in sims.items():
        s = d.get("summary")
        if s is None:
            rows.append([name, d.get("spec", ""), None, None, None, "failed", None, None, None])
            continue
        dmin = [x for x in s["events"]["min_inter_event_time"] if x is not None]
        long = d.get("long") or {}
        rows.append([name, f"{s['controller']} / {s['trigger']}", ", ".join(map(str, s["events"]["per_agent"])),
                     s["events"]["total"], min(dmin) if dmin else None, s["status"],
                     s["final"]["max_position_error"], long.get("t_final"), long.get("time")])
    return Table("simulations", "Simulations 1-3 (rk4, h from the specs)", headers, rows,
                 ["text", "text", "text", "int", "time", "text", "num", "num", "num"])


def sensitivity_tables(sens: dict) -> Table:
    headers = ["variation", "inertia (kg m²)"]
    for trig in TRIGGERS:
        headers += [f"{TRIGGER_NAMES[trig]} total", f"{TRIGGER_NAMES[trig]} min Δ", f"{TRIGGER_NAMES[trig]} t_Δ range"]
    rows = []
    for r in sens["rows"]:
        row = [r["variation"], r["inertia"]]
        for trig in TRIGGERS:
            d = r["triggers"][trig]
            tr = d.get("t_delta_range")
            row += [d.get("total"), d.get("min_delta"), None if tr is None else f"{tr[0]:.4g} – {tr[1]:.4g}"]
        rows.append(row)
    return Table("sensitivity", "Section III-B under other values of the unstated parameters (rk4, paper's step)",
                 headers, rows, ["text", "num"] + ["int", "time", "text"] * 3)


def gain_table(gd: dict) -> Table:
    p = gd["published"]
    rows = [
        ["μ_min (β1 = β2 → 0)", gd["mu_min"], f"{gd['ratio_mu_min']:.3g} × the paper's μ = {p['mu']:g}"],
        [f"μ*_6: smallest certified μ at β1 = {p['beta1']:g}, β2 = {p['beta2']:g}", gd["mu6_published_betas"],
         f"{gd['ratio_mu6']:.3g} × the paper's μ"],
        ["μ*_5 (V positive definite, eq. cond_mu_Vb)", gd["mu5"], ""],
        ["μ*_4 (ρ_3 > 0)", gd["mu4"], ""],
        [f"β1_max (β2 = 0) at μ = {gd['at_mu']:.4g}", gd["beta1_max"], ""],
        [f"β2_max (β1 = 0) at μ = {gd['at_mu']:.4g}", gd["beta2_max"], ""],
        [f"β_max with β1 = β2 at μ = {gd['at_mu']:.4g}", gd["beta_equal_max"],
         f"the paper's β = {p['beta1']:g} is {gd['beta_over_beta_equal_max']:.3g} × this"],
    ]
    for m, v in gd["mu_min_by_gamma"].items():
        rows.append([f"μ_min with the {'M-matrix (Lemma lem5)' if m == 'mmatrix' else 'LMI'} Γ", v, ""])
    return Table("gain_design", "Simulation 2: the certified gains (elgen design)", ["quantity", "value", "note"],
                 rows, ["text", "num", "text"])
