"""elgen: event-triggered leader-follower consensus of networked Euler-Lagrange agents.

Public API (see README.md)::

    spec = elgen.load_spec("specs/paper/sim2_directed.toml")
    report = elgen.check(spec)
"""
from ._version import __version__
from .check import CheckReport, check
from .design import design
from .errors import BuildError, ElgenError, RunError, SpecError
from .model import AgentModel
from .network import Network
from .spec import Spec, load_spec, spec_from_dict

__all__ = ["__version__", "load_spec", "spec_from_dict", "Spec", "check", "CheckReport", "design", "AgentModel",
           "Network", "SpecError", "ElgenError", "BuildError", "RunError"]
