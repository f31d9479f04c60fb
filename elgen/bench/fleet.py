"""The cost per agent-step of a mixed fleet beside the homogeneous fleets it is made of (``make bench``).

Three fleets on the same random digraph (a spanning tree from the leader plus two random edges per
follower), the constant-gain controller with the mixed trigger, rk4 at h = 5e-5: every follower a paper
two-link arm; every follower a revolute-prismatic arm (specs/agents/rp_arm.toml); and the first half
two-link arms, the second half RP arms (one library with both structures, dispatch per agent). The
reference for the mixed fleet is the followers-weighted mean of the two homogeneous costs; the goal is a
ratio within 1.1, and a cost per agent-step that stays flat from 100 to 10 000 followers.
"""
from __future__ import annotations

import numpy as np

from ..shipped import data_dir
from .graphs import random_digraph_edges

AGENTS = data_dir() / "agents"


def fleet_spec(n: int, kind: str, seed: int = 1):
    """``kind``: "two_link", "rp_arm" or "mixed" (first half two-link, second half RP arms)."""
    import elgen
    rng = np.random.default_rng(seed)
    edges = random_digraph_edges(rng, n)
    two = {"file": str(AGENTS / "two_link.toml"), "parameters": {"g0": 0.0}}
    rp = {"file": str(AGENTS / "rp_arm.toml"), "parameters": {"g0": 0.0}}
    q = np.column_stack([rng.uniform(0.3, 0.9, n), rng.uniform(0.5, 1.2, n)])   # q2 inside the RP slider's travel
    data = {
        "network": {"edges": edges, "followers": n},
        "controller": {"kind": "constant_gain", "mu": 4.0},
        "trigger": {"kind": "mixed", "beta1": 0.6, "beta2": 0.6, "omega": {"scale": 1.8, "rate": 0.2}},
        "initial": {"leader": [0.5236, 1.0472], "q": q.tolist(), "dq": rng.uniform(-0.5, 0.5, (n, 2)).tolist()},
        "simulation": {"method": "rk4", "step": 5e-5, "output_step": 1e9},
    }
    if kind == "mixed":
        half = n // 2
        data["followers"] = [{"agent": two, "count": half}, {"agent": rp, "count": n - half}]
    else:
        data["agent"] = two if kind == "two_link" else rp
    return elgen.spec_from_dict(data, name=f"bench_fleet_{kind}")


def agent_step_ns(spec, steps: int, repeat: int = 3) -> float:
    """Best of ``repeat`` runs of ``steps`` rk4 steps: nanoseconds per agent and step."""
    import elgen
    b = elgen.codegen(spec)
    h = spec.simulation.step
    best = np.inf
    for _ in range(repeat):
        res = elgen.simulate(spec, t_end=steps * h, build=b)
        best = min(best, res.summary["wall_time_s"])
    return best / (steps * spec.n) * 1e9


def measure(sizes=(100, 1000, 10_000), quick: bool = False) -> dict:
    out = {}
    for n in sizes:
        steps = max(20, int(2_000_000 / n)) if not quick else max(10, int(200_000 / n))
        row = {kind: agent_step_ns(fleet_spec(n, kind), steps) for kind in ("two_link", "rp_arm", "mixed")}
        half = n // 2
        weighted = (half * row["two_link"] + (n - half) * row["rp_arm"]) / n
        row["weighted_homogeneous"] = weighted
        row["mixed_over_homogeneous"] = row["mixed"] / weighted
        row["steps"] = steps
        out[n] = row
    first, last = out[sizes[0]]["mixed"], out[sizes[-1]]["mixed"]
    out["mixed_flatness"] = last / first
    return out


def table(res: dict) -> list[str]:
    lines = ["mixed fleet (two-link + RP arms) vs homogeneous, ns per agent-step (rk4, constant gain):",
             f"  {'n':>6}  {'two-link':>9}  {'RP arm':>9}  {'weighted':>9}  {'mixed':>9}  {'mixed/weighted':>14}"]
    for n, row in res.items():
        if not isinstance(n, int):
            continue
        lines.append(f"  {n:>6}  {row['two_link']:9.1f}  {row['rp_arm']:9.1f}  {row['weighted_homogeneous']:9.1f}  "
                     f"{row['mixed']:9.1f}  {row['mixed_over_homogeneous']:14.3f}")
    lines.append(f"  mixed fleet cost from the smallest to the largest n: x{res['mixed_flatness']:.2f} (flat: ~1)")
    return lines


if __name__ == "__main__":
    import json
    r = measure()
    print("\n".join(table(r)))
    print(json.dumps({str(k): v for k, v in r.items()}, indent=1))
