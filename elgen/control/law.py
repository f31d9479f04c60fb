"""AgentLaw: one follower's closed loop as symbolic CasADi functions with a uniform interface.

Every controller (variable_gain, constant_gain, adaptive) is written per agent, with the neighbour
sums as inputs (DESIGN.md §1):

    s_q,i = Σ_j a_ij (q_i − q_j),   s_v,i = Σ_j a_ij (q̇_i − q̇_j)      (j = 0: the leader, q̇_0 = 0)

Inputs common to all functions (all numbers are runtime inputs, so one build serves every value):

    x    continuous agent state (q, q̇, controller states μ_i or Θ̂_i)           size nx
    sq   s_q,i                                                                  size p
    sv   s_v,i                                                                  size p
    tau  held input τ_i                                                         size p
    m    event memory (what is held from t_k^i: z_i(t_k), or s_i(t_k), Y_iΘ̂_i(t_k)) size nm
    t    time (only the trigger's offset ω_i(t) depends on it)                  scalar
    par  physical parameters of agent i (a row of AgentModel.param_table)       size npar
    k    gains and trigger parameters of agent i (layout ``gain_names``)         size nk
    q0   leader position (Lyapunov terms, u_i = q_i − q_0)                      size p
    w    parameters of the Lyapunov function (layout ``lyap_param_names``)       size nw

Functions (CasADi ``Function`` objects; the code generator emits them as ``elgen_<name>``):

    rhs(x, sq, sv, tau, par, k, m, t)    -> xdot       q̈ = M⁻¹(τ − C q̇ − g), controller states, and the
                                                       trigger's η (dynamic / custom rules: m and t enter)
    hold(x, sq, sv, par, k)              -> tau, m     what an event of agent i samples and holds
    trigger(x, sq, sv, m, t, par, k)     -> f          event when f ≥ 0
    errors(x, sq, sv, m, par, k)         -> err        the trigger's measurement error(s) e_i (ε_i)
    lyapunov(x, sq, sv, q0, par, k, w)   -> terms      per-agent pieces; the network V is their sum
"""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca

FUNCTION_NAMES = ("rhs", "hold", "trigger", "errors", "lyapunov")


@dataclass(frozen=True)
class AgentLaw:
    controller: str
    trigger_kind: str
    p: int
    npar: int
    state_names: tuple[str, ...]
    memory_names: tuple[str, ...]
    gain_names: tuple[str, ...]
    error_names: tuple[str, ...]
    lyap_names: tuple[str, ...]
    lyap_param_names: tuple[str, ...]
    rhs: ca.Function = field(repr=False)
    hold: ca.Function = field(repr=False)
    trigger: ca.Function = field(repr=False)
    errors: ca.Function = field(repr=False)
    lyapunov: ca.Function = field(repr=False)
    description: str = ""
    n_trigger_states: int = 0      # η of a dynamic or custom trigger: the last state entries

    @property
    def nx(self) -> int:
        return len(self.state_names)

    @property
    def nm(self) -> int:
        return len(self.memory_names)

    @property
    def nk(self) -> int:
        return len(self.gain_names)

    @property
    def nw(self) -> int:
        return len(self.lyap_param_names)

    @property
    def controller_state_names(self) -> tuple[str, ...]:
        """Names of the controller states after q and q̇ (``mu`` or ``theta_hat1..r``; empty for constant_gain);
        a trigger's own state η comes after them (``trigger_state_names``)."""
        return self.state_names[2 * self.p:self.nx - self.n_trigger_states]

    @property
    def trigger_state_names(self) -> tuple[str, ...]:
        return self.state_names[self.nx - self.n_trigger_states:]

    def functions(self) -> list[ca.Function]:
        return [getattr(self, name) for name in FUNCTION_NAMES]

    def sizes(self) -> dict:
        return {"p": self.p, "nx": self.nx, "nm": self.nm, "npar": self.npar, "nk": self.nk, "nw": self.nw}

    def layout(self) -> dict:
        """Everything a caller needs to pack and unpack the runtime vectors (written to build.json)."""
        return {"controller": self.controller, "trigger": self.trigger_kind, **self.sizes(),
                "trigger_states": self.n_trigger_states,
                "state": list(self.state_names), "memory": list(self.memory_names),
                "gains": list(self.gain_names), "errors": list(self.error_names),
                "lyapunov": list(self.lyap_names), "lyapunov_params": list(self.lyap_param_names)}


class Symbols:
    """The symbolic inputs of the uniform interface for one agent model."""

    def __init__(self, agent, nc: int, nm: int, nk: int, nw: int, n_eta: int = 0):
        p = agent.dof
        self.agent = agent
        self.p = p
        self.x = ca.SX.sym("x", 2 * p + nc + n_eta)
        self.q, self.dq, self.c = self.x[:p], self.x[p:2 * p], self.x[2 * p:2 * p + nc]
        self.eta = self.x[2 * p + nc:]                   # the trigger's own state (dynamic, custom with deta)
        self.sq = ca.SX.sym("sq", p)
        self.sv = ca.SX.sym("sv", p)
        self.tau = ca.SX.sym("tau", p)
        self.m = ca.SX.sym("m", nm)
        self.t = ca.SX.sym("t")
        self.par = ca.SX.sym("par", agent.n_params)
        self.k = ca.SX.sym("k", nk)
        self.q0 = ca.SX.sym("q0", p)
        self.w = ca.SX.sym("w", nw)

    def model(self, name: str, *args):
        """Evaluate an AgentModel function (M, C, g, Y, theta, qddot) on these symbols."""
        f = getattr(self.agent, f"f_{name}")
        return f(*args)

    def M(self):
        return self.model("M", self.q, self.par)

    def C(self):
        return self.model("C", self.q, self.dq, self.par)

    def g(self):
        return self.model("g", self.q, self.par)

    def qddot(self, tau):
        # eq. el_dynamics_1 solved for q̈: M(q) q̈ = τ − C(q, q̇) q̇ − g(q)
        return self.model("qddot", self.q, self.dq, tau, self.par)

    def function(self, name: str, inputs: list[str], outputs: dict) -> ca.Function:
        return ca.Function(name, [getattr(self, s) for s in inputs], list(outputs.values()),
                           inputs, list(outputs.keys()))


def custom_context(S: Symbols, e, scalars: dict, vectors: dict | None = None) -> dict:
    """The names a custom trigger expression may use (elgen.control.custom): the measurement error e, q, q̇,
    the neighbour sums, t, the controller's named gains (and, adaptive, ε and s)."""
    from .custom import Value
    p = S.p
    ctx = {"e": Value(e, p), "q": Value(S.q, p), "dq": Value(S.dq, p), "sq": Value(S.sq, p), "sv": Value(S.sv, p),
           "t": Value(S.t, 0)}
    ctx.update({k: Value(v, 0) for k, v in scalars.items()})
    ctx.update({k: Value(v, p) for k, v in (vectors or {}).items()})
    return ctx


def coordinate_state_names(agent) -> list[str]:
    return list(agent.coordinates) + ["d" + c for c in agent.coordinates]

