"""The paper's three controllers and their trigger families as symbolic per-agent laws (CasADi).

``make_law(agent, controller, trigger)`` returns an :class:`AgentLaw`; ``runtime_inputs(spec, law)``
packs a spec's numbers (initial states, physical parameters, gains) for it.
"""
from .law import FUNCTION_NAMES, AgentLaw, make_law
from .inputs import RuntimeInputs, law_for_spec, runtime_inputs

__all__ = ["AgentLaw", "make_law", "FUNCTION_NAMES", "RuntimeInputs", "runtime_inputs", "law_for_spec"]
