"""The verification report: one row per claim and place (along the trajectory, in state space), JSON, plots."""
from __future__ import annotations

import os
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np


@dataclass
class Row:
    claim: str
    title: str
    label: str
    where: str                 # "trajectory" | "state space"
    holds: bool
    margin: float              # worst relative margin (negative: violated)
    at: dict | float | None    # time along the trajectory, or the state found in state space
    informational: bool = False
    note: str = ""
    status: str | None = None  # shown instead of holds / FAILS (e.g. "outside the theorem")


@dataclass
class VerifyReport:
    spec: str
    controller: str
    trigger: str
    rows: list[Row] = field(default_factory=list)
    constants: dict = field(default_factory=dict)
    box: dict | None = None
    run: str | None = None
    plots: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return all(r.holds or r.informational for r in self.rows)

    @property
    def failures(self) -> list[Row]:
        return [r for r in self.rows if not r.holds and not r.informational]

    def to_dict(self) -> dict:
        return {"spec": self.spec, "controller": self.controller, "trigger": self.trigger, "ok": self.ok,
                "run": self.run, "constants": self.constants, "box": self.box, "plots": self.plots,
                "claims": [asdict(r) for r in self.rows]}


def _save(fig, path: Path) -> None:
    import matplotlib.pyplot as plt
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.png")
    fig.savefig(tmp, dpi=110, bbox_inches="tight")
    plt.close(fig)
    os.replace(tmp, path)


def plot_checks(checks, V: np.ndarray, Vdot: np.ndarray, t: np.ndarray, title: str, out: Path) -> list[str]:
    """V(t) with its integral bound, V̇(t) with its pointwise bound, λ_min of eq. cond_mu_Va where it applies."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    out.mkdir(parents=True, exist_ok=True)
    by = {c.claim.name: c for c in checks}
    panels = 2 + ("v_positive_definite" in by)
    fig, ax = plt.subplots(panels, 1, figsize=(9, 2.8 * panels), sharex=True)
    ax[0].plot(t, V, label="V(t)")
    if "integral_bound" in by:
        s = by["integral_bound"].series
        ax[0].plot(t, s["lhs"], label="V(t) + integral term")
        ax[0].plot(t, s["rhs"], "k--", label="V(0) + budget (claimed bound)")
    ax[0].set_ylabel("V")
    ax[0].legend(loc="best", fontsize=8)
    ax[1].plot(t, Vdot, label="dV/dt (gradient x rhs)")
    if "vdot_bound" in by:
        ax[1].plot(t, by["vdot_bound"].series["rhs"], "k--", label="claimed bound")
    ax[1].set_ylabel("dV/dt")
    ax[1].set_yscale("symlog", linthresh=max(1e-12, 1e-3 * float(np.max(np.abs(Vdot)))))
    ax[1].legend(loc="best", fontsize=8)
    if panels == 3:
        s = by["v_positive_definite"].series
        ax[2].plot(t, s["lambda_min"], label="lambda_min of eq. cond_mu_Va matrix")
        ax[2].axhline(0, color="k", lw=0.8)
        ax[2].set_ylabel("lambda_min")
        ax[2].legend(loc="best", fontsize=8)
    ax[-1].set_xlabel("t (s)")
    for a in ax:
        a.grid(True, alpha=0.3)
    fig.suptitle(title, fontsize=10)
    path = out / "lyapunov.png"
    _save(fig, path)
    return [str(path)]
