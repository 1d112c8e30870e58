"""Stage 4, check: the settings tree against the schemas (`schema.py`).

Rules:
- Every constructor call binds its arguments: positional ones first (only as many as the schema
  allows, E0405), named ones known (E0402, did-you-mean), none twice (E0404), the required ones
  present (E0403), mutually exclusive ones not together (E0507).
- Every value has the type and the unit its parameter declares (E0303 type, E0304 unit), and
  lies in its range (E0503); a bare name must be one of the parameter's choices (E0505) or a
  binding (E0201). Budgets (hairs, steps, image size) give E0506 and name the limit.
- Every setting of a block is known (E0501, did-you-mean).
The result is a tree of `Checked` nodes holding plain Python values in SI units, with the
defaults filled in; `lower` turns it into the IR."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from .. import codes
from ..diagnostics import Diagnostics, Span, did_you_mean
from ..ir.spec import (
    REQUIRED,
    BoolT,
    ColourT,
    Enum,
    Int,
    ListT,
    ObjT,
    OneOf,
    Optional,
    Q,
    RegionRefs,
    StrT,
    TransformT,
    VecT,
)
from ..ir.spec import describe_type as _describe_type
from .arguments import bind_arguments
from .schema import BLOCKS, PRIMITIVE_TYPE, REGION, SCHEMAS, STYLE, Schema
from .values import (
    SCALAR,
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
    describe_dim,
    format_quantity,
    type_name,
)


class CheckFail(Exception):
    """Stops checking one value; its diagnostic is already reported."""


@dataclass
class Checked:
    kind: str
    values: dict[str, Any]
    span: Span
    spans: dict[str, Span] = field(default_factory=dict)
    preset: str = ""
    dims: dict[str, Dim] = field(default_factory=dict)  # the unit kind of each number given

    def __getitem__(self, key: str) -> Any:
        return self.values[key]


@dataclass
class Context:
    diags: Diagnostics
    names_in_scope: set[str]


def check_style(tree: Record, ctx: Context) -> Checked | None:
    try:
        return _check_record(tree, STYLE, ctx, "the style")
    except CheckFail:
        return None


# ---------------------------------------------------------------- records and objects
def _check_record(rec: Record | Obj, schema: Schema, ctx: Context, what: str) -> Checked:
    """A block of settings (or a call written where a block belongs): every setting known
    (E0501), the required ones present (E0403), then each value checked."""
    entries = rec.entries if isinstance(rec, Record) else rec.args
    spans = rec.entry_spans if isinstance(rec, Record) else rec.arg_spans
    failed = False
    if isinstance(rec, Obj) and rec.positional:
        ctx.diags.error(
            codes.TOO_MANY_POSITIONAL,
            f"{what} takes no positional arguments",
            rec.positional[0].span,
        )
    for key in entries:
        if key not in schema.by_name:
            ctx.diags.error(
                codes.UNKNOWN_SETTING,
                f"unknown setting '{key}' in {what}",
                spans.get(key, rec.span),
                did_you_mean(key, schema.by_name)
                or f"known: {', '.join(p.name for p in schema.params)}",
            )
            failed = True
    missing = [p.name for p in schema.params if p.default is REQUIRED and p.name not in entries]
    if missing:
        ctx.diags.error(
            codes.MISSING_ARGUMENT,
            f"{what} needs {', '.join(repr(m) for m in missing)}",
            rec.span,
            "add " + ", ".join(f"`{m} = ...`" for m in missing),
        )
        failed = True
    try:
        out = _check_values(entries, spans, rec.span, schema, ctx, what)
    except CheckFail:
        failed = True
    if failed:
        raise CheckFail(what)
    return out


def _check_values(
    entries: dict[str, Value], spans: dict[str, Span], span: Span, schema: Schema, ctx: Context,
    what: str,
) -> Checked:  # fmt: skip
    """Each given value against its parameter's type; the others take their defaults."""
    out = Checked(schema.kind, {}, span, dict(spans))
    failed = False
    for p in schema.params:
        if p.name in entries:
            given = entries[p.name]
            if isinstance(given, Num):
                out.dims[p.name] = given.dim
            try:
                out.values[p.name] = _convert(given, p.type, ctx, p.name, spans.get(p.name, span))
            except CheckFail:
                failed = True
        elif p.default is not REQUIRED:
            out.values[p.name] = _default(p, ctx, span)
    if failed:
        raise CheckFail(what)
    return out


def _default(p: Any, ctx: Context, span: Span) -> Any:
    """A parameter's default as a checked value (a default constructor or block is checked
    like one the user wrote empty, so every default comes from the schema)."""
    if p.type == "record":
        return _check_record(Record({}, span), BLOCKS[p.name], ctx, f"'{p.name}'")
    if isinstance(p.default, str) and isinstance(p.type, ObjT) and p.default in SCHEMAS:
        return _check_obj(Obj(p.default, {}, [], span), SCHEMAS[p.default], ctx)
    return p.default


def _check_obj(obj: Obj, schema: Schema, ctx: Context) -> Checked:
    what = f"{schema.kind}()"
    bound = bind_arguments(
        what,
        [(v, v.span) for v in obj.positional],
        {k: (v, obj.arg_spans.get(k, v.span)) for k, v in obj.args.items()},
        schema.params,
        schema.positional,
        obj.span,
        ctx.diags,
    )
    if bound is None:
        raise CheckFail(what)
    named = {k: v for k, (v, _) in bound.items()}
    spans = {k: span for k, (_, span) in bound.items()}
    for group in schema.exclusive:
        given = [g for g in group if g in named]
        if len(given) > 1:
            ctx.diags.error(
                codes.EXCLUSIVE_ARGUMENTS,
                f"{what} takes either {' or '.join(repr(g) for g in group)}, not both",
                spans[given[1]],
                f"remove '{given[1]}'",
            )
            raise CheckFail(what)
    for group in schema.one_required:
        if not any(g in named for g in group):
            ctx.diags.error(
                codes.MISSING_ARGUMENT,
                f"{what} needs one of {', '.join(repr(g) for g in group)}",
                obj.span,
                f"e.g. {schema.kind}({group[0]}: ...)",
            )
            raise CheckFail(what)
    checked = _check_values(named, spans, obj.span, schema, ctx, what)
    checked.preset = obj.preset
    for holds, blame, message in schema.rules:
        if not holds(checked.values):
            _fail(
                ctx,
                codes.VALUE_OUT_OF_RANGE,
                f"{what}: {message}",
                checked.spans.get(blame, obj.span),
            )
    return checked


# ---------------------------------------------------------------- values
def _fail(ctx: Context, code: str, message: str, span: Span, hint: str | None = None):
    ctx.diags.error(code, message, span, hint)
    raise CheckFail(message)


def _unknown_name(ctx: Context, sym: Sym, expected: str) -> None:
    hint = did_you_mean(sym.name, ctx.names_in_scope)
    _fail(
        ctx,
        codes.UNKNOWN_NAME,
        f"unknown name '{sym.name}' (expected {expected})",
        sym.span,
        hint or "define it with `let` before using it",
    )


def _matches(v: Value, t: Any) -> bool:
    """A shallow test used to pick the branch of a OneOf."""
    if isinstance(t, (Q, Int)):
        return isinstance(v, Num)
    if isinstance(t, ObjT):
        return (
            (isinstance(v, Obj) and v.kind in t.kinds)
            or (isinstance(v, Sym) and v.name in t.kinds)
            or isinstance(v, Record)
        )
    if isinstance(t, Enum):
        return (
            isinstance(v, (Sym, Str)) and (v.name if isinstance(v, Sym) else v.value) in t.choices
        )
    if isinstance(t, ColourT):
        return isinstance(v, Colour)
    return False


def _convert(v: Value, t: Any, ctx: Context, name: str, span: Span) -> Any:
    if isinstance(t, Optional):
        if isinstance(v, Sym) and v.name == "none":
            return None
        return _convert(v, t.inner, ctx, name, span)
    if isinstance(t, OneOf):
        if isinstance(v, Num):  # a quantity of one option's own unit kind picks that option
            for option in t.options:
                if isinstance(option, Q) and (option.dim is v.dim or option.dim == v.dim):
                    return _convert(v, option, ctx, name, span)
        for option in t.options:
            if _matches(v, option):
                return _convert(v, option, ctx, name, span)
        if isinstance(v, Sym):
            symbols = [c for o in t.options if isinstance(o, Enum) for c in o.choices]
            symbols += [k for o in t.options if isinstance(o, ObjT) for k in o.kinds]
            has_enum = any(isinstance(o, Enum) for o in t.options)
            if did_you_mean(v.name, ctx.names_in_scope) or not has_enum:
                _unknown_name(ctx, v, _describe_type(t))
            if symbols:
                hint = did_you_mean(v.name, symbols)
                _fail(
                    ctx,
                    codes.INVALID_CHOICE,
                    f"'{v.name}' is not a valid {name}: expected {_describe_type(t)}",
                    v.span,
                    hint,
                )
        _fail(
            ctx,
            codes.WRONG_TYPE,
            f"'{name}' expects {_describe_type(t)}, found {type_name(v)}",
            v.span,
        )
    if isinstance(t, Q):
        return _quantity(v, t, ctx, name)
    if isinstance(t, Int):
        return _integer(v, t, ctx, name)
    if isinstance(t, BoolT):
        if isinstance(v, Bool):
            return v.value
        if isinstance(v, Sym):
            _unknown_name(ctx, v, "true or false")
        _fail(
            ctx, codes.WRONG_TYPE, f"'{name}' expects true or false, found {type_name(v)}", v.span
        )
    if isinstance(t, StrT):
        if isinstance(v, Str):
            return v.value
        _fail(
            ctx,
            codes.WRONG_TYPE,
            f"'{name}' expects a string, found {type_name(v)}",
            v.span,
            'quote it: "file.obj"',
        )
    if isinstance(t, ColourT):
        if isinstance(v, Colour):
            return v.rgb
        _fail(
            ctx,
            codes.WRONG_TYPE,
            f"'{name}' expects a colour, found {type_name(v)}",
            v.span,
            "#rrggbb",
        )
    if isinstance(t, Enum):
        if isinstance(v, (Sym, Str)):
            choice = v.name if isinstance(v, Sym) else v.value
            if choice in t.choices:
                return choice
            _fail(
                ctx,
                codes.INVALID_CHOICE,
                f"'{choice}' is not a valid {name}: expected one of {', '.join(t.choices)}",
                v.span,
                did_you_mean(choice, t.choices),
            )
        _fail(
            ctx,
            codes.WRONG_TYPE,
            f"'{name}' expects {_describe_type(t)}, found {type_name(v)}",
            v.span,
        )
    if isinstance(t, VecT):
        if not isinstance(v, Vec):
            _fail(
                ctx,
                codes.WRONG_TYPE,
                f"'{name}' expects {_describe_type(t)}, found {type_name(v)}",
                v.span,
                "write vectors as (x, y, z)"
                if t.n == 3
                else f"write ({', '.join('...' * 1 for _ in range(t.n))})",
            )
        if len(v.items) != t.n:
            _fail(
                ctx,
                codes.WRONG_TYPE,
                f"'{name}' expects {t.n} components, found {len(v.items)}",
                v.span,
            )
        elems = t.elem if isinstance(t.elem, tuple) else (t.elem,) * t.n
        out = tuple(_convert(x, e, ctx, name, x.span) for x, e in zip(v.items, elems, strict=True))
        return _unit_vector(out, t.unit, ctx, v.span) if t.unit else out
    if isinstance(t, ListT):
        items = v.items if isinstance(v, ListV) else (v,)
        if not t.min_len <= len(items) <= t.max_len:
            _fail(
                ctx,
                codes.VALUE_OUT_OF_RANGE,
                f"'{name}' needs between {t.min_len} and {t.max_len} items, found {len(items)}",
                v.span,
            )
        out = []
        failed = False
        for x in items:
            try:
                out.append(_convert(x, t.elem, ctx, name, x.span))
            except CheckFail:
                failed = True
        if failed:
            raise CheckFail(name)
        return tuple(out)
    if isinstance(t, ObjT):
        if isinstance(v, Obj):
            if v.kind not in t.kinds:
                _fail(
                    ctx,
                    codes.WRONG_TYPE,
                    f"'{name}' expects {_describe_type(t)}, found {v.kind}(...)",
                    v.span,
                )
            return _check_obj(v, SCHEMAS[v.kind], ctx)
        if isinstance(v, Record):
            kind = t.kinds[0]
            return _check_obj(Obj(kind, v.entries, [], v.span, v.entry_spans), SCHEMAS[kind], ctx)
        if isinstance(v, Sym):
            if v.name in t.kinds:
                schema = SCHEMAS[v.name]
                if any(p.default is REQUIRED for p in schema.params):
                    _fail(
                        ctx,
                        codes.MISSING_ARGUMENT,
                        f"'{v.name}' needs arguments: {v.name}(...)",
                        v.span,
                        "required: "
                        + ", ".join(p.name for p in schema.params if p.default is REQUIRED),
                    )
                return _check_obj(Obj(v.name, {}, [], v.span), schema, ctx)
            _fail(
                ctx,
                codes.INVALID_CHOICE,
                f"'{v.name}' is not a valid {name}: expected {_describe_type(t)}",
                v.span,
                did_you_mean(v.name, t.kinds) or did_you_mean(v.name, ctx.names_in_scope),
            )
        _fail(
            ctx,
            codes.WRONG_TYPE,
            f"'{name}' expects {_describe_type(t)}, found {type_name(v)}",
            v.span,
        )
    if isinstance(t, TransformT):
        if isinstance(v, Transform):
            return v.matrix
        _fail(
            ctx,
            codes.WRONG_TYPE,
            f"'{name}' expects {_describe_type(t)}, found {type_name(v)}",
            v.span,
        )
    if isinstance(t, RegionRefs):
        items = v.items if isinstance(v, ListV) else (v,)
        names = []
        for x in items:
            if isinstance(x, (Sym, Str)):
                names.append((x.name if isinstance(x, Sym) else x.value, x.span))
            else:
                _fail(
                    ctx,
                    codes.WRONG_TYPE,
                    f"a domain lists region names, found {type_name(x)}",
                    x.span,
                )
        return tuple(names)
    if t == "record":
        schema = BLOCKS[name]
        if isinstance(v, (Record, Obj)):
            return _check_record(v, schema, ctx, f"'{name}'")
        _fail(ctx, codes.WRONG_TYPE, f"'{name}' is a block: write `{name} {{ ... }}`", v.span)
    if t == "regions":
        return _check_regions(v, ctx)
    if t == "fields":
        return _check_fields(v, ctx)
    raise AssertionError(t)


def _unit_vector(v: tuple[float, ...], what: str, ctx: Context, span: Span) -> tuple[float, ...]:
    """A direction, normalised; the zero vector has none (E0503)."""
    n = math.sqrt(sum(x * x for x in v))
    if n < 1e-12:
        _fail(ctx, codes.VALUE_OUT_OF_RANGE, f"{what} must not be the zero vector", span)
    return tuple(x / n for x in v)


def _quantity(v: Value, t: Q, ctx: Context, name: str) -> float:
    if isinstance(v, Sym):
        _unknown_name(ctx, v, describe_dim(t.dim))
    if not isinstance(v, Num):
        _fail(
            ctx,
            codes.WRONG_TYPE,
            f"'{name}' expects {describe_dim(t.dim)}, found {type_name(v)}",
            v.span,
        )
    if v.dim is not t.dim and v.dim != t.dim and not (v.value == 0 and v.dim == SCALAR):
        hint = None
        if v.dim == SCALAR:
            unit = {1: "mm, cm or m", 0: ""}.get(t.dim.length, "")
            if t.dim.angle == 1:
                unit = "deg or rad"
            if t.dim.length == -1:
                unit = "1/cm (e.g. 1/2cm)"
            hint = f"add a unit: {unit}" if unit else None
        elif t.dim == SCALAR:
            hint = "this parameter is a plain number: drop the unit"
        _fail(
            ctx,
            codes.WRONG_UNIT,
            f"'{name}' expects {describe_dim(t.dim)}, found {describe_dim(v.dim)}",
            v.span,
            hint,
        )
    x = v.value
    too_low = t.lo is not None and (x <= t.lo if t.lo_open else x < t.lo)
    too_high = t.hi is not None and (x >= t.hi if t.hi_open else x > t.hi)
    if too_low or too_high:
        lo = "-inf" if t.lo is None else format_quantity(t.lo, t.dim)
        hi = "inf" if t.hi is None else format_quantity(t.hi, t.dim)
        left = "(" if t.lo_open or t.lo is None else "["
        right = ")" if t.hi_open or t.hi is None else "]"
        _fail(
            ctx,
            codes.VALUE_OUT_OF_RANGE,
            f"'{name}' is {format_quantity(x, v.dim if v.dim == t.dim else t.dim)}, "
            f"outside {left}{lo}, {hi}{right}",
            v.span,
        )
    return float(x)


def _integer(v: Value, t: Int, ctx: Context, name: str) -> int:
    if isinstance(v, Sym):
        _unknown_name(ctx, v, "a whole number")
    if not isinstance(v, Num) or (v.dim is not SCALAR and v.dim != SCALAR):
        _fail(
            ctx, codes.WRONG_TYPE, f"'{name}' expects a whole number, found {type_name(v)}", v.span
        )
    if not v.integral and v.value != int(v.value):
        _fail(ctx, codes.WRONG_TYPE, f"'{name}' expects a whole number, found {v.value:g}", v.span)
    n = int(v.value)
    if t.hi is not None and n > t.hi and t.limit:
        _fail(
            ctx,
            codes.BUDGET_EXCEEDED,
            f"'{name}' is {n}, over the {t.limit} of {t.hi}",
            v.span,
            "the limit keeps a job within memory and time; lower the value",
        )
    if (t.lo is not None and n < t.lo) or (t.hi is not None and n > t.hi):
        _fail(
            ctx,
            codes.VALUE_OUT_OF_RANGE,
            f"'{name}' is {n}, outside [{t.lo}, {t.hi if t.hi is not None else 'inf'}]",
            v.span,
        )
    return n


def _check_regions(v: Value, ctx: Context) -> dict[str, Checked]:
    if not isinstance(v, Record):
        _fail(ctx, codes.WRONG_TYPE, "'regions' is set by `region NAME { ... }` blocks", v.span)
    out = {}
    failed = False
    for name, rec in v.entries.items():
        if not isinstance(rec, (Record, Obj)):
            ctx.diags.error(codes.WRONG_TYPE, f"region '{name}' must be a block", rec.span)
            failed = True
            continue
        try:
            out[name] = _check_record(rec, REGION, ctx, f"region '{name}'")
            out[name].spans["__name__"] = v.entry_spans.get(name, rec.span)
        except CheckFail:
            failed = True
    if failed:
        raise CheckFail("regions")
    return out


def _check_fields(v: Value, ctx: Context) -> list[tuple[str, Checked]]:
    if not isinstance(v, Record):
        _fail(ctx, codes.WRONG_TYPE, "'fields' is set by `field NAME = ...` declarations", v.span)
    out: list[tuple[str, Checked]] = []
    failed = False
    kinds = PRIMITIVE_TYPE
    for name, value in v.entries.items():
        items = list(value.items) if isinstance(value, ListV) else [value]
        for i, item in enumerate(items):
            label = f"{name}.{i}" if isinstance(value, ListV) else name
            try:
                out.append((label, _convert(item, kinds, ctx, f"field '{label}'", item.span)))
            except CheckFail:
                failed = True
    if failed:
        raise CheckFail("fields")
    return out
