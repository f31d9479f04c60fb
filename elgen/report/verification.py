"""The verification summary: ``elgen.verify`` (docs/verification.md) on the report's runs — the proofs'
claims along each trajectory and, by a search for counterexamples, in state space. A claim that fails is
a finding (Simulation 2's μ = 4 makes V of eq. lyapunov_candidate indefinite), not a failed run."""
from __future__ import annotations

from pathlib import Path

from ..errors import ElgenError

VERIFIED = ("one_link_state_rk4", "one_link_time_rk4", "one_link_mixed_rk4", "sim1", "sim2", "sim3")
PLOTTED = ("sim1", "sim2", "sim3")


def verification(outcomes: dict, root: Path) -> dict:
    """Per run key: the VerifyReport as a dict (``run`` and ``plots`` relative to the report folder), or
    {'error': ...} when verify raised; runs that are missing or failed are left out."""
    from ..verify import verify
    out = {}
    for key in VERIFIED:
        o = outcomes.get(key)
        if o is None or not o.ok:
            continue
        plots = root / "figures" / "verify" / key if key in PLOTTED else None
        try:
            rep = verify(o.result, plots=plots)
        except ElgenError as exc:
            out[key] = {"error": f"{type(exc).__name__}: {exc}"}
            continue
        d = rep.to_dict()
        d["run"] = o.folder
        d["plots"] = [Path(p).resolve().relative_to(root.resolve()).as_posix() for p in d["plots"]]
        out[key] = d
    return out


def failing_claims(rep: dict) -> list[dict]:
    """The claims that fail and are not informational."""
    return [c for c in rep.get("claims", []) if not c["holds"] and not c["informational"]]
