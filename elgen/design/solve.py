"""Numbers from the chain: the smallest certified μ, the largest certified β1, β2, and the best free
choices (split, θx, θy) for given gains.

Each search is (1) a vectorised scan over a grid of free choices and of the scalar searched,
(2) a polish with IPOPT (``nlpsol``) on the chain's CasADi expressions, with the free choices as
variables, (3) bisection on the scalar at the final choices, so that the value returned satisfies
every row and a relative step of 10⁻⁶ past it breaks one (the rows are monotone in μ and β there).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from .chain import CHOICES, DATA, Chain

MU_SPAN = 1e6                 # μ is searched in (μ_lo, μ_lo·MU_SPAN], μ_lo = max(μ*_4, μ*_5)
GRID_SPLIT = (0.3, 0.6, 0.85, 0.97, 0.995)
GRID_TX = tuple(np.geomspace(0.3, 1000.0, 12))
GRID_TY = tuple(np.geomspace(1e-4, 1.0, 7))
BOUNDS_Z = {"split": (-12.0, 12.0), "theta_x": (np.log(1e-3), np.log(1e6)), "theta_y": (np.log(1e-8), np.log(1e3))}
REL_TOL = 1e-13
IPOPT_OPTS = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes", "ipopt.max_iter": 300,
              "ipopt.tol": 1e-12, "ipopt.acceptable_tol": 1e-9, "show_eval_warnings": False}


@dataclass(frozen=True)
class Search:
    """Result of a search: ``value`` (μ_min or β_max; inf / 0 when nothing is certified), the gains and
    free choices at which every row holds (None when not found), and how it was found."""

    value: float
    gains: tuple | None
    choices: tuple | None
    found: bool
    method: str


@lru_cache(maxsize=None)
def chain_for(rho3: str) -> Chain:
    return Chain(rho3)


def _choices_from_z(z):
    return [1 / (1 + ca.exp(-z[0])), ca.exp(z[1]), ca.exp(z[2])]


def _z_from_choices(ch):
    s, tx, ty = ch
    return [float(np.log(s / (1 - s))), float(np.log(tx)), float(np.log(ty))]


@lru_cache(maxsize=None)
def _nlp(rho3: str, kind: str):
    """IPOPT for 'mu' (min μ at given β1, β2), 'beta1' | 'beta2' | 'beta_eq' (max β at given μ)
    or 'verdict' (max of the least margin at given gains). Parametric in the data."""
    chain = chain_for(rho3)
    data = ca.SX.sym("data", len(DATA))
    z = ca.SX.sym("z", 3)
    ch = ca.vertcat(*_choices_from_z(z))
    if kind == "mu":
        lmu = ca.SX.sym("lmu")
        betas = ca.SX.sym("betas", 2)
        x, p = ca.vertcat(lmu, z), ca.vertcat(data, betas)
        gains, f = ca.vertcat(ca.exp(lmu), betas), lmu
    elif kind.startswith("beta"):
        b = ca.SX.sym("b")
        mu = ca.SX.sym("mu")
        scale = ca.SX.sym("scale")
        x, p = ca.vertcat(b, z), ca.vertcat(data, mu, scale)
        b1, b2 = {"beta1": (b, 0), "beta2": (0, b), "beta_eq": (b, b)}[kind]
        gains, f = ca.vertcat(mu, b1, b2), -b / scale
    else:
        t = ca.SX.sym("t")
        gains = ca.SX.sym("gains", 3)
        x, p = ca.vertcat(z, t), ca.vertcat(data, gains)
        f = -t
    m = chain.f_margins_raw(data, gains, ch)
    g = m - x[-1] if kind == "verdict" else m
    return ca.nlpsol(f"design_{kind}", "ipopt", {"x": x, "p": p, "f": f, "g": g}, IPOPT_OPTS)


class ChainSolver:
    """Searches on the chain for one set of data (k's, Γ, k_a, k_b, ω̄(0), δ), with Corollary 2 as the
    certifier of Part 2 (elgen.design.direct_solve.DirectSolver: the direct criterion)."""

    certifier = "corollary2"
    balls = None          # the data as validated balls (elgen.proof), for the certificates

    def __init__(self, data: dict, rho3: str = "schur"):
        self.data_dict = dict(data)
        self.data = np.array([float(data[k]) for k in DATA])
        self.rho3 = rho3
        self.chain = chain_for(rho3)
        q = self.chain.quantities(self.data, [1.0, 0.0, 0.0], [0.5, 1.0, 1.0])
        self.mu_lo = max(q["mu4"], q["mu5"])          # below: ρ_3 <= 0 or ρ_3u <= 0, nothing holds
        z = np.array([BOUNDS_Z[k] for k in CHOICES])
        self.lbz, self.ubz = z[:, 0], z[:, 1]

    # -- evaluation --------------------------------------------------------------------------
    def margins(self, gains, choices) -> np.ndarray:
        return self.chain.margins(self.data, gains, choices)

    def feasible(self, gains, choices) -> bool:
        return bool(np.all(self.margins(gains, choices) > 0))

    def quantities(self, gains, choices) -> dict:
        return self.chain.quantities(self.data, gains, choices)

    def _grid_choices(self) -> np.ndarray:
        return np.array(np.meshgrid(GRID_SPLIT, GRID_TX, GRID_TY, indexing="ij")).reshape(3, -1)

    def _batch_ok(self, gains: np.ndarray, choices: np.ndarray) -> np.ndarray:
        return np.all(self.chain.margins_batch(self.data, gains, choices) > 0, axis=1)

    # -- μ -----------------------------------------------------------------------------------
    def _mu_grid(self, n: int) -> np.ndarray:
        return np.geomspace(self.mu_lo * (1 + 1e-12), self.mu_lo * MU_SPAN, n)

    def mu_min_fixed(self, beta1: float, beta2: float, choices, *, start: float | None = None) -> Search:
        """Smallest μ at fixed free choices (bisection; ``start`` a feasible μ if known)."""
        ch = np.asarray(choices, float)
        if start is not None and self.feasible([start, beta1, beta2], ch):
            hi = start
            lo = max(self.mu_lo, hi / 2)
            while self.feasible([lo, beta1, beta2], ch) and lo > self.mu_lo * (1 + 1e-12):
                hi, lo = lo, max(self.mu_lo * (1 + 1e-12), lo / 2)
            if self.feasible([lo, beta1, beta2], ch):
                return Search(lo, (lo, beta1, beta2), tuple(ch), True, "bisection")
        else:
            grid = self._mu_grid(240)
            ok = self._batch_ok(np.vstack([grid, np.full_like(grid, beta1), np.full_like(grid, beta2)]),
                                np.repeat(ch[:, None], grid.size, axis=1))
            if not ok.any():
                return Search(np.inf, None, tuple(ch), False, "scan")
            i = int(np.argmax(ok))
            if i == 0:
                return Search(grid[0], (grid[0], beta1, beta2), tuple(ch), True, "scan")
            lo, hi = grid[i - 1], grid[i]
        while hi / lo - 1 > REL_TOL:
            mid = np.sqrt(lo * hi)
            if self.feasible([mid, beta1, beta2], ch):
                hi = mid
            else:
                lo = mid
        return Search(hi, (hi, beta1, beta2), tuple(ch), True, "bisection")

    def mu_min(self, beta1: float = 0.0, beta2: float = 0.0, *, choices=None, optimize: bool = True,
               polish: bool = True) -> Search:
        """``polish``: refine the best scan result by a local optimisation of the free choices."""
        if not optimize:
            return self.mu_min_fixed(beta1, beta2, choices)
        C = self._grid_choices()
        grid = self._mu_grid(60)
        N = C.shape[1]
        gains = np.vstack([np.repeat(grid, N), np.full(grid.size * N, beta1), np.full(grid.size * N, beta2)])
        ok = self._batch_ok(gains, np.tile(C, grid.size)).reshape(grid.size, N)
        cands = []
        if choices is not None:
            s0 = self.mu_min_fixed(beta1, beta2, choices)
            if s0.found:
                cands.append(s0)
        if ok.any():
            first = np.where(ok.any(axis=0), np.argmax(ok, axis=0), grid.size)
            j = int(np.argmin(first))
            cands.append(self.mu_min_fixed(beta1, beta2, C[:, j], start=grid[first[j]]))
        if not cands:
            return Search(np.inf, None, None, False, "scan")
        best = min(cands, key=lambda s: s.value)
        polished = self._polish_mu(best, beta1, beta2) if polish else None
        return min([best] + ([polished] if polished else []), key=lambda s: s.value)

    def _polish_mu(self, start: Search, beta1, beta2) -> Search | None:
        solver = _nlp(self.rho3, "mu")
        x0 = [np.log(start.value)] + _z_from_choices(start.choices)
        lbx = [np.log(self.mu_lo * (1 + 1e-12))] + list(self.lbz)
        ubx = [np.log(self.mu_lo * MU_SPAN)] + list(self.ubz)
        try:
            sol = solver(x0=x0, p=np.concatenate([self.data, [beta1, beta2]]), lbx=lbx, ubx=ubx, lbg=1e-10,
                         ubg=np.inf)
        except RuntimeError:
            return None
        x = np.array(sol["x"]).ravel()
        ch = np.array([float(v) for v in _choices_from_z(x[1:])])
        mu = float(np.exp(x[0]))
        for factor in (1 + 1e-7, 1 + 1e-4, 1.01):      # IPOPT meets the constraints to ~1e-8
            if self.feasible([mu * factor, beta1, beta2], ch):
                return self.mu_min_fixed(beta1, beta2, ch, start=mu * factor)
        res = self.mu_min_fixed(beta1, beta2, ch)
        return res if res.found else None

    # -- β -----------------------------------------------------------------------------------
    def _beta_gains(self, mu, kind, b):
        b = np.asarray(b, float)
        z = np.zeros_like(b)
        b1, b2 = {"beta1": (b, z), "beta2": (z, b), "beta_eq": (b, b)}[kind]
        return np.vstack([np.full_like(b, mu), b1, b2])

    def beta_hi(self, mu: float, kind: str) -> float:
        """β at which A_1 = 0 (β1) or A_2 = 0 (β2): nothing is certified from there on."""
        q = self.quantities([mu, 0.0, 0.0], [0.5, 1.0, 1.0])
        b1, b2 = q["beta1_bound"], max(q["beta2_bound"], 0.0)
        return {"beta1": b1, "beta2": b2, "beta_eq": min(b1, b2)}[kind]

    def beta_max_fixed(self, mu: float, kind: str, choices) -> Search:
        ch = np.asarray(choices, float)
        hi_b = self.beta_hi(mu, kind)
        g0 = self._beta_gains(mu, kind, [0.0])[:, 0]
        if hi_b <= 0 or not self.feasible(g0, ch):
            return Search(0.0, None, tuple(ch), False, "scan")
        grid = np.linspace(0.0, hi_b, 241)
        ok = self._batch_ok(self._beta_gains(mu, kind, grid), np.repeat(ch[:, None], grid.size, axis=1))
        j = int(np.argmin(ok)) - 1 if not ok.all() else grid.size - 1
        lo, hi = grid[j], grid[min(j + 1, grid.size - 1)]
        if ok.all():
            hi = hi_b
        while hi - lo > REL_TOL * hi:
            mid = 0.5 * (lo + hi)
            if self.feasible(self._beta_gains(mu, kind, [mid])[:, 0], ch):
                lo = mid
            else:
                hi = mid
        return Search(lo, tuple(self._beta_gains(mu, kind, [lo])[:, 0]), tuple(ch), True, "bisection")

    def beta_max(self, mu: float, kind: str, *, choices=None, optimize: bool = True) -> Search:
        if not optimize:
            return self.beta_max_fixed(mu, kind, choices)
        hi_b = self.beta_hi(mu, kind)
        if hi_b <= 0:
            return Search(0.0, None, None, False, "scan")
        C = self._grid_choices()
        N = C.shape[1]
        grid = np.linspace(0.0, hi_b, 41)[:-1]
        gains = self._beta_gains(mu, kind, np.repeat(grid, N))
        ok = self._batch_ok(gains, np.tile(C, grid.size)).reshape(grid.size, N)
        cands = []
        if choices is not None:
            cands.append(self.beta_max_fixed(mu, kind, choices))
        if ok[0].any():
            last = np.where(ok.all(axis=0), grid.size, np.argmin(ok, axis=0))  # first failing index
            last = np.where(ok[0], last, -1)
            j = int(np.argmax(last))
            cands.append(self.beta_max_fixed(mu, kind, C[:, j]))
        cands = [c for c in cands if c.found]
        if not cands:
            return Search(0.0, None, None, False, "scan")
        best = max(cands, key=lambda s: s.value)
        polished = self._polish_beta(best, mu, kind, hi_b)
        return max([best] + ([polished] if polished else []), key=lambda s: s.value)

    def _polish_beta(self, start: Search, mu, kind, hi_b) -> Search | None:
        solver = _nlp(self.rho3, kind)
        x0 = [start.value] + _z_from_choices(start.choices)
        try:
            sol = solver(x0=x0, p=np.concatenate([self.data, [mu, hi_b]]), lbx=[0.0] + list(self.lbz),
                         ubx=[hi_b] + list(self.ubz), lbg=1e-10, ubg=np.inf)
        except RuntimeError:
            return None
        x = np.array(sol["x"]).ravel()
        ch = np.array([float(v) for v in _choices_from_z(x[1:])])
        res = self.beta_max_fixed(mu, kind, ch)
        return res if res.found else None

    # -- given gains --------------------------------------------------------------------------
    def best_choices(self, gains, *, choices=None, optimize: bool = True) -> tuple[tuple, float]:
        """Free choices maximising the least margin at the given gains, and that margin."""
        gains = np.asarray(gains, float)
        if not optimize:
            return tuple(np.asarray(choices, float)), float(self.margins(gains, choices).min())
        C = self._grid_choices()
        m = self.chain.margins_batch(self.data, np.repeat(gains[:, None], C.shape[1], axis=1), C).min(axis=1)
        starts = [C[:, int(np.argmax(m))]]
        if choices is not None:
            starts.append(np.asarray(choices, float))
        best = max(((tuple(c), float(self.margins(gains, c).min())) for c in starts), key=lambda t: t[1])
        if not np.isfinite(best[1]):
            return best
        solver = _nlp(self.rho3, "verdict")
        try:
            sol = solver(x0=_z_from_choices(best[0]) + [best[1]], p=np.concatenate([self.data, gains]),
                         lbx=list(self.lbz) + [-10.0], ubx=list(self.ubz) + [10.0], lbg=0.0, ubg=np.inf)
            x = np.array(sol["x"]).ravel()
            ch = tuple(float(v) for v in _choices_from_z(x[:3]))
            val = float(self.margins(gains, ch).min())
            if val > best[1]:
                best = (ch, val)
        except RuntimeError:
            pass
        return best
