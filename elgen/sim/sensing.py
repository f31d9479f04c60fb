"""The sensing model of ``[sensing]`` in NumPy: the stream of the driver's measurement layer (elgen_driver.c,
``sense_measure``), for loops that step the controllers from Python (``elgen cosim``) and for the tests.

At sensing instant k (t = k T) agent a (0 the leader, i the follower i) measures coordinate c of 2p (q then dq)

    y = Δ · round((x + σ_c · N_{k,a,c}) / Δ)          (Δ_c = 0: no rounding; σ_c = 0: no noise)

(the leader's dq is known: 0) with N_{k,a,c} the standard normal number of counter ((k (n+1) + a) 2p + c) of the seed (Box-Muller on a
splitmix64 hash). ``velocity = "difference"``: dq = (q_m(k) − q_m(k−1)) / T, and at k = 0 the initial dq.
NumPy's log and cos may differ from libm in the last bit, so the numbers equal the driver's to rounding.
"""
from __future__ import annotations

import numpy as np

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


def _mix(z: np.ndarray) -> np.ndarray:
    """splitmix64's finaliser on uint64 arrays (wrapping arithmetic)."""
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


def normal(seed: int, ctr) -> np.ndarray:
    """N(0, 1) numbers of the counters ``ctr`` (array of non-negative integers) of the stream ``seed``."""
    c = np.atleast_1d(np.asarray(ctr, dtype=np.uint64))
    s = np.uint64(int(seed) & 0xFFFFFFFFFFFFFFFF)
    with np.errstate(over="ignore"):
        a = _mix(s ^ _mix(np.uint64(2) * c + _GOLDEN))
        b = _mix(s ^ _mix(np.uint64(2) * c + np.uint64(1) + _GOLDEN))
    u1 = ((a >> np.uint64(11)).astype(float) + 1.0) * (1.0 / 9007199254740992.0)
    u2 = (b >> np.uint64(11)).astype(float) * (1.0 / 9007199254740992.0)
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(6.283185307179586 * u2)


class Sensor:
    """The measurement of the leader (stationary at q0) and n followers every ``period``, as the driver draws it."""

    def __init__(self, sensing, n: int, p: int, period: float, q0):
        self.n, self.p, self.T = n, p, float(period)
        self.sd = np.concatenate([sensing.noise_q_vec(p), sensing.noise_dq_vec(p)])
        self.qt = np.concatenate([sensing.quantum_q_vec(p), sensing.quantum_dq_vec(p)])
        self.difference = sensing.velocity == "difference"
        self.seed = int(sensing.seed)
        self.q0 = np.array(q0, float)               # a copy: callers may overwrite theirs with the measurement
        self.q_prev: np.ndarray | None = None

    def measure(self, k: int, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """((n+1, p) measured q, (n+1, p) measured dq) at instant k from the true (n, p) q, dq; row 0 the leader."""
        n, p = self.n, self.p
        X = np.zeros((n + 1, 2 * p))
        X[0, :p] = self.q0
        X[1:, :p], X[1:, p:] = np.reshape(q, (n, p)), np.reshape(dq, (n, p))
        if self.sd.any():
            a = np.arange(n + 1, dtype=np.uint64)[:, None]
            c = np.arange(2 * p, dtype=np.uint64)[None, :]
            ctr = (np.uint64(k) * np.uint64(n + 1) + a) * np.uint64(2 * p) + c
            X = X + np.where(self.sd > 0, self.sd * normal(self.seed, ctr.ravel()).reshape(ctr.shape), 0.0)
        on = self.qt > 0
        Y = X.copy()
        Y[:, on] = self.qt[on] * np.round(X[:, on] / self.qt[on])
        qm = Y[:, :p]
        if self.difference:
            dqm = X[:, p:].copy() if k == 0 else (qm - self.q_prev) / self.T
        else:
            dqm = Y[:, p:]
        dqm[0] = 0.0                                   # the leader is stationary: its dq is known
        self.q_prev = qm.copy()
        return qm, dqm
