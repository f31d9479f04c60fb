"""The FMI variables of an elgen FMU and how they feed the runtime vectors (par, k, xc0) of the library.

Names follow the spec's keys: gains ``mu``, ``alpha``, ``beta``, ``beta1``, ``beta2``, ``gamma``,
``omega_scale``, ``omega_rate``, ``K[a,b]``, ``Lambda[a,b]`` (or ``K[a]``, ``Lambda[a]`` when every
follower's matrix is diagonal), the model parameters by their names (``m1``, ``d2``, ...), the initial
controller states ``mu0`` / ``theta_hat0[j]``. In the network FMU a per-follower quantity gets the
follower index first (``beta1[3]``, ``m2[3]``, ``K[3,1,1]``); the network-wide gains (μ, α) are scalars. The
network's Co-Simulation FMU adds ``max_internal_steps``; its Model Exchange form adds the controller and trigger
states as locals (``mu[i]``, ``theta_hat[i,j]``, ``eta[i]``) and one derivative per continuous state
(``der(q[i,k])``, ...). Every parameter carries its valid set: the spec loader's rule for the key it comes from.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..control.inputs import fleet_inputs, laws_for_spec

# per controller: gain index -> (FMI name, spec attribute that must be set for the variable to exist,
#                                network-wide?, description); _VALID: the spec loader's rule for each FMI name
_SIMPLE = {
    "constant_gain": {
        "mu": ("mu", None, True, "μ: damping gain of the constant-gain controller (eq. agent_control_law_direct)"),
        "beta1": ("beta1", "beta1", False, "β1: trigger weight of ‖s_q‖ (eq. agent_trigger_direct)"),
        "beta2": ("beta2", "beta2", False, "β2: trigger weight of ‖s_v‖ (eq. agent_trigger_direct)"),
        "a": ("omega_scale", "omega_scale", False, "a_i of the trigger offset ω_i(t) = a_i exp(−κ_i t)"),
        "kappa": ("omega_rate", "omega_rate", False, "κ_i of the trigger offset ω_i(t) = a_i exp(−κ_i t)"),
    },
    "variable_gain": {
        "alpha": ("alpha", None, True, "α: adaptation rate of μ_i, μ̇_i = α‖q̇_i‖² (eq. control_gain)"),
        "beta": ("beta", "beta", False, "β_i: trigger weight of ‖q̇_i‖² (eq. trigger_function_1)"),
        "kappa": ("omega_scale", "omega_scale", False, "κ_i of the trigger offset κ_i exp(−ε_i t)"),
        "eps": ("omega_rate", "omega_rate", False, "ε_i of the trigger offset κ_i exp(−ε_i t)"),
    },
    "adaptive": {
        "alpha": ("alpha", None, True, "α: reference velocity gain, q̇_r = −α Σ a_ij (q_i − q_j) (eq. r3)"),
        "gamma": ("gamma", "gamma", False, "γ_i of the trigger (eq. trigger_function_3)"),
        "sigma": ("omega_scale", "omega_scale", False, "σ_i of ω_i(t) = σ_i sqrt(λmin(K_i)) exp(−κ_i t)"),
        "kappa": ("omega_rate", "omega_rate", False, "κ_i of ω_i(t) = σ_i sqrt(λmin(K_i)) exp(−κ_i t)"),
    },
}


# valid sets (codes of elgen_fmu_model.h) and the spec key each parameter comes from
FINITE, POSITIVE, NONNEGATIVE, OPEN_UNIT, AT_LEAST_ONE = 0, 1, 2, 3, 4
_VALID = {
    "constant_gain": {"mu": (POSITIVE, "controller.mu"), "beta1": (NONNEGATIVE, "trigger.beta1"),
                      "beta2": (NONNEGATIVE, "trigger.beta2")},
    "variable_gain": {"alpha": (POSITIVE, "controller.alpha"), "beta": (POSITIVE, "trigger.beta")},
    "adaptive": {"alpha": (POSITIVE, "controller.alpha"), "gamma": (OPEN_UNIT, "trigger.gamma")},
}
_OMEGA = {"omega_scale": (POSITIVE, "trigger.omega.scale"), "omega_rate": (POSITIVE, "trigger.omega.rate")}
MAX_INTERNAL_STEPS = 10_000_000     # default of the network CS FMU's max_internal_steps


@dataclass
class Variable:
    name: str
    type: str                  # Real | Integer | Boolean
    causality: str             # parameter | input | output
    variability: str           # fixed | continuous | discrete
    vr: int
    description: str = ""
    start: float | None = None
    initial: str | None = None
    valid: int = FINITE                    # parameters: the valid set (elgen_fmu_model.h V_*)
    rule: str = ""                         # parameters: the spec key whose rule that is
    derivative: str | None = None          # Model Exchange: the state this variable is the derivative of


@dataclass
class FmuLayout:
    kind: str                              # controller | network
    interface: str = "cs"                  # cs | me
    variables: list[Variable] = field(default_factory=list)
    par_vr: list[list[int]] = field(default_factory=list)    # [agent][j] -> Real vr
    k_vr: list[list[int]] = field(default_factory=list)      # -1: constant 0 (or computed)
    xc_vr: list[list[int]] = field(default_factory=list)
    offsets: dict = field(default_factory=dict)              # VR_Q, VR_DQ, ... (first vr of each block)
    adaptive: dict | None = None                             # per agent: r and the offsets of Λ⁻¹, λmin(K)
    structure: list[int] = field(default_factory=list)       # [agent] -> structure of the build
    x_vr: list[int] = field(default_factory=list)            # ME: Real vr of each continuous state (driver order)
    dx_vr: list[int] = field(default_factory=list)           # ME: Real vr of its derivative
    n_indicators: int = 0                                    # ME: event indicators

    def add(self, name, type_, causality, variability, description="", start=None, initial=None, *,
            valid=FINITE, rule="", derivative=None) -> int:
        vr = sum(1 for v in self.variables if v.type == type_)
        self.variables.append(Variable(name, type_, causality, variability, vr, description, start, initial,
                                       valid, rule, derivative))
        return vr

    def by_type(self, type_: str) -> list[Variable]:
        return [v for v in self.variables if v.type == type_]


def _idx(prefix: tuple, *ix) -> str:
    return "[" + ",".join(str(i) for i in (*prefix, *ix)) + "]" if (prefix or ix) else ""


def build_layout(spec, kind: str, agent: int = 1, interface: str = "cs") -> FmuLayout:
    """The variables of the ``kind`` FMU of ``spec`` (``agent``: the follower of a controller FMU, 1-based;
    ``interface``: cs, or me for the network's Model Exchange form)."""
    laws = laws_for_spec(spec)
    ri = fleet_inputs(spec, laws)
    law_of = lambda i: laws[int(ri.structure[i])]
    p, n = laws[0].p, spec.n
    agents = [agent - 1] if kind == "controller" else list(range(n))
    me = interface == "me"
    lay = FmuLayout(kind=kind, interface=interface)
    lay.structure = [int(ri.structure[i]) for i in agents]
    coords = list(spec.groups[0].agent_spec.coordinates)
    ctl = laws[0].controller
    nk_max = max(law_of(i).nk for i in agents)

    def scope(i):                      # index prefix of a per-follower name
        return () if kind == "controller" else (i + 1,)

    # -- interface -------------------------------------------------------------------------------
    if kind == "controller":
        for blk, what in (("Q", "q_i, the follower's measured position"), ("DQ", "q̇_i, its measured velocity"),
                          ("SQ", "s_q,i = Σ_j a_ij (q_i − q_j), the leader included"),
                          ("SV", "s_v,i = Σ_j a_ij (q̇_i − q̇_j), the leader (at rest) included")):
            for k in range(p):
                vr = lay.add(f"{blk.lower()}[{k + 1}]", "Real", "input", "continuous",
                             f"{what}, coordinate {coords[k]}", start=0.0)
                lay.offsets.setdefault("VR_" + blk, vr)
        for k in range(p):
            vr = lay.add(f"tau[{k + 1}]", "Real", "output", "continuous",
                         f"held input τ_i from the current communication point on, coordinate {coords[k]}",
                         initial="calculated")
            lay.offsets.setdefault("VR_TAU", vr)
        lay.offsets["VB_EVENT"] = lay.add("event", "Boolean", "output", "discrete",
                                          "an event of this follower at the current communication point",
                                          initial="calculated")
        lay.offsets["VI_EVENTS"] = lay.add("events", "Integer", "output", "discrete",
                                           "events so far, the one at the start time included", initial="calculated")
    else:
        for blk, nm, what in (("Q", "q", "q_i"), ("DQ", "dq", "q̇_i"), ("TAU", "tau", "held input τ_i")):
            for i in range(n):
                for k in range(p):
                    vr = lay.add(f"{nm}[{i + 1},{k + 1}]", "Real", "output",
                                 "discrete" if me and blk == "TAU" else "continuous",
                                 f"{what} of follower {i + 1}, coordinate {coords[k]}"
                                 + (", a continuous state" if me and blk != "TAU" else ""), initial="calculated")
                    lay.offsets.setdefault("VR_" + blk, vr)
        for i in range(n):
            vr = lay.add(f"events[{i + 1}]", "Integer", "output", "discrete",
                         f"events of follower {i + 1} so far, t = 0 included", initial="calculated")
            lay.offsets.setdefault("VI_EVENTS", vr)
        for k in range(p):
            vr = lay.add(f"leader[{k + 1}]", "Real", "parameter", "fixed",
                         f"leader position q_0 (at rest), coordinate {coords[k]}", start=float(ri.q0[k]), initial="exact",
                         rule="initial.leader")
            lay.offsets.setdefault("VR_LEADER", vr)
        for blk, nm, col in (("Q0", "q_init", 0), ("DQ0", "dq_init", p)):
            for i in range(n):
                for k in range(p):
                    vr = lay.add(f"{nm}[{i + 1},{k + 1}]", "Real", "parameter", "fixed",
                                 f"initial {'position' if col == 0 else 'velocity'} of follower {i + 1}, "
                                 f"coordinate {coords[k]}", start=float(ri.x0[i, col + k]), initial="exact",
                                 rule="initial.q" if col == 0 else "initial.dq")
                    lay.offsets.setdefault("VR_" + blk, vr)

    # -- gains -----------------------------------------------------------------------------------
    simple = _SIMPLE[ctl]
    trig = spec.trigger
    shared: dict[str, int] = {}
    k_vr = {i: [-1] * nk_max for i in agents}
    for g in _simple_order(laws, ctl):
        fmi, attr, network_wide, desc = simple[g]
        if attr is not None and getattr(trig, attr) is None:
            continue                               # not used by this trigger family: the constant 0
        valid, rule = {**_VALID[ctl], **_OMEGA}[fmi]
        for i in agents:
            j = list(law_of(i).gain_names).index(g)
            if network_wide:
                if fmi not in shared:
                    shared[fmi] = lay.add(fmi, "Real", "parameter", "fixed", desc, start=float(ri.gains[i, j]),
                                          initial="exact", valid=valid, rule=rule)
                k_vr[i][j] = shared[fmi]
            else:
                k_vr[i][j] = lay.add(f"{fmi}{_idx(scope(i))}", "Real", "parameter", "fixed",
                                     desc + ("" if kind == "controller" else f", follower {i + 1}"),
                                     start=float(ri.gains[i, j]), initial="exact", valid=valid, rule=rule)
    if ctl == "adaptive":
        K = np.asarray(spec.controller.K, float)
        Lam = {i: blk for g in spec.groups for i, blk in zip(g.followers, spec.Lambda_of(g))}
        rs = {i: spec.follower_model(i)[0].n_theta for i in agents}
        o_K, o_L = 1, 1 + p * p
        for mats, off, nm, desc in (({i: K[i] for i in agents}, o_K, "K", "K_i of τ_i = −K_i s_i + Y_i Θ̂_i (eq. r9)"),
                                    (Lam, o_L, "Lambda", "Λ_i of Θ̂̇_i = −Λ_i Y_iᵀ s_i (eq. r17)")):
            diagonal = all(np.array_equal(mats[i], np.diag(np.diag(mats[i]))) for i in agents)
            for i in agents:
                size = mats[i].shape[0]
                for b in range(size):
                    for a in range(size):
                        if diagonal and a != b:
                            continue
                        ix = (a + 1,) if diagonal else (a + 1, b + 1)
                        k_vr[i][off + a + b * size] = lay.add(
                            f"{nm}{_idx(scope(i), *ix)}", "Real", "parameter", "fixed",
                            f"{desc}{'' if kind == 'controller' else f', follower {i + 1}'}, entry {ix}",
                            start=float(mats[i][a, b]), initial="exact",
                            rule=f"controller.{nm} (symmetric positive definite)")
        lay.adaptive = {"r": [rs[i] for i in agents], "K": o_K, "Lambda": o_L,
                        "Lambda_inv": [1 + p * p + rs[i] ** 2 for i in agents],
                        "lambda_min_K": [1 + p * p + 2 * rs[i] ** 2 + 3 for i in agents]}
        for i, o_li, o_lm in zip(agents, lay.adaptive["Lambda_inv"], lay.adaptive["lambda_min_K"]):
            names = law_of(i).gain_names
            assert names[o_lm] == "lambda_min_K" and names[o_li] == "Lambda_inv[1,1]"

    # -- a dynamic or custom trigger's own gains (λ, θ, or the custom rule's constants) ----------------
    dynamic = spec.trigger.kind == "dynamic"
    for g in spec.trigger.rule.extra_gains if spec.trigger.rule is not None else ():
        for i in agents:
            j = list(law_of(i).gain_names).index(g)
            k_vr[i][j] = lay.add(f"{g}{_idx(scope(i))}", "Real", "parameter", "fixed",
                                 f"trigger parameter {g} ({spec.trigger.kind} rule)"
                                 + ("" if kind == "controller" else f", follower {i + 1}"),
                                 start=float(ri.gains[i, j]), initial="exact",
                                 valid=POSITIVE if dynamic else FINITE,
                                 rule=f"trigger.{g}" if dynamic else f"trigger.parameters.{g}")

    # -- model parameters ------------------------------------------------------------------------
    par_vr = {i: [] for i in agents}
    for i in agents:                                   # (agent by agent: groups have their own parameters)
        model = spec.follower_model(i)[0]
        for j, nm in enumerate(model.param_names):
            par_vr[i].append(lay.add(f"{nm}{_idx(scope(i))}", "Real", "parameter", "fixed",
                                     f"model parameter {nm} of {model.name}" + ("" if kind == "controller" else
                                                                                 f", follower {i + 1}"),
                                     start=float(ri.par[i, j]), initial="exact", rule=f"parameter {nm} of the agent"))


    # -- initial controller states -----------------------------------------------------------------
    xc_vr = {i: [] for i in agents}
    label = "mu0" if ctl == "variable_gain" else "theta_hat0"
    for i in agents:
        model = spec.follower_model(i)[0]
        for j, st in enumerate(law_of(i).controller_state_names):
            ix = () if ctl == "variable_gain" else (j + 1,)
            what = "μ_i(0), initial variable gain" if ctl == "variable_gain" else \
                f"Θ̂_i(0) entry {j + 1} ({model.theta_names[j]}), initial parameter estimate"
            xc_vr[i].append(lay.add(f"{label}{_idx(scope(i), *ix)}", "Real", "parameter", "fixed",
                                    what + ("" if kind == "controller" else f", follower {i + 1}"),
                                    start=float(ri.x0[i, 2 * p + j]), initial="exact",
                                    valid=NONNEGATIVE if ctl == "variable_gain" else FINITE,
                                    rule=f"controller.{label}"))
        for j, st in enumerate(law_of(i).trigger_state_names):          # η_i(0) of a dynamic / custom rule
            col = 2 * p + len(law_of(i).controller_state_names) + j
            xc_vr[i].append(lay.add(f"eta0{_idx(scope(i))}", "Real", "parameter", "fixed",
                                    "η_i(0), the initial state of the trigger"
                                    + ("" if kind == "controller" else f", follower {i + 1}"),
                                    start=float(ri.x0[i, col]), initial="exact",
                                    valid=NONNEGATIVE if dynamic else FINITE, rule="trigger.eta0"))

    # -- the run's bound (network Co-Simulation): the rk4 steps one doStep may take -----------------------
    if kind == "network" and not me:
        lay.offsets["VI_MAX_INTERNAL_STEPS"] = lay.add(
            "max_internal_steps", "Integer", "parameter", "fixed",
            "the most rk4 steps of h one doStep may take (a longer step is an error before anything is computed)",
            start=MAX_INTERNAL_STEPS, initial="exact", valid=AT_LEAST_ONE, rule="max_internal_steps")

    # -- Model Exchange: the controller states as locals, the derivatives of every continuous state --------
    if me:
        _me_states(spec, lay, laws, law_of, coords, ctl)

    npar_max = max(len(par_vr[i]) for i in agents)
    nc_max = max(len(xc_vr[i]) for i in agents)
    lay.par_vr = [par_vr[i] + [-1] * (npar_max - len(par_vr[i])) for i in agents]
    lay.k_vr = [k_vr[i] for i in agents]
    lay.xc_vr = [xc_vr[i] + [-1] * (nc_max - len(xc_vr[i])) for i in agents]
    return lay


def _simple_order(laws, ctl: str) -> list[str]:
    """The gains with an FMI name, in the controller's gain order."""
    return [g for g in laws[0].gain_names if g in _SIMPLE[ctl]]



def _me_states(spec, lay: FmuLayout, laws, law_of, coords, ctl: str) -> None:
    """The continuous states in the driver's order (per follower: q_i, q̇_i, μ_i or Θ̂_i, η_i), the locals of the
    controller states and one derivative variable per state (``der(q[i,k])``, ...)."""
    p, n = laws[0].p, spec.n
    states: list[str] = []
    for i in range(n):
        law = law_of(i)
        model = spec.follower_model(i)[0]
        states += [f"q[{i + 1},{k + 1}]" for k in range(p)] + [f"dq[{i + 1},{k + 1}]" for k in range(p)]
        for j, _ in enumerate(law.controller_state_names):
            nm = f"mu[{i + 1}]" if ctl == "variable_gain" else f"theta_hat[{i + 1},{j + 1}]"
            what = ("μ_i, the variable gain" if ctl == "variable_gain" else
                    f"Θ̂_i entry {j + 1} ({model.theta_names[j]}), the parameter estimate")
            lay.add(nm, "Real", "local", "continuous", f"{what} of follower {i + 1}, a continuous state",
                    initial="calculated")
            states.append(nm)
        for _ in law.trigger_state_names:
            nm = f"eta[{i + 1}]"
            lay.add(nm, "Real", "local", "continuous", f"η_i, the trigger's state of follower {i + 1}, a continuous "
                                                       "state", initial="calculated")
            states.append(nm)
    by_name = {v.name: v for v in lay.variables}
    for nm in states:
        lay.x_vr.append(by_name[nm].vr)
        lay.dx_vr.append(lay.add(f"der({nm})", "Real", "local", "continuous", f"the time derivative of {nm}",
                                 initial="calculated", derivative=nm))
    lay.n_indicators = 0 if spec.trigger.period else n
