"""What a sweep runs: a grid over dotted spec keys and/or random samples, each sample one simulation.

Each sample is a set of spec overrides with a stable id (its index and a hash of its overrides), so a
rerun into the same folder can tell which samples are already done.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
import re
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from ..errors import SpecError
from ..network import Network
from ..spec import Spec

VARY_FORMAT = "KEY=LO:HI:N (linear grid), KEY=LO:HI:N:log (log grid) or KEY=[v1,v2,...]"
RANDOM_FORMAT = "KEY=LO:HI (uniform; every entry of an array-valued key is drawn independently)"
_NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


@dataclass(frozen=True)
class Axis:
    key: str
    values: tuple


@dataclass(frozen=True)
class RandomRange:
    key: str
    lo: float
    hi: float


@dataclass(frozen=True)
class RandomGraph:
    """Random follower digraphs with a directed spanning tree rooted at the leader."""

    density: float              # probability of each extra follower-follower edge
    weight_lo: float = 0.5
    weight_hi: float = 2.0
    undirected: bool = False    # symmetric follower graph (needed by variable_gain)


@dataclass(frozen=True)
class Sample:
    index: int
    overrides: dict             # dotted key -> value, applied with Spec.with_overrides
    values: dict                # what goes into the results table (scalars; arrays summarised)
    id: str = ""

    def __post_init__(self):
        if not self.id:
            digest = hashlib.sha1(json.dumps(self.overrides, sort_keys=True, default=_num).encode()).hexdigest()[:10]
            object.__setattr__(self, "id", f"s{self.index:06d}-{digest}")


@dataclass
class Plan:
    axes: list[Axis] = field(default_factory=list)
    randoms: list[RandomRange] = field(default_factory=list)
    graph: RandomGraph | None = None
    samples: int = 0
    seed: int = 0
    points: list[Sample] = field(default_factory=list)

    def describe(self) -> dict:
        return {"axes": [{"key": a.key, "values": list(a.values)} for a in self.axes],
                "random": [{"key": r.key, "lo": r.lo, "hi": r.hi} for r in self.randoms],
                "graph": None if self.graph is None else vars(self.graph),
                "samples": self.samples, "seed": self.seed, "n_points": len(self.points),
                "ids": [s.id for s in self.points]}


def _num(v):
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    return str(v)


def _bad(option: str, text: str, message: str) -> SpecError:
    key = text.split("=", 1)[0].strip() if "=" in text else text
    return SpecError(f"{option} {text!r}: {message}", file="command line", key=key or None)


def parse_vary(text: str) -> Axis:
    if "=" not in text:
        raise _bad("--vary", text, f"expected {VARY_FORMAT}")
    key, rhs = (s.strip() for s in text.split("=", 1))
    if not key:
        raise _bad("--vary", text, "the key is empty")
    if rhs.startswith("["):
        if not rhs.endswith("]"):
            raise _bad("--vary", text, f"unterminated list; expected {VARY_FORMAT}")
        items = [s.strip() for s in rhs[1:-1].split(",") if s.strip()]
        if not items:
            raise _bad("--vary", text, "the list of values is empty")
        values = []
        for it in items:
            values.append(float(it) if re.fullmatch(_NUM, it) else it.strip("\"'"))
        return Axis(key, tuple(values))
    parts = rhs.split(":")
    if len(parts) not in (3, 4) or not all(re.fullmatch(_NUM, p.strip()) for p in parts[:2]):
        raise _bad("--vary", text, f"expected {VARY_FORMAT}")
    lo, hi = float(parts[0]), float(parts[1])
    if not re.fullmatch(r"\d+", parts[2].strip()) or int(parts[2]) < 1:
        raise _bad("--vary", text, f"N must be a positive integer, got {parts[2]!r}")
    n = int(parts[2])
    scale = parts[3].strip() if len(parts) == 4 else "lin"
    if scale not in ("lin", "log"):
        raise _bad("--vary", text, f"the scale must be 'lin' or 'log', got {scale!r}")
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise _bad("--vary", text, "the range must be finite")
    if n > 1 and lo == hi:
        raise _bad("--vary", text, "LO equals HI but N > 1")
    if scale == "log":
        if lo <= 0 or hi <= 0:
            raise _bad("--vary", text, "a log grid needs LO, HI > 0")
        values = np.geomspace(lo, hi, n)
    else:
        values = np.linspace(lo, hi, n)
    return Axis(key, tuple(float(v) for v in values))


def parse_random(text: str) -> RandomRange:
    if "=" not in text:
        raise _bad("--random", text, f"expected {RANDOM_FORMAT}")
    key, rhs = (s.strip() for s in text.split("=", 1))
    parts = rhs.split(":")
    if not key or len(parts) != 2 or not all(re.fullmatch(_NUM, p.strip()) for p in parts):
        raise _bad("--random", text, f"expected {RANDOM_FORMAT}")
    lo, hi = float(parts[0]), float(parts[1])
    if not lo < hi:
        raise _bad("--random", text, f"LO must be below HI, got {lo:g}:{hi:g}")
    return RandomRange(key, lo, hi)


def _lookup(data: dict, key: str):
    node: Any = data
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return None, False
        node = node[part]
    return node, True


def validate_keys(spec: Spec, plan: Plan) -> None:
    """Every varied key must name something the spec accepts: try the first value of each now."""
    for key, value in [(a.key, a.values[0]) for a in plan.axes] + \
                      [(r.key, _draw_like(spec, r, np.random.default_rng(0))) for r in plan.randoms]:
        try:
            s = spec.with_overrides({key: value})
            if key.startswith("agent."):
                s.agent
        except SpecError as exc:
            raise SpecError(f"cannot vary '{key}': {exc.reason}", file="command line", key=key) from None


def _draw_like(spec: Spec, r: RandomRange, rng: np.random.Generator):
    current, found = _lookup(spec.data, r.key)
    if found and isinstance(current, list):
        shape = np.array(current, dtype=object).shape      # entries may be expressions like "pi/6"
        return rng.uniform(r.lo, r.hi, size=shape).tolist()
    if r.key.startswith("initial.") and r.key.split(".")[1] in ("q", "dq"):
        return rng.uniform(r.lo, r.hi, size=(spec.n, spec.dof)).tolist()
    return float(rng.uniform(r.lo, r.hi))


def random_digraph(n: int, graph: RandomGraph, rng: np.random.Generator) -> list[list[float]]:
    """Edges [i, j, a_ij]: a random spanning tree rooted at the leader plus extra edges with probability density."""
    edges: dict[tuple[int, int], float] = {}
    order = rng.permutation(np.arange(1, n + 1))
    placed = [0]
    for i in order:
        parent = int(rng.choice(placed))
        edges[(int(i), parent)] = float(rng.uniform(graph.weight_lo, graph.weight_hi))
        placed.append(int(i))
    for i in range(1, n + 1):
        for j in range(1, n + 1):
            if i != j and (i, j) not in edges and rng.random() < graph.density:
                edges[(i, j)] = float(rng.uniform(graph.weight_lo, graph.weight_hi))
    if graph.undirected:
        for (i, j), w in list(edges.items()):
            if j != 0:
                edges[(j, i)] = edges[(i, j)] = max(w, edges.get((j, i), 0.0))
    out = [[i, j, w] for (i, j), w in sorted(edges.items())]
    Network.from_edges(out, n)   # sanity: a spanning tree from the leader by construction
    return out


def _summary_value(v):
    if isinstance(v, (int, float, str, bool)):
        return v
    arr = np.asarray(v, dtype=float)
    return float(np.linalg.norm(arr))


def build_plan(spec: Spec, vary: Sequence[str] = (), samples: int = 0, seed: int = 0,
               randoms: Sequence[str] = (), graph: RandomGraph | None = None) -> Plan:
    axes = [parse_vary(v) for v in vary]
    rands = [parse_random(r) for r in randoms]
    seen = set()
    for k in [a.key for a in axes] + [r.key for r in rands]:
        if k in seen:
            raise SpecError(f"'{k}' is varied twice", file="command line", key=k)
        seen.add(k)
    if samples < 0:
        raise SpecError(f"--samples must be >= 0, got {samples}", file="command line", key="--samples")
    if (rands or graph) and samples == 0:
        raise SpecError("random ranges or random graphs need --samples N", file="command line", key="--samples")
    if not axes and samples == 0:
        raise SpecError("nothing to sweep: give --vary KEY=LO:HI:N and/or --samples N", file="command line",
                        key="--vary")
    if graph is not None and spec.network.n < 1:
        raise SpecError("random graphs need at least one follower", file="command line", key="--random-graph")
    plan = Plan(axes=axes, randoms=rands, graph=graph, samples=samples, seed=seed)
    validate_keys(spec, plan)
    grid = list(itertools.product(*[a.values for a in axes])) if axes else [()]
    rng = np.random.default_rng(seed)
    index = 0
    for point in grid:
        base = {a.key: v for a, v in zip(axes, point)}
        for k in range(max(samples, 1)):
            overrides = dict(base)
            values = {key: _summary_value(v) for key, v in base.items()}
            if samples:
                for r in rands:
                    drawn = _draw_like(spec, r, rng)
                    overrides[r.key] = drawn
                    values[r.key if isinstance(drawn, float) else f"{r.key} (norm)"] = _summary_value(drawn)
                if graph is not None:
                    edges = random_digraph(spec.network.n, graph, rng)
                    overrides["network"] = {"edges": edges, "followers": spec.network.n}
                    values["graph_edges"] = len(edges)
                values["sample"] = k
            plan.points.append(Sample(index=index, overrides=overrides, values=values))
            index += 1
    return plan
