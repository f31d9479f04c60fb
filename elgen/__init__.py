"""elgen: event-triggered leader-follower consensus of networked Euler-Lagrange agents.

Public API (docs/reference/python.md; `make docs` renders it)::

    spec = elgen.load_spec("specs/paper/sim2_directed.toml")
    report = elgen.check(spec)
    build = elgen.codegen(spec)                  # compiled library (cached by content hash)
    res = elgen.simulate(spec, method="rk4")     # SimResult; res.save("run_dir")
    df = elgen.sweep(spec, vary=["trigger.beta1=0.1:0.6:6"], out="sweep_dir")   # pandas DataFrame
    t = elgen.tune(spec, vary=["controller.mu=1:100"], horizon=150, out="tune_dir")   # front, recommendation
    c = elgen.controller(spec, agent=1)          # one follower's compiled controller: c.step(t, q, dq, sq, sv)
    fmu = elgen.export_fmu(spec, "controller")   # FMI 2.0 co-simulation FMU (or "network")
    res = elgen.cosim(spec, plant="mujoco")      # the URDF followers in MuJoCo under elgen's controller
"""
import sys
import types

from ._version import __version__

# Where each public name lives. Attributes load on first use (PEP 562), so ``import elgen`` and the
# ``elgen`` command stay fast: SymPy, CasADi, SciPy, cvxpy, Dask, pandas and matplotlib load only when a
# name that needs them is used.
_LAZY = {
    "CheckReport": "check", "check": "check",
    "Build": "codegen", "codegen": "codegen",
    "design": "design",
    "BuildError": "errors", "ElgenError": "errors", "RunError": "errors", "SpecError": "errors",
    "AgentModel": "model",
    "Network": "network",
    "SimResult": "sim", "simulate": "sim",
    "Spec": "spec", "load_spec": "spec", "spec_from_dict": "spec",
    "Controller": "cosim", "ControllerError": "cosim", "controller": "cosim", "controllers": "cosim",
    "export_fmu": "fmu",
    "VerifyReport": "verify", "verify": "verify",
}
_SUBMODULES = ("sweep", "cosim", "tune")   # callable packages: elgen.sweep(spec, ...), elgen.cosim(spec, plant=...),
#                                           elgen.tune(spec, vary=[...], out=...)
# Public functions named like the module they live in: importing that module (``import elgen.codegen.build``)
# makes Python bind the module to the package's attribute; the function keeps the name (see _Package).
_SHADOWED = ("check", "codegen", "design", "verify")


def __getattr__(name: str):
    import importlib
    if name in _SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    where = _LAZY.get(name)
    if where is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{where}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))


class _Package(types.ModuleType):
    """``elgen`` itself: the import system's binding of a submodule of a shadowed name (``elgen.codegen`` after
    ``import elgen.codegen.cache``) is dropped, so the name stays the public function (resolved by
    ``__getattr__`` on first use), as an eager ``from .codegen import codegen`` would have left it."""

    def __setattr__(self, name, value):
        if name in _SHADOWED and isinstance(value, types.ModuleType) and value.__name__ == f"{__name__}.{name}":
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package


__all__ = ["__version__", "load_spec", "spec_from_dict", "Spec", "check", "CheckReport", "design", "AgentModel",
           "Network", "SpecError", "ElgenError", "BuildError", "RunError", "codegen", "Build", "simulate",
           "SimResult", "sweep", "verify", "VerifyReport", "controller", "controllers", "Controller", "ControllerError",
           "cosim", "export_fmu", "tune"]
