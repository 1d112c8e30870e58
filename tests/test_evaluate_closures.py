"""The evaluator's compiled expressions (evaluate.py, `Evaluator.expr`): each expression is
compiled once per evaluation and its closure run again by every repeat iteration; the fast
paths (builtins.FAST_FUNCTIONS, the vector arithmetic of `_vector_op`) give exactly what the
general path gives, or decline and leave the call to it."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hairc.compiler import ast
from hairc.compiler.builtins import FAST_FUNCTIONS, FUNCTIONS, CallContext, EvalError
from hairc.compiler.evaluate import Evaluator, _vector_op
from hairc.compiler.pipeline import compile_target
from hairc.compiler.values import ANGLE, LENGTH, SCALAR, Num, Str, Value, Vec
from hairc.diagnostics import Diagnostics, Span

SPAN = Span("t.hair", 1, 1, 1, 10)
COMPILE = Evaluator._compile  # the method itself, whatever a test patches in its place

REPEATED = """style s {{
    seed = 4
    repeat {n} as i {{
        let a = (i + uniform(0.2, 0.8)) * 360deg / {n}
        let v = (sin(a), 0, cos(a)) * 2cm + (0, 1cm, 0)
        field f = point_charge(strength: max(abs(sin(a)), 0.1), transform: translate(v))
    }}
}}
"""


def _compiled(monkeypatch: pytest.MonkeyPatch, n: int) -> list[ast.Expr]:
    """The expressions compiled while the style of `n` repeats is compiled."""
    compiled: list[ast.Expr] = []

    def counting(self: Evaluator, e: ast.Expr):
        compiled.append(e)
        return COMPILE(self, e)

    monkeypatch.setattr(Evaluator, "_compile", counting)
    result = compile_target("t.hair", text=REPEATED.format(n=n))
    assert result.ok, result.diagnostics
    assert len(result.style.primitives) == n  # type: ignore[union-attr]
    return compiled


def test_a_repeat_body_is_compiled_once_whatever_its_count(monkeypatch):
    """GIVEN a repeat whose body reads names, calls functions and draws WHEN its style is
    compiled with 3 and with 40 iterations THEN the same expressions are compiled, each once:
    every iteration after the first runs the closures already made."""
    few, many = _compiled(monkeypatch, 3), _compiled(monkeypatch, 40)
    assert len(few) == len(many) > 0
    assert len({id(e) for e in many}) == len(many)


# ---------------------------------------------------------------- fast built-ins
def _num(value: float, dim=SCALAR, integral: bool = False) -> Num:
    return Num(value, dim, Span("t.hair", 2, 1, 2, 4), integral)


ARGUMENTS: list[list[Value]] = [
    [_num(0.5)],
    [_num(30 * math.pi / 180, ANGLE)],
    [_num(0.02, LENGTH)],
    [_num(-4.0, integral=True)],
    [_num(0.0)],
    [_num(-0.0, LENGTH)],
    [_num(9.0), _num(4.0)],
    [_num(1.0, LENGTH), _num(2.0, LENGTH)],
    [_num(2.0, LENGTH), _num(1.0, LENGTH)],
    [_num(0.0), _num(1.0, LENGTH)],
    [_num(1.0, ANGLE), _num(-1.0, ANGLE)],
    [_num(0.0), _num(-0.0)],
    [_num(1.0, integral=True), _num(2.0, integral=True), _num(3.0)],
    [Str("x", SPAN)],
    [_num(1.0), Str("x", SPAN)],
    [],
]


def _general(name: str, values: list[Value]) -> tuple[Value | None, list, int]:
    """FUNCTIONS[name] of positional `values`: (its value or None, its diagnostics, draws)."""
    diags, draws = Diagnostics(), []
    ctx = CallContext(diags, SPAN, lambda: draws.append(1) or 0.25, lambda m, s: m + 0.5 * s)
    try:
        value = FUNCTIONS[name](ctx, [(None, v, v.span) for v in values])
    except EvalError:
        value = None
    return value, diags.items, len(draws)


@pytest.mark.parametrize("name", sorted(FAST_FUNCTIONS))
@pytest.mark.parametrize("values", ARGUMENTS)
def test_a_fast_function_gives_the_general_value_or_declines(name, values):
    """GIVEN a built-in function with a fast path and positional arguments of any kind WHEN
    the fast path is tried THEN it gives exactly the value the general function gives (value,
    dimension, integrality and span), drawing as often; or it declines (None) without drawing
    or reporting, and the general function then reports whatever is wrong."""
    diags, draws = Diagnostics(), []
    ctx = CallContext(diags, SPAN, lambda: draws.append(1) or 0.25, lambda m, s: m + 0.5 * s)
    fast = FAST_FUNCTIONS[name](ctx, list(values))
    general, reported, general_draws = _general(name, values)
    assert not diags.items
    if fast is None:
        assert not draws
        return
    assert fast == general and not reported
    assert len(draws) == general_draws


# ---------------------------------------------------------------- vector arithmetic
NUMBERS = st.builds(
    Num,
    st.sampled_from([0.0, -0.0, 1.0, -2.5, 3.0, 1e-300, 1e300, -7e305]),
    st.sampled_from([SCALAR, LENGTH, ANGLE]),
    st.just(SPAN),
    st.booleans(),
)
VECTORS = st.builds(
    lambda items: Vec(tuple(items), SPAN), st.lists(NUMBERS | st.just(Str("x", SPAN)), max_size=3)
)


@settings(max_examples=400, deadline=None)
@given(st.sampled_from("+-*/"), NUMBERS | VECTORS, NUMBERS | VECTORS)
def test_the_vector_fast_path_gives_what_binop_gives(op, a, b):
    """GIVEN two operands, vectors or numbers, of any dimensions and sizes WHEN `_vector_op`
    computes `a op b` THEN it gives what `_binop` gives, or declines (None) where `_binop`
    reports an error, or where the operands are no vector operation."""
    e = ast.BinOp(op, ast.Name(("a",), SPAN), ast.Name(("b",), SPAN), SPAN)
    fast = _vector_op(op, a, b, SPAN)
    diags = Diagnostics()
    try:
        general: Value | None = Evaluator(diags)._binop(e, a, b)
    except EvalError:
        general = None
    if fast is not None:
        assert fast == general and not diags.items
    elif general is not None:  # declined: no vector in it, or one divided by 0 (items or none)
        by_zero = op == "/" and isinstance(b, Num) and b.value == 0
        assert by_zero or not (isinstance(a, Vec) or isinstance(b, Vec))
