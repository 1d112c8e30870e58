"""Stage 3, evaluate (its repeats): a repeat's body evaluated over all its iterations at once.

The evaluator (evaluate.py) runs a repeat's body once per iteration: each expression a tree of
closures that makes a Python object for every number it computes. For a style of many repeated
primitives (Fig. 6(d)'s 273 rollers) that interpretation is most of the compile. Here the body
runs once for the whole repeat, nested repeats flattened into one sequence of iterations: a
number is a list of its value at every iteration (`_Nums`), an operation a list comprehension
doing the float operations of the per-iteration evaluation in the same order, so each value is
bit for bit the one that evaluation gives (tests/test_repeats.py compares the two).

Rules:
- Natively: literals, names, vectors and lists, `-x`, + - * / of numbers and of vectors by the
  fast paths' rules (`_vector_op`), the fast built-ins (`FAST_FUNCTIONS`: trigonometry, sqrt,
  abs, min, max and the random draws, each iteration from its own stream, the draw's ordinal
  counted as the per-iteration evaluation counts it) and constructor calls. Any other call or
  operation (look_at(...), a transform product, a case a fast path declines) is evaluated
  iteration by iteration by the evaluator's own methods.
- The fields the body declares are added in the order the per-iteration evaluation adds them.
- Anything that could make the result differ from the per-iteration evaluation's abandons the
  attempt: an error or any other diagnostic, a dimension that differs between iterations, a
  nested repeat whose count does or that is over a limit, a `use`, a style near the primitive
  limit. The diagnostics and module lets the attempt evaluated are rolled back and the evaluator
  runs the repeat iteration by iteration, reporting what it reports."""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..ir.limits import MAX_PRIMITIVES
from . import ast
from .builtins import FAST_FUNCTIONS, FUNCTIONS, RANDOM_FUNCTIONS, CallContext, EvalError
from .schema import MAX_REPEAT, SCHEMAS
from .values import (
    ANGLE,
    SCALAR,
    Dim,
    ListV,
    Num,
    Obj,
    Str,
    Value,
    Vec,
    deep_copy,
)

if TYPE_CHECKING:
    from ..diagnostics import Span
    from .evaluate import Evaluator, _Scope


class _Abandon(Exception):
    """The batch cannot give what the per-iteration evaluation gives: run that instead."""


# ---------------------------------------------------------------- values over the iterations
@dataclass(slots=True)
class _Nums:
    """A number at every iteration: one dimension, span and integrality for all of them."""

    values: list[float]
    dim: Dim
    span: Span
    integral: bool


@dataclass(slots=True)
class _Seq:
    """A vector or a list whose items are values over the iterations."""

    kind: type  # Vec or ListV
    items: list[Any]
    span: Span


@dataclass(slots=True)
class _Obj:
    """A constructor call's object: its arguments over the iterations."""

    kind: str
    args: dict[str, Any]
    positional: list[Any]
    span: Span
    arg_spans: dict[str, Span]


@dataclass(slots=True)
class _Each:
    """Any value, one per iteration (what a call evaluated iteration by iteration gives)."""

    values: list[Value]


@dataclass(slots=True)
class _Same:
    """The same value at every iteration (a literal, a name bound outside the repeat)."""

    value: Value


_B = _Nums | _Seq | _Obj | _Each | _Same


def _at(b: _B, i: int) -> Value:
    """The value at iteration i, made as the per-iteration evaluation makes it (a fresh copy of
    anything mutable)."""
    if isinstance(b, _Nums):
        return Num(b.values[i], b.dim, b.span, b.integral)
    if isinstance(b, _Same):
        return deep_copy(b.value)
    if isinstance(b, _Each):
        return deep_copy(b.values[i])
    if isinstance(b, _Seq):
        return b.kind(tuple([_at(x, i) for x in b.items]), b.span)
    return Obj(
        b.kind,
        {k: _at(v, i) for k, v in b.args.items()},
        [_at(v, i) for v in b.positional],
        b.span,
        dict(b.arg_spans),
    )


def _grow(b: _B, c: int) -> _B:
    """A value of an enclosing repeat's iterations over a nested repeat's: each iteration's
    value c times over (the nested repeat runs c times inside each)."""
    if c == 1 or isinstance(b, _Same):
        return b
    if isinstance(b, _Nums):
        return _Nums([v for v in b.values for _ in range(c)], b.dim, b.span, b.integral)
    if isinstance(b, _Each):
        return _Each([deep_copy(v) for v in b.values for _ in range(c)])
    if isinstance(b, _Seq):
        return _Seq(b.kind, [_grow(x, c) for x in b.items], b.span)
    return _Obj(
        b.kind,
        {k: _grow(v, c) for k, v in b.args.items()},
        [_grow(v, c) for v in b.positional],
        b.span,
        b.arg_spans,
    )


def _respanned(b: _B, span: Span) -> _B:
    """What a name gives of its binding: the value copied to the name's place (evaluate's
    `_respan(deep_copy(v), span)` at every iteration)."""
    from .evaluate import _respan

    if isinstance(b, _Nums):
        return _Nums(b.values, b.dim, span, b.integral)
    if isinstance(b, _Same):
        return _Same(_respan(deep_copy(b.value), span))
    if isinstance(b, _Each):
        return _Each([_respan(deep_copy(v), span) for v in b.values])
    if isinstance(b, _Seq):
        return _Seq(b.kind, b.items, span)
    return _Obj(b.kind, b.args, b.positional, span, b.arg_spans)


def _numbers(b: _B, n: int) -> _Nums | None:
    """A value as numbers over the n iterations, or None if it is not a number at each."""
    if isinstance(b, _Nums):
        return b
    if isinstance(b, _Same) and isinstance(b.value, Num):
        v = b.value
        return _Nums([v.value] * n, v.dim, v.span, v.integral)
    return None


def _vector(b: _B) -> _Seq | None:
    """A value as a vector of items over the iterations, or None if it is not a vector."""
    if isinstance(b, _Seq):
        return b if b.kind is Vec else None
    if isinstance(b, _Same) and isinstance(b.value, Vec):
        return _Seq(Vec, [_Same(x) for x in b.value.items], b.value.span)
    return None


def _lift(values: list[Value]) -> _B:
    """Values evaluated iteration by iteration: numbers of one dimension, span and integrality
    become _Nums (for the arithmetic after them), anything else stays as it is."""
    nums = [v for v in values if type(v) is Num]
    if values and len(nums) == len(values):
        first = nums[0]
        if all(
            v.dim is first.dim and v.span is first.span and v.integral is first.integral
            for v in nums
        ):
            return _Nums([v.value for v in nums], first.dim, first.span, first.integral)
    return _Each(values)


# ---------------------------------------------------------------- the iterations
class _Level:
    """The iterations of one repeat (nested repeats flattened): per iteration its repeat
    indices, the suffix its random streams carry and its place in the order fields are added;
    the body's bindings over them."""

    def __init__(
        self,
        indices: list[tuple[int, ...]],
        keys: list[tuple[int, ...]],
        parent: _Level | None,
        factor: int,
        total: int,
    ):
        from .evaluate import stream_suffix

        self.n = len(indices)
        self.indices = indices
        self.keys = keys
        self.suffixes = [stream_suffix(ix) for ix in indices]
        self.names: dict[str, _B] = {}
        self.parent = parent
        self.factor = factor  # iterations per iteration of the parent
        self.total = total  # the body's runs with the repeats around it (the repeat limit)

    def nested(self, position: int, count: int) -> _Level:
        indices = [ix + (j,) for ix in self.indices for j in range(count)]
        keys = [k + (position, j) for k in self.keys for j in range(count)]
        return _Level(indices, keys, self, count, self.total * count)


# (place in the evaluation order, the field, its value, its repeat indices), or for a nested
# repeat's limit check (place, None, the fields it makes, ())
_Event = tuple[tuple[int, ...], ast.FieldDecl | None, Any, tuple[int, ...]]


class RepeatBatch:
    """One attempt at a repeat statement (`run`): True when its fields are added, False when the
    evaluator must run it iteration by iteration (nothing changed)."""

    def __init__(self, ev: Evaluator, scope: _Scope, style: str, prefix: tuple[str, ...]):
        self.ev, self.scope, self.style, self.prefix = ev, scope, style, prefix
        self.events: list[_Event] = []
        self.level: _Level
        self.streams: list[str] = []  # the statement's stream at each iteration
        self.draws = 0  # draws the statement made so far (at every iteration alike)

    def run(self, stmt: ast.Repeat, count: int, container: Any, indices: tuple[int, ...]) -> bool:
        ev = self.ev
        diags = ev.diags
        reported, memo = len(diags.items), dict(ev._let_memo)
        saved = (ev._stream, ev._draws)
        try:
            iterations = [indices + (i,) for i in range(count)]
            level = _Level(iterations, [(i,) for i in range(count)], None, 1, ev._repeats)
            if stmt.var:
                level.names[stmt.var] = _Nums(
                    [float(i) for i in range(count)], SCALAR, stmt.span, True
                )
            self._body(stmt.body, level)
            self.events.sort(key=lambda event: event[0])
            self._within_limit()
        except (_Abandon, EvalError):
            for d in diags.items[reported:]:
                diags._seen.discard(d)
            del diags.items[reported:]
            ev._let_memo.clear()
            ev._let_memo.update(memo)
            return False
        finally:
            ev._stream, ev._draws = saved
        for _, field_stmt, value, at in self.events:
            if field_stmt is None:
                continue
            ev._fields += 1
            try:
                ev._add_field(field_stmt, value, container, at)
            except EvalError:
                continue
        return True

    def _within_limit(self) -> None:
        """The primitive limit's checks as the per-iteration evaluation makes them, in its
        order: at each field (the count so far) and at each nested repeat (the count so far
        and all the fields that repeat makes, at every iteration of the repeats around it)."""
        fields = self.ev._fields
        for _, field_stmt, made, _ in self.events:
            if field_stmt is None:
                if fields + made > MAX_PRIMITIVES:  # type: ignore[operator]
                    raise _Abandon  # the evaluator reports it
            else:
                fields += 1
                if fields > MAX_PRIMITIVES:
                    raise _Abandon

    # ------------------------------------------------------------ statements
    def _begin(self, level: _Level, path: tuple[str, ...]) -> None:
        from .evaluate import stream_head

        head = stream_head(self.style, self.prefix + path)
        self.streams = [head + s for s in level.suffixes]
        self.draws = 0

    def _body(self, body: tuple[ast.Stmt, ...], level: _Level) -> None:
        if not level.n:
            return  # a nested repeat of 0: its body runs at no iteration
        for position, stmt in enumerate(body):
            self.level = level
            if isinstance(stmt, ast.Let):
                self._begin(level, ("let", stmt.name))
                level.names[stmt.name] = self.value(stmt.value)
            elif isinstance(stmt, ast.FieldDecl):
                self._begin(level, ("fields", stmt.name))
                value = self.value(stmt.value)
                self.events += [
                    (level.keys[i] + (position,), stmt, _at(value, i), level.indices[i])
                    for i in range(level.n)
                ]
            elif isinstance(stmt, ast.Repeat):
                self._nested(stmt, position, level)
            else:  # a `use` (its expansion is the evaluator's), or what a repeat may not hold
                raise _Abandon

    def _nested(self, stmt: ast.Repeat, position: int, level: _Level) -> None:
        self._begin(level, ("repeat",))
        count_value = self.value(stmt.count)
        counts = {self._count(_at(count_value, i)) for i in range(level.n)}
        if len(counts) != 1 or any(
            not isinstance(s, (ast.FieldDecl, ast.Let, ast.Repeat)) for s in stmt.body
        ):
            raise _Abandon  # counts that differ between iterations, or a statement to expand
        (count,) = counts
        if level.total * count > MAX_REPEAT:
            raise _Abandon
        inner = level.nested(position, count)
        made = sum(isinstance(s, ast.FieldDecl) for s in stmt.body) * inner.total
        self.events += [(k + (position,), None, made, ()) for k in level.keys]
        if stmt.var:
            inner.names[stmt.var] = _Nums(
                [float(ix[-1]) for ix in inner.indices], SCALAR, stmt.span, True
            )
        self._body(stmt.body, inner)
        self.level = level

    @staticmethod
    def _count(v: Value) -> int:
        if not isinstance(v, Num) or v.dim != SCALAR or not v.integral:
            raise _Abandon
        if not 0 <= v.value <= MAX_REPEAT:
            raise _Abandon
        return int(v.value)

    # ------------------------------------------------------------ expressions
    def value(self, e: ast.Expr) -> _B:
        method = _VALUE.get(type(e))
        if method is None:  # an expression this batch does not know: the evaluator's
            raise _Abandon
        return method(self, e)

    def _literal(self, e: ast.Number | ast.ColourLit) -> _B:
        from .evaluate import _colour, _number

        v = _number(e) if isinstance(e, ast.Number) else _colour(e)
        if isinstance(v, tuple):  # a literal the evaluator reports
            raise _Abandon
        return _Same(v)

    def _string(self, e: ast.String) -> _B:
        return _Same(Str(e.value, e.span))

    def _paren(self, e: ast.Paren) -> _B:
        return self.value(e.inner)

    def _seq(self, e: ast.Vector | ast.ListExpr) -> _B:
        kind = Vec if isinstance(e, ast.Vector) else ListV
        return _Seq(kind, [self.value(x) for x in e.items], e.span)

    def _name(self, e: ast.Name) -> _B:
        if len(e.parts) > 1:  # head.NAME, MODULE.LET: the same at every iteration
            return _Same(self.ev._dotted_name(e, self.scope))
        name = e.parts[0]
        level: _Level | None = self.level
        factor = 1
        while level is not None:
            if name in level.names:
                found = _grow(level.names[name], factor)
                if factor != 1:
                    self.level.names[name] = found  # grown once for every later reading
                return _respanned(found, e.span)
            factor *= level.factor
            level = level.parent
        from .evaluate import _respan

        s: _Scope | None = self.scope
        while s is not None:
            if name in s.names:
                return _Same(_respan(deep_copy(s.names[name]), e.span))
            s = s.parent
        return _Same(_respan(deep_copy(self.ev._unbound_name(e, self.scope)), e.span))

    def _unary(self, e: ast.Unary) -> _B:
        v = self.value(e.operand)
        if e.op == "+":
            if isinstance(v, (_Nums, _Seq)) and (isinstance(v, _Nums) or v.kind is Vec):
                return v
        else:
            negated = self._negated(v, e.span)
            if negated is not None:
                return negated
        return self._each(lambda i: self.ev._unary(e, _at(v, i)))

    def _negated(self, v: _B, span: Span) -> _B | None:
        nums = _numbers(v, self.level.n)
        if nums is not None:
            return _Nums([-x for x in nums.values], nums.dim, span, nums.integral)
        vec = _vector(v)
        if vec is None:
            return None
        items = [self._negated(x, span) for x in vec.items]
        return None if any(x is None for x in items) else _Seq(Vec, items, span)

    def _binop(self, e: ast.BinOp) -> _B:
        from .evaluate import _vector_op

        a, b = self.value(e.left), self.value(e.right)
        done = self._arith(e.op, a, b, e.span)
        if done is not None:
            return done

        def each(i: int) -> Value:
            x, y = _at(a, i), _at(b, i)
            vector = _vector_op(e.op, x, y, e.span)
            return self.ev._binop(e, x, y) if vector is None else vector

        return self._each(each)

    def _arith(self, op: str, a: _B, b: _B, span: Span) -> _B | None:
        """a op b natively, as the evaluator's fast paths and `_vector_op` compute it; None
        where it must be evaluated iteration by iteration."""
        n = self.level.n
        x, y = _numbers(a, n), _numbers(b, n)
        if x is not None and y is not None:
            return _num_op(op, x, y, span)
        u: _Seq | None
        scale: _Nums | None
        if op in "+-":
            u, v = _vector(a), _vector(b)
            if u is None or v is None or len(u.items) != len(v.items):
                return None
            items = [self._arith(op, p, q, span) for p, q in zip(u.items, v.items, strict=True)]
            ok = all(isinstance(p, _Nums) for p in items)
            return _Seq(Vec, items, span) if ok else None
        if x is not None:  # a number * a vector: each item * the number
            u, scale, divide = _vector(b), x, False
            if op != "*":
                return None
        else:
            u, scale, divide = _vector(a), y, op == "/"
        if u is None or scale is None:
            return None
        items = []
        for item in u.items:
            p = _numbers(item, n)
            if p is None:
                return None
            dim = (
                p.dim if scale.dim is SCALAR else p.dim / scale.dim if divide else p.dim * scale.dim
            )
            if divide:
                if 0.0 in scale.values:
                    return None
                values, integral = (
                    [s / t for s, t in zip(p.values, scale.values, strict=True)],
                    False,
                )
            else:
                values = [s * t for s, t in zip(p.values, scale.values, strict=True)]
                integral = p.integral and scale.integral
            if not all(map(math.isfinite, values)):
                return None
            items.append(_Nums(values, dim, span, integral))
        return _Seq(Vec, items, span)

    def _call(self, e: ast.Call) -> _B:
        name = e.callee.dotted
        if name in FUNCTIONS:
            return self._function(e, name)
        if name not in SCHEMAS:
            raise _Abandon  # reported by resolve: the evaluator's EvalError
        keys = [a.name for a in e.args]
        n_positional = next((i for i, key in enumerate(keys) if key is not None), len(keys))
        names = keys[n_positional:]
        if None in names or len(set(names)) < len(names):
            raise _Abandon  # malformed: the evaluator reports it
        positional = [self.value(a.value) for a in e.args[:n_positional]]
        args = {a.name: self.value(a.value) for a in e.args[n_positional:]}
        spans = {a.name: a.span for a in e.args[n_positional:]}
        return _Obj(name, args, positional, e.span, spans)  # type: ignore[arg-type]

    def _function(self, e: ast.Call, name: str) -> _B:
        ev = self.ev
        if name in RANDOM_FUNCTIONS and ev.seed is None:
            raise _Abandon  # the evaluator reports it
        function = FUNCTIONS[name]
        ctx = CallContext(ev.diags, e.span, ev._draw, ev._gauss)
        fast = FAST_FUNCTIONS.get(name)
        if fast is not None and all(a.name is None for a in e.args):
            raw = [self.value(a.value) for a in e.args]
            done = self._fast(name, raw, e.span)
            if done is not None:
                return done
            spans = [a.span for a in e.args]

            def each_fast(i: int) -> Value:
                values = [_at(v, i) for v in raw]
                out = fast(ctx, values)
                if out is None:
                    out = function(ctx, [(None, v, s) for v, s in zip(values, spans, strict=True)])
                return out

            return self._each(each_fast)
        args = [(a.name, self.value(a.value), a.span) for a in e.args]
        return self._each(lambda i: function(ctx, [(k, _at(v, i), s) for k, v, s in args]))

    def _fast(self, name: str, raw: list[_B], span: Span) -> _B | None:
        """A fast built-in natively (its FAST_FUNCTIONS entry's rules), or None where it is to
        be called iteration by iteration."""
        n = self.level.n
        nums = [_numbers(v, n) for v in raw]
        if any(x is None for x in nums):
            return None
        args: list[_Nums] = nums  # type: ignore[assignment]
        if name in ("sin", "cos", "tan") and len(args) == 1:
            x = args[0]
            if x.dim is not ANGLE and x.dim is not SCALAR and x.dim not in (ANGLE, SCALAR):
                return None
            fn = {"sin": math.sin, "cos": math.cos, "tan": math.tan}[name]
            return _Nums([fn(v) for v in x.values], SCALAR, span, False)
        if name == "sqrt" and len(args) == 1:
            x = args[0]
            half = x.dim.half()
            if half is None or any(v < 0 for v in x.values):
                return None
            return _Nums([math.sqrt(v) for v in x.values], half, span, False)
        if name == "abs" and len(args) == 1:
            x = args[0]
            return _Nums([abs(v) for v in x.values], x.dim, span, x.integral)
        if name in ("min", "max") and args:
            dim = args[0].dim
            if not all(x.dim == dim for x in args):
                return None
            columns = [x.values for x in args]
            rows = zip(*columns, strict=True)
            if len(args) == 1:
                values = list(columns[0])
            else:
                values = [min(t) for t in rows] if name == "min" else [max(t) for t in rows]
            return _Nums(values, dim, span, all(x.integral for x in args))
        if name in ("uniform", "normal") and len(args) == 2:
            lo, hi = args
            if not (hi.dim is lo.dim or hi.dim == lo.dim):
                return None
            if name == "uniform":
                if any(h < low for low, h in zip(lo.values, hi.values, strict=True)):
                    return None
                draw = self._stream_draws()
                values = [
                    low + (h - low) * rng().random()
                    for low, h, rng in zip(lo.values, hi.values, draw, strict=True)
                ]
            else:
                if any(s < 0 for s in hi.values):
                    return None
                draw = self._stream_draws()
                values = [
                    rng().gauss(m, s) for m, s, rng in zip(lo.values, hi.values, draw, strict=True)
                ]
            return _Nums(values, lo.dim, span, False)
        return None

    def _stream_draws(self) -> list[Callable[[], Any]]:
        """The next draw of the statement at every iteration: each a call that seeds the
        evaluator's generator for it (the evaluator's `_seeded`), made in iteration order."""
        d = self.draws
        self.draws += 1
        seeded = self.ev._seeded
        return [functools.partial(seeded, s, d) for s in self.streams]

    def _each(self, fn: Callable[[int], Value]) -> _B:
        """An expression evaluated iteration by iteration by the evaluator's methods, each at
        its iteration's stream and draw count (which must come out alike)."""
        ev = self.ev
        values, after = [], set()
        for i in range(self.level.n):
            ev._stream, ev._draws = self.streams[i], self.draws
            values.append(fn(i))
            after.add(ev._draws)
        if len(after) > 1:
            raise _Abandon
        if after:
            (self.draws,) = after
        return _lift(values)


def _num_op(op: str, x: _Nums, y: _Nums, span: Span) -> _Nums | None:
    """Numbers op numbers as the evaluator's closures compute them (`_compile_binop`'s fast
    paths, `_arith` where they decline); None where an iteration's is an error."""
    if op in "+-":
        if x.dim is y.dim or x.dim == y.dim:
            dim = x.dim
        else:
            # a plain 0 takes the other side's dimension (evaluate's _sum_dim): it must at
            # every iteration
            zero_x = x.dim == SCALAR
            zero_y = y.dim == SCALAR
            if not all(
                (zero_x and p == 0) or (zero_y and q == 0)
                for p, q in zip(x.values, y.values, strict=True)
            ):
                return None
            dim = x.dim if x.dim != SCALAR else y.dim
        if op == "+":
            values = [p + q for p, q in zip(x.values, y.values, strict=True)]
        else:
            values = [p - q for p, q in zip(x.values, y.values, strict=True)]
        return _Nums(values, dim, span, x.integral and y.integral)
    if op == "*":
        values = [p * q for p, q in zip(x.values, y.values, strict=True)]
        if not all(map(math.isfinite, values)):
            return None
        dim = y.dim if x.dim is SCALAR else x.dim if y.dim is SCALAR else x.dim * y.dim
        return _Nums(values, dim, span, x.integral and y.integral)
    if 0.0 in y.values:
        return None
    values = [p / q for p, q in zip(x.values, y.values, strict=True)]
    if not all(map(math.isfinite, values)):
        return None
    return _Nums(values, x.dim if y.dim is SCALAR else x.dim / y.dim, span, False)


_VALUE: dict[type, Callable[[RepeatBatch, Any], _B]] = {
    ast.Number: RepeatBatch._literal,
    ast.String: RepeatBatch._string,
    ast.ColourLit: RepeatBatch._literal,
    ast.Paren: RepeatBatch._paren,
    ast.Name: RepeatBatch._name,
    ast.Vector: RepeatBatch._seq,
    ast.ListExpr: RepeatBatch._seq,
    ast.Unary: RepeatBatch._unary,
    ast.BinOp: RepeatBatch._binop,
    ast.Call: RepeatBatch._call,
}
