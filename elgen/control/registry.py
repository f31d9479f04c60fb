"""The controllers by kind: the one place that maps a spec's ``[controller] kind`` to the module that builds its
law (variable_gain, constant_gain, adaptive). ``law`` holds what the controllers share and imports none of them;
the controllers import ``law``; this module imports the controllers (on first use, so that importing
elgen.control stays cheap)."""
from __future__ import annotations

from .law import AgentLaw

KINDS = ("variable_gain", "constant_gain", "adaptive")


def controller_module(kind: str):
    """The module of controller ``kind`` (its ``build(agent, trigger)`` and its runtime packing)."""
    from . import adaptive, constant_gain, variable_gain
    return {"variable_gain": variable_gain, "constant_gain": constant_gain, "adaptive": adaptive}[kind]


def make_law(agent, controller: str, trigger) -> AgentLaw:
    """The symbolic law of ``controller`` with trigger ``trigger`` for ``agent`` (an AgentModel): a family
    name (mixed, state, time) or a TriggerRule (elgen.control.trigger; dynamic and custom rules)."""
    if controller not in KINDS:
        raise ValueError(f"unknown controller {controller!r} (expected one of {', '.join(KINDS)})")
    return controller_module(controller).build(agent, trigger)
