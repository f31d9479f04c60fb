"""The numbers of a spec packed for an AgentLaw: x(0), physical parameters and gains, one row per follower."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .law import AgentLaw
from .registry import controller_module, make_law

_module = controller_module          # the name elgen.codegen.build imports


@dataclass(frozen=True)
class RuntimeInputs:
    x0: np.ndarray       # (n, nx)
    par: np.ndarray      # (n, npar)
    gains: np.ndarray    # (n, nk)
    q0: np.ndarray       # (p,) leader position


@dataclass(frozen=True)
class LawSizes:
    """What a run needs of an AgentLaw (sizes, names of the controller and trigger), read from a build's
    layout (build.json) when the symbolic law was not built."""
    controller: str
    trigger_kind: str
    p: int
    nx: int
    nm: int
    npar: int
    nk: int
    nw: int

    @classmethod
    def from_layout(cls, layout: dict) -> "LawSizes":
        return cls(controller=layout["controller"], trigger_kind=layout["trigger"],
                   **{k: int(layout[k]) for k in ("p", "nx", "nm", "npar", "nk", "nw")})

    def sizes(self) -> dict:
        return {"p": self.p, "nx": self.nx, "nm": self.nm, "npar": self.npar, "nk": self.nk, "nw": self.nw}


def trigger_of(spec):
    """The spec's trigger as make_law takes it: a family name, or its TriggerRule (dynamic, custom)."""
    return spec.trigger.rule if spec.trigger.rule is not None else spec.trigger.kind


def law_for_spec(spec) -> AgentLaw:
    spec.require("controller", "trigger")
    return make_law(spec.agent, spec.controller.kind, trigger_of(spec))


def trigger_columns(spec, rows: range) -> tuple[np.ndarray, np.ndarray]:
    """(extra gains, trigger states x(0)) of a dynamic or custom rule for the followers ``rows``: λ_i, θ_i (or
    the custom rule's constants) appended to the controller's gains, and η_i(0) after its states."""
    tr = spec.trigger
    n = rows.stop - rows.start
    cols, eta = [], np.zeros((n, 0))
    if tr.kind == "dynamic":
        cols = [tr.lam[rows.start:rows.stop], tr.theta[rows.start:rows.stop]]
        eta = np.asarray(tr.eta0[rows.start:rows.stop], float).reshape(n, 1)
    elif tr.kind == "custom":
        cols = [np.asarray(v, float)[rows.start:rows.stop] for _, v in tr.parameters]
        if tr.eta0 is not None:
            eta = np.asarray(tr.eta0[rows.start:rows.stop], float).reshape(n, 1)
    extra = np.column_stack(cols) if cols else np.zeros((n, 0))
    return extra, eta


def runtime_inputs(spec, law) -> RuntimeInputs:
    """x(0), parameters, gains and q_0 of ``spec``; ``law``: an AgentLaw or a LawSizes (nx, npar, nk)."""
    spec.require("controller", "trigger", "initial")
    mod = controller_module(spec.controller.kind)
    ini = spec.initial
    extra, eta = trigger_columns(spec, range(spec.n))
    x0 = np.hstack([ini.q, ini.dq, mod.initial_controller_state(spec), eta])
    par = np.atleast_2d(np.asarray(spec.agent_spec.parameter_table, float))   # = spec.agent.param_table
    gains = np.hstack([mod.gains(spec), extra])
    for name, arr, width in (("x0", x0, law.nx), ("par", par, law.npar), ("gains", gains, law.nk)):
        if arr.shape != (spec.n, width):
            raise AssertionError(f"{name} has shape {arr.shape}, expected {(spec.n, width)}")
    return RuntimeInputs(x0=np.ascontiguousarray(x0, float), par=np.ascontiguousarray(par),
                         gains=np.ascontiguousarray(gains, float), q0=np.asarray(ini.leader, float))


def laws_for_spec(spec) -> tuple[AgentLaw, ...]:
    """One AgentLaw per structure of the spec's follower groups (``spec.structures`` order)."""
    spec.require("controller", "trigger")
    return tuple(make_law(spec.group_model(groups[0]), spec.controller.kind, trigger_of(spec))
                 for groups in spec.structures)


@dataclass(frozen=True)
class FleetInputs:
    """The runtime vectors of a fleet whose followers may differ in structure: rows padded with 0 to the
    widest structure; ``nx``, ``npar``, ``nk`` give each follower's own widths."""

    laws: tuple            # per structure
    structure: np.ndarray  # (n,) structure index of each follower
    x0: np.ndarray         # (n, max nx)
    par: np.ndarray        # (n, max npar)
    gains: np.ndarray      # (n, max nk)
    q0: np.ndarray         # (p,)

    @property
    def nx(self) -> np.ndarray:
        return np.array([self.laws[s].nx for s in self.structure], dtype=np.int64)

    @property
    def npar(self) -> np.ndarray:
        return np.array([self.laws[s].npar for s in self.structure], dtype=np.int64)

    @property
    def nk(self) -> np.ndarray:
        return np.array([self.laws[s].nk for s in self.structure], dtype=np.int64)

    @staticmethod
    def pack(rows: np.ndarray, widths: np.ndarray) -> np.ndarray:
        """Concatenate each row's first ``widths[i]`` entries (the driver's packed layout)."""
        return np.ascontiguousarray(np.concatenate([rows[i, :w] for i, w in enumerate(widths)]), dtype=float)


def fleet_inputs(spec, laws=None) -> FleetInputs:
    """x(0), physical parameters and gains of every follower with its group's model and law (``laws``: one
    AgentLaw or LawSizes per structure, in ``spec.structures`` order)."""
    spec.require("controller", "trigger", "initial")
    laws = laws_for_spec(spec) if laws is None else tuple(laws)
    mod = controller_module(spec.controller.kind)
    ini = spec.initial
    n, p = spec.n, spec.dof
    structure = np.asarray(spec.structure_of, np.int64)
    wx, wp, wk = (max(getattr(l, a) for l in laws) for a in ("nx", "npar", "nk"))
    x0, par, gains = np.zeros((n, wx)), np.zeros((n, wp)), np.zeros((n, wk))
    for g in spec.groups:
        law = laws[structure[g.first]]
        rows = slice(g.first, g.first + g.count)
        xc = mod.initial_controller_state(spec, g)
        extra, eta = trigger_columns(spec, g.followers)
        x0[rows, :law.nx] = np.hstack([ini.q[rows], ini.dq[rows], xc, eta])
        par[rows, :law.npar] = np.atleast_2d(np.asarray(g.agent_spec.parameter_table, float))   # = the model's table
        gains[rows, :law.nk] = np.hstack([mod.gains(spec, g), extra])
    return FleetInputs(laws=laws, structure=structure, x0=x0, par=par, gains=gains, q0=np.asarray(ini.leader, float))
