"""How much Tables II-IV depend on what the paper does not state: the Section III-B runs repeated with
other plausible values of the CHOSEN parameters of specs/paper/one_link_*.toml (the arm's inertia, α,
the initial states, gravity). The paper's numbers are then compared with the range these give."""
from __future__ import annotations

from dataclasses import dataclass

from .experiments import ONE_LINK, Experiment
from .published import TRIGGERS

BASELINE = "chosen"


@dataclass(frozen=True)
class Variation:
    key: str
    description: str
    overrides: dict


VARIATIONS = (
    Variation(BASELINE, "the CHOSEN values of specs/paper/one_link_*.toml (the report's main runs)", {}),
    Variation("m=0.5", "lighter arm: m = 0.5", {"agent.parameters.m": 0.5}),
    Variation("m=2", "heavier arm: m = 2", {"agent.parameters.m": 2.0}),
    Variation("alpha=0.1", "slower gain adaptation: α = 0.1", {"controller.alpha": 0.1}),
    Variation("alpha=10", "faster gain adaptation: α = 10", {"controller.alpha": 10.0}),
    Variation("alpha=0.1,m=2", "α = 0.1 and m = 2", {"controller.alpha": 0.1, "agent.parameters.m": 2.0}),
    Variation("table1_col2", "initial states from Table I's second columns (q^(2)(0), q̇^(2)(0))",
              {"initial.leader": "pi/3", "initial.q": ["pi/6", "pi/4", "pi/6", "pi/4", "pi/6"],
               "initial.dq": [0.2, 0.3, -0.4, 0.1, 0.0]}),
    Variation("gravity", "Kelly eq. 3.5 with gravity, g0 = 9.81 (Section III assumes g = 0)",
              {"agent.parameters.g0": 9.81}),
)


def sensitivity_experiments(horizon: float, step: float) -> list[Experiment]:
    """Every variation but the baseline (that is the main rk4 run) for each trigger, rk4 at the paper's step."""
    return [Experiment(f"sens_{trig}_{v.key}", ONE_LINK[trig], "rk4", horizon,
                       {"simulation.step": step, **v.overrides}, group="sensitivity", save=False)
            for trig in TRIGGERS for v in VARIATIONS if v.key != BASELINE]


def inertia(specs_dir, v: Variation) -> float | None:
    """The one-link inertia m l² + J under a variation (the spec's M(q), which does not depend on q)."""
    from ..spec import load_spec
    over = {k: val for k, val in v.overrides.items() if k.startswith("agent.")}
    spec = load_spec(specs_dir / ONE_LINK["mixed"], over)
    return float(spec.agent.M([0.0])[0, 0])


def sensitivity_table(outcomes: dict, specs_dir) -> dict:
    """Per variation and trigger: total events, min_i Δ_i, the range of t_Δi, status (from the outcomes,
    keyed by experiment key; the baseline from the main rk4 runs)."""
    rows = []
    for v in VARIATIONS:
        row = {"variation": v.key, "description": v.description, "overrides": v.overrides,
               "inertia": inertia(specs_dir, v), "triggers": {}}
        for trig in TRIGGERS:
            key = f"one_link_{trig}_rk4" if v.key == BASELINE else f"sens_{trig}_{v.key}"
            o = outcomes.get(key)
            if o is None or not o.ok:
                row["triggers"][trig] = {"error": o.error if o is not None else "not run"}
                continue
            ev = o.summary["events"]
            dmin = [d for d in ev["min_inter_event_time"] if d is not None]
            tdel = [d for d in ev["t_delta"] if d is not None]
            row["triggers"][trig] = {"total": ev["total"], "per_agent": ev["per_agent"],
                                     "min_delta": min(dmin) if dmin else None,
                                     "t_delta_range": [min(tdel), max(tdel)] if tdel else None,
                                     "status": o.summary["status"], "converged": o.summary["converged"],
                                     "final_position_error": o.summary["final"]["max_position_error"],
                                     "final_velocity": o.summary["final"]["max_velocity"]}
        rows.append(row)
    return {"rows": rows}
