"""Validated spec dataclasses (DESIGN.md §2) and the validation of each section."""
from __future__ import annotations

import keyword
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ExpressionError
from ..network import GraphError, Network
from . import expr
from .loader import Sources
from .table import check_number, Table, check_matrix, check_vector

CONTROLLERS = ("variable_gain", "constant_gain", "adaptive")
TRIGGERS = ("mixed", "state", "time")
METHODS = ("rk4", "dopri5")
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
RESERVED = set(expr.FUNCTIONS) | set(expr.CONSTANTS) | {"t"}


# ---------------------------------------------------------------------------------------------
# agent
@dataclass(frozen=True)
class AgentSpec:
    """An agent model as written: expression ASTs, parameter values, operating range, declared bounds."""

    name: str
    key: str                       # "agent"
    file: str                      # file the agent table came from
    base_dir: Path                 # relative paths inside the agent definition resolve here
    coordinates: tuple[str, ...]
    parameter_names: tuple[str, ...]
    parameter_table: np.ndarray    # (n_followers, n_params): one row per follower
    inertia: tuple | None = None   # p x p ASTs
    kinetic: Any = None            # AST of T(q, dq)
    gravity: tuple | None = None   # p ASTs
    potential: Any = None          # AST of P(q)
    theta: tuple | None = None     # ((name, AST), ...)
    define: tuple = ()             # ((name, AST), ...): named subexpressions, in order
    range_q: np.ndarray = None     # (p, 2)
    range_dq: np.ndarray = None    # (p, 2)
    range_default: bool = True
    bounds: dict = field(default_factory=dict)   # declared k_m, k_M, k_C, k_g
    description: str = ""
    tau_max: np.ndarray | None = None            # (p,) torque budget |tau_k| <= tau_max[k], or None

    @property
    def dof(self) -> int:
        return len(self.coordinates)

    @property
    def velocities(self) -> tuple[str, ...]:
        return tuple("d" + c for c in self.coordinates)


BOUND_KEYS = ("k_m", "k_M", "k_C", "k_g")


def _identifier(value: Any, key: str, sources: Sources, what: str) -> str:
    if not isinstance(value, str) or not _IDENT.match(value):
        raise sources.error(key, f"{what} must be an identifier (letters, digits, _), got {value!r}")
    if value in RESERVED or keyword.iskeyword(value):
        raise sources.error(key, f"{what} {value!r} is a reserved name (functions, pi, t and Python keywords)")
    return value


def _parse_expr(value: Any, key: str, sources: Sources, allowed: set[str]):
    if isinstance(value, bool):
        raise sources.error(key, f"expected an expression string or a number, got a boolean {value!r}")
    if isinstance(value, (int, float)):
        if not np.isfinite(value):
            raise sources.error(key, f"expected a finite number, got {value}")
        value = repr(float(value))
    if not isinstance(value, str):
        raise sources.error(key, f"expected an expression string or a number, got {type(value).__name__}")
    try:
        return expr.parse(value, allowed=allowed)
    except ExpressionError as exc:
        raise sources.error(key, str(exc)) from None


def parse_agent(t: Table, n_followers: int, base_dir: Path = Path(".")) -> AgentSpec:
    """Validate an expression-defined agent table (inline or included)."""
    s = t.sources
    name = t.string("name", "agent")
    description = t.string("description", "")
    coords_raw = t.raw("coordinates")
    if not isinstance(coords_raw, list) or not coords_raw:
        raise t.error("coordinates", "expected a non-empty list of coordinate names, e.g. [\"q1\", \"q2\"]")
    coords = tuple(_identifier(c, f"{t.path('coordinates')}[{i}]", s, "a coordinate name")
                   for i, c in enumerate(coords_raw))
    if len(set(coords)) != len(coords):
        raise t.error("coordinates", f"coordinate names must be unique, got {list(coords)}")
    p = len(coords)
    vels = tuple("d" + c for c in coords)

    params = t.sub("parameters")
    pnames: list[str] = []
    columns: list[np.ndarray] = []
    if params is not None:
        for k in params.data:
            pkey = params.path(k)
            _identifier(k, pkey, s, "a parameter name")
            if k in coords or k in vels:
                raise s.error(pkey, f"parameter {k!r} clashes with a coordinate or velocity name")
            columns.append(params.per_follower(k, n_followers))
            pnames.append(k)
    table = np.column_stack(columns) if columns else np.zeros((n_followers, 0))

    q_names, all_names, par = set(coords), set(coords) | set(vels) | set(pnames), set(pnames)
    define = []
    dt = t.sub("define")
    if dt is not None:
        for k in dt.data:
            dkey = dt.path(k)
            _identifier(k, dkey, s, "a defined name")
            if k in all_names:
                raise s.error(dkey, f"defined name {k!r} clashes with a coordinate, velocity or parameter")
            define.append((k, _parse_expr(dt.raw(k), dkey, s, all_names)))
            all_names = all_names | {k}
    defined = {k for k, _ in define}
    q_names = q_names | defined   # a define used in M(q) or g(q) must not involve velocities (checked later)
    inertia = kinetic = gravity = potential = theta = None
    if t.has("inertia") == t.has("kinetic"):
        raise t.error(None, "give exactly one of 'inertia' (M(q) as a p x p matrix of expressions) "
                            "or 'kinetic' (T(q, dq) as one expression)")
    if t.has("inertia"):
        raw = t.raw("inertia")
        key = t.path("inertia")
        if p == 1 and isinstance(raw, (str, int, float)) and not isinstance(raw, bool):
            raw = [[raw]]
        if not isinstance(raw, list) or not all(isinstance(r, list) for r in raw):
            raise s.error(key, f"expected a {p} x {p} matrix of expressions (a list of {p} rows)")
        if len(raw) != p or any(len(r) != p for r in raw):
            shape = f"{len(raw)} rows of lengths {[len(r) for r in raw]}"
            raise s.error(key, f"expected a {p} x {p} matrix (one row and column per coordinate), got {shape}")
        inertia = tuple(tuple(_parse_expr(v, f"{key}[{i}][{j}]", s, q_names | par) for j, v in enumerate(r))
                        for i, r in enumerate(raw))
    else:
        kinetic = _parse_expr(t.raw("kinetic"), t.path("kinetic"), s, all_names)
    if t.has("gravity") and t.has("potential"):
        raise t.error(None, "give at most one of 'gravity' (g(q) as p expressions) or 'potential' (P(q))")
    if t.has("gravity"):
        raw = t.raw("gravity")
        key = t.path("gravity")
        if p == 1 and not isinstance(raw, list):
            raw = [raw]
        if not isinstance(raw, list) or len(raw) != p:
            raise s.error(key, f"expected a list of {p} expressions (one per coordinate)")
        gravity = tuple(_parse_expr(v, f"{key}[{i}]", s, q_names | par) for i, v in enumerate(raw))
    elif t.has("potential"):
        potential = _parse_expr(t.raw("potential"), t.path("potential"), s, q_names | par)

    th = t.sub("theta")
    if th is not None:
        if not th.data:
            raise th.error(None, "theta is empty; omit it to derive the parameters automatically")
        items = []
        for k in th.data:
            _identifier(k, th.path(k), s, "a theta name")
            items.append((k, _parse_expr(th.raw(k), th.path(k), s, par)))
        theta = tuple(items)

    range_q, range_dq, range_default = parse_range(t, p)
    bounds = parse_bounds(t)
    tau_max = parse_tau_max(t, p)

    t.finish()
    return AgentSpec(name=name, key=t.key, file=s.file_for(t.key), base_dir=base_dir, coordinates=coords,
                     parameter_names=tuple(pnames), parameter_table=table, inertia=inertia, kinetic=kinetic,
                     gravity=gravity, potential=potential, theta=theta, define=tuple(define), range_q=range_q, range_dq=range_dq,
                     range_default=range_default, bounds=bounds, description=description, tau_max=tau_max)


def parse_tau_max(t: Table, p: int) -> np.ndarray | None:
    """``tau_max``: the torque budget, a number (every joint) or one positive number per joint."""
    if not t.has("tau_max"):
        return None
    raw = t.raw("tau_max")
    if isinstance(raw, list):
        if len(raw) != p:
            raise t.error("tau_max", f"expected a number or a list of {p} numbers (one per joint), got a list of "
                                     f"{len(raw)}")
        return t.vector("tau_max", p, positive=True)
    return np.full(p, float(t.number("tau_max", positive=True)))


def parse_range(t: Table, p: int, default_q: np.ndarray | None = None, default_dq: np.ndarray | None = None):
    """``[agent.range]``: q and dq boxes (p x 2). Returns (range_q, range_dq, range_default), where
    range_default says that q was not given (defaults: [-pi, pi] and [-1, 1] per coordinate)."""
    range_q = np.tile([-np.pi, np.pi], (p, 1)) if default_q is None else default_q
    range_dq = np.tile([-1.0, 1.0], (p, 1)) if default_dq is None else default_dq
    range_default = True
    rng = t.sub("range")
    if rng is not None:
        for nm in ("q", "dq"):
            if rng.has(nm):
                box = rng.matrix(nm, (p, 2))
                bad = np.nonzero(box[:, 0] >= box[:, 1])[0]
                if len(bad):
                    i = int(bad[0])
                    raise rng.error(f"{nm}", f"row {i}: lower bound {box[i, 0]:g} must be below the upper "
                                             f"bound {box[i, 1]:g}")
                if nm == "q":
                    range_q, range_default = box, False
                else:
                    range_dq = box
        rng.finish()
    return range_q, range_dq, range_default


def parse_bounds(t: Table) -> dict:
    """``[agent.bounds]``: declared k_m, k_M, k_C, k_g."""
    bounds = {}
    b = t.sub("bounds")
    if b is not None:
        for k in BOUND_KEYS:
            if b.has(k):
                bounds[k] = b.number(k, positive=(k != "k_g"), nonnegative=True)
        b.finish()
        if "k_m" in bounds and "k_M" in bounds and bounds["k_m"] > bounds["k_M"]:
            raise b.error(None, f"declared k_m = {bounds['k_m']:g} exceeds k_M = {bounds['k_M']:g}")
    return bounds


# ---------------------------------------------------------------------------------------------
# network
def parse_network(t: Table) -> Network:
    has_l, has_e = t.has("laplacian"), t.has("edges")
    if has_l == has_e:
        raise t.error(None, "give exactly one of 'laplacian' ((n+1) x (n+1), row/column 0 = leader) "
                            "or 'edges' ([[i, j, a_ij], ...]: follower i senses agent j)")
    try:
        if has_l:
            L = t.matrix("laplacian")
            if L.shape[0] != L.shape[1]:
                raise t.error("laplacian", f"expected a square (n+1) x (n+1) matrix, got {L.shape[0]} x {L.shape[1]}")
            net = Network(L)
        else:
            raw = t.raw("edges")
            if not isinstance(raw, list) or not raw:
                raise t.error("edges", "expected a non-empty list of [i, j, a_ij] triples")
            followers = t.integer("followers", None, minimum=1)
            for k, e in enumerate(raw):
                if not isinstance(e, list):
                    raise t.error("edges", f"edge {k} = {e!r}: expected [i, j] or [i, j, a_ij]")
                for v in e:
                    if isinstance(v, (int, float)) and not isinstance(v, bool) and not np.isfinite(v):
                        raise t.error("edges", f"edge {k} = {e}: expected finite numbers")
            net = Network.from_edges(raw, followers)
    except GraphError as exc:
        raise t.error("laplacian" if has_l else "edges", str(exc)) from None
    scale = t.number("scale", 1.0, positive=True)      # κ: every weight a_ij times κ (a design variable)
    if scale != 1.0:
        net = net.scaled(scale)
    t.finish(("followers", "link"))
    return net


@dataclass(frozen=True)
class LinkSpec:
    """``[network.link]``: each event's update takes effect after a delay uniform in [delay_min, delay_max]
    (a number: a constant delay) and is lost with probability ``loss``; random numbers from ``seed``."""
    delay_min: float = 0.0
    delay_max: float = 0.0
    loss: float = 0.0
    seed: int = 0
    retry: float | None = None     # dopri5: a lost update is re-sent no earlier than this after it (default h)


def parse_link(t: Table | None) -> LinkSpec | None:
    if t is None:
        return None
    raw = t.raw("delay", 0.0)
    if isinstance(raw, list):
        d = t.vector("delay", 2, nonnegative=True)
        if d[1] < d[0]:
            raise t.error("delay", f"expected [d_min, d_max] with d_min <= d_max, got {raw}")
        lo, hi = float(d[0]), float(d[1])
    else:
        lo = hi = float(t.number("delay", 0.0, nonnegative=True))
    loss = t.number("loss", 0.0, lo=0.0, hi=1.0, open_hi=True)
    seed = t.integer("seed", 0, minimum=0)
    retry = t.number("retry", None, positive=True)
    t.finish()
    return LinkSpec(delay_min=lo, delay_max=hi, loss=float(loss), seed=int(seed), retry=retry)


# ---------------------------------------------------------------------------------------------
# controller and trigger
@dataclass(frozen=True)
class ControllerSpec:
    kind: str
    alpha: float | None = None            # variable_gain: μ̇ = α‖q̇‖² ; adaptive: q̇_r = -α Σ a_ij (q_i - q_j)
    mu0: np.ndarray | None = None         # variable_gain: μ_i(0), shape (n,)
    mu: float | None = None               # constant_gain
    K: np.ndarray | None = None           # adaptive: (n, p, p) symmetric positive definite
    Lambda: Any = None                    # adaptive: raw value, shaped once the number of Θ entries is known
    theta_hat0: Any = None                # adaptive: raw value, shaped likewise
    key: str = "controller"


@dataclass(frozen=True)
class TriggerSpec:
    kind: str
    beta: np.ndarray | None = None        # variable_gain: β_i, (n,)
    beta1: np.ndarray | None = None       # constant_gain (n,)
    beta2: np.ndarray | None = None       # constant_gain (n,)
    gamma: np.ndarray | None = None       # adaptive: 0 < γ_i < 1, (n,)
    omega_scale: np.ndarray | None = None  # κ_i (variable_gain), a_i (constant_gain), σ_i (adaptive)
    omega_rate: np.ndarray | None = None   # ε_i, κ_i, κ_i
    key: str = "trigger"
    lam: np.ndarray | None = None          # dynamic: λ_i > 0 (n,)
    theta: np.ndarray | None = None        # dynamic: θ_i > 0 (n,)
    eta0: np.ndarray | None = None         # dynamic, custom with deta: η_i(0) >= 0 (n,)
    f: str | None = None                   # custom: the rule (event when f >= 0)
    deta: str | None = None                # custom: η̇
    parameters: tuple = ()                 # custom: ((name, (n,) values), ...) in declared order
    period: float | None = None            # periodic evaluation: triggers only at t = k period
    rule: Any = None                       # elgen.control.trigger.TriggerRule (dynamic, custom)


def spd_blocks(value: Any, key: str, sources: Sources, n: int, size: int, what: str) -> np.ndarray:
    """A number c (c·I), a list of ``size`` diagonal entries, a size x size matrix, or a list of n such
    matrices (one per follower). Returns (n, size, size), each symmetric positive definite."""
    def one(v, k):
        if isinstance(v, list) and v and all(isinstance(r, list) for r in v):
            m = check_matrix(v, k, sources, (size, size))
        elif isinstance(v, list):
            if len(v) != size:
                raise sources.error(k, f"expected {what} as a number, a list of {size} diagonal entries or a "
                                       f"{size} x {size} matrix, got a list of {len(v)}")
            m = np.diag(check_matrix([v], k, sources, (1, size))[0])
        else:
            m = check_matrix([[v]], k, sources, (1, 1))[0, 0] * np.eye(size)
        if not np.allclose(m, m.T, rtol=1e-12, atol=1e-12):
            raise sources.error(k, f"{what} must be symmetric")
        lam = np.linalg.eigvalsh(m)
        if lam[0] <= 0:
            raise sources.error(k, f"{what} must be positive definite (smallest eigenvalue {lam[0]:g})")
        return m

    per_follower = (isinstance(value, list) and value and all(
        isinstance(v, list) and v and all(isinstance(r, list) for r in v) for v in value))
    if per_follower:
        if len(value) != n:
            raise sources.error(key, f"expected one {size} x {size} matrix per follower ({n}), got {len(value)}")
        return np.stack([one(v, f"{key}[{i}]") for i, v in enumerate(value)])
    return np.repeat(one(value, key)[None], n, axis=0)


def parse_controller(t: Table, n: int, p: int) -> ControllerSpec:
    kind = t.string("kind", choices=CONTROLLERS)
    if kind == "variable_gain":
        out = ControllerSpec(kind, alpha=t.number("alpha", positive=True),
                             mu0=t.per_follower("mu0", n, 0.0, nonnegative=True))
    elif kind == "constant_gain":
        out = ControllerSpec(kind, mu=t.number("mu", positive=True))
    else:
        K = spd_blocks(t.raw("K"), t.path("K"), t.sources, n, p, "K")
        out = ControllerSpec(kind, alpha=t.number("alpha", positive=True), K=K,
                             Lambda=t.raw("Lambda", 1.0), theta_hat0=t.raw("theta_hat0", 0.0))
    t.finish()
    return out


def parse_trigger(t: Table, controller: str, n: int, p: int = 1) -> TriggerSpec:
    from ..control.trigger import RULES, TriggerRule
    kind = t.string("kind", choices=RULES)
    period = t.number("period", None, positive=True)
    if kind == "custom":
        return _parse_custom(t, controller, n, p, period)
    static = "mixed" if kind == "dynamic" else kind
    need_state, need_time = static in ("mixed", "state"), static in ("mixed", "time")

    def opt(name, need, **checks):
        if need:
            return t.per_follower(name, n, **checks)
        return t.per_follower(name, n, None, **checks) if t.has(name) else None

    scale = rate = None
    om = t.sub("omega", required=need_time)
    if om is not None:
        scale = om.per_follower("scale", n, positive=True)
        rate = om.per_follower("rate", n, positive=True)
        om.finish()
    extra: dict = {"period": period}
    if kind == "dynamic":
        # Girard (2015): η̇ = −λη + φ, event when η + θφ ≤ 0 (docs/triggers.md)
        extra.update(lam=t.per_follower("lambda", n, positive=True), theta=t.per_follower("theta", n, positive=True),
                     eta0=t.per_follower("eta0", n, 0.0, nonnegative=True), rule=TriggerRule("dynamic"))
    if controller == "variable_gain":
        out = TriggerSpec(kind, beta=opt("beta", need_state, positive=True), omega_scale=scale, omega_rate=rate,
                          **extra)
    elif controller == "constant_gain":
        out = TriggerSpec(kind, beta1=opt("beta1", need_state, nonnegative=True),
                          beta2=opt("beta2", need_state, nonnegative=True), omega_scale=scale, omega_rate=rate,
                          **extra)
    else:
        out = TriggerSpec(kind, gamma=opt("gamma", need_state, lo=0.0, hi=1.0, open_lo=True, open_hi=True),
                          omega_scale=scale, omega_rate=rate, **extra)
    t.finish()
    return out


def _parse_custom(t: Table, controller: str, n: int, p: int, period) -> TriggerSpec:
    """``kind = "custom"``: ``f`` (and ``deta`` with ``eta0``) over the controller's names and the
    constants of ``[trigger.parameters]`` (elgen.control.custom), shapes checked here."""
    from ..control import custom
    from ..control.trigger import TriggerRule
    s = t.sources
    vectors, gains = custom.vector_names(controller), custom.gain_names(controller)
    taken = set(vectors) | set(gains) | {"t", "eta"} | set(expr.FUNCTIONS) | set(custom.VECTOR_FUNCTIONS) | {"pi"}
    params = []
    pt = t.sub("parameters")
    if pt is not None:
        for name in pt.data:
            key = pt.path(name)
            _identifier(name, key, s, "a trigger parameter name")
            if name in taken:
                raise s.error(key, f"parameter name {name!r} is taken (names of the rule: "
                                   f"{', '.join(sorted(set(vectors) | set(gains) | {'t', 'eta'}))})")
            params.append((name, pt.per_follower(name, n)))
    has_deta, has_eta0 = t.has("deta"), t.has("eta0")
    if has_deta and not has_eta0:
        raise t.error("deta", "needs eta0 (the initial value of the trigger's state eta)")
    if has_eta0 and not has_deta:
        raise t.error("eta0", "is only used with deta (the trigger state's rate)")
    allowed = set(vectors) | set(gains) | {"t"} | {p for p, _ in params} | ({"eta"} if has_deta else set())
    texts, asts = {}, {}
    for key in ("f", "deta"):
        if key == "deta" and not has_deta:
            continue
        text = t.raw(key)
        if not isinstance(text, str):
            raise t.error(key, f"expected an expression string, got {type(text).__name__}")
        texts[key], asts[key] = text, custom.parse(text, t.path(key), allowed, s)
    rule = TriggerRule("custom", f=asts["f"], f_text=texts["f"], deta=asts.get("deta"), deta_text=texts.get("deta", ""),
                       parameters=tuple(p for p, _ in params))
    custom.check_shapes(rule, controller, p, s, t.path("f"), t.path("deta"))
    eta0 = t.per_follower("eta0", n) if has_eta0 else None
    t.finish()
    return TriggerSpec("custom", f=texts["f"], deta=texts.get("deta"), parameters=tuple(params), eta0=eta0,
                       period=period, rule=rule)


# ---------------------------------------------------------------------------------------------
# initial conditions and simulation settings
@dataclass(frozen=True)
class InitialSpec:
    leader: np.ndarray   # (p,) stationary leader position q_0
    q: np.ndarray        # (n, p)
    dq: np.ndarray       # (n, p)


def _agent_rows(t: Table, name: str, n: int, p: int) -> np.ndarray:
    raw = t.raw(name)
    if p == 1 and isinstance(raw, list) and raw and not any(isinstance(r, list) for r in raw):
        raw = [[v] for v in raw]
    return check_matrix(raw, t.path(name), t.sources, (n, p))


def parse_initial(t: Table, n: int, p: int) -> InitialSpec:
    leader = t.raw("leader")
    if p == 1 and not isinstance(leader, list):
        leader = [leader]
    out = InitialSpec(leader=check_vector(leader, t.path("leader"), t.sources, p),
                      q=_agent_rows(t, "q", n, p), dq=_agent_rows(t, "dq", n, p))
    t.finish()
    return out


@dataclass(frozen=True)
class SimulationSpec:
    t_end: float = 30.0
    method: str = "rk4"
    step: float = 5e-5
    rtol: float = 1e-8
    atol: float = 1e-10
    # output and the simulator's guards (elgen simulate; docs/simulation.md)
    output_step: float | None = None      # trajectory sampling interval; None: automatic
    max_step: float = 0.0                 # dopri5 largest step; 0: no limit
    initial_step: float = 0.0             # dopri5 first step; 0: automatic
    event_tol: float = 1e-12              # dopri5 event location tolerance (s)
    event_samples: int = 4                # dopri5 trigger samples per step on the dense output (at least)
    event_resolution: float = 1e-3        # dopri5 trigger samples at most this far apart (s); 0: off
    divergence_bound: float = 1e6         # any |state| above it: status diverged
    zeno_window: float = 0.01             # more than zeno_events events of one agent in one window
    zeno_events: int = 1000               #   of this length (s): status zeno_suspected
    zeno_min_interval: float = 1e-9       # an inter-event time below it (s): status zeno_suspected
    max_steps: int | None = None          # None: rk4 the steps to t_end, dopri5 10 000 000
    max_events: int = 5_000_000           # size of the event log (all agents, t = 0 included)
    consensus_tol: float = 1e-3           # converged: max ||q_i - q_0|| and max ||dq_i|| below it
    saturate: bool = False                # clamp the held inputs to +-[agent] tau_max (outside the theorems)


def parse_simulation(t: Table | None) -> SimulationSpec:
    if t is None:
        return SimulationSpec()
    d = SimulationSpec()
    out = SimulationSpec(t_end=t.number("t_end", d.t_end, positive=True),
                         method=t.string("method", d.method, choices=METHODS),
                         step=t.number("step", d.step, positive=True),
                         rtol=t.number("rtol", d.rtol, positive=True),
                         atol=t.number("atol", d.atol, positive=True),
                         output_step=t.number("output_step", None, positive=True),
                         max_step=t.number("max_step", d.max_step, nonnegative=True),
                         initial_step=t.number("initial_step", d.initial_step, nonnegative=True),
                         event_tol=t.number("event_tol", d.event_tol, positive=True),
                         event_samples=t.integer("event_samples", d.event_samples, minimum=1),
                         event_resolution=t.number("event_resolution", d.event_resolution, nonnegative=True),
                         divergence_bound=t.number("divergence_bound", d.divergence_bound, positive=True),
                         zeno_window=t.number("zeno_window", d.zeno_window, nonnegative=True),
                         zeno_events=t.integer("zeno_events", d.zeno_events, minimum=1),
                         zeno_min_interval=t.number("zeno_min_interval", d.zeno_min_interval, nonnegative=True),
                         max_steps=t.integer("max_steps", None, minimum=1),
                         max_events=t.integer("max_events", d.max_events, minimum=1),
                         consensus_tol=t.number("consensus_tol", d.consensus_tol, positive=True),
                         saturate=t.boolean("saturate", d.saturate))
    if out.method == "rk4" and out.step > out.t_end:
        raise t.error("step", f"step {out.step:g} is longer than t_end {out.t_end:g}")
    t.finish()
    return out


# ---------------------------------------------------------------------------------------------
# sensing: what the controllers and triggers measure (docs/simulation.md, "Real sensors")
VELOCITY_SOURCES = ("measured", "difference")


@dataclass(frozen=True)
class SensingSpec:
    """[sensing]: Gaussian noise (standard deviations) and quantisation steps of the measured q and dq, per
    coordinate; ``velocity = "difference"``: dq from the backward difference of the measured q over ``period``."""

    noise_q: np.ndarray                   # (p,) >= 0
    noise_dq: np.ndarray                  # (p,) >= 0
    quantum_q: np.ndarray                 # (p,) > 0 where given, 0: none
    quantum_dq: np.ndarray                # (p,)
    velocity: str = "measured"
    seed: int = 0
    period: float | None = None           # None: rk4 the step h (dopri5 needs it when active)

    @property
    def active(self) -> bool:
        """Anything to measure: noise, quantisation or difference velocities (else the exact run, bit for bit)."""
        return bool(self.noise_q.any() or self.noise_dq.any() or self.quantum_q.any() or self.quantum_dq.any()
                    or self.velocity == "difference")

    def noise_q_vec(self, p: int) -> np.ndarray:
        return np.broadcast_to(self.noise_q, (p,)).astype(float)

    def noise_dq_vec(self, p: int) -> np.ndarray:
        return np.broadcast_to(self.noise_dq, (p,)).astype(float)

    def quantum_q_vec(self, p: int) -> np.ndarray:
        return np.broadcast_to(self.quantum_q, (p,)).astype(float)

    def quantum_dq_vec(self, p: int) -> np.ndarray:
        return np.broadcast_to(self.quantum_dq, (p,)).astype(float)

    def to_json(self, period: float | None = None) -> dict:
        def v(a):
            a = np.asarray(a, float)
            return float(a[0]) if np.ptp(a) == 0 else a.tolist()
        return {"noise_q": v(self.noise_q), "noise_dq": v(self.noise_dq), "quantum_q": v(self.quantum_q),
                "quantum_dq": v(self.quantum_dq), "velocity": self.velocity, "seed": int(self.seed),
                "period": period if period is not None else self.period,
                "leader": "q measured like the followers', dq known (0)"}


def parse_sensing(t: Table | None, p: int, method: str) -> SensingSpec | None:
    if t is None:
        return None

    def per_coordinate(name: str, what: str, positive: bool) -> np.ndarray:
        if not t.has(name):
            return np.zeros(p)
        raw = t.raw(name)
        if isinstance(raw, list):
            if len(raw) != p:
                raise t.error(name, f"expected a number or a list of {p} numbers (one per coordinate), "
                                    f"got a list of {len(raw)}")
            vals = [(f"{t.path(name)}[{i}]", v) for i, v in enumerate(raw)]
        else:
            vals = [(t.path(name), raw)]
        out = []
        for key, v in vals:
            x = check_number(v, key, t.sources)
            if positive and not x > 0:
                raise t.sources.error(key, f"{t.path(name)} must be > 0 (a {what}), got {x:g}")
            if not positive and x < 0:
                raise t.sources.error(key, f"{t.path(name)} must be >= 0 (a {what}), got {x:g}")
            out.append(x)
        return np.broadcast_to(np.array(out, float), (p,)).copy()

    noise_q = per_coordinate("noise_q", "standard deviation", False)
    noise_dq = per_coordinate("noise_dq", "standard deviation", False)
    quantum_q = per_coordinate("quantum_q", "quantisation step", True)
    quantum_dq = per_coordinate("quantum_dq", "quantisation step", True)
    velocity = t.string("velocity", "measured", choices=VELOCITY_SOURCES)
    seed = t.integer("seed", 0, minimum=0)
    period = t.number("period", None, positive=True)
    if velocity == "difference":
        for name, arr in (("noise_dq", noise_dq), ("quantum_dq", quantum_dq)):
            if arr.any():
                raise t.error(name, f"has no effect with velocity = \"difference\" (dq is the difference of the "
                                    f"measured q): remove it or use velocity = \"measured\"")
    t.finish()
    out = SensingSpec(noise_q=noise_q, noise_dq=noise_dq, quantum_q=quantum_q, quantum_dq=quantum_dq,
                      velocity=velocity, seed=int(seed), period=period)
    if out.active and method == "dopri5" and period is None:
        raise t.error("period", "is required with noise, quantisation or difference velocities under dopri5 "
                                "(the measurements are drawn every period)")
    return out


# ---------------------------------------------------------------------------------------------
# gain design options (elgen design; docs/gain-design.md)
GAMMA_METHODS = ("auto", "mmatrix", "lmi")
RHO3_MODES = ("schur", "sharp", "paper")
INITIAL_SETS = ("ball", "state")
CERTIFIER_KINDS = ("corollary2", "direct", "lmi")


@dataclass(frozen=True)
class DesignOptions:
    """[design]: free choices of the Appendix-B certificate and declared initial-condition bounds."""

    delta: float | None = None            # margin k_M + delta, k_m - delta (default: 0.01 k_m)
    gamma: str = "auto"                   # Γ: auto | mmatrix | lmi
    rho3: str = "schur"                   # lower bound of V in ‖v‖: schur | sharp | paper (with γ factors)
    split: float = 0.5                    # a* = (1 - split) A1, a1 = split A1 (Corollary 2)
    theta_x: float = 1.0                  # T-corner x_T = theta_x X1 (x_T = X - vartheta0)
    theta_y: float = 1.0                  # T-corner y_T = theta_y Y1 (y_T = Y - varphi0)
    optimize: bool = True                 # optimise the free choices (split, theta_x, theta_y)
    initial_set: str = "ball"             # the LMI certificate: ball (assm:IC, k_a, k_b) | state (the spec's [initial])
    certifiers: tuple = CERTIFIER_KINDS   # the arguments of Part 2 searched (docs/gain-design.md)
    lmi_weights: str = "free"             # the LMI certificate's V: free (θ, c searched) | paper (θ = c = 1)
    k_a: float | None = None              # declared ‖u_i(0)‖ <= k_a / sqrt(n)
    k_b: float | None = None              # declared ‖v_i(0)‖ <= k_b / sqrt(n)
    u_box: np.ndarray | None = None       # (p, 2) box for q_i(0) - q_0
    v_box: np.ndarray | None = None       # (p, 2) box for dq_i(0)
    given: tuple = ()                     # keys present in the spec
    key: str = "design"


def parse_certifiers(raw, error) -> tuple:
    """A list (or comma-separated string) of certifier names, each once; ``error(message)`` builds the error."""
    items = [x.strip() for x in raw.split(",")] if isinstance(raw, str) else raw
    if not isinstance(items, list) or not items or not all(isinstance(x, str) for x in items):
        raise error(f"expected a non-empty list of certifier names ({', '.join(CERTIFIER_KINDS)})")
    for x in items:
        if x not in CERTIFIER_KINDS:
            raise error(f"unknown certifier {x!r}: expected some of {', '.join(CERTIFIER_KINDS)}")
    if len(set(items)) != len(items):
        raise error(f"a certifier is listed twice: {items}")
    return tuple(items)


def parse_design(t: Table | None, p: int) -> DesignOptions:
    if t is None:
        return DesignOptions()
    d = DesignOptions()
    kw = {}
    if t.has("delta"):
        kw["delta"] = t.number("delta", nonnegative=True)
    kw["gamma"] = t.string("gamma", d.gamma, choices=GAMMA_METHODS)
    kw["rho3"] = t.string("rho3", d.rho3, choices=RHO3_MODES)
    kw["split"] = t.number("split", d.split, lo=0.0, hi=1.0, open_lo=True, open_hi=True)
    kw["theta_x"] = t.number("theta_x", d.theta_x, positive=True)
    kw["theta_y"] = t.number("theta_y", d.theta_y, positive=True)
    kw["optimize"] = t.boolean("optimize", d.optimize)
    kw["initial_set"] = t.string("initial_set", d.initial_set, choices=INITIAL_SETS)
    kw["lmi_weights"] = t.string("lmi_weights", d.lmi_weights, choices=("free", "paper"))
    if t.has("certifiers"):
        kw["certifiers"] = parse_certifiers(t.raw("certifiers"), lambda m: t.error("certifiers", m))
    for name in ("k_a", "k_b"):
        if t.has(name):
            kw[name] = t.number(name, positive=True)
    for name, declared in (("u_box", "k_a"), ("v_box", "k_b")):
        if t.has(name):
            if declared in kw:
                raise t.error(name, f"give either '{declared}' or '{name}', not both")
            box = t.matrix(name, (p, 2))
            bad = np.nonzero(box[:, 0] > box[:, 1])[0]
            if len(bad):
                i = int(bad[0])
                raise t.error(name, f"row {i}: lower bound {box[i, 0]:g} exceeds the upper bound {box[i, 1]:g}")
            kw[name] = box
    t.finish()
    return DesignOptions(**kw, given=tuple(k for k in t.data))
