"""URDF robot descriptions: XML into a dataclass tree (parse), and the serial chain between two links with
fixed joints merged and standard inertial parameters (chain). Pure NumPy; no CasADi, no spec handling."""
from .chain import PARAMS, Body, SerialChain, extract_chain
from .parse import Inertial, Joint, Link, Robot, UrdfError, parse_urdf, rpy_matrix

__all__ = ["parse_urdf", "extract_chain", "Robot", "Link", "Joint", "Inertial", "SerialChain", "Body", "PARAMS",
           "UrdfError", "rpy_matrix"]
