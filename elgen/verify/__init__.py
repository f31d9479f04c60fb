"""Lyapunov verification: the proofs' claims along trajectories and in state space (``elgen verify``)."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable, Mapping

import casadi as ca
import numpy as np

from ..errors import SpecError
from ..spec import Spec
from .claims import LyapunovSetup, adaptive, constant_gain, variable_gain
from .closed_loop import build_loop
from .report import Row, VerifyReport, plot_checks
from .search import default_box, search_claim, trajectory_box
from .trajectory import check_along, stack_run, vdot_series


def lyapunov_setup(spec: Spec, *, mu_bar: float | None = None) -> LyapunovSetup:
    """The network closed loop of ``spec`` with its Lyapunov function and claims."""
    loop = build_loop(spec)
    if loop.kind == "variable_gain":
        return variable_gain(loop, mu_bar=mu_bar)
    if loop.kind == "adaptive":
        return adaptive(loop)
    from ..design import design
    from ..design.coefficients import p_coefficients
    from ..design.constant_gain import CHAIN_CERTIFIERS
    res = design(spec, certifiers=CHAIN_CERTIFIERS)        # the claims are the paper's V and p (eq. p_uv_def)
    pb = res.p_bound()
    kind = loop.trigger
    scale = np.asarray(pb.omega_scale if pb.omega_scale is not None else np.zeros(loop.n), float)
    rate = np.asarray(pb.omega_rate if pb.omega_rate is not None else np.zeros(loop.n), float)
    b1, b2 = (0.0, 0.0) if kind in ("time", "none") else (pb.beta1, pb.beta2)

    def p_sx(x, y, t):
        ob = 0 if kind in ("state", "none") else ca.sqrt(sum(scale[i] * ca.exp(-rate[i] * t)
                                                            for i in range(len(scale))))
        c = p_coefficients(pb.mu, b1, b2, lambda_min_Q=pb.lambda_min_Q, gamma_max=pb.gamma_max,
                           norm_L22=pb.norm_L22, k_M=pb.k_M, k_C=pb.k_C, omega_bar=ob)
        return c.p(x, y)

    setup = constant_gain(loop, res.gamma.choice.gamma, p_bound=p_sx)
    setup.constants.update(gamma_method=res.gamma.choice.method, k_M=pb.k_M, k_C=pb.k_C)
    return setup


def inapplicable(spec: Spec) -> str | None:
    """Why the claims that rest on the paper's trigger set do not apply to this run (None: they do)."""
    tr, why = spec.trigger, []
    if tr.kind == "dynamic":
        why.append("the dynamic rule lets the errors leave the static trigger set while eta > 0 (its argument "
                   "is V + eta, Girard 2015)")
    elif tr.kind == "custom":
        why.append("a custom rule has no trigger set of the paper")
    if tr.period:
        why.append(f"periodic evaluation (period {tr.period:g} s) checks the trigger only at the sample instants")
    if spec.link is not None and (spec.link.delay_max > 0 or spec.link.loss > 0):
        why.append("the link delays or loses updates, while the proof applies each update at its event")
    se = getattr(spec, "sensing", None)
    if se is not None and se.active:
        why.append("the triggers and holds see noisy or quantised measurements ([sensing]), while the proof "
                   "assumes exact states: the trigger bounds the measured error, not the true one")
    return "; ".join(why) or None


def _outside_saturation(run, samples):
    """The samples outside the intervals in which some follower's input was saturated (the closed loop
    there is not the theorem's), and a note saying what was left out ('' when nothing was)."""
    iv = run.saturated_intervals() if hasattr(run, "saturated_intervals") else []
    if not iv:
        return samples, ""
    from .trajectory import Samples
    t = samples.t
    inside = np.zeros(len(t), bool)
    for _, a, b in iv:
        inside |= (t >= a) & (t < b)
    total = sum(b - a for _, a, b in iv)
    keep = ~inside
    note = (f"outside the theorem: {len(iv)} saturated holds ({total:.4g} agent-seconds); the {int(inside.sum())} "
            f"samples in them are not checked, the integral claims not at all")
    return Samples(t=t[keep], X=samples.X[keep], W=samples.W[keep], events=samples.events), note


def _resolve(target, overrides, method, t_end):
    """(spec for the claims, SimResult or None, run folder or None)."""
    from ..sim import SimResult, simulate
    from ..spec import load_spec
    if isinstance(target, SimResult):
        spec = target.spec()
        return (spec.with_overrides(overrides) if overrides else spec), target, target.folder
    if isinstance(target, Spec):
        spec = target.with_overrides(overrides) if overrides else target
        return spec, simulate(spec, method=method, t_end=t_end), None
    path = Path(target)
    if path.is_dir():
        if not (path / "summary.json").exists():
            raise SpecError(f"'{path}' is not a run folder (no summary.json); give a run folder or a spec file")
        run = SimResult.load(path)
        spec = run.spec()
        return (spec.with_overrides(overrides) if overrides else spec), run, path
    spec = load_spec(path, overrides)
    return spec, simulate(spec, method=method, t_end=t_end), None


def verify(target: Any, *, overrides: Mapping | Iterable[str] | None = None, search: bool = True,
           starts: int = 8, box: str = "auto", seed: int = 0, method: str | None = None,
           t_end: float | None = None, mu_bar: float | None = None, plots: str | Path | None = None) -> VerifyReport:
    """Check the claims of the proof for the spec's controller.

    ``target``: a SimResult, a run folder, a Spec or a spec file (simulated first). ``overrides`` change
    the spec the claims are built from (not the run's data): e.g. a smaller β checks whether the run's
    errors stayed in that trigger's set. ``box``: 'trajectory' (the visited states, widened), 'range'
    (the operating range) or 'auto' (trajectory when there is one). ``plots``: folder for lyapunov.png.
    """
    spec, run, folder = _resolve(target, overrides, method, t_end)
    spec.require("controller", "trigger", "initial")
    setup = lyapunov_setup(spec, mu_bar=mu_bar)
    report = VerifyReport(spec=spec.name, controller=setup.loop.kind, trigger=setup.loop.trigger,
                          constants={k: (v.tolist() if isinstance(v, np.ndarray) else v)
                                     for k, v in setup.constants.items()},
                          run=None if folder is None else str(folder))
    samples = None
    why_not = inapplicable(spec)
    applies = lambda claim: why_not is None or not (claim.needs_trigger or claim.kind in ("trigger", "integral"))
    for claim in setup.claims:
        if not applies(claim):
            report.rows.append(Row(claim.name, claim.title, claim.label, "not applicable", True, float("nan"), None,
                                   True, f"not checked: {why_not}"))
    if run is not None:
        samples = stack_run(setup, run)
        along, sat_note = _outside_saturation(run, samples)
        if sat_note:
            report.rows.append(Row("saturation", "the held inputs were saturated ([simulation] saturate)",
                                   "assm:no_saturation", "trajectory", True, float("nan"), None, True, sat_note,
                                   status="outside the theorem"))
        se = getattr(spec, "sensing", None)
        if se is not None and se.active:
            report.rows.append(Row("sensing", "the controllers measured q, dq with noise or quantisation ([sensing])",
                                   "exact measurements", "trajectory", True, float("nan"), None, True,
                                   "outside the theorem: the claims that rest on the trigger set are not applicable "
                                   "(they assume exact measurements); the others are checked on the true state",
                                   status="outside the theorem"))
        checks = check_along(setup, along) if len(along.t) else []
        if sat_note:
            checks = [c for c in checks if c.claim.kind != "integral"]      # an integral needs every sample
        for c in checks:
            if not applies(c.claim):
                if c.claim.name not in {cl.name for cl in setup.claims}:
                    report.rows.append(Row(c.claim.name, c.claim.title, c.claim.label, "not applicable", True,
                                           float("nan"), None, True, f"not checked: {why_not}"))
                continue
            report.rows.append(Row(c.claim.name, c.claim.title, c.claim.label, "trajectory", c.holds, c.worst,
                                   c.at_time, c.claim.informational, c.note))
        if plots is not None:
            V, Vdot = vdot_series(setup, along)
            report.plots = plot_checks(checks, V, Vdot, along.t, f"{spec.name}: {setup.loop.kind}, "
                                       f"{setup.loop.trigger} trigger", Path(plots))
    if search:
        use_traj = samples is not None and box in ("auto", "trajectory")
        if box == "trajectory" and samples is None:
            raise SpecError("--box trajectory needs a run", key="--box")
        b = (trajectory_box(setup, samples.X, samples.W, float(samples.t[-1])) if use_traj
             else default_box(setup, spec))
        report.box = b.to_dict()
        for k, claim in enumerate(setup.claims):
            if not claim.search or claim.kind == "integral" or not applies(claim):
                continue
            r = search_claim(setup, claim, b, starts=starts, seed=seed + k)
            note = f"{r.solved} of {r.starts} local searches converged"
            report.rows.append(Row(claim.name, claim.title, claim.label, "state space", r.holds,
                                   float(r.margin), r.point if not r.holds else None, claim.informational, note))
    return report


__all__ = ["verify", "VerifyReport", "lyapunov_setup"]
