"""``elgen check``: model properties P1–P6 plus the graph and controller assumptions of the paper."""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from .model.properties import PropertyReport, PropertyRow, check_properties
from .spec import Spec


@dataclass
class CheckReport:
    spec: str
    properties: PropertyReport
    network: list[PropertyRow] = field(default_factory=list)
    assumptions: list[PropertyRow] = field(default_factory=list)
    proof: dict | None = None              # name -> ProvenBound (elgen check --prove)
    proof_budget: float | None = None
    proof_rows: list[PropertyRow] = field(default_factory=list)
    proof_groups: list = field(default_factory=list)    # mixed fleets: (FollowerGroup, {name: ProvenBound}) per group
    groups: list = field(default_factory=list)      # mixed fleets: (FollowerGroup, PropertyReport) per group
    fleet: dict = field(default_factory=dict)       # mixed fleets: name -> (value, group index) fleet-wide

    @property
    def rows(self) -> list[PropertyRow]:
        if self.groups:
            model_rows = [PropertyRow(r.label, f"[group {g.index}: {g.name}] {r.name}", r.value, r.status, r.detail)
                          for g, pr in self.groups for r in pr.rows] + self.fleet_rows()
        else:
            model_rows = self.properties.rows
        return model_rows + self.proof_rows + self.network + self.assumptions

    def fleet_rows(self) -> list[PropertyRow]:
        what = {"k_m": "smallest", "k_M": "largest", "k_C": "largest", "k_g": "largest"}
        return [PropertyRow("fleet", f"{name}: the {what[name]} over the groups", f"{v:.6g}", "info",
                            f"attained by {self.groups[k][0].describe()}") for name, (v, k) in self.fleet.items()]

    @property
    def ok(self) -> bool:
        return all(r.status != "fail" for r in self.rows)

    @property
    def bounds(self):
        """k_m, k_M, k_C, k_g (mixed fleets: the first group's; the fleet-wide values are in ``fleet``)."""
        return self.properties.bounds

    def to_dict(self) -> dict:
        d = {"spec": self.spec, "ok": self.ok, "model": self.properties.to_dict(),
             "network": [asdict(r) for r in self.network],
             "assumptions": [asdict(r) for r in self.assumptions]}
        if self.groups:
            d["groups"] = [{"group": g.index, "name": g.name, "followers": [g.first + 1, g.first + g.count],
                            "model": pr.to_dict()} for g, pr in self.groups]
            d["fleet_bounds"] = {name: {"value": v, "group": self.groups[k][0].index}
                                 for name, (v, k) in self.fleet.items()}
        if self.proof is not None:
            d["proof"] = {"budget_s": self.proof_budget,
                          "bounds": {k: v.to_dict() for k, v in self.proof.items()},
                          "rows": [asdict(r) for r in self.proof_rows]}
            if self.proof_groups:        # mixed fleets: "bounds" are the fleet-wide extremes of these
                d["proof"]["groups"] = [{"group": g.index, "name": g.name,
                                         "bounds": {k: v.to_dict() for k, v in pbs.items()}}
                                        for g, pbs in self.proof_groups]
        return d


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


def assumption_rows(spec: Spec, props: PropertyReport, kg: float | None = None) -> list[PropertyRow]:
    rows = []
    if spec.controller is None:
        return rows
    kind = spec.controller.kind
    kg = props.bounds["k_g"].value if kg is None else kg
    if kind in ("variable_gain", "constant_gain"):
        rows.append(PropertyRow("assm", f"g(q) = 0 for the model-independent {kind} controller "
                                "(Assumption assm:no_gravity)", f"k_g {kg:.6g}", "pass" if kg == 0 else "fail",
                                "" if kg == 0 else "use the adaptive controller, or set the gravity parameter to 0"))
    return rows


PROOF_TEXT = {"k_m": "k_m proven: M >= k_m I on the box", "k_M": "k_M proven: M <= k_M I on the box",
              "k_C": "k_C proven: ||C(q,dq)|| <= k_C ||dq|| on the box", "k_g": "k_g proven: ||g(q)|| <= k_g on the box"}
PROOF_LABEL = {"k_m": "P2", "k_M": "P2", "k_C": "P3", "k_g": "P5"}


def proof_rows(proof: dict) -> list[PropertyRow]:
    """One row per proven bound; a declared [agent.bounds] value is checked against the enclosure: a
    point violating it fails, one the proof does not reach is 'not proven' (info)."""
    rows = []
    for name, pb in proof.items():
        lo, hi = (pb.proven, pb.attained) if pb.sense == "lower" else (pb.attained, pb.proven)
        detail = (f"enclosure [{lo:.7g}, {hi:.7g}], gap {pb.gap:.3g}, {pb.boxes} boxes, {pb.seconds:.3g} s "
                  f"({pb.status}){f', peak {pb.peak_mb:.0f} MB' if pb.peak_mb else ''}; "
                  f"over {', '.join(pb.variables) or 'no coordinates (constant)'}")
        if pb.method != "branch-and-bound":
            detail += f"; by {pb.method}"
        status = "pass" if math.isfinite(pb.proven) else "info"
        ds = pb.declared_status
        if ds == "contradicted":
            status = "fail"
            detail += (f"; declared {name} = {pb.declared:.7g} is contradicted: the value {pb.attained:.7g} is "
                       f"attained at q = {np.round(pb.point['q'], 4).tolist()}")
        elif ds == "not proven":
            status = "info"
            detail += f"; declared {name} = {pb.declared:.7g} is NOT proven (the proven bound is {pb.proven:.7g})"
        elif ds == "proven":
            detail += f"; declared {name} = {pb.declared:.7g} is proven"
        rows.append(PropertyRow(PROOF_LABEL[name], PROOF_TEXT[name], f"{pb.proven:.7g}", status, detail))
    return rows


def check(spec: Spec, *, samples: int = 2000, starts: int = 8, seed: int = 0, prove: bool = False,
          budget: float | None = None, progress=None, jobs: int = 1) -> CheckReport:
    """Model properties over the operating range, graph conditions, and the controller's assumptions.

    ``prove``: also prove k_m, k_M, k_C, k_g by validated branch-and-bound (elgen.proof) within
    ``budget`` seconds (default elgen.proof.DEFAULT_BUDGET), bounding boxes in ``jobs`` processes."""
    if spec.mixed:
        return _check_fleet(spec, samples, starts, seed, prove, budget, progress, jobs)
    props = check_properties(spec.agent, samples=samples, starts=starts, seed=seed)
    rep = CheckReport(spec=spec.name, properties=props, network=network_rows(spec),
                      assumptions=assumption_rows(spec, props))
    if prove:
        from .proof import DEFAULT_BUDGET, prove_spec_bounds
        b = DEFAULT_BUDGET if budget is None else budget
        rep.proof = prove_spec_bounds(spec, budget=b, estimates=props.bounds, progress=progress, jobs=jobs)
        rep.proof_budget = b
        rep.proof_rows = proof_rows(rep.proof)
    return rep


def _check_fleet(spec: Spec, samples: int, starts: int, seed: int, prove: bool, budget: float | None = None,
                 progress=None, jobs: int = 1) -> CheckReport:
    """P1–P6 of every follower group's model, and the fleet-wide bounds (the smallest k_m, the largest k_M,
    k_C, k_g over the groups, with the group attaining each). ``prove``: each group's bounds proven, the budget
    shared; the fleet-wide proven bounds are their extremes."""
    groups = [(g, check_properties(spec.group_model(g), samples=samples, starts=starts, seed=seed)) for g in spec.groups]
    fleet = {}
    for name in ("k_m", "k_M", "k_C", "k_g"):
        vals = [pr.bounds[name].value for _, pr in groups]
        k = int(np.argmin(vals) if name == "k_m" else np.argmax(vals))
        fleet[name] = (float(vals[k]), k)
    props = groups[0][1]
    rep = CheckReport(spec=spec.name, properties=props, network=network_rows(spec),
                      assumptions=assumption_rows(spec, props, kg=fleet["k_g"][0]), groups=groups, fleet=fleet)
    if prove:
        from .proof import DEFAULT_BUDGET, fleet_extremes, prove_fleet_bounds
        b = DEFAULT_BUDGET if budget is None else budget
        per = prove_fleet_bounds(spec, budget=b, estimates=[pr.bounds for _, pr in groups], progress=progress,
                                 jobs=jobs)
        rep.proof_groups = per
        rep.proof = {name: pb for name, (pb, _) in fleet_extremes(per).items()}
        rep.proof_budget = b
        rep.proof_rows = [replace(r, name=f"{g.describe()}: {r.name}")
                          for g, pbs in per for r in proof_rows(pbs)]
    return rep
