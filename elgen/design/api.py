"""``elgen.design(spec)``: dispatch on the controller kind; options come from the spec's [design]."""
from __future__ import annotations

from ..spec import Spec
from .admissible import design_adaptive, design_variable_gain
from .constant_gain import design_constant_gain


def design(spec: Spec, *, gamma: str | None = None, optimize: bool | None = None, rho3: str | None = None,
           bounds: dict | None = None):
    """Gains certified by the paper's theorems for this spec (ConstantGainDesign or AdmissibilityDesign).

    gamma: 'auto' | 'mmatrix' | 'lmi' (constant gain; default [design] gamma or 'auto');
    optimize: optimise the free choices (default [design] optimize or True);
    rho3: 'sharp' | 'paper' lower bound of V in ‖v‖; bounds: k_m, k_M, k_C, k_g overriding the estimates.
    Raises SpecError (naming the key) for specs the design cannot use.
    """
    if spec.controller is None:
        raise spec.sources.error("controller", "elgen design needs a [controller] table (kind = constant_gain, "
                                 "variable_gain or adaptive, with its gains)")
    kind = spec.controller.kind
    if kind != "constant_gain":
        extra = [k for k in spec.design_options.given] + (["gamma"] if gamma is not None else []) + \
            (["rho3"] if rho3 is not None else [])
        if extra:
            raise spec.sources.error(f"design.{extra[0]}", f"applies only to controller.kind = 'constant_gain' "
                                     f"(this spec's controller is '{kind}')")
    if kind == "constant_gain":
        return design_constant_gain(spec, gamma=gamma, optimize=optimize, rho3=rho3, bounds=bounds)
    if kind == "variable_gain":
        return design_variable_gain(spec, bounds)
    return design_adaptive(spec)
