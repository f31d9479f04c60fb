"""Proven bounds k_m, k_M (P2), k_C (P3) and k_g (P5) of an agent over its operating range.

    k_m <= λ_min(M(q)),  λ_max(M(q)) <= k_M,  ‖C(q, q̇)‖₂ <= k_C ‖q̇‖,  ‖g(q)‖ <= k_g   for q in the box

each enclosed from both sides: the best value attained at a point (the optimiser's estimate of
``elgen check`` or a branch-and-bound sample) and the proven bound, with their relative gap. C is
linear in q̇, so k_C = max over q and unit d of σ_max(C(q, d)); d is parametrised by hyperspherical
angles φ in [0, π]^(p−1) (d and −d give the same norm), which are branched on like q.

Only the coordinates an expression depends on are branched on. A coordinate that enters M, C and g
only through sin/cos of integer multiples (elgen.proof.periodic) and whose range spans a full turn
(to the rounding of π) is taken over the whole circle, so the bound holds for every configuration;
any other coordinate needs its bounds in [agent.range].
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from flint import arb

from ..model.agent import AgentModel
from .ball import float_up
from .branch_bound import SearchResult, maximise, maximise_batched
from .enclosure import AffineEnclosure
from .errors import ProofError
from .periodic import periodic_inputs
from .eigbasis import lambda_extreme_bound
from .trig_forms import TrigForms, tensor_norm
from .trig_box import REFINE_AFTER
from .trigpoly import NotTrig

BOUND_NAMES = ("k_m", "k_M", "k_C", "k_g")
DEFAULT_BUDGET = 120.0          # seconds for all four bounds
REL_TOL = 1e-4                  # stop a bound when proven and attained agree to this
PI_UP = float_up(arb.pi())      # a float >= π: [−PI_UP, PI_UP] covers a full turn
FULL_TURN = 2 * math.pi - 1e-9  # a range at least this wide spans a period (floats round π)
SENSE = {"k_m": "lower", "k_M": "upper", "k_C": "upper", "k_g": "upper"}


@dataclass
class ProvenBound:
    """One bound enclosed from both sides: [attained, proven] (k_m: [proven, attained])."""

    name: str
    proven: float
    attained: float
    point: dict
    estimate: float | None
    boxes: int
    seconds: float
    status: str                  # converged | relaxation (k_C's unfolding converged) | budget | box_limit | unresolved
    variables: list = field(default_factory=list)   # the coordinates branched on
    declared: float | None = None
    method: str = "branch-and-bound"                 # or the structural argument that proves it
    every_q: bool = False                            # holds for every q (periodic coordinates, full turns)
    peak_mb: float = 0.0                             # largest memory of the search's processes (MB; 0: no search)
    jobs: int = 1                                    # processes that bounded its boxes

    @property
    def sense(self) -> str:
        return SENSE[self.name]

    @property
    def gap(self) -> float:
        """Relative distance between the proven bound and the attained value (0 = tight)."""
        if not math.isfinite(self.proven):
            return math.inf
        d = (self.attained - self.proven) if self.sense == "lower" else (self.proven - self.attained)
        return max(d, 0.0) / abs(self.attained) if self.attained != 0 else max(d, 0.0)

    @property
    def declared_status(self) -> str | None:
        """For a declared value: 'proven' (implied by the proven bound), 'not proven' (between the
        proven bound and the attained value) or 'contradicted' (a point violates it)."""
        if self.declared is None:
            return None
        v = self.declared
        if self.sense == "lower":
            if v > self.attained:
                return "contradicted"
            return "proven" if v <= self.proven else "not proven"
        if v < self.attained:
            return "contradicted"
        return "proven" if v >= self.proven else "not proven"

    @property
    def how(self) -> str:
        """The method in a few words (the full text is ``method``)."""
        m = self.method
        if m.startswith("structure"):
            return "structure"
        if m.startswith("quadratic storage"):
            return "storage certificate (SDP)"
        if "Christoffel" in m:
            return "Christoffel tensor of M"
        if "lifted relaxation" in m:
            return "lifted relaxation (SDP multiplier)"
        if "trigonometric" in m:
            return "trigonometric form"
        return "affine forms"

    def to_dict(self) -> dict:
        return {"name": self.name, "sense": self.sense, "estimate": self.estimate, "attained": self.attained,
                "proven": self.proven, "gap": self.gap, "boxes": self.boxes, "seconds": self.seconds,
                "status": self.status, "point": self.point, "variables": list(self.variables),
                "declared": self.declared, "declared_status": self.declared_status, "method": self.method,
                "every_q": self.every_q, "peak_mb": self.peak_mb, "jobs": self.jobs}


# ---------------------------------------------------------------------------------------------
class _Problem:
    """A maximisation over a box for elgen.proof.branch_bound: the largest eigenvalue of a symmetric
    matrix function H(z) (kind 'max'), or minus its smallest (kind 'neg_min')."""

    def __init__(self, enc: AffineEnclosure, lo, hi, kind: str):
        self.enc, self.lo, self.hi, self.kind = enc, np.asarray(lo, float), np.asarray(hi, float), kind

    def value(self, z):
        lam = np.linalg.eigvalsh(self.enc.value(z))
        return -float(lam[0]) if self.kind == "neg_min" else float(lam[-1])

    def bound(self, lo, hi):
        parts = self.enc.parts(lo, hi)
        Hc = self.enc.value(0.5 * (lo + hi))
        if self.kind == "neg_min":
            b, score = lambda_extreme_bound(parts, Hc, upper=False)
            return -b, score
        return lambda_extreme_bound(parts, Hc, upper=True)


def jordan_wielandt(A: ca.SX) -> ca.SX:
    """[[0, A], [Aᵀ, 0]]: its largest eigenvalue is σ_max(A) (for a column g: ‖g‖)."""
    r, c = A.size1(), A.size2()
    return ca.vertcat(ca.horzcat(ca.SX(r, r), A), ca.horzcat(A.T, ca.SX(c, c)))


def hypersphere(phi: ca.SX, p: int) -> ca.SX:
    """Unit vector of R^p from p − 1 angles: d_1 = cos φ_1, d_2 = sin φ_1 cos φ_2, …, d_p = Π sin φ_j."""
    if p == 1:
        return ca.SX(ca.DM([1.0]))
    out, s = [], ca.SX(1.0)
    for j in range(p - 1):
        out.append(s * ca.cos(phi[j]))
        s = s * ca.sin(phi[j])
    out.append(s)
    return ca.vertcat(*out)


def angles_of(d: np.ndarray) -> np.ndarray:
    """Inverse of ``hypersphere`` (up to the sign of d), angles in [0, π]."""
    d = np.asarray(d, float)
    d = d / np.linalg.norm(d)
    p = d.size
    if p == 1:
        return np.zeros(0)
    if math.atan2(d[-1], d[-2]) < 0:
        d = -d
    phi = np.empty(p - 1)
    for j in range(p - 1):
        phi[j] = math.atan2(np.linalg.norm(d[j + 1:]), d[j])
    phi[-1] = math.atan2(d[-1], d[-2])
    return phi


def operating_box(model: AgentModel, periodic: list[bool]) -> tuple[np.ndarray, np.ndarray]:
    """The q box of the proof: [agent.range] q, a full turn for periodic coordinates that span one."""
    rq = np.array(model.range_q, float)
    lo, hi = rq[:, 0].copy(), rq[:, 1].copy()
    for k, per in enumerate(periodic):
        if per and (model.range_default or hi[k] - lo[k] >= FULL_TURN):
            lo[k], hi[k] = -PI_UP, PI_UP
        elif model.range_default:
            raise ProofError(f"coordinate '{model.coordinates[k]}' has no bounds in [agent.range] q and is not "
                             "periodic (it enters M, C or g other than through sin/cos of integer multiples): "
                             "give its range to prove bounds over it", key="agent.range.q")
    return lo, hi


def _dependent(expr: ca.SX, q: ca.SX) -> list[int]:
    return [k for k in range(q.numel()) if ca.depends_on(expr, q[k])]


class AgentBounds:
    """The four bound problems of one agent model for one row of parameter values."""

    def __init__(self, model: AgentModel, params: np.ndarray):
        self.model = model
        self.params = np.asarray(params, float)
        p = model.dof
        sub = (lambda e: ca.substitute(e, model.p_sx, ca.DM(params))) if model.n_params else (lambda e: e)
        self.M, self.C, self.g = sub(model.M_sx), sub(model.C_sx), sub(model.g_sx)
        q, dq = model.q_sx, model.dq_sx
        where = f"agent '{model.name}'"
        f_all = ca.Function("MCg", [q, dq], [ca.vec(self.M), ca.vec(self.C), self.g])
        from .sx_arb import check_supported
        check_supported(f_all, f"M, C, g of {where}")
        self.periodic = periodic_inputs(f_all, 0)
        self.lo, self.hi = operating_box(model, self.periodic)
        self.full_turn = [bool(lo <= -math.pi and hi >= math.pi) for lo, hi in zip(self.lo, self.hi)]
        self.where = where
        self.phi = ca.SX.sym("phi", max(p - 1, 0))
        self.p = p
        self.trig = TrigForms(self.M, self.C, self.g, q, dq)
        self.f_M = ca.Function("Mf", [q], [ca.densify(self.M)])
        self.f_g = ca.Function("gf", [q], [ca.densify(self.g)])
        self._f_Cj = None                                       # ∂vec(C)/∂q̇, formed when k_C needs it
        self._christoffel = None

    def christoffel(self):
        """(elgen.proof.christoffel.Christoffel of M's exact series, δ >= sup ‖C − C_c‖) when M is an exact
        trigonometric polynomial and C is its Christoffel form (to rounding); else (None, reason)."""
        if self._christoffel is None:
            from .christoffel import Christoffel, christoffel_defect
            H = self.trig.matrix("k_M")
            if H is None:
                self._christoffel = (None, self.trig.reason.get("k_M", "M has no exact trigonometric form"))
            else:
                why = "C is not linear and homogeneous in q̇"
                try:
                    delta = christoffel_defect(*self.trig.mc_walk())
                except NotTrig as exc:
                    delta, why = math.inf, str(exc)
                scale = max(float(np.abs(H.w).sum()), 1.0)
                if delta <= CHRISTOFFEL_DEFECT * scale:
                    self._christoffel = (Christoffel(H, self.p, order=CHRISTOFFEL_ORDER), delta)
                else:
                    self._christoffel = (None, why if delta == math.inf else
                                         f"C differs from the Christoffel form of M by up to {delta:.3g}")
        return self._christoffel

    def _vars(self, expr: ca.SX) -> tuple[list[int], ca.SX]:
        q = self.model.q_sx
        dep = _dependent(expr, q)
        z = ca.vertcat(*[q[k] for k in dep]) if dep else ca.SX(0, 1)
        return dep, z

    def problem(self, name: str) -> tuple[_Problem, list[int], list[str]]:
        m = self.model
        if name in ("k_m", "k_M"):
            dep, z = self._vars(self.M)
            enc = AffineEnclosure(self.M, z, f"M(q) of {self.where}")
            kind = "neg_min" if name == "k_m" else "max"
            return _Problem(enc, self.lo[dep], self.hi[dep], kind), dep, [m.coordinates[k] for k in dep]
        if name == "k_g":
            dep, z = self._vars(self.g)
            enc = AffineEnclosure(jordan_wielandt(self.g), z, f"g(q) of {self.where}")
            return _Problem(enc, self.lo[dep], self.hi[dep], "max"), dep, [m.coordinates[k] for k in dep]
        Cd = ca.substitute(self.C, m.dq_sx, hypersphere(self.phi, self.p))
        dep, zq = self._vars(Cd)
        z = ca.vertcat(zq, self.phi)
        enc = AffineEnclosure(jordan_wielandt(Cd), z, f"C(q, dq) of {self.where}")
        lo = np.concatenate([self.lo[dep], np.zeros(self.p - 1)])
        hi = np.concatenate([self.hi[dep], np.full(self.p - 1, math.pi)])
        names = [m.coordinates[k] for k in dep] + [f"phi{j + 1}" for j in range(self.p - 1)]
        return _Problem(enc, lo, hi, "max"), dep, names

    def true_value(self, name: str, q: np.ndarray) -> tuple[float, np.ndarray | None]:
        """The bound's function at q in floats (k_m as −λ_min); k_C also returns the direction of q̇."""
        if name in ("k_m", "k_M"):
            lam = np.linalg.eigvalsh(np.array(self.f_M(q), float))
            return (-float(lam[0]) if name == "k_m" else float(lam[-1])), None
        if name == "k_g":
            return float(np.linalg.norm(np.array(self.f_g(q), float))), None
        v, d = tensor_norm(self.c_slices(q))
        return v, d

    def c_slices(self, q: np.ndarray) -> np.ndarray:
        """C_j(q) stacked (p x p x p, C(q, d) = Σ_j d_j C_j(q)) in floats."""
        if self._f_Cj is None:
            m = self.model
            self._f_Cj = ca.Function("Cjf", [m.q_sx], [ca.densify(ca.jacobian(ca.vec(self.C), m.dq_sx))])
        J = np.array(self._f_Cj(q), float)                      # vec(C) x p, column-major vec
        return np.stack([J[:, j].reshape(self.p, self.p, order="F") for j in range(self.p)])

    def in_box(self, q: np.ndarray) -> np.ndarray | None:
        """q as a point of the proof's box (full-turn coordinates wrapped into it), or None if outside."""
        if q.size != self.p:
            return None
        q = q.copy()
        for k in range(self.p):
            if self.full_turn[k]:
                q[k] = math.remainder(q[k], 2 * math.pi)
        return q if np.all((q >= self.lo) & (q <= self.hi)) else None

    def full_q(self, dep: list[int], z: np.ndarray) -> np.ndarray:
        q = 0.5 * (self.lo + self.hi)
        q[dep] = z[:len(dep)]
        return q


def _seed(name: str, est, bounds: AgentBounds, dep: list[int]) -> list:
    """The optimiser's estimate as an attained value for the search (k_m is searched as max of −λ_min)."""
    if est is None:
        return []
    v = float(est.estimate)
    q = np.asarray(est.point.get("q", bounds.full_q(dep, np.zeros(len(dep)))), float)
    z = q[dep]
    if name == "k_C":
        d = est.point.get("dq_direction")
        z = np.concatenate([z, angles_of(d) if d is not None else np.zeros(bounds.p - 1)])
    return [(-v if name == "k_m" else v, z)]


def _point(name: str, bounds: AgentBounds, dep: list[int], z: np.ndarray) -> dict:
    q = bounds.full_q(dep, z)
    out = {"q": q.tolist()}
    if name == "k_C":
        phi = z[len(dep):]
        d = np.array(ca.Function("d", [bounds.phi], [hypersphere(bounds.phi, bounds.p)])(phi)).ravel() \
            if bounds.p > 1 else np.ones(1)
        out["dq_direction"] = d.tolist()
    return out


TRIG_METHOD = {
    "k_M": "branch-and-bound on the exact trigonometric form of M (second-order Taylor)",
    "k_m": "branch-and-bound on the exact trigonometric form of M (second-order Taylor)",
    "k_g": "branch-and-bound on the exact trigonometric form of g(q)ᵀg(q)",
    "k_C": "branch-and-bound on the exact trigonometric form of Σ_j C_jᵀC_j (k_C <= its λ_max^½)",
}
CHRISTOFFEL_METHOD = ("branch-and-bound on the Christoffel tensor of M's exact trigonometric form (k_C <= "
                      "σ_max of its unfolding; local expansion in sin/cos of the offsets)")
CHRISTOFFEL_ORDER = 3     # the tensor's expansion order on boxes (M's is one more)
CHRISTOFFEL_DEFECT = 1e-9 # a C within this (relative to Σ|M's coefficients|) of M's Christoffel form takes that path
UNFOLDING_TOL = 1e-3
LIFTED_SHARE = 0.6        # k_C: the part of its budget the lifted relaxation may use (the unfolding gets the rest)
LIFTED_ENOUGH = 0.01      # ... and the unfolding is not searched when the lifted bound is within 1 % of k_C attained
                          # (or was part of the lifted search's minimum)
LIFTED_ROUNDS = 4         # ... and it places at most this many multipliers
LIFTED_SAMPLES = 256      # random configurations among which the multiplier's point is sought
LIFTED_METHOD = ("branch-and-bound on the exact trigonometric form of K R Kᵀ, the lifted relaxation with an SDP "
                 "multiplier (elgen.proof.lifted: k_C² <= m λ_max(K R Kᵀ))")
SMALL_EXACT_DIM = 4       # k_C: the exact search over q and the q̇ direction is also run up to this many variables


class _TrigProblem:
    uses_threshold = True

    def __init__(self, H, lo, hi):
        self.H, self.lo, self.hi = H, lo, hi

    def prepare(self):
        self.H.kernel                      # compiled and laid out once, before the workers fork
        if self.H.refines:
            self.H.expansion

    def bound_batch(self, lo, hi, threshold=None, searched=0):
        return self.H.bound(lo, hi, threshold, searched)


class _ChristoffelProblem:
    """max of σ_max(B(q))² (B the unfolding of the Christoffel tensor; elgen.proof.christoffel) over a box."""

    def __init__(self, ch, lo, hi):
        self.ch, self.lo, self.hi = ch, lo, hi

    def bound_batch(self, lo, hi):
        ub, score, T = self.ch.bound(lo, hi)
        p = T.shape[1]
        val = np.linalg.svd(T.reshape(T.shape[0], p * p, p), compute_uv=False)[:, 0] ** 2
        return ub, score, 0.5 * (lo + hi), val


def _sqrt_up(x: float) -> float:
    return float_up(arb(max(float(x), 0.0)).sqrt()) if math.isfinite(x) else math.inf


def _worst_c_point(bnd: "AgentBounds", cands: list, samples: int = LIFTED_SAMPLES) -> np.ndarray:
    """A q near the largest ‖C(q, d)w‖ over unit d, w: the best of ``cands`` and of random samples in the box
    (a fixed seed), polished by Nelder–Mead (the lifted relaxation's multiplier is chosen there)."""
    from scipy.optimize import minimize
    rng = np.random.default_rng(0)
    pts = list(cands) + list(rng.uniform(bnd.lo, bnd.hi, size=(samples, bnd.p)))
    fast = lambda q: tensor_norm(bnd.c_slices(q), starts=2, iters=40)[0]
    q0 = max(pts, key=fast)
    res = minimize(lambda q: -fast(np.clip(q, bnd.lo, bnd.hi)), q0, method="Nelder-Mead",
                   options={"maxiter": 60 * bnd.p, "xatol": 1e-6, "fatol": 1e-9})
    q1 = np.clip(res.x, bnd.lo, bnd.hi)
    return q1 if fast(q1) >= fast(q0) else q0


class _MinTrigProblem:
    """max of f(z) = min_k s_k λ_max(H_k(z)) over boxes, each H_k a TrigMatrix and s_k > 0 (a float, the bound
    rounded up after scaling): every s_k λ_max(H_k) bounds k_C² (elgen.proof.lifted), so f does too."""
    uses_threshold = True

    def __init__(self, parts, lo, hi):
        self.parts, self.lo, self.hi = list(parts), lo, hi

    def prepare(self):
        for H, _ in self.parts:
            H.kernel

    def bound_batch(self, lo, hi, threshold=None, searched=0):
        best_ub = best_score = best_val = c = None
        for H, s in self.parts:
            ub, score, c, lam = H.bound(lo, hi, None if threshold is None else threshold / s, searched)
            ub = np.where(np.isfinite(ub), ub * s * (1 + 4 * 2.0 ** -52) + 1e-300, np.inf)   # s·ub rounded up
            val = lam * s
            if best_ub is None:
                best_ub, best_score, best_val = ub, score, val
                continue
            take = ub < best_ub
            best_ub = np.where(take, ub, best_ub)
            best_score = np.where(take[:, None], score, best_score)
            best_val = np.minimum(best_val, val)
        return best_ub, best_score, c, best_val


@dataclass
class _Lifted:
    result: SearchResult         # in k_C² units
    points: list                 # where multipliers were placed and where the search ended
    how: str                     # the multipliers, for the method's text
    with_unfolding: bool         # the unfolding was part of the minimum searched
    attained: float              # the largest k_C attained at those points and the candidates

    @property
    def enough(self) -> bool:
        """Converged and within LIFTED_ENOUGH of the value attained, or holding the unfolding already: the
        unfolding's own search cannot matter."""
        return self.result.status == "converged" and (
            self.with_unfolding or _sqrt_up(self.result.proven) <= (1 + LIFTED_ENOUGH) * self.attained)


def _lifted_search(bnd: "AgentBounds", H, share: float, cands: list, tol: float, progress, jobs: int):
    """k_C² by the lifted relaxation (elgen.proof.lifted), or None when no multiplier is found or proven.

    Round 1 searches m λ_max(K R Kᵀ) for the multiplier at the worst configuration found. When that is not
    within LIFTED_ENOUGH of the value attained, each further round adds a multiplier where the last search's
    maximum was and searches the minimum of all of them and of the unfolding Σ_j C_jᵀC_j (never worse than it on
    the same boxes), up to LIFTED_ROUNDS rounds."""
    from . import lifted
    t0 = time.perf_counter()
    lo, hi = bnd.lo[H.dep], bnd.hi[H.dep]
    points, parts, ms = [], [], []
    q_next = _worst_c_point(bnd, cands)
    best_v = max([bnd.true_value("k_C", q)[0] for q in cands + [q_next]])
    out, boxes = None, 0
    for rnd in range(LIFTED_ROUNDS):
        mult = lifted.find_multiplier(bnd.c_slices(q_next))
        if mult is not None:
            W = bnd.trig.weighted(mult.R)
            if list(W.dep) == list(H.dep):
                parts.append((W, mult.m))
                ms.append(mult.m)
        points.append(q_next)
        if not parts:
            return None
        left = share - (time.perf_counter() - t0)
        if left <= 0 and out is not None:
            break
        last = rnd == LIFTED_ROUNDS - 1
        budget = max(left if last else left / 2, 1e-3)
        search = parts if rnd == 0 else parts + [(H, 1.0)]
        if progress:
            progress(f"proving k_C by the lifted relaxation, round {rnd + 1}: {len(parts)} multiplier(s)"
                     f"{' and the unfolding' if rnd else ''}, {sum(W.T for W, _ in search)} terms, budget {budget:.3g} s")
        prob = _MinTrigProblem(search, lo, hi)
        z = q_next[H.dep]
        seed = float(prob.bound_batch(z[None], z[None])[3][0])
        res = maximise_batched(prob, budget=budget, rel_tol=tol, seeds=[(seed, z)], jobs=jobs)
        boxes += res.boxes
        if out is None or res.proven < out.proven:
            out = res
        q_next = bnd.full_q(list(H.dep), res.point)
        v = bnd.true_value("k_C", q_next)[0]
        best_v = max(best_v, v)
        if out.status == "converged" and _sqrt_up(out.proven) <= (1 + LIFTED_ENOUGH) * best_v:
            break
    points.append(q_next)
    with_unfolding = len(points) > 2
    how = (f"{len(ms)} multiplier(s), m = {', '.join(f'{m:.6g}' for m in ms)}"
           + ("; the minimum with the unfolding Σ_j C_jᵀC_j" if with_unfolding else ""))
    res = SearchResult(attained=out.attained, point=out.point, proven=out.proven, boxes=boxes,
                       seconds=time.perf_counter() - t0, status=out.status, worst_box=out.worst_box,
                       peak_mb=out.peak_mb, open_max=out.open_max, jobs=out.jobs)
    return _Lifted(res, points, how, with_unfolding, best_v)


def _trig_search(name: str, bnd: "AgentBounds", share: float, est, rel_tol: float, progress, jobs: int = 1,
                 lifted: bool = True):
    """The bound from the exact trigonometric form (elgen.proof.trig_forms; for k_C, when C's unfolding is
    too large, the Christoffel tensor of M's form, elgen.proof.christoffel), or None when there is none.
    ``lifted``: for k_C, also the lifted relaxation (elgen.proof.lifted; not for small agents, whose exact search
    over q and the direction of q̇ follows). Returns (SearchResult in the bound's own units, k_m negated; dep;
    variable names; method)."""
    t0 = time.perf_counter()
    H = bnd.trig.matrix(name)
    method = TRIG_METHOD[name]
    delta = 0.0
    if H is None and name == "k_C":
        ch, delta = bnd.christoffel()
        if ch is None:
            return None
        problem = _ChristoffelProblem(ch, bnd.lo[ch.dep], bnd.hi[ch.dep])
        dep, terms = list(ch.dep), ch.M.T
        method = CHRISTOFFEL_METHOD
        value_at = lambda z: float(np.linalg.svd(ch.local(z[None], z[None])[1].reshape(ch.p * ch.p, ch.p),
                                                 compute_uv=False)[0] ** 2)
    elif H is None:
        return None
    else:
        problem = _TrigProblem(H, bnd.lo[H.dep], bnd.hi[H.dep])
        dep, terms = list(H.dep), H.T
        if H.kernel is not None:
            method += "; Taylor bounds by the compiled C kernel"
        method_refined = method + "; boxes near the settling level bounded again by its exact local expansion in sin/cos"
        value_at = lambda z: float(np.linalg.eigvalsh(H.value(z)[0])[-1])
    share = max(share - (time.perf_counter() - t0), 1e-3)      # forming the series counts against the budget
    vnames = [bnd.model.coordinates[k] for k in dep]
    if progress:
        progress(f"proving {name} over {', '.join(vnames) or 'no coordinates'} ({method.split(' (')[0]}, "
                 f"{terms} terms, budget {share:.3g} s{f', {jobs} processes' if jobs > 1 else ''})")
    seeds, cands = [], []
    q_est = None if est is None or est.point.get("q") is None else bnd.in_box(np.asarray(est.point["q"], float))
    if q_est is not None:
        seeds.append((value_at(q_est[dep]), q_est[dep]))
        cands.append(q_est)
    # k_C: the unfolding's own maximum is refined to UNFOLDING_TOL only (it exceeds k_C by more than that)
    tol = max(rel_tol, UNFOLDING_TOL) if name == "k_C" else rel_tol
    lift = None
    if lifted and name == "k_C" and H is not None:        # the lifted relaxation first, the unfolding with what it leaves
        t1 = time.perf_counter()
        lift = _lifted_search(bnd, H, share * LIFTED_SHARE, cands, tol, progress, jobs)
        share = max(share - (time.perf_counter() - t1), 1e-3)
    if lift is not None:
        cands.extend(lift.points)
    if lift is not None and lift.enough:         # the unfolding's own search cannot matter
        res = lift.result
        method = f"{LIFTED_METHOD} ({lift.how})"
    else:
        res = maximise_batched(problem, budget=share, rel_tol=tol, seeds=seeds, jobs=jobs)
        if H is not None and H.refines and res.boxes > REFINE_AFTER:
            method = method_refined
        if lift is not None:
            lres = lift.result
            if lres.proven < res.proven:
                method = f"{LIFTED_METHOD} ({lift.how}); the unfolding Σ_j C_jᵀC_j gave {_sqrt_up(res.proven):.6g}"
                res = SearchResult(attained=lres.attained, point=lres.point, proven=lres.proven,
                                   boxes=lres.boxes + res.boxes, seconds=lres.seconds + res.seconds,
                                   status=lres.status, worst_box=lres.worst_box, peak_mb=max(lres.peak_mb, res.peak_mb),
                                   open_max=max(lres.open_max, res.open_max), jobs=max(lres.jobs, res.jobs))
            else:
                res.boxes += lres.boxes
                res.seconds += lres.seconds
    root = name in ("k_C", "k_g")
    proven = _sqrt_up(res.proven) if root else res.proven
    if method == CHRISTOFFEL_METHOD:                  # a search ended early can be above the coefficients' bound
        glob = ch.coefficient_bound()
        if glob < proven:
            method += f"; capped by the bound from |c|'s coefficients, {glob:.6g} (the search reached {proven:.6g})"
            proven = glob
    if delta:
        proven = float_up(arb(proven) + arb(delta))          # C = C_c + ΔC: ‖C(q, d)‖ <= ‖C_c(q, d)‖ + δ
    cands.insert(0, bnd.full_q(dep, res.point))
    best = None
    for q in cands:
        v, d = bnd.true_value(name, q)
        if best is None or v > best[0]:
            best = (v, d, q)
    v, d, q = best
    z = q[dep]
    if name == "k_C":
        z = np.concatenate([z, angles_of(d)])
    status = res.status
    if name == "k_C" and status == "converged" and (proven - v) > rel_tol * abs(v):
        status = "relaxation"              # the relaxation's maximum is proven; the rest of the gap is the relaxation's
    return SearchResult(attained=v, point=z, proven=proven, boxes=res.boxes, seconds=res.seconds,
                        status=status, worst_box=res.worst_box, peak_mb=res.peak_mb, open_max=res.open_max,
                        jobs=res.jobs), dep, vnames, method


STRUCTURE_ENOUGH = 0.05   # a structural k_m within 5 % of the attained value ends the search for k_m
STORAGE_ENOUGH = 1e-3     # a storage certificate of k_M / k_m within this of the value attained ends their search
STORAGE_SPLIT = 0.5       # ... else certificates on sub-boxes may use this part of the bound's budget first
STORAGE_METHOD = ("quadratic storage of the kinetic energy, joint by joint (elgen.proof.storage: an SDP chooses "
                  "it, 1-D checks in ball arithmetic prove it)")


def _storage_bound(name: str, bnd: AgentBounds, storage, est, progress, share: float = 0.0):
    """(SearchResult in the bound's own units, k_m negated, over q_2..q_p; or None) and a note, from a storage
    certificate (elgen.proof.storage). Its attained value: the better of the estimate's point and the certificate's
    witness."""
    t0 = time.perf_counter()
    try:
        cs = storage(bnd.params, bnd.lo, bnd.hi)
    except ValueError as exc:
        return None, str(exc)
    if cs is None:
        return None, "not a revolute chain"
    rng = np.random.default_rng(7)
    for q in rng.uniform(bnd.lo, bnd.hi, (8, bnd.p)):           # the certificate's M is the model's M
        Mm = np.asarray(bnd.f_M(q), float)
        if np.abs(cs.M(q) - Mm).max() > 1e-10 * max(np.abs(Mm).max(), 1.0):
            return None, "the chain's M differs from the model's"
    if progress:
        progress(f"proving {name} by a quadratic storage of the kinetic energy ({bnd.p} joints)")
    sign = -1.0 if name == "k_m" else 1.0
    att = None if est is None else float(est.estimate)
    sb, _, q_w, boxes = cs.prove_split("upper" if name == "k_M" else "lower", budget=STORAGE_SPLIT * share,
                                       tol=STORAGE_ENOUGH, attained=att, progress=progress)
    if not sb.ok:
        return None, f"the storage certificate failed: {sb.reason}"
    dep = list(range(1, bnd.p)) if bnd.p > 1 else [0]
    cands = [q_w]                                                # where the storage's conditions bind
    if est is not None and est.point.get("q") is not None:
        q_est = bnd.in_box(np.asarray(est.point["q"], float))
        if q_est is not None:
            cands.append(q_est)
    lam = [np.linalg.eigvalsh(np.asarray(bnd.f_M(q), float)) for q in cands]
    vals = [sign * float(x[0] if name == "k_m" else x[-1]) for x in lam]          # the model's own M
    best = int(np.argmax(vals))
    res = SearchResult(attained=vals[best], point=np.asarray(cands[best], float)[dep],
                       proven=sign * sb.proven, boxes=sb.intervals, seconds=time.perf_counter() - t0,
                       status="converged")
    split = f", on {boxes} sub-boxes of the range" if boxes > 1 else ""
    return res, f"{STORAGE_METHOD}; {sb.rounds} SDP solves, {sb.intervals} intervals{split}"


def _search_task(name: str, bnd: AgentBounds, share: float, est, rel_tol: float, progress, jobs: int):
    """One bound of one parameter row by branch-and-bound: ((SearchResult, bnd, dep, names), method)."""
    t0 = time.perf_counter()
    exact_too = name == "k_C" and len(_dependent(bnd.C, bnd.model.q_sx)) + bnd.p - 1 <= SMALL_EXACT_DIM
    trig = _trig_search(name, bnd, share * (0.5 if exact_too else 1.0), est, rel_tol, progress, jobs,
                        lifted=not exact_too)
    if trig is not None:
        res, dep, vnames, method = trig
        if res.gap <= rel_tol or not exact_too:
            return (res, bnd, dep, vnames), method
    prob, odep, onames = bnd.problem(name)
    rest = max(share - (time.perf_counter() - t0), 1e-3)
    if progress:
        progress(f"proving {name} over {', '.join(onames) or 'no coordinates'} (budget {rest:.3g} s)")
    old = maximise(prob, budget=rest, rel_tol=rel_tol, seeds=_seed(name, est, bnd, odep))
    if trig is None:
        return (old, bnd, odep, onames), "branch-and-bound"
    # both ran (k_C of a small agent): the better proven bound, the larger value attained
    src = old if old.attained >= res.attained else res
    both = SearchResult(attained=src.attained, point=src.point, proven=min(res.proven, old.proven),
                        boxes=res.boxes + old.boxes, seconds=res.seconds + old.seconds,
                        status=(old if old.proven <= res.proven else res).status, peak_mb=res.peak_mb,
                        jobs=res.jobs)
    if old.proven <= res.proven:
        method = "branch-and-bound"
    return (both, bnd, odep if src is old else dep, onames if src is old else vnames), method


def prove_bounds(model: AgentModel, *, budget: float = DEFAULT_BUDGET, estimates: dict | None = None,
                 rel_tol: float = REL_TOL, names=BOUND_NAMES, progress=None,
                 floors: dict | None = None, jobs: int = 1, storage=None) -> dict[str, ProvenBound]:
    """Proven k_m, k_M, k_C, k_g over the operating range and every follower's parameter values.

    ``budget``: wall-time seconds for all of them (a bound that finishes early leaves its time to the
    next); ``estimates``: BoundEstimate's of elgen check (attained values, and the points to report);
    ``floors``: {'k_m': (value, reason)} proven otherwise (elgen.proof.structure): the result is the
    better of it and the branch-and-bound, and the search is skipped when it is within 5 % already;
    ``jobs``: processes that bound boxes in the searches on exact trigonometric forms (elgen.proof.pool);
    ``storage``: for a revolute chain, (params, lo, hi) -> elgen.proof.storage.ChainStorage: k_M and k_m are then
    proven by its certificate first, and searched only when it is not within STORAGE_ENOUGH of the value attained.
    """
    if not (isinstance(jobs, int) and jobs >= 1):
        raise ProofError(f"the number of processes must be a positive integer, got {jobs!r}", key="--jobs")
    if not (isinstance(budget, (int, float)) and math.isfinite(budget) and budget > 0):
        raise ProofError(f"the budget must be a positive number of seconds, got {budget!r}", key="--budget")
    start = time.perf_counter()
    rows = model.distinct_param_rows
    per_row = [AgentBounds(model, pv) for pv in rows]
    order = [n for n in ("k_g", "k_m", "k_M", "k_C") if n in names]
    floors = dict(floors or {})
    structural = {}
    if "k_m" in floors and estimates is not None and estimates.get("k_m") is not None and storage is None:
        v, why = floors["k_m"]
        att = float(estimates["k_m"].estimate)
        if v <= att and (att - v) <= STRUCTURE_ENOUGH * abs(att):
            structural["k_m"] = ProvenBound(
                name="k_m", proven=float(v), attained=att, point=dict(estimates["k_m"].point), estimate=att,
                boxes=0, seconds=0.0, status="converged", variables=[], declared=model.bounds_declared.get("k_m"),
                method=f"structure: {why}", every_q=True)
            order.remove("k_m")
    tasks = [(n, b) for n in order for b in per_row]
    results: dict[str, list[tuple[SearchResult, AgentBounds, list[int], list[str]]]] = {n: [] for n in order}
    methods: dict[str, str] = {}
    for i, (name, bnd) in enumerate(tasks):
        left = budget - (time.perf_counter() - start)
        share = max(left, 0.0) / (len(tasks) - i)
        est = None if estimates is None else estimates.get(name)
        cert = None
        if storage is not None and name in ("k_M", "k_m"):
            cert, note = _storage_bound(name, bnd, storage, est, progress, share)
            if cert is not None:
                dep_c = list(range(1, bnd.p)) if bnd.p > 1 else [0]      # M does not depend on q_1
                entry_c = (cert, bnd, dep_c, [bnd.model.coordinates[k] for k in dep_c])
                if cert.gap <= STORAGE_ENOUGH:
                    methods[name] = note
                    results[name].append(entry_c)
                    continue
                share = max(share - cert.seconds, 1e-3)
            elif progress:
                progress(f"{name}: no storage certificate ({note}); searching")
        entry, method = _search_task(name, bnd, share, est, rel_tol, progress, jobs)
        if cert is not None:
            res = entry[0]
            if cert.proven < res.proven:                  # the certificate is the better bound
                if res.attained > cert.attained:
                    cert.attained, cert.point = res.attained, bnd.full_q(entry[2], res.point)[entry_c[2]]
                cert.boxes += res.boxes
                cert.seconds += res.seconds
                entry, method = entry_c, f"{note} (the search reached {(-1 if name == 'k_m' else 1) * res.proven:.6g})"
            else:
                res.seconds += cert.seconds
                method += f" (the storage certificate gave {(-1 if name == 'k_m' else 1) * cert.proven:.6g})"
        methods[name] = method
        results[name].append(entry)
    out = {}
    for name in [n for n in BOUND_NAMES if n in order or n in structural]:
        if name in structural:
            out[name] = structural[name]
            continue
        worst = max(results[name], key=lambda r: r[0].proven)        # every row must satisfy the bound
        best = max(results[name], key=lambda r: r[0].attained)
        res, bnd, dep, vnames = worst
        sign = -1.0 if name == "k_m" else 1.0
        status = worst[0].status if worst[0].status != "converged" else \
            next((r[0].status for r in results[name] if r[0].status != "converged"), "converged")
        est = None if estimates is None else estimates.get(name)
        out[name] = ProvenBound(
            name=name, proven=sign * res.proven, attained=sign * best[0].attained,
            point=_point(name, best[1], best[2], best[0].point), estimate=None if est is None else float(est.estimate),
            boxes=sum(r[0].boxes for r in results[name]), seconds=sum(r[0].seconds for r in results[name]),
            status=status, variables=vnames, declared=model.bounds_declared.get(name),
            method=methods.get(name, "branch-and-bound"),
            every_q=all(b.full_turn[k] for r in results[name] for b, dep in [(r[1], r[2])] for k in dep),
            peak_mb=max(r[0].peak_mb for r in results[name]), jobs=max(r[0].jobs for r in results[name]))
        if name in floors and floors[name][0] > out[name].proven:       # only k_m has a floor
            out[name].proven = float(floors[name][0])
            out[name].method = f"structure: {floors[name][1]} (branch-and-bound reached {sign * res.proven:.6g})"
    return out
