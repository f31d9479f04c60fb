"""FMUs of a spec's controller (one follower) or closed loop (the network): FMI 2.0 / 3.0 Co-Simulation, the
network's FMI 2.0 Model Exchange form (docs/fmu.md)."""
from .export import FMI_VERSIONS, INTERFACES, KINDS, FmuFile, export_fmu

__all__ = ["FMI_VERSIONS", "INTERFACES", "KINDS", "FmuFile", "export_fmu"]
