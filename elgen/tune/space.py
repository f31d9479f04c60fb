"""The search space of ``elgen tune``: one interval per tunable key (``--vary KEY=LO:HI[:log]``).

A key is tunable when it is a number (or an array of numbers, set to one value) of the spec's controller
or trigger table: a gain or a trigger parameter. Which keys exist is read from the spec and its schema,
not from a list here, so the parameters of new trigger rules (``trigger.lambda``, ``trigger.parameters.<name>``,
...) are tunable as soon as the spec accepts them. Structural keys (``*.kind``: they change the generated
code) and keys outside those tables (initial states, agent parameters, the network: see ``--random``) are
not. Both ends of every interval are applied to the spec and validated before anything runs.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any, Sequence

from ..errors import ExpressionError, SpecError
from ..spec import Spec, expr
from ..sweep.plan import is_structural, lookup

CLI = "command line"
VARY_FORMAT = "KEY=LO:HI (uniform) or KEY=LO:HI:log (log-uniform), e.g. controller.mu=1:100"
TABLES = ("controller", "trigger")
OTHER_TUNABLE = ("network.scale",)      # the graph's weight scale κ: a design variable too
_NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


@dataclass(frozen=True)
class Parameter:
    key: str
    lo: float
    hi: float
    log: bool = False

    def contains(self, value: float) -> bool:
        return self.lo <= value <= self.hi

    def describe(self) -> dict:
        return {"key": self.key, "lo": self.lo, "hi": self.hi, "log": self.log}


@dataclass(frozen=True)
class SearchSpace:
    parameters: tuple[Parameter, ...]

    @property
    def keys(self) -> list[str]:
        return [p.key for p in self.parameters]

    def describe(self) -> list[dict]:
        return [p.describe() for p in self.parameters]

    def contains(self, values: dict) -> bool:
        return all(p.key in values and p.contains(values[p.key]) for p in self.parameters)


def _bad(text: str, message: str, key: str | None = None) -> SpecError:
    if key is None:
        key = text.split("=", 1)[0].strip() if "=" in text else text.strip()
    return SpecError(f"--vary {text!r}: {message}", file=CLI, key=key or "--vary")


def parse_parameter(text: str) -> Parameter:
    """``KEY=LO:HI`` or ``KEY=LO:HI:log`` (numbers; LO < HI; LO > 0 for log)."""
    if "=" not in text:
        raise _bad(text, f"expected {VARY_FORMAT}", key="--vary")
    key, rhs = (s.strip() for s in text.split("=", 1))
    if not key or any(part == "" for part in key.split(".")):
        raise _bad(text, "the key is empty or malformed", key="--vary")
    parts = [p.strip() for p in rhs.split(":")]
    if len(parts) not in (2, 3) or not all(re.fullmatch(_NUM, p) for p in parts[:2]):
        raise _bad(text, f"expected {VARY_FORMAT} (a grid LO:HI:N is for elgen sweep)")
    scale = parts[2] if len(parts) == 3 else "lin"
    if scale not in ("lin", "log"):
        grid = " (LO:HI:N is a grid: that is elgen sweep's --vary)" if scale.isdigit() else ""
        raise _bad(text, f"the scale must be 'lin' or 'log', got {scale!r}{grid}")
    lo, hi = float(parts[0]), float(parts[1])
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise _bad(text, "the interval must be finite")
    if not lo < hi:
        raise _bad(text, f"LO must be below HI, got {parts[0]}:{parts[1]}")
    if scale == "log" and lo <= 0:
        raise _bad(text, "a log-uniform interval needs LO > 0")
    return Parameter(key, lo, hi, scale == "log")


def _is_number(v: Any) -> bool:
    if isinstance(v, bool):
        return False
    if isinstance(v, (int, float)):
        return True
    if isinstance(v, str):            # a constant expression such as "pi/6"
        try:
            expr.evaluate(expr.parse(v, allowed=()), {})
            return True
        except (ExpressionError, ValueError, TypeError, ZeroDivisionError):
            return False
    if isinstance(v, list):
        return bool(v) and all(_is_number(x) for x in v)
    return False


def _numeric_leaves(node: dict, prefix: str) -> list[str]:
    out = []
    for k, v in node.items():
        if isinstance(v, dict):
            out += _numeric_leaves(v, f"{prefix}.{k}")
        elif _is_number(v) and k != "kind":
            out.append(f"{prefix}.{k}")
    return out


def _table_parts(key: str) -> list[str] | None:
    """The key's parts from its controller/trigger table on (``followers.N.`` group prefixes allowed)."""
    parts = key.split(".")
    if len(parts) >= 3 and parts[0] == "followers" and parts[1].isdigit():
        parts = parts[2:]
    return parts if parts and parts[0] in TABLES else None


def not_tunable_reason(spec: Spec, key: str) -> str | None:
    """Why ``key`` is not a tunable gain or trigger parameter of ``spec`` (None: it is). Whether the key
    exists at all for the spec's controller and trigger kinds is left to the spec's own validation."""
    if key in OTHER_TUNABLE:
        return None
    parts = _table_parts(key)
    if parts is None:
        return ("not tunable: elgen tune varies the gains and trigger parameters of the spec's controller and "
                "trigger (controller.*, trigger.*); randomise other keys (initial states, agent parameters) "
                "with --random, or compare them with elgen sweep")
    grouped = len(parts) < len(key.split("."))        # followers.N.controller...: a group's own table
    if parts[-1] == "kind" or (not grouped and is_structural(key)):
        return ("structural (it changes the generated code), not a gain: compare kinds with elgen sweep "
                "--vary KEY=[...]")
    if len(parts) == 1:
        return f"a whole table; name one of its numbers, e.g. {key}.{'mu' if parts[0] == 'controller' else 'beta1'}"
    value, found = lookup(spec.data, key)
    if found:
        if isinstance(value, dict):
            leaves = _numeric_leaves(value, key)
            hint = f": tune one of its numbers ({', '.join(leaves)})" if leaves else ""
            return f"a table, not a number{hint}"
        if not _is_number(value):
            return f"not a number in this spec (its value is {value!r}), so not a gain or trigger parameter"
    return None


def build_space(spec: Spec, vary: Sequence[str]) -> SearchSpace:
    """Parse and check the ``--vary`` intervals against ``spec``: tunable keys, each given once, both ends
    admissible values of the spec (e.g. a positive μ)."""
    if not vary:
        raise SpecError("nothing to tune: give at least one --vary KEY=LO:HI", file=CLI, key="--vary")
    params = [parse_parameter(v) for v in vary]
    seen: set[str] = set()
    for p, text in zip(params, vary):
        if p.key in seen:
            raise _bad(text, "the key is varied twice", key=p.key)
        seen.add(p.key)
        why = not_tunable_reason(spec, p.key)
        if why is not None:
            raise _bad(text, why, key=p.key)
        for end in (p.lo, p.hi):
            try:
                spec.with_overrides({p.key: end})
            except SpecError as exc:
                raise _bad(text, f"cannot set it to {end:g}: {exc.reason}", key=p.key) from None
    return SearchSpace(tuple(params))


def spec_values(spec: Spec, space: SearchSpace) -> dict | None:
    """The spec's own values of the varied keys when each is one number inside its interval (per-follower
    lists with one value count), else None: the spec's gains as a point of the search."""
    out = {}
    for p in space.parameters:
        value, found = lookup(spec.data, p.key)
        if not found and p.key == "network.scale":
            value, found = 1.0, True                        # the default scale
        if not found:
            return None
        flat = value if isinstance(value, list) else [value]
        if any(isinstance(x, list) for x in flat) or not _is_number(flat):
            return None
        nums = {float(expr.evaluate(expr.parse(x, allowed=()), {})) if isinstance(x, str) else float(x)
                for x in flat}
        if len(nums) != 1:
            return None
        v = nums.pop()
        if not p.contains(v):
            return None
        out[p.key] = v
    return out
