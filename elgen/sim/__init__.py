"""Simulation: the ctypes binding to the compiled driver, SimResult (save/load/plots), metrics."""
from .result import SimResult
from .simulate import simulate

__all__ = ["SimResult", "simulate"]
