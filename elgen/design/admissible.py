"""Admissibility of the variable-gain (Theorem theorem_2) and adaptive (Section V) controllers' gains.

Neither theorem bounds its gains: Theorem theorem_2 admits any α, β_i, κ_i, ε_i > 0 (μ_i(0) >= 0) on an
undirected follower graph with a directed spanning tree from the leader and g = 0; the adaptive
controller needs 0 < γ_i < 1, K_i > 0, Λ_i > 0, σ_i, κ_i > 0, α > 0 and a spanning tree.
"""
from __future__ import annotations

import numpy as np

from ..spec import Spec
from .result import AdmissibilityDesign, InequalityRow


def _min_row(name: str, label: str, values, bound: float, sense: str, what: str) -> InequalityRow:
    values = np.atleast_1d(np.asarray(values, float))
    worst = float(values.min() if sense in (">", ">=") else values.max())
    i = int(np.argmin(values) if sense in (">", ">=") else np.argmax(values))
    detail = f"{what}; worst follower {i + 1}" if values.size > 1 else what
    return InequalityRow(name, label, worst, bound, sense, detail)


def _graph_rows(spec: Spec, need_undirected: bool, label: str) -> list[InequalityRow]:
    net = spec.network
    rows = [InequalityRow("directed spanning tree rooted at the leader", "lem:lem5",
                          float(net.n - len(net.unreachable_from_leader())), float(net.n), ">=",
                          "followers reached from the leader")]
    if need_undirected:
        bad = net.follower_asymmetry()
        rows.append(InequalityRow("follower graph undirected", label, 0.0 if bad is None else 1.0, 0.0, "<=",
                                  "symmetric" if bad is None else
                                  f"a_{bad[0]}{bad[1]} = {bad[2]:g} but a_{bad[1]}{bad[0]} = {bad[3]:g}"))
    return rows


def _kg(spec: Spec, bounds: dict | None) -> float:
    if bounds is not None and bounds.get("k_g") is not None:
        return float(getattr(bounds["k_g"], "value", bounds["k_g"]))
    from ..model.properties import estimate_bounds
    return max(float(estimate_bounds(spec.group_model(g))["k_g"].value) for g in spec.groups)   # every group


def design_variable_gain(spec: Spec, bounds: dict | None = None) -> AdmissibilityDesign:
    c, t = spec.controller, spec.trigger
    rows = _graph_rows(spec, True, "theorem_2")
    rows.append(InequalityRow("g(q) = 0", "assm:no_gravity", _kg(spec, bounds), 0.0, "<=", "k_g from P5"))
    rows.append(_min_row("alpha > 0", "eq:control_gain", c.alpha, 0.0, ">", "gain adaptation rate"))
    rows.append(_min_row("mu_i(0) >= 0", "eq:control_gain", c.mu0, 0.0, ">=", "initial gains"))
    gains = {"alpha": c.alpha, "mu0": c.mu0.tolist()}
    if t is not None:
        if t.beta is not None:
            rows.append(_min_row("beta_i > 0", "eq:trigger_function_1", t.beta, 0.0, ">", "any positive value"))
            gains["beta"] = t.beta.tolist()
        if t.omega_scale is not None:
            rows.append(_min_row("kappa_i > 0", "eq:trigger_function_1", t.omega_scale, 0.0, ">", "omega scale"))
            rows.append(_min_row("epsilon_i > 0", "eq:trigger_function_1", t.omega_rate, 0.0, ">", "omega rate"))
            gains["kappa"], gains["epsilon"] = t.omega_scale.tolist(), t.omega_rate.tolist()
    notes = [] if t is not None else ["no [trigger]: only the controller's gains and the graph are checked"]
    return AdmissibilityDesign(spec=spec.name, controller="variable_gain", rows=rows, gains=gains,
                               admissible="any alpha, beta_i, kappa_i, epsilon_i > 0 (Theorem theorem_2)",
                               notes=notes)


def design_adaptive(spec: Spec) -> AdmissibilityDesign:
    c, t = spec.controller, spec.trigger
    rows = _graph_rows(spec, False, "")
    rows.append(_min_row("alpha > 0", "eq:r3", c.alpha, 0.0, ">", "reference-velocity gain"))
    lamK = np.linalg.eigvalsh(c.K)[:, 0]
    rows.append(_min_row("K_i > 0", "eq:r9", lamK, 0.0, ">", "smallest eigenvalue of K_i"))
    lamL = np.concatenate([np.linalg.eigvalsh(spec.Lambda_of(g))[:, 0] for g in spec.groups])   # per group: r differs
    rows.append(_min_row("Lambda_i > 0", "eq:r17", lamL, 0.0, ">", "smallest eigenvalue of Lambda_i"))
    gains = {"alpha": c.alpha, "lambda_min_K": lamK.tolist(), "lambda_min_Lambda": lamL.tolist()}
    if t is not None:
        if t.gamma is not None:
            rows.append(_min_row("gamma_i > 0", "eq:trigger_function_3", t.gamma, 0.0, ">", "0 < gamma_i < 1"))
            rows.append(_min_row("gamma_i < 1", "eq:trigger_function_3", t.gamma, 1.0, "<", "0 < gamma_i < 1"))
            gains["gamma"] = t.gamma.tolist()
        if t.omega_scale is not None:
            rows.append(_min_row("sigma_i > 0", "eq:trigger_function_3", t.omega_scale, 0.0, ">", "omega scale"))
            rows.append(_min_row("kappa_i > 0", "eq:trigger_function_3", t.omega_rate, 0.0, ">", "omega rate"))
            gains["sigma"], gains["kappa"] = t.omega_scale.tolist(), t.omega_rate.tolist()
    notes = [] if t is not None else ["no [trigger]: only the controller's gains and the graph are checked"]
    return AdmissibilityDesign(spec=spec.name, controller="adaptive", rows=rows, gains=gains,
                               admissible="any 0 < gamma_i < 1, K_i > 0, Lambda_i > 0, sigma_i, kappa_i > 0 "
                                          "(Section V)", notes=notes)
