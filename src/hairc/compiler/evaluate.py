"""Stage 3, evaluate: a style's statements -> its settings tree (a `values.Record`).

Rules:
- A derived style applies its base's body first, then its own; `--set` overrides apply last.
- Arithmetic follows unit algebra: + and - need equal dimensions (E0301), * and / combine them;
  `*` also composes transforms and multiplies falloffs (their product, §3.1).
- Every random draw (`uniform`, `normal`) comes from a stream keyed by (seed, the style that
  wrote the statement, the statement's path, the repeat indices, the draw's ordinal): adding a
  statement does not reshuffle the draws of the others. The seed is evaluated first and must
  not itself be random.
- `repeat N as i { field f = ... }` makes the list `fields.f` of N primitives.
- A setting assigned twice in one style body is an error (E0502); a derived style overrides.
Errors are collected; a failed statement is skipped and the next one evaluated."""

from __future__ import annotations

import hashlib
import math
import random
from dataclasses import dataclass, field

from .. import codes
from ..diagnostics import Diagnostics, Span, did_you_mean
from ..ir.falloffs import FALLOFFS
from ..ir.limits import MAX_PRIMITIVES
from . import ast
from .arguments import split_arguments
from .builtins import FUNCTIONS, RANDOM_FUNCTIONS, CallContext, EvalError, mat_mul
from .resolve import ModuleInfo, find_style
from .schema import MAX_REPEAT, SCHEMAS
from .values import (
    SCALAR,
    UNITS,
    Bool,
    Colour,
    Dim,
    ListV,
    Num,
    Obj,
    Record,
    Str,
    Sym,
    Transform,
    Value,
    Vec,
    deep_copy,
    type_name,
)


@dataclass(frozen=True)
class Override:
    """A `--set path=value` from the command line, parsed."""

    path: tuple[str, ...]
    value: ast.Expr
    span: Span


@dataclass
class _Scope:
    info: ModuleInfo
    names: dict[str, Value] = field(default_factory=dict)
    parent: _Scope | None = None

    def child(self) -> _Scope:
        return _Scope(self.info, {}, self)

    def lookup(self, name: str) -> Value | None:
        s: _Scope | None = self
        while s is not None:
            if name in s.names:
                return s.names[name]
            s = s.parent
        return None

    def visible(self) -> set[str]:
        out: set[str] = set(self.info.lets)
        s: _Scope | None = self
        while s is not None:
            out |= set(s.names)
            s = s.parent
        return out


CONSTANTS = {"true": True, "false": False}


class _OverBudget(Exception):
    """Stops evaluating a style at once: a budget is spent (its diagnostic is reported)."""


class Evaluator:
    def __init__(self, diags: Diagnostics):
        self.diags = diags
        self.seed: int | None = None
        self._let_memo: dict[tuple[int, str], Value | None] = {}
        self._stream_key = ""
        self._draws = 0
        self._assigned: set[tuple[int, str]] = set()
        self._repeat_first: set[tuple[int, str]] = set()
        self._repeats = 1  # how many times the enclosing repeats run their bodies, together
        self._fields = 0  # field primitives made so far

    # ------------------------------------------------------------ entry point
    def evaluate_style(
        self, info: ModuleInfo, decl: ast.StyleDecl, overrides: list[Override]
    ) -> tuple[Record, int]:
        chain = self._chain(info, decl)
        self.seed = self._find_seed(chain, overrides, info)
        tree = Record({}, decl.span)
        try:
            for mod, style in chain:
                self._assigned = set()
                self._apply(style.body, tree, _Scope(mod), style.name, (), ())
        except _OverBudget:
            return tree, self.seed
        self._assigned = set()
        for ov in overrides:
            self._stream_key = f"--set/{'.'.join(ov.path)}"
            self._draws = 0
            try:
                if ov.path == ("seed",):
                    value: Value = Num(float(self.seed), SCALAR, ov.span, True)
                else:
                    value = self.expr(ov.value, _Scope(info))
                self._check_override(tree, ov)
                self._set_path(tree, ov.path, value, ov.span, ov.span, allow_dup=True)
            except EvalError:
                pass
        return tree, self.seed

    def _check_override(self, tree: Record, ov: Override) -> None:
        """A --set into `fields.NAME` or `regions.NAME` names one the style has (a --set never
        declares a field or a region), and indexes a field exactly when it is a list."""
        path = ov.path
        if len(path) < 2 or path[0] not in ("fields", "regions"):
            return
        kind = "field" if path[0] == "fields" else "region"
        holder = tree.entries.get(path[0])
        names = list(holder.entries) if isinstance(holder, Record) else []
        if path[1] not in names:
            self._fail(
                codes.UNKNOWN_SETTING,
                f"--set {'.'.join(path)}: the style has no {kind} '{path[1]}'",
                ov.span,
                did_you_mean(path[1], names)
                or (f"its {kind}s: {', '.join(names)}" if names else f"it declares no {kind}"),
            )
        if kind == "region" or len(path) < 3:
            return
        item = holder.entries[path[1]]  # type: ignore[union-attr]
        if isinstance(item, ListV) and not path[2].isdigit():
            self._fail(
                codes.SET_INDEX_OUT_OF_RANGE,
                f"--set {'.'.join(path)}: field '{path[1]}' is a list of {len(item.items)} "
                "primitives",
                ov.span,
                f"name one by its index, e.g. fields.{path[1]}.0.{path[2]}",
            )
        if not isinstance(item, ListV) and path[2].isdigit():
            self._fail(
                codes.SET_INDEX_OUT_OF_RANGE,
                f"--set {'.'.join(path)}: field '{path[1]}' is one primitive, not a list",
                ov.span,
                f"drop the index: fields.{path[1]}.{'.'.join(path[3:]) or 'strength'}",
            )

    def _chain(
        self, info: ModuleInfo, decl: ast.StyleDecl
    ) -> list[tuple[ModuleInfo, ast.StyleDecl]]:
        chain = [(info, decl)]
        seen = {(id(info), decl.name)}
        while chain[0][1].extends is not None:
            mod, style = chain[0]
            assert style.extends is not None
            found = find_style(mod, style.extends)
            if found is None:  # reported by resolve
                break
            key = (id(found[0]), found[1].name)
            if key in seen:
                names = " -> ".join(s.name for _, s in reversed(chain)) + f" -> {found[1].name}"
                self.diags.error(
                    codes.EXTENDS_CYCLE,
                    f"styles extend each other in a cycle: {names}",
                    style.extends.span,
                    "a style cannot be its own base",
                )
                break
            seen.add(key)
            chain.insert(0, found)
        return chain

    def _find_seed(
        self,
        chain: list[tuple[ModuleInfo, ast.StyleDecl]],
        overrides: list[Override],
        info: ModuleInfo,
    ) -> int:
        expr: ast.Expr | None = None
        scope = _Scope(info)
        for mod, style in chain:
            for stmt in style.body:
                if isinstance(stmt, ast.Assign) and stmt.path == ("seed",):
                    expr, scope = stmt.value, _Scope(mod)
        for ov in overrides:
            if ov.path == ("seed",):
                expr, scope = ov.value, _Scope(info)
        if expr is None:
            return 1
        self.seed = None  # draws are refused while the seed itself is evaluated
        try:
            v = self.expr(expr, scope)
        except EvalError:
            return 1
        if not isinstance(v, Num) or v.dim != SCALAR or not v.integral or v.value < 0:
            self.diags.error(
                codes.WRONG_TYPE,
                f"the seed must be a whole number >= 0, found {type_name(v)}"
                + (f" {v.value:g}" if isinstance(v, Num) else ""),
                v.span,
                "e.g. seed = 42",
            )
            return 1
        if v.value >= 2**63:
            self.diags.error(codes.VALUE_OUT_OF_RANGE, "the seed must be below 2^63", v.span, None)
            return 1
        return int(v.value)

    # ------------------------------------------------------------ statements
    def _apply(
        self,
        body: tuple[ast.Stmt, ...],
        container: Record | Obj,
        scope: _Scope,
        style: str,
        prefix: tuple[str, ...],
        indices: tuple[int, ...],
    ) -> None:
        scope = scope.child()
        for stmt in body:
            try:
                self._statement(stmt, container, scope, style, prefix, indices)
            except EvalError:
                continue

    def _begin(self, style: str, path: tuple[str, ...], indices: tuple[int, ...]) -> None:
        suffix = "".join(f"[{i}]" for i in indices)
        self._stream_key = f"{style}/{'.'.join(path)}{suffix}"
        self._draws = 0

    def _statement(
        self,
        stmt: ast.Stmt,
        container: Record | Obj,
        scope: _Scope,
        style: str,
        prefix: tuple[str, ...],
        indices: tuple[int, ...],
    ) -> None:
        if isinstance(stmt, ast.Let):
            self._begin(style, prefix + ("let", stmt.name), indices)
            scope.names[stmt.name] = self.expr(stmt.value, scope)
        elif isinstance(stmt, ast.Assign):
            self._begin(style, prefix + stmt.path, indices)
            if prefix == () and stmt.path == ("seed",) and isinstance(container, Record):
                # evaluated (and checked) first, by _find_seed: not twice
                value: Value = Num(float(self.seed or 0), SCALAR, stmt.value.span, True)
            else:
                value = self.expr(stmt.value, scope)
            self._set_path(container, stmt.path, value, stmt.path_span, stmt.span)
        elif isinstance(stmt, ast.Block):
            target = self._container_at(container, stmt.path, stmt.path_span)
            self._apply(stmt.body, target, scope, style, prefix + stmt.path, indices)
        elif isinstance(stmt, ast.RegionDecl):
            regions = self._container_at(container, ("regions",), stmt.span)
            key = (id(regions), stmt.name)
            if key in self._assigned:
                self.diags.error(
                    codes.DEFINED_TWICE,
                    f"region '{stmt.name}' is declared twice in this style",
                    stmt.name_span,
                    "merge the two declarations",
                )
                return
            self._assigned.add(key)
            assert isinstance(regions, Record)
            if stmt.name not in regions.entries or not isinstance(
                regions.entries[stmt.name], Record
            ):
                regions.entries[stmt.name] = Record({}, stmt.span)
            regions.entry_spans[stmt.name] = stmt.name_span
            target = regions.entries[stmt.name]
            assert isinstance(target, Record)
            self._apply(stmt.body, target, scope, style, prefix + ("regions", stmt.name), indices)
        elif isinstance(stmt, ast.FieldDecl):
            self._fields += 1
            if self._fields > MAX_PRIMITIVES:
                self.diags.error(
                    codes.BUDGET_EXCEEDED,
                    f"over {MAX_PRIMITIVES} field primitives (the primitive limit)",
                    stmt.span,
                    "fewer fields, or fewer repeats of them",
                )
                raise _OverBudget  # stop the whole style: every later field is over too
            self._begin(style, prefix + ("fields", stmt.name), indices)
            value = self.expr(stmt.value, scope)
            fields = self._container_at(container, ("fields",), stmt.span)
            assert isinstance(fields, Record)
            key = (id(fields), stmt.name)
            if indices:
                existing = fields.entries.get(stmt.name)
                if key not in self._repeat_first or not isinstance(existing, ListV):
                    self._repeat_first.add(key)
                    self._assigned.add(key)
                    fields.entries[stmt.name] = ListV((value,), stmt.span)
                else:
                    fields.entries[stmt.name] = ListV(existing.items + (value,), existing.span)
            else:
                if key in self._assigned:
                    self.diags.error(
                        codes.DEFINED_TWICE,
                        f"field '{stmt.name}' is declared twice in this style",
                        stmt.name_span,
                        "give each primitive its own name",
                    )
                    return
                self._assigned.add(key)
                fields.entries[stmt.name] = value
            fields.entry_spans[stmt.name] = stmt.name_span
        elif isinstance(stmt, ast.Repeat):
            self._begin(style, prefix + ("repeat",), indices)
            count = self.expr(stmt.count, scope)
            if not isinstance(count, Num) or count.dim != SCALAR or not count.integral:
                self.diags.error(
                    codes.WRONG_TYPE,
                    f"repeat needs a whole number, found {type_name(count)}",
                    stmt.count.span,
                    "e.g. repeat 12 as i { ... }",
                )
                return
            if not 0 <= count.value <= MAX_REPEAT:
                self.diags.error(
                    codes.BUDGET_EXCEEDED,
                    f"repeat {count.value:.6g}: the count must be between 0 and {MAX_REPEAT} "
                    "(the repeat limit)",
                    stmt.count.span,
                    "273 rollers (the paper's Fig. 6(d)) is a large style",
                )
                return
            n = int(count.value)
            total = self._repeats * n  # nested repeats multiply: checked before expanding
            if total > MAX_REPEAT:
                self.diags.error(
                    codes.BUDGET_EXCEEDED,
                    f"repeat {n} inside repeats of {self._repeats} runs its body {total} times, "
                    f"over the repeat limit of {MAX_REPEAT}",
                    stmt.count.span,
                    "nested repeats multiply; repeat fewer times",
                )
                return
            for s in stmt.body:
                if not isinstance(s, (ast.FieldDecl, ast.Let, ast.Repeat)):
                    self.diags.error(
                        codes.NOT_ALLOWED_IN_REPEAT,
                        "only `field`, `let` and `repeat` may appear inside `repeat`",
                        s.span,
                        "move settings out of the repeat",
                    )
                    return
            if not indices:
                self._repeat_first = set()
            made = sum(isinstance(s, ast.FieldDecl) for s in stmt.body) * total
            if self._fields + made > MAX_PRIMITIVES:
                self.diags.error(
                    codes.BUDGET_EXCEEDED,
                    f"this repeat makes {made} field primitives, over the primitive limit of "
                    f"{MAX_PRIMITIVES}",
                    stmt.count.span,
                    "fewer fields, or fewer repeats of them",
                )
                raise _OverBudget
            outer, self._repeats = self._repeats, total
            try:
                for i in range(n):
                    inner = scope.child()
                    if stmt.var:
                        inner.names[stmt.var] = Num(float(i), SCALAR, stmt.span, True)
                    self._apply(stmt.body, container, inner, style, prefix, indices + (i,))
            finally:
                self._repeats = outer

    # ------------------------------------------------------------ the settings tree
    def _container_at(self, root: Record | Obj, path: tuple[str, ...], span: Span) -> Record | Obj:
        node: Record | Obj = root
        for key in path:
            node = self._child_container(node, key, span)
        return node

    def _child_container(self, node: Record | Obj, key: str, span: Span) -> Record | Obj:
        entries = node.entries if isinstance(node, Record) else node.args
        current = entries.get(key)
        if isinstance(current, (Record, Obj)):
            return current
        if current is None or isinstance(current, Sym):
            new = Record({}, span)
            entries[key] = new
            if isinstance(node, Record):
                node.entry_spans[key] = span
            else:
                node.arg_spans[key] = span
            return new
        self.diags.error(
            codes.WRONG_TYPE,
            f"'{key}' holds {type_name(current)}, which has no settings inside",
            span,
            f"assign it whole: `{key} = ...`",
        )
        raise EvalError(key)

    def _set_path(
        self,
        root: Record | Obj,
        path: tuple[str, ...],
        value: Value,
        path_span: Span,
        span: Span,
        allow_dup: bool = False,
    ) -> None:
        node: Record | Obj = root
        i = 0
        while i < len(path) - 1:
            key = path[i]
            entries = node.entries if isinstance(node, Record) else node.args
            current = entries.get(key)
            if isinstance(current, ListV) and path[i + 1].isdigit():
                index = int(path[i + 1])
                if index >= len(current.items) or not isinstance(
                    current.items[index], (Obj, Record)
                ):
                    self._fail(
                        codes.SET_INDEX_OUT_OF_RANGE,
                        f"'{'.'.join(path[: i + 2])}': '{key}' has {len(current.items)} items",
                        path_span,
                        f"indices run from 0 to {len(current.items) - 1}",
                    )
                item = current.items[index]
                assert isinstance(item, (Obj, Record))
                node = item
                i += 2
                continue
            node = self._child_container(node, key, path_span)
            i += 1
        last = path[-1]
        if i >= len(path) or last.isdigit():
            self._fail(
                codes.SET_INDEX_OUT_OF_RANGE,
                f"cannot replace a whole list item ('{'.'.join(path)}')",
                path_span,
                "set one of its arguments instead, e.g. fields.roller.3.strength=2",
            )
        entries = node.entries if isinstance(node, Record) else node.args
        key = (id(node), last)
        if key in self._assigned and not allow_dup:
            self.diags.error(
                codes.SETTING_TWICE,
                f"'{'.'.join(path)}' is set twice in this style",
                path_span,
                "remove one of the two settings",
            )
            return
        self._assigned.add(key)
        entries[last] = value
        if isinstance(node, Record):
            node.entry_spans[last] = path_span
        else:
            node.arg_spans[last] = path_span

    # ------------------------------------------------------------ expressions
    def expr(self, e: ast.Expr, scope: _Scope) -> Value:
        return _EXPR[type(e)](self, e, scope)

    def _vector(self, e: ast.Vector, scope: _Scope) -> Value:
        return Vec(tuple(self.expr(x, scope) for x in e.items), e.span)

    def _list(self, e: ast.ListExpr, scope: _Scope) -> Value:
        return ListV(tuple(self.expr(x, scope) for x in e.items), e.span)

    def _fail(self, code: str, message: str, span: Span, hint: str | None = None):
        self.diags.error(code, message, span, hint)
        raise EvalError(message)

    def _number(self, e: ast.Number) -> Num:
        if not math.isfinite(e.value):  # 1e400: no float holds it
            self._fail(codes.MALFORMED_LITERAL, f"the number {e.text} is too large", e.span)
        if e.unit == "":
            integral = not any(c in e.text for c in ".eE")
            return Num(e.value, SCALAR, e.span, integral)
        if e.unit not in UNITS:
            self._fail(
                codes.UNKNOWN_UNIT,
                f"unknown unit '{e.unit}' in {e.text}",
                e.span,
                did_you_mean(e.unit, UNITS) or "units: um mm cm m deg rad %",
            )
        factor, dim = UNITS[e.unit]
        value = e.value * factor
        if not math.isfinite(value):
            self._fail(codes.MALFORMED_LITERAL, f"the number {e.text} is too large", e.span)
        return Num(value, dim, e.span)

    def _colour(self, e: ast.ColourLit) -> Colour:
        text = e.text[1:]
        if len(text) != 6 or any(c not in "0123456789abcdefABCDEF" for c in text):
            self._fail(
                codes.MALFORMED_LITERAL,
                f"malformed colour {e.text}: expected '#' and six hex digits",
                e.span,
                "e.g. #3b2314",
            )
        rgb = tuple(int(text[i : i + 2], 16) / 255.0 for i in (0, 2, 4))
        return Colour(rgb, e.span)  # type: ignore[arg-type]

    def _name(self, e: ast.Name, scope: _Scope) -> Value:
        if len(e.parts) == 1:
            name = e.parts[0]
            local = scope.lookup(name)
            if local is not None:
                return _respan(deep_copy(local), e.span)
            if name in scope.info.lets:
                return _respan(self._module_let(scope.info, name, e.span), e.span)
            if name in CONSTANTS:
                return Bool(CONSTANTS[name], e.span)
            if name in scope.info.imports or name in scope.info.styles:
                what = "a module" if name in scope.info.imports else "a style"
                self._fail(codes.WRONG_TYPE, f"'{name}' is {what}, not a value", e.span)
            return Sym(name, e.span)
        head, member = e.parts[0], e.parts[1]
        mod = scope.info.imports.get(head)
        if mod is None or member not in mod.lets or len(e.parts) != 2:
            raise EvalError(e.dotted)  # reported by resolve
        return _respan(self._module_let(mod, member, e.span), e.span)

    def _module_let(self, info: ModuleInfo, name: str, span: Span) -> Value:
        """A module-level let's value. Its dependencies are ordered first (without recursion:
        a chain of any length is fine, a cycle is E0211) and evaluated bottom-up, so each
        evaluation finds the lets it names already evaluated."""
        key = (id(info), name)
        if key not in self._let_memo:
            for dep_info, dep_name in self._let_order(info, name, span):
                self._evaluate_let(dep_info, dep_name)
        v = self._let_memo[key]
        if v is None:
            raise EvalError(name)
        return deep_copy(v)

    def _let_order(self, info: ModuleInfo, name: str, span: Span) -> list[tuple[ModuleInfo, str]]:
        """The lets to evaluate for (info, name), dependencies before dependants."""
        order: list[tuple[ModuleInfo, str]] = []
        path = [(info, name, iter(_let_references(info, name)))]
        on_path = {(id(info), name)}
        done: set[tuple[int, str]] = set()
        while path:
            mod, let, refs = path[-1]
            for dep_mod, dep_name, ref_span in refs:
                dep = (id(dep_mod), dep_name)
                if dep in self._let_memo or dep in done:
                    continue
                if dep in on_path:
                    self._fail(
                        codes.RECURSIVE_LET,
                        f"'{dep_name}' is defined in terms of itself",
                        ref_span,
                        "a let cannot refer to itself, directly or through other lets",
                    )
                on_path.add(dep)
                path.append((dep_mod, dep_name, iter(_let_references(dep_mod, dep_name))))
                break
            else:
                path.pop()
                on_path.discard((id(mod), let))
                done.add((id(mod), let))
                order.append((mod, let))
        return order

    def _evaluate_let(self, info: ModuleInfo, name: str) -> None:
        key = (id(info), name)
        if key in self._let_memo:
            return
        saved = (self._stream_key, self._draws)
        self._stream_key, self._draws = f"let:{info.name}:{name}", 0
        try:
            self._let_memo[key] = self.expr(info.lets[name].value, _Scope(info))
        except EvalError:
            self._let_memo[key] = None
        finally:
            self._stream_key, self._draws = saved

    def _unary(self, e: ast.Unary, v: Value) -> Value:
        if e.op == "+":
            if isinstance(v, (Num, Vec)):
                return v
        elif isinstance(v, Num):
            return Num(-v.value, v.dim, e.span, v.integral)
        elif isinstance(v, Vec):
            return Vec(tuple(self._unary(e, x) for x in v.items), e.span)
        self._fail(codes.UNDEFINED_OPERATION, f"cannot negate {type_name(v)}", e.span)
        raise AssertionError

    def _binop(self, e: ast.BinOp, a: Value, b: Value) -> Value:
        op = e.op
        if isinstance(a, Num) and isinstance(b, Num):
            return self._arith(e, a, b)
        if isinstance(a, Vec) and isinstance(b, Vec) and op in "+-":
            if len(a.items) != len(b.items):
                self._fail(
                    codes.UNDEFINED_OPERATION,
                    f"cannot {'add' if op == '+' else 'subtract'} vectors of "
                    f"{len(a.items)} and {len(b.items)} components",
                    e.span,
                )
            return Vec(
                tuple(self._binop(e, x, y) for x, y in zip(a.items, b.items, strict=True)), e.span
            )
        if isinstance(a, Vec) and isinstance(b, Num) and op in "*/":
            return Vec(tuple(self._binop(e, x, b) for x in a.items), e.span)
        if isinstance(a, Num) and isinstance(b, Vec) and op == "*":
            return Vec(tuple(self._binop(e, a, y) for y in b.items), e.span)
        if isinstance(a, Transform) and isinstance(b, Transform) and op == "*":
            m = mat_mul(a.matrix, b.matrix)
            if not all(math.isfinite(x) for x in m):
                self._fail(
                    codes.OUT_OF_RANGE_RESULT, "the composed transform is too large to represent",
                    e.span,
                )  # fmt: skip
            return Transform(m, e.span)
        falloffs = FALLOFFS.kinds()
        if (
            op == "*"
            and isinstance(a, Obj)
            and isinstance(b, Obj)
            and a.kind in falloffs
            and b.kind in falloffs
        ):
            items = tuple(a.args["factors"].items) if a.kind == "product" else (a,)
            items += tuple(b.args["factors"].items) if b.kind == "product" else (b,)
            return Obj("product", {"factors": ListV(items, e.span)}, [], e.span)
        verb = {"+": "add", "-": "subtract", "*": "multiply", "/": "divide"}[op]
        hint = None
        if isinstance(a, Sym) or isinstance(b, Sym):
            sym = a if isinstance(a, Sym) else b
            assert isinstance(sym, Sym)
            hint = f"'{sym.name}' is not defined here"
        self._fail(
            codes.UNDEFINED_OPERATION,
            f"cannot {verb} {type_name(a)} and {type_name(b)}",
            e.span,
            hint,
        )
        raise AssertionError

    def _arith(self, e: ast.BinOp, a: Num, b: Num) -> Num:
        op = e.op
        if op in "+-":
            if a.dim != b.dim:
                zero = (a.value == 0 and a.dim == SCALAR) or (b.value == 0 and b.dim == SCALAR)
                if not zero:
                    self._fail(
                        codes.MISMATCHED_UNITS,
                        f"cannot {'add' if op == '+' else 'subtract'} {b.dim.describe()} "
                        f"{'to' if op == '+' else 'from'} {a.dim.describe()}",
                        e.span,
                        "both sides of + and - need the same unit kind "
                        "(lengths with lengths, angles with angles)",
                    )
                dim = a.dim if a.dim != SCALAR else b.dim
            else:
                dim = a.dim
            value = a.value + b.value if op == "+" else a.value - b.value
            return Num(value, dim, e.span, a.integral and b.integral)
        if op == "*":
            value, dim = a.value * b.value, a.dim * b.dim
            integral = a.integral and b.integral
        else:
            if b.value == 0:
                self._fail(
                    codes.DIVISION_BY_ZERO,
                    "division by zero",
                    e.right.span if hasattr(e, "right") else e.span,
                )
            value, dim, integral = a.value / b.value, a.dim / b.dim, False
        if not math.isfinite(value):
            self._fail(codes.OUT_OF_RANGE_RESULT, "the result is too large to represent", e.span)
        return Num(value, dim, e.span, integral)

    def _call(self, e: ast.Call, scope: _Scope) -> Value:
        name = e.callee.dotted
        args = [(a.name, self.expr(a.value, scope), a.span) for a in e.args]
        if name in FUNCTIONS:
            if name in RANDOM_FUNCTIONS and self.seed is None:
                self._fail(
                    codes.RANDOM_SEED,
                    f"{name}() draws from the seed, so the seed itself cannot use it",
                    e.span,
                    "write the seed as a whole number",
                )
            ctx = CallContext(self.diags, e.span, self._draw, self._gauss)
            return FUNCTIONS[name](ctx, args)
        if name not in SCHEMAS:
            raise EvalError(name)  # reported by resolve
        split = split_arguments(f"{name}()", args, self.diags)
        if split is None:
            raise EvalError(name)
        positional, named = split
        return Obj(
            name,
            {k: v for k, (v, _) in named.items()},
            [v for v, _ in positional],
            e.span,
            {k: span for k, (_, span) in named.items()},
        )

    # ------------------------------------------------------------ random streams
    def _rng(self) -> random.Random:
        key = f"{self.seed}|{self._stream_key}|{self._draws}".encode()
        self._draws += 1
        return random.Random(int.from_bytes(hashlib.blake2b(key, digest_size=8).digest(), "little"))

    def _draw(self) -> float:
        return self._rng().random()

    def _gauss(self, mean: float, std: float) -> float:
        return self._rng().gauss(mean, std)


_EXPR = {
    ast.Number: lambda ev, e, scope: ev._number(e),
    ast.String: lambda ev, e, scope: Str(e.value, e.span),
    ast.ColourLit: lambda ev, e, scope: ev._colour(e),
    ast.Paren: lambda ev, e, scope: ev.expr(e.inner, scope),
    ast.Name: lambda ev, e, scope: ev._name(e, scope),
    ast.Vector: lambda ev, e, scope: ev._vector(e, scope),
    ast.ListExpr: lambda ev, e, scope: ev._list(e, scope),
    ast.Unary: lambda ev, e, scope: ev._unary(e, ev.expr(e.operand, scope)),
    ast.BinOp: lambda ev, e, scope: ev._binop(e, ev.expr(e.left, scope), ev.expr(e.right, scope)),
    ast.Call: lambda ev, e, scope: ev._call(e, scope),
}


def _let_references(info: ModuleInfo, name: str) -> list[tuple[ModuleInfo, str, Span]]:
    """The module lets that the let `name` of `info` names in its value: (module, let, the
    span of the name), in source order."""
    out = []
    stack: list[ast.Expr] = [info.lets[name].value]
    while stack:
        e = stack.pop()
        if isinstance(e, ast.Name):
            if len(e.parts) == 1 and e.parts[0] in info.lets:
                out.append((info, e.parts[0], e.span))
            elif len(e.parts) == 2 and e.parts[0] in info.imports:
                mod = info.imports[e.parts[0]]
                if e.parts[1] in mod.lets:
                    out.append((mod, e.parts[1], e.span))
        elif isinstance(e, ast.Call):
            stack.extend(a.value for a in reversed(e.args))
        elif isinstance(e, (ast.Vector, ast.ListExpr)):
            stack.extend(reversed(e.items))
        elif isinstance(e, ast.BinOp):
            stack.extend((e.right, e.left))
        elif isinstance(e, ast.Unary):
            stack.append(e.operand)
        elif isinstance(e, ast.Paren):
            stack.append(e.inner)
    return out


def _respan(v: Value, span: Span) -> Value:
    """A value fetched through a name reports errors at the name."""
    if isinstance(v, (Obj, Record)):
        v.span = span
        return v
    if isinstance(v, (ListV, Vec)):
        return type(v)(v.items, span)
    return type(v)(**{**{k: getattr(v, k) for k in v.__dataclass_fields__}, "span": span})


__all__ = ["Evaluator", "Override", "Dim"]
