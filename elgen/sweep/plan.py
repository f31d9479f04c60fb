"""What a sweep runs: a grid over dotted spec keys and/or random samples, each sample one simulation.

Each sample is a set of spec overrides with a stable id (its index and a hash of its overrides), so a
rerun into the same folder can tell which samples are already done. The plan is checked before anything
runs: every grid value of every key, and both ends of every random range, must give a valid spec.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
import re
import tomllib
from dataclasses import asdict, dataclass, field
from typing import Any, Sequence

import numpy as np

from ..errors import ExpressionError, SpecError
from ..spec import expr
from ..network import Network
from ..spec import Spec

VARY_FORMAT = "KEY=LO:HI:N (linear grid), KEY=LO:HI:N:log (log grid) or KEY=[v1,v2,...]"
RANDOM_FORMAT = "KEY=LO:HI (uniform; every entry of an array-valued key is drawn independently)"
CLI = "command line"
# Keys whose value changes the generated code (the rest are runtime inputs of one build).
STRUCTURAL = ("name", "agent", "followers", "controller.kind", "trigger.kind", "trigger.f", "trigger.deta")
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
            digest = hashlib.sha1(canonical(self.overrides).encode()).hexdigest()[:10]
            object.__setattr__(self, "id", f"s{self.index:06d}-{digest}")


@dataclass
class Plan:
    axes: list[Axis] = field(default_factory=list)
    randoms: list[RandomRange] = field(default_factory=list)
    graph: RandomGraph | None = None
    samples: int = 0
    seed: int = 0
    points: list[Sample] = field(default_factory=list)

    @property
    def value_columns(self) -> list[str]:
        """The table's columns for the varied values, in the order they were given."""
        cols: list[str] = []
        for s in self.points:
            for k in s.values:
                if k not in cols:
                    cols.append(k)
        return cols

    def describe(self) -> dict:
        return {"axes": [{"key": a.key, "values": list(a.values)} for a in self.axes],
                "random": [asdict(r) for r in self.randoms],
                "graph": None if self.graph is None else asdict(self.graph),
                "samples": self.samples, "seed": self.seed, "n_points": len(self.points)}

    def structures(self, points: Sequence[Sample] | None = None) -> list[dict]:
        """The distinct structural overrides among ``points`` (one build each); [{}] when none varies."""
        seen: dict[str, dict] = {}
        for s in self.points if points is None else points:
            sub = {k: v for k, v in s.overrides.items() if is_structural(k)}
            seen.setdefault(canonical(sub), sub)
        return list(seen.values()) or [{}]


def canonical(obj) -> str:
    return json.dumps(obj, sort_keys=True, default=_num)


def is_structural(key: str) -> bool:
    return any(key == p or key.startswith(p + ".") for p in STRUCTURAL)


def _num(v):
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    return str(v)


def _bad(option: str, text: str, message: str) -> SpecError:
    key = text.split("=", 1)[0].strip() if "=" in text else text
    return SpecError(f"{option} {text!r}: {message}", file=CLI, key=key or None)


def _value(text: str):
    """One list item, read as ``--set`` reads a value (elgen.spec.loader.parse_override): a TOML value
    (number, bool, quoted string, list), else a bare string such as ``mixed`` or ``pi/6``."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text.strip("\"'")


def _list_items(rhs: str) -> list[str] | list[Any]:
    """The values of ``[v1, v2, ...]``: the whole list as TOML when it is one (nested lists, quoted strings),
    else split at commas (bare words)."""
    try:
        return tomllib.loads(f"v = {rhs}")["v"]
    except tomllib.TOMLDecodeError:
        return [_value(s.strip()) if s.strip() else "" for s in rhs[1:-1].split(",")]


def parse_vary(text: str) -> Axis:
    if "=" not in text:
        raise _bad("--vary", text, f"expected {VARY_FORMAT}")
    key, rhs = (s.strip() for s in text.split("=", 1))
    if not key:
        raise _bad("--vary", text, "the key is empty")
    if rhs.startswith("["):
        if not rhs.endswith("]"):
            raise _bad("--vary", text, f"unterminated list; expected {VARY_FORMAT}")
        values = tuple(_list_items(rhs))
        if not values:
            raise _bad("--vary", text, "the list of values is empty")
        if any(v == "" for v in values):
            raise _bad("--vary", text, "the list has an empty item")
        if len(set(map(canonical, values))) != len(values):
            raise _bad("--vary", text, "the list repeats a value")
        return Axis(key, values)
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
        return Axis(key, tuple(float(v) for v in np.geomspace(lo, hi, n)))
    whole = all(re.fullmatch(r"[-+]?\d+", p.strip()) for p in parts[:2])
    if whole and (n == 1 or (int(hi) - int(lo)) % (n - 1) == 0):     # integer keys (max_steps, ...) stay integers
        return Axis(key, tuple(int(v) for v in np.linspace(int(lo), int(hi), n).round()))
    return Axis(key, tuple(float(v) for v in np.linspace(lo, hi, n)))


def parse_random(text: str) -> RandomRange:
    if "=" not in text:
        raise _bad("--random", text, f"expected {RANDOM_FORMAT}")
    key, rhs = (s.strip() for s in text.split("=", 1))
    parts = rhs.split(":")
    if not key or len(parts) != 2 or not all(re.fullmatch(_NUM, p.strip()) for p in parts):
        raise _bad("--random", text, f"expected {RANDOM_FORMAT}")
    lo, hi = float(parts[0]), float(parts[1])
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise _bad("--random", text, "the range must be finite")
    if not lo < hi:
        raise _bad("--random", text, f"LO must be below HI, got {lo:g}:{hi:g}")
    return RandomRange(key, lo, hi)


def lookup(data: dict, key: str):
    """(value, found) of the dotted ``key`` in the spec data (list entries 1-based, as followers.2)."""
    node: Any = data
    for part in key.split("."):
        if isinstance(node, list) and part.isdigit() and 1 <= int(part) <= len(node):   # followers.2: 1-based
            node = node[int(part) - 1]
            continue
        if not isinstance(node, dict) or part not in node:
            return None, False
        node = node[part]
    return node, True


def _reason(spec: Spec, key: str, value) -> str | None:
    """Why ``key = value`` on its own gives no valid spec (None: it does)."""
    try:
        s = spec.with_overrides({key: value})
        if key.startswith("agent.") or key.startswith("followers."):
            for g in s.groups:
                s.group_model(g)
    except SpecError as exc:
        return exc.reason
    return None


def _shown(v) -> str:
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return f"{v:g}"
    return repr(v) if isinstance(v, (str, bool)) else "an array"


def validate_keys(spec: Spec, plan: Plan) -> None:
    """Every grid value (each on its own, on the base spec) and both ends of every random range must give
    a valid spec, so a typo or an inadmissible range fails before anything runs."""
    checks = [("--vary", a.key, list(a.values)) for a in plan.axes] + \
             [("--random", r.key, [_fill_like(spec, r.key, r.lo), _fill_like(spec, r.key, r.hi)]) for r in plan.randoms]
    for option, key, values in checks:
        bad = [(v, why) for v in values if (why := _reason(spec, key, v)) is not None]
        if bad:
            listed = ", ".join(_shown(v) for v, _ in bad)
            raise SpecError(f"{option} cannot set '{key}' to {listed}: {bad[0][1]}", file=CLI, key=key)


def _shape(spec: Spec, key: str):
    current, found = lookup(spec.data, key)
    if found and isinstance(current, list):
        return np.array(current, dtype=object).shape      # entries may be expressions like "pi/6"
    if key in ("initial.q", "initial.dq"):
        return (spec.n, spec.dof)
    return None


def _fill_like(spec: Spec, key: str, value: float):
    shape = _shape(spec, key)
    return value if shape is None else np.full(shape, value).tolist()


def _draw_like(spec: Spec, r: RandomRange, rng: np.random.Generator):
    shape = _shape(spec, r.key)
    if shape is None:
        return float(rng.uniform(r.lo, r.hi))
    return rng.uniform(r.lo, r.hi, size=shape).tolist()


def random_digraph(n: int, graph: RandomGraph, rng: np.random.Generator) -> list[list[float]]:
    """Edges [i, j, a_ij]: a random spanning tree rooted at the leader plus extra edges with probability density."""
    edges: dict[tuple[int, int], float] = {}
    order = rng.permutation(np.arange(1, n + 1))
    placed = [0]
    for i in order:     # each follower senses one agent already connected to the leader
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
    """The table column's value: numbers as they are, constant expressions ("pi/6") evaluated, other
    strings (e.g. a trigger kind) as they are, arrays by their norm."""
    if isinstance(v, (int, float, bool)):
        return v
    if isinstance(v, str):
        try:
            return expr.evaluate(expr.parse(v, allowed=()), {})
        except ExpressionError:
            return v
    return float(np.linalg.norm(np.asarray(_numbers(v), dtype=float)))


def _numbers(v):
    if isinstance(v, list):
        return [_numbers(x) for x in v]
    return _summary_value(v) if isinstance(v, str) else v


def build_plan(spec: Spec, vary: Sequence[str] = (), samples: int = 0, seed: int = 0,
               randoms: Sequence[str] = (), graph: RandomGraph | None = None, validate: bool = True) -> Plan:
    """The samples of a sweep: the Cartesian product of the ``vary`` axes, times ``samples`` random draws
    per grid point (``randoms`` ranges and/or a random ``graph``; one seeded stream for the whole plan).
    ``validate=False``: the caller checks every point itself (elgen compare, whose rules add keys)."""
    axes = [parse_vary(v) for v in vary]
    rands = [parse_random(r) for r in randoms]
    seen = set()
    for k in [a.key for a in axes] + [r.key for r in rands]:
        if k in seen:
            raise SpecError(f"'{k}' is varied twice", file=CLI, key=k)
        seen.add(k)
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 0:
        raise SpecError(f"--samples must be an integer >= 0, got {samples!r}", file=CLI, key="--samples")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise SpecError(f"--seed must be an integer >= 0, got {seed!r}", file=CLI, key="--seed")
    if samples and not (rands or graph):
        raise SpecError("--samples N draws from --random KEY=LO:HI and/or --random-graph; without them the "
                        "samples would be identical copies", file=CLI, key="--samples")
    if (rands or graph) and samples == 0:
        raise SpecError("random ranges or random graphs need --samples N", file=CLI, key="--samples")
    if not axes and samples == 0:
        raise SpecError("nothing to sweep: give --vary KEY=LO:HI:N and/or --samples N", file=CLI, key="--vary")
    if graph is not None:
        if "network" in seen or any(k.startswith("network.") for k in seen):
            raise SpecError("--random-graph replaces the network: do not also vary network keys", file=CLI,
                            key="--random-graph")
        if not 0.0 <= graph.density <= 1.0:
            raise SpecError(f"--random-graph DENSITY must be in [0, 1], got {graph.density}", file=CLI,
                            key="--random-graph")
        if not 0 < graph.weight_lo <= graph.weight_hi:
            raise SpecError(f"random graph weights need 0 < lo <= hi, got {graph.weight_lo}, {graph.weight_hi}",
                            file=CLI, key="--random-graph")
        if spec.controller is not None and spec.controller.kind == "variable_gain" and not graph.undirected:
            raise SpecError("variable_gain needs an undirected follower graph: add --undirected-graph", file=CLI,
                            key="--random-graph")
    plan = Plan(axes=axes, randoms=rands, graph=graph, samples=int(samples), seed=int(seed))
    if validate:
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
                    net = {"edges": edges, "followers": spec.network.n}
                    if spec.network.scale != 1.0:
                        net["scale"] = spec.network.scale
                    overrides = {"network": net, **overrides}      # first: a varied network.scale applies on top
                    values["graph_edges"] = len(edges)
                values["sample"] = k
            plan.points.append(Sample(index=index, overrides=overrides, values=values))
            index += 1
    return plan
