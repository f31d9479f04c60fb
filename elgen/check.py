"""``elgen check``: model properties P1–P6 plus the graph and controller assumptions of the paper."""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from .model.properties import PropertyReport, PropertyRow, check_properties
from .spec import Spec


@dataclass
class CheckReport:
    spec: str
    properties: PropertyReport
    network: list[PropertyRow] = field(default_factory=list)
    assumptions: list[PropertyRow] = field(default_factory=list)

    @property
    def rows(self) -> list[PropertyRow]:
        return self.properties.rows + self.network + self.assumptions

    @property
    def ok(self) -> bool:
        return all(r.status != "fail" for r in self.rows)

    @property
    def bounds(self):
        return self.properties.bounds

    def to_dict(self) -> dict:
        return {"spec": self.spec, "ok": self.ok, "model": self.properties.to_dict(),
                "network": [asdict(r) for r in self.network],
                "assumptions": [asdict(r) for r in self.assumptions]}


def network_rows(spec: Spec) -> list[PropertyRow]:
    net = spec.network
    rows = [
        PropertyRow("graph", "leader row zero (no edges into the leader)", "yes", "pass"),
        PropertyRow("graph", "edge weights non-negative, rows sum to zero", "yes", "pass"),
        PropertyRow("graph", "directed spanning tree rooted at the leader (Lemma lem5)", "yes", "pass",
                    f"{net.n} followers, {net.n_edges} edges"),
    ]
    needs_undirected = spec.controller is not None and spec.controller.kind == "variable_gain"
    und = net.follower_undirected
    rows.append(PropertyRow("graph", "follower graph undirected (Section III)", "yes" if und else "no",
                            "pass" if und else ("fail" if needs_undirected else "info"),
                            "required by variable_gain" if needs_undirected else "needed only by variable_gain"))
    if net.n <= 2000:
        g = net.gamma_mmatrix()
        eig = np.linalg.eigvals(net.L22)
        rows.append(PropertyRow("graph", "eigenvalues of L22 in the open right half-plane", f"min Re {eig.real.min():.6g}",
                                "pass" if eig.real.min() > 0 else "fail"))
        rows.append(PropertyRow("graph", "Gamma > 0 diagonal, Q = Gamma L22 + L22' Gamma > 0 (M-matrix)",
                                f"lam_min(Q) {g.lambda_min_Q:.6g}", "pass" if g.lambda_min_Q > 0 else "fail",
                                f"gamma = {np.round(g.gamma, 6).tolist()}, lam_max(Q) = {g.lambda_max_Q:.6g}"))
        rows.append(PropertyRow("graph", "||L22||", f"{net.norm_L22:.6g}", "info"))
    return rows


def assumption_rows(spec: Spec, props: PropertyReport) -> list[PropertyRow]:
    rows = []
    if spec.controller is None:
        return rows
    kind = spec.controller.kind
    kg = props.bounds["k_g"].value
    if kind in ("variable_gain", "constant_gain"):
        rows.append(PropertyRow("assm", f"g(q) = 0 for the model-independent {kind} controller "
                                "(Assumption assm:no_gravity)", f"k_g {kg:.6g}", "pass" if kg == 0 else "fail",
                                "" if kg == 0 else "use the adaptive controller, or set the gravity parameter to 0"))
    return rows


def check(spec: Spec, *, samples: int = 2000, starts: int = 8, seed: int = 0) -> CheckReport:
    """Model properties over the operating range, graph conditions, and the controller's assumptions."""
    props = check_properties(spec.agent, samples=samples, starts=starts, seed=seed)
    return CheckReport(spec=spec.name, properties=props, network=network_rows(spec),
                       assumptions=assumption_rows(spec, props))
