"""Validated (interval) evaluation of CasADi graphs and what it proves.

    pb = elgen.proof.prove_spec_bounds(spec, budget=60)     # k_m, k_M, k_C, k_g: ProvenBound each
    pb["k_C"].proven, pb["k_C"].attained, pb["k_C"].gap

Modules: ball (enclosure rules on arb balls), affine (affine forms), sx_arb (SX instruction lists in
ball or affine arithmetic), periodic (which coordinates enter only through sin/cos), spectral
(validated positive definiteness and eigenvalues), enclosure and eigbasis (matrix functions on boxes),
trigpoly (exact Fourier series of SX graphs), trig_box (Taylor bounds on them, many boxes at once),
trig_forms (the matrices of the four bounds in that form), trig_expand (their exact expansion about a box
centre in sin/cos of the offsets), local_eig and box_qp (λ_max of such an expansion over the box),
christoffel (k_C from the Christoffel tensor of M's form), pool (worker processes, memory),
branch_bound (best-first search), model_bounds (the four bounds of an agent), structure (k_m from a URDF
chain's Lagrangian), storage (k_M and k_m of a revolute chain from a quadratic storage of its kinetic
energy, joint by joint), network (Γ, Q, L22 quantities as balls), direct (proof of the direct criterion).
The design chain in ball arithmetic is elgen.design.validated_chain: proof/ holds the validated numerics
and imports nothing of design/. See docs/proofs.md.
"""
from .errors import ProofError
from .model_bounds import BOUND_NAMES, DEFAULT_BUDGET, ProvenBound, prove_bounds
from .sx_arb import BallFunction


def prove_spec_bounds(spec, *, budget: float = DEFAULT_BUDGET, estimates=None, progress=None, jobs: int = 1,
                      names=BOUND_NAMES) -> dict:
    """prove_bounds for a spec's agent; a ProofError becomes a SpecError naming the spec file and key."""
    from .storage import chain_storage
    from .structure import armature_floor
    floor = armature_floor(spec)
    try:
        return prove_bounds(spec.agent, budget=budget, estimates=estimates, progress=progress,
                            floors={"k_m": floor} if floor else None, jobs=jobs, storage=chain_storage(spec),
                            names=names)
    except ProofError as exc:
        if exc.key and exc.key.startswith("agent"):
            raise spec.sources.error(exc.key, exc.reason) from None
        raise


def prove_fleet_bounds(spec, *, budget: float = DEFAULT_BUDGET, estimates=None, progress=None, jobs: int = 1) -> list:
    """A mixed fleet: [(FollowerGroup, {name: ProvenBound})], each group's model proven with the budget shared
    (``estimates``: one estimate dict per group, else elgen.model.properties.estimate_bounds of its model). A
    ProofError becomes a SpecError naming the group."""
    from ..model.properties import estimate_bounds
    from .storage import agent_storage
    per = []
    for i, g in enumerate(spec.groups):
        model = spec.group_model(g)
        est = estimate_bounds(model) if estimates is None else estimates[i]
        try:
            pb = prove_bounds(model, budget=budget / len(spec.groups), estimates=est, progress=progress, jobs=jobs,
                              storage=agent_storage(g.agent_spec))
        except ProofError as exc:
            raise spec.sources.error(exc.key or "followers", f"{g.describe()}: {exc.reason}") from None
        per.append((g, pb))
    return per


def fleet_extremes(per: list) -> dict:
    """name -> (ProvenBound, FollowerGroup): the smallest proven k_m and the largest k_M, k_C, k_g over the groups
    (every follower's model satisfies them)."""
    out = {}
    for name in BOUND_NAMES:
        pick = min if name == "k_m" else max
        g, pb = pick(per, key=lambda gp: gp[1][name].proven)
        out[name] = (pb[name], g)
    return out


__all__ = ["ProofError", "BOUND_NAMES", "DEFAULT_BUDGET", "ProvenBound", "prove_bounds", "prove_spec_bounds",
           "prove_fleet_bounds", "fleet_extremes", "BallFunction"]
