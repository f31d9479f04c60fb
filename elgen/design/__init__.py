"""Gain design from the paper's inequalities (Theorem theorem:directed_main_MI, Appendix B, repaired;
Theorem theorem_2 and Section V admissibility). See docs/gain-design.md.

    result = elgen.design(spec)          # ConstantGainDesign | AdmissibilityDesign
    result.mu_min, result.beta1_max, result.certified, result.to_dict()
    pb = result.p_bound()                # repaired eq. p_uv_def: pb.vdot_bound(‖u‖, ‖v‖, t)
"""
from .api import design
from .chain import Chain, chain_quantities
from .coefficients import PCoefficients, omega_bar, p_coefficients
from .gamma import GammaData, gamma_lmi
from .lemmas import corollary_bounds, exact_b_threshold, g_value, h_value, lemma_b_bound
from .lyapunov import lyapunov_V, lyapunov_Vdot
from .result import AdmissibilityDesign, Certificate, ConstantGainDesign, InequalityRow, PBound

__all__ = ["design", "Chain", "chain_quantities", "PCoefficients", "p_coefficients", "omega_bar", "GammaData",
           "gamma_lmi", "corollary_bounds", "exact_b_threshold", "g_value", "h_value", "lemma_b_bound",
           "lyapunov_V", "lyapunov_Vdot", "AdmissibilityDesign", "Certificate", "ConstantGainDesign",
           "InequalityRow", "PBound"]
