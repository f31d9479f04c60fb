"""The gain-design certificate evaluated with validated arithmetic: every quantity and row of the
repaired Appendix-B chain (elgen.design.chain, the same CasADi expressions) in ball arithmetic (elgen.proof's
numerics; the chain lives here, beside the design, so that proof/ imports nothing of design/), from
data given as balls that contain the true values (network quantities from elgen.proof.network), so a
row "holds" only when value − bound is certainly positive; and the direct criterion's row by
elgen.proof.direct.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

from flint import arb

from ..proof.ball import working_precision
from ..proof.direct import DirectProof, prove_direct
from ..proof.sx_arb import BallFunction
from .chain import DATA, QUANTITY_KEYS, ROWS
from .solve import chain_for

PRECISION = 128


@dataclass(frozen=True)
class ValidatedRow:
    name: str
    value: arb
    bound: arb
    proven: bool


@lru_cache(maxsize=None)
def _compiled(rho3: str):
    chain = chain_for(rho3)
    return (BallFunction(chain.f_rows, "the design chain's rows"),
            BallFunction(chain.f_quantities, "the design chain's quantities"))


def _args(data: dict, gains, choices) -> list[list[arb]]:
    d = [data[k] if isinstance(data[k], arb) else arb(float(data[k])) for k in DATA]
    return [d, [arb(float(x)) for x in gains], [arb(float(x)) for x in choices]]


def validated_rows(rho3: str, data: dict, gains, choices) -> list[ValidatedRow]:
    """Every row of elgen.design.chain.ROWS in ball arithmetic (data: name -> ball or float)."""
    f_rows, _ = _compiled(rho3)
    with working_precision(PRECISION):
        values, bounds = f_rows(_args(data, gains, choices))
        out = []
        for r, v, b in zip(ROWS, values, bounds):
            diff = v - b if r.sense == ">" else b - v
            out.append(ValidatedRow(r.name, v, b, bool(diff > 0)))
    return out


def validated_quantities(rho3: str, data: dict, gains, choices) -> dict[str, arb]:
    _, f_q = _compiled(rho3)
    with working_precision(PRECISION):
        vals = f_q(_args(data, gains, choices))[0]
    return dict(zip(QUANTITY_KEYS, vals))


def validated_direct(rho3: str, data: dict, gains, choices) -> DirectProof:
    """The direct criterion p > 0 on 𝒮 minus 𝒯 at these gains and free choices, proven or not."""
    q = validated_quantities(rho3, data, gains, choices)
    with working_precision(PRECISION):
        return prove_direct([q[k] for k in ("A1", "A2", "A3", "A4", "A5", "A6")], q["X"], q["Y"], q["x_T"], q["y_T"])
