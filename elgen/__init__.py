"""elgen: event-triggered leader-follower consensus of networked Euler-Lagrange agents.

Public API (see README.md)::

    spec = elgen.load_spec("specs/paper/sim2_directed.toml")
    report = elgen.check(spec)
    build = elgen.codegen(spec)                  # compiled library (cached by content hash)
    res = elgen.simulate(spec, method="rk4")     # SimResult; res.save("run_dir")
"""
from ._version import __version__
from .check import CheckReport, check
from .codegen import Build, codegen
from .design import design
from .errors import BuildError, ElgenError, RunError, SpecError
from .model import AgentModel
from .network import Network
from .sim import SimResult, simulate
from .spec import Spec, load_spec, spec_from_dict
from .verify import VerifyReport, verify

__all__ = ["__version__", "load_spec", "spec_from_dict", "Spec", "check", "CheckReport", "design", "AgentModel",
           "Network", "SpecError", "ElgenError", "BuildError", "RunError", "codegen", "Build", "simulate",
           "SimResult", "verify", "VerifyReport"]
