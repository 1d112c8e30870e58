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
- `use NAME(args) as ALIAS` applies a component's body where it stands: its parameters bound to
  the arguments (type-checked against each parameter's declared or default's type), its lets
  local, its fields and regions named `ALIAS.NAME` (ALIAS defaults to the component's name; a
  `use` inside `repeat` adds the indices, `ALIAS.3.NAME`), a domain naming the component's own
  regions meaning those. Its settings are the component's suggestion: a setting the style
  writes itself wins wherever it stands; of two components, the later use wins.
Errors are collected; a failed statement is skipped and the next one evaluated.

How: each expression is compiled once per evaluator into a closure (`Evaluator.expr`, the
`_compile_*` methods), which a repeat body's iterations and a component's uses run again; the
rules above are those of the general methods the closures fall back on (`_binop`, `_arith`,
`_unary`, `_unbound_name`, builtins.FUNCTIONS), and of `_statement` for the statements. A
repeat is first given to repeats.RepeatBatch, which evaluates its body over all its iterations
at once with the same float operations (the same bits), or gives it back with nothing changed."""

from __future__ import annotations

import dataclasses
import hashlib
import math
import random
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NoReturn

from .. import codes
from ..diagnostics import Diagnostics, Span, did_you_mean
from ..ir.falloffs import FALLOFFS
from ..ir.landmarks import map_position
from ..ir.limits import MAX_PRIMITIVES
from ..ir.primitives import PRIMITIVES
from ..ir.units import ANGLE, LENGTH
from . import ast
from .arguments import split_arguments
from .builtins import (
    FAST_FUNCTIONS,
    FUNCTIONS,
    RANDOM_FUNCTIONS,
    Args,
    CallContext,
    EvalError,
    mat_mul,
)
from .repeats import RepeatBatch
from .resolve import LANDMARK_POINTS, ModuleInfo, find_component, find_style
from .schema import MAX_REPEAT, SCHEMAS
from .values import (
    PARAMETER_TYPES,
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


_Closure = Callable[[_Scope], Value]  # an expression compiled (Evaluator.expr)
CONSTANTS = {"true": True, "false": False}
MAX_COMPONENT_DEPTH = 16  # components inside components, at most this deep (E0214)
BATCH_REPEATS = True  # a repeat's body over all its iterations at once (repeats.py)


class _OverBudget(Exception):
    """Stops evaluating a style at once: a budget is spent (its diagnostic is reported)."""


class Evaluator:
    def __init__(self, diags: Diagnostics):
        self.diags = diags
        self.seed: int | None = None
        self._let_memo: dict[tuple[int, str], Value | None] = {}
        # the stream of the statement being evaluated: its key, or (style, path, repeat
        # indices) that _rng makes the key of at its first draw (most statements draw nothing)
        self._stream: str | tuple[str, tuple[str, ...], tuple[int, ...]] = ""
        self._draws = 0
        self._random = random.Random(0)  # every draw seeds it anew (_rng)
        self._assigned: set[tuple[int, str]] = set()
        self._repeat_first: set[tuple[int, str]] = set()
        self._repeats = 1  # how many times the enclosing repeats run their bodies, together
        self._fields = 0  # field primitives made so far
        self._prefix: tuple[str, ...] = ()  # the uses a statement is inside: field/region names
        self._uses: list[tuple[int, str]] = []  # (module, component) being expanded
        self._local_regions: list[dict[str, str]] = []  # per expansion: region -> full name
        self._component_sets: list[set[tuple[int, str]]] = []  # per expansion: settings written
        self._explicit: set[tuple[int, str]] = set()  # settings the style body wrote itself
        self._soft: set[tuple[int, str]] = set()  # settings a component wrote
        # (component definition, use) for every expansion: diagnostics inside a definition
        # get a note at its uses (`use_notes`)
        self.expansions: list[tuple[Span, Span]] = []
        self._index_base: tuple[int, ...] = ()  # the repeat indices at the enclosing use
        self._compiled: dict[int, tuple[ast.Expr, _Closure]] = {}  # id(node) -> (node, closure)
        self._unbatched: set[int] = set()  # ids of the repeats RepeatBatch gave back

    # ------------------------------------------------------------ entry point
    def evaluate_style(
        self, info: ModuleInfo, decl: ast.StyleDecl, overrides: list[Override]
    ) -> tuple[Record, int]:
        chain = self._chain(info, decl)
        self.seed = self._find_seed(chain, overrides, info)
        tree = Record({}, decl.span)
        try:
            for mod, style in chain:
                self._assigned, self._explicit, self._soft = set(), set(), set()
                self._apply(style.body, tree, _Scope(mod), style.name, (), ())
        except _OverBudget:
            return tree, self.seed
        self._assigned = set()
        for ov in overrides:
            ov = _dotted_override(tree, ov)
            self._stream = f"--set/{'.'.join(ov.path)}"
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
        self._stream = (style, path, indices)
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
            name = self._part_name(stmt.name)
            key = (id(regions), name)
            if key in self._assigned:
                self.diags.error(
                    codes.DEFINED_TWICE,
                    f"region '{name}' is declared twice in this style",
                    stmt.name_span,
                    "merge the two declarations, or give the second `use` its own `as NAME`"
                    if self._prefix
                    else "merge the two declarations",
                )
                return
            self._assigned.add(key)
            assert isinstance(regions, Record)
            if name not in regions.entries or not isinstance(regions.entries[name], Record):
                regions.entries[name] = Record({}, stmt.span)
            regions.entry_spans[name] = stmt.name_span
            target = regions.entries[name]
            assert isinstance(target, Record)
            self._apply(stmt.body, target, scope, style, prefix + ("regions", name), indices)
            contour = target.entries.get("contour")
            if isinstance(contour, ListV):
                target.entries["contour"] = ListV(
                    tuple(_on_map(x) for x in contour.items), contour.span
                )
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
            self._add_field(stmt, self.expr(stmt.value, scope), container, indices)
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
                if not isinstance(s, (ast.FieldDecl, ast.Let, ast.Repeat, ast.Use)):
                    self.diags.error(
                        codes.NOT_ALLOWED_IN_REPEAT,
                        "only `field`, `let`, `use` and `repeat` may appear inside `repeat`",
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
                if n and BATCH_REPEATS and id(stmt) not in self._unbatched:
                    if RepeatBatch(self, scope, style, prefix).run(stmt, n, container, indices):
                        return
                    self._unbatched.add(id(stmt))  # not tried again (a nested one's next turn)
                for i in range(n):
                    inner = scope.child()
                    if stmt.var:
                        inner.names[stmt.var] = Num(float(i), SCALAR, stmt.span, True)
                    self._apply(stmt.body, container, inner, style, prefix, indices + (i,))
            finally:
                self._repeats = outer

        elif isinstance(stmt, ast.Use):
            self._use(stmt, container, scope, style, indices)

    def _add_field(
        self, stmt: ast.FieldDecl, value: Value, container: Record | Obj, indices: tuple[int, ...]
    ) -> None:
        """A field statement's primitive, evaluated, added to the style's fields: to the list
        of its name in a repeat, else under its name."""
        name = self._part_name(stmt.name)
        if self._local_regions:
            value = _local_domain(value, self._local_regions[-1])
        fields = self._container_at(container, ("fields",), stmt.span)
        assert isinstance(fields, Record)
        key = (id(fields), name)
        if len(indices) > len(self._index_base):  # in a repeat (of this expansion)
            existing = fields.entries.get(name)
            if key not in self._repeat_first or not isinstance(existing, ListV):
                self._repeat_first.add(key)
                self._assigned.add(key)
                fields.entries[name] = ListV((value,), stmt.span)
            else:
                fields.entries[name] = ListV(existing.items + (value,), existing.span)
        else:
            if key in self._assigned:
                self.diags.error(
                    codes.DEFINED_TWICE,
                    f"field '{name}' is declared twice in this style",
                    stmt.name_span,
                    "give the second `use` its own `as NAME`"
                    if self._prefix
                    else "give each primitive its own name",
                )
                return
            self._assigned.add(key)
            fields.entries[name] = value
        fields.entry_spans[name] = stmt.name_span

    # ------------------------------------------------------------ components
    def _part_name(self, name: str) -> str:
        """A field's or region's full name: the uses it is inside, then its own name (a part
        named like its use is the use's name alone: `use fringe()`'s region is `fringe`)."""
        if self._prefix and self._prefix[-1].split(".")[0] == name:
            return ".".join(self._prefix)
        return ".".join(self._prefix + (name,))

    def _use(
        self,
        use: ast.Use,
        container: Record | Obj,
        scope: _Scope,
        style: str,
        indices: tuple[int, ...],
    ) -> None:
        found = find_component(scope.info, use.component)
        if found is None:  # reported by resolve
            raise EvalError(use.component.dotted)
        mod, decl = found
        key = (id(mod), decl.name)
        if key in self._uses or len(self._uses) >= MAX_COMPONENT_DEPTH:
            chain = " -> ".join(n for _, n in self._uses) + f" -> {decl.name}"
            self._fail(
                codes.COMPONENT_CYCLE,
                f"components use each other in a cycle: {chain}"
                if key in self._uses
                else f"components nested more than {MAX_COMPONENT_DEPTH} deep: {chain}",
                use.span,
                "a component cannot use itself, directly or through other components",
            )
        names = self._bind(use, mod, decl, scope)
        label = use.prefix + "".join(f".{i}" for i in indices[len(self._index_base) :])
        inner = _Scope(mod, names)
        self.expansions.append((decl.span, use.span))
        self._uses.append(key)
        saved = (self._prefix, self._index_base)
        self._prefix = self._prefix + (label,)
        self._index_base = indices
        self._local_regions.append(
            {s.name: self._part_name(s.name) for s in decl.body if isinstance(s, ast.RegionDecl)}
        )
        self._component_sets.append(set())
        try:
            self._apply(decl.body, container, inner, f"{style}/{label}", (), indices)
        finally:
            self._uses.pop()
            self._prefix, self._index_base = saved
            self._local_regions.pop()
            self._component_sets.pop()

    def _bind(
        self, use: ast.Use, mod: ModuleInfo, decl: ast.ComponentDecl, scope: _Scope
    ) -> dict[str, Value]:
        """The component's parameters bound to the use's arguments (evaluated here) or to their
        defaults (evaluated in the definition, after the parameters before them)."""
        where = f"{decl.name}()"
        params = {p.name: p for p in decl.params}
        defined = [(decl.name_span, f"{where} is defined here")]
        given: dict[str, tuple[Value, ast.Arg]] = {}
        order = list(params)
        failed = False
        for i, arg in enumerate(use.args):
            if arg.name is None:
                if given and any(a.name for _, a in given.values()):
                    self._fail(codes.POSITIONAL_AFTER_NAMED,
                               f"{where}: a positional argument after named ones", arg.span,
                               "positional arguments come first")  # fmt: skip
                if i >= len(order):
                    self.diags.error(
                        codes.TOO_MANY_POSITIONAL,
                        f"{where} takes {len(order)} parameter(s), given {len(use.args)}",
                        arg.span,
                        f"its parameters: {', '.join(order) or 'none'}",
                        notes=defined,
                    )
                    raise EvalError(where)
                name = order[i]
            else:
                name = arg.name
                if name not in params:
                    self.diags.error(
                        codes.UNKNOWN_ARGUMENT,
                        f"{where} has no parameter '{name}'",
                        arg.name_span or arg.span,
                        did_you_mean(name, params) or f"its parameters: {', '.join(order)}",
                        notes=defined,
                    )
                    failed = True
                    continue
            if name in given:
                self.diags.error(codes.DUPLICATE_ARGUMENT,
                                 f"{where}: parameter '{name}' is given twice", arg.span,
                                 "give each parameter once")  # fmt: skip
                failed = True
                continue
            try:
                given[name] = (self.expr(arg.value, scope), arg)
            except EvalError:
                failed = True
        if failed:
            raise EvalError(where)
        out: dict[str, Value] = {}
        for p in decl.params:
            if p.name in given:
                value, arg = given[p.name]
                kind = p.type
                if kind is None and p.default is not None:  # typed by its default
                    kind = _kind_of(self._default(mod, decl, p, out))
                self._check_parameter(where, p, kind, value, arg.span)
                out[p.name] = value
                continue
            if p.default is None:
                self.diags.error(
                    codes.MISSING_ARGUMENT,
                    f"{where} needs '{p.name}' ({PARAMETER_TYPES.get(p.type or '', 'a value')})",
                    use.span,
                    f"e.g. use {use.component.dotted}({p.name}: ...)",
                    notes=[(p.span, f"'{p.name}' has no default")],
                )
                failed = True
                continue
            value = self._default(mod, decl, p, out)
            self._check_parameter(where, p, p.type, value, p.default.span)
            out[p.name] = value
        if failed:
            raise EvalError(where)
        return out

    def _default(
        self, mod: ModuleInfo, decl: ast.ComponentDecl, p: ast.Param, bound: dict[str, Value]
    ) -> Value:
        """A parameter's default, evaluated in the definition's module with the parameters
        before it bound (its draws keyed by the component and the parameter)."""
        assert p.default is not None
        saved = (self._stream, self._draws)
        self._stream, self._draws = f"component:{mod.name}:{decl.name}:{p.name}", 0
        try:
            return self.expr(p.default, _Scope(mod, dict(bound)))
        finally:
            self._stream, self._draws = saved

    def _check_parameter(
        self, where: str, p: ast.Param, kind: str | None, value: Value, span: Span
    ) -> None:
        if kind is None or kind not in PARAMETER_TYPES:
            return  # untyped: any value (an unknown type is reported by resolve, E0215)
        if not _is_type(kind, value):
            both_numbers = isinstance(value, Num) and kind in ("number", "length", "angle")
            self.diags.error(
                codes.WRONG_UNIT if both_numbers else codes.WRONG_TYPE,
                f"{where}: '{p.name}' is {PARAMETER_TYPES[kind]}, found {type_name(value)}",
                span,
                {"length": "e.g. 35cm", "angle": "e.g. 30deg", "point": "e.g. (0, 10cm, -8cm)"}
                .get(kind),
                notes=[(p.span, f"'{p.name}' is declared here")],
            )  # fmt: skip
            raise EvalError(where)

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
        if self._component_sets:  # a component's suggestion: the style's own setting wins
            written = self._component_sets[-1]
            if key in written:
                self.diags.error(
                    codes.SETTING_TWICE,
                    f"'{'.'.join(path)}' is set twice in this component",
                    path_span,
                    "remove one of the two settings",
                )
                return
            written.add(key)
            if key in self._explicit:
                return
            self._soft.add(key)
        else:
            if key in self._assigned and not allow_dup and key not in self._soft:
                self.diags.error(
                    codes.SETTING_TWICE,
                    f"'{'.'.join(path)}' is set twice in this style",
                    path_span,
                    "remove one of the two settings",
                )
                return
            self._soft.discard(key)
            self._explicit.add(key)
            self._assigned.add(key)
        entries[last] = value
        if isinstance(node, Record):
            node.entry_spans[last] = path_span
        else:
            node.arg_spans[last] = path_span

    # ------------------------------------------------------------ expressions
    # An expression is compiled once per evaluator into a closure (scope -> value); a repeat
    # body's iterations and a component's uses run the same closures again. What depends on the
    # expression alone is settled when it is compiled (a literal's value, an operator, what a
    # call names); the common cases take a fast path that makes the value the general methods
    # below would (numbers on both sides of an operator, a name bound to a number, a built-in
    # function of positional numbers: builtins.FAST_FUNCTIONS). Every other case and every
    # error goes through the general methods (_binop, _arith, _unary, builtins.FUNCTIONS,
    # split_arguments), so an error is reported each time its expression is evaluated.
    def expr(self, e: ast.Expr, scope: _Scope) -> Value:
        found = self._compiled.get(id(e))
        if found is None:  # the node is kept with its closure, so its id is not reused
            found = self._compiled[id(e)] = (e, self._compile(e))
        return found[1](scope)

    def _compile(self, e: ast.Expr) -> _Closure:
        return _COMPILE[type(e)](self, e)

    def _fail(self, code: str, message: str, span: Span, hint: str | None = None) -> NoReturn:
        self.diags.error(code, message, span, hint)
        raise EvalError(message)

    def _compile_literal(self, value: Value | _Problem, span: Span) -> _Closure:
        """A literal's closure: its value (immutable, so every evaluation shares it), or the
        report of what is wrong with it, made at every evaluation."""
        if isinstance(value, tuple):
            code, message, hint = value
            return lambda scope: self._fail(code, message, span, hint)
        return lambda scope: value

    def _compile_number(self, e: ast.Number) -> _Closure:
        return self._compile_literal(_number(e), e.span)

    def _compile_colour(self, e: ast.ColourLit) -> _Closure:
        return self._compile_literal(_colour(e), e.span)

    def _compile_string(self, e: ast.String) -> _Closure:
        return self._compile_literal(Str(e.value, e.span), e.span)

    def _compile_paren(self, e: ast.Paren) -> _Closure:
        return self._compile(e.inner)

    def _compile_vector(self, e: ast.Vector) -> _Closure:
        items, span = [self._compile(x) for x in e.items], e.span
        return lambda scope: Vec(tuple([f(scope) for f in items]), span)

    def _compile_list(self, e: ast.ListExpr) -> _Closure:
        items, span = [self._compile(x) for x in e.items], e.span
        return lambda scope: ListV(tuple([f(scope) for f in items]), span)

    def _compile_unary(self, e: ast.Unary) -> _Closure:
        operand = self._compile(e.operand)
        return lambda scope: self._unary(e, operand(scope))

    def _compile_binop(self, e: ast.BinOp) -> _Closure:
        """`a op b`: both sides evaluated, left first. Two numbers of one dimension added or
        subtracted, or two numbers multiplied or divided into a finite result, are computed
        here, and vectors of numbers by _vector_op; anything else (and every error) is
        _binop's."""
        left, left_value = self._compile_operand(e.left)
        right, right_value = self._compile_operand(e.right)
        span, isfinite = e.span, math.isfinite

        def general(a: Value, b: Value) -> Value:
            vector = _vector_op(e.op, a, b, span)
            return self._binop(e, left_value(a), right_value(b)) if vector is None else vector

        def add(scope: _Scope) -> Value:
            a, b = left(scope), right(scope)
            if isinstance(a, Num) and isinstance(b, Num) and a.dim is b.dim:
                return Num(a.value + b.value, a.dim, span, a.integral and b.integral)
            return general(a, b)

        def subtract(scope: _Scope) -> Value:
            a, b = left(scope), right(scope)
            if isinstance(a, Num) and isinstance(b, Num) and a.dim is b.dim:
                return Num(a.value - b.value, a.dim, span, a.integral and b.integral)
            return general(a, b)

        def multiply(scope: _Scope) -> Value:
            a, b = left(scope), right(scope)
            if isinstance(a, Num) and isinstance(b, Num):
                value = a.value * b.value
                if isfinite(value):
                    # a plain number's dimension changes nothing: the product is not needed
                    dim = b.dim if a.dim is SCALAR else a.dim if b.dim is SCALAR else a.dim * b.dim
                    return Num(value, dim, span, a.integral and b.integral)
            return general(a, b)

        def divide(scope: _Scope) -> Value:
            a, b = left(scope), right(scope)
            if isinstance(a, Num) and isinstance(b, Num) and b.value != 0:
                value = a.value / b.value
                if isfinite(value):
                    return Num(value, a.dim if b.dim is SCALAR else a.dim / b.dim, span)
            return general(a, b)

        return {"+": add, "-": subtract, "*": multiply, "/": divide}[e.op]

    def _compile_operand(self, e: ast.Expr) -> tuple[_Closure, Callable[[Value], Value]]:
        """An operand for a fast path that reads no spans (only numbers' values, dimensions
        and integrality): (its closure, what makes of that closure's value the expression's
        own value, for the general path). A one-part name gives its binding itself, neither
        copied nor moved to the name's place."""
        while isinstance(e, ast.Paren):
            e = e.inner
        if not (isinstance(e, ast.Name) and len(e.parts) == 1):
            return self._compile(e), _as_is
        span = e.span
        # a value _unbound_name made is at the name's place already: copying and moving it
        # again makes an equal value
        return self._binding(e), lambda v: _respan(deep_copy(v), span)

    def _binding(self, e: ast.Name) -> _Closure:
        """A one-part name's binding: the innermost scope's that holds it (a let, a repeat
        index, a component's parameter), else what _unbound_name finds."""
        name = e.parts[0]

        def binding(scope: _Scope) -> Value:
            s: _Scope | None = scope
            while s is not None:
                if name in s.names:
                    return s.names[name]
                s = s.parent
            return self._unbound_name(e, scope)

        return binding

    def _compile_name(self, e: ast.Name) -> _Closure:
        """A name: its binding (_binding), copied to the name's place."""
        if len(e.parts) > 1:
            return lambda scope: self._dotted_name(e, scope)
        binding, span = self._binding(e), e.span

        def value(scope: _Scope) -> Value:
            v = binding(scope)
            if isinstance(v, Num):  # what _respan(deep_copy(v), span) makes of it
                return Num(v.value, v.dim, span, v.integral)
            return _respan(deep_copy(v), span)

        return value

    def _unbound_name(self, e: ast.Name, scope: _Scope) -> Value:
        """A one-part name no local binding holds: a module let, true or false, or a bare name
        (a choice such as `front`); a module or a style is no value."""
        name = e.parts[0]
        if name in scope.info.lets:
            return _respan(self._module_let(scope.info, name, e.span), e.span)
        if name in CONSTANTS:
            return Bool(CONSTANTS[name], e.span)
        if name in scope.info.imports or name in scope.info.styles:
            what = "a module" if name in scope.info.imports else "a style"
            self._fail(codes.WRONG_TYPE, f"'{name}' is {what}, not a value", e.span)
        return Sym(name, e.span)

    def _dotted_name(self, e: ast.Name, scope: _Scope) -> Value:
        """`head.NAME` (a landmark point) or `MODULE.LET`."""
        head, member = e.parts[0], e.parts[1]
        if head == "head" and head not in scope.info.imports:
            if len(e.parts) != 2 or member not in LANDMARK_POINTS:
                raise EvalError(e.dotted)  # reported by resolve
            return Vec(tuple(Num(x, LENGTH, e.span) for x in LANDMARK_POINTS[member]), e.span)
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
        saved = (self._stream, self._draws)
        self._stream, self._draws = f"let:{info.name}:{name}", 0
        try:
            self._let_memo[key] = self.expr(info.lets[name].value, _Scope(info))
        except EvalError:
            self._let_memo[key] = None
        finally:
            self._stream, self._draws = saved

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
            pairs = zip(a.items, b.items, strict=True)
            return Vec(tuple([self._item(e, x, y) for x, y in pairs]), e.span)
        if isinstance(a, Vec) and isinstance(b, Num) and op in "*/":
            return Vec(tuple([self._item(e, x, b) for x in a.items]), e.span)
        if isinstance(a, Num) and isinstance(b, Vec) and op == "*":
            return Vec(tuple([self._item(e, a, y) for y in b.items]), e.span)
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

    def _item(self, e: ast.BinOp, a: Value, b: Value) -> Value:
        """One item of a vector operation: numbers by _arith, anything else by _binop."""
        if isinstance(a, Num) and isinstance(b, Num):
            return self._arith(e, a, b)
        return self._binop(e, a, b)

    def _arith(self, e: ast.BinOp, a: Num, b: Num) -> Num:
        op = e.op
        if op in "+-":
            dim = _sum_dim(a, b)
            if dim is None:
                self._fail(
                    codes.MISMATCHED_UNITS,
                    f"cannot {'add' if op == '+' else 'subtract'} {b.dim.describe()} "
                    f"{'to' if op == '+' else 'from'} {a.dim.describe()}",
                    e.span,
                    "both sides of + and - need the same unit kind "
                    "(lengths with lengths, angles with angles)",
                )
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

    def _compile_call(self, e: ast.Call) -> _Closure:
        """`NAME(args)`: the arguments evaluated in source order, then a built-in function
        applied to them, or a constructor's object made of them (`check` validates it)."""
        name, span = e.callee.dotted, e.span
        if name in FUNCTIONS:
            return self._compile_function(e, name)
        args = [(a.name, self._compile(a.value), a.span) for a in e.args]

        def evaluate(scope: _Scope) -> Args:
            return [(key, f(scope), arg_span) for key, f, arg_span in args]

        if name not in SCHEMAS:

            def unknown(scope: _Scope) -> Value:
                evaluate(scope)
                raise EvalError(name)  # reported by resolve

            return unknown
        keys = [key for key, _, _ in args]
        n_positional = next((i for i, key in enumerate(keys) if key is not None), len(keys))
        names = keys[n_positional:]
        if None in names or len(set(names)) < len(names):
            # a positional argument after named ones, or a name given twice

            def malformed(scope: _Scope) -> Value:
                split_arguments(f"{name}()", evaluate(scope), self.diags)  # reports it
                raise EvalError(name)

            return malformed
        positional = [f for _, f, _ in args[:n_positional]]
        named = [(key, f, arg_span) for key, f, arg_span in args if key is not None]
        by_name = [(key, f) for key, f, _ in named]
        spans = {key: arg_span for key, _, arg_span in named}

        def construct(scope: _Scope) -> Value:
            values = [f(scope) for f in positional]
            return Obj(name, {key: f(scope) for key, f in by_name}, values, span, dict(spans))

        return construct

    def _compile_function(self, e: ast.Call, name: str) -> _Closure:
        """A built-in function's call. A random draw needs the seed evaluated. A call of only
        positional arguments tries builtins.FAST_FUNCTIONS first (on the arguments as operands,
        _compile_operand); FUNCTIONS evaluates (and reports) the rest."""
        function, ctx = FUNCTIONS[name], CallContext(self.diags, e.span, self._draw, self._gauss)
        draws = name in RANDOM_FUNCTIONS

        def no_seed() -> NoReturn:
            self._fail(
                codes.RANDOM_SEED,
                f"{name}() draws from the seed, so the seed itself cannot use it",
                e.span,
                "write the seed as a whole number",
            )

        fast = FAST_FUNCTIONS.get(name)
        if fast is None or any(a.name is not None for a in e.args):
            args = [(a.name, self._compile(a.value), a.span) for a in e.args]

            def call(scope: _Scope) -> Value:
                values = [(key, f(scope), span) for key, f, span in args]
                if draws and self.seed is None:
                    no_seed()
                return function(ctx, values)

            return call
        operands = [self._compile_operand(a.value) for a in e.args]
        closures, spans = [f for f, _ in operands], [a.span for a in e.args]
        only = closures[0] if len(closures) == 1 else None  # most calls: no list comprehension

        def fast_call(scope: _Scope) -> Value:
            raw = [only(scope)] if only is not None else [f(scope) for f in closures]
            if draws and self.seed is None:
                no_seed()
            value = fast(ctx, raw)
            if value is not None:
                return value
            values = [value_of(v) for (_, value_of), v in zip(operands, raw, strict=True)]
            return function(ctx, [(None, v, span) for v, span in zip(values, spans, strict=True)])

        return fast_call

    # ------------------------------------------------------------ random streams
    def _rng(self) -> random.Random:
        if not isinstance(self._stream, str):
            style, path, indices = self._stream
            self._stream = stream_head(style, path) + stream_suffix(indices)
        self._draws += 1
        return self._seeded(self._stream, self._draws - 1)

    def _seeded(self, stream: str, draw: int) -> random.Random:
        """The generator seeded for the draw of this ordinal in this stream."""
        key = f"{self.seed}|{stream}|{draw}".encode()
        # seeding sets the whole state (gauss's spare draw too): one generator serves every draw
        self._random.seed(int.from_bytes(hashlib.blake2b(key, digest_size=8).digest(), "little"))
        return self._random

    def _draw(self) -> float:
        return self._rng().random()

    def _gauss(self, mean: float, std: float) -> float:
        return self._rng().gauss(mean, std)


def stream_head(style: str, path: tuple[str, ...]) -> str:
    """A statement's random stream, before the repeat indices: `style/path.to.it`."""
    return f"{style}/{'.'.join(path)}"


def stream_suffix(indices: tuple[int, ...]) -> str:
    """The repeat indices a random stream ends with: `[2][7]`."""
    return "".join(f"[{i}]" for i in indices)


_COMPILE: dict[type, Callable[[Evaluator, Any], _Closure]] = {
    ast.Number: Evaluator._compile_number,
    ast.String: Evaluator._compile_string,
    ast.ColourLit: Evaluator._compile_colour,
    ast.Paren: Evaluator._compile_paren,
    ast.Name: Evaluator._compile_name,
    ast.Vector: Evaluator._compile_vector,
    ast.ListExpr: Evaluator._compile_list,
    ast.Unary: Evaluator._compile_unary,
    ast.BinOp: Evaluator._compile_binop,
    ast.Call: Evaluator._compile_call,
}

_Problem = tuple[str, str, str | None]  # what is wrong with a literal: (code, message, hint)


def _number(e: ast.Number) -> Num | _Problem:
    """A number literal's value in SI, or what is wrong with it."""
    if not math.isfinite(e.value):  # 1e400: no float holds it
        return codes.MALFORMED_LITERAL, f"the number {e.text} is too large", None
    if e.unit == "":
        integral = not any(c in e.text for c in ".eE")
        return Num(e.value, SCALAR, e.span, integral)
    if e.unit not in UNITS:
        hint = did_you_mean(e.unit, UNITS) or "units: um mm cm m deg rad %"
        return codes.UNKNOWN_UNIT, f"unknown unit '{e.unit}' in {e.text}", hint
    factor, dim = UNITS[e.unit]
    value = e.value * factor
    if not math.isfinite(value):
        return codes.MALFORMED_LITERAL, f"the number {e.text} is too large", None
    return Num(value, dim, e.span)


def _colour(e: ast.ColourLit) -> Colour | _Problem:
    """A colour literal's value, or what is wrong with it."""
    text = e.text[1:]
    if len(text) != 6 or any(c not in "0123456789abcdefABCDEF" for c in text):
        message = f"malformed colour {e.text}: expected '#' and six hex digits"
        return codes.MALFORMED_LITERAL, message, "e.g. #3b2314"
    rgb = tuple(int(text[i : i + 2], 16) / 255.0 for i in (0, 2, 4))
    return Colour(rgb, e.span)  # type: ignore[arg-type]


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


def _on_map(v: Value) -> Value:
    """A point of the head's frame in a contour (three lengths, e.g. `head.forehead`) stands for
    its place on the scalp map: (azimuth, polar) about the reference head's scalp centroid."""
    if not (isinstance(v, Vec) and len(v.items) == 3):
        return v
    items = v.items
    if not all(isinstance(x, Num) and (x.dim == LENGTH or x.value == 0) for x in items):
        return v
    point = tuple(x.value for x in items if isinstance(x, Num))
    try:
        azimuth, polar = map_position(point)  # type: ignore[arg-type]
    except ValueError:
        return v  # the centroid itself: the checker reports a vector of the wrong size
    return Vec((Num(azimuth, ANGLE, v.span), Num(polar, ANGLE, v.span)), v.span)


def _local_domain(value: Value, regions: dict[str, str]) -> Value:
    """A field declared in a component: a `domain` naming the component's own regions names
    them by their full names (`tail` in `use ponytail(...)` is `ponytail.tail`)."""
    if not isinstance(value, Obj) or "domain" not in value.args:
        return value

    def rename(x: Value) -> Value:
        if isinstance(x, Sym) and x.name in regions:
            return Sym(regions[x.name], x.span)
        if isinstance(x, Str) and x.value in regions:
            return Str(regions[x.value], x.span)
        return x

    domain = value.args["domain"]
    if isinstance(domain, ListV):
        value.args["domain"] = ListV(tuple(rename(x) for x in domain.items), domain.span)
    else:
        value.args["domain"] = rename(domain)
    return value


def _dotted_override(tree: Record, ov: Override) -> Override:
    """`--set fields.ponytail.pull.strength=2`: the field (or region) names of a component's
    parts hold dots; the longest name the style has is taken as one path element."""
    path = ov.path
    if len(path) < 3 or path[0] not in ("fields", "regions"):
        return ov
    holder = tree.entries.get(path[0])
    if not isinstance(holder, Record):
        return ov
    for k in range(len(path), 2, -1):
        name = ".".join(path[1:k])
        if name in holder.entries:
            return Override((path[0], name) + path[k:], ov.value, ov.span)
    return ov


def _kind_of(v: Value) -> str:
    """The parameter type a default value gives an untyped parameter (PARAMETER_TYPES)."""
    if isinstance(v, Num):
        return {SCALAR: "number", LENGTH: "length", ANGLE: "angle"}.get(v.dim, "any")
    if isinstance(v, Vec) and len(v.items) == 3 and all(isinstance(x, Num) for x in v.items):
        dims = {x.dim for x in v.items if not (isinstance(x, Num) and x.value == 0)}
        return {frozenset(): "vector", frozenset({LENGTH}): "point",
                frozenset({SCALAR}): "direction"}.get(frozenset(dims), "vector")  # fmt: skip
    if isinstance(v, Obj):
        if v.kind in FALLOFFS.kinds():
            return "falloff"
        return "field" if v.kind in PRIMITIVES.kinds() else "any"
    kinds = {Vec: "vector", Colour: "colour", Str: "string", Bool: "bool",
             Transform: "transform", ListV: "list", Sym: "name"}  # fmt: skip
    return kinds.get(type(v), "any")


def _is_type(kind: str, v: Value) -> bool:
    """Whether `v` is a value of the component parameter type `kind` (PARAMETER_TYPES)."""

    def quantity(x: Value, dim: Dim) -> bool:
        return isinstance(x, Num) and (x.dim == dim or (x.value == 0 and x.dim == SCALAR))

    if kind == "any":
        return True
    if kind in ("number", "length", "angle"):
        dim = {"number": SCALAR, "length": LENGTH, "angle": ANGLE}[kind]
        return isinstance(v, Num) and v.dim == dim
    if kind in ("point", "direction"):
        dim = LENGTH if kind == "point" else SCALAR
        return isinstance(v, Vec) and len(v.items) == 3 and all(quantity(x, dim) for x in v.items)
    if kind == "falloff":
        return isinstance(v, Obj) and v.kind in FALLOFFS.kinds()
    if kind == "field":
        return isinstance(v, Obj) and v.kind in PRIMITIVES.kinds()
    types = {"vector": Vec, "colour": Colour, "string": Str, "bool": Bool,
             "transform": Transform, "list": ListV, "name": Sym}  # fmt: skip
    return isinstance(v, types[kind])


def use_notes(diags: Diagnostics, since: int, expansions: list[tuple[Span, Span]]) -> None:
    """In place: each diagnostic from `since` on whose place lies inside a component's
    definition gains notes at the uses that expanded it (at most three), so an error in a
    component's body shows both where it is written and where it was used."""
    if not expansions:
        return
    for i in range(since, len(diags.items)):
        d = diags.items[i]
        where = d.span
        uses: list[Span] = []
        for definition, use in expansions:
            inside = where.file == definition.file and (
                (definition.line, definition.col)
                <= (where.line, where.col)
                <= (definition.end_line, definition.end_col)
            )
            if inside and use not in uses and not (use.file == where.file and use == where):
                uses.append(use)
        if uses:
            shown = [(u, "in this use of the component") for u in uses[:3]]
            diags.items[i] = dataclasses.replace(d, notes=d.notes + tuple(shown))


def _sum_dim(a: Num, b: Num) -> Dim | None:
    """The dimension of a + b and a - b: both sides' (a plain 0 on either side takes the
    other's); None where they differ (E0301)."""
    if a.dim is b.dim or a.dim == b.dim:
        return a.dim
    if (a.value == 0 and a.dim == SCALAR) or (b.value == 0 and b.dim == SCALAR):
        return a.dim if a.dim != SCALAR else b.dim
    return None


def _vector_op(op: str, a: Value, b: Value, span: Span) -> Vec | None:
    """What _binop makes of a vector ± a vector, a vector * or / a number, or a number * a
    vector (item by item, by _arith's rules), where every item is a number and every item's
    operation is well defined; None for anything else (for _binop to compute or report)."""
    if isinstance(a, Vec) and isinstance(b, Vec):
        if op in "+-" and len(a.items) == len(b.items):
            return _vector_sum(op == "-", a.items, b.items, span)
    elif isinstance(a, Vec) and isinstance(b, Num):
        if op == "*" or (op == "/" and b.value != 0):
            return _vector_scaled(a.items, b, op == "/", span)
    elif isinstance(a, Num) and isinstance(b, Vec) and op == "*":
        return _vector_scaled(b.items, a, False, span)
    return None


def _vector_sum(
    subtract: bool, xs: tuple[Value, ...], ys: tuple[Value, ...], span: Span
) -> Vec | None:
    items: list[Value] = []
    for x, y in zip(xs, ys, strict=True):
        if not (isinstance(x, Num) and isinstance(y, Num)):
            return None
        dim = _sum_dim(x, y)
        if dim is None:
            return None
        value = x.value - y.value if subtract else x.value + y.value
        items.append(Num(value, dim, span, x.integral and y.integral))
    return Vec(tuple(items), span)


def _vector_scaled(xs: tuple[Value, ...], n: Num, divide: bool, span: Span) -> Vec | None:
    """Each item * n (n * each item: the same), or each item / n (n is not 0)."""
    items: list[Value] = []
    for x in xs:
        if not isinstance(x, Num):
            return None
        dim = x.dim if n.dim is SCALAR else x.dim / n.dim if divide else x.dim * n.dim
        if divide:
            value, integral = x.value / n.value, False
        else:
            value, integral = x.value * n.value, x.integral and n.integral
        if not math.isfinite(value):
            return None
        items.append(Num(value, dim, span, integral))
    return Vec(tuple(items), span)


def _as_is(v: Value) -> Value:
    return v


def _respan(v: Value, span: Span) -> Value:
    """A value fetched through a name reports errors at the name."""
    if isinstance(v, (Obj, Record)):
        v.span = span
        return v
    if isinstance(v, (ListV, Vec)):
        return type(v)(v.items, span)
    if isinstance(v, Num):  # its slots hold its fields: no __dict__ to copy
        return Num(v.value, v.dim, span, v.integral)
    # the frozen value with its span replaced: a copy of its fields (what dataclasses.replace
    # makes, without re-running __init__ for every name a loop body reads)
    out = object.__new__(type(v))
    out.__dict__.update(v.__dict__)
    object.__setattr__(out, "span", span)
    return out


__all__ = ["Evaluator", "Override", "Dim"]
