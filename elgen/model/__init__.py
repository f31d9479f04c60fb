"""Euler-Lagrange agent models: AgentModel (CasADi SX) built from a spec; properties P1–P6."""
from .agent import AgentModel, SymbolicModel
from .build import build_agent

__all__ = ["AgentModel", "SymbolicModel", "build_agent"]
