"""Model properties P1–P6 (Section II-C) over an agent's operating range.

The bounds k_m, k_M (P2), k_C (P3) and k_g (P5) are estimated by multi-start local optimisation
(IPOPT through CasADi's nlpsol) of smooth reformulations on spheres, seeded by the best of a
random sample:

    k_m = min  xᵀ M(q) x       k_M = max  xᵀ M(q) x          over q in the box, ‖x‖ = 1
    k_C = max  wᵀ C(q, d) x    over q in the box, ‖d‖ = ‖x‖ = ‖w‖ = 1 (C is linear in q̇)
    k_g = max  wᵀ g(q)         over q in the box, ‖w‖ = 1

They are estimates (a local optimiser can miss the global extremum); the report gives the worst
point found and the best plain-sampling value beside it. Declared values (``[agent.bounds]``)
override the estimates, and are checked against them.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import casadi as ca
import numpy as np
import sympy as sp

from .agent import AgentModel
from .lagrange import mdot

IPOPT_OPTS = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes", "ipopt.max_iter": 300,
              "ipopt.tol": 1e-12, "ipopt.acceptable_tol": 1e-9}


@dataclass
class BoundEstimate:
    name: str                    # k_m | k_M | k_C | k_g
    estimate: float              # from the optimiser
    sampled: float               # best value of the random sample alone
    point: dict                  # where the estimate is attained: q (and dq direction for k_C)
    declared: float | None = None
    starts: int = 0

    @property
    def value(self) -> float:
        """The value later stages use: the declared one when present, else the estimate."""
        return self.declared if self.declared is not None else self.estimate

    @property
    def declared_consistent(self) -> bool:
        if self.declared is None:
            return True
        tol = 1e-9 * max(1.0, abs(self.estimate))
        if self.name == "k_m":
            return self.declared <= self.estimate + tol
        return self.declared >= self.estimate - tol

    def to_dict(self) -> dict:
        d = asdict(self)
        d["value"] = self.value
        d["declared_consistent"] = self.declared_consistent
        return d


@dataclass
class PropertyRow:
    label: str          # P1 .. P6
    name: str
    value: str
    status: str         # pass | fail | info
    detail: str = ""


@dataclass
class PropertyReport:
    model: str
    rows: list[PropertyRow] = field(default_factory=list)
    bounds: dict[str, BoundEstimate] = field(default_factory=dict)
    range_q: list = field(default_factory=list)
    range_default: bool = True

    @property
    def ok(self) -> bool:
        return all(r.status != "fail" for r in self.rows)

    def to_dict(self) -> dict:
        return {"model": self.model, "ok": self.ok, "range_q": self.range_q, "range_default": self.range_default,
                "rows": [asdict(r) for r in self.rows],
                "bounds": {k: v.to_dict() for k, v in self.bounds.items()}}


# ---------------------------------------------------------------------------------------------
def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v)
    return v / n if n > 0 else np.eye(len(v))[0]


class _Sphere:
    """max (sign=+1) or min (sign=-1) of an objective over q in a box and unit vectors."""

    def __init__(self, objective, q: ca.SX, units: list[ca.SX], lbq: np.ndarray, ubq: np.ndarray, sign: float):
        z = ca.vertcat(q, *units)
        g = ca.vertcat(*[ca.dot(u, u) - 1 for u in units])
        self.nq = q.numel()
        self.sizes = [u.numel() for u in units]
        self.solver = ca.nlpsol("s", "ipopt", {"x": z, "f": -sign * objective, "g": g}, IPOPT_OPTS)
        self.f = ca.Function("f", [z], [objective])
        inf = np.full(sum(self.sizes), np.inf)
        self.lbx = np.concatenate([lbq, -inf])
        self.ubx = np.concatenate([ubq, inf])
        self.sign = sign

    def solve(self, starts: list[np.ndarray]) -> tuple[float, np.ndarray]:
        best_val, best_z = None, None
        for z0 in starts:
            try:
                sol = self.solver(x0=z0, lbx=self.lbx, ubx=self.ubx, lbg=0, ubg=0)
            except RuntimeError:
                continue
            z = np.array(sol["x"]).ravel()
            # project back onto the constraint set before scoring, so the value is attained exactly
            z[: self.nq] = np.clip(z[: self.nq], self.lbx[: self.nq], self.ubx[: self.nq])
            k = self.nq
            for s in self.sizes:
                z[k:k + s] = _unit(z[k:k + s])
                k += s
            val = float(self.f(z))
            if best_val is None or self.sign * val > self.sign * best_val:
                best_val, best_z = val, z
        return best_val, best_z


def _with_params(expr: ca.SX, model: AgentModel, pv: np.ndarray) -> ca.SX:
    return ca.substitute(expr, model.p_sx, ca.DM(pv)) if model.n_params else expr


def estimate_bounds(model: AgentModel, *, samples: int = 2000, starts: int = 8, seed: int = 0) -> dict:
    """k_m, k_M, k_C, k_g over the operating range and every follower's parameter values."""
    rng = np.random.default_rng(seed)
    p = model.dof
    lb, ub = model.range_q[:, 0], model.range_q[:, 1]
    Q = rng.uniform(lb, ub, size=(samples, p))
    D = rng.standard_normal((samples, p))
    D /= np.linalg.norm(D, axis=1, keepdims=True)
    q, x, w, d = model.q_sx, ca.SX.sym("x", p), ca.SX.sym("w", p), ca.SX.sym("d", p)
    best: dict[str, tuple[float, dict, float]] = {}

    def keep(name, val, point, sampled, better):
        if name not in best or better(val, best[name][0]):
            best[name] = (val, point, sampled)

    for pv in model.distinct_param_rows:
        Ms = np.array(model.f_M.map(samples)(Q.T, np.tile(pv, (samples, 1)).T)).reshape(p, p, samples, order="F")
        Ms = np.moveaxis(Ms, 2, 0)
        eig = np.linalg.eigh(0.5 * (Ms + np.swapaxes(Ms, 1, 2)))
        lam, vec = eig.eigenvalues, eig.eigenvectors
        Cs = np.array(model.f_C.map(samples)(Q.T, D.T, np.tile(pv, (samples, 1)).T)).reshape(p, p, samples, order="F")
        Cs = np.moveaxis(Cs, 2, 0)
        gs = np.array(model.f_g.map(samples)(Q.T, np.tile(pv, (samples, 1)).T)).T
        Msx = _with_params(model.M_sx, model, pv)
        Csx = ca.substitute(_with_params(model.C_sx, model, pv), model.dq_sx, d)
        gsx = _with_params(model.g_sx, model, pv)
        quad = ca.dot(x, ca.mtimes(Msx, x))

        # k_m, k_M
        for name, col, sign in (("k_m", 0, -1.0), ("k_M", -1, 1.0)):
            vals = lam[:, col]
            order = np.argsort(-sign * vals)[:starts]
            z0 = [np.concatenate([Q[i], vec[i][:, col]]) for i in order]
            val, z = _Sphere(quad, q, [x], lb, ub, sign).solve(z0)
            sampled = float(vals[order[0]])
            if val is None:
                val, z = sampled, z0[0]
            keep(name, val, {"q": z[:p].tolist()}, sampled,
                 (lambda a, b: a < b) if sign < 0 else (lambda a, b: a > b))
        # k_C
        norms = np.linalg.norm(Cs, ord=2, axis=(1, 2))
        order = np.argsort(-norms)[:starts]
        z0 = []
        for i in order:
            U, S, Vt = np.linalg.svd(Cs[i])
            z0.append(np.concatenate([Q[i], D[i], Vt[0], U[:, 0]]))
        if np.max(norms) == 0.0:
            keep("k_C", 0.0, {"q": Q[0].tolist(), "dq_direction": D[0].tolist()}, 0.0, lambda a, b: a > b)
        else:
            obj = ca.dot(w, ca.mtimes(Csx, x))
            val, z = _Sphere(obj, q, [d, x, w], lb, ub, 1.0).solve(z0)
            sampled = float(norms[order[0]])
            if val is None:
                val, z = sampled, z0[0]
            keep("k_C", val, {"q": z[:p].tolist(), "dq_direction": z[p:2 * p].tolist()}, sampled,
                 lambda a, b: a > b)
        # k_g
        gn = np.linalg.norm(gs, axis=1)
        order = np.argsort(-gn)[:starts]
        if np.max(gn) == 0.0:
            keep("k_g", 0.0, {"q": Q[0].tolist()}, 0.0, lambda a, b: a > b)
        else:
            z0 = [np.concatenate([Q[i], _unit(gs[i])]) for i in order]
            val, z = _Sphere(ca.dot(w, gsx), q, [w], lb, ub, 1.0).solve(z0)
            sampled = float(gn[order[0]])
            if val is None:
                val, z = sampled, z0[0]
            keep("k_g", val, {"q": z[:p].tolist()}, sampled, lambda a, b: a > b)

    out = {}
    for name in ("k_m", "k_M", "k_C", "k_g"):
        val, point, sampled = best[name]
        out[name] = BoundEstimate(name=name, estimate=float(val), sampled=float(sampled), point=point,
                                  declared=model.bounds_declared.get(name), starts=starts)
    return out


# ---------------------------------------------------------------------------------------------
def _zero(e) -> bool:
    e = sp.expand(e)
    return e == 0 or sp.expand(sp.simplify(e)) == 0


def _symbolic_skew(model: AgentModel) -> bool | None:
    s = model.symbolic
    if s is None:
        return None
    N = mdot(s.M, s.q, s.dq) - 2 * s.C
    S = N + N.T
    return all(_zero(S[i, j]) for i in range(S.shape[0]) for j in range(i, S.shape[1]))


def _symbolic_p6(model: AgentModel) -> bool | None:
    s = model.symbolic
    if s is None:
        return None
    h = s.M * sp.Matrix(s.x) + s.C * sp.Matrix(s.y) + s.g
    R = h - (s.Y * s.theta if s.theta.shape[0] else sp.zeros(*h.shape))
    return all(_zero(r) for r in R)


def _symbolic_symmetric(model: AgentModel) -> bool | None:
    s = model.symbolic
    if s is None:
        return None
    return all(_zero(s.M[i, j] - s.M[j, i]) for i in range(s.M.shape[0]) for j in range(i + 1, s.M.shape[0]))


def numeric_checks(model: AgentModel, n: int = 200, seed: int = 1) -> dict:
    """Max residuals at random states: asymmetry of M, xᵀ(Ṁ−2C)x, and M x + C y + g − Y Θ."""
    rng = np.random.default_rng(seed)
    p = model.dof
    lb, ub = model.range_q[:, 0], model.range_q[:, 1]
    Mdot = ca.jtimes(model.M_sx, model.q_sx, model.dq_sx)
    N = Mdot - 2 * model.C_sx
    fN = ca.Function("N", [model.q_sx, model.dq_sx, model.p_sx], [N])
    asym = skew = p6 = 0.0
    for pv in model.distinct_param_rows:
        for _ in range(n):
            q = rng.uniform(lb, ub)
            dq, x, y = rng.standard_normal((3, p))
            M = model.M(q, pv)
            asym = max(asym, np.abs(M - M.T).max() / max(1.0, np.abs(M).max()))
            Nv = np.array(fN(q, dq, pv))
            skew = max(skew, abs(x @ Nv @ x) / max(1.0, np.abs(Nv).max() * (x @ x)))
            h = model.h(q, dq, x, y, pv)
            r = h - model.Y(q, dq, x, y) @ model.theta_of(pv)
            p6 = max(p6, np.abs(r).max() / max(1.0, np.abs(h).max()))
    return {"M_asymmetry": asym, "skew_residual": skew, "p6_residual": p6, "samples": n}


def check_properties(model: AgentModel, *, samples: int = 2000, starts: int = 8, seed: int = 0,
                     symbolic: bool = True) -> PropertyReport:
    bounds = estimate_bounds(model, samples=samples, starts=starts, seed=seed)
    num = numeric_checks(model)
    rep = PropertyReport(model=model.name, bounds=bounds, range_q=model.range_q.tolist(),
                         range_default=model.range_default)
    tol = 1e-10

    def sym_text(flag):
        return {True: "symbolic: exact", False: "symbolic: NOT zero", None: "symbolic: n/a"}[flag]

    # P1
    sym = _symbolic_symmetric(model) if symbolic else None
    km = bounds["k_m"]
    pd_ok = km.estimate > 0
    sym_ok = (sym is not False) and num["M_asymmetry"] < tol
    where = f"q = {np.round(km.point['q'], 4).tolist()}"
    rep.rows.append(PropertyRow(
        "P1", "M(q) symmetric positive definite",
        f"min eig {km.estimate:.6g}", "pass" if pd_ok and sym_ok else "fail",
        (f"{sym_text(sym)}; numeric asymmetry {num['M_asymmetry']:.1e}; " +
         (f"smallest eigenvalue at {where}" if pd_ok else f"M is NOT positive definite at {where}"))))
    # P2, P3, P5
    for label, names in (("P2", ("k_m", "k_M")), ("P3", ("k_C",)), ("P5", ("k_g",))):
        for nm in names:
            b = bounds[nm]
            text = {"k_m": "k_m  (M >= k_m I)", "k_M": "k_M  (M <= k_M I)",
                    "k_C": "k_C  (||C(q,dq)|| <= k_C ||dq||)", "k_g": "k_g  (||g(q)|| <= k_g)"}[nm]
            status = "pass" if b.declared_consistent else "fail"
            if nm == "k_m" and not pd_ok:
                status = "fail"
            pt = ", ".join(f"{k} = {np.round(v, 4).tolist()}" for k, v in b.point.items())
            detail = f"estimate {b.estimate:.6g} at {pt} (best of random samples {b.sampled:.6g})"
            if b.declared is not None:
                detail += (f"; declared {b.declared:.6g} is used" if b.declared_consistent else
                           f"; declared {b.declared:.6g} is contradicted by the point found")
            rep.rows.append(PropertyRow(label, text, f"{b.value:.6g}", status, detail))
    # P4
    sk = _symbolic_skew(model) if symbolic else None
    ok4 = sk is not False and num["skew_residual"] < 1e-9
    rep.rows.append(PropertyRow("P4", "Mdot - 2C skew-symmetric", f"{num['skew_residual']:.1e}",
                                "pass" if ok4 else "fail",
                                f"{sym_text(sk)}; max |x'(Mdot-2C)x| relative, {num['samples']} random states"))
    # P6
    s6 = _symbolic_p6(model) if symbolic else None
    ok6 = s6 is not False and num["p6_residual"] < 1e-9
    rep.rows.append(PropertyRow("P6", f"M x + C y + g = Y Theta  ({model.n_theta} parameters, {model.theta_source})",
                                f"{num['p6_residual']:.1e}", "pass" if ok6 else "fail",
                                f"{sym_text(s6)}; Theta = [{'; '.join(model.theta_text)}]"))
    return rep

