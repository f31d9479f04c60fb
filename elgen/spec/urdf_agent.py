"""Agent tables that name a URDF: ``agent = { urdf = "arm.urdf", base = "...", tip = "...", gravity = 9.81 }``.

The URDF is read and the chain extracted here, at validation time, so a bad file is a SpecError
(exit 2) naming the spec key and the URDF element, and the number of joints is known for the
[initial] checks. The CasADi model is built later (elgen.model.urdf_model).
"""
from __future__ import annotations

import keyword
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..urdf import PARAMS, SerialChain, UrdfError, extract_chain, parse_urdf
from .loader import COMMAND_LINE
from .schema import _IDENT, RESERVED, parse_bounds, parse_range, parse_tau_max
from .table import Table

DEFAULT_GRAVITY = 9.81


@dataclass(frozen=True)
class UrdfAgentSpec:
    """An agent from a URDF serial chain; parameters are the standard inertial parameters (10 per body)."""

    name: str
    key: str                       # "agent"
    file: str                      # file the agent table came from
    base_dir: Path
    urdf: Path                     # resolved path of the URDF file
    chain: SerialChain
    gravity: float                 # magnitude along -z of the base frame
    coordinates: tuple[str, ...]
    parameter_names: tuple[str, ...]
    parameter_table: np.ndarray    # (n_followers, 10 * dof [+ dof armatures])
    range_q: np.ndarray
    range_dq: np.ndarray
    range_default: bool = True
    bounds: dict = field(default_factory=dict)
    description: str = ""
    armature: np.ndarray | None = None   # (dof,) reflected rotor inertias, or None (no such parameters)
    tau_max: np.ndarray | None = None    # (dof,) torque budget, or None

    @property
    def dof(self) -> int:
        return len(self.coordinates)

    @property
    def velocities(self) -> tuple[str, ...]:
        return tuple("d" + c for c in self.coordinates)


def is_urdf_agent(t: Table) -> bool:
    return isinstance(t.data, dict) and "urdf" in t.data


def _resolve(raw: str, key: str, sources, base_dir: Path) -> Path:
    """Relative to the folder of the file the key was written in (spec or agent file); the working
    directory for a command-line override."""
    origin = sources.file_for(key)
    if origin == COMMAND_LINE:
        folder = Path.cwd()
    elif Path(origin).is_file():
        folder = Path(origin).resolve().parent
    else:
        folder = base_dir
    p = Path(raw).expanduser()
    return p if p.is_absolute() else (folder / p)


def _coordinates(chain: SerialChain) -> tuple[str, ...]:
    """Joint names when they are usable identifiers, else q1..qp."""
    names = chain.joints
    ok = all(_IDENT.match(n) and n not in RESERVED and not keyword.iskeyword(n) for n in names)
    return tuple(names) if ok and len(set(names)) == len(names) else tuple(f"q{k + 1}" for k in range(len(names)))


def _limits(chain: SerialChain) -> tuple[np.ndarray, np.ndarray, bool]:
    """Operating range from the joint limits: a revolute range of a full turn or more (and continuous
    joints) is [-pi, pi], which covers every configuration; missing limits give the defaults."""
    q, dq, complete = [], [], True
    for b in chain.bodies:
        lo, hi = b.lower, b.upper
        if b.kind == "revolute" and (b.continuous or lo is None or hi is None or hi - lo >= 2 * math.pi - 1e-9):
            q.append([-math.pi, math.pi])
            complete &= b.continuous or (lo is not None and hi is not None)
        elif lo is not None and hi is not None and lo < hi:
            q.append([lo, hi])
        else:
            q.append([-math.pi, math.pi] if b.kind == "revolute" else [-1.0, 1.0])
            complete = False
        v = b.velocity
        dq.append([-v, v] if v is not None and v > 0 else [-1.0, 1.0])
    return np.array(q, float), np.array(dq, float), complete


def parse_urdf_agent(t: Table, n_followers: int, base_dir: Path = Path(".")) -> UrdfAgentSpec:
    s = t.sources
    ukey = t.path("urdf")
    raw = t.raw("urdf")
    if not isinstance(raw, str) or not raw.strip():
        raise s.error(ukey, "expected the path of a URDF file (relative to the file that names it)")
    path = _resolve(raw, ukey, s, base_dir)
    base = t.string("base", None)
    tip = t.string("tip", None)
    gravity = t.number("gravity", DEFAULT_GRAVITY, nonnegative=True)
    try:
        chain = extract_chain(parse_urdf(path), base, tip)
    except UrdfError as exc:
        key = t.path(exc.argument) if exc.argument and t.has(exc.argument) else ukey
        raise s.error(key, str(exc)) from None
    p = chain.dof
    coords = _coordinates(chain)
    lim_q, lim_dq, complete = _limits(chain)
    range_q, range_dq, range_default = parse_range(t, p, lim_q, lim_dq)
    from_limits = range_default and complete
    bounds = parse_bounds(t)
    tau_max = parse_tau_max(t, p)
    armature = None
    if t.has("armature"):
        raw = t.raw("armature")
        armature = (t.vector("armature", p, nonnegative=True) if isinstance(raw, list)
                    else np.full(p, t.number("armature", nonnegative=True)))
    pnames = tuple(f"{nm}{k + 1}" for k in range(p) for nm in PARAMS)
    values = chain.params
    if armature is not None:
        pnames += tuple(f"armature{k + 1}" for k in range(p))
        values = np.concatenate([values, armature])
    locked = [j for b in chain.bodies for j in b.locked]
    auto = (f"{chain.robot} from {path.name}: {chain.base} -> {chain.tip}, {p} joints"
            + (f"; locked at 0: {', '.join(locked)}" if locked else "")
            + ("; range from the URDF joint limits" if from_limits else ""))
    name = t.string("name", chain.robot)
    description = t.string("description", auto)
    t.finish()
    return UrdfAgentSpec(name=name, key=t.key, file=s.file_for(t.key), base_dir=base_dir, urdf=path, chain=chain,
                         gravity=float(gravity), coordinates=coords, parameter_names=pnames,
                         parameter_table=np.tile(values, (n_followers, 1)), range_q=range_q,
                         range_dq=range_dq, range_default=range_default and not from_limits, bounds=bounds,
                         description=description, armature=armature, tau_max=tau_max)
