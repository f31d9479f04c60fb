"""The whitelist expression parser: correct precedence, exact SymPy/CasADi agreement, nothing executed."""
from __future__ import annotations

import math

import casadi as ca
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from elgen.errors import ExpressionError
from elgen.spec import expr

NAMES = ["a", "b", "q1"]
VALUES = {"a": 0.7, "b": -1.3, "q1": 2.1}


def both(text: str) -> tuple[float, float]:
    node = expr.parse(text, allowed=NAMES)
    syms = {n: sp.Symbol(n) for n in NAMES}
    s = float(expr.to_sympy(node, syms).subs({syms[k]: v for k, v in VALUES.items()}))
    x = ca.SX.sym("x", 3)
    cx = expr.to_casadi(node, {"a": x[0], "b": x[1], "q1": x[2]})
    c = float(ca.Function("f", [x], [cx])([VALUES["a"], VALUES["b"], VALUES["q1"]]))
    return s, c


@pytest.mark.parametrize("text, expected", [
    ("1 + 2*3", 7.0),
    ("2^3^2", 2.0 ** 9),               # right-associative
    ("-2^2", -4.0),                    # power binds tighter than unary minus
    ("2^-1", 0.5),
    ("2**3", 8.0),
    ("(1+2)*3", 9.0),
    ("a - b - 1", 0.7 + 1.3 - 1),      # left-associative
    ("a / b / 2", 0.7 / -1.3 / 2),
    ("sin(q1)^2 + cos(q1)^2", 1.0),
    ("sqrt(abs(b)) * exp(log(2))", math.sqrt(1.3) * 2),
    ("pi/6", math.pi / 6),
    ("1.5e-3*2", 3e-3),
    (".5 + 5.", 5.5),
    ("+a", 0.7),
    ("atan(1)*4", math.pi),
])
def test_values_and_precedence(text, expected):
    s, c = both(text)
    assert s == pytest.approx(expected, rel=1e-12, abs=1e-14)
    assert c == pytest.approx(expected, rel=1e-12, abs=1e-14)


def test_decimal_literals_are_exact_in_sympy():
    node = expr.parse("0.1 + 0.2", allowed=[])
    assert expr.to_sympy(node, {}) == sp.Rational(3, 10)


@pytest.mark.parametrize("text, fragment", [
    ("__import__('os').system('touch {marker}')", "not an allowed function"),
    ("a.real", "unexpected character '.'"),
    ("lambda x: x", "unknown name 'lambda'"),
    ("eval('1')", "not an allowed function"),
    ("exec('import os')", "not an allowed function"),
    ("a[0]", "unexpected character '['"),
    ("a if b else 1", "unexpected 'if'"),
    ("open('{marker}', 'w')", "not an allowed function"),
    ("sin", "must be followed by '('"),
    ("sin(a, b)", "unexpected character ','"),
    ("a +", "unexpected end"),
    ("(a + b", "expected ')'"),
    ("a b", "unexpected 'b'"),
    ("c + 1", "unknown name 'c'"),
    ("1 = 1", "unexpected character '='"),
    ("", "empty expression"),
    ("a; b", "unexpected character ';'"),
    ("`a`", "unexpected character '`'"),
])
def test_rejections_run_nothing(text, fragment, tmp_path):
    marker = tmp_path / "pwned"
    text = text.replace("{marker}", str(marker))
    with pytest.raises(ExpressionError) as info:
        expr.parse(text, allowed=NAMES)
    assert fragment in str(info.value)
    assert not marker.exists()


def test_error_reports_column():
    with pytest.raises(ExpressionError) as info:
        expr.parse("a + b.c", allowed=NAMES)
    assert info.value.position == 5
    assert "column 6" in str(info.value)


def test_depth_limit_is_an_error_not_a_crash():
    deep = "(" * 500 + "1" + ")" * 500
    with pytest.raises(ExpressionError, match="nested deeper"):
        expr.parse(deep)
    with pytest.raises(ExpressionError, match="nested deeper"):
        expr.parse("-" * 500 + "1")


def test_non_string_rejected():
    with pytest.raises(ExpressionError):
        expr.parse(3.0)  # type: ignore[arg-type]


# ---- property-based: random well-formed expressions agree with a reference evaluator ------------
def _expressions():
    leaves = st.one_of(st.sampled_from(NAMES + ["pi"]),
                       st.floats(0.1, 9.0, allow_nan=False).map(lambda v: f"{v:.4g}"))

    def extend(children):
        binary = st.tuples(children, st.sampled_from(["+", "-", "*"]), children).map(
            lambda t: (f"({t[0][0]} {t[1]} {t[2][0]})", _ref_bin(t[0][1], t[1], t[2][1])))
        unary = st.tuples(st.sampled_from(["sin", "cos", "-"]), children).map(
            lambda t: (f"{t[0]}({t[1][0]})", _ref_un(t[0], t[1][1])))
        return st.one_of(binary, unary)

    base = leaves.map(lambda s: (s, VALUES.get(s, math.pi if s == "pi" else None) if not s[0].isdigit()
                                 else float(s)))
    return st.recursive(base, extend, max_leaves=12)


def _ref_bin(a, op, b):
    return {"+": a + b, "-": a - b, "*": a * b}[op]


def _ref_un(f, a):
    return {"sin": math.sin(a), "cos": math.cos(a), "-": -a}[f]


@settings(max_examples=150, deadline=None)
@given(_expressions())
def test_random_expressions_match_reference(pair):
    text, ref = pair
    s, c = both(text)
    assert s == pytest.approx(ref, rel=1e-9, abs=1e-9)
    assert c == pytest.approx(ref, rel=1e-9, abs=1e-9)


@settings(max_examples=300, deadline=None)
@given(st.text(alphabet="ab1+-*/^().,;[]_ \"'=:", max_size=30))
def test_arbitrary_text_never_raises_anything_but_expression_error(text):
    try:
        expr.parse(text, allowed=NAMES)
    except ExpressionError:
        pass


def test_sympy_to_casadi_roundtrip():
    q = sp.Symbol("q")
    e = sp.sin(q) ** 2 * sp.sqrt(q) + 1 / q + q ** 3 - sp.Abs(q) + sp.pi
    x = ca.SX.sym("x")
    f = ca.Function("f", [x], [expr.sympy_to_casadi(e, {q: x})])
    assert float(f(0.8)) == pytest.approx(float(e.subs(q, 0.8)), rel=1e-14)
