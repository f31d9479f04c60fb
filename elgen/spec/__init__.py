"""Spec files: TOML loading, includes, overrides, validation, the whitelist expression parser."""
from ..errors import SpecError
from .schema import AgentSpec, ControllerSpec, InitialSpec, SimulationSpec, TriggerSpec
from .spec import Spec, load_spec, spec_from_dict

__all__ = ["Spec", "load_spec", "spec_from_dict", "SpecError", "AgentSpec", "ControllerSpec", "TriggerSpec",
           "InitialSpec", "SimulationSpec"]
