"""``elgen design --recommend``: the certified point of least price (docs/gain-design.md, "The price of a
certificate").

For the constant-gain controller the price of a certificate is the smallest

    F = max(events to consensus / E₀, consensus time / T₀, peak |τ| / P₀)

over certified gains, with E₀, T₀, P₀ those of the spec's own gains (dopri5 over the horizon). The search
varies the graph's weight scale κ (``network.scale``), the offset's scale a (``trigger.omega.scale``), μ
above the LMI certificate's μ_min(κ, a) and β1 = β2 = β at the certificate's β_max(κ, μ, a) (a little
inside it): every point simulated is certified by construction, and its certificate is re-proven in ball
arithmetic. Its steps: a grid over (κ, a) at μ = 1.3 μ_min, then μ at the best (κ, a), then a compass
search in (log κ, log a, log(μ/μ_min − 1)) until the evaluation budget is spent. A torque budget
(``--tau-max`` or ``[agent] tau_max``) excludes the points whose peak |τ_ik| exceeds it.
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import SpecError
from ..spec import Spec

BETA_INSIDE = 1e-3        # β = (1 − BETA_INSIDE) β_max: the certificate a little inside the boundary
MU_FACTOR0 = 1.3          # the grid's μ = MU_FACTOR0 μ_min
KAPPA_GRID = (0.125, 0.25, 0.5, 1.0, 2.0)      # times the spec's scale
OMEGA_GRID = (3e-4, 3e-3, 3e-2)                  # a = w κ² ā (ā: the spec's mean offset scale, or 1)
MU_GRID = (1.1, 1.6, 2.2)
GAMMAS = ("mmatrix", "lmi")                      # the Γ candidates tried (the LMI's with floor 0)


@dataclass
class Reference:
    events: float               # events to consensus (all events when the run does not reach consensus)
    consensus_time: float       # the horizon when not reached
    peak: float                 # max |τ_ik|
    reached: bool
    gains: dict

    def to_dict(self) -> dict:
        return {"events_to_consensus": self.events, "consensus_time": self.consensus_time,
                "peak_input": self.peak, "reached_consensus": self.reached, "gains": self.gains}


@dataclass
class Candidate:
    kappa: float
    omega_scale: float
    mu_factor: float
    mu: float = math.nan
    beta: float = math.nan
    mu_min: float = math.nan
    gamma: str = ""
    certified: bool = False
    standing: str = "not certified"
    failing: list = field(default_factory=list)
    binding: list = field(default_factory=list)
    events: float | None = None
    consensus_time: float | None = None
    peak: float | None = None
    peak_per_joint: list | None = None
    status: str = ""
    price: float = math.inf
    ratios: dict = field(default_factory=dict)
    over_budget: bool = False
    certificate: object = None

    def gains(self) -> dict:
        return {"network.scale": self.kappa, "controller.mu": self.mu, "trigger.beta1": self.beta,
                "trigger.beta2": self.beta, "trigger.omega.scale": self.omega_scale}

    def to_dict(self) -> dict:
        return {"gains": self.gains(), "mu_min": self.mu_min, "mu_over_mu_min": self.mu_factor, "gamma": self.gamma,
                "certified": self.certified, "standing": self.standing, "failing": self.failing,
                "binding": self.binding, "events_to_consensus": self.events, "consensus_time": self.consensus_time,
                "peak_input": self.peak, "peak_input_per_joint": self.peak_per_joint, "status": self.status,
                "price": self.price, "ratios": self.ratios, "over_budget": self.over_budget}


def reference_run(spec: Spec, horizon: float, build) -> Reference:
    from ..sim import simulate
    res = simulate(spec, method="dopri5", t_end=horizon, build=build)
    s = res.summary
    tc = s.get("consensus_time")
    reached = tc is not None and s["status"] == "ok"
    events = s["events_to_consensus"] if reached else s["events"]["total"]
    g = {"network.scale": spec.network.scale, "controller.mu": spec.controller.mu}
    return Reference(events=float(max(events, 1)), consensus_time=float(tc if reached else horizon),
                     peak=float(s["peak_input"]["max"]), reached=reached, gains=g)


def price_of(c: Candidate, ref: Reference) -> None:
    if c.status != "ok" or c.events is None or c.consensus_time is None:
        c.price, c.ratios = math.inf, {}
        return
    r = {"events": c.events / ref.events, "time": c.consensus_time / ref.consensus_time, "torque": c.peak / ref.peak}
    c.ratios = r
    c.price = max(r.values())


class CertifiedSearch:
    """The design context (bounds, Γ candidates), one LMI solver per (κ, a, Γ), and the evaluations."""

    def __init__(self, spec: Spec, *, horizon: float, tau_max=None, bounds: dict | None = None,
                 bound_sources: dict | None = None, say=None, certifier: str = "lmi"):
        from ..codegen import codegen
        from ..design.inputs import gather_inputs, trigger_omega_scale
        self.spec = spec.with_overrides({"network.scale": 1.0}) if spec.network.scale != 1.0 else spec
        self.kappa0 = float(spec.network.scale)
        self.horizon = float(horizon)
        self.tau_max = None if tau_max is None else np.broadcast_to(np.asarray(tau_max, float), (spec.dof,))
        self.say = say or (lambda m: None)
        self.certifier = certifier
        self.inputs = gather_inputs(self.spec, bounds)
        if bound_sources:
            self.inputs.sources.update({k: v for k, v in bound_sources.items() if k in self.inputs.sources})
        from ..design.constant_gain import unproven_inputs
        self.unproven = unproven_inputs(self.inputs)
        tr = self.spec.trigger
        self.state_terms = tr.kind in ("mixed", "state")
        self.offset = tr.kind in ("mixed", "time")
        om = trigger_omega_scale(self.spec)
        self.abar = float(np.mean(om)) if np.any(om > 0) else 1.0
        self.build = codegen(self.spec)
        self._solvers: dict = {}
        self._mu_min: dict = {}
        self.evaluations: list[Candidate] = []

    # -- the certificate --------------------------------------------------------------------------
    def _context(self, kappa: float, a: float, gamma: str):
        key = (round(math.log(kappa), 9), round(math.log(a), 9) if a > 0 else None, gamma)
        if key not in self._solvers:
            from ..design.constant_gain import chain_data, chain_data_balls, make_solver
            from ..design.gamma import gamma_data, gamma_lmi
            from ..design.lmi import lmi_data
            over = {"network.scale": kappa}
            if self.offset:
                over["trigger.omega.scale"] = a
            spec = self.spec.with_overrides(over)
            net = spec.network
            choice = net.gamma_mmatrix() if gamma == "mmatrix" else gamma_lmi(net.L22, 0.0)
            if choice is None:
                self._solvers[key] = None
                return None
            g = gamma_data(net, choice, None if gamma == "mmatrix" else 0.0)
            inputs = self.inputs
            if self.offset:                             # ω̄(0) of the chain's data: (Σ a_i)^½
                import dataclasses
                inputs = dataclasses.replace(inputs, omega_bar0=math.sqrt(spec.n * a))
            opt = spec.design_options
            solver = make_solver(self.certifier, chain_data(inputs, g), opt.rho3,
                                 lmi=lmi_data(spec, inputs, g, "ball") if self.certifier == "lmi" else None,
                                 weights=opt.lmi_weights)
            solver.balls = chain_data_balls(spec, inputs, g)
            self._solvers[key] = solver
        return self._solvers[key]

    def mu_min(self, kappa: float, a: float) -> tuple[float, str]:
        """The LMI certificate's μ_min at β = 0 over the Γ candidates: (μ_min, the Γ giving it)."""
        key = (kappa, a)
        if key not in self._mu_min:
            best = (math.inf, "")
            for gm in GAMMAS:
                s = self._context(kappa, a, gm)
                if s is None:
                    continue
                r = s.mu_min(0.0, 0.0, tol=1e-4) if self.certifier == "lmi" else s.mu_min(0.0, 0.0)
                if r.found and r.value < best[0]:
                    best = (r.value, gm)
            self._mu_min[key] = best
        return self._mu_min[key]

    # -- one point ------------------------------------------------------------------------------------
    def evaluate(self, kappa: float, w: float, f: float) -> Candidate:
        a = w * kappa**2 * self.abar if self.offset else 0.0
        c = Candidate(kappa=float(kappa), omega_scale=float(a), mu_factor=float(f))
        mm, gm = self.mu_min(kappa, a)
        c.mu_min, c.gamma = mm, gm
        if not math.isfinite(mm):
            c.status, c.failing = "not certified", ["no mu is certified at this scale and offset"]
            return self._keep(c)
        solver = self._context(kappa, a, gm)
        c.mu = float(f * mm)
        if self.state_terms:
            b = solver.beta_max(c.mu, "beta_eq")
            beta = b.value * (1 - BETA_INSIDE) if b.found else 0.0
            choices = b.choices
        else:
            beta, choices = 0.0, None
        c.beta = float(beta)
        gains = (c.mu, c.beta, c.beta)
        from ..design.constant_gain import certificate
        ch, m = solver.best_choices(gains, choices=choices)
        cert = certificate(solver, gains, ch, margin=BETA_INSIDE, unproven=self.unproven)
        c.certificate = cert
        c.certified = cert.holds
        c.standing = cert.standing
        c.failing = cert.failing
        if self.state_terms and c.certified:
            past = certificate(solver, (c.mu, beta * (1 + 3 * BETA_INSIDE), beta * (1 + 3 * BETA_INSIDE)), ch)
            c.binding = past.failing or ["(beta's search bound)"]
        if not c.certified:
            c.status = "not certified"
            return self._keep(c)
        self._simulate(c)
        return self._keep(c)

    def _simulate(self, c: Candidate) -> None:
        from ..sim import simulate
        over = {k: v for k, v in c.gains().items() if self.offset or k != "trigger.omega.scale"}
        if not self.state_terms:
            over.pop("trigger.beta1", None)
            over.pop("trigger.beta2", None)
        try:
            res = simulate(self.spec, method="dopri5", t_end=self.horizon, overrides=over, build=self.build)
        except SpecError as exc:
            c.status = f"invalid: {exc}"
            return
        s = res.summary
        c.status = s["status"]
        tc = s.get("consensus_time")
        c.consensus_time = tc
        c.events = s.get("events_to_consensus") if tc is not None else None
        c.peak = float(s["peak_input"]["max"])
        c.peak_per_joint = list(s["peak_input"]["per_joint"])
        if self.tau_max is not None:
            c.over_budget = bool(np.any(np.asarray(c.peak_per_joint) > self.tau_max))

    def _keep(self, c: Candidate) -> Candidate:
        self.evaluations.append(c)
        return c


@dataclass
class Recommendation:
    spec: str
    reference: Reference
    best: Candidate | None
    evaluations: list
    horizon: float
    tau_max: list | None
    unproven: tuple
    wall_time_s: float
    notes: list = field(default_factory=list)
    certifier: str = "lmi"

    @property
    def found(self) -> bool:
        return self.best is not None

    def command(self, spec_path: str) -> str:
        b = self.best
        sets = " ".join(f"--set {k}={v:.6g}" for k, v in b.gains().items())
        return f"elgen simulate {spec_path} --method dopri5 --t-end {self.horizon:g} {sets}"

    def to_dict(self, spec_path: str = "SPEC") -> dict:
        b = self.best
        rec = None
        if b is not None:
            rec = {"gains": b.gains(), "standing": b.standing, "certifier": self.certifier,
                   "events_to_consensus": b.events, "consensus_time": b.consensus_time, "peak_input": b.peak,
                   "peak_input_per_joint": b.peak_per_joint, "price": b.price, "ratios": b.ratios,
                   "binding": b.binding, "mu_min": b.mu_min, "gamma": b.gamma, "command": self.command(spec_path),
                   "certificate": b.certificate.to_dict() if b.certificate is not None else None}
        return {"spec": self.spec, "recommended": rec, "reference": self.reference.to_dict(),
                "horizon": self.horizon, "tau_max": self.tau_max, "unproven": list(self.unproven),
                "evaluations": [c.to_dict() for c in self.evaluations], "wall_time_s": self.wall_time_s,
                "notes": list(self.notes), "closest": None if b is not None else _closest(self.evaluations)}


def _eligible(c: Candidate) -> bool:
    return c.certified and c.status == "ok" and math.isfinite(c.price) and not c.over_budget


def _closest(evals: list) -> dict | None:
    """When nothing is eligible: the certified run of least price (over the torque budget, or not reaching
    consensus), else the point whose certificate failed, with its failing rows."""
    ran = [c for c in evals if c.certified]
    if ran:
        c = min(ran, key=lambda c: (c.price, c.peak or math.inf))
        why = ("peak |tau| over the budget" if c.over_budget else "no consensus within the horizon"
               if c.consensus_time is None else c.status)
        return dict(c.to_dict(), why=why)
    if evals:
        c = evals[0]
        return dict(c.to_dict(), why="; ".join(c.failing) or "not certified")
    return None


def recommend(spec: Spec, *, horizon: float = 150.0, tau_max=None, evaluations: int = 40, bounds=None,
              bound_sources=None, progress: bool = False, certifier: str = "lmi") -> Recommendation:
    """The certified point of least price (module docstring)."""
    t0 = time.perf_counter()
    say = (lambda m: print(f"elgen: {m}", file=sys.stderr, flush=True)) if progress else (lambda m: None)
    if tau_max is None and spec.tau_max is not None:
        tau_max = spec.tau_max.max(axis=0)
    search = CertifiedSearch(spec, horizon=horizon, tau_max=tau_max, bounds=bounds, bound_sources=bound_sources,
                             say=say, certifier=certifier)
    say(f"recommend: the spec's own gains over {horizon:g} s (dopri5) as the reference")
    ref = reference_run(search.spec.with_overrides({"network.scale": search.kappa0}), horizon, search.build)
    notes = []
    if not ref.reached:
        notes.append(f"the spec's own gains do not reach consensus within {horizon:g} s: T0 is the horizon and E0 "
                     "all their events")
    budget = max(int(evaluations), 1)

    def run(k, w, f):
        c = search.evaluate(k, w, f)
        price_of(c, ref)
        say(f"recommend {len(search.evaluations)}/{budget}: kappa = {k:.4g}, omega scale = {c.omega_scale:.3g}, "
            f"mu = {c.mu:.4g} ({f:.3g} mu_min), beta = {c.beta:.4g}: "
            + (f"F = {c.price:.3g}" if math.isfinite(c.price) else
               ("no consensus within the horizon" if c.status == "ok" else c.status or "not certified")))
        return c

    def score(c):
        return c.price if _eligible(c) else math.inf

    kappas = [k * search.kappa0 for k in KAPPA_GRID]
    ws = OMEGA_GRID if search.offset else (1.0,)
    grid = [(k, w) for k in kappas for w in ws]
    if len(grid) > budget:                          # a small budget: the grid's middle first
        grid.sort(key=lambda kw: (abs(math.log(kw[0] / (0.5 * search.kappa0))), abs(math.log(kw[1] / ws[len(ws) // 2]))))
        grid = grid[:budget]
    best = None
    for k, w in grid:
        c = run(k, w, MU_FACTOR0)
        if best is None or score(c) < score(best[0]):
            best = (c, (k, w, MU_FACTOR0))
    for f in MU_GRID:
        if len(search.evaluations) >= budget:
            break
        k, w, _ = best[1]
        c = run(k, w, f)
        if score(c) < score(best[0]):
            best = (c, (k, w, f))
    # compass search in (log κ, log w, log(f − 1))
    z = [math.log(best[1][0]), math.log(best[1][1]), math.log(best[1][2] - 1)]
    steps = [math.log(2.0), math.log(3.0) if search.offset else 0.0, 0.5]
    tried = {tuple(round(x, 6) for x in z)}
    while len(search.evaluations) < budget and max(steps) > 0.05:
        improved = False
        for i in range(3):
            if steps[i] <= 0.05:
                continue
            for sgn in (1, -1):
                if len(search.evaluations) >= budget:
                    break
                zz = list(z)
                zz[i] += sgn * steps[i]
                key = tuple(round(x, 6) for x in zz)
                if key in tried:
                    continue
                tried.add(key)
                c = run(math.exp(zz[0]), math.exp(zz[1]), 1 + math.exp(zz[2]))
                if score(c) < score(best[0]):
                    best, z, improved = (c, (math.exp(zz[0]), math.exp(zz[1]), 1 + math.exp(zz[2]))), zz, True
                    break
        if not improved:
            steps = [s / 2 for s in steps]
    chosen = best[0] if _eligible(best[0]) else None
    return Recommendation(spec=spec.name, reference=ref, best=chosen, evaluations=search.evaluations,
                          horizon=float(horizon), tau_max=None if tau_max is None else
                          np.broadcast_to(np.asarray(tau_max, float), (spec.dof,)).tolist(),
                          unproven=search.unproven, wall_time_s=time.perf_counter() - t0, notes=notes,
                          certifier=certifier)
