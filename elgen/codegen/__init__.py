"""Code generation: CasADi C for one agent + the hand-written C driver, compiled into a cached library."""
from .build import Build, codegen, root_folder
from .compiler import Compiler, find_compiler

__all__ = ["Build", "codegen", "root_folder", "Compiler", "find_compiler"]
