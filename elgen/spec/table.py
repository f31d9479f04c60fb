"""Typed, path-aware access to one TOML table, with specific errors and unknown-key detection."""
from __future__ import annotations

import difflib
import math
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from ..errors import ExpressionError, SpecError
from . import expr
from .loader import Sources

MISSING = object()


def _type_name(v: Any) -> str:
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string",
            list: "a list", dict: "a table"}.get(type(v), type(v).__name__)


class Table:
    """One table of the spec at dotted path ``key``; every accessor records the key as known."""

    def __init__(self, data: Mapping, key: str, sources: Sources):
        if not isinstance(data, Mapping):
            raise sources.error(key, f"expected a table, got {_type_name(data)}")
        self.data = data
        self.key = key
        self.sources = sources
        self.known: set[str] = set()

    # -- basics --------------------------------------------------------------------------------
    def path(self, name: str) -> str:
        return f"{self.key}.{name}" if self.key else name

    def error(self, name: str | None, message: str) -> SpecError:
        return self.sources.error(self.path(name) if name else self.key, message)

    def has(self, name: str) -> bool:
        self.known.add(name)
        return name in self.data

    def raw(self, name: str, default: Any = MISSING) -> Any:
        self.known.add(name)
        if name not in self.data:
            if default is MISSING:
                raise self.error(name, "is required but missing")
            return default
        return self.data[name]

    def sub(self, name: str, required: bool = False) -> "Table | None":
        self.known.add(name)
        if name not in self.data:
            if required:
                raise self.error(name, "table is required but missing")
            return None
        return Table(self.data[name], self.path(name), self.sources)

    def finish(self, extra_known: Iterable[str] = ()) -> None:
        """Raise for keys nobody asked for: they are usually typos."""
        known = self.known | set(extra_known)
        for k in self.data:
            if k not in known:
                hint = difflib.get_close_matches(k, sorted(known), n=1)
                more = f"; did you mean '{hint[0]}'?" if hint else ""
                allowed = ", ".join(sorted(known)) or "none"
                raise self.error(k, f"unknown key (allowed here: {allowed}){more}")

    # -- scalars -------------------------------------------------------------------------------
    def number(self, name: str, default: Any = MISSING, *, positive: bool = False, nonnegative: bool = False,
               lo: float | None = None, hi: float | None = None, open_lo: bool = False,
               open_hi: bool = False) -> float:
        value = self.raw(name, default)
        if value is default and default is not MISSING:
            return value
        return check_number(value, self.path(name), self.sources, positive=positive, nonnegative=nonnegative,
                            lo=lo, hi=hi, open_lo=open_lo, open_hi=open_hi)

    def integer(self, name: str, default: Any = MISSING, *, minimum: int | None = None) -> int:
        value = self.raw(name, default)
        if value is default and default is not MISSING:
            return value
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(name, f"expected an integer, got {_type_name(value)} {value!r}")
        if minimum is not None and value < minimum:
            raise self.error(name, f"expected an integer >= {minimum}, got {value}")
        return value

    def string(self, name: str, default: Any = MISSING, *, choices: Sequence[str] | None = None) -> str:
        value = self.raw(name, default)
        if value is default and default is not MISSING:
            return value
        if not isinstance(value, str):
            raise self.error(name, f"expected a string, got {_type_name(value)} {value!r}")
        if choices is not None and value not in choices:
            hint = difflib.get_close_matches(value, choices, n=1)
            more = f" (did you mean '{hint[0]}'?)" if hint else ""
            raise self.error(name, f"expected one of {', '.join(choices)}, got {value!r}{more}")
        return value

    def boolean(self, name: str, default: Any = MISSING) -> bool:
        value = self.raw(name, default)
        if not isinstance(value, bool):
            raise self.error(name, f"expected true or false, got {_type_name(value)} {value!r}")
        return value

    # -- arrays --------------------------------------------------------------------------------
    def vector(self, name: str, length: int | None = None, default: Any = MISSING, **checks) -> np.ndarray:
        value = self.raw(name, default)
        if value is default and default is not MISSING:
            return value
        return check_vector(value, self.path(name), self.sources, length, **checks)

    def matrix(self, name: str, shape: tuple[int | None, int | None] = (None, None), default: Any = MISSING,
               **checks) -> np.ndarray:
        value = self.raw(name, default)
        if value is default and default is not MISSING:
            return value
        return check_matrix(value, self.path(name), self.sources, shape, **checks)

    def per_follower(self, name: str, n: int, default: Any = MISSING, **checks) -> np.ndarray:
        """A scalar (same for every follower) or a list of n values; returns shape (n,)."""
        value = self.raw(name, default)
        if value is default and default is not MISSING:
            if default is None:
                return None
            value = default
        key = self.path(name)
        if isinstance(value, list):
            if len(value) != n:
                raise self.sources.error(key, f"expected a number or a list of {n} values (one per follower), "
                                              f"got a list of {len(value)}")
            return check_vector(value, key, self.sources, n, **checks)
        return np.full(n, check_number(value, key, self.sources, **checks))


def check_number(value: Any, key: str, sources: Sources, *, positive: bool = False, nonnegative: bool = False,
                 lo: float | None = None, hi: float | None = None, open_lo: bool = False,
                 open_hi: bool = False) -> float:
    """A finite number; a string is read as a constant expression (e.g. "pi/6")."""
    if isinstance(value, bool):
        raise sources.error(key, f"expected a number, got a boolean {value!r}")
    if isinstance(value, str):
        try:
            node = expr.parse(value, allowed=())
        except ExpressionError as exc:
            raise sources.error(key, f"expected a number or a constant expression: {exc}") from None
        x = expr.evaluate(node, {})
    elif isinstance(value, (int, float)):
        x = float(value)
    else:
        raise sources.error(key, f"expected a number, got {_type_name(value)}")
    if not math.isfinite(x):
        raise sources.error(key, f"expected a finite number, got {x}")
    if positive and not x > 0:
        raise sources.error(key, f"expected a positive number, got {x:g}")
    if nonnegative and x < 0:
        raise sources.error(key, f"expected a non-negative number, got {x:g}")
    if lo is not None and (x < lo or (open_lo and x == lo)):
        raise sources.error(key, f"expected a number {'>' if open_lo else '>='} {lo:g}, got {x:g}")
    if hi is not None and (x > hi or (open_hi and x == hi)):
        raise sources.error(key, f"expected a number {'<' if open_hi else '<='} {hi:g}, got {x:g}")
    return x


def check_vector(value: Any, key: str, sources: Sources, length: int | None = None, **checks) -> np.ndarray:
    if not isinstance(value, list):
        raise sources.error(key, f"expected a list of numbers, got {_type_name(value)}")
    if length is not None and len(value) != length:
        raise sources.error(key, f"expected a list of {length} numbers, got {len(value)}")
    return np.array([check_number(v, f"{key}[{i}]", sources, **checks) for i, v in enumerate(value)], dtype=float)


def check_matrix(value: Any, key: str, sources: Sources, shape: tuple[int | None, int | None] = (None, None),
                 **checks) -> np.ndarray:
    rows, cols = shape
    if not isinstance(value, list) or not all(isinstance(r, list) for r in value):
        raise sources.error(key, f"expected a matrix (a list of rows, each a list of numbers), got {_type_name(value)}")
    if rows is not None and len(value) != rows:
        raise sources.error(key, f"expected {rows} rows, got {len(value)}")
    if len(value) == 0:
        raise sources.error(key, "expected a non-empty matrix")
    width = len(value[0]) if cols is None else cols
    for i, r in enumerate(value):
        if len(r) != width:
            raise sources.error(f"{key}[{i}]", f"expected {width} entries in every row, got {len(r)}")
    return np.array([[check_number(v, f"{key}[{i}][{j}]", sources, **checks) for j, v in enumerate(r)]
                     for i, r in enumerate(value)], dtype=float)
