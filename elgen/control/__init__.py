"""The paper's three controllers and their trigger families as symbolic per-agent laws (CasADi).

``make_law(agent, controller, trigger)`` (registry: the controllers by kind) returns an :class:`AgentLaw`; ``runtime_inputs(spec, law)``
packs a spec's numbers (initial states, physical parameters, gains) for it; ``network_functions(law,
network)`` maps the per-agent functions over a network (CasADi ``map``, sparse L22).
"""
from .law import FUNCTION_NAMES, AgentLaw
from .registry import make_law
from .inputs import RuntimeInputs, law_for_spec, runtime_inputs
from .network import NetworkFunctions, network_functions

__all__ = ["AgentLaw", "make_law", "FUNCTION_NAMES", "RuntimeInputs", "runtime_inputs", "law_for_spec",
           "NetworkFunctions", "network_functions"]
