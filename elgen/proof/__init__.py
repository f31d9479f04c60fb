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


__all__ = ["ProofError", "BOUND_NAMES", "DEFAULT_BUDGET", "ProvenBound", "prove_bounds", "prove_spec_bounds",
           "BallFunction"]
