"""Result objects of ``elgen.design``: inequality rows, certificates, and the per-controller reports."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .coefficients import PCoefficients, omega_bar, p_coefficients

SENSES = (">", ">=", "<", "<=")


@dataclass(frozen=True)
class InequalityRow:
    name: str
    label: str          # the paper's equation / lemma label
    value: float
    bound: float
    sense: str          # value <sense> bound must hold
    detail: str = ""
    validated: bool | None = None   # the row evaluated in ball arithmetic (elgen.proof): True = proven

    @property
    def holds(self) -> bool:
        """Proven by the validated evaluation when there is one, else the floating-point comparison."""
        if self.validated is not None:
            return self.validated
        v, b = self.value, self.bound
        if any(isinstance(x, float) and math.isnan(x) for x in (v, b)):
            return False
        return {">": v > b, ">=": v >= b, "<": v < b, "<=": v <= b}[self.sense]

    @property
    def margin(self) -> float:
        """Relative margin: > 0 where the row holds with room (value − bound over |bound|, sign by sense)."""
        v, b = float(self.value), float(self.bound)
        if math.isnan(v) or math.isnan(b):
            return math.nan
        diff = v - b if self.sense in (">", ">=") else b - v
        if math.isinf(b) or math.isinf(v):
            return -math.inf if diff < 0 else math.inf
        return diff / abs(b) if b != 0 else diff

    def to_dict(self) -> dict:
        return {"name": self.name, "label": self.label, "value": self.value, "bound": self.bound,
                "sense": self.sense, "margin": self.margin, "holds": self.holds, "validated": self.validated,
                "detail": self.detail}


CERTIFIER_NAMES = {"corollary2": "Corollary 2 (cor:bounded_pd_function_2)",
                   "direct": "direct criterion (p > 0 on S minus T)",
                   "lmi": "LMI certificate (S-procedure on the graph, free V weights)"}
CHAIN_CHOICES = ("split", "theta_x", "theta_y")


@dataclass
class Certificate:
    """The chain evaluated at gains (μ, β1, β2) and free choices; ``holds`` when every row holds (proven
    by validated arithmetic). ``certifier``: which argument certifies Part 2 (corollary2 | direct);
    ``margin``: the relative safety margin of the gains from the search's boundary (0 for given gains);
    ``unproven``: the inputs that are estimates or declared rather than proven."""

    gains: tuple
    choices: tuple
    quantities: dict
    rows: list
    certifier: str = "corollary2"
    margin: float = 0.0
    unproven: tuple = ()
    proof_detail: str = ""
    choice_names: tuple = CHAIN_CHOICES
    data: dict | None = None        # the certificate as data: every input and free choice (re-checkable)

    @property
    def holds(self) -> bool:
        return all(r.holds for r in self.rows)

    @property
    def failing(self) -> list[str]:
        return [r.name for r in self.rows if not r.holds]

    @property
    def standing(self) -> str:
        """proven (inputs proven, every row proven) | conditional (rows proven, some input an estimate or
        declared) | not certified (a row fails)."""
        if not self.holds:
            return "not certified"
        return "conditional" if self.unproven else "proven"

    def to_dict(self) -> dict:
        mu, b1, b2 = self.gains
        choices = dict(zip(self.choice_names, self.choices))
        if self.certifier == "direct":
            choices["split"] = None
        return {"gains": {"mu": mu, "beta1": b1, "beta2": b2}, "choices": choices, "data": self.data,
                "certifier": self.certifier, "safety_margin": self.margin, "standing": self.standing,
                "unproven": list(self.unproven), "proof_detail": self.proof_detail,
                "quantities": dict(self.quantities), "inequalities": [r.to_dict() for r in self.rows],
                "holds": self.holds}


@dataclass(frozen=True)
class PBound:
    """eq. p_uv_def for given gains and data, as a function of time: for checks along trajectories."""

    mu: float
    beta1: float
    beta2: float
    lambda_min_Q: float
    gamma_max: float
    norm_L22: float
    k_M: float
    k_C: float
    omega_scale: np.ndarray
    omega_rate: np.ndarray

    def coefficients(self, t=0.0) -> PCoefficients:
        ob = omega_bar(t, self.omega_scale, self.omega_rate)
        return p_coefficients(self.mu, self.beta1, self.beta2, lambda_min_Q=self.lambda_min_Q,
                              gamma_max=self.gamma_max, norm_L22=self.norm_L22, k_M=self.k_M, k_C=self.k_C,
                              omega_bar=ob)

    def p(self, x, y, t=0.0):
        return self.coefficients(t).p(np.asarray(x, float), np.asarray(y, float))

    def vdot_bound(self, x, y, t=0.0):
        """−μ⁻¹ p(‖u‖, ‖v‖) at time t: V̇ never exceeds it while the trigger holds e in its set."""
        return -self.p(x, y, t) / self.mu


@dataclass
class ConstantGainDesign:
    """``elgen design`` for the constant-gain controller (Theorem theorem:directed_main_MI, Appendix B)."""

    spec: str
    inputs: object                 # DesignInputs
    gamma: object                  # GammaData (selected)
    gamma_method: str              # the option: auto | mmatrix | lmi
    gamma_comparison: list
    rho3: str
    optimized: bool
    mu_min: float
    mu_min_certificate: Certificate | None
    mu6_spec_betas: float          # μ*_6: the smallest certified μ at the spec's β1, β2
    mu_min_default_choices: float
    default_choices: tuple
    at_mu: float
    beta1_max: float
    beta2_max: float
    beta_equal_max: float
    beta_certificates: dict
    spec_certificate: Certificate
    model_rows: list
    as_printed: dict
    omega_scale: np.ndarray
    omega_rate: np.ndarray
    notes: list = field(default_factory=list)
    controller: str = "constant_gain"
    certifiers: dict = field(default_factory=dict)    # certifier -> its own mu_min, beta bounds, mu6
    unproven: tuple = ()                              # inputs that are estimates or declared
    safety_margin: float = 0.0
    data_balls: dict = field(default_factory=dict)    # the chain's data as validated balls
    solvers: dict = field(default_factory=dict)       # certifier -> its solver at the selected Gamma
    judge: object = None                              # the rule judging gains with those solvers (the solver
    #                                                   module's gains_verdict; the result types import no solver)
    proof_price: dict | None = None                   # with proven bounds (elgen design --prove): what their gaps cost

    @property
    def standing(self) -> str:
        """Of the μ_min certificate (each β certificate states its own): proven | conditional | not certified."""
        c = self.mu_min_certificate
        if c is None or not c.holds:
            return "not certified"
        return "conditional" if self.unproven else "proven"

    @property
    def rows(self) -> list:
        return self.model_rows + self.spec_certificate.rows

    @property
    def certified(self) -> bool:
        return all(r.holds for r in self.rows)

    def verdict(self, mu: float, beta1: float, beta2: float) -> Certificate:
        """The verdict on other gains with this design's Γ, data and free-choice search: the certificate
        ``elgen design`` reports for the spec's gains (``spec_certificate``) when the spec has these gains
        and otherwise the same content (the gains enter neither the data nor the choice of Γ)."""
        cert, _ = self.judge(self.solvers, (mu, beta1, beta2), default_choices=self.default_choices,
                                optimize=self.optimized, unproven=self.unproven)
        return cert

    def certified_with(self, cert: Certificate) -> bool:
        """``certified`` for gains judged by ``cert`` (the model rows Q > 0, g = 0 and every row of cert)."""
        return all(r.holds for r in self.model_rows) and cert.holds

    def p_bound(self, mu: float | None = None, beta1: float | None = None, beta2: float | None = None) -> PBound:
        """The repaired eq. p_uv_def with this design's Γ and data (default: the spec's gains)."""
        inp = self.inputs
        return PBound(mu=inp.mu if mu is None else mu, beta1=inp.beta1 if beta1 is None else beta1,
                      beta2=inp.beta2 if beta2 is None else beta2, lambda_min_Q=self.gamma.lambda_min_Q,
                      gamma_max=self.gamma.gamma_max, norm_L22=self.gamma.norm_L22, k_M=inp.k_M + inp.delta,
                      k_C=inp.k_C, omega_scale=self.omega_scale, omega_rate=self.omega_rate)

    def to_dict(self) -> dict:
        inp = self.inputs
        inputs = inp.to_dict()
        inputs["gamma"] = self.gamma.choice.gamma.tolist()
        spec_cert = self.spec_certificate
        return {
            "controller": self.controller,
            "spec": self.spec,
            "inputs": inputs,
            "network": self.gamma.to_dict(),
            "gamma_method": self.gamma_method,
            "gamma_comparison": self.gamma_comparison,
            "rho3": self.rho3,
            "optimized": self.optimized,
            "certified": {
                "mu_min": self.mu_min, "at_mu": self.at_mu, "beta1_max": self.beta1_max,
                "beta2_max": self.beta2_max, "beta_equal_max": self.beta_equal_max,
                "mu6_spec_betas": self.mu6_spec_betas,
                "mu_min_default_choices": self.mu_min_default_choices,
                "default_choices": dict(zip(("split", "theta_x", "theta_y"), self.default_choices)),
                "at_mu_min": self.mu_min_certificate.to_dict() if self.mu_min_certificate else None,
                "beta_certificates": {k: (v.to_dict() if v else None) for k, v in self.beta_certificates.items()},
            },
            "spec_gains": {"mu": inp.mu, "beta1": inp.beta1, "beta2": inp.beta2, "certified": self.certified,
                           "mu_over_mu_min": inp.mu / self.mu_min if self.mu_min > 0 else math.nan,
                           "failing": [r.name for r in self.rows if not r.holds],
                           "choices": dict(zip(("split", "theta_x", "theta_y"), spec_cert.choices)),
                           "quantities": dict(spec_cert.quantities)},
            "inequalities": [r.to_dict() for r in self.rows],
            "certificate": {"standing": self.standing, "unproven": list(self.unproven),
                            "safety_margin": self.safety_margin,
                            "mu_min_certifier": self.mu_min_certificate.certifier if self.mu_min_certificate else None,
                            "beta_certifiers": {k: (v.certifier if v else None) for k, v in
                                                self.beta_certificates.items()},
                            "spec_gains_certifier": spec_cert.certifier, "spec_gains_standing": spec_cert.standing,
                            "by_certifier": self.certifiers},
            "proof_price": self.proof_price,
            "as_printed": self.as_printed,
            "notes": list(self.notes),
        }


@dataclass
class AdmissibilityDesign:
    """``elgen design`` for the variable-gain (Theorem theorem_2) and adaptive (Section V) controllers:
    the theorems admit any gains with the stated signs, so the report checks those and the graph."""

    spec: str
    controller: str
    rows: list
    gains: dict
    admissible: str
    notes: list = field(default_factory=list)

    @property
    def certified(self) -> bool:
        return all(r.holds for r in self.rows)

    def to_dict(self) -> dict:
        return {"controller": self.controller, "spec": self.spec, "admissible": self.admissible,
                "spec_gains": dict(self.gains, certified=self.certified),
                "inequalities": [r.to_dict() for r in self.rows], "notes": list(self.notes)}
