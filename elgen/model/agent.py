"""AgentModel: one Euler-Lagrange agent M(q) q̈ + C(q, q̇) q̇ + g(q) = τ (eq. el_dynamics_1) in CasADi SX.

The model is immutable. Physical parameters p are symbolic inputs, so one generated function serves
agents with different masses; ``param_table`` holds one row of values per follower.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any, Sequence

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class SymbolicModel:
    """The same model in SymPy (present when it was derived from expressions): used for exact checks."""

    q: Any
    dq: Any
    x: Any
    y: Any
    params: Any
    M: Any
    C: Any
    g: Any
    Y: Any
    theta: Any


class AgentModel:
    """One Euler-Lagrange agent M(q) q̈ + C(q, q̇) q̇ + g(q) = τ (eq. el_dynamics) as CasADi SX expressions, with
    NumPy-facing evaluation: ``M(q)``, ``C(q, dq)``, ``g(q)``, the regressor ``Y(q, dq, x, y)`` with
    M x + C y + g = Y Θ (property P6), ``theta``, ``forward_dynamics``. ``params`` defaults to the nominal
    parameter values; ``params_for(i)`` gives follower i's. ``range_q``, ``range_dq`` are the operating range
    of the bounds k_m, k_M, k_C, k_g. Built from a spec by ``spec.agent`` (expressions or a URDF)."""

    def __init__(self, *, name: str, coordinates: Sequence[str], param_names: Sequence[str],
                 param_table: np.ndarray, q: ca.SX, dq: ca.SX, x: ca.SX, y: ca.SX, p: ca.SX,
                 M: ca.SX, C: ca.SX, g: ca.SX, Y: ca.SX, theta: ca.SX, theta_names: Sequence[str],
                 theta_text: Sequence[str] | None = None, theta_source: str = "declared",
                 range_q: np.ndarray | None = None, range_dq: np.ndarray | None = None,
                 range_default: bool = True, bounds_declared: dict | None = None,
                 symbolic: SymbolicModel | None = None, description: str = "", bias: ca.SX | None = None):
        """``bias``: an expression for C(q, q̇) q̇ + g(q) cheaper than the product (e.g. Newton-Euler);
        it must equal the product, and is used only for the forward dynamics."""
        self.name = name
        self.description = description
        self.coordinates = tuple(coordinates)
        self.param_names = tuple(param_names)
        self.param_table = np.atleast_2d(np.asarray(param_table, dtype=float))
        self.q_sx, self.dq_sx, self.x_sx, self.y_sx, self.p_sx = q, dq, x, y, p
        self.M_sx, self.C_sx, self.g_sx, self.Y_sx, self.theta_sx = M, C, g, Y, theta
        self.theta_names = tuple(theta_names)
        self.theta_text = tuple(theta_text) if theta_text is not None else tuple(str(e) for e in ca.vertsplit(theta))
        self.theta_source = theta_source   # "declared" (spec's theta) or "derived" (base parameters)
        dof = len(self.coordinates)
        self.range_q = np.tile([-np.pi, np.pi], (dof, 1)) if range_q is None else np.asarray(range_q, float)
        self.range_dq = np.tile([-1.0, 1.0], (dof, 1)) if range_dq is None else np.asarray(range_dq, float)
        self.range_default = range_default
        self.bounds_declared = dict(bounds_declared or {})
        self.symbolic = symbolic
        self.f_M = ca.Function("M", [q, p], [M], ["q", "p"], ["M"])
        self.f_C = ca.Function("C", [q, dq, p], [C], ["q", "dq", "p"], ["C"])
        self.f_g = ca.Function("g", [q, p], [g], ["q", "p"], ["g"])
        self.f_Y = ca.Function("Y", [q, dq, x, y], [Y], ["q", "dq", "x", "y"], ["Y"])
        self.f_theta = ca.Function("theta", [p], [theta], ["p"], ["theta"])
        self.bias_sx = ca.mtimes(C, dq) + g if bias is None else bias
        self.tau_sx = ca.SX.sym("tau", len(self.coordinates))
        rhs = self.tau_sx - self.bias_sx
        if len(self.coordinates) <= 2:   # eq. el_dynamics_1 for q̈; 2 x 2: CasADi's solve is the cheaper
            self.qddot_sx = ca.solve(M, rhs)
        else:                            # M symmetric positive definite (P1): LDLᵀ, no pivoting needed
            D, LT, perm = ca.ldl(M)
            self.qddot_sx = ca.ldl_solve(rhs, D, LT, perm)
        self.f_bias = ca.Function("bias", [q, dq, p], [self.bias_sx], ["q", "dq", "p"], ["bias"])
        self.f_qddot = ca.Function("qddot", [q, dq, self.tau_sx, p], [self.qddot_sx], ["q", "dq", "tau", "p"],
                                   ["qddot"])
        self.f_h = ca.Function("h", [q, dq, x, y, p], [ca.mtimes(M, x) + ca.mtimes(C, y) + g],
                               ["q", "dq", "x", "y", "p"], ["h"])

    # -- sizes ---------------------------------------------------------------------------------
    @property
    def dof(self) -> int:
        return len(self.coordinates)

    @property
    def n_params(self) -> int:
        return len(self.param_names)

    @property
    def n_theta(self) -> int:
        return len(self.theta_names)

    @property
    def param_values(self) -> np.ndarray:
        """Nominal parameter values (follower 1's row)."""
        return self.param_table[0]

    def params_for(self, follower: int) -> np.ndarray:
        """Parameter values of follower ``follower`` (1-based, as in the paper)."""
        return self.param_table[follower - 1]

    @cached_property
    def distinct_param_rows(self) -> np.ndarray:
        return np.unique(self.param_table, axis=0)

    @cached_property
    def has_gravity(self) -> bool:
        """g(q) is not structurally zero (it may still vanish for some parameter values)."""
        return not all(e.is_zero() for e in ca.vertsplit(ca.simplify(self.g_sx)))

    # -- NumPy-facing evaluation ---------------------------------------------------------------
    def _p(self, params) -> np.ndarray:
        return self.param_values if params is None else np.asarray(params, dtype=float)

    def M(self, q, params=None) -> np.ndarray:
        """The inertia matrix M(q) (p × p)."""
        return np.array(self.f_M(np.asarray(q, float), self._p(params)), dtype=float)

    def C(self, q, dq, params=None) -> np.ndarray:
        """The Coriolis and centrifugal matrix C(q, q̇) (Christoffel symbols: Ṁ − 2C skew-symmetric, P4)."""
        return np.array(self.f_C(np.asarray(q, float), np.asarray(dq, float), self._p(params)), dtype=float)

    def g(self, q, params=None) -> np.ndarray:
        """The gravity vector g(q)."""
        return np.array(self.f_g(np.asarray(q, float), self._p(params)), dtype=float).ravel()

    def Y(self, q, dq, x, y) -> np.ndarray:
        """The regressor Y(q, q̇, x, y) (p × len(theta)): M(q) x + C(q, q̇) y + g(q) = Y Θ."""
        out = self.f_Y(*(np.asarray(a, float) for a in (q, dq, x, y)))
        return np.array(out, dtype=float).reshape(self.dof, self.n_theta)

    @property
    def theta(self) -> np.ndarray:
        """Θ at the nominal parameter values (eq. el_dynamics P6)."""
        return self.theta_of(None)

    def theta_of(self, params=None) -> np.ndarray:
        return np.array(self.f_theta(self._p(params)), dtype=float).ravel()

    def h(self, q, dq, x, y, params=None) -> np.ndarray:
        """M(q) x + C(q, dq) y + g(q)."""
        out = self.f_h(*(np.asarray(a, float) for a in (q, dq, x, y)), self._p(params))
        return np.array(out, dtype=float).ravel()

    def forward_dynamics(self, q, dq, tau, params=None) -> np.ndarray:
        """q̈ = M⁻¹ (τ − C q̇ − g)."""
        M = self.M(q, params)
        rhs = np.asarray(tau, float) - self.C(q, dq, params) @ np.asarray(dq, float) - self.g(q, params)
        return np.linalg.solve(M, rhs)

    def __repr__(self) -> str:
        return (f"<AgentModel {self.name!r}: dof {self.dof}, {self.n_params} parameters, "
                f"{self.n_theta} theta ({self.theta_source})>")
