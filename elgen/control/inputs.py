"""The numbers of a spec packed for an AgentLaw: x(0), physical parameters and gains, one row per follower."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .law import AgentLaw, make_law


@dataclass(frozen=True)
class RuntimeInputs:
    x0: np.ndarray       # (n, nx)
    par: np.ndarray      # (n, npar)
    gains: np.ndarray    # (n, nk)
    q0: np.ndarray       # (p,) leader position


def _module(kind: str):
    from . import adaptive, constant_gain, variable_gain
    return {"variable_gain": variable_gain, "constant_gain": constant_gain, "adaptive": adaptive}[kind]


def law_for_spec(spec) -> AgentLaw:
    spec.require("controller", "trigger")
    return make_law(spec.agent, spec.controller.kind, spec.trigger.kind)


def runtime_inputs(spec, law: AgentLaw) -> RuntimeInputs:
    spec.require("controller", "trigger", "initial")
    mod = _module(spec.controller.kind)
    ini = spec.initial
    x0 = np.hstack([ini.q, ini.dq, mod.initial_controller_state(spec)])
    par = np.asarray(spec.agent.param_table, float)
    gains = mod.gains(spec)
    for name, arr, width in (("x0", x0, law.nx), ("par", par, law.npar), ("gains", gains, law.nk)):
        if arr.shape != (spec.n, width):
            raise AssertionError(f"{name} has shape {arr.shape}, expected {(spec.n, width)}")
    return RuntimeInputs(x0=np.ascontiguousarray(x0, float), par=np.ascontiguousarray(par),
                         gains=np.ascontiguousarray(gains, float), q0=np.asarray(ini.leader, float))
